"""Desired joint accelerations of the swing leg: the second difference of the IK's q^des.

Feeds ``joint_accelerations`` of the gravity feed-forward (systems/joint_pd.py), so that the
swing leg's own inertia (its lift and descent, 10-25 rad/s^2 at the hip and knee) is fed
forward instead of being left to the joint PD (docs/decisions.md, "Swing-leg inertial
feed-forward").
"""

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

from systems.gait_phase import GAIT_PHASE_SIZE, GaitPhase
from systems.validation import require_positive


def span_ticks(span: float, period: float) -> int:
    """The even number of ``period`` ticks nearest to ``span`` [s] (at least 2)."""
    return max(2, 2 * round(span / (2.0 * period)))


class DesiredAcceleration(LeafSystem):
    """Finite-difference accelerations of the swing leg's desired joint angles.

    Input ``desired_state`` (2 n: q_des, v_des in actuator order, the IK's; q_des is used),
    ``gait_phase`` (systems/gait_phase.py); output ``acceleration`` (n, actuator order): in
    an SSP, on the swing leg's joints (``left_leg``/``right_leg``: their actuator indices),
    the second difference (q(k) - 2 q(k-m) + q(k-2m)) / (m period)^2 over ``span`` = m ticks
    (the acceleration about m ticks ago); 0 elsewhere, in a DSP and on the first 2 m ticks of
    a swing. The IK's solution ripples at half the tick rate (about 0.1 mrad, which a
    one-tick second difference turns into +-100 rad/s^2); an even m cancels that ripple.
    The legs on the ground are left out: the ankle admittance makes their angles ripple more,
    and their motion is the body's, which the CoM term already feeds forward. Discrete state,
    updated every ``period`` (an unrestricted update, as the IK's memory)."""

    def __init__(self, *, n: int, left_leg, right_leg, period: float, span: int = 4):
        super().__init__()
        require_positive("DesiredAcceleration period", period, unit="s")
        if int(span) < 1:
            raise ValueError(f"DesiredAcceleration span = {span}: must be >= 1 tick")
        self._n, self._dt, self._m = int(n), float(period), int(span)
        left, right = np.asarray(left_leg, int), np.asarray(right_leg, int)
        self._joints = np.concatenate([left, right])  # the leg joints whose q_des is kept
        self._nl = len(self._joints)
        # per swinging leg: (its actuator indices, its columns among the kept joints)
        self._legs = {
            True: (right, np.arange(len(left), self._nl)),
            False: (left, np.arange(len(left))),
        }
        self.DeclareVectorInputPort("desired_state", 2 * self._n)
        self._gait = self.DeclareVectorInputPort("gait_phase", GAIT_PHASE_SIZE)
        # state: [leg joints' q(k-1) .. q(k-2m) (2 m n_legs), acceleration (n), swinging side
        # (1: right, -1: left, 0: none), ticks of this swing so far]
        self._h = 2 * self._m * self._nl
        self._xd = self.DeclareDiscreteState(self._h + self._n + 2)
        # unrestricted, as the IK's memory store: computed from the context before any update
        # of this instant, so it reads the q_des the plant steps with (a discrete update would
        # see the IK's stored memory and make it solve a second time per tick)
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._dt, 0.0, self._update)
        self.DeclareVectorOutputPort("acceleration", self._n, self._calc, {self.xd_ticket()})

    def _calc(self, context, output):
        x = context.get_discrete_state(self._xd).get_value()
        output.SetFromVector(x[self._h : self._h + self._n])

    def _update(self, context, state) -> EventStatus:
        n, m, h, nl = self._n, self._m, self._h, self._nl
        x = context.get_discrete_state(self._xd).get_value()
        q = self.get_input_port(0).Eval(context)[self._joints]  # the legs' q_des
        history = np.concatenate([q, x[: h - nl]])  # q(k), q(k-1), .., q(k-2m+1)
        phase = GaitPhase.from_vector(self._gait.Eval(context))
        a = np.zeros(n)
        side, ticks = 0.0, 0.0
        if phase.is_ssp and phase.support_side != 0.0:
            right = bool(phase.left_support)  # left support: the right leg swings
            side = 1.0 if right else -1.0
            ticks = x[h + n + 1] + 1.0 if x[h + n] == side else 1.0
            if ticks > 2 * m:
                legs, cols = self._legs[right]
                q_m = x[(m - 1) * nl : m * nl]  # q(k-m)
                q_2m = x[(2 * m - 1) * nl : 2 * m * nl]  # q(k-2m)
                a[legs] = (q[cols] - 2.0 * q_m[cols] + q_2m[cols]) / (m * self._dt) ** 2
        state.get_mutable_discrete_state(self._xd).SetFromVector(
            np.concatenate([history, a, [side, ticks]])
        )
        return EventStatus.Succeeded()
