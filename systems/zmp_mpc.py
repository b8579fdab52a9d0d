"""ZMP-tracking MPC with footstep adjustment (Wieber [19], Herdt et al. [20], [21]): method 4.

Per axis the LIPM CoM state x = (c, c_dot, c_ddot) is driven by a piecewise-constant CoM jerk
over N samples of Ts (the CP-MPC's Ts; N = 125, the published 2.5 s, see ``ZmpMpcParams``;
the pattern generator's ``MpcHorizon`` is built with this N when this block is in use):

    x_{k+1} = A x_k + B j_k,  A = [[1, Ts, Ts^2/2], [0, 1, Ts], [0, 0, 1]],
    B = [Ts^3/6, Ts^2/2, Ts],  z_k = c_k - c_ddot_k / omega^2  (the LIPM ZMP).

The measured (c, c_dot) start the prediction; c_ddot_0 is free (on a LIPM the ZMP, hence the
acceleration, can jump), so U = [c_ddot_0, j_0 .. j_{N-2}] maps one-to-one onto the ZMP
samples Z = [z_0 .. z_{N-1}] (the samples of the horizon's ZMP bounds):
Z = Z_s (c, c_dot) + Z_u U with Z_u lower triangular and invertible. The program is written in
the variables [Z; dF] so that its constraints are exactly those of the CP-MPC (A_p = [I_N,
-S_f] from the same ``MpcHorizon``, dF bounds: both are the shared ``FootstepMpc``'s) and
the jerk is the linear map J = J_z Z + J_s (c, c_dot). Cost:

    alpha ||J||^2 + gamma ||Z - Z_ref - S_t dF||^2 + w_f ||dF||^2,

Z_ref the ZMP reference of the pre-planned footsteps (p_ref of the plan in force minus S_t times
the displacement already applied) so that Z_ref + S_t dF is the reference of the shifted
footsteps; S_t = (S_f,lower + S_f,upper) / 2 (equal to S_f in an SSP; in a DSP, where the
reference moves from one foot to the other, half the displacement of the landing foot).
alpha = 1e-6, gamma = 1.0 are the published TOCABI Wieber-MPC weights. No terminal constraint
(as in [19], [21]): the horizon (2.5 s, as on TOCABI) is what keeps the CoM bounded.

Outputs as the CP-MPC's: P_0 = z_0, dF_1, xi_T = c + c_dot / omega of the prediction at the end
of the current SSP (exact jerk integration from the sample before it), status.
"""

import logging
import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from systems.capture_point import natural_frequency
from systems.footstep_mpc import CpMpcPlan, FootstepMpc, declare_plan_state_and_outputs
from systems.mpc_horizon import MpcHorizon, to_axes
from systems.validation import require_finite, require_in_range, require_positive

_log = logging.getLogger(__name__)


@dataclass
class ZmpMpcParams:
    """Horizon, weights and solver settings of the ZMP-MPC (Ts is the CP-MPC's)."""

    # N [-]: 2.5 s at 50 Hz, the published TOCABI Wieber MPC. With the CP-MPC's 1.5 s and
    # alpha = 1e-6 the MPC lets the CP diverge beyond the horizon: standing, its first ZMP is
    # only 0.70 x the CP error (closed loop unstable); with 2.5 s it is 1.18 x (stable)
    horizon_samples: int = 125
    w_jerk: float = 1e-6  # alpha, CoM-jerk weight [s^6/m^2] (published TOCABI Wieber MPC)
    w_zmp: float = 1.0  # gamma, ZMP-tracking weight [1/m^2] (published TOCABI Wieber MPC)
    # w_f, footstep-displacement weight [1/m^2], chosen by the comparison methods' tuning rule
    # (scripts/tune_methods.py) from 1 (= gamma) and 100: with 1 the walk in place lands up to
    # 111 mm off F_des on the whole body, with 100 34 mm
    w_step: float = 100.0
    eps_abs: float = 1e-5  # OSQP absolute tolerance [-]
    eps_rel: float = 1e-5  # OSQP relative tolerance [-]
    max_iter: int = 10000  # OSQP iteration limit [-]

    def validate(self, prefix: str = "zmp_mpc") -> None:
        for name in ("w_jerk", "w_zmp", "w_step", "eps_abs", "eps_rel"):
            require_positive(f"{prefix}.{name}", getattr(self, name))
        require_in_range(f"{prefix}.max_iter", self.max_iter, 10, 10**6)
        require_in_range(f"{prefix}.horizon_samples", self.horizon_samples, 2, 1000)


def jerk_model(omega: float, ts: float, n: int):
    """(A, B, Z_s (n, 2), Z_u (n, n)): Z = Z_s [c, c_dot] + Z_u [c_ddot_0, j_0 .. j_{n-2}]."""
    a = np.array([[1.0, ts, ts * ts / 2.0], [0.0, 1.0, ts], [0.0, 0.0, 1.0]])
    b = np.array([ts**3 / 6.0, ts * ts / 2.0, ts])
    c = np.array([1.0, 0.0, -1.0 / omega**2])
    ca = [c]
    for _ in range(n):
        ca.append(ca[-1] @ a)
    z_s = np.array([row[:2] for row in ca[:n]])
    z_u = np.zeros((n, n))
    for k in range(n):
        z_u[k, 0] = ca[k][2]
        for i in range(k):
            z_u[k, i + 1] = ca[k - 1 - i] @ b
    return a, b, z_s, z_u


class ZmpMpc(FootstepMpc):
    """Numpy/MathematicalProgram core: ``solve(horizon, com, com_velocity)`` -> ``CpMpcPlan``.
    The ZMP constraint, dF bounds and solve loop are the CP-MPC's (``FootstepMpc``)."""

    def __init__(
        self,
        *,
        params: ZmpMpcParams,
        horizon_samples: int,
        sample_time: float,
        com_height: float,
        max_footsteps: int,
        footstep_adjustment: bool = True,
    ):
        params.validate()
        require_in_range("horizon_samples", horizon_samples, 2, 1000)
        require_positive("sample_time", sample_time, unit="s")
        self.params = params
        self.omega = natural_frequency(com_height)
        self.n, self.ts = int(horizon_samples), float(sample_time)
        self.a, self.b, self.z_s, self.z_u = jerk_model(self.omega, self.ts, self.n)
        u_of_z = np.linalg.inv(self.z_u)  # U = u_of_z (Z - Z_s s)
        self.j_z = u_of_z[1:]  # J = J_z Z + J_s s
        self.j_s = -(u_of_z @ self.z_s)[1:]
        self._u_of_z = u_of_z
        # no polishing: OSQP prints "polishing not needed" when nothing is active
        m = int(max_footsteps)
        self._setup_programs(
            n=self.n,
            m=m,
            hessian=np.eye(self.n + m),
            params=params,
            polishing=False,
            footstep_adjustment=footstep_adjustment,
        )

    def cost(self, hz: MpcHorizon, state, axis: int):
        """(Q, b) of the cost 0.5 z'Qz + b'z for one axis; ``state`` = (c, c_dot)."""
        p = self.params
        n = self.n
        s_t = 0.5 * (hz.s_lower[:, :, axis] + hz.s_upper[:, :, axis])
        z_ref = hz.p_ref[:, axis] - s_t @ hz.df_planned[:, axis]
        js = self.j_s @ np.asarray(state, float)
        q = np.zeros((n + self.m, n + self.m))
        q[:n, :n] = p.w_jerk * self.j_z.T @ self.j_z + p.w_zmp * np.eye(n)
        q[:n, n:] = -p.w_zmp * s_t
        q[n:, :n] = -p.w_zmp * s_t.T
        q[n:, n:] = p.w_zmp * s_t.T @ s_t + p.w_step * np.eye(self.m)
        b = np.concatenate([p.w_jerk * self.j_z.T @ js - p.w_zmp * z_ref, p.w_zmp * s_t.T @ z_ref])
        return 2.0 * q, 2.0 * b

    def solve(self, hz: MpcHorizon, com, com_velocity, *, previous=None) -> CpMpcPlan:
        """Solve both axes at hz.t0 from the measured CoM and CoM velocity (2,) each."""
        com = np.asarray(com, float)
        vel = np.asarray(com_velocity, float)
        require_finite("com", com)
        require_finite("com_velocity", vel)
        com, vel = to_axes(hz.yaw, com), to_axes(hz.yaw, vel)  # the horizon's axes
        previous = None if previous is None else previous.in_axes(hz.yaw)
        n, m = self.n, self.m
        if hz.s_lower.shape != (n, m, 2) or hz.p_ref.shape != (n, 2):
            raise ValueError(
                f"horizon has N = {hz.p_ref.shape[0]}, m = {hz.s_lower.shape[1]}: "
                f"the ZMP-MPC was built for N = {n}, m = {m}"
            )
        df_lb, df_ub = self.step_bounds(hz)
        cost_terms = [self.cost(hz, (com[axis], vel[axis]), axis) for axis in range(2)]
        zmp, df, times, cpu, ok = self.solve_axes(
            hz,
            hessians=[q for q, _ in cost_terms],
            costs=[b for _, b in cost_terms],
            df_bounds=(df_lb, df_ub),
            guess=self._shifted(previous, hz),
            label="ZMP-MPC",
            log=_log,
        )
        states = self.predict(com, vel, zmp)
        xi = states[:, 0] + states[:, 1] / self.omega
        return CpMpcPlan(
            t0=hz.t0,
            zmp=zmp,
            df=df,
            xi=xi,
            xi_T=self.cp_at(hz, states, zmp),
            status=0.0 if ok else 1.0,
            first_landing=hz.first_landing,
            solve_time=times,
            solve_cpu_time=cpu,
            yaw=hz.yaw,
        )

    def predict(self, com, com_velocity, zmp) -> np.ndarray:
        """States (N+1, 3, 2): x_0..x_N per axis from the ZMP plan (j_{N-1} = 0)."""
        out = np.zeros((self.n + 1, 3, 2))
        for axis in range(2):
            s = np.array([com[axis], com_velocity[axis]])
            u = self._u_of_z @ (zmp[:, axis] - self.z_s @ s)
            x = np.array([s[0], s[1], u[0]])
            out[0, :, axis] = x
            jerks = np.append(u[1:], 0.0)
            for k in range(self.n):
                x = self.a @ x + self.b * jerks[k]
                out[k + 1, :, axis] = x
        return out

    def jerks(self, com, com_velocity, zmp) -> np.ndarray:
        """(N-1, 2) CoM jerks of a ZMP plan (J = J_z Z + J_s s)."""
        s = np.vstack([com, com_velocity])  # (2, 2): rows c, c_dot; columns axes
        return self.j_z @ zmp + self.j_s @ s

    def cp_at(self, hz: MpcHorizon, states: np.ndarray, zmp: np.ndarray) -> np.ndarray:
        """Predicted CP c + c_dot / omega at hz.t_ssp_end (xi_T): exact jerk integration from
        the last sample before it (``zmp`` unused: kept for the CP-MPC's signature)."""
        tau = max((hz.t_ssp_end - hz.t0) / self.ts, 0.0)
        i = min(int(math.floor(tau)), self.n)
        dt = (tau - i) * self.ts if i < self.n else 0.0
        x = states[i]
        jerk = (states[i + 1, 2] - x[2]) / self.ts if i < self.n else np.zeros(2)
        c = x[0] + x[1] * dt + x[2] * dt**2 / 2.0 + jerk * dt**3 / 6.0
        v = x[1] + x[2] * dt + jerk * dt**2 / 2.0
        return c + v / self.omega


class ZmpMpcController(LeafSystem):
    """50 Hz ZMP-MPC. Inputs ``com`` (2), ``com_velocity`` (2), ``horizon`` (abstract
    MpcHorizon). Outputs as ``CpMpcController``: ``desired_zmp`` (z_0), ``footstep_displacement``
    (dF_1), ``cp_end_of_ssp`` (xi_T), ``mpc_status`` (0 solved, 1 fallback), ``solver_stats``,
    ``plan``."""

    def __init__(
        self,
        *,
        params: ZmpMpcParams,
        horizon_samples: int,
        sample_time: float,
        com_height: float,
        max_footsteps: int,
        footstep_adjustment: bool = True,
    ):
        LeafSystem.__init__(self)
        self.core = ZmpMpc(
            params=params,
            horizon_samples=horizon_samples,
            sample_time=sample_time,
            com_height=com_height,
            max_footsteps=max_footsteps,
            footstep_adjustment=footstep_adjustment,
        )
        self._com_in = self.DeclareVectorInputPort("com", 2)
        self._vel_in = self.DeclareVectorInputPort("com_velocity", 2)
        self._hz_in = self.DeclareAbstractInputPort("horizon", AbstractValue.Make(object()))
        self._state = declare_plan_state_and_outputs(self, sample_time=sample_time)

    def _update(self, context, state):
        previous = context.get_abstract_state(self._state).get_value()
        plan = self.core.solve(
            self._hz_in.Eval(context),
            self._com_in.Eval(context),
            self._vel_in.Eval(context),
            previous=previous if previous.zmp is not None else None,
        )
        state.get_mutable_abstract_state(self._state).set_value(plan)
