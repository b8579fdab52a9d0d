"""Velocity feed-forward selection for the joint PD: which joints get the IK's v_des.

The joint PD (systems/joint_pd.py) applies tau = Kp (q_des - q) + Kd (v_des - v) + u_g. The
whole-body IK's v_des is the finite difference of its successive solutions (on-demand, in
time). Two facts decide where that feed-forward may be used:

- without it (v_des = 0, the published tau = Kp (q_ref - q) - Kd qdot + g) a moving joint
  lags its reference by Kd / Kp ~ 90 / 2100 = 43 ms: the swing ankle then tilts the swinging
  foot by ~0.06 rad and the foot lands on its heel, off its plan;
- on an ankle of a foot ON THE GROUND the reference carries the ZMP controller's 2 kHz
  admittance offsets (systems/zmp_controller.py), and their finite difference through Kd
  closes a loop of gain K_ankle * Kd ~ 0.1 * 90 = 9 per sample: a period-2 oscillation.

Mode "legs_swing_ankle" (default) keeps v_des on every leg joint except the ankle joints of
the feet in contact per the gait phase (the stance foot in an SSP; both feet in a DSP);
"legs_without_ankles" drops every ankle; "all" keeps all; "none" drops all (published law).
Waist, arms and head have v_des = 0 from the IK anyway.

Ports of `VelocityFeedforward` (on-demand output, no state):
- inputs: `desired_state` (66: q_des, v_des in models.ACTUATED_JOINT_NAMES order),
  `gait_phase` (systems/gait_phase.py: the SSP flag and support side are read).
- output: `desired_state` (66: q_des, v_des with the dropped entries set to 0).
"""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

import models
from systems.gait_phase import GAIT_PHASE_SIZE, GaitPhase
from systems.validation import require_choice

MODES = ("none", "legs_without_ankles", "legs_swing_ankle", "all")
_NAMES = models.ACTUATED_JOINT_NAMES
_LEG = np.array([n in models.LEG_JOINT_NAMES for n in _NAMES], dtype=float)
_ANKLE_L = np.array([n.startswith("L_Ankle") for n in _NAMES])
_ANKLE_R = np.array([n.startswith("R_Ankle") for n in _NAMES])


def feedforward_mask(mode: str, gait_phase) -> np.ndarray:
    """(33,) 1.0 where v_des is kept, 0.0 where it is dropped (see the module docstring)."""
    require_choice("velocity_feedforward", mode, MODES)
    if mode == "none":
        return np.zeros(len(_NAMES))
    if mode == "all":
        return np.ones(len(_NAMES))
    mask = _LEG.copy()
    if mode == "legs_without_ankles":
        mask[_ANKLE_L | _ANKLE_R] = 0.0
        return mask
    phase = GaitPhase.from_vector(gait_phase)
    if phase.is_ssp:  # SSP: the support foot's ankle
        mask[_ANKLE_L if phase.left_support else _ANKLE_R] = 0.0
    else:
        mask[_ANKLE_L | _ANKLE_R] = 0.0
    return mask


class VelocityFeedforward(LeafSystem):
    """See the module docstring."""

    def __init__(self, *, mode: str = "legs_swing_ankle"):
        super().__init__()
        require_choice("velocity_feedforward", mode, MODES)
        self.mode = mode
        n = len(_NAMES)
        self._n = n
        self._in = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._gait = self.DeclareVectorInputPort("gait_phase", GAIT_PHASE_SIZE)
        self.DeclareVectorOutputPort("desired_state", BasicVector(2 * n), self._calc)

    def _calc(self, context, output):
        x = np.array(self._in.Eval(context), dtype=float)
        x[self._n :] *= feedforward_mask(self.mode, self._gait.Eval(context))
        output.SetFromVector(x)
