"""Instantaneous capture-point feedback control [15] (Englsberger style): method 3 of Sec. VI-B.

Law (per axis, x shown):

    p_des = p_ref + K (xi - xi_ref),   K = 1 + k / omega,

clipped to the ZMP bounds of the current support region. With eq. (2) for the measured CP,
xi_dot = omega (xi - p), and the reference obeying the same dynamics with p_ref,
xi_dot_ref = omega (xi_ref - p_ref), the CP error e = xi - xi_ref follows e_dot = -k e: it
decays as e(t) = e(0) exp(-k t) while the ZMP is not saturated (k = omega (K - 1) [1/s]).

Gain: the published TOCABI "CP feedback -> desired ZMP gain" (controller_params.json, group
zmp_ctrl: 1.4 in x, 1.3 in y) is dimensionless: it multiplies the CP error in metres and gives
a ZMP offset in metres, i.e. it is K above (not k). With omega = sqrt(9.81 / 0.886) = 3.33 1/s
the CP error decays at k = omega (K - 1) = 1.33 1/s (x) and 1.00 1/s (y). They are the
default: the comparison methods' tuning rule (``scripts/tune_methods.py``) keeps a published
value that passes the walk criterion, and with the swing leg's inertial feed-forward and
measured landings method 3 walks in place on the whole body within 5.7 mm of F_des with them.

Inputs are those of ``CpMpcController`` (``capture_point``, ``horizon`` from the pattern
generator) and the outputs are the same, so the block drops in for the CP-MPC:
``desired_zmp`` (p_des), ``footstep_displacement`` (always 0: no footstep variable),
``cp_end_of_ssp`` (eq. (3) with p_des held until the end of the current or upcoming SSP),
``mpc_status`` (always 0). The references at the current instant t0 come from the horizon:
xi_ref(t0) = (xi_ref,1 - B p_ref,0) / A with eq. (4)'s A, B (exact, since p_ref,0 is the
constant ZMP that takes xi_ref(t0) to xi_ref,1), p_ref = p_ref,0, and the ZMP bounds are the
horizon's first sample (no footstep displacement acts on it). The outputs are computed on
demand (no state, no 50 Hz sampling): the law is instantaneous and runs at the rate the
consumer evaluates it (every integrator step on the LIPM).
"""

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.capture_point import cp_discretisation, cp_end_of_step, natural_frequency
from systems.footstep_mpc import SOLVER_STATS_SIZE
from systems.mpc_horizon import MpcHorizon, to_axes, to_world
from systems.validation import require_finite, require_in_range


@dataclass
class CpFeedbackParams:
    """Gains of the instantaneous CP feedback law (the tuning rule's; published 1.4 / 1.3)."""

    gain_x: float = 1.4  # K_x = 1 + k_x / omega [-] (published, zmp_ctrl; kept by the rule)
    gain_y: float = 1.3  # K_y = 1 + k_y / omega [-] (published, zmp_ctrl; kept by the rule)

    def validate(self, prefix: str = "cp_feedback") -> None:
        # K > 1: the CP error must decay (k > 0); K = 1 is open loop, K < 1 diverges
        for name in ("gain_x", "gain_y"):
            require_in_range(f"{prefix}.{name}", getattr(self, name), 1.0, 20.0, low_open=True)

    def gains(self) -> np.ndarray:
        return np.array([self.gain_x, self.gain_y])


class CpFeedback:
    """Numpy core: ``zmp(cp, cp_ref, zmp_ref, lower, upper)`` and ``evaluate(horizon, cp)``."""

    def __init__(self, *, params: CpFeedbackParams, com_height: float):
        params.validate()
        self.params = params
        self.omega = natural_frequency(com_height)
        self.gain = params.gains()

    def decay_rate(self) -> np.ndarray:
        """k = omega (K - 1) [1/s] per axis: e_dot = -k e while unsaturated."""
        return self.omega * (self.gain - 1.0)

    def zmp(self, cp, cp_ref, zmp_ref, lower, upper) -> np.ndarray:
        """p_des = clip(p_ref + K (xi - xi_ref), lower, upper) [m]."""
        for name, v in (
            ("capture_point", cp),
            ("cp_reference", cp_ref),
            ("zmp_reference", zmp_ref),
        ):
            require_finite(name, v)
        p = np.asarray(zmp_ref, float) + self.gain * (
            np.asarray(cp, float) - np.asarray(cp_ref, float)
        )
        return np.clip(p, lower, upper)

    def references(self, hz: MpcHorizon):
        """(xi_ref(t0), p_ref(t0), lower, upper) at the horizon's first sample."""
        a, b = cp_discretisation(self.omega, hz.sample_time)
        xi_ref0 = (hz.xi_ref[0] - b * hz.p_ref[0]) / a
        return xi_ref0, hz.p_ref[0].copy(), hz.zmp_lb[0].copy(), hz.zmp_ub[0].copy()

    def evaluate(self, hz: MpcHorizon, cp):
        """(p_des (2,), xi_T (2,)) at hz.t0: the law and eq. (3) with p_des held to the SSP end
        (``cp`` and both results in world axes; the law acts in the horizon's)."""
        xi_ref0, p_ref, lo, hi = self.references(hz)
        cp = to_axes(hz.yaw, cp)
        p = self.zmp(cp, xi_ref0, p_ref, lo, hi)
        xi_t = cp_end_of_step(cp, p, self.omega, max(hz.t_ssp_end - hz.t0, 0.0))
        return to_world(hz.yaw, p), to_world(hz.yaw, xi_t)


class CpFeedbackController(LeafSystem):
    """Instantaneous CP feedback, ports as ``CpMpcController`` (see the module docstring).

    Inputs ``capture_point`` (2), ``horizon`` (abstract MpcHorizon). Outputs ``desired_zmp`` (2),
    ``footstep_displacement`` (2, zero), ``cp_end_of_ssp`` (2), ``mpc_status`` (1, zero),
    ``solver_stats`` (4, zero); all
    on demand (direct feedthrough)."""

    def __init__(self, *, params: CpFeedbackParams, com_height: float):
        LeafSystem.__init__(self)
        self.core = CpFeedback(params=params, com_height=com_height)
        self._cp_in = self.DeclareVectorInputPort("capture_point", 2)
        self._hz_in = self.DeclareAbstractInputPort("horizon", AbstractValue.Make(object()))
        deps = {self._cp_in.ticket(), self._hz_in.ticket()}
        for name, fn in (
            ("desired_zmp", lambda c: self._value(c)[0]),
            ("cp_end_of_ssp", lambda c: self._value(c)[1]),
        ):
            self.DeclareVectorOutputPort(
                name,
                BasicVector(2),
                self._calc(fn),
                prerequisites_of_calc=deps,
            )
        # no footstep variable, no solve: constant zeros (the MPCs' ports, for the same wiring)
        for name, size in (
            ("footstep_displacement", 2),
            ("mpc_status", 1),
            ("solver_stats", SOLVER_STATS_SIZE),
        ):
            self.DeclareVectorOutputPort(
                name,
                BasicVector(size),
                self._calc(lambda c, size=size: np.zeros(size)),
                prerequisites_of_calc={self.nothing_ticket()},
            )

    def _value(self, context):
        return self.core.evaluate(self._hz_in.Eval(context), self._cp_in.Eval(context))

    @staticmethod
    def _calc(fn):
        def calc(context, output):
            output.SetFromVector(np.asarray(fn(context), dtype=float))

        return calc
