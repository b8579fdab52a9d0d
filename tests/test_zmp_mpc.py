"""ZMP-tracking MPC [21]: jerk model, KKT of the QP, nominal tracking, saturation, fallback."""

import logging

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator

from diagrams.tocabi_station import tocabi_support_geometry
from systems.footstep_planner import GaitParams
from systems.pattern_generator import WalkingPattern
from systems.zmp_mpc import ZmpMpc, ZmpMpcController, ZmpMpcParams, jerk_model

ZC = 0.886
N, TS = ZmpMpcParams().horizon_samples, 0.02


@pytest.fixture(scope="module")
def pattern():
    core = WalkingPattern(gait=GaitParams(), com_height=ZC)
    return core, core.initial_state()


def setup(pattern, t0):
    """(horizon, reference CoM, reference CoM velocity) at t0."""
    core, st = pattern
    hz = core.horizon(st, t0, tocabi_support_geometry(), N, TS)
    com = core.com_at(st, t0)
    xi = core.evaluate(st, [t0])[1][0]
    return hz, com, core.omega * (xi - com)


def make(footstep_adjustment=True, **kw):
    return ZmpMpc(
        params=ZmpMpcParams(**kw),
        horizon_samples=N,
        sample_time=TS,
        com_height=ZC,
        max_footsteps=3,
        footstep_adjustment=footstep_adjustment,
    )


def test_jerk_model_matches_a_step_by_step_integration():
    rng = np.random.default_rng(0)
    omega = np.sqrt(9.81 / ZC)
    _, _, z_s, z_u = jerk_model(omega, TS, 20)
    s = rng.normal(size=2)
    u = rng.normal(size=20)
    c, v, a = s[0], s[1], u[0]
    z = []
    for k in range(20):  # exact integration of a piecewise-constant jerk, then z = c - a / w^2
        z.append(c - a / omega**2)
        j = u[k + 1] if k + 1 < 20 else 0.0
        c, v, a = c + v * TS + a * TS**2 / 2 + j * TS**3 / 6, v + a * TS + j * TS**2 / 2, a + j * TS
    np.testing.assert_allclose(z_s @ s + z_u @ u, z, atol=1e-12)


@pytest.mark.parametrize("t0", [1.0, 2.5, 3.3, 5.9, 6.4, 14.5])
@pytest.mark.parametrize("w_step, first_zmp_tol", [(1.0, 2e-3), (ZmpMpcParams().w_step, 3e-3)])
def test_no_disturbance_zero_step_adjustment_and_zmp_tracking(pattern, t0, w_step, first_zmp_tol):
    hz, com, vel = setup(pattern, t0)
    plan = make(w_step=w_step).solve(hz, com, vel)
    assert plan.status == 0.0
    # the jerk cost rounds the ZMP reference's kinks (DSP ends) by a few mm, and with a cheap
    # dF (w_f = gamma) a few mm of dF buy a little of that back: no step adjustment beyond
    # 1 cm without a disturbance; with the default w_f = 100 the ZMP takes all of the rounding
    assert np.abs(plan.df).max() < 1e-2
    assert np.abs(plan.zmp - hz.p_ref).max() < 1e-2
    np.testing.assert_allclose(plan.zmp[0], hz.p_ref[0], atol=first_zmp_tol)
    # and the CP follows its reference over the next 0.3 s
    assert np.abs(plan.xi[1:16] - hz.xi_ref[:15]).max() < 5e-3


def kkt_residual(mpc, hz, state, axis, sol, tol=1e-5):
    """Independent KKT check of one axis: constraints rebuilt from the horizon here; the
    active set of ``sol`` gives an equality-constrained QP solved by numpy; multiplier signs."""
    n, m = mpc.n, mpc.m
    q, b = mpc.cost(hz, state, axis)
    rows = [
        (np.hstack([np.eye(n), -hz.s_lower[:, :, axis]]), hz.zmp_lb[:, axis], np.inf),
        (np.hstack([np.eye(n), -hz.s_upper[:, :, axis]]), -np.inf, hz.zmp_ub[:, axis]),
        (np.hstack([np.zeros((m, n)), np.eye(m)]), hz.df_lb[:, axis], hz.df_ub[:, axis]),
    ]
    a = np.vstack([r[0] for r in rows])
    lo = np.concatenate([np.broadcast_to(r[1], len(r[0])) for r in rows])
    hi = np.concatenate([np.broadcast_to(r[2], len(r[0])) for r in rows])
    az = a @ sol
    assert np.all(az >= lo - 1e-6) and np.all(az <= hi + 1e-6)
    at_lo = np.abs(az - lo) < tol
    at_hi = (np.abs(az - hi) < tol) & ~at_lo
    act = at_lo | at_hi
    aa = a[act]
    kkt = np.block([[q, aa.T], [aa, np.zeros((len(aa), len(aa)))]])
    x = np.linalg.lstsq(kkt, np.concatenate([-b, np.where(at_lo, lo, hi)[act]]), rcond=None)[0]
    z_ref, nu = x[: n + m], x[n + m :]
    np.testing.assert_allclose(sol, z_ref, atol=5e-4)
    np.testing.assert_allclose(q @ z_ref + b + aa.T @ nu, 0.0, atol=1e-6)
    pinned = lo[act] == hi[act]
    assert np.all(nu[at_lo[act] & ~pinned] <= 1e-3) and np.all(nu[at_hi[act] & ~pinned] >= -1e-3)
    return int(act.sum())


def test_constrained_solution_meets_kkt(pattern):
    hz, com, vel = setup(pattern, 5.9)
    mpc = make(eps_abs=1e-8, eps_rel=1e-8)
    vel = vel + np.array([-1.0, 0.1])
    plan = mpc.solve(hz, com, vel)
    for axis in range(2):
        sol = np.r_[plan.zmp[:, axis], plan.df[:, axis]]
        active = kkt_residual(mpc, hz, (com[axis], vel[axis]), axis, sol)
        if axis == 0:
            assert active > 3  # really constrained: the ZMP saturates


def test_unconstrained_solution_matches_dense_solve(pattern):
    hz, com, vel = setup(pattern, 5.9)
    hz.zmp_lb[:], hz.zmp_ub[:] = -10.0, 10.0
    hz.df_lb[:2], hz.df_ub[:2] = -10.0, 10.0
    mpc = make(eps_abs=1e-9, eps_rel=1e-9)
    vel = vel + np.array([-0.2, 0.05])
    plan = mpc.solve(hz, com, vel)
    for axis in range(2):
        q, b = mpc.cost(hz, (com[axis], vel[axis]), axis)
        free = np.r_[np.ones(N, bool), hz.df_lb[:, axis] != hz.df_ub[:, axis]]
        z = np.zeros(N + 3)
        z[free] = np.linalg.solve(q[np.ix_(free, free)], -b[free])
        np.testing.assert_allclose(np.r_[plan.zmp[:, axis], plan.df[:, axis]], z, atol=2e-4)


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_large_velocity_error_saturates_zmp_and_moves_next_step(pattern, sign):
    hz, com, vel = setup(pattern, 5.9)
    plan = make().solve(hz, com, vel + np.array([sign * 1.0, 0.0]))
    assert plan.status == 0.0
    bound = hz.zmp_lb[0, 0] if sign < 0 else hz.zmp_ub[0, 0]
    assert plan.zmp[0, 0] == pytest.approx(bound, abs=1e-4)
    assert sign * plan.df[0, 0] > 0.03
    assert abs(plan.df[0, 1]) < 0.01
    assert sign * (plan.xi_T[0] - hz.xi_ref[0, 0]) > 0.1  # predicted CP at the SSP end
    off = make(footstep_adjustment=False).solve(hz, com, vel + [sign * 1.0, 0.0])
    np.testing.assert_allclose(off.df, 0.0, atol=1e-9)


def test_failed_solve_keeps_previous_plan_shifted(pattern, caplog):
    hz, com, vel = setup(pattern, 5.9)
    vel = vel + np.array([-1.0, 0.0])
    good = make().solve(hz, com, vel)
    bad = make(max_iter=10, eps_abs=1e-12, eps_rel=1e-12)
    bad.options.SetOption(bad.solver.solver_id(), "polishing", 0)
    with caplog.at_level(logging.WARNING, logger="systems.zmp_mpc"):
        plan = bad.solve(hz, com, vel, previous=good)
    assert plan.status == 1.0
    np.testing.assert_allclose(plan.zmp[:-1], good.zmp[1:])
    assert "keeping the previous plan" in caplog.text


def test_leaf_system_outputs(pattern):
    hz, com, vel = setup(pattern, 5.9)
    hz.t_ssp_end -= hz.t0
    hz.t0 = 0.0
    ctrl = ZmpMpcController(
        params=ZmpMpcParams(), horizon_samples=N, sample_time=TS, com_height=ZC, max_footsteps=3
    )
    sim = Simulator(ctrl)
    ctx = sim.get_mutable_context()
    ctrl.GetInputPort("com").FixValue(ctx, com)
    ctrl.GetInputPort("com_velocity").FixValue(ctx, vel + np.array([-1.0, 0.0]))
    ctrl.GetInputPort("horizon").FixValue(ctx, AbstractValue.Make(hz))
    sim.AdvanceTo(0.001)
    assert ctrl.GetOutputPort("desired_zmp").Eval(ctx)[0] == pytest.approx(hz.zmp_lb[0, 0], 1e-4)
    assert ctrl.GetOutputPort("footstep_displacement").Eval(ctx)[0] < -0.03
    assert ctrl.GetOutputPort("mpc_status").Eval(ctx)[0] == 0.0
    assert ctrl.GetOutputPort("cp_end_of_ssp").Eval(ctx)[0] < hz.xi_ref[0, 0] - 0.1
    stats = ctrl.GetOutputPort("solver_stats").Eval(ctx)  # one solve, at t = 0
    assert stats.shape == (4,) and np.all(stats > 0.0)


def test_bad_weight_is_refused():
    with pytest.raises(ValueError, match="zmp_mpc.w_jerk"):
        ZmpMpcParams(w_jerk=0.0).validate()
