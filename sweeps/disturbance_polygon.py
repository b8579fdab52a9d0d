"""Disturbance polygons (paper Sec. VI-B, Fig. 3(b) and 4(b)): the maths.

A disturbance polygon (DP) is drawn from the largest impulse [N s] that the robot survives
for each push direction theta (paper convention, 90 deg = push from back to front, +x:
F_x = F sin(theta), F_y = -F cos(theta)). Its vertices are r_i (sin theta_i, -cos theta_i)
with r_i the largest survived impulse at theta_i; its area [(N s)^2] is the shoelace area.

This module holds what does not depend on how trials are run:

- :class:`SweepCase`: one push timing (SSP k, fraction p of the nominal SSP left, optional
  nominal DSP time for Fig. 4(b)).
- :class:`BisectionSearch`: a replayable state machine that finds the largest survived
  impulse at one direction by bisection to a tolerance (1 N s in the paper), starting from a
  low, survivable impulse and an upper bound, or from a verified narrower bracket; the edge
  cases (not even the lowest survived,
  the highest survived) end the search with an explicit status.
- :func:`bisect_threshold`: the same, driven by a survival function (for direct use).
- :func:`polygon_vertices`, :func:`polygon_area`: vertices and shoelace area.
- :func:`direction_waves`, :func:`neighbour_bracket`: the order of the searches of one
  (method, case) and the start bracket of a search from its neighbours' vertices.
- :class:`SweepSpec` (methods x cases x directions, bracket, tolerance, neighbour brackets,
  early stop) and
  :class:`SweepOutcome` (the searches of a sweep: polygons, areas, CSV of vertices, plot).

The plot is :func:`sweeps.plots.plot_disturbance_polygons`. Execution (process pool, Dask,
progress bar) is in :mod:`sweeps.runner`, the CSV cache with resume in :mod:`sweeps.csv_cache`,
the simulator backends in :mod:`sweeps.backends` and :mod:`sweeps.wholebody`.
"""

import csv
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from systems.validation import require_finite, require_in_range, require_positive

# Push directions of the paper: every 30 deg.
PAPER_DIRECTIONS_DEG = tuple(float(d) for d in range(0, 360, 30))

# Status of a finished bisection.
STATUS_BRACKETED = "bracketed"  # threshold found within tolerance
STATUS_BELOW_LOWEST = "below_lowest"  # not even the lowest impulse survived: vertex 0
STATUS_AT_UPPER_BOUND = "at_upper_bound"  # the upper bound survived: vertex = bound (a floor)


@dataclass(frozen=True)
class SweepCase:
    """One push timing of the sweep: Push(ssp_index, fraction_left) in the walk in place."""

    name: str = "p70"  # label in CSV and plots
    fraction_left: float = 0.7  # p: fraction of the nominal SSP left at push start [-]
    ssp_index: int = 5  # k: SSP of the push (5 = left support, the paper's case) [-]
    t_dsp: float | None = None  # nominal DSP time for this case [s]; None = the scenario's

    def validate(self, prefix: str = "case") -> None:
        if not self.name or "," in self.name:
            raise ValueError(f"{prefix}.name = {self.name!r}: non-empty, without commas")
        require_in_range(f"{prefix}.fraction_left", self.fraction_left, 0.0, 1.0)
        if int(self.ssp_index) != self.ssp_index or self.ssp_index < 1:
            raise ValueError(f"{prefix}.ssp_index = {self.ssp_index!r}: integer >= 1")
        if self.t_dsp is not None:
            require_positive(f"{prefix}.t_dsp", self.t_dsp, unit="s")


# The paper's three cases of Fig. 3(b): 70 %, 50 % and 30 % of the SSP left, SSP 5.
PAPER_CASES = (
    SweepCase(name="p70", fraction_left=0.7),
    SweepCase(name="p50", fraction_left=0.5),
    SweepCase(name="p30", fraction_left=0.3),
)


def check_directions(name: str, directions_deg: Sequence[float]) -> tuple[float, ...]:
    """The directions [deg] as floats; ValueError naming ``name`` unless they are finite
    numbers, at least one, no two the same direction (modulo 360 deg)."""
    if len(directions_deg) == 0:
        raise ValueError(f"{name}: give at least one direction [deg]")
    out, seen = [], {}
    for d in directions_deg:
        try:
            value = float(d)
        except (TypeError, ValueError):
            raise ValueError(f"{name}: {d!r} is not a direction: numbers in deg") from None
        if not math.isfinite(value):
            raise ValueError(f"{name}: {d!r} is not a direction: finite numbers in deg")
        key = impulse_key(value % 360.0) % 360.0
        if key in seen:
            raise ValueError(
                f"{name}: {seen[key]:g} and {value:g} deg are the same direction "
                "(each direction once, modulo 360 deg)"
            )
        seen[key] = value
        out.append(value)
    return tuple(out)


def push_force_components(direction_deg: float, magnitude: float) -> tuple[float, float]:
    """(F_x, F_y) [N] of a push of ``magnitude`` at ``direction_deg`` (paper convention)."""
    th = math.radians(direction_deg)
    return magnitude * math.sin(th), -magnitude * math.cos(th)


def impulse_key(impulse: float) -> float:
    """Key under which a trial's impulse is stored and looked up (CSV round trip)."""
    return round(float(impulse), 9)


class BisectionSearch:
    """Largest survived impulse at one direction, found by bisection (a state machine).

    Call :meth:`next_query` for the impulse to try (None when done) and :meth:`record` with
    its outcome. The sequence of queries depends only on the outcomes (and the start bracket),
    so a search can be replayed from stored results (resume) and several searches can run side
    by side.

    Order: ``low`` first (must survive; if not, status ``below_lowest`` and the result is 0),
    then ``high`` (if it survives, status ``at_upper_bound`` and the result is ``high``, a
    lower bound on the true threshold), then midpoints until hi - lo <= ``tolerance``; the
    result is lo, the largest impulse that survived (the threshold lies in [lo, hi)).
    Survival is assumed monotone in the impulse.

    With a start bracket (:meth:`set_start`, before the first trial: ``low <= a < b <=
    high``, e.g. from the neighbouring directions' vertices) the search tries ``a`` instead of
    ``low`` and ``b`` instead of ``high``, and checks both ends: if ``a`` falls it widens
    downwards (a - w, then steps doubling, w = b - a, down to ``low``: ``below_lowest`` if
    that falls), if ``b`` survives it widens upwards the same way up to ``high``
    (``at_upper_bound`` if that survives). It then bisects as above, so for a monotone
    survival its result is within ``tolerance`` of the plain search's.
    """

    def __init__(self, *, low: float, high: float, tolerance: float = 1.0):
        require_finite("bisection.low", low)
        require_positive("bisection.low", low, unit="N s")
        require_finite("bisection.high", high)
        if not high > low:
            raise ValueError(f"bisection.high = {high:g}: must be > low = {low:g} N s")
        require_positive("bisection.tolerance", tolerance, unit="N s")
        self.low = float(low)
        self.high = float(high)
        self.tolerance = float(tolerance)
        self.start: tuple[float, float] = (self.low, self.high)  # first two ends tried [N s]
        self._lo: float | None = None  # largest survived so far
        self._hi: float | None = None  # smallest failed so far
        self.status: str | None = None
        self.history: list[tuple[float, bool]] = []

    def set_start(self, a: float, b: float) -> None:
        """Start from the bracket [a, b] [N s] instead of [low, high] (before any trial)."""
        if self.history:
            raise RuntimeError("bisection: the start bracket is set before the first trial")
        require_finite("bisection.start", (a, b))
        if not (self.low <= a < b <= self.high):
            raise ValueError(
                f"bisection.start = ({a:g}, {b:g}) N s: must satisfy low = {self.low:g} <= a "
                f"< b <= high = {self.high:g}"
            )
        self.start = (float(a), float(b))

    @staticmethod
    def max_trials_for(low: float, high: float, tolerance: float) -> int:
        """Upper bound on the number of trials of one search from [low, high]."""
        span = (high - low) / tolerance
        return 2 + (math.ceil(math.log2(span)) if span > 1.0 else 0)

    @property
    def max_trials(self) -> int:
        """Upper bound on the number of trials of this search (its start bracket included)."""
        a, b = self.start
        if (a, b) == (self.low, self.high):
            return self.max_trials_for(self.low, self.high, self.tolerance)
        widen = math.ceil(math.log2(max(a - self.low, self.high - b) / (b - a) + 1.0)) + 1
        return widen + self.max_trials_for(self.low, self.high, self.tolerance)

    @property
    def done(self) -> bool:
        return self.status is not None

    @property
    def result(self) -> float:
        """Largest survived impulse [N s] (0 if not even ``low`` survived)."""
        if not self.done:
            raise RuntimeError("bisection not finished")
        return 0.0 if self.status == STATUS_BELOW_LOWEST else float(self._lo)

    @property
    def bracket(self) -> tuple[float | None, float | None]:
        """(largest survived, smallest failed) so far."""
        return self._lo, self._hi

    def next_query(self) -> float | None:
        """Impulse [N s] to try next, or None when the search is finished."""
        if self.done:
            return None
        a, b = self.start
        width = b - a
        n = len(self.history)
        if self._lo is None and self._hi is None:
            return a
        if self._lo is None:  # every trial so far fell: widen down from the last one
            return max(self.low, self._hi - width * 2.0 ** (n - 1))
        if self._hi is None:  # every trial so far survived: b, then widen up
            return b if n == 1 else min(self.high, self._lo + width * 2.0 ** (n - 2))
        return 0.5 * (self._lo + self._hi)

    def record(self, impulse: float, survived: bool) -> None:
        """Record the outcome of the trial at the impulse :meth:`next_query` returned."""
        expected = self.next_query()
        if expected is None or impulse_key(impulse) != impulse_key(expected):
            raise ValueError(f"bisection: got a result for {impulse!r}, expected {expected!r}")
        q = float(expected)
        self.history.append((q, bool(survived)))
        if survived:
            self._lo = q
            if self._hi is None and q >= self.high:
                self.status = STATUS_AT_UPPER_BOUND
                return
        else:
            self._hi = q
            if self._lo is None and q <= self.low:
                self.status = STATUS_BELOW_LOWEST
                return
        if self._lo is not None and self._hi is not None and self._hi - self._lo <= self.tolerance:
            self.status = STATUS_BRACKETED


def direction_waves(directions_deg: Sequence[float]) -> dict[float, int]:
    """{direction: wave} for neighbour brackets: sorted by angle, every other direction is in
    wave 0 (plain bisection), the others in wave 1 (bracket from the two wave-0 neighbours,
    which are done first). Fewer than 3 directions: all in wave 0."""
    dirs = sorted((float(d) for d in directions_deg), key=lambda d: d % 360.0)
    if len(dirs) < 3:
        return dict.fromkeys(dirs, 0)
    return {d: i % 2 for i, d in enumerate(dirs)}


def neighbour_bracket(
    direction_deg: float,
    found: dict[float, float],
    *,
    low: float,
    high: float,
    tolerance: float,
    margin: float,
) -> tuple[float, float] | None:
    """Start bracket [N s] of the search at ``direction_deg`` from the vertices ``found``
    ({direction: largest survived impulse}) of the nearest directions on either side:
    [min - m, max + m] with m = max(tolerance, margin * max), clipped to [low, high].
    None if nothing is found or the bracket is empty after clipping."""
    if not found:
        return None
    here = float(direction_deg) % 360.0

    def ccw(d):  # angle from here to d, counter-clockwise, in (0, 360]
        return (d % 360.0 - here) % 360.0 or 360.0

    after = min(found, key=ccw)
    before = max(found, key=ccw)
    radii = (found[after], found[before])
    m = max(tolerance, margin * max(radii))
    a = min(max(min(radii) - m, low), high)
    b = min(max(max(radii) + m, low), high)
    return (a, b) if b > a else None


def bisect_threshold(
    survives: Callable[[float], bool], *, low: float, high: float, tolerance: float = 1.0
) -> BisectionSearch:
    """Run a :class:`BisectionSearch` on ``survives(impulse) -> bool``; return it (finished)."""
    search = BisectionSearch(low=low, high=high, tolerance=tolerance)
    while (impulse := search.next_query()) is not None:
        search.record(impulse, bool(survives(impulse)))
    return search


def polygon_vertices(directions_deg: Sequence[float], radii: Sequence[float]) -> np.ndarray:
    """Vertices (n, 2) [N s] in world (x, y), sorted by direction: r (sin th, -cos th)."""
    th = np.radians(np.asarray(directions_deg, dtype=float))
    r = np.asarray(radii, dtype=float)
    if th.shape != r.shape or th.ndim != 1:
        raise ValueError("polygon: directions and radii must be 1-D of the same length")
    if not (np.all(np.isfinite(th)) and np.all(np.isfinite(r))) or np.any(r < 0):
        raise ValueError("polygon: directions must be finite and radii finite and >= 0")
    order = np.argsort(np.mod(th, 2.0 * math.pi), kind="stable")
    th, r = th[order], r[order]
    return np.column_stack([r * np.sin(th), -r * np.cos(th)])


def polygon_area(directions_deg: Sequence[float], radii: Sequence[float]) -> float:
    """Shoelace area [(N s)^2] of the polygon with vertex r_i at direction theta_i."""
    v = polygon_vertices(directions_deg, radii)
    if len(v) < 3:
        return 0.0
    x, y = v[:, 0], v[:, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep: methods x cases x directions, each a bisection on the impulse."""

    methods: tuple[str, ...] = ("proposed",)
    cases: tuple[SweepCase, ...] = (SweepCase(),)
    directions_deg: tuple[float, ...] = PAPER_DIRECTIONS_DEG
    impulse_low: float = 5.0  # [N s] low end, expected to be survived
    impulse_high: float = 150.0  # [N s] upper bound of the bracket
    tolerance: float = 1.0  # [N s] bisection ends when hi - lo <= this (paper: 1 N s)
    # every other direction starts from a bracket around its two neighbours' vertices
    # (direction_waves, neighbour_bracket); False: every search from [impulse_low, high]
    neighbour_brackets: bool = True
    # margin of that bracket on each side, as a fraction of the larger neighbour vertex (at
    # least one tolerance) [-]
    bracket_margin: float = 0.1
    # end trials early once the robot has recovered (sweeps.early_stop): True, False, or None
    # for the backend's default (on only where the criterion was validated)
    early_stop: bool | None = None

    def validate(self, prefix: str = "sweep") -> None:
        if not self.methods or not self.cases or not self.directions_deg:
            raise ValueError(f"{prefix}: methods, cases and directions_deg must be non-empty")
        check_directions(f"{prefix}.directions_deg", self.directions_deg)
        if len(set(self.methods)) != len(self.methods):
            raise ValueError(f"{prefix}.methods = {list(self.methods)}: each method once")
        for i, case in enumerate(self.cases):
            case.validate(f"{prefix}.cases[{i}]")
        if len({c.name for c in self.cases}) != len(self.cases):
            raise ValueError(f"{prefix}.cases: names must be unique")
        BisectionSearch(low=self.impulse_low, high=self.impulse_high, tolerance=self.tolerance)
        if not isinstance(self.neighbour_brackets, bool):
            raise ValueError(f"{prefix}.neighbour_brackets = {self.neighbour_brackets!r}: a bool")
        require_in_range(f"{prefix}.bracket_margin", self.bracket_margin, 0.0, 10.0)
        if self.early_stop is not None and not isinstance(self.early_stop, bool):
            raise ValueError(
                f"{prefix}.early_stop = {self.early_stop!r}: True, False or None (the backend's "
                "default)"
            )

    def search_keys(self):
        return [
            (m, c, float(d)) for m in self.methods for c in self.cases for d in self.directions_deg
        ]


@dataclass
class SweepOutcome:
    """Searches of a sweep (finished or not) and counts."""

    spec: SweepSpec
    searches: dict
    trials_run: int = 0
    trials_replayed: int = 0
    rows_stale: int = 0  # CSV rows not replayed: other code or configuration
    wall_time: float = 0.0

    @property
    def complete(self) -> bool:
        return all(s.done for s in self.searches.values())

    def polygons(self) -> dict:
        """{case name: {method: (directions, max impulses)}} of the finished searches."""
        out: dict = {}
        for case in self.spec.cases:
            for method in self.spec.methods:
                dirs, radii = [], []
                for d in self.spec.directions_deg:
                    s = self.searches[(method, case, float(d))]
                    if s.done:
                        dirs.append(float(d))
                        radii.append(s.result)
                if len(dirs) == len(self.spec.directions_deg):
                    out.setdefault(case.name, {})[method] = (dirs, radii)
        return out

    def areas(self) -> dict:
        """{(method, case name): DP area [(N s)^2]} of the complete polygons."""
        return {
            (m, c): polygon_area(d, r)
            for c, per in self.polygons().items()
            for m, (d, r) in per.items()
        }

    def write_polygons_csv(self, path) -> None:
        """One row per (method, case, direction): max impulse, status; and the DP area."""
        areas = self.areas()
        with Path(path).open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["method", "case", "direction_deg", "max_impulse_Ns", "status", "area"])
            for (method, case, d), s in self.searches.items():
                area = areas.get((method, case.name), math.nan)
                res = s.result if s.done else math.nan
                w.writerow([method, case.name, d, res, s.status or "unfinished", area])

    def plot(self, path) -> None:
        from sweeps.plots import plot_disturbance_polygons

        plot_disturbance_polygons(self.polygons(), path)
