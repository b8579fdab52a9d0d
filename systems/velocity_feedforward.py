"""Velocity feed-forward selection for the joint PD: which joints get the IK's v_des.

The joint PD (systems/joint_pd.py) applies tau = Kp (q_des - q) + Kd (v_des - v) + u_g. The
whole-body IK's v_des is the finite difference of its successive solutions (on-demand, in
time). Two facts decide where that feed-forward may be used:

- without it (v_des = 0, the published tau = Kp (q_ref - q) - Kd qdot + g) a moving joint
  lags its reference by Kd / Kp ~ 90 / 2100 = 43 ms: the swing ankle then tilts the swinging
  foot by ~0.06 rad and the foot lands on its heel, off its plan;
- on an ankle of a foot ON THE GROUND the reference carries the ZMP controller's per-tick
  admittance offsets (systems/zmp_controller.py), and their finite difference through Kd
  closes a loop of gain K_ankle * Kd ~ 0.1 * 90 = 9 per sample: a period-2 oscillation.

Mode "legs_swing_ankle" (default) keeps v_des on every leg joint except the ankle joints of
the feet in contact per the gait phase (the stance foot in an SSP; both feet in a DSP);
"legs_without_ankles" drops every ankle; "all" keeps all; "none" drops all (published law).
Waist, arms and head have v_des = 0 from the IK anyway.

The joints come in by name (`FeedforwardJoints.from_names`): the actuated joints in the order
of the desired state, the leg joints and each foot's ankle joints.

Ports of `VelocityFeedforward` (on-demand output, no state), n actuated joints:
- inputs: `desired_state` (2 n: q_des, v_des in `joint_names` order), `gait_phase`
  (systems/gait_phase.py: the SSP flag and support side are read).
- output: `desired_state` (2 n: q_des, v_des with the dropped entries set to 0).
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.gait_phase import GAIT_PHASE_SIZE, SSP_FLAG, SUPPORT_SIDE, GaitPhase
from systems.validation import require_choice

MODES = ("none", "legs_without_ankles", "legs_swing_ankle", "all")


@dataclass(frozen=True)
class FeedforwardJoints:
    """Where the leg and ankle joints sit in the actuated-joint vector."""

    leg: np.ndarray  # (n,) 1.0 on the leg joints, 0.0 elsewhere [-]
    left_ankle: np.ndarray  # (n,) bool, True on the left ankle joints [-]
    right_ankle: np.ndarray  # (n,) bool, True on the right ankle joints [-]

    @classmethod
    def from_names(
        cls,
        joint_names: Sequence[str],
        *,
        leg_joints: Sequence[str],
        left_ankle_joints: Sequence[str],
        right_ankle_joints: Sequence[str],
    ) -> "FeedforwardJoints":
        """Index sets of `joint_names` (the order of the desired state); every leg and ankle
        joint must be one of them, and the ankle joints leg joints."""
        names = list(joint_names)
        for field_name, group in (
            ("leg_joints", leg_joints),
            ("left_ankle_joints", left_ankle_joints),
            ("right_ankle_joints", right_ankle_joints),
        ):
            unknown = [n for n in group if n not in names]
            if unknown:
                raise ValueError(
                    f"velocity_feedforward.{field_name}: not in joint_names: {unknown}"
                )
            if field_name != "leg_joints" and not set(group) <= set(leg_joints):
                raise ValueError(f"velocity_feedforward.{field_name}: must be leg joints")
        return cls(
            leg=np.array([n in leg_joints for n in names], dtype=float),
            left_ankle=np.array([n in left_ankle_joints for n in names]),
            right_ankle=np.array([n in right_ankle_joints for n in names]),
        )


def feedforward_mask(mode: str, gait_phase, joints: FeedforwardJoints) -> np.ndarray:
    """(n,) 1.0 where v_des is kept, 0.0 where it is dropped (see the module docstring)."""
    require_choice("velocity_feedforward", mode, MODES)
    ankles = joints.left_ankle | joints.right_ankle
    if mode == "none":
        return np.zeros(len(joints.leg))
    if mode == "all":
        return np.ones(len(joints.leg))
    mask = joints.leg.copy()
    if mode == "legs_without_ankles":
        mask[ankles] = 0.0
        return mask
    phase = GaitPhase.from_vector(gait_phase)
    if phase.is_ssp:  # SSP: the support foot's ankle
        mask[joints.left_ankle if phase.left_support else joints.right_ankle] = 0.0
    else:
        mask[ankles] = 0.0
    return mask


class VelocityFeedforward(LeafSystem):
    """See the module docstring. `joint_names`: the actuated joints in desired-state order;
    `leg_joints`, `left_ankle_joints`, `right_ankle_joints`: names among them."""

    def __init__(
        self,
        *,
        mode: str,
        joint_names: Sequence[str],
        leg_joints: Sequence[str],
        left_ankle_joints: Sequence[str],
        right_ankle_joints: Sequence[str],
    ):
        super().__init__()
        require_choice("velocity_feedforward", mode, MODES)
        self.mode = mode
        self.joints = FeedforwardJoints.from_names(
            joint_names,
            leg_joints=leg_joints,
            left_ankle_joints=left_ankle_joints,
            right_ankle_joints=right_ankle_joints,
        )
        n = len(joint_names)
        self._n = n
        self._in = self.DeclareVectorInputPort("desired_state", 2 * n)
        self._gait = self.DeclareVectorInputPort("gait_phase", GAIT_PHASE_SIZE)
        self.DeclareVectorOutputPort("desired_state", BasicVector(2 * n), self._calc)
        self._masks = {}  # (is_ssp, support side) -> mask: a memo of a pure function

    def _calc(self, context, output):
        x = np.array(self._in.Eval(context), dtype=float)
        x[self._n :] *= self._mask(self._gait.Eval(context))
        output.SetFromVector(x)

    def _mask(self, gait_phase) -> np.ndarray:
        """`feedforward_mask`, kept per (SSP flag, support side): it depends on nothing else."""
        key = (gait_phase[SSP_FLAG] > 0.5, gait_phase[SUPPORT_SIDE])
        mask = self._masks.get(key)
        if mask is None:
            mask = self._masks[key] = feedforward_mask(self.mode, gait_phase, self.joints)
        return mask
