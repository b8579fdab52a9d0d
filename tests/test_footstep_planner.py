"""Footstep planner: the paper's walk in place, timing, push instants, bad input."""

import numpy as np
import pytest

from systems.footstep_planner import LEFT, GaitParams, plan_footsteps, push_start_time


def test_walk_in_place_schedule():
    g = GaitParams()
    s = plan_footsteps(g)
    assert s.n_steps == 14
    # odd SSPs (index 0, 2, ...) are left support, feet at +-0.1225 m, in place
    assert np.all(s.support_side[0::2] == LEFT) and np.all(s.support_side[1::2] == -LEFT)
    np.testing.assert_allclose(np.abs(s.support_pos[:, 1]), 0.1225)
    np.testing.assert_allclose(s.landing_pos[:, 0], 0.0)
    np.testing.assert_allclose(s.landing_pos[:, 1], -s.support_pos[:, 1])
    np.testing.assert_allclose(np.diff(s.ssp_start_times()), 0.9)
    assert s.ssp_start_time(1) == pytest.approx(g.t_init)
    assert s.end_time() == pytest.approx(g.t_init + 13 * 0.9 + 0.6 + g.t_final)
    # the paper's Fig. 3(a) push: SSP 5, 70 % of the swing left, at 5.9 s
    assert push_start_time(g, ssp_index=5, fraction_left=0.7) == pytest.approx(5.9)


@pytest.mark.parametrize("velocity_y", [0.0, 0.05])
def test_right_first_schedule_is_the_mirrored_left_first_one(velocity_y):
    left = plan_footsteps(GaitParams(n_steps=6, velocity_y=velocity_y))
    right = plan_footsteps(GaitParams(n_steps=6, velocity_y=-velocity_y, first_support="right"))
    np.testing.assert_array_equal(right.support_side, -left.support_side)
    assert right.support_side[0] == -LEFT  # SSP 1: the right foot supports
    mirror = np.array([1.0, -1.0])
    for name in ("support_pos", "landing_pos", "lift_pos"):
        np.testing.assert_allclose(getattr(right, name), getattr(left, name) * mirror, atol=1e-15)
    np.testing.assert_array_equal(right.ssp_start_times(), left.ssp_start_times())


def test_walking_forward_advances_with_target_velocity():
    g = GaitParams(velocity_x=0.1, n_steps=10)
    s = plan_footsteps(g)
    period = g.t_ssp + g.t_dsp
    np.testing.assert_allclose(s.landing_pos[:-1, 0], 0.1 * period * np.arange(1, 10))
    # the last step lands beside the support foot
    assert s.landing_pos[-1, 0] == pytest.approx(s.support_pos[-1, 0])


@pytest.mark.parametrize(
    "field, value",
    [
        ("t_ssp", -0.6),
        ("t_dsp", 0.0),
        ("foot_y", -0.1),
        ("first_support", "middle"),
        ("t_init_shift", 5.0),
    ],
)
def test_bad_gait_values_name_the_field(field, value):
    g = GaitParams(**{field: value})
    with pytest.raises(ValueError, match=f"gait.{field}"):
        plan_footsteps(g)
