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
(leg kinematics and collision; unused dF pinned to 0).

``hessian`` and ``linear_cost`` give this QP in [P; dF] (P condensed out of eq. (4)), which is
ill-conditioned: Gamma holds A^k up to A^N = e^{omega N Ts} (about 145 at N = 75), and OSQP
stops on it up to cm from the optimum. OSQP is given the same QP in the CPs instead:
z = [xi_1..xi_N; dF] with P eliminated by eq. (4) solved for the ZMP,
p_k = (xi_{k+1} - A xi_k) / B, i.e. P = L X + c_0 with L = (I_N - A E) / B (E the
subdiagonal shift) and c_0 = -(A / B) xi_0 e_1. Its Hessian 2 diag(w_xi) + 2 w_p L'D'DL is
banded and well conditioned, and the ZMP rows become [L, -S_f] with bounds less c_0
(``program_hessian``, ``program_cost``, ``zmp_map``). The programs are built once (fixed N
and m_max); each solve updates the linear cost, the ZMP rows and the bounds, and runs OSQP
(polishing on: the solution is that of the active set OSQP finds).

What the CP form moves out of the Hessian comes back in the ZMP rows: L inverted is Gamma / B,
so the active rows [L, -S_f] are as ill-conditioned as Gamma (condition number about 2500 with
every sample at a bound). When a push saturates the ZMP over the whole horizon and dF at its
bound, the solution is that vertex and its multipliers grow like A^(N-k) (to about 1e4), which
ADMM, started with zero multipliers (Drake warm-starts the primal only), reaches only after
thousands of iterations. OSQP therefore stops at ``max_iter`` = 500 and, with
``second_attempt``, the interior-point solver Clarabel solves the same program again (about
1.5 ms, insensitive to the active set); only if that fails too does the plan fall back.
"""

import logging
import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from systems.capture_point import (
    cp_discretisation,
    cp_prediction_matrices,
    natural_frequency,
)
from systems.footstep_mpc import CpMpcPlan, FootstepMpc, declare_plan_state_and_outputs
from systems.mpc_horizon import MpcHorizon, to_axes
from systems.validation import require_finite, require_in_range, require_positive

_log = logging.getLogger(__name__)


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
    eps_abs: float = 1e-5  # OSQP absolute tolerance [-]
    eps_rel: float = 1e-5  # OSQP relative tolerance [-]
    max_iter: int = 500  # OSQP iteration limit, then the Clarabel second attempt [-]
    check_termination: int = 5  # OSQP checks its tolerances every this many iterations [-]
    scaling: int = 2  # OSQP Ruiz scaling iterations of the problem data [-]
    second_attempt: bool = True  # Clarabel re-solves an axis OSQP leaves unsolved [-]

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
        require_in_range(f"{prefix}.check_termination", self.check_termination, 1, 1000)
        require_in_range(f"{prefix}.scaling", self.scaling, 0, 100)

    def cp_weights(self) -> np.ndarray:
        """w_xi,k for xi_1..xi_N."""
        w = np.full(self.horizon_samples, self.w_cp_far)
        w[: self.n_near] = self.w_cp_near
        w[0] = self.w_cp_first
        w[-1] = self.w_cp_terminal
        return w


class CpMpc(FootstepMpc):
    """Numpy/MathematicalProgram core: ``solve(horizon, cp)`` -> ``CpMpcPlan``.
    ``footstep_adjustment`` False pins dF to the plan (the previous CP-MPC [11])."""

    def __init__(
        self,
        *,
        params: CpMpcParams,
        com_height: float,
        max_footsteps: int,
        footstep_adjustment: bool = True,
    ):
        params.validate()
        self.params = params
        self.omega = natural_frequency(com_height)
        n, m = params.horizon_samples, int(max_footsteps)
        self.phi, self.gamma = cp_prediction_matrices(self.omega, params.sample_time, n)
        self.w_xi = params.cp_weights()
        diff = np.eye(n) - np.eye(n, k=-1)
        self._diff = diff
        hp = self.gamma.T @ (self.w_xi[:, None] * self.gamma) + params.w_zmp_rate * diff.T @ diff
        self.hessian = np.zeros((n + m, n + m))
        self.hessian[:n, :n] = 2.0 * hp
        self.hessian[n:, n:] = 2.0 * params.w_step * np.eye(m)
        self.a, self.b = cp_discretisation(self.omega, params.sample_time)
        self._zmp_of_cp = (np.eye(n) - self.a * np.eye(n, k=-1)) / self.b
        self._rate_of_cp = rate = diff @ self._zmp_of_cp  # D L: ZMP rates from X
        self.program_hessian = np.zeros((n + m, n + m))
        self.program_hessian[:n, :n] = 2.0 * (
            np.diag(self.w_xi) + params.w_zmp_rate * rate.T @ rate
        )
        self.program_hessian[n:, n:] = 2.0 * params.w_step * np.eye(m)
        self._setup_programs(
            n=n,
            m=m,
            hessian=self.program_hessian,
            params=params,
            polishing=True,
            footstep_adjustment=footstep_adjustment,
            osqp_extra={"check_termination": params.check_termination, "scaling": params.scaling},
            second_attempt=params.second_attempt,
        )

    def rate_offset(self, hz: MpcHorizon, p_last: float, axis: int) -> np.ndarray:
        """e (N,) of the ZMP-rate residuals r = D P - e (eq. 5; D the first difference):
        e_0 = p_{-1} and, with ``rate_about_reference``, e_k += p_ref,k - p_ref,k-1
        (p_ref,-1 = ``hz.p_ref_prev``)."""
        e = np.zeros(self.n)
        e[0] = p_last
        if self.params.rate_about_reference:
            pr = hz.p_ref[:, axis]
            e[0] += pr[0] - hz.p_ref_prev[axis]
            e[1:] = np.diff(pr)
        return e

    def linear_cost(self, hz: MpcHorizon, xi0: float, p_last: float, axis: int) -> np.ndarray:
        """b of the cost 0.5 z'Qz + b'z (Q = ``hessian``) in z = [P; dF] for one axis."""
        n = self.n
        e = self.rate_offset(hz, p_last, axis)
        err0 = self.phi * xi0 - hz.xi_ref[:, axis]
        b = np.zeros(n + self.m)
        b[:n] = 2.0 * (
            self.gamma.T @ (self.w_xi * err0) - self.params.w_zmp_rate * self._diff.T @ e
        )
        return b

    def zmp_map(self, xi0: float):
        """(L (N, N), c_0 (N,), inverse) of P = L X + c_0, X = [xi_1..xi_N], from the measured
        xi_0 = ``xi0`` (eq. (4) solved for p_k); ``inverse(P)`` = Phi xi_0 + Gamma P = X."""
        c0 = np.zeros(self.n)
        c0[0] = -self.a * xi0 / self.b
        return self._zmp_of_cp, c0, lambda zmp: self.phi * xi0 + self.gamma @ zmp

    def program_cost(self, hz: MpcHorizon, xi0: float, p_last: float, axis: int) -> np.ndarray:
        """b of the cost 0.5 z'Qz + b'z (Q = ``program_hessian``) in z = [xi_1..xi_N; dF]:
        -2 w_xi xi_ref + 2 w_p (DL)'(D c_0 - e) on X, 0 on dF (the same cost as
        ``linear_cost``'s up to a constant)."""
        n = self.n
        _, c0, _ = self.zmp_map(xi0)
        rate = self._rate_of_cp
        b = np.zeros(n + self.m)
        b[:n] = 2.0 * (
            -self.w_xi * hz.xi_ref[:, axis]
            + self.params.w_zmp_rate
            * rate.T
            @ (self._diff @ c0 - self.rate_offset(hz, p_last, axis))
        )
        return b

    def solve(self, hz: MpcHorizon, cp, *, previous: CpMpcPlan | None = None) -> CpMpcPlan:
        """Solve both axes at hz.t0 from the measured CP ``cp`` (2, world axes); the plan is in
        the horizon's axes (``hz.yaw``)."""
        cp = np.asarray(cp, dtype=float)
        require_finite("capture_point", cp)
        cp = to_axes(hz.yaw, cp)
        previous = None if previous is None else previous.in_axes(hz.yaw)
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
        zmp, df, times, cpu, ok = self.solve_axes(
            hz,
            costs=[self.program_cost(hz, cp[axis], p_last[axis], axis) for axis in range(2)],
            hessians=[self.program_hessian, self.program_hessian],
            df_bounds=(df_lb, df_ub),
            guess=self._shifted(previous, hz),
            label="CP-MPC",
            log=_log,
            zmp_maps=[self.zmp_map(cp[axis]) for axis in range(2)],
        )
        plan = self._plan(hz, cp, zmp, df, 0.0 if ok else 1.0, times)
        plan.solve_cpu_time = cpu
        plan.second_attempt = self.second_attempts.copy()
        return plan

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
            yaw=hz.yaw,
        )

    def cp_at(self, hz: MpcHorizon, xi: np.ndarray, zmp: np.ndarray) -> np.ndarray:
        """Predicted CP at hz.t_ssp_end, eq. (3) from the sample before it (xi_T)."""
        tau = (hz.t_ssp_end - hz.t0) / hz.sample_time
        if tau <= 0.0:
            return xi[0].copy()
        i = min(int(math.floor(tau)), self.n - 1)
        dt = (tau - i) * hz.sample_time
        return (xi[i] - zmp[i]) * math.exp(self.omega * dt) + zmp[i]


class CpMpcController(LeafSystem):
    """50 Hz CP-MPC. Inputs ``capture_point`` (2), ``horizon`` (abstract MpcHorizon from the
    pattern generator). Outputs ``desired_zmp`` (P_0), ``footstep_displacement`` (dF_1),
    ``cp_end_of_ssp`` (xi_T), ``mpc_status`` (0 solved, 1 fallback), ``solver_stats`` and
    ``plan`` (CpMpcPlan); see ``systems.footstep_mpc.declare_plan_state_and_outputs``."""

    def __init__(
        self,
        *,
        params: CpMpcParams,
        com_height: float,
        max_footsteps: int,
        footstep_adjustment: bool = True,
    ):
        LeafSystem.__init__(self)
        self.core = CpMpc(
            params=params,
            com_height=com_height,
            max_footsteps=max_footsteps,
            footstep_adjustment=footstep_adjustment,
        )
        self._cp_in = self.DeclareVectorInputPort("capture_point", 2)
        self._hz_in = self.DeclareAbstractInputPort("horizon", AbstractValue.Make(object()))
        self._state = declare_plan_state_and_outputs(self, sample_time=params.sample_time)

    def _update(self, context, state):
        previous = context.get_abstract_state(self._state).get_value()
        hz = self._hz_in.Eval(context)
        plan = self.core.solve(
            hz, self._cp_in.Eval(context), previous=previous if previous.zmp is not None else None
        )
        state.get_mutable_abstract_state(self._state).set_value(plan)
