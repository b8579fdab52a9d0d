"""What the balance MPCs with footstep variables share: the CP-MPC of eq. (4)-(6)
(``systems/cp_mpc.py``) and the ZMP-tracking MPC of [20, 21] (``systems/zmp_mpc.py``).

Both optimise, per axis, z = [P (N ZMP inputs); dF (m footstep displacements)] under the ZMP
constraint of eq. (6), b_p_lo <= A_p [P; dF] <= b_p_hi with A_p = [I_N, -S_f] (S_f kept per
bound side and axis: in a DSP the lower and upper bounds can come from different feet), and
the dF box of the leg's reach (dF pinned to the plan when footstep adjustment is off). They
differ only in their cost. :class:`FootstepMpc` is the shared numpy base (programs built once
and updated per solve, OSQP warm-started from the previous plan shifted by one sample, and,
when OSQP stops without a solution, an optional second attempt by the interior-point solver
Clarabel on the same program);
:func:`declare_plan_state_and_outputs` gives both LeafSystems the same sampled plan state and
output ports.
"""

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.solvers import (
    ClarabelSolver,
    MathematicalProgram,
    OsqpSolver,
    SolutionResult,
    SolverOptions,
)
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.mpc_horizon import MpcHorizon, to_axes, to_world
from systems.qp_logging import solve_logged

SOLVER_STATS_SIZE = 4  # solver_stats port: wall time x, y [s], thread CPU time x, y [s]


def osqp_solver(params, *, polishing: bool, extra: dict | None = None):
    """(OsqpSolver, SolverOptions) with ``params``' eps_abs, eps_rel and max_iter, warm
    starting on, and the further OSQP settings ``extra`` = {name: int} (OSQP 1.x option
    names)."""
    solver, options = OsqpSolver(), SolverOptions()
    sid = solver.solver_id()
    for name, value in (
        ("eps_abs", params.eps_abs),
        ("eps_rel", params.eps_rel),
        ("max_iter", int(params.max_iter)),
        ("polishing", int(polishing)),
        ("warm_starting", 1),
        ("verbose", 0),
        *(extra or {}).items(),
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
class CpMpcPlan:
    """One MPC solution (both axes). zmp (N, 2) = P [m]; df (m, 2) = dF [m]; xi (N+1, 2)
    predicted CP from xi_0 [m]; xi_T the predicted CP at the end of the current SSP [m];
    status 0 solved, 1 fallback; second_attempt 1 on an axis that OSQP left unsolved and the
    second attempt (Clarabel) solved. Every position is in the axes of the horizon it was
    solved on (``yaw``: the world's turned by it); the outputs are in world axes."""

    t0: float = 0.0  # [s] time of the solve
    zmp: np.ndarray | None = None
    df: np.ndarray | None = None
    xi: np.ndarray | None = None
    xi_T: np.ndarray = field(default_factory=lambda: np.zeros(2))
    status: float = 0.0
    first_landing: int = -1
    solve_time: np.ndarray = field(default_factory=lambda: np.zeros(2))  # wall [s] per axis
    solve_cpu_time: np.ndarray = field(default_factory=lambda: np.zeros(2))  # thread CPU [s]
    second_attempt: np.ndarray = field(default_factory=lambda: np.zeros(2))  # per axis [-]
    yaw: float = 0.0  # [rad] the axes of zmp, df, xi and xi_T (MpcHorizon.yaw)

    def __deepcopy__(self, memo) -> "CpMpcPlan":
        """Field by field, arrays copied: the Simulator copies the abstract state at every
        update of the MPC, and copy.deepcopy's generic walk costs several times more."""
        out = object.__new__(CpMpcPlan)
        out.__dict__.update(
            {k: v.copy() if isinstance(v, np.ndarray) else v for k, v in self.__dict__.items()}
        )
        return out

    def in_axes(self, yaw: float) -> "CpMpcPlan":
        """This plan with its positions in the axes turned by ``yaw`` (itself if they are)."""
        if yaw == self.yaw:
            return self
        turn = yaw - self.yaw
        out = dataclasses.replace(self, yaw=yaw, xi_T=to_axes(turn, self.xi_T))
        for name in ("zmp", "df", "xi"):
            value = getattr(self, name)
            setattr(out, name, None if value is None else to_axes(turn, value))
        return out


class FootstepMpc:
    """Base of the balance MPCs: N = ``n`` ZMP samples, m = ``m`` footstep displacements, one
    program per axis (``_axes``) and an OSQP ``solver`` with ``options``, set up by the
    subclass with :meth:`_setup_programs`. ``footstep_adjustment`` False pins dF to the plan
    (the "previous CP-MPC" of [11] and "no stepping"). ``second_attempt`` enables the
    Clarabel re-solve of :meth:`solve_axes`."""

    def _setup_programs(
        self,
        *,
        n,
        m,
        hessian,
        params,
        polishing,
        footstep_adjustment,
        osqp_extra=None,
        second_attempt=False,
    ):
        self.n, self.m = int(n), int(m)
        self.footstep_adjustment = bool(footstep_adjustment)
        self.second_attempt = ClarabelSolver() if second_attempt else None
        self.solver, self.options = osqp_solver(params, polishing=polishing, extra=osqp_extra)
        self._axes = [axis_program(self.n, self.m, hessian) for _ in range(2)]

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
        if self.footstep_adjustment:
            return hz.df_lb, hz.df_ub
        return hz.df_planned, hz.df_planned

    def _shifted(self, previous: CpMpcPlan | None, hz: MpcHorizon):
        """Previous plan moved on by one sample (and by one footstep if a foot has landed)."""
        if previous is None or previous.zmp is None:
            return None
        zmp = np.vstack([previous.zmp[1:], previous.zmp[-1:]])
        shift = max(0, hz.first_landing - previous.first_landing)
        df = np.vstack([previous.df[shift:], np.zeros((min(shift, self.m), 2))])
        return zmp, df

    def solve_axes(
        self, hz: MpcHorizon, *, hessians, costs, df_bounds, guess, label, log, zmp_maps=None
    ):
        """Per axis, update the cost, the ZMP constraint and the dF bounds of the program
        built once, then solve it with OSQP warm-started from ``guess`` (the previous plan
        shifted). The program's variables are z = [x (N); dF (m)]: x = P, or with
        ``zmp_maps`` = per axis (M (N, N), c (N,), x_of) the variables of P = M x + c
        (``x_of(P)`` the inverse map, for the warm start), ``hessians`` and ``costs`` then
        being the cost's in z. When OSQP stops without a solution (e.g. at its iteration
        limit, not on crossed bounds) and the second attempt is on, Clarabel (interior point:
        no warm start, and an iteration count that barely depends on the active set) solves
        the same program again; ``self.second_attempts`` (2,) marks the axes it solved. If
        either axis still fails, both fall back to ``guess`` (or the clipped reference when
        there is none) and a warning is logged. Returns (zmp (N, 2), dF (m, 2), wall times
        (2,), CPU times (2,), ok); the times include the second attempt."""
        n, m = self.n, self.m
        df_lb, df_ub = df_bounds
        zmp, df = np.zeros((n, 2)), np.zeros((m, 2))
        times, cpu, ok = np.zeros(2), np.zeros(2), True
        self.second_attempts = np.zeros(2)
        for axis, (prog, z, cost, zcon, scon) in enumerate(self._axes):
            cost.evaluator().UpdateCoefficients(hessians[axis], costs[axis], 0.0, True)
            a_p, lo, hi = self.zmp_constraint(hz, axis)
            if zmp_maps is not None:  # A_p's P columns are [I_N; I_N]: they become [M; M]
                mat, off, _ = zmp_maps[axis]
                a_p[:n, :n] = a_p[n:, :n] = mat
                lo, hi = lo - np.r_[off, off], hi - np.r_[off, off]
            zcon.evaluator().UpdateCoefficients(a_p, lo, hi)
            scon.evaluator().set_bounds(df_lb[:, axis], df_ub[:, axis])
            x0 = None
            if guess is not None:
                p0 = guess[0][:, axis] if zmp_maps is None else zmp_maps[axis][2](guess[0][:, axis])
                x0 = np.concatenate([p0, guess[1][:, axis]])
            t_start, c_start = time.perf_counter(), time.thread_time()
            result = solve_logged(  # the ZMP rows are one-sided: only the dF bounds can cross
                self.solver,
                prog,
                x0,
                self.options,
                bounds={"dF": (df_lb[:, axis], df_ub[:, axis])},
                log=log,
                label=f"{label} axis {axis} at t = {hz.t0:.3f} s",
            )
            crossed = result.get_solution_result() == SolutionResult.kInvalidInput
            second = None
            if not result.is_success() and not crossed and self.second_attempt is not None:
                second = self.second_attempt.Solve(prog)
            times[axis] = time.perf_counter() - t_start
            cpu[axis] = time.thread_time() - c_start
            sol = result.GetSolution(z) if result.is_success() else None
            if second is not None:
                log.debug(
                    "%s axis %d at t = %.3f s: OSQP %s; Clarabel %s",
                    label,
                    axis,
                    hz.t0,
                    result.get_solution_result(),
                    second.get_solution_result(),
                )
                if second.is_success():
                    sol = second.GetSolution(z)
                    self.second_attempts[axis] = 1.0
            if sol is not None:
                zmp[:, axis], df[:, axis] = sol[:n], sol[n:]
                if zmp_maps is not None:
                    zmp[:, axis] = zmp_maps[axis][0] @ sol[:n] + zmp_maps[axis][1]
            else:
                ok = False
                log.warning(
                    "%s axis %d at t = %.3f s: OSQP %s%s; keeping the previous plan, "
                    "shifted by one sample",
                    label,
                    axis,
                    hz.t0,
                    result.get_solution_result(),
                    " and Clarabel failed" if second is not None else "",
                )
        if not ok:
            if guess is None:
                zmp, df = np.clip(hz.p_ref, hz.zmp_lb, hz.zmp_ub), np.clip(0.0 * df, df_lb, df_ub)
            else:
                zmp, df = guess
        return zmp, df, times, cpu, ok


def _first(rows) -> np.ndarray:
    """The first row of a plan's (k, 2) array, zeros before the first solve."""
    return rows[0] if rows is not None else np.zeros(2)


def declare_plan_state_and_outputs(system: LeafSystem, *, sample_time: float):
    """Declares on ``system`` the sampled plan (abstract state holding a ``CpMpcPlan``, updated
    by ``system._update`` every ``sample_time``) and the outputs every balance MPC shares:
    ``desired_zmp`` (2: P_0 [m]), ``footstep_displacement`` (2: dF_1 [m]), ``cp_end_of_ssp``
    (2: xi_T [m]), ``mpc_status`` (1: 0 solved, 1 fallback), ``solver_stats`` (4: wall time of
    the latest solve per axis x, y [s], its thread CPU time x, y [s]) and ``plan``
    (abstract CpMpcPlan). Returns the state index."""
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
        ("desired_zmp", 2, lambda p: to_world(p.yaw, _first(p.zmp))),
        ("footstep_displacement", 2, lambda p: to_world(p.yaw, _first(p.df))),
        ("cp_end_of_ssp", 2, lambda p: to_world(p.yaw, p.xi_T)),
        ("mpc_status", 1, lambda p: [p.status]),
        (
            "solver_stats",
            SOLVER_STATS_SIZE,
            lambda p: np.concatenate([p.solve_time, p.solve_cpu_time]),
        ),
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
