"""Walks that start on the right foot (``gait.first_support: right``) mirror the left-first ones.

The LIPM loop is symmetric about the sagittal plane, so the right-first walk in place is the
left-first one mirrored (y -> -y, left <-> right) to round-off. The whole body walks in place
right-first and lands every foot on its F_des, as the left-first walk does (a short form of 4
steps unless CPSTEP_FULL=1, as in tests/test_walking.py).
"""

import numpy as np
import pytest

from diagrams.lipm_walking import LipmScenario, simulate_lipm
from diagrams.walking import build_walking_simulation, simulate_walking
from diagrams.walking_report import measured_feet, summarise
from diagrams.walking_scenario import WalkingScenario
from systems.gait_phase import LEFT, RIGHT, SSP_FLAG, SSP_INDEX, SUPPORT_SIDE

# log key -> (columns equal in the mirror, columns negated in the mirror)
MIRRORED = {
    "com": ([0], [1]),
    "capture_point": ([0], [1]),
    "zmp": ([0], [1]),
    "cp_reference": ([0], [1]),
    "zmp_reference": ([0], [1]),
    "desired_zmp": ([0], [1]),
    "footstep_displacement": ([0], [1]),
    "cp_end_of_ssp": ([0], [1]),
    "step_update": ([0, 2], [1]),
    "optimal_step": ([0, 2, 3], [1, 4]),
    "dsp_time": ([0], []),
}


def _lipm_walk(first_support: str):
    s = LipmScenario()
    s.gait.n_steps = 3
    s.gait.t_init = 1.2  # a shorter standing start: the gait clock only moves
    s.gait.first_support = first_support
    return simulate_lipm(s)


@pytest.mark.slow
def test_lipm_right_first_walk_in_place_is_the_mirrored_left_first_one():
    left, right = _lipm_walk("left"), _lipm_walk("right")
    assert left.survived and right.survived
    a, b = left.log, right.log
    np.testing.assert_array_equal(a["time"], b["time"])
    # the same phases, on the other foot: SSP 1 is right support
    cols = [SSP_FLAG, SSP_INDEX]
    np.testing.assert_array_equal(a["gait_phase"][:, cols], b["gait_phase"][:, cols])
    np.testing.assert_array_equal(
        a["gait_phase"][:, SUPPORT_SIDE], -b["gait_phase"][:, SUPPORT_SIDE]
    )
    ssp1 = a["gait_phase"][:, SSP_INDEX] == 1
    assert np.all(b["gait_phase"][ssp1, SUPPORT_SIDE] == RIGHT)
    assert np.all(a["gait_phase"][ssp1, SUPPORT_SIDE] == LEFT)
    for key, (same, negated) in MIRRORED.items():
        np.testing.assert_allclose(b[key][:, same], a[key][:, same], atol=1e-9, err_msg=key)
        np.testing.assert_allclose(b[key][:, negated], -a[key][:, negated], atol=1e-9, err_msg=key)
    # feet (left x, y, right x, y): swapped and mirrored; the support box mirrored
    feet_a, feet_b = a["foot_positions"], b["foot_positions"]
    np.testing.assert_allclose(feet_b[:, [2, 3, 0, 1]] * [1, -1, 1, -1], feet_a, atol=1e-9)
    poly_a, poly_b = a["support_polygon"], b["support_polygon"]  # x_min, x_max, y_min, y_max
    np.testing.assert_allclose(poly_b[:, [0, 1]], poly_a[:, [0, 1]], atol=1e-9)
    np.testing.assert_allclose(poly_b[:, [3, 2]], -poly_a[:, [2, 3]], atol=1e-9)
    # and it is a walk: the ZMP reference did go over to each foot
    assert np.abs(a["zmp_reference"][:, 1]).max() > 0.1


def _whole_body_scenario(full: bool) -> WalkingScenario:
    s = WalkingScenario(name="test_first_support")
    s.recording.enabled = False
    s.gait.first_support = "right"
    s.gait.n_steps = 14 if full else 4
    if not full:  # a shorter standing start: the gait clock only moves
        s.gait.t_init = 1.2
        s.gait.t_init_shift = 0.9
    s.stand_after_walk = 0.5
    return s


@pytest.mark.slow
def test_whole_body_walks_in_place_right_first_and_lands_on_the_plan(full_run):
    s = _whole_body_scenario(full_run)
    outcome, log, _ = simulate_walking(build_walking_simulation(scenario=s))
    assert outcome.survived, str(outcome)
    feet = measured_feet(log)
    summary = summarise(log, feet)
    rows = summary["landings"]
    assert len(rows) == s.gait.n_steps
    # SSP 1 is right support: the left foot swings first, then the feet alternate
    assert [r["side"] for r in rows] == ["left", "right"] * (s.gait.n_steps // 2)
    for r in rows:
        # within 1 cm of F_des (the left-first walk: <= 3.6 mm), flat and on the ground
        assert r["position_error"] < 0.01, r
        assert r["orientation_error"] < 0.02, r
        assert abs(r["height"]) < 0.005, r
        assert abs(r["measured"][1]) == pytest.approx(s.gait.foot_y, abs=0.01), r  # in place
    # in SSP 1 the (measured) left foot lifts and the right one stays on the ground
    ssp1 = (log["gait_phase"][:, SSP_FLAG] > 0.5) & (log["gait_phase"][:, SSP_INDEX] == 1)
    assert feet["left"][ssp1, 2].max() > 0.04
    assert np.abs(feet["right"][ssp1, 2]).max() < 0.005
    err = np.abs(log["capture_point"] - log["cp_reference"]).max(axis=0)
    assert np.all(err < 0.05), err
