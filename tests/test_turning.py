"""Turning: footholds with yaw (footstep planner), and the ZMP and step bounds in the support
foot's axes (pattern generator's horizon, CP-MPC, stepping controller of eq. (7))."""

import math

import numpy as np
import pytest

from diagrams.tocabi_station import tocabi_support_geometry
from systems.cp_mpc import CpMpc, CpMpcParams
from systems.footstep_planner import GaitParams, plan_footsteps
from systems.mpc_horizon import to_axes, to_world
from systems.pattern_generator import WalkingPattern
from systems.step_adjustment import SteppingCore, SteppingParams

ZC = 0.89
GEOM = tocabi_support_geometry()
PERIOD = 0.9


def test_turning_in_place_puts_every_foot_beside_the_turned_body():
    g = GaitParams(n_steps=8, yaw_rate=0.1 / PERIOD)
    s = plan_footsteps(g)
    k = np.arange(1, g.n_steps + 1)
    expected = 0.1 * k
    expected[-1] = expected[-2]  # the last step lands beside the support foot, as turned
    np.testing.assert_allclose(s.landing_yaw, expected, atol=1e-12)
    np.testing.assert_allclose(s.support_yaw[1:], s.landing_yaw[:-1], atol=0)
    for pos, yaw, side in zip(s.landing_pos, s.landing_yaw, -s.support_side, strict=True):
        # in the landing's own axes the foot is foot_y to its side of the body point (0, 0)
        np.testing.assert_allclose(to_axes(yaw, pos), [0.0, side * g.foot_y], atol=1e-12)
    assert s.final_yaw() == pytest.approx(0.7, abs=1e-12)


def test_walking_an_arc_moves_along_the_heading():
    g = GaitParams(n_steps=6, velocity_x=0.1 / PERIOD, yaw_rate=0.1 / PERIOD)
    s = plan_footsteps(g)
    mids = 0.5 * (s.support_pos + s.landing_pos)  # body point between the feet after each step
    steps = np.diff(np.vstack([[0.0, 0.0], mids]), axis=0)
    heading = np.arctan2(steps[1:-1, 1], steps[1:-1, 0])
    assert np.all(np.diff(heading) > 0.05)  # it turns left as it goes
    assert np.all(np.linalg.norm(steps[1:-1], axis=1) == pytest.approx(0.1, abs=0.02))


@pytest.mark.parametrize("yaw", [0.05, 0.1, 0.2, -0.2])
def test_foot_box_in_turned_axes_lies_inside_the_foot(yaw):
    """The ZMP box of a foot turned by ``yaw`` from the horizon's axes: every corner, taken
    into the foot's axes, is inside the foot's own box, and little of it is lost."""
    lo0, hi0 = GEOM.foot_box(np.zeros(2))
    lo, hi = GEOM.foot_box(np.zeros(2), yaw=yaw)
    for corner in ([lo[0], lo[1]], [lo[0], hi[1]], [hi[0], lo[1]], [hi[0], hi[1]]):
        in_foot = to_axes(yaw, corner)
        assert np.all(in_foot >= lo0 - 1e-12) and np.all(in_foot <= hi0 + 1e-12), corner
    area, area0 = np.prod(hi - lo), np.prod(hi0 - lo0)
    assert area >= (1.0 - 3.0 * abs(yaw)) * area0


def _turned(core: WalkingPattern, theta: float):
    """The pattern's initial state with the whole plan turned by theta about the origin."""
    st = core.initial_state()
    st.nominal = st.nominal.copy()  # the core's plan stays as it is
    for s in (st.schedule, st.nominal):
        for name in ("support_pos", "landing_pos", "lift_pos"):
            setattr(s, name, to_world(theta, getattr(s, name)))
        for name in ("support_yaw", "landing_yaw", "lift_yaw"):
            setattr(s, name, getattr(s, name) + theta)
        s.initial_left, s.initial_right = (
            to_world(theta, s.initial_left),
            to_world(theta, s.initial_right),
        )
    st.com = to_world(theta, st.com)
    st.schedule_changed()
    return st


@pytest.mark.parametrize("t0", [3.0, 4.1, 4.35])  # SSP 2, SSP 3, the DSP after it
def test_mpc_and_stepping_turn_with_the_plan(t0):
    """A forward walk and the same walk turned by 0.7 rad: the CP-MPC's and the stepping
    controller's answers to a pushed CP (turned with it) are the same answers, turned."""
    theta = 0.7
    core = WalkingPattern(gait=GaitParams(velocity_x=0.1 / PERIOD), com_height=ZC)
    straight, turned = core.initial_state(), _turned(core, theta)
    mpc = CpMpc(params=CpMpcParams(), com_height=ZC, max_footsteps=GEOM.max_footsteps)
    push = np.array([0.06, -0.04])  # the CP pushed off its reference
    results = []
    for st, yaw in ((straight, 0.0), (turned, theta)):
        hz = core.horizon(st, t0, GEOM, 75, 0.02)
        assert hz.yaw == pytest.approx(yaw)
        cp = core.evaluate(st, [t0])[1][0] + to_world(yaw, push)
        plan = mpc.solve(hz, cp)
        world = [to_world(plan.yaw, v) for v in (plan.zmp[0], plan.df[0], plan.xi_T)]
        stepping = SteppingCore(
            params=SteppingParams(), omega=core.omega, nominal_ssp_time=core.gait.t_ssp
        )
        x = stepping.update(
            stepping.initial_state(),
            capture_point=cp,
            gait_phase=core.gait_phase(st, t0),
            step_displacement=world[1],
            cp_end_of_ssp=world[2],
        )
        results.append((world, x))
    (w0, x0), (w1, x1) = results
    for a, b in zip(w0, w1, strict=True):
        np.testing.assert_allclose(to_world(theta, a), b, atol=1e-6)
    for rows in ((0, 2), (3, 5), (6, 8)):  # F_des, F_opt, b: turned; times equal
        np.testing.assert_allclose(to_world(theta, x0[slice(*rows)]), x1[slice(*rows)], atol=1e-6)
    np.testing.assert_allclose(x0[[2, 5]], x1[[2, 5]], atol=1e-6)
    assert math.isfinite(x1[0])
