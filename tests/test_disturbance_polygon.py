"""Disturbance-polygon maths: bisection to 1 N s with its edge cases, shoelace areas, plot."""

import math
import random

import numpy as np
import pytest

from sweeps.disturbance_polygon import (
    STATUS_AT_UPPER_BOUND,
    STATUS_BELOW_LOWEST,
    STATUS_BRACKETED,
    BisectionSearch,
    SweepCase,
    bisect_threshold,
    direction_waves,
    neighbour_bracket,
    polygon_area,
    polygon_vertices,
    push_force_components,
)
from sweeps.plots import plot_disturbance_polygons


@pytest.mark.parametrize("threshold", [5.0, 5.4, 37.3, 80.0, 149.2])
def test_bisection_finds_threshold_to_one_newton_second(threshold):
    calls = []

    def survives(impulse):
        calls.append(impulse)
        return impulse <= threshold

    s = bisect_threshold(survives, low=5.0, high=150.0, tolerance=1.0)
    assert s.status == STATUS_BRACKETED
    lo, hi = s.bracket
    assert s.result == lo
    assert lo <= threshold < hi  # the threshold is bracketed ...
    assert hi - lo <= 1.0  # ... to 1 N s
    assert len(calls) <= s.max_trials == 2 + math.ceil(math.log2(145.0))
    assert calls[:2] == [5.0, 150.0]  # low end first, then the upper bound


def test_bisection_edge_cases():
    below = bisect_threshold(lambda i: i <= 3.0, low=5.0, high=150.0)
    assert below.status == STATUS_BELOW_LOWEST
    assert below.result == 0.0
    assert below.history == [(5.0, False)]  # one trial, no bisection

    above = bisect_threshold(lambda i: i <= 500.0, low=5.0, high=150.0)
    assert above.status == STATUS_AT_UPPER_BOUND
    assert above.result == 150.0  # a lower bound on the true threshold
    assert above.history == [(5.0, True), (150.0, True)]


def test_bisection_refuses_wrong_replay_and_bad_bracket():
    s = BisectionSearch(low=5.0, high=150.0, tolerance=1.0)
    with pytest.raises(ValueError, match="expected 5.0"):
        s.record(77.0, True)
    with pytest.raises(ValueError, match="high"):
        BisectionSearch(low=10.0, high=10.0)
    with pytest.raises(ValueError, match="low"):
        BisectionSearch(low=-1.0, high=10.0)
    with pytest.raises(ValueError, match="tolerance"):
        BisectionSearch(low=1.0, high=10.0, tolerance=0.0)
    with pytest.raises(ValueError, match="fraction_left"):
        SweepCase(name="x", fraction_left=1.5).validate()


def test_push_direction_convention():
    fx, fy = push_force_components(90.0, 100.0)  # back to front: +x
    assert fx == pytest.approx(100.0) and fy == pytest.approx(0.0, abs=1e-12)
    fx, fy = push_force_components(0.0, 100.0)  # F_y = -F cos(0): -y
    assert fx == pytest.approx(0.0, abs=1e-12) and fy == pytest.approx(-100.0)
    v = polygon_vertices([270.0, 90.0], [2.0, 3.0])  # sorted by direction
    np.testing.assert_allclose(v, [[3.0, 0.0], [-2.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize(
    ("n", "closed_form"),
    [
        (4, lambda r: 2.0 * r**2),  # square with its corners on the axes
        (6, lambda r: 1.5 * math.sqrt(3.0) * r**2),  # regular hexagon
        (12, lambda r: 3.0 * r**2),  # regular dodecagon (the paper's 30 deg grid)
    ],
)
def test_area_of_regular_polygons(n, closed_form):
    r = 47.5
    dirs = [360.0 * i / n for i in range(n)]
    assert polygon_area(dirs, [r] * n) == pytest.approx(closed_form(r), rel=1e-12)


def test_area_of_irregular_polygon_matches_triangle_fan_and_is_order_free():
    rng = random.Random(3)
    dirs = [30.0 * i for i in range(12)]
    radii = [rng.uniform(10.0, 90.0) for _ in dirs]
    fan = sum(
        0.5 * radii[i] * radii[(i + 1) % 12] * math.sin(math.radians(30.0)) for i in range(12)
    )
    assert polygon_area(dirs, radii) == pytest.approx(fan, rel=1e-12)
    order = list(range(12))
    rng.shuffle(order)
    shuffled = polygon_area([dirs[i] for i in order], [radii[i] for i in order])
    assert shuffled == pytest.approx(fan, rel=1e-12)
    with pytest.raises(ValueError):
        polygon_area(dirs, [-1.0] + radii[1:])


def test_square_from_unit_axes_has_area_two():
    # Vertices (0,-1), (1,0), (0,1), (-1,0): a square of side sqrt(2).
    assert polygon_area([0, 90, 180, 270], [1, 1, 1, 1]) == pytest.approx(2.0)


def test_polar_plot_writes_png(tmp_path):
    dirs = [30.0 * i for i in range(12)]
    polys = {
        "p70": {"a": (dirs, [40.0] * 12), "b": (dirs, [30.0 + i for i in range(12)])},
        "p30": {"a": (dirs, [20.0] * 12)},
    }
    path = tmp_path / "dp.png"
    plot_disturbance_polygons(polys, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 10_000


def _plain_and_bracketed(threshold, start, *, low=5.0, high=150.0, tolerance=1.0):
    def survives(impulse):
        return impulse <= threshold

    plain = bisect_threshold(survives, low=low, high=high, tolerance=tolerance)
    s = BisectionSearch(low=low, high=high, tolerance=tolerance)
    s.set_start(*start)
    while (q := s.next_query()) is not None:
        s.record(q, survives(q))
    return plain, s


@pytest.mark.parametrize(
    ("threshold", "start"),
    [
        (40.0, (35.0, 45.0)),  # inside the bracket
        (20.0, (35.0, 45.0)),  # below it: a falls, widen down
        (6.0, (35.0, 45.0)),  # far below it, down to the spec's low end
        (90.0, (35.0, 45.0)),  # above it: b survives, widen up
        (149.5, (35.0, 45.0)),  # up to the spec's high end
        (3.0, (35.0, 45.0)),  # not even low survives: below_lowest, as the plain search
        (400.0, (35.0, 45.0)),  # high survives: at_upper_bound, as the plain search
        (40.0, (5.0, 45.0)),  # a bracket that starts at low
    ],
)
def test_bracketed_search_finds_the_plain_vertex_to_the_tolerance(threshold, start):
    plain, s = _plain_and_bracketed(threshold, start)
    assert s.status == plain.status
    assert abs(s.result - plain.result) <= 1.0
    if s.status == STATUS_BRACKETED:
        lo, hi = s.bracket
        assert lo <= threshold < hi and hi - lo <= 1.0
    assert s.history[0][0] == start[0]  # the low end is tried first ...
    if s.history[0][1] and len(s.history) > 1:
        assert s.history[1][0] == start[1]  # ... then the high end
    assert len(s.history) <= s.max_trials


def test_bracketed_search_checks_both_ends_and_widens_towards_the_bounds():
    _, s = _plain_and_bracketed(20.0, (35.0, 45.0))
    # a = 35 falls; then 35 - 10 = 25 falls; then 25 - 20 = 5 survives: bisect [5, 25]
    assert [q for q, _ in s.history[:3]] == [35.0, 25.0, 5.0]
    _, s = _plain_and_bracketed(90.0, (35.0, 45.0))
    # a survives, b = 45 survives; then 45 + 10 = 55, 55 + 20 = 75, 75 + 40 = 115 (falls)
    assert [q for q, _ in s.history[:5]] == [35.0, 45.0, 55.0, 75.0, 115.0]
    # a narrow right guess: 2 ends + log2(10 / 1) midpoints, against 10 for the plain search
    plain, s = _plain_and_bracketed(40.3, (35.0, 45.0))
    assert len(s.history) == 2 + 4 and len(plain.history) == 10


def test_start_bracket_is_checked():
    s = BisectionSearch(low=5.0, high=150.0, tolerance=1.0)
    with pytest.raises(ValueError, match="bisection.start"):
        s.set_start(2.0, 40.0)
    with pytest.raises(ValueError, match="bisection.start"):
        s.set_start(40.0, 40.0)
    s.record(5.0, True)
    with pytest.raises(RuntimeError, match="before the first trial"):
        s.set_start(10.0, 40.0)


def test_direction_waves_and_neighbour_bracket():
    waves = direction_waves([0.0, 90.0, 180.0, 270.0])
    assert waves == {0.0: 0, 90.0: 1, 180.0: 0, 270.0: 1}
    assert set(direction_waves([30.0 * i for i in range(12)]).values()) == {0, 1}
    assert direction_waves([0.0, 90.0]) == {0.0: 0, 90.0: 0}  # too few to bracket
    odd = direction_waves([0.0, 72.0, 144.0, 216.0, 288.0])  # 288 and 0 are both wave 0
    assert [odd[d] for d in (0.0, 72.0, 144.0, 216.0, 288.0)] == [0, 1, 0, 1, 0]
    found = {0.0: 40.0, 180.0: 60.0}
    # nearest on each side of 90: 0 (40) and 180 (60); margin 10 % of 60 = 6 N s
    kw = dict(low=5.0, high=150.0, tolerance=1.0, margin=0.1)
    assert neighbour_bracket(90.0, found, **kw) == pytest.approx((34.0, 66.0))
    # across 0 deg: the neighbours of 330 are 0 and 300
    assert neighbour_bracket(330.0, {0.0: 40.0, 300.0: 20.0}, **kw) == pytest.approx((16.0, 44.0))
    assert neighbour_bracket(90.0, {0.0: 148.0, 180.0: 149.0}, **kw) == pytest.approx(
        (148.0 - 14.9, 150.0)
    )  # clipped to the spec's high end
    assert neighbour_bracket(90.0, {}, **kw) is None
