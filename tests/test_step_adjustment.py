"""Stepping controller, eq. (7): equality, KKT, closed form, nominal step, push response, freeze."""

import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from systems.gait_phase import GAIT_PHASE_SIZE, LEFT, RIGHT
from systems.step_adjustment import (
    KHADIV_WEIGHTS,
    PAPER_WEIGHTS,
    STATUS_FALLBACK,
    STATUS_FROZEN,
    STATUS_RELAXED,
    StepAdjustmentQp,
    SteppingController,
    SteppingCore,
    SteppingParams,
)

OMEGA = math.sqrt(9.81 / 0.9)
T_NOM = 0.6
F0 = np.array([0.0, 0.1225])  # left support foot (SSP 1, right foot swings)
FREF = np.array([0.0, -0.1225])


def consistent_cp(qp, *, f_nom, b_nom, t):
    """xi such that F_nom + b_nom = (xi - F0) e^{-wt} tau_nom + F0 (no disturbance)."""
    return (f_nom + b_nom - F0) / (math.exp(-OMEGA * t) * qp.tau(T_NOM)) + F0


def solve(qp, xi, t, f_nom=FREF, b_nom=None):
    if b_nom is None:
        b_nom = qp.khadiv_offset(support_foot=F0, step_reference=FREF, ssp_time_nominal=T_NOM)
    return qp.solve(
        capture_point=xi,
        support_foot=F0,
        elapsed_time=t,
        step_nominal=f_nom,
        ssp_time_nominal=T_NOM,
        cp_offset_nominal=b_nom,
        step_reference=FREF,
    )


def problem_data(qp, xi, t, f_nom, b_nom):
    """Q, z_nom, A, c of eq. (7) written independently of the implementation."""
    w_f, w_tau, w_b = qp.weights
    w = np.array([w_f, w_f, w_tau, w_b, w_b])
    z_nom = np.array([*f_nom, math.exp(OMEGA * T_NOM), *b_nom])
    c = (np.asarray(xi) - F0) * math.exp(-OMEGA * t)
    a = np.array([[1, 0, -c[0], 1, 0], [0, 1, -c[1], 0, 1]], dtype=float)
    return np.diag(w), z_nom, a, F0.copy()


CASES = [  # (CP error from the consistent CP [m], elapsed time [s])
    ((0.0, 0.0), 0.1),
    ((-0.01, 0.0), 0.2),
    ((-0.04, 0.01), 0.15),
    ((-0.08, 0.0), 0.3),
    ((0.05, -0.03), 0.4),
    ((-0.12, 0.02), 0.45),
]


@pytest.mark.parametrize("weights", [PAPER_WEIGHTS, KHADIV_WEIGHTS])
@pytest.mark.parametrize("error,t", CASES)
def test_equality_and_kkt(weights, error, t):
    qp = StepAdjustmentQp(params=SteppingParams(), omega=OMEGA, weights=weights)
    b_nom = qp.khadiv_offset(support_foot=F0, step_reference=FREF, ssp_time_nominal=T_NOM)
    xi = consistent_cp(qp, f_nom=FREF, b_nom=b_nom, t=t) + np.asarray(error)
    sol = solve(qp, xi, t)
    assert sol.success
    z = np.array([*sol.step, sol.tau, *sol.cp_offset])
    q, z_nom, a, c = problem_data(qp, xi, t, FREF, b_nom)
    np.testing.assert_allclose(a @ z, c, atol=1e-6)  # eq. (7) equality, i.e. eq. (3)
    lo, hi = qp.last_lower, qp.last_upper
    assert np.all(z >= lo - 1e-7) and np.all(z <= hi + 1e-7)
    grad = q @ (z - z_nom)
    at_lo, at_hi = z <= lo + 1e-6, z >= hi - 1e-6
    free = ~(at_lo | at_hi)
    # stationarity on the free variables gives the equality multipliers nu ...
    nu, *_ = np.linalg.lstsq(a[:, free].T, -grad[free], rcond=None)
    np.testing.assert_allclose(grad[free] + a[:, free].T @ nu, 0.0, atol=1e-4 * np.max(q))
    # ... and the bound multipliers mu = -(grad + A^T nu) must have the sign of their bound
    mu = -(grad + a.T @ nu)
    assert np.all(mu[at_hi] >= -1e-4 * np.max(q))
    assert np.all(mu[at_lo] <= 1e-4 * np.max(q))


@pytest.mark.parametrize("weights", [PAPER_WEIGHTS, KHADIV_WEIGHTS])
def test_matches_closed_form_when_bounds_inactive(weights):
    # Lagrangian of min 1/2 (z - z0)' Q (z - z0) s.t. A z = c:
    # z* = z0 - Q^-1 A' (A Q^-1 A')^-1 (A z0 - c)
    qp = StepAdjustmentQp(params=SteppingParams(), omega=OMEGA, weights=weights)
    b_nom = qp.khadiv_offset(support_foot=F0, step_reference=FREF, ssp_time_nominal=T_NOM)
    t = 0.2
    xi = consistent_cp(qp, f_nom=FREF, b_nom=b_nom, t=t) + np.array([-0.01, 0.004])
    sol = solve(qp, xi, t)
    q, z0, a, c = problem_data(qp, xi, t, FREF, b_nom)
    qi = np.linalg.inv(q)
    z_star = z0 - qi @ a.T @ np.linalg.solve(a @ qi @ a.T, a @ z0 - c)
    assert np.all(z_star > qp.last_lower) and np.all(z_star < qp.last_upper)
    np.testing.assert_allclose([*sol.step, sol.tau, *sol.cp_offset], z_star, atol=1e-6)


@pytest.mark.parametrize("weights", [PAPER_WEIGHTS, KHADIV_WEIGHTS])
def test_refinement_of_unconverged_osqp_iterate_gives_the_converged_solution(weights):
    exact = StepAdjustmentQp(params=SteppingParams(), omega=OMEGA, weights=weights)
    rough = StepAdjustmentQp(params=SteppingParams(), omega=OMEGA, weights=weights)
    rough.options.SetOption(rough.solver.solver_id(), "max_iter", 3)
    b_nom = exact.khadiv_offset(support_foot=F0, step_reference=FREF, ssp_time_nominal=T_NOM)
    for error, t in [*CASES, ((-0.5, 0.0), 0.2)]:  # the last one drops the b bounds
        xi = consistent_cp(exact, f_nom=FREF, b_nom=b_nom, t=t) + np.asarray(error)
        a, b = solve(exact, xi, t), solve(rough, xi, t)
        assert a.success and b.success and a.relaxed == b.relaxed
        za = np.array([*a.step, a.tau, *a.cp_offset])
        np.testing.assert_allclose([*b.step, b.tau, *b.cp_offset], za, atol=1e-7)


def test_nominal_step_without_disturbance_mpc_nominals():
    core = SteppingCore(params=SteppingParams(), omega=OMEGA, nominal_ssp_time=T_NOM)
    d_f = np.array([-0.03, 0.01])  # MPC footstep displacement dF_1
    f_nom = FREF + d_f
    t = 0.25
    xi_t = np.array([-0.02, -0.08])  # MPC's end-of-SSP CP; b_nom = xi_T - F_nom
    xi = F0 + (xi_t - F0) * math.exp(-OMEGA * (T_NOM - t))  # consistent with eq. (3)
    gait = [1.0, 1.0, t, T_NOM, *F0, *FREF, LEFT, 0.0, 0.0]
    x = core.update(
        core.initial_state(),
        capture_point=xi,
        gait_phase=gait,
        step_displacement=d_f,
        cp_end_of_ssp=xi_t,
    )
    np.testing.assert_allclose(x[0:2], f_nom, atol=1e-6)
    np.testing.assert_allclose(x[2], T_NOM, atol=1e-6)
    np.testing.assert_allclose(x[6:8], xi_t - f_nom, atol=1e-6)
    assert x[8] == 0.0


@pytest.mark.parametrize("weights", [PAPER_WEIGHTS, KHADIV_WEIGHTS])
def test_backward_push_steps_back_and_or_shortens(weights):
    qp = StepAdjustmentQp(params=SteppingParams(), omega=OMEGA, weights=weights)
    b_nom = qp.khadiv_offset(support_foot=F0, step_reference=FREF, ssp_time_nominal=T_NOM)
    t = 0.2
    xi0 = consistent_cp(qp, f_nom=FREF, b_nom=b_nom, t=t)
    sol = solve(qp, xi0 - np.array([0.04, 0.0]), t)
    assert sol.step[0] <= FREF[0] + 1e-9 and sol.ssp_time <= T_NOM + 1e-9
    assert sol.step[0] < FREF[0] - 1e-3 or sol.ssp_time < T_NOM - 1e-3


def test_proposed_weights_move_time_more_and_step_less_than_baseline():
    # Sec. V-A: 500:1:1000 "mainly optimizes the stepping time"; [24]'s 1:5:1000 moves F.
    results = {}
    for name, weights in (("ours", PAPER_WEIGHTS), ("k24", KHADIV_WEIGHTS)):
        qp = StepAdjustmentQp(params=SteppingParams(), omega=OMEGA, weights=weights)
        b_nom = qp.khadiv_offset(support_foot=F0, step_reference=FREF, ssp_time_nominal=T_NOM)
        xi = consistent_cp(qp, f_nom=FREF, b_nom=b_nom, t=0.2) - np.array([0.02, 0.0])
        results[name] = solve(qp, xi, 0.2)
    assert abs(results["ours"].step[0]) < 0.8 * abs(results["k24"].step[0])
    assert T_NOM - results["ours"].ssp_time > T_NOM - results["k24"].ssp_time


def test_time_never_below_elapsed_plus_minimum():
    qp = StepAdjustmentQp(params=SteppingParams(), omega=OMEGA)
    b_nom = qp.khadiv_offset(support_foot=F0, step_reference=FREF, ssp_time_nominal=T_NOM)
    t = 0.5
    xi = consistent_cp(qp, f_nom=FREF, b_nom=b_nom, t=t) - np.array([0.1, 0.0])
    sol = solve(qp, xi, t)
    assert sol.success and sol.ssp_time >= t + qp.params.min_time_remaining - 1e-9


def test_failure_keeps_previous_step_and_flags_status():
    core = SteppingCore(params=SteppingParams(), omega=OMEGA, nominal_ssp_time=T_NOM)
    gait = [1.0, 1.0, 0.2, T_NOM, *F0, *FREF, LEFT, 0.0, 0.0]
    kw = dict(step_displacement=np.zeros(2), cp_end_of_ssp=np.array([0.0, 0.0]))
    x1 = core.update(core.initial_state(), capture_point=F0 + [0.0, -0.03], gait_phase=gait, **kw)
    assert x1[8] == 0.0
    # one OSQP iteration cannot reach eps 1e-9 and, without the active-set refinement, the
    # solve fails: the previous step is kept
    core.qp.options.SetOption(core.qp.solver.solver_id(), "max_iter", 1)
    core.qp.refine = lambda *args, **kwargs: None
    x2 = core.update(x1, capture_point=F0 + [-0.05, -0.03], gait_phase=gait, **kw)
    assert int(x2[8]) & int(STATUS_FALLBACK)
    np.testing.assert_array_equal(x2[0:8], x1[0:8])
    # a new step with no previous solution falls back to the nominal one
    gait2 = [1.0, 2.0, 0.2, T_NOM, *FREF, *F0, RIGHT, 0.0, 0.0]
    x3 = core.update(x2, capture_point=FREF + [-0.05, 0.03], gait_phase=gait2, **kw)
    assert int(x3[8]) & int(STATUS_FALLBACK)
    np.testing.assert_allclose(x3[0:3], [*F0, T_NOM])
    assert np.all(np.isfinite(x3))


def test_push_beyond_offset_bounds_relaxes_b_and_saturates_step():
    core = SteppingCore(params=SteppingParams(), omega=OMEGA, nominal_ssp_time=T_NOM)
    qp = core.qp
    gait = [1.0, 1.0, 0.2, T_NOM, *F0, *FREF, LEFT, 0.0, 0.0]
    xi = F0 + [-0.5, 0.0]  # far more than F and b bounds can absorb in one step
    x = core.update(
        core.initial_state(),
        capture_point=xi,
        gait_phase=gait,
        step_displacement=np.zeros(2),
        cp_end_of_ssp=np.zeros(2),
    )
    assert int(x[8]) & int(STATUS_RELAXED) and not int(x[8]) & int(STATUS_FALLBACK)
    assert x[0] == pytest.approx(FREF[0] - qp.params.step_bound_x, abs=1e-6)  # F_x at bound
    assert x[2] == pytest.approx(qp.params.ssp_time_min, abs=1e-6)  # T at its lower bound
    _, _, a, c = problem_data(qp, xi, 0.2, FREF, [0.0, 0.0])
    z = np.array([x[3], x[4], qp.tau(x[5]), x[6], x[7]])
    np.testing.assert_allclose(a @ z, c, atol=1e-6)


def test_dsp_gives_nominal_of_upcoming_step_and_releases_the_freeze():
    core = SteppingCore(params=SteppingParams(), omega=OMEGA, nominal_ssp_time=T_NOM)
    kw = dict(step_displacement=np.array([-0.02, 0.0]), cp_end_of_ssp=np.array([-0.03, 0.0]))
    x = core.update(
        core.initial_state(),
        capture_point=F0 + [-0.04, -0.05],
        gait_phase=[1.0, 1.0, 0.55, T_NOM, *F0, *FREF, LEFT, 0.0, 0.0],
        **kw,
    )
    assert x[9] == 1.0  # frozen in the last t_freeze of SSP 1
    # DSP after SSP 1: F0 and F_ref,1 now describe SSP 2 (support on the landed right foot)
    dsp = [0.0, 1.0, 0.05, T_NOM, *FREF, *F0, LEFT, 0.0, 0.0]
    x = core.update(x, capture_point=FREF + [0.0, 0.05], gait_phase=dsp, **kw)
    assert x[9] == 0.0 and x[8] == 0.0 and x[10] == 2.0
    np.testing.assert_allclose(x[0:3], [*(F0 + kw["step_displacement"]), T_NOM])


def test_a_right_support_ssp_mirrors_the_left_support_one():
    """SSP 1 with the right foot in support (first_support: right) under the mirrored CP gives
    the mirrored step: the inward (leg-collision side) and outward bounds follow the support
    foot. The CP lies beyond the support foot, away from the swing side, so the step saturates
    the inward bound."""
    kw = dict(step_displacement=np.zeros(2), cp_end_of_ssp=np.zeros(2))
    out = {}
    for side in (LEFT, RIGHT):
        mirror = np.array([1.0, side])  # y -> -y for the right support foot
        f0, fref = mirror * F0, mirror * FREF
        core = SteppingCore(params=SteppingParams(), omega=OMEGA, nominal_ssp_time=T_NOM)
        gait = [1.0, 1.0, 0.2, T_NOM, *f0, *fref, side, 0.0, 0.0]
        xi = f0 + mirror * [-0.02, 0.14]  # outside the support foot, away from the swing side
        x = core.update(core.initial_state(), capture_point=xi, gait_phase=gait, **kw)
        out[side] = x, core.qp.last_lower, core.qp.last_upper
    (xl, lo_l, hi_l), (xr, lo_r, hi_r) = out[LEFT], out[RIGHT]
    inward = SteppingParams().step_bound_inward
    assert xl[1] == pytest.approx(FREF[1] + inward, abs=1e-6)  # towards the left support foot
    assert xr[1] == pytest.approx(-FREF[1] - inward, abs=1e-6)  # towards the right one
    np.testing.assert_allclose(xr[[0, 2, 3, 5, 6]], xl[[0, 2, 3, 5, 6]], atol=1e-6)
    np.testing.assert_allclose(xr[[1, 4, 7]], -xl[[1, 4, 7]], atol=1e-6)
    np.testing.assert_allclose(lo_r[1], -hi_l[1], atol=1e-12)
    np.testing.assert_allclose(hi_r[1], -lo_l[1], atol=1e-12)


def test_disabled_gives_plan_step_and_nominal_time():
    core = SteppingCore(params=SteppingParams(), omega=OMEGA, nominal_ssp_time=T_NOM, enabled=False)
    gait = [1.0, 1.0, 0.3, 0.55, *F0, *FREF, LEFT, 0.0, 0.0]
    x = core.update(
        core.initial_state(),
        capture_point=F0 + [-0.2, 0.0],
        gait_phase=gait,
        step_displacement=np.array([-0.1, 0.0]),
        cp_end_of_ssp=np.zeros(2),
    )
    np.testing.assert_array_equal(x[0:3], [*FREF, T_NOM])


class _PushedSsp(LeafSystem):
    """SSP 1 starting at t = 0 (t_in_phase = time) with a CP pushed backward from t = 0.3 s."""

    def __init__(self, qp, b_nom):
        super().__init__()
        self._xi0 = consistent_cp(qp, f_nom=FREF, b_nom=b_nom, t=0.0)
        self.DeclareVectorOutputPort("gait_phase", GAIT_PHASE_SIZE, self._gait)
        self.DeclareVectorOutputPort("capture_point", 2, self._cp)

    def _gait(self, context, out: BasicVector):
        out.SetFromVector([1.0, 1.0, context.get_time(), T_NOM, *F0, *FREF, LEFT, 0.0, 0.0])

    def _cp(self, context, out: BasicVector):
        t = context.get_time()
        xi = F0 + (self._xi0 - F0) * math.exp(OMEGA * t)
        if t > 0.3:  # the push keeps driving the CP back
            xi = xi + np.array([-0.05 * (t - 0.3) / 0.1, 0.0])
        out.SetFromVector(xi)


def test_frozen_outputs_do_not_change_inside_window():
    params = SteppingParams()
    ctrl = SteppingController(params=params, omega=OMEGA, nominal_ssp_time=T_NOM)
    builder = DiagramBuilder()
    builder.AddSystem(ctrl)
    # mpc nominals with dF_1 = 0 and xi_T = 0: b_nom = xi_T - F_ref,1
    src = builder.AddSystem(_PushedSsp(ctrl.core.qp, -FREF))
    zeros = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
    builder.Connect(src.get_output_port(0), ctrl.GetInputPort("gait_phase"))
    builder.Connect(src.get_output_port(1), ctrl.GetInputPort("capture_point"))
    builder.Connect(zeros.get_output_port(), ctrl.GetInputPort("footstep_displacement"))
    builder.Connect(zeros.get_output_port(), ctrl.GetInputPort("cp_end_of_ssp"))
    logs = {}
    for name in ("step_update", "optimal_step", "stepping_status"):
        port = ctrl.GetOutputPort(name)
        logs[name] = builder.AddSystem(VectorLogSink(port.size(), params.update_period))
        builder.Connect(port, logs[name].get_input_port())
    ctrl_sizes = [ctrl.GetInputPort(n).size() for n in ("capture_point", "gait_phase")]
    assert ctrl_sizes == [2, GAIT_PHASE_SIZE]
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.Initialize()
    ctx = diagram.GetMutableSubsystemContext(ctrl, sim.get_mutable_context())
    # the initialization event already solved: undisturbed CP at t = 0 -> the nominal step
    np.testing.assert_allclose(
        ctrl.GetOutputPort("step_update").Eval(ctx), [*FREF, T_NOM], atol=1e-6
    )
    # stop once the landing time in force is reached
    while sim.get_context().get_time() < 0.9:
        step = ctrl.GetOutputPort("step_update").Eval(ctx)
        if sim.get_context().get_time() >= step[2] - 1e-9:
            break
        sim.AdvanceTo(sim.get_context().get_time() + params.update_period)
    log = {k: v.FindLog(sim.get_context()) for k, v in logs.items()}
    times, upd = log["step_update"].sample_times(), log["step_update"].data()
    opt = log["optimal_step"].data()
    status = log["stepping_status"].data()[0]
    frozen = (status.astype(int) & int(STATUS_FROZEN)) > 0
    assert frozen.any() and not frozen[times < 0.25].any()
    first = np.argmax(frozen)
    t_fix = upd[2, first]
    assert times[first] >= t_fix - params.freeze_time - params.update_period - 1e-9
    window = frozen & (times <= t_fix - 1e-9)
    assert window.sum() > 5
    # step_update constant inside the window, optimal_step still moving (the push goes on)
    assert np.ptp(upd[:, window], axis=1).max() == 0.0
    assert np.ptp(opt[0, window]) > 1e-3
    assert np.ptp(upd[0, (times > 0.3) & ~frozen]) > 1e-4  # before the window F_des moved


def test_params_validate_names_field():
    with pytest.raises(ValueError, match="stepping.ssp_time_min"):
        SteppingParams(ssp_time_min=-0.1).validate()
    with pytest.raises(ValueError, match="stepping.cp_offset_bound"):
        SteppingParams(cp_offset_bound=[1.0]).validate()
    with pytest.raises(ValueError, match="nominal_source"):
        SteppingCore(
            params=SteppingParams(), omega=OMEGA, nominal_ssp_time=T_NOM, nominal_source="magic"
        )
    with pytest.raises(ValueError, match="stepping weights"):
        StepAdjustmentQp(params=SteppingParams(), omega=OMEGA, weights=(1.0, 0.0, 1.0))
    core = SteppingCore(params=SteppingParams(), omega=OMEGA, nominal_ssp_time=T_NOM)
    with pytest.raises(ValueError, match="capture_point"):
        core.update(
            core.initial_state(),
            capture_point=[np.nan, 0.0],
            gait_phase=[1.0, 1.0, 0.2, T_NOM, *F0, *FREF, LEFT, 0.0, 0.0],
            step_displacement=np.zeros(2),
            cp_end_of_ssp=np.zeros(2),
        )


def test_params_load_from_yaml():
    params = yaml_load_typed(
        data="{step_bound_x: 0.1, cp_offset_bound: [0.1, 0.2]}", schema=SteppingParams
    )
    assert params.step_bound_x == 0.1 and params.cp_offset_bound == [0.1, 0.2]
    assert params.freeze_time == 0.1
