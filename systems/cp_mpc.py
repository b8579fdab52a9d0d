"""CP-MPC with footstep adjustment, eq. (4)-(6) of the paper.

Per axis the decision variables are z = [P (N ZMP inputs p_0..p_{N-1}); dF (m_max footstep
displacements)]. The CP prediction is eq. (4) stacked: xi = Phi xi_0 + Gamma P (xi_1..xi_N).
Cost (eq. 5 summed, plus ||dF||^2_wf):

    sum_k w_xi,k (xi_k - xi_ref,k)^2 + w_p (r_k)^2 + w_f ||dF||^2,

with the heaviest weight on the last CP and the ZMP-rate residual r_k = p_k - p_{k-1} (eq. 5
literally, ``rate_about_reference = False``) or, by default, the rate of the ZMP's deviation
from its reference, r_k = (p_k - p_ref,k) - (p_{k-1} - p_ref,k-1), so that the undisturbed plan
(P = p_ref, dF = 0) is an exact optimum. p_{-1} is the ZMP applied over the previous sample.
Constraints: b_p_lo <= A_p [P; dF] <= b_p_hi with A_p = [I_N, -S_f] (ZMP bounds of each
sample relaxed by the footstep displacement; S_f is kept per bound side and axis because in
a DSP the lower and upper bounds can come from different feet) and b_f_lo <= dF <= b_f_hi
(leg kinematics and collision; unused dF pinned to 0). The programs are built once (fixed N
and m_max); each solve updates the cost, A_p and the bounds, and runs OSQP.
"""

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.solvers import MathematicalProgram, OsqpSolver, SolverOptions
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.capture_point import cp_prediction_matrices, natural_frequency
from systems.mpc_horizon import MpcHorizon
from systems.qp_logging import solve_logged
from systems.validation import require_finite, require_in_range, require_positive

_log = logging.getLogger(__name__)


def osqp_solver(params, *, polishing: bool):
    """(OsqpSolver, SolverOptions) with ``params``' eps_abs, eps_rel and max_iter, warm
    starting on (OSQP 1.x option names); shared by the CP-MPC and the ZMP-MPC."""
    solver, options = OsqpSolver(), SolverOptions()
    sid = solver.solver_id()
    for name, value in (
        ("eps_abs", params.eps_abs),
        ("eps_rel", params.eps_rel),
        ("max_iter", int(params.max_iter)),
        ("polishing", int(polishing)),
        ("warm_starting", 1),
        ("verbose", 0),
    ):
        options.SetOption(sid, name, value)
    return solver, options


def axis_program(n: int, m: int, hessian):
    """One axis' QP over z = [ZMP inputs (n); footstep displacements (m)], built once:
    (prog, z, quadratic cost, ZMP constraint (2n rows, bounds set per solve), dF box)."""
    prog = MathematicalProgram()
    z = prog.NewContinuousVariables(n + m, "z")
    cost = prog.AddQuadraticCost(hessian, np.zeros(n + m), z, is_convex=True)
    a_p = np.vstack([np.hstack([np.eye(n), np.zeros((n, m))])] * 2)
    zmp = prog.AddLinearConstraint(a_p, -np.ones(2 * n), np.ones(2 * n), z)
    step = prog.AddBoundingBoxConstraint(np.zeros(m), np.zeros(m), z[n:])
    return prog, z, cost, zmp, step


@dataclass
class CpMpcParams:
    """CP-MPC weights, horizon and solver settings (weights start from cpmpc_kw2024)."""

    horizon_samples: int = 75  # N [-] (1.5 s at 50 Hz, published)
    sample_time: float = 0.02  # Ts = MPC period [s] (50 Hz, published)
    w_cp_first: float = 10.0  # CP weight on xi_1 [1/m^2] (kw2024: i = 0)
    w_cp_near: float = 20.0  # CP weight on xi_2..xi_n_near [1/m^2] (kw2024: i < 50)
    w_cp_far: float = 100.0  # CP weight on xi_{n_near+1}..xi_{N-1} [1/m^2] (kw2024: i >= 50)
    w_cp_terminal: float = 200.0  # CP weight on the last CP xi_N, the heaviest [1/m^2]
    n_near: int = 50  # samples with the near weight [-]
    w_zmp_rate: float = 1.0  # ZMP-rate weight w_p [1/m^2] (kw2024: 1.0)
    w_step: float = 100.0  # footstep-displacement weight w_f [1/m^2] (kw2024: 0.001)
    rate_about_reference: bool = True  # rate term on p - p_ref (True) or on p (eq. 5 literally)
    enable_footstep_adjustment: bool = True  # False: dF pinned to the plan ("previous CP-MPC")
    eps_abs: float = 1e-5  # OSQP absolute tolerance [-]
    eps_rel: float = 1e-5  # OSQP relative tolerance [-]
    max_iter: int = 10000  # OSQP iteration limit [-]

    def validate(self, prefix: str = "mpc") -> None:
        require_in_range(f"{prefix}.horizon_samples", self.horizon_samples, 2, 1000)
        require_positive(f"{prefix}.sample_time", self.sample_time, unit="s")
        for name in (
            "w_cp_first",
            "w_cp_near",
            "w_cp_far",
            "w_cp_terminal",
            "w_zmp_rate",
            "w_step",
            "eps_abs",
            "eps_rel",
        ):
            require_positive(f"{prefix}.{name}", getattr(self, name))
        require_in_range(f"{prefix}.n_near", self.n_near, 1, self.horizon_samples)
        require_in_range(f"{prefix}.max_iter", self.max_iter, 10, 10**6)

    def cp_weights(self) -> np.ndarray:
        """w_xi,k for xi_1..xi_N."""
        w = np.full(self.horizon_samples, self.w_cp_far)
        w[: self.n_near] = self.w_cp_near
        w[0] = self.w_cp_first
        w[-1] = self.w_cp_terminal
        return w


@dataclass
class CpMpcPlan:
    """One MPC solution (both axes). zmp (N, 2) = P; df (m, 2) = dF; xi (N+1, 2) predicted CP
    from xi_0; xi_T the predicted CP at the end of the current SSP; status 0 solved, 1 fallback."""

    t0: float = 0.0
    zmp: np.ndarray | None = None
    df: np.ndarray | None = None
    xi: np.ndarray | None = None
    xi_T: np.ndarray = field(default_factory=lambda: np.zeros(2))
    status: float = 0.0
    first_landing: int = -1
    solve_time: np.ndarray = field(default_factory=lambda: np.zeros(2))  # wall [s] per axis
    solve_cpu_time: np.ndarray = field(default_factory=lambda: np.zeros(2))  # thread CPU [s]


class CpMpc:
    """Numpy/MathematicalProgram core: ``solve(horizon, cp)`` -> ``CpMpcPlan``."""

    def __init__(self, *, params: CpMpcParams, com_height: float, max_footsteps: int):
        params.validate()
        self.params = params
        self.omega = natural_frequency(com_height)
        n, m = params.horizon_samples, int(max_footsteps)
        self.n, self.m = n, m
        self.phi, self.gamma = cp_prediction_matrices(self.omega, params.sample_time, n)
        self.w_xi = params.cp_weights()
        diff = np.eye(n) - np.eye(n, k=-1)
        self._diff = diff
        hp = self.gamma.T @ (self.w_xi[:, None] * self.gamma) + params.w_zmp_rate * diff.T @ diff
        self.hessian = np.zeros((n + m, n + m))
        self.hessian[:n, :n] = 2.0 * hp
        self.hessian[n:, n:] = 2.0 * params.w_step * np.eye(m)
        self.solver, self.options = osqp_solver(params, polishing=True)
        self._axes = [axis_program(n, m, self.hessian) for _ in range(2)]

    def linear_cost(self, hz: MpcHorizon, xi0: float, p_last: float, axis: int) -> np.ndarray:
        """b of the cost 0.5 z'Qz + b'z for one axis."""
        n = self.n
        e = np.zeros(n)
        e[0] = p_last
        if self.params.rate_about_reference:
            pr = hz.p_ref[:, axis]
            e[0] += pr[0] - hz.p_ref_prev[axis]
            e[1:] = np.diff(pr)
        err0 = self.phi * xi0 - hz.xi_ref[:, axis]
        b = np.zeros(n + self.m)
        b[:n] = 2.0 * (
            self.gamma.T @ (self.w_xi * err0) - self.params.w_zmp_rate * self._diff.T @ e
        )
        return b

    def zmp_constraint(self, hz: MpcHorizon, axis: int):
        """(A, lb, ub) of the ZMP bounds: rows [I_N, -S_f,lower] >= b_p,lo and
        [I_N, -S_f,upper] <= b_p,hi (A_p = [I_N, -S_f] of eq. (6), one S_f per bound side)."""
        n, eye, inf = self.n, np.eye(self.n), np.full(self.n, np.inf)
        a = np.vstack(
            [np.hstack([eye, -hz.s_lower[:, :, axis]]), np.hstack([eye, -hz.s_upper[:, :, axis]])]
        )
        lo = np.concatenate([hz.zmp_lb[:, axis], -inf])
        hi = np.concatenate([inf, hz.zmp_ub[:, axis]])
        assert a.shape == (2 * n, n + self.m)
        return a, lo, hi

    def step_bounds(self, hz: MpcHorizon) -> tuple[np.ndarray, np.ndarray]:
        """dF bounds (m, 2); with footstep adjustment off, dF is pinned to the plan in force."""
        if self.params.enable_footstep_adjustment:
            return hz.df_lb, hz.df_ub
        return hz.df_planned, hz.df_planned

    def solve(self, hz: MpcHorizon, cp, *, previous: CpMpcPlan | None = None) -> CpMpcPlan:
        """Solve both axes at hz.t0 from the measured CP ``cp`` (2,)."""
        cp = np.asarray(cp, dtype=float)
        require_finite("capture_point", cp)
        n, m = self.n, self.m
        if hz.s_lower.shape != (n, m, 2) or hz.xi_ref.shape != (n, 2):
            raise ValueError(
                f"horizon has N = {hz.xi_ref.shape[0]}, m = {hz.s_lower.shape[1]}: "
                f"the MPC was built for N = {n}, m = {m}"
            )
        p_last = (
            previous.zmp[0]
            if previous is not None and previous.zmp is not None
            else (hz.p_ref_prev)
        )
        df_lb, df_ub = self.step_bounds(hz)
        zmp, df, times, cpu, ok = solve_axes(
            self,
            hz,
            costs=[self.linear_cost(hz, cp[axis], p_last[axis], axis) for axis in range(2)],
            hessians=[self.hessian, self.hessian],
            df_bounds=(df_lb, df_ub),
            guess=self._shifted(previous, hz),
            label="CP-MPC",
            log=_log,
        )
        plan = self._plan(hz, cp, zmp, df, 0.0 if ok else 1.0, times)
        plan.solve_cpu_time = cpu
        return plan

    def _shifted(self, previous: CpMpcPlan | None, hz: MpcHorizon):
        """Previous plan moved on by one sample (and by one footstep if a foot has landed)."""
        if previous is None or previous.zmp is None:
            return None
        zmp = np.vstack([previous.zmp[1:], previous.zmp[-1:]])
        shift = max(0, hz.first_landing - previous.first_landing)
        df = np.vstack([previous.df[shift:], np.zeros((min(shift, self.m), 2))])
        return zmp, df

    def _plan(self, hz, cp, zmp, df, status, times) -> CpMpcPlan:
        xi = np.vstack([cp, self.phi[:, None] * cp + self.gamma @ zmp])
        return CpMpcPlan(
            t0=hz.t0,
            zmp=zmp,
            df=df,
            xi=xi,
            xi_T=self.cp_at(hz, xi, zmp),
            status=status,
            first_landing=hz.first_landing,
            solve_time=times,
        )

    def cp_at(self, hz: MpcHorizon, xi: np.ndarray, zmp: np.ndarray) -> np.ndarray:
        """Predicted CP at hz.t_ssp_end, eq. (3) from the sample before it (xi_T)."""
        tau = (hz.t_ssp_end - hz.t0) / hz.sample_time
        if tau <= 0.0:
            return xi[0].copy()
        i = min(int(math.floor(tau)), self.n - 1)
        dt = (tau - i) * hz.sample_time
        return (xi[i] - zmp[i]) * math.exp(self.omega * dt) + zmp[i]


def solve_axes(mpc, hz: MpcHorizon, *, hessians, costs, df_bounds, guess, label, log):
    """Shared solve loop of the balance MPCs (CP-MPC, ZMP-MPC): per axis, update the cost,
    the ZMP constraint A_p = [I_N, -S_f] and the dF bounds of the program built once, then solve
    it with OSQP warm-started from ``guess`` (the previous plan shifted). If either axis fails,
    both fall back to ``guess`` (or the clipped reference when there is none) and a warning is
    logged. ``mpc`` has ``_axes``, ``solver``, ``options``, ``n``, ``m``. Returns (zmp (N, 2),
    dF (m, 2), wall times (2,), CPU times (2,), ok)."""
    n, m = mpc.n, mpc.m
    df_lb, df_ub = df_bounds
    zmp, df = np.zeros((n, 2)), np.zeros((m, 2))
    times, cpu, ok = np.zeros(2), np.zeros(2), True
    for axis, (prog, z, cost, zcon, scon) in enumerate(mpc._axes):
        cost.evaluator().UpdateCoefficients(hessians[axis], costs[axis])
        zcon.evaluator().UpdateCoefficients(*CpMpc.zmp_constraint(mpc, hz, axis))
        scon.evaluator().set_bounds(df_lb[:, axis], df_ub[:, axis])
        x0 = None if guess is None else np.concatenate([guess[0][:, axis], guess[1][:, axis]])
        t_start, c_start = time.perf_counter(), time.thread_time()
        result = solve_logged(  # the ZMP rows are one-sided: only the dF bounds can cross
            mpc.solver,
            prog,
            x0,
            mpc.options,
            bounds={"dF": (df_lb[:, axis], df_ub[:, axis])},
            log=log,
            label=f"{label} axis {axis} at t = {hz.t0:.3f} s",
        )
        times[axis] = time.perf_counter() - t_start
        cpu[axis] = time.thread_time() - c_start
        if result.is_success():
            sol = result.GetSolution(z)
            zmp[:, axis], df[:, axis] = sol[:n], sol[n:]
        else:
            ok = False
            log.warning(
                "%s axis %d at t = %.3f s: OSQP %s; keeping the previous plan, "
                "shifted by one sample",
                label,
                axis,
                hz.t0,
                result.get_solution_result(),
            )
    if not ok:
        if guess is None:
            zmp, df = np.clip(hz.p_ref, hz.zmp_lb, hz.zmp_ub), np.clip(0.0 * df, df_lb, df_ub)
        else:
            zmp, df = guess
    return zmp, df, times, cpu, ok


def declare_plan_state_and_outputs(system: LeafSystem, *, sample_time: float):
    """Declares on ``system`` the sampled plan (abstract state holding a ``CpMpcPlan``, updated
    by ``system._update`` every ``sample_time``) and the outputs every balance MPC shares:
    ``desired_zmp`` (P_0), ``footstep_displacement`` (dF_1), ``cp_end_of_ssp`` (xi_T),
    ``mpc_status`` and ``plan``. Returns the state index."""
    state = system.DeclareAbstractState(AbstractValue.Make(CpMpcPlan()))
    system.DeclarePeriodicUnrestrictedUpdateEvent(sample_time, 0.0, system._update)
    deps = {system.all_state_ticket()}

    def plan_of(context) -> CpMpcPlan:
        return context.get_abstract_state(state).get_value()

    def vector_calc(fn):
        def calc(context, output):
            output.SetFromVector(np.asarray(fn(plan_of(context)), dtype=float))

        return calc

    for name, size, fn in [
        ("desired_zmp", 2, lambda p: p.zmp[0] if p.zmp is not None else np.zeros(2)),
        ("footstep_displacement", 2, lambda p: p.df[0] if p.df is not None else np.zeros(2)),
        ("cp_end_of_ssp", 2, lambda p: p.xi_T),
        ("mpc_status", 1, lambda p: [p.status]),
    ]:
        system.DeclareVectorOutputPort(
            name, BasicVector(size), vector_calc(fn), prerequisites_of_calc=deps
        )
    system.DeclareAbstractOutputPort(
        "plan",
        lambda: AbstractValue.Make(CpMpcPlan()),
        lambda context, output: output.set_value(plan_of(context)),
        prerequisites_of_calc=deps,
    )
    return state


class CpMpcController(LeafSystem):
    """50 Hz CP-MPC. Inputs ``capture_point`` (2), ``horizon`` (abstract MpcHorizon from the
    pattern generator). Outputs ``desired_zmp`` (P_0), ``footstep_displacement`` (dF_1),
    ``cp_end_of_ssp`` (xi_T), ``mpc_status`` (0 solved, 1 fallback) and ``plan`` (CpMpcPlan)."""

    def __init__(self, *, params: CpMpcParams, com_height: float, max_footsteps: int):
        LeafSystem.__init__(self)
        self.core = CpMpc(params=params, com_height=com_height, max_footsteps=max_footsteps)
        self.solve_log: list = []  # (t0, solve_time (2,), status) per solve, for benchmarks
        self._cp_in = self.DeclareVectorInputPort("capture_point", 2)
        self._hz_in = self.DeclareAbstractInputPort("horizon", AbstractValue.Make(object()))
        self._state = declare_plan_state_and_outputs(self, sample_time=params.sample_time)

    def _update(self, context, state):
        previous = context.get_abstract_state(self._state).get_value()
        hz = self._hz_in.Eval(context)
        plan = self.core.solve(
            hz, self._cp_in.Eval(context), previous=previous if previous.zmp is not None else None
        )
        self.solve_log.append(
            (plan.t0, plan.solve_time.copy(), plan.status, plan.solve_cpu_time.copy())
        )
        state.get_mutable_abstract_state(self._state).set_value(plan)
