"""Desired CoM c^des: the LIPM integrated with the CP-MPC's desired ZMP P_0 (paper Fig. 1).

The paper feeds the IK a desired CoM c^des without spelling out how it is made from the
CP-MPC's output. We make it consistent with the ZMP that the MPC asks for: per axis, the LIPM
(eq. 1, 2) driven by P_0,

    xi_des_dot = omega (xi_des - P_0) - k_xi (xi_des - xi_meas)          (eq. 2 + pull)
    c_des_dot  = omega (xi_des - c_des) - k_c (c_des - c_meas)           (xi = c + c_dot / omega)

so that without the pulls (k_xi = k_c = 0) c_des_ddot = omega^2 (c_des - P_0) (eq. 1) exactly.
The MPC closes the loop because every 50 Hz solve starts from the MEASURED CP. The pull
k_xi ties the integrated CP to the measured one: eq. (2) is unstable (xi_des - xi_meas grows
like e^{omega t} whenever the two differ, e.g. after a push that the position-controlled joints
do not fully follow), and with k_xi > omega the difference decays at k_xi - omega instead; it
also lets the commanded CoM give way to a push (the CoM is commanded where the pushed robot is
going) rather than having the stiff joint PD fight it with a ZMP outside the foot. k_c
(default 5 1/s) pulls c_des to the measured CoM, so that the commanded CoM gives way to a
push within ~0.2 s instead of the joint PD pulling the pushed body back over a saturated ZMP.

Discretisation: the state s = [xi_des, c_des] (per axis) is sampled every ``control_period``
with the exact zero-order-hold solution of the linear ODE s_dot = A s + B u,
u = [P_0, xi_meas, c_meas] held over the period: s+ = A_d s + B_d u, with A_d, B_d from the
matrix exponential of [[A, B], [0, 0]] h (computed once). For k = 0 and a constant P_0 this is
the closed form xi(t) = P_0 + (xi_0 - P_0) e^{omega t},
c(t) = P_0 + (c_0 - P_0) e^{-omega t} + (xi_0 - P_0) sinh(omega t).

This integrator is the one justified state of the per-tick chain (it integrates). It is
initialised from the measured CP and CoM (initialisation event), so a run starts without a jump.

Ports of `ComTrajectory`:
- inputs: `desired_zmp` (2: P_0), `capture_point` (2: measured xi), `com` (3: measured CoM).
- outputs (from the state): `com_desired` (3: c_des x, y and the constant height `com_height`),
  `com_velocity_desired` (3: c_des_dot x, y, 0), `cp_desired` (2: xi_des);
  `com_acceleration_desired` (3: omega^2 (c_des - P_0) x, y, 0; from the state and P_0).
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.capture_point import natural_frequency
from systems.validation import require_finite, require_in_range


@dataclass
class ComTrajectoryParams:
    """Parameters of the desired-CoM integrator."""

    cp_pull_gain: float = 15.0  # k_xi [1/s]: pull of xi_des to the measured CP (> omega: stable)
    com_pull_gain: float = 5.0  # k_c [1/s]: pull of c_des to the measured CoM (0 = none)

    def validate(self, prefix: str = "com_trajectory") -> None:
        require_in_range(f"{prefix}.cp_pull_gain", self.cp_pull_gain, 0.0, 1000.0, unit="1/s")
        require_in_range(f"{prefix}.com_pull_gain", self.com_pull_gain, 0.0, 1000.0, unit="1/s")


def expm(m: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (small dense matrices)."""
    m = np.asarray(m, dtype=float)
    require_finite("expm argument", m)
    norm = float(np.max(np.sum(np.abs(m), axis=1))) if m.size else 0.0
    squarings = max(0, int(math.ceil(math.log2(norm))) + 1) if norm > 0.5 else 0
    a = m / (2.0**squarings)
    result = np.eye(len(m))
    term = np.eye(len(m))
    for k in range(1, 20):
        term = term @ a / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def lipm_closed_form(xi0, c0, zmp, omega: float, t):
    """(xi(t), c(t)) of the LIPM with a constant ZMP (no pulls), per axis; for tests/plots."""
    xi0, c0, zmp = (np.asarray(v, dtype=float) for v in (xi0, c0, zmp))
    y0, x0 = xi0 - zmp, c0 - zmp
    return zmp + y0 * math.exp(omega * t), zmp + x0 * math.exp(-omega * t) + y0 * math.sinh(
        omega * t
    )


class ComTrajectoryCore:
    """Numpy core: state [xi_x, xi_y, c_x, c_y]; ``step`` advances it by one control period.
    ``com_height``: the LIPM height c_z [m] (omega = sqrt(g / c_z)); ``control_period``: the
    sample period of the integrator [s] (the walking loop's control period)."""

    def __init__(
        self, *, params: ComTrajectoryParams, com_height: float = 0.89, control_period=0.0005
    ):
        params.validate()
        require_in_range("com_trajectory com_height", com_height, 0.2, 2.0, unit="m")
        require_in_range("com_trajectory control_period", control_period, 1e-5, 0.02, unit="s")
        self.params = params
        self.com_height, self.control_period = float(com_height), float(control_period)
        self.omega = natural_frequency(com_height)
        w, kx, kc = self.omega, params.cp_pull_gain, params.com_pull_gain
        a = np.array([[w - kx, 0.0], [w, -w - kc]])
        b = np.array([[-w, kx, 0.0], [0.0, 0.0, kc]])
        aug = np.zeros((5, 5))
        aug[:2, :2], aug[:2, 2:] = a, b
        e = expm(aug * self.control_period)
        self.a_d, self.b_d = e[:2, :2].copy(), e[:2, 2:].copy()

    def initial_state(self, capture_point, com) -> np.ndarray:
        """xi_des = measured CP, c_des = measured CoM (x, y)."""
        require_finite("capture_point", capture_point)
        require_finite("com", com)
        return np.array([capture_point[0], capture_point[1], com[0], com[1]], dtype=float)

    def step(self, state, desired_zmp, capture_point, com) -> np.ndarray:
        """State after one control period with the inputs held (exact ZOH discretisation)."""
        s = np.asarray(state, dtype=float)
        p0 = np.asarray(desired_zmp, dtype=float)
        xi_m = np.asarray(capture_point, dtype=float)
        c_m = np.asarray(com, dtype=float)[:2]
        if not (np.isfinite(p0).all() and np.isfinite(xi_m).all() and np.isfinite(c_m).all()):
            require_finite("desired_zmp", p0)
            require_finite("capture_point", xi_m)
            require_finite("com", c_m)
        ad, bd = self.a_d, self.b_d
        xi = ad[0, 0] * s[0:2] + bd[0, 0] * p0 + bd[0, 1] * xi_m + bd[0, 2] * c_m
        c = ad[1, 0] * s[0:2] + ad[1, 1] * s[2:4] + bd[1, 0] * p0 + bd[1, 1] * xi_m
        c = c + bd[1, 2] * c_m
        return np.concatenate([xi, c])

    def com_acceleration(self, state, desired_zmp) -> np.ndarray:
        """The LIPM CoM acceleration of c_des, omega^2 (c_des - P_0) (x, y; eq. 1)."""
        s = np.asarray(state, dtype=float)
        return self.omega**2 * (s[2:4] - np.asarray(desired_zmp, dtype=float))

    def com_velocity(self, state) -> np.ndarray:
        """The LIPM part of c_des_dot, omega (xi_des - c_des) (x, y; the k_c pull excluded)."""
        s = np.asarray(state, dtype=float)
        return self.omega * (s[0:2] - s[2:4])


class ComTrajectory(LeafSystem):
    """LeafSystem adapter of `ComTrajectoryCore` (see the module docstring for the ports)."""

    def __init__(
        self,
        *,
        params: ComTrajectoryParams | None = None,
        com_height: float = 0.89,
        control_period: float = 0.0005,
    ):
        super().__init__()
        self.core = ComTrajectoryCore(
            params=params or ComTrajectoryParams(),
            com_height=com_height,
            control_period=control_period,
        )
        p = self.core
        self._zmp = self.DeclareVectorInputPort("desired_zmp", 2)
        self._cp = self.DeclareVectorInputPort("capture_point", 2)
        self._com = self.DeclareVectorInputPort("com", 3)
        self._xd = self.DeclareDiscreteState(4)
        self.DeclarePeriodicDiscreteUpdateEvent(p.control_period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        state = {self.xd_ticket()}
        self.DeclareVectorOutputPort("com_desired", BasicVector(3), self._calc_com, state)
        self.DeclareVectorOutputPort(
            "com_velocity_desired", BasicVector(3), self._calc_com_velocity, state
        )
        self.DeclareVectorOutputPort("cp_desired", BasicVector(2), self._calc_cp, state)
        self.DeclareVectorOutputPort(
            "com_acceleration_desired",
            BasicVector(3),
            self._calc_com_acceleration,
            state | {self._zmp.ticket()},
        )
        self._height = self.core.com_height

    def _x(self, context) -> np.ndarray:
        return context.get_discrete_state(self._xd).get_value()

    def _initialize(self, context, discrete_state):
        x = self.core.initial_state(self._cp.Eval(context), self._com.Eval(context))
        discrete_state.get_mutable_vector(self._xd).SetFromVector(x)

    def _update(self, context, discrete_state):
        x = self.core.step(
            self._x(context),
            self._zmp.Eval(context),
            self._cp.Eval(context),
            self._com.Eval(context),
        )
        discrete_state.get_mutable_vector(self._xd).SetFromVector(x)

    def _calc_com(self, context, output):
        x = self._x(context)
        output.SetFromVector([x[2], x[3], self._height])

    def _calc_com_velocity(self, context, output):
        v = self.core.com_velocity(self._x(context))
        output.SetFromVector([v[0], v[1], 0.0])

    def _calc_com_acceleration(self, context, output):
        a = self.core.com_acceleration(self._x(context), self._zmp.Eval(context))
        output.SetFromVector([a[0], a[1], 0.0])

    def _calc_cp(self, context, output):
        output.SetFromVector(self._x(context)[0:2])
