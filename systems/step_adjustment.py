"""Stepping controller: online step location and timing QP, the paper's eq. (7) (Sec. V-A).

Variables z = [F_x, F_y, tau, b_x, b_y]: next step location F^opt, step-time term
tau = exp(w T_ssp^opt), CP offset b. Cost
    w_F/2 ||F - F_nom||^2 + w_tau/2 (tau - tau_nom)^2 + w_b/2 ||b - b_nom||^2
subject to box bounds on F, tau and b and to the CP end-of-step dynamics (eq. (3)) written as
the linear equality  F + b = (xi - F0) e^{-w t} tau + F0.

Nominal values (``nominal_source``, a constructor argument: the comparison method chooses it,
with the weights, see ``diagrams/methods.py``):
- "mpc" (the paper, Sec. V-A): F_nom = F_ref,1 + dF_1, b_nom = xi_T - F_nom with xi_T the
  CP-MPC's predicted CP at the end of the SSP; weights 500:1:1000.
- "pattern" (Khadiv et al. [24], the comparison baseline): F_nom = F_ref,1 and b_nom the CP
  offset of the nominal gait at the end of the SSP, here the walking pattern's (input
  ``plan_cp_offset``: xi_ref(T) - F_ref,1 of the plan, DSP included,
  ``WalkingPattern.plan_cp_offset``); weights 1:5:1000 (KHADIV_WEIGHTS).
- "plan" ([24]'s closed form of that offset, for a gait without DSP): F_nom = F_ref,1 and
  Khadiv's periodic offsets for a step d = F_ref,1 - F0 of duration T_nom: b_x = d_x /
  (e^{wT} - 1), b_y = -d_y / (1 + e^{wT}) (stepping_2022's in-place form). With this gait's
  0.3 s DSP the pattern's b_y is 0.097 m where this gives 0.029 m.

Freezing: once t >= T_des - t_freeze in an SSP the step location and time are frozen
(F_fix, T_fix) and held on ``step_update`` until the SSP ends; the QP keeps running and
``optimal_step`` reports it, with the time pinned to T_fix (the time that will happen) and
F_nom = F_ref,1 + dF_1 still following the MPC's dF_1 (free in the window by default, see
``systems/mpc_horizon.py``), so that F_opt - F_fix is the extra displacement the DSP scaler
(eq. (8)) reacts to. In a DSP (eq. (3)
assumes the ZMP on F0 since the SSP began, which does not hold yet) no QP is solved: both
outputs give the nominal (F_nom, T_nom, b_nom) of the upcoming SSP.
"""

import logging
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.solvers import MathematicalProgram, OsqpSolver, SolverOptions
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.gait_phase import GAIT_PHASE_SIZE, GaitPhase
from systems.mpc_horizon import to_axes, to_world
from systems.qp_logging import solve_logged
from systems.validation import (
    require_choice,
    require_in_range,
    require_length,
    require_nonnegative,
    require_ordered,
    require_positive,
    require_sized_finite,
)

logger = logging.getLogger(__name__)

STATUS_FALLBACK = 1.0  # bit 0 of stepping_status: the latest solve failed, a fallback is used
STATUS_FROZEN = 2.0  # bit 1 of stepping_status: step location and time are frozen
STATUS_RELAXED = 4.0  # bit 2: no point met the b bounds (push beyond them), b bounds dropped

PAPER_WEIGHTS = (500.0, 1.0, 1000.0)  # w_F : w_tau : w_b of the paper's eq. (7) [-]
KHADIV_WEIGHTS = (1.0, 5.0, 1000.0)  # w_F : w_tau : w_b of [24] as compared in Sec. VI-B [-]
NOMINAL_SOURCES = ("mpc", "pattern", "plan")


def check_weights(name: str, weights) -> tuple[float, float, float]:
    """(w_F, w_tau, w_b) as floats; ValueError naming ``name`` unless three positive numbers."""
    require_length(name, weights, 3)
    require_positive(name, weights)
    return tuple(float(w) for w in weights)


@dataclass
class SteppingParams:
    """Bounds, timing and solver settings of the stepping controller (eq. (7)). The weights,
    the nominal source and the on/off switch are the comparison method's (constructor
    arguments of :class:`SteppingCore`)."""

    step_bound_x: float = 0.2  # m, |F_x - F_ref,1,x| (leg reach; = the MPC's dF_x bound)
    step_bound_outward: float = 0.12  # m, F_y - F_ref,1,y away from the support foot
    step_bound_inward: float = 0.05  # m, F_y - F_ref,1,y towards the support foot
    min_step_width: float = 0.15  # m, leg collision: |F_y - F0_y| >= this on the swing side
    # m, |b| x,y; y up to 0.3: on the last step (feet together) b_nom,y is about -0.22 m
    cp_offset_bound: list[float] = field(default_factory=lambda: [0.15, 0.3])
    ssp_time_min: float = 0.4  # s, lower bound on T_ssp^opt
    ssp_time_max: float = 0.8  # s, upper bound on T_ssp^opt
    min_time_remaining: float = 0.1  # s, T_ssp^opt >= t + this (never land in the past)
    freeze_time: float = 0.1  # s, t_freeze: step frozen this long before the SSP ends
    update_period: float = 0.002  # s, solve period (at most 4 ms: decisions.md, Rates)
    solver_tolerance: float = 1e-9  # OSQP eps_abs = eps_rel
    solver_max_iter: int = 1000  # OSQP max_iter (then an exact active-set refinement)

    def validate(self, prefix: str = "stepping") -> None:
        """Raise ValueError naming the field and its allowed range on a bad value."""
        require_length(f"{prefix}.cp_offset_bound", self.cp_offset_bound, 2)
        for name in ("step_bound_x", "step_bound_outward", "step_bound_inward"):
            require_nonnegative(f"{prefix}.{name}", getattr(self, name), unit="m")
        require_nonnegative(f"{prefix}.min_step_width", self.min_step_width, unit="m")
        require_nonnegative(f"{prefix}.cp_offset_bound", self.cp_offset_bound, unit="m")
        require_positive(f"{prefix}.ssp_time_min", self.ssp_time_min, unit="s")
        require_ordered(
            f"{prefix}.ssp_time_min", self.ssp_time_min, f"{prefix}.ssp_time_max", self.ssp_time_max
        )
        require_positive(f"{prefix}.min_time_remaining", self.min_time_remaining, unit="s")
        require_nonnegative(f"{prefix}.freeze_time", self.freeze_time, unit="s")
        require_ordered(
            f"{prefix}.freeze_time", self.freeze_time, f"{prefix}.ssp_time_min", self.ssp_time_min
        )
        require_in_range(f"{prefix}.update_period", self.update_period, 0, 0.004, low_open=True)
        require_in_range(
            f"{prefix}.solver_tolerance", self.solver_tolerance, 0, 1e-7, low_open=True
        )
        require_positive(f"{prefix}.solver_max_iter", self.solver_max_iter)


@dataclass
class StepSolution:
    """One solve of eq. (7): F^opt [m], T_ssp^opt [s], tau = exp(w T), b [m], success flag."""

    step: np.ndarray
    ssp_time: float
    tau: float
    cp_offset: np.ndarray
    success: bool
    relaxed: bool = False  # True when the b bounds were dropped to make eq. (7) feasible


class StepAdjustmentQp:
    """Eq. (7) as ONE MathematicalProgram, built once; each solve updates coefficients/bounds."""

    def __init__(self, *, params: SteppingParams, omega: float, weights=PAPER_WEIGHTS):
        params.validate()
        require_positive("omega", omega, unit="1/s")
        self.params = params
        self.omega = float(omega)
        w_f, w_tau, w_b = self.weights = check_weights("stepping weights", weights)
        self._weights = np.array([w_f, w_f, w_tau, w_b, w_b], dtype=float)
        p = params
        self.prog = MathematicalProgram()
        self.z = self.prog.NewContinuousVariables(5, "z")  # [F_x, F_y, tau, b_x, b_y]
        q = np.diag(self._weights)
        self._cost = self.prog.AddQuadraticCost(q, np.zeros(5), self.z, is_convex=True)
        self._eq = self.prog.AddLinearEqualityConstraint(
            self._eq_matrix(0.0, 0.0), np.zeros(2), self.z
        )
        self._box = self.prog.AddBoundingBoxConstraint(np.full(5, -1.0), np.full(5, 1.0), self.z)
        self.solver = OsqpSolver()
        self.options = SolverOptions()
        sid = self.solver.solver_id()
        for name, value in (
            ("eps_abs", p.solver_tolerance),
            ("eps_rel", p.solver_tolerance),
            ("polishing", 1),
            ("max_iter", int(p.solver_max_iter)),
        ):
            self.options.SetOption(sid, name, value)
        self.last_lower = np.zeros(5)
        self.last_upper = np.zeros(5)

    @staticmethod
    def _eq_matrix(cx: float, cy: float) -> np.ndarray:
        return np.array([[1.0, 0.0, -cx, 1.0, 0.0], [0.0, 1.0, -cy, 0.0, 1.0]])

    def tau(self, ssp_time: float) -> float:
        """tau = exp(w T_ssp) (the paper's substitution that makes eq. (3) linear)."""
        return math.exp(self.omega * ssp_time)

    def bounds(self, *, support_foot, step_reference, elapsed_time, fixed_ssp_time=None):
        """Box bounds on z: F about F_ref,1 (leg reach, leg collision), tau, |b| <= bound."""
        p = self.params
        f0 = np.asarray(support_foot, dtype=float)
        fref = np.asarray(step_reference, dtype=float)
        side = np.sign(fref[1] - f0[1])  # +1: the swing foot lands left of the support foot
        out_y, in_y = p.step_bound_outward, p.step_bound_inward
        lo_y, hi_y = (in_y, out_y) if side >= 0 else (out_y, in_y)
        f_lo = fref - np.array([p.step_bound_x, lo_y])
        f_hi = fref + np.array([p.step_bound_x, hi_y])
        if side > 0:
            f_lo[1] = max(f_lo[1], f0[1] + p.min_step_width)
            f_hi[1] = max(f_hi[1], f_lo[1])
        elif side < 0:
            f_hi[1] = min(f_hi[1], f0[1] - p.min_step_width)
            f_lo[1] = min(f_lo[1], f_hi[1])
        if fixed_ssp_time is not None:
            t_lo = t_hi = float(fixed_ssp_time)
        else:
            t_lo = max(p.ssp_time_min, elapsed_time + p.min_time_remaining)
            t_hi = max(p.ssp_time_max, t_lo)
        b = np.asarray(p.cp_offset_bound, dtype=float)
        lower = np.array([f_lo[0], f_lo[1], self.tau(t_lo), -b[0], -b[1]])
        upper = np.array([f_hi[0], f_hi[1], self.tau(t_hi), b[0], b[1]])
        return lower, upper

    def solve(
        self,
        *,
        capture_point,
        support_foot,
        elapsed_time: float,
        step_nominal,
        ssp_time_nominal: float,
        cp_offset_nominal,
        step_reference,
        fixed_ssp_time: float | None = None,
    ) -> StepSolution:
        """Solve eq. (7) for the current CP xi, support foot F0 and time t since the SSP began."""
        xi = np.asarray(capture_point, dtype=float)
        f0 = np.asarray(support_foot, dtype=float)
        z_nom = np.array(
            [*np.asarray(step_nominal, float), self.tau(ssp_time_nominal), *cp_offset_nominal]
        )
        coeff = (xi - f0) * math.exp(-self.omega * elapsed_time)
        self._cost.evaluator().UpdateCoefficients(
            np.diag(self._weights), -self._weights * z_nom, 0.5 * float(self._weights @ z_nom**2)
        )
        self._eq.evaluator().UpdateCoefficients(self._eq_matrix(coeff[0], coeff[1]), f0)
        lower, upper = self.bounds(
            support_foot=f0,
            step_reference=step_reference,
            elapsed_time=elapsed_time,
            fixed_ssp_time=fixed_ssp_time,
        )
        relaxed = not self.feasible(lower, upper, coeff, f0)
        if relaxed:  # the push is beyond what the b bounds allow: keep F and T bounds only
            lower[3:], upper[3:] = -np.inf, np.inf
        self.last_lower, self.last_upper = lower, upper
        self._box.evaluator().set_bounds(lower, upper)
        result = solve_logged(
            self.solver,
            self.prog,
            None,
            self.options,
            bounds={"z bounds": (lower, upper)},  # the equality rows cannot cross
            log=logger,
            label=f"stepping QP at elapsed time {elapsed_time:.3f} s",
        )
        z = result.GetSolution(self.z)
        ok = bool(result.is_success())
        if not ok and np.all(np.isfinite(z)):  # e.g. max_iter at a degenerate vertex
            z_ref = self.refine(z, z_nom, self._eq_matrix(*coeff), f0, lower, upper)
            ok, z = z_ref is not None, z if z_ref is None else z_ref
        ok = ok and bool(np.all(np.isfinite(z))) and z[2] > 0.0
        if not ok:
            nan2 = np.full(2, np.nan)
            return StepSolution(nan2, math.nan, math.nan, nan2.copy(), False, relaxed)
        t_opt = math.log(z[2]) / self.omega
        return StepSolution(z[:2].copy(), t_opt, float(z[2]), z[3:].copy(), True, relaxed)

    def refine(self, z, z_nom, a, c, lower, upper, max_changes=15):
        """Exact KKT point after an unconverged OSQP solve (primal active-set loop), or None.

        Working set: at first the bounds that the OSQP iterate z violates or touches, else none.
        Solve the equality-constrained QP on the free variables by its KKT system; add the most
        violated bound, or drop the active bound with the most wrong-signed multiplier; repeat.
        """
        width = upper - lower
        span = np.where(np.isfinite(width), np.maximum(width, 1.0), 1.0)
        pinned = width < 1e-12  # the frozen time
        for start in (np.sign(np.maximum(lower - z, 0.0)) * -1 + (z >= upper), np.zeros(5)):
            state = start.astype(int)
            state[pinned] = -1
            x = self._active_set_loop(state, z_nom, a, c, lower, upper, span, pinned, max_changes)
            if x is not None:
                return x
        return None

    def _active_set_loop(self, state, z_nom, a, c, lower, upper, span, pinned, max_changes):
        w = self._weights
        for _ in range(max_changes):
            free = state == 0
            x = np.where(state < 0, lower, np.where(state > 0, upper, 0.0))
            nf = int(free.sum())
            kkt = np.zeros((nf + 2, nf + 2))
            kkt[:nf, :nf] = np.diag(w[free])
            kkt[:nf, nf:], kkt[nf:, :nf] = a[:, free].T, a[:, free]
            rhs = np.concatenate([w[free] * z_nom[free], c - a[:, ~free] @ x[~free]])
            sol = np.linalg.lstsq(kkt, rhs, rcond=None)[0]
            x[free], nu = sol[:nf], sol[nf:]
            mu = -(w * (x - z_nom) + a.T @ nu) * state / w.max()  # >= 0 when the sign is right
            mu[free | pinned] = 0.0
            if np.max(np.abs(a @ x - c)) > 1e-9:  # too many bounds held: release the worst
                if not np.any(mu < 0.0):
                    return None
                state[int(np.argmin(mu))] = 0
                continue
            viol = np.maximum(lower - x, x - upper) / span
            if np.max(viol) > 1e-12:
                k = int(np.argmax(viol))
                state[k] = -1 if x[k] < lower[k] else 1
                continue
            if np.min(mu) < -1e-9:
                state[int(np.argmin(mu))] = 0
                continue
            return x
        return None

    @staticmethod
    def feasible(lower, upper, coeff, support_foot) -> bool:
        """Whether eq. (7)'s constraints admit a point (interval arithmetic, no solver call).

        Some tau in [tau_lo, tau_hi] must give F0_a + c_a tau in [F_lo + b_lo, F_hi + b_hi] for
        both axes a (c = (xi - F0) e^{-wt}). Checking this first spares OSQP's slow
        infeasibility detection.
        """
        t_lo, t_hi = lower[2], upper[2]
        for a in range(2):
            lo = lower[a] + lower[3 + a] - support_foot[a]
            hi = upper[a] + upper[3 + a] - support_foot[a]
            c = coeff[a]
            if abs(c) < 1e-12:
                if not lo <= 0.0 <= hi:
                    return False
                continue
            r1, r2 = lo / c, hi / c
            t_lo, t_hi = max(t_lo, min(r1, r2)), min(t_hi, max(r1, r2))
        return t_lo <= t_hi

    def khadiv_offset(self, *, support_foot, step_reference, ssp_time_nominal: float) -> np.ndarray:
        """Khadiv's periodic CP offsets [24] for the step d = F_ref,1 - F0 of duration T_nom."""
        d = np.asarray(step_reference, float) - np.asarray(support_foot, float)
        e = self.tau(ssp_time_nominal)
        return np.array([d[0] / (e - 1.0), -d[1] / (1.0 + e)])


# Discrete state layout of the stepping controller (one vector, see SteppingCore.update).
_F_DES, _T_DES, _F_OPT, _T_OPT, _B_OPT = slice(0, 2), 2, slice(3, 5), 5, slice(6, 8)
_STATUS, _FROZEN, _STEP_NUMBER = 8, 9, 10
STATE_SIZE = 11


class SteppingCore:
    """Freeze / fallback / enable logic around StepAdjustmentQp (numpy, no Diagram).

    ``update(state, ...)`` maps the previous state vector to the next one: [F_des (2), T_des,
    F_opt (2), T_opt, b (2), status, frozen, step_number]. step_number is the SSP the solution
    is for (k in SSP k, k + 1 in the DSP before it; the pattern generator reports in a DSP the
    index of the SSP that ended and F0, F_ref,1 of the upcoming one).
    """

    def __init__(
        self,
        *,
        params: SteppingParams,
        omega: float,
        nominal_ssp_time: float,
        weights=PAPER_WEIGHTS,
        nominal_source: str = "mpc",
        enabled: bool = True,
    ):
        require_positive("nominal_ssp_time", nominal_ssp_time, unit="s")
        require_choice("stepping nominal_source", nominal_source, NOMINAL_SOURCES)
        self.qp = StepAdjustmentQp(params=params, omega=omega, weights=weights)
        self.params = params
        self.nominal_ssp_time = float(nominal_ssp_time)
        self.nominal_source = nominal_source
        self.enabled = bool(enabled)  # False: fixed footsteps, step_update = (F_ref,1, T_nom)

    def initial_state(self) -> np.ndarray:
        x = np.zeros(STATE_SIZE)
        x[_T_DES] = x[_T_OPT] = self.nominal_ssp_time
        x[_STEP_NUMBER] = -1.0
        return x

    def nominals(
        self, *, support_foot, step_reference, step_displacement, cp_end_of_ssp, plan_cp_offset=None
    ):
        """(F_nom, b_nom) per ``nominal_source`` (Sec. V-A or [24])."""
        fref = np.asarray(step_reference, float)
        if self.nominal_source == "mpc":
            f_nom = fref + np.asarray(step_displacement, float)
            return f_nom, np.asarray(cp_end_of_ssp, float) - f_nom
        if self.nominal_source == "pattern":
            if plan_cp_offset is None:
                raise ValueError("stepping nominal_source 'pattern' needs plan_cp_offset")
            return fref, np.asarray(plan_cp_offset, float).copy()
        b_nom = self.qp.khadiv_offset(
            support_foot=support_foot,
            step_reference=fref,
            ssp_time_nominal=self.nominal_ssp_time,
        )
        return fref, b_nom

    def update(
        self,
        state,
        *,
        capture_point,
        gait_phase,
        step_displacement,
        cp_end_of_ssp,
        plan_cp_offset=None,
    ):
        """One periodic update: solve eq. (7), apply the freeze and the failure fallback.
        ``plan_cp_offset`` (2, the walking pattern's) is read by the "pattern" source only."""
        inputs = [
            ("capture_point", capture_point, 2),
            ("gait_phase", gait_phase, GAIT_PHASE_SIZE),
            ("footstep_displacement", step_displacement, 2),
            ("cp_end_of_ssp", cp_end_of_ssp, 2),
        ]
        if plan_cp_offset is not None:
            inputs.append(("plan_cp_offset", plan_cp_offset, 2))
        require_sized_finite("SteppingController", inputs)
        prev = np.asarray(state, float)
        phase = GaitPhase.from_vector(gait_phase)
        is_ssp, k, t = phase.is_ssp, phase.ssp_index, max(phase.time_in_phase, 0.0)
        # eq. (7) in the support foot's axes (its bounds are along and across that foot)
        yaw = phase.support_yaw
        f0, fref = to_axes(yaw, phase.support_foot), to_axes(yaw, phase.reference_landing)
        xi_world, capture_point = capture_point, to_axes(yaw, capture_point)
        step_displacement, cp_end_of_ssp = (
            to_axes(yaw, step_displacement),
            to_axes(yaw, cp_end_of_ssp),
        )
        if plan_cp_offset is not None:
            plan_cp_offset = to_axes(yaw, plan_cp_offset)
        step_number = k if is_ssp else k + 1
        f_nom, b_nom = self.nominals(
            support_foot=f0,
            step_reference=fref,
            step_displacement=step_displacement,
            cp_end_of_ssp=cp_end_of_ssp,
            plan_cp_offset=plan_cp_offset,
        )
        new = prev.copy()
        new[_STEP_NUMBER] = step_number
        same_step = int(prev[_STEP_NUMBER]) == step_number
        frozen = is_ssp and same_step and prev[_FROZEN] > 0.5
        if not self.enabled or not is_ssp:  # fixed footsteps, or a DSP: the nominal
            f_out = to_world(yaw, f_nom if self.enabled else fref)
            new[_F_DES], new[_T_DES] = f_out, self.nominal_ssp_time
            new[_F_OPT], new[_T_OPT] = f_out, self.nominal_ssp_time
            new[_B_OPT] = to_world(yaw, b_nom)
            new[_STATUS], new[_FROZEN] = 0.0, 0.0
            return new
        sol = self.qp.solve(
            capture_point=capture_point,
            support_foot=f0,
            elapsed_time=t,
            step_nominal=f_nom,
            ssp_time_nominal=self.nominal_ssp_time,
            cp_offset_nominal=b_nom,
            step_reference=fref,
            fixed_ssp_time=prev[_T_DES] if frozen else None,
        )
        status = STATUS_RELAXED if sol.relaxed else 0.0
        if sol.success:
            new[_F_OPT], new[_T_OPT] = to_world(yaw, sol.step), sol.ssp_time
            new[_B_OPT] = to_world(yaw, sol.cp_offset)
        else:
            status += STATUS_FALLBACK
            if not same_step:  # no previous solution for this step: the nominal one
                new[_F_OPT], new[_T_OPT] = to_world(yaw, f_nom), self.nominal_ssp_time
                new[_B_OPT] = to_world(yaw, b_nom)
            log = logger.debug if int(prev[_STATUS]) & int(STATUS_FALLBACK) else logger.warning
            log(
                "stepping QP failed (SSP %d, t = %.3f s, xi = %s): keeping %s step",
                step_number,
                t,
                np.round(xi_world, 4),
                "previous" if same_step else "nominal",
            )
        if not frozen:
            new[_F_DES], new[_T_DES] = new[_F_OPT], new[_T_OPT]
            frozen = is_ssp and t >= new[_T_DES] - self.params.freeze_time - 1e-9
        new[_FROZEN] = 1.0 if frozen else 0.0
        new[_STATUS] = status + (STATUS_FROZEN if frozen else 0.0)
        return new


class SteppingController(LeafSystem):
    """LeafSystem adapter of SteppingCore: eq. (7) solved in a periodic discrete update.

    Inputs: ``capture_point`` (2), ``gait_phase`` (systems/gait_phase.py),
    ``footstep_displacement`` (2: dF_1),
    ``cp_end_of_ssp`` (2: xi_T), ``plan_cp_offset`` (2: the walking pattern's nominal CP
    offset; optional, read by the "pattern" nominal source only). Outputs (read from the
    state, no feedthrough):
    ``step_update`` (3: F_des x,y, T_ssp_des; frozen in the last t_freeze of the SSP),
    ``optimal_step`` (5: F_opt x,y, T_ssp_opt, b_x, b_y), ``stepping_status`` (1: sum of bits
    1 = solve failed, fallback used; 2 = frozen; 4 = b bounds dropped; 0 = solved and free).
    """

    def __init__(
        self,
        *,
        params: SteppingParams,
        omega: float,
        nominal_ssp_time: float,
        weights=PAPER_WEIGHTS,
        nominal_source: str = "mpc",
        enabled: bool = True,
    ):
        super().__init__()
        self.core = SteppingCore(
            params=params,
            omega=omega,
            nominal_ssp_time=nominal_ssp_time,
            weights=weights,
            nominal_source=nominal_source,
            enabled=enabled,
        )
        self._state = self.DeclareDiscreteState(self.core.initial_state())
        self._in = {
            name: self.DeclareVectorInputPort(name, size)  # the port (one lookup per tick less)
            for name, size in (
                ("capture_point", 2),
                ("gait_phase", GAIT_PHASE_SIZE),
                ("footstep_displacement", 2),
                ("cp_end_of_ssp", 2),
                ("plan_cp_offset", 2),
            )
        }
        self.DeclarePeriodicDiscreteUpdateEvent(params.update_period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        tickets = {self.discrete_state_ticket(self._state)}
        for name, size, rows in (
            ("step_update", 3, [0, 1, 2]),
            ("optimal_step", 5, [3, 4, 5, 6, 7]),
            ("stepping_status", 1, [_STATUS]),
        ):
            self.DeclareVectorOutputPort(
                name, size, self._make_output(rows), prerequisites_of_calc=tickets
            )

    def _make_output(self, rows):
        def calc(context, output: BasicVector):
            output.SetFromVector(context.get_discrete_state(self._state).value()[rows])

        return calc

    def _update(self, context, discrete_state):
        def read(name):
            return self._in[name].Eval(context)

        offset = self._in["plan_cp_offset"]
        new = self.core.update(
            context.get_discrete_state(self._state).value(),
            capture_point=read("capture_point"),
            gait_phase=read("gait_phase"),
            step_displacement=read("footstep_displacement"),
            cp_end_of_ssp=read("cp_end_of_ssp"),
            plan_cp_offset=offset.Eval(context) if offset.HasValue(context) else None,
        )
        discrete_state.get_mutable_vector(self._state).SetFromVector(new)
