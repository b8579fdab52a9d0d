"""ZMP controller: admittance control of the feet that realises the desired ZMP P_0.

The paper's Fig. 1: "The ZMP controller calculates the position and orientation, de_{L,R}, of
both feet based on the admittance control [9] to achieve the first desired ZMP, P_0" (P_0 from
the CP-MPC, eq. (6)). [9] is Kajita et al. 2010, "Biped walking stabilization based on linear
inverted pendulum tracking". Three parts:

(a) ZMP split. alpha = position of P_0 projected on the segment right ankle -> left ankle,
    clipped to [0, 1], low-pass filtered at `alpha_cutoff_hz` (6 Hz) in DSP; in SSP alpha = 1
    (left support) or 0 (right support), per the gait phase's support side. Desired vertical
    forces f_L = alpha F, f_R = (1 - alpha) F with F = m g + `force_offset`. Desired ankle torques
    distribute the residual moment in proportion to the forces (Kajita's tau_L = alpha tau_0):
    with delta = P_0 - (alpha a_L + (1 - alpha) a_R), tau_i = (delta_y f_i, -delta_x f_i), i.e.
    each foot's CoP is a_i + delta, so the combined CoP is exactly P_0 (for any alpha, e.g. the
    filtered one) unless the `max_ankle_torque` clamp acts.
(b) Ankle-torque admittance, per foot and axis (roll about world x, pitch about world y):
    d(theta)/dt = K (tau_meas - tau_des) - leak theta, |theta| <= limit.
(c) Foot-force-difference control (DSP): with df = f_L - f_R,
    d(dz)/dt = K_f (df_des - df_meas) - leak_f dz, |dz| <= limit; dz_L = -dz/2, dz_R = +dz/2.

Sign conventions (world-aligned axes, metres, N, N m):
- a wrench input is [tau_x, tau_y, tau_z, f_x, f_y, f_z], the wrench the GROUND exerts ON the
  foot (f_z > 0 in contact), torque about the foot's ankle point, which lies
  `wrench_reference_height` (0.1585 m) above the sole point below it. The controller shifts the
  torque to that sole point, tau_sole = tau + (-h f_y, h f_x, 0), so that
  tau_sole_x = (c_y - a_y) f_z and tau_sole_y = -(c_x - a_x) f_z for the CoP c and the foot
  point a (= foot_positions). Desired torques are about the same sole point (= about the ankle,
  since the desired horizontal force is zero).
- a positive roll offset turns the foot about +x (its +y edge up), which moves its CoP to -y
  and lowers tau_x; a positive pitch offset turns it about +y (toe down), which moves the CoP to
  +x and lowers tau_y. Hence the stabilising sign K (tau_meas - tau_des) in (b). (This is the
  familiar K (tau_des - tau_meas) written with the foot's torque on the ground.)
- dz > 0 raises the right foot and lowers the left one: a foot that carries more than its
  desired share of the weight is lifted.

State (the one justified state): discrete, [alpha_f, dz, roll_L, pitch_L, roll_R, pitch_R],
updated by a periodic event every `control_period` (the admittance integrators and the
alpha filter truly run at the control rate, and the measured wrench of the discrete plant
is piecewise constant over that period). Each leaky integrator is discretised exactly for an
input held over the period, x+ = e^{-leak dt} x + (1 - e^{-leak dt}) / leak * u, then clamped,
so its fixed point is exactly u / leak and it is stable for any leak dt.

Ports of `ZmpController`:
- inputs: `desired_zmp` (2: P_0), `gait_phase` (GAIT_PHASE_SIZE, systems/gait_phase.py),
  `foot_positions` (4: left x, y, right x, y, the sole points below the ankles),
  `left_foot_wrench`, `right_foot_wrench` (6),
  `foot_yaws` (2: left, right yaw of the foot targets [rad]; optional, 0 when unconnected).
- outputs: `left_foot_offset`, `right_foot_offset` (3: dz [m], roll [rad], pitch [rad], to add
  to the desired foot pose: de_L, de_R; read from the state; the admittance tilts about the
  world's x and y axes, turned into each foot's roll and pitch by its yaw), `desired_foot_loads`
  (7: alpha, f_Lz, tau_Lx, tau_Ly, f_Rz, tau_Rx, tau_Ry; computed on demand).
"""

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from systems.gait_phase import GAIT_PHASE_SIZE, GaitPhase
from systems.mpc_horizon import to_axes
from systems.validation import (
    require_all_finite,
    require_choice,
    require_in_range,
    require_positive,
)

FOOT_POINTS = ("measured", "plan")  # sources of the ZMP controller's foot points


@dataclass
class ZmpControllerParams:
    """Parameters of the ZMP controller (published simulation gains, group `zmp_ctrl`)."""

    mass: float = 95.6  # kg, total robot mass m
    gravity: float = 9.81  # m/s^2
    force_offset: float = 0.0  # N, added to m g in the desired forces (real robot: 52)
    alpha_cutoff_hz: float = 6.0  # Hz, low-pass cut-off of the distribution ratio alpha
    ankle_torque_gain: float = 0.1  # rad/(N m s), K of the ankle-torque admittance
    ankle_torque_leak: float = 50.0  # 1/s, leak of the ankle offsets
    ankle_angle_limit: float = 0.15  # rad, clamp of the roll and pitch offsets
    force_diff_gain: float = 5e-4  # m/(N s), K_f of the force-difference control
    force_diff_leak: float = 3.0  # 1/s, leak of dz
    force_diff_limit: float = 0.02  # m, clamp of dz
    force_control_in_ssp: bool = False  # also run (c) in SSP (else dz only leaks there)
    max_ankle_torque: float = 100.0  # N m, clamp of each desired ankle torque component
    wrench_reference_height: float = 0.1585  # m, height above the sole of the wrench point
    # foot points a of the split and the desired torques: "measured" (the state estimator's
    # sole points, where the measured torques are taken) or "plan" (the pattern generator's
    # footholds); the walking builder wires the one named here to ``foot_positions``
    foot_points: str = "plan"

    def validate(self, prefix: str = "zmp_controller") -> None:
        require_in_range(f"{prefix}.mass", self.mass, 1.0, 500.0, unit="kg")
        require_in_range(f"{prefix}.gravity", self.gravity, 0.0, 20.0, unit="m/s^2", low_open=True)
        require_in_range(f"{prefix}.force_offset", self.force_offset, -500.0, 500.0, unit="N")
        require_in_range(
            f"{prefix}.alpha_cutoff_hz", self.alpha_cutoff_hz, 0.0, 1000.0, unit="Hz", low_open=True
        )
        require_in_range(f"{prefix}.ankle_torque_gain", self.ankle_torque_gain, 0.0, 10.0)
        require_in_range(f"{prefix}.ankle_torque_leak", self.ankle_torque_leak, 0.0, 1e4)
        require_in_range(
            f"{prefix}.ankle_angle_limit",
            self.ankle_angle_limit,
            0.0,
            0.5,
            unit="rad",
            low_open=True,
        )
        require_in_range(f"{prefix}.force_diff_gain", self.force_diff_gain, 0.0, 0.1)
        require_in_range(f"{prefix}.force_diff_leak", self.force_diff_leak, 0.0, 1e4)
        require_in_range(
            f"{prefix}.force_diff_limit", self.force_diff_limit, 0.0, 0.1, unit="m", low_open=True
        )
        require_positive(f"{prefix}.max_ankle_torque", self.max_ankle_torque, unit="N m")
        require_in_range(
            f"{prefix}.wrench_reference_height", self.wrench_reference_height, 0.0, 0.5, unit="m"
        )
        require_choice(f"{prefix}.foot_points", self.foot_points, FOOT_POINTS)
        if self.mass * self.gravity + self.force_offset <= 0.0:
            raise ValueError(f"{prefix}.force_offset = {self.force_offset:g} N: m g + offset <= 0")


def _clamp(v: float, limit: float) -> float:
    return limit if v > limit else (-limit if v < -limit else v)


def distribution_ratio(p0, left_xy, right_xy) -> float:
    """alpha: share of the weight on the left foot from P_0's projection on right -> left."""
    dx, dy = left_xy[0] - right_xy[0], left_xy[1] - right_xy[1]
    n2 = dx * dx + dy * dy
    if n2 < 1e-12:
        return 0.5
    a = ((p0[0] - right_xy[0]) * dx + (p0[1] - right_xy[1]) * dy) / n2
    return float(min(max(a, 0.0), 1.0))


def split_zmp(p0, left_xy, right_xy, alpha: float, total_force: float, max_torque=np.inf):
    """Desired vertical forces and sole-point torques (roll, pitch) that realise P_0.

    Returns (f_L, f_R, tau_L, tau_R) with tau = [tau_x, tau_y] about each foot's sole point.
    """
    f_l, f_r = alpha * total_force, (1.0 - alpha) * total_force
    dx = p0[0] - (alpha * left_xy[0] + (1.0 - alpha) * right_xy[0])
    dy = p0[1] - (alpha * left_xy[1] + (1.0 - alpha) * right_xy[1])
    tau_l = np.array([_clamp(dy * f_l, max_torque), _clamp(-dx * f_l, max_torque)])
    tau_r = np.array([_clamp(dy * f_r, max_torque), _clamp(-dx * f_r, max_torque)])
    return f_l, f_r, tau_l, tau_r


def combined_cop(left_xy, right_xy, f_l, f_r, tau_l, tau_r) -> np.ndarray:
    """Centre of pressure of both feet from vertical forces and sole-point torques."""
    a_l, a_r = np.asarray(left_xy, dtype=float), np.asarray(right_xy, dtype=float)
    moment = f_l * a_l + f_r * a_r + np.array([-tau_l[1] - tau_r[1], tau_l[0] + tau_r[0]])
    return moment / (f_l + f_r)


def leaky_coefficients(leak: float, dt: float) -> tuple[float, float]:
    """(decay, gain) of the exact zero-order-hold step of dx/dt = u - leak x over dt."""
    decay = float(np.exp(-leak * dt))
    gain = dt if leak * dt < 1e-12 else float(-np.expm1(-leak * dt) / leak)
    return decay, gain


def leaky_integrator_step(x, u, leak: float, dt: float, limit: float):
    """One exact zero-order-hold step of dx/dt = u - leak x, then |x| <= limit."""
    decay, gain = leaky_coefficients(leak, dt)
    return np.clip(decay * np.asarray(x, dtype=float) + gain * np.asarray(u), -limit, limit)


class ZmpControllerCore:
    """Numpy core of the ZMP controller. State: [alpha_f, dz, roll_L, pitch_L, roll_R, pitch_R]."""

    def __init__(self, *, params: ZmpControllerParams, control_period: float = 0.0005):
        params.validate()
        require_in_range("zmp_controller control_period", control_period, 1e-5, 0.01, unit="s")
        self.params = params
        self.control_period = dt = float(control_period)  # [s] admittance update period
        self._beta = float(-np.expm1(-2.0 * np.pi * params.alpha_cutoff_hz * dt))
        self._ankle = leaky_coefficients(params.ankle_torque_leak, dt)
        self._force = leaky_coefficients(params.force_diff_leak, dt)

    @property
    def total_force(self) -> float:
        p = self.params
        return p.mass * p.gravity + p.force_offset

    def _raw_alpha(self, p0, gait_phase, feet):
        phase = GaitPhase.from_vector(gait_phase)
        if phase.is_ssp:
            return (1.0 if phase.left_support else 0.0), True
        return distribution_ratio(p0, feet[0:2], feet[2:4]), False

    def initial_state(self, p0=None, gait_phase=None, feet=None) -> np.ndarray:
        """Zero offsets; alpha_f from the inputs if given (no start-up transient), else 0.5."""
        x = np.zeros(6)
        x[0] = 0.5 if p0 is None else self._raw_alpha(p0, gait_phase, feet)[0]
        return x

    def desired_loads(self, x, p0, gait_phase, feet, *, checked=False):
        """(alpha, f_L, f_R, tau_L, tau_R) for this tick (alpha filtered from x[0] in DSP)."""
        if not checked:
            require_all_finite(
                (("desired_zmp", p0), ("gait_phase", gait_phase), ("foot_positions", feet))
            )
        raw, ssp = self._raw_alpha(p0, gait_phase, feet)
        alpha = raw if ssp else float(x[0] + self._beta * (raw - x[0]))
        f_l, f_r, tau_l, tau_r = split_zmp(
            p0, feet[0:2], feet[2:4], alpha, self.total_force, self.params.max_ankle_torque
        )
        return alpha, f_l, f_r, tau_l, tau_r

    def sole_torques(self, wrench) -> np.ndarray:
        """Measured [tau_x, tau_y] shifted from the ankle point to the sole point below it."""
        w = wrench
        h = self.params.wrench_reference_height
        return np.array([w[0] - h * w[4], w[1] + h * w[3]])

    def update(self, x, p0, gait_phase, feet, wrench_l, wrench_r, loads=None) -> np.ndarray:
        """One control period of (a), (b), (c): the new state. ``loads``: this tick's
        ``desired_loads(x, p0, gait_phase, feet)`` if already computed."""
        p = self.params
        require_all_finite(
            (
                ("desired_zmp", p0),
                ("gait_phase", gait_phase),
                ("foot_positions", feet),
                ("left_foot_wrench", wrench_l),
                ("right_foot_wrench", wrench_r),
            )
        )
        if loads is None:
            loads = self.desired_loads(x, p0, gait_phase, feet, checked=True)
        alpha, f_l, f_r, tau_l, tau_r = loads
        phase = GaitPhase.from_vector(gait_phase)
        ssp, left_support = phase.is_ssp, phase.left_support
        err = np.zeros(4)
        if (not ssp) or left_support:
            err[0:2] = self.sole_torques(wrench_l) - tau_l
        if (not ssp) or not left_support:
            err[2:4] = self.sole_torques(wrench_r) - tau_r
        new = np.empty(6)
        new[0] = alpha
        decay, gain = self._ankle
        k, lim = p.ankle_torque_gain, p.ankle_angle_limit
        for i in range(4):
            new[2 + i] = _clamp(decay * x[2 + i] + gain * k * err[i], lim)
        use_force = (not ssp) or p.force_control_in_ssp
        df_err = (f_l - f_r) - (wrench_l[5] - wrench_r[5]) if use_force else 0.0
        decay, gain = self._force
        new[1] = _clamp(decay * x[1] + gain * p.force_diff_gain * df_err, p.force_diff_limit)
        return new

    @staticmethod
    def offsets(x, foot_yaws=None):
        """de_L, de_R: [dz, roll, pitch] of each foot; roll and pitch about the world's x and y
        axes, or with ``foot_yaws`` (2: left, right [rad]) about each foot's own (its
        RollPitchYaw angles after its yaw: the world-axis tilt turned by -yaw)."""
        left, right = np.array([-0.5 * x[1], x[2], x[3]]), np.array([0.5 * x[1], x[4], x[5]])
        if foot_yaws is not None:
            for offset, yaw in zip((left, right), foot_yaws, strict=True):
                offset[1:] = to_axes(float(yaw), offset[1:])
        return left, right


class ZmpController(LeafSystem):
    """Foot pose offsets de_L, de_R that realise the desired ZMP (see the module docstring)."""

    def __init__(
        self, *, params: ZmpControllerParams | None = None, control_period: float = 0.0005
    ):
        super().__init__()
        self._core = ZmpControllerCore(
            params=params or ZmpControllerParams(), control_period=control_period
        )
        p = self._core
        self._zmp = self.DeclareVectorInputPort("desired_zmp", 2)
        self._gait = self.DeclareVectorInputPort("gait_phase", GAIT_PHASE_SIZE)
        self._feet = self.DeclareVectorInputPort("foot_positions", 4)
        self._wl = self.DeclareVectorInputPort("left_foot_wrench", 6)
        self._wr = self.DeclareVectorInputPort("right_foot_wrench", 6)
        self._yaws = self.DeclareVectorInputPort("foot_yaws", 2)
        self._xd = self.DeclareDiscreteState(self._core.initial_state())
        self.DeclarePeriodicDiscreteUpdateEvent(p.control_period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        state = {self.xd_ticket(), self._yaws.ticket()}
        self.DeclareVectorOutputPort(
            "left_foot_offset", 3, lambda c, o: o.SetFromVector(self._offsets(c)[0]), state
        )
        self.DeclareVectorOutputPort(
            "right_foot_offset", 3, lambda c, o: o.SetFromVector(self._offsets(c)[1]), state
        )
        loads_deps = {self.xd_ticket()} | {
            self.input_port_ticket(port.get_index()) for port in (self._zmp, self._gait, self._feet)
        }
        # this tick's loads, shared by the update and the output (one split per tick)
        self._loads = self.DeclareCacheEntry(
            "desired foot loads",
            ValueProducer(allocate=lambda: AbstractValue.Make(()), calc=self._desired_loads),
            loads_deps,
        )
        self.DeclareVectorOutputPort(
            "desired_foot_loads", 7, self._calc_loads, {self._loads.ticket()}
        )

    def _x(self, context):
        return context.get_discrete_state(self._xd).get_value()

    def _offsets(self, context):
        yaws = self._yaws.Eval(context) if self._yaws.HasValue(context) else None
        if yaws is not None and not yaws.any():  # feet not turned: world axes are theirs
            yaws = None
        return self._core.offsets(self._x(context), yaws)

    def _initialize(self, context, discrete_state):
        x = self._core.initial_state(
            self._zmp.Eval(context), self._gait.Eval(context), self._feet.Eval(context)
        )
        discrete_state.get_mutable_vector(self._xd).SetFromVector(x)

    def _update(self, context, discrete_state):
        x = self._core.update(
            self._x(context),
            self._zmp.Eval(context),
            self._gait.Eval(context),
            self._feet.Eval(context),
            self._wl.Eval(context),
            self._wr.Eval(context),
            loads=self._loads.Eval(context),
        )
        discrete_state.get_mutable_vector(self._xd).SetFromVector(x)

    def _desired_loads(self, context, abstract_value):
        abstract_value.set_value(
            self._core.desired_loads(
                self._x(context),
                self._zmp.Eval(context),
                self._gait.Eval(context),
                self._feet.Eval(context),
            )
        )

    def _calc_loads(self, context, output):
        alpha, f_l, f_r, tau_l, tau_r = self._loads.Eval(context)
        output.SetFromVector([alpha, f_l, tau_l[0], tau_l[1], f_r, tau_r[0], tau_r[1]])
