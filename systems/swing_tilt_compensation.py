"""Swing-foot tilt compensation: the swing foot's IK target corrected for the measured pelvis
rotation, so the foot reaches its WORLD target while the pelvis is tilted.

Why: the whole-body IK (systems/whole_body_ik.py) solves for an upright pelvis, and the joint
PD realises the joint angles of that solution relative to the REAL pelvis. When a push pitches
the pelvis by theta, the swing leg swings with it and the foot lands theta * |r| off its
target, r the pelvis-to-sole vector (~0.9 m): measured in the paper's Fig. 3(a) push, the
pelvis pitched 0.05-0.07 rad during the recovery step and the foot trailed its command by
5-6 cm, so the heel came down 9 cm short of F_des.

The foot's pose relative to the pelvis is what the joint angles fix. With R_d the pelvis
orientation the IK solves for (its `pelvis_orientation_target`) and R_m, p_m the measured
pelvis orientation and position, the real foot reaches the world target (p, R_F) if the IK
targets

    p' = p_m + R_e (p - p_m),    R_F' = R_e R_F,    R_e = R_d R_m^T

(rotation only: the IK's pelvis position is taken equal to the measured one, so a CoM
tracking error is not fed back into the step; the stepping controller already steps on the
measured CP). The rotation is scaled along its axis, R_e^w = exp(w log R_e), by a weight w
that is `gain` on the swing foot of an SSP, ramps in over `fade_in` from `start_phase` T_ssp
(0: lift-off; the tilt at the ramp's start does not make the target jump) and back out over
`fade_out` at the start of the next DSP (the foot is then on the ground, and removing the
correction moves the pelvis upright instead of the foot). The support foot and the feet of
the initial DSP are passed through.

Off by default (`enabled`). Measured on the whole body (README, "Whole-body loop"): with
gain 1 the pushed swing foot tracks its command mid-swing and the largest backward push
survived rises (251 -> 264 N at 30 % left), but the compensated swing leg couples into the
pelvis pitch, the pitch is still moving at touchdown, and the walk in place lands 5.9 mm off
F_des instead of 3.6 mm (gain 0.5: 10 mm).

Ports of `SwingTiltCompensation` (on-demand outputs, no state):
- inputs: `left_foot_target`, `right_foot_target` (6: sole point x, y, z [m], roll, pitch,
  yaw [rad], world; the IK's foot-target layout), `gait_phase` (systems/gait_phase.py),
  `pelvis_orientation_target` (3: roll, pitch, yaw [rad], what the IK is given),
  `state` (plant state; the pelvis is read from the floating-base positions).
- outputs: `left_foot_target`, `right_foot_target` (6, same layout, corrected).
"""

from dataclasses import dataclass

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.gait_phase import GAIT_PHASE_SIZE, GaitPhase
from systems.validation import require_in_range, require_positive
from systems.whole_body_ik import rotation_error, rpy_to_matrix


@dataclass
class SwingTiltCompensationParams:
    # correct the swing foot's IK target for the pelvis rotation [bool]; off by default (see
    # the README, "Whole-body loop": it raised the push limit at 30 % left but moved the walk's
    # landings 2-6 mm further off F_des)
    enabled: bool = False
    gain: float = 1.0  # w on the swing foot, in [0, 1]: 1 = the full rotation error [-]
    # the ramp 0 -> gain starts at this fraction of the SSP's T_ssp (0: at lift-off) [-]
    start_phase: float = 0.0
    fade_in: float = 0.1  # w ramps 0 -> gain over this time [s]
    fade_out: float = 0.1  # and gain -> 0 over this time from the start of the DSP [s]

    def validate(self, prefix: str = "swing_tilt_compensation") -> None:
        require_in_range(f"{prefix}.gain", self.gain, 0.0, 1.0)
        require_in_range(f"{prefix}.start_phase", self.start_phase, 0.0, 1.0, high_open=True)
        require_positive(f"{prefix}.fade_in", self.fade_in, unit="s")
        require_positive(f"{prefix}.fade_out", self.fade_out, unit="s")


def rotation_from_vector(r: np.ndarray) -> np.ndarray:
    """exp([r]x): the rotation matrix of rotation vector r [rad]."""
    angle = float(np.linalg.norm(r))
    if angle < 1e-12:
        return np.eye(3)
    return RotationMatrix(AngleAxis(angle, np.asarray(r, dtype=float) / angle)).matrix()


def swing_weights(params: SwingTiltCompensationParams, gait_phase) -> tuple[float, float]:
    """(w_left, w_right) for a ``gait_phase`` vector (the swing foot is opposite its support
    side)."""
    if not params.enabled or params.gain == 0.0:
        return 0.0, 0.0
    phase = GaitPhase.from_vector(gait_phase)
    ssp, k, t_in = phase.is_ssp, phase.ssp_index, phase.time_in_phase
    if k < 1:  # the initial DSP: no foot has swung yet
        return 0.0, 0.0
    if ssp:
        t_start = params.start_phase * phase.ssp_time
        w = params.gain * min(1.0, max(0.0, (t_in - t_start) / params.fade_in))
    else:  # the DSP after SSP k: its swing foot has just landed
        w = params.gain * max(0.0, 1.0 - t_in / params.fade_out)
    return (0.0, w) if phase.left_support else (w, 0.0)  # left support: the right swings


def compensate(target, *, weight: float, R_desired, R_measured, p_pelvis) -> np.ndarray:
    """The corrected 6-vector foot target (see the module docstring)."""
    target = np.asarray(target, dtype=float)
    if weight == 0.0:
        return target.copy()
    R_e = rotation_from_vector(weight * rotation_error(R_desired, R_measured))
    p_pelvis = np.asarray(p_pelvis, dtype=float)
    out = np.empty(6)
    out[:3] = p_pelvis + R_e @ (target[:3] - p_pelvis)
    R_foot = R_e @ rpy_to_matrix(target[3:])
    out[3:] = RollPitchYaw(RotationMatrix(R_foot)).vector()
    return out


class SwingTiltCompensation(LeafSystem):
    """See the module docstring."""

    def __init__(self, *, plant, pelvis_body_name: str, params=None):
        super().__init__()
        self.params = params or SwingTiltCompensationParams()
        self.params.validate()
        pelvis = plant.GetBodyByName(pelvis_body_name)
        if not pelvis.is_floating_base_body():
            raise ValueError(f"{pelvis_body_name}: must be the floating base")
        self._qb = pelvis.floating_positions_start()  # quaternion w, x, y, z then x, y, z
        self._targets = [
            self.DeclareVectorInputPort(f"{s}_foot_target", 6) for s in ("left", "right")
        ]
        self._gait = self.DeclareVectorInputPort("gait_phase", GAIT_PHASE_SIZE)
        self._pelvis_target = self.DeclareVectorInputPort("pelvis_orientation_target", 3)
        self._state = self.DeclareVectorInputPort("state", plant.num_multibody_states())
        for i, side in enumerate(("left", "right")):
            self.DeclareVectorOutputPort(
                f"{side}_foot_target", BasicVector(6), lambda c, o, i=i: self._calc(c, o, i)
            )

    def _calc(self, context, output, side: int) -> None:
        target = self._targets[side].Eval(context)
        weight = swing_weights(self.params, self._gait.Eval(context))[side]
        if weight == 0.0:
            output.SetFromVector(target)
            return
        x = self._state.Eval(context)
        wxyz = x[self._qb : self._qb + 4]
        quaternion = Quaternion(wxyz / np.linalg.norm(wxyz))
        output.SetFromVector(
            compensate(
                target,
                weight=weight,
                R_desired=rpy_to_matrix(self._pelvis_target.Eval(context)),
                R_measured=RotationMatrix(quaternion).matrix(),
                p_pelvis=x[self._qb + 4 : self._qb + 7],
            )
        )
