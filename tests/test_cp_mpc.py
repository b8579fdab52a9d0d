"""CP-MPC, eq. (4)-(6): nominal tracking, saturation and stepping, KKT, fallback."""

import importlib.util
import logging
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator

from diagrams.lipm_walking import load_lipm_scenario
from diagrams.tocabi_station import tocabi_support_geometry
from systems.cp_mpc import CpMpc, CpMpcController, CpMpcParams
from systems.footstep_planner import GaitParams
from systems.pattern_generator import WalkingPattern

ZC = 0.89
GEOM = tocabi_support_geometry()


@pytest.fixture(scope="module")
def pattern():
    core = WalkingPattern(gait=GaitParams(), com_height=ZC)
    return core, core.initial_state()


def horizon(pattern, t0):
    core, st = pattern
    return core.horizon(st, t0, GEOM, 75, 0.02), core.evaluate(st, [t0])[1][0]


def make_mpc(footstep_adjustment=True, **kw):
    return CpMpc(
        params=CpMpcParams(**kw),
        com_height=ZC,
        max_footsteps=GEOM.max_footsteps,
        footstep_adjustment=footstep_adjustment,
    )


@pytest.mark.parametrize("t0", [1.0, 2.5, 3.3, 5.9, 6.4, 14.5])
def test_no_disturbance_zero_step_adjustment_and_tracking(pattern, t0):
    hz, xi_ref0 = horizon(pattern, t0)
    plan = make_mpc().solve(hz, xi_ref0)
    assert plan.status == 0.0
    assert np.abs(plan.df).max() < 1e-4
    assert np.abs(plan.xi[1:] - hz.xi_ref).max() < 2e-3
    np.testing.assert_allclose(plan.zmp[0], hz.p_ref[0], atol=2e-3)


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_large_cp_error_saturates_zmp_and_moves_next_step(pattern, sign):
    """A push in x (CP 0.15 m off): P_0 on its bound, dF_1 in the push's direction."""
    hz, xi_ref0 = horizon(pattern, 5.9)
    plan = make_mpc().solve(hz, xi_ref0 + np.array([sign * 0.15, 0.0]))
    assert plan.status == 0.0
    bound = hz.zmp_lb[0, 0] if sign < 0 else hz.zmp_ub[0, 0]
    assert plan.zmp[0, 0] == pytest.approx(bound, abs=1e-4)
    assert sign * plan.df[0, 0] > 0.03
    assert abs(plan.df[0, 1]) < 0.01
    # with footstep adjustment off the same error leaves dF at the plan (0)
    off = make_mpc(footstep_adjustment=False).solve(hz, xi_ref0 + [sign * 0.15, 0.0])
    np.testing.assert_allclose(off.df, 0.0, atol=1e-9)


def kkt_check(mpc, hz, xi0, p_last, axis, z, tol=1e-5):
    """Independent check: from the active set of z, solve the equality-constrained QP with numpy
    and verify z, primal feasibility and the multiplier signs (dual feasibility)."""
    n, m = mpc.n, mpc.m
    q = mpc.hessian
    b = mpc.linear_cost(hz, xi0, p_last, axis)
    eye, inf = np.eye(n), np.full(n, np.inf)
    a = np.vstack(
        [
            np.hstack([eye, -hz.s_lower[:, :, axis]]),
            np.hstack([eye, -hz.s_upper[:, :, axis]]),
            np.hstack([np.zeros((m, n)), np.eye(m)]),
        ]
    )
    lo = np.concatenate([hz.zmp_lb[:, axis], -inf, hz.df_lb[:, axis]])
    hi = np.concatenate([inf, hz.zmp_ub[:, axis], hz.df_ub[:, axis]])
    az = a @ z
    assert np.all(az >= lo - 1e-6) and np.all(az <= hi + 1e-6)
    at_lo = np.abs(az - lo) < tol
    at_hi = (np.abs(az - hi) < tol) & ~at_lo
    act = at_lo | at_hi
    bound = np.where(at_lo, lo, hi)[act]
    aa = a[act]
    k = np.block([[q, aa.T], [aa, np.zeros((len(aa), len(aa)))]])
    sol = np.linalg.lstsq(k, np.concatenate([-b, bound]), rcond=None)[0]
    z_ref, nu = sol[: n + m], sol[n + m :]
    np.testing.assert_allclose(z, z_ref, atol=2e-4)
    np.testing.assert_allclose(q @ z_ref + b + aa.T @ nu, 0.0, atol=1e-6)
    pinned = lo[act] == hi[act]
    sign_lo, sign_hi = nu[at_lo[act] & ~pinned], nu[at_hi[act] & ~pinned]
    assert np.all(sign_lo <= 1e-3) and np.all(sign_hi >= -1e-3)
    return int(act.sum())


def test_constrained_solution_meets_kkt(pattern):
    hz, xi_ref0 = horizon(pattern, 5.9)
    mpc = make_mpc(eps_abs=1e-7, eps_rel=1e-7)
    xi0 = xi_ref0 + np.array([-0.15, 0.03])
    plan = mpc.solve(hz, xi0)
    n_active = kkt_check(mpc, hz, xi0[0], hz.p_ref_prev[0], 0, np.r_[plan.zmp[:, 0], plan.df[:, 0]])
    assert n_active > 3  # really constrained: the ZMP saturates
    kkt_check(mpc, hz, xi0[1], hz.p_ref_prev[1], 1, np.r_[plan.zmp[:, 1], plan.df[:, 1]])


def test_unconstrained_solution_matches_closed_form(pattern):
    hz, xi_ref0 = horizon(pattern, 5.9)
    hz.zmp_lb[:], hz.zmp_ub[:] = -10.0, 10.0
    hz.df_lb[:2], hz.df_ub[:2] = -10.0, 10.0
    mpc = make_mpc(eps_abs=1e-8, eps_rel=1e-8)
    xi0 = xi_ref0 + np.array([-0.05, 0.02])
    plan = mpc.solve(hz, xi0)
    for axis in range(2):
        b = mpc.linear_cost(hz, xi0[axis], hz.p_ref_prev[axis], axis)
        free = np.r_[np.ones(75, bool), hz.df_lb[:, axis] != hz.df_ub[:, axis]]
        z = np.zeros(78)
        z[free] = np.linalg.solve(mpc.hessian[np.ix_(free, free)], -b[free])
        np.testing.assert_allclose(np.r_[plan.zmp[:, axis], plan.df[:, axis]], z, atol=1e-4)


def test_cp_form_is_the_condensed_qp(pattern):
    """The program OSQP solves (z = [xi_1..xi_N; dF], P = L X + c_0) has the cost of the QP in
    [P; dF] up to a constant, and its ZMP map inverts eq. (4)'s prediction."""
    hz, xi_ref0 = horizon(pattern, 6.4)
    mpc = make_mpc()
    rng = np.random.default_rng(3)
    xi0, p_last = xi_ref0[0] - 0.08, hz.p_ref_prev[0] + 0.01
    b_p = mpc.linear_cost(hz, xi0, p_last, 0)
    b_x = mpc.program_cost(hz, xi0, p_last, 0)
    mat, off, inverse = mpc.zmp_map(xi0)
    gaps = []
    for _ in range(4):
        zmp, df = hz.p_ref[:, 0] + 0.05 * rng.standard_normal(75), rng.standard_normal(3)
        x = inverse(zmp)
        np.testing.assert_allclose(x, mpc.phi * xi0 + mpc.gamma @ zmp)
        np.testing.assert_allclose(mat @ x + off, zmp, atol=1e-9)
        z_p, z_x = np.r_[zmp, df], np.r_[x, df]
        cost_p = 0.5 * z_p @ mpc.hessian @ z_p + b_p @ z_p
        cost_x = 0.5 * z_x @ mpc.program_hessian @ z_x + b_x @ z_x
        gaps.append(cost_p - cost_x)
    np.testing.assert_allclose(gaps, gaps[0], atol=1e-6 * abs(gaps[0]) + 1e-6)
    # and its Hessian is far better conditioned than the condensed one
    assert np.linalg.cond(mpc.program_hessian) < 1e-3 * np.linalg.cond(mpc.hessian)


def test_failed_solve_keeps_previous_plan_shifted(pattern, caplog):
    hz, xi_ref0 = horizon(pattern, 5.9)
    xi0 = xi_ref0 + np.array([-0.15, 0.0])
    good = make_mpc().solve(hz, xi0)
    bad = make_mpc(max_iter=10, eps_abs=1e-12, eps_rel=1e-12, second_attempt=False)
    bad.options.SetOption(bad.solver.solver_id(), "polishing", 0)
    with caplog.at_level(logging.WARNING, logger="systems.cp_mpc"):
        plan = bad.solve(hz, xi0, previous=good)
    assert plan.status == 1.0
    np.testing.assert_allclose(plan.zmp[:-1], good.zmp[1:])
    np.testing.assert_allclose(plan.df, good.df)
    assert "keeping the previous plan" in caplog.text


def test_iteration_limit_solved_by_second_attempt(pattern):
    """OSQP stopped at its iteration limit: Clarabel's second attempt on the same program gives
    the optimum (the converged OSQP solve's), not a fallback."""
    hz, xi_ref0 = horizon(pattern, 5.9)
    xi0 = xi_ref0 + np.array([-0.15, 0.03])
    good = make_mpc(eps_abs=1e-7, eps_rel=1e-7, max_iter=50000, second_attempt=False)
    good = good.solve(hz, xi0)
    assert good.status == 0.0
    bad = make_mpc(max_iter=10, eps_abs=1e-12, eps_rel=1e-12)
    bad.options.SetOption(bad.solver.solver_id(), "polishing", 0)
    plan = bad.solve(hz, xi0)
    assert plan.status == 0.0
    np.testing.assert_array_equal(plan.second_attempt, [1.0, 1.0])
    np.testing.assert_allclose(plan.zmp, good.zmp, atol=1e-5)
    np.testing.assert_allclose(plan.df, good.df, atol=1e-5)


def test_leaf_system_outputs(pattern):
    hz, xi_ref0 = horizon(pattern, 5.9)
    hz.t_ssp_end -= hz.t0
    hz.t0 = 0.0
    mpc = CpMpcController(params=CpMpcParams(), com_height=ZC, max_footsteps=3)
    sim = Simulator(mpc)
    ctx = sim.get_mutable_context()
    mpc.GetInputPort("capture_point").FixValue(ctx, xi_ref0 + np.array([-0.15, 0.0]))
    mpc.GetInputPort("horizon").FixValue(ctx, AbstractValue.Make(hz))
    sim.AdvanceTo(0.001)
    zmp = mpc.GetOutputPort("desired_zmp").Eval(ctx)
    assert zmp[0] == pytest.approx(hz.zmp_lb[0, 0], abs=1e-4)
    assert mpc.GetOutputPort("footstep_displacement").Eval(ctx)[0] < -0.03
    assert mpc.GetOutputPort("mpc_status").Eval(ctx)[0] == 0.0
    # xi_T: the predicted CP at the end of SSP 5 lies behind the CP now (pushed backwards)
    assert mpc.GetOutputPort("cp_end_of_ssp").Eval(ctx)[0] < xi_ref0[0] - 0.15


def load_accuracy_script():
    path = Path(__file__).resolve().parents[1] / "scripts" / "check_cp_mpc_accuracy.py"
    spec = importlib.util.spec_from_file_location("check_cp_mpc_accuracy", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["check_cp_mpc_accuracy"] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


# the Fig. 3(a) push (225 N in -x for 0.2 s) moved to the first SSP, the run ending 0.5 s later
PUSHED_WALK = (
    "{pushes: [{magnitude: 225.0, direction_deg: 270.0, duration: 0.2, start_time: 1.3}], "
    "duration: 1.8}"
)


def test_pushed_walk_matches_independent_clarabel_solve():
    """Every CP-MPC solve of a pushed LIPM walk from the push on: P and dF within 1 mm of
    Clarabel on the non-condensed eq. (4)-(6) (CPs as variables, eq. (4) as equalities)."""
    check = load_accuracy_script()
    scenario = load_lipm_scenario(str(check.SCENARIO), overrides=PUSHED_WALK)
    problems, result = check.record_problems(scenario)
    assert result.survived
    after = [pr for pr in problems if pr.hz.t0 >= 1.3 - 1e-9]
    assert len(after) >= 20
    d_p, d_df, df_ref = [], [], []
    for pr in after:
        assert pr.status == 0.0
        zmp, df = check.reference_solve(pr, scenario.mpc, scenario.lipm.com_height)
        d_p.append(np.abs(pr.zmp - zmp).max())
        d_df.append(np.abs(pr.df - df).max())
        df_ref.append(np.abs(df[0, 0]))
    assert max(df_ref) > 0.02  # the push really moves the next step
    assert max(d_p) < 1e-3, f"max |P - Clarabel| = {max(d_p) * 1e3:.3f} mm"
    assert max(d_df) < 1e-3, f"max |dF - Clarabel| = {max(d_df) * 1e3:.3f} mm"


FIG4A = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "lipm_fig4a.yaml"
# the Fig. 4(a) push (225 N at 270 deg for 0.2 s at 30 % of the SSP left) moved to SSP 1, the
# run ending 0.66 s after it
PUSHED_FIG4A = (
    "{pushes: [{magnitude: 225.0, direction_deg: 270.0, duration: 0.2, ssp_index: 1, "
    "fraction_left: 0.3}], duration: 3.2}"
)


def test_pushed_fig4a_walk_no_fallback_matches_clarabel():
    """The Fig. 4(a) push with the DSP scaler: the ZMP saturates over the whole horizon and dF_1
    at its bound, OSQP stops at its iteration limit and Clarabel's second attempt solves the
    axis; no solve falls back, and P and dF stay within 1 mm of the independent Clarabel solve
    on every solve from the push on."""
    check = load_accuracy_script()
    scenario = load_lipm_scenario(str(FIG4A), overrides=PUSHED_FIG4A)
    t_push = scenario.resolved_pushes()[0].start_time
    problems, result = check.record_problems(scenario)
    assert result.survived
    assert [round(pr.hz.t0, 3) for pr in problems if pr.status > 0.5] == []
    assert sum(pr.second_attempt.sum() for pr in problems) >= 1  # the hard case is reached
    after = [pr for pr in problems if pr.hz.t0 >= t_push - 1e-9]
    acc = check.accuracy(after, scenario.mpc, scenario.lipm.com_height)
    assert acc.p_max < 1e-3, f"max |P - Clarabel| = {acc.p_max * 1e3:.3f} mm"
    assert acc.df_max < 1e-3, f"max |dF - Clarabel| = {acc.df_max * 1e3:.3f} mm"
