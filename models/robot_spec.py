"""What the blocks of systems/ need to know about a biped: a robot description passed in.

A `RobotSpec` names the bodies, frames and joint groups, gives the sole geometry and the
walking-ready pose, and carries the plant factory that adds the robot to a MultibodyPlant. The
blocks take the pieces they need as constructor arguments (systems/ never imports models/);
the robot-specific builders (diagrams/tocabi_station.py, diagrams/walking.py) pass TOCABI's
spec, `models.TOCABI`.

Conventions the blocks rely on: the pelvis is the floating base (no joint to the world); each
leg has six joints in the order hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll;
the foot-body origin is the ankle and the sole plane lies `ankle_height` below it along the
foot's z axis.
"""

from __future__ import annotations

import types
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex

LEG_JOINT_ROLES = ("hip yaw", "hip roll", "hip pitch", "knee", "ankle pitch", "ankle roll")


@dataclass(frozen=True, eq=False)
class RobotSpec:
    """A biped as the blocks see it (see the module docstring for the conventions)."""

    # adds the robot to a MultibodyPlant before Finalize, returns its model instance [-]
    add_to_plant: Callable[[MultibodyPlant], ModelInstanceIndex]
    pelvis_body: str  # floating-base body [-]
    left_foot_body: str  # body whose origin is the left ankle [-]
    right_foot_body: str  # body whose origin is the right ankle [-]
    left_sole_frame: str  # frame on the left sole plane below the ankle [-]
    right_sole_frame: str  # frame on the right sole plane below the ankle [-]
    actuated_joints: tuple[str, ...]  # every actuated joint, in actuator order [-]
    left_leg_joints: tuple[str, ...]  # 6, in the order of LEG_JOINT_ROLES [-]
    right_leg_joints: tuple[str, ...]  # 6, in the order of LEG_JOINT_ROLES [-]
    sole_x_range: tuple[float, float]  # sole extent along the foot x axis, from the ankle [m]
    sole_width: float  # sole width along the foot y axis [m]
    ankle_height: float  # sole plane below the foot-body origin (ankle) [m]
    # (k, 3) lowest points of the sole contact geometry in the foot-body frame [m]
    sole_contact_points: np.ndarray
    # joint angle of every actuated joint in the walking-ready pose (knees bent, feet flat) [rad]
    walking_ready_pose: Mapping[str, float]
    # pelvis height above the soles in the IK's cold-start guess (walking-ready pose) [m]
    pelvis_height_guess: float
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "walking_ready_pose", types.MappingProxyType(
            {name: float(value) for name, value in self.walking_ready_pose.items()}
        ))  # fmt: skip
        points = np.array(self.sole_contact_points, dtype=float)
        points.flags.writeable = False
        object.__setattr__(self, "sole_contact_points", points)
        self.validate()

    def validate(self) -> None:
        """ValueError naming the field when the spec is inconsistent."""
        names = self.actuated_joints
        if len(set(names)) != len(names):
            raise ValueError("RobotSpec.actuated_joints: names must be unique")
        for side in ("left", "right"):
            leg = getattr(self, f"{side}_leg_joints")
            if len(leg) != len(LEG_JOINT_ROLES):
                raise ValueError(
                    f"RobotSpec.{side}_leg_joints: must name {len(LEG_JOINT_ROLES)} joints "
                    f"({', '.join(LEG_JOINT_ROLES)}), got {len(leg)}"
                )
            missing = [n for n in leg if n not in names]
            if missing:
                raise ValueError(f"RobotSpec.{side}_leg_joints: not actuated: {missing}")
        if set(self.walking_ready_pose) != set(names):
            raise ValueError(
                "RobotSpec.walking_ready_pose: must give exactly the actuated joints "
                f"(missing {sorted(set(names) - set(self.walking_ready_pose))}, unknown "
                f"{sorted(set(self.walking_ready_pose) - set(names))})"
            )
        x_back, x_front = self.sole_x_range
        if not x_back < 0.0 < x_front:
            raise ValueError(
                f"RobotSpec.sole_x_range: must be (back < 0, front > 0) m, got {self.sole_x_range}"
            )
        for name in ("sole_width", "ankle_height", "pelvis_height_guess"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"RobotSpec.{name}: must be a finite value > 0 m, got {value}")
        if self.sole_contact_points.ndim != 2 or self.sole_contact_points.shape[1] != 3:
            raise ValueError(
                "RobotSpec.sole_contact_points: must be (k, 3), got "
                f"{self.sole_contact_points.shape}"
            )

    # ---- joint groups -----------------------------------------------------------------------
    @property
    def leg_joints(self) -> tuple[str, ...]:
        """12 leg joints: the left leg, then the right leg."""
        return self.left_leg_joints + self.right_leg_joints

    @property
    def upper_body_joints(self) -> tuple[str, ...]:
        """The actuated joints that are not leg joints, in actuator order."""
        legs = set(self.leg_joints)
        return tuple(n for n in self.actuated_joints if n not in legs)

    @property
    def knee_joints(self) -> tuple[str, str]:
        """(left knee, right knee)."""
        k = LEG_JOINT_ROLES.index("knee")
        return self.left_leg_joints[k], self.right_leg_joints[k]

    @property
    def left_ankle_joints(self) -> tuple[str, ...]:
        """Left ankle pitch and roll."""
        return self.left_leg_joints[LEG_JOINT_ROLES.index("ankle pitch") :]

    @property
    def right_ankle_joints(self) -> tuple[str, ...]:
        """Right ankle pitch and roll."""
        return self.right_leg_joints[LEG_JOINT_ROLES.index("ankle pitch") :]

    @property
    def foot_bodies(self) -> tuple[str, str]:
        return self.left_foot_body, self.right_foot_body

    def walking_ready_positions(self) -> np.ndarray:
        """The walking-ready pose as a vector in `actuated_joints` order [rad]."""
        return np.array([self.walking_ready_pose[n] for n in self.actuated_joints])

    # ---- standing pose ----------------------------------------------------------------------
    def stand_on_ground(
        self,
        plant,
        plant_context,
        model_instance,
        *,
        joint_positions: Mapping[str, float] | None = None,
        feet_midpoint_xy: tuple[float, float] = (0.0, 0.0),
        flat_tolerance: float = 1e-6,
    ) -> float:
        """Puts the robot standing on the ground z = 0 in `plant_context`; returns the pelvis
        height [m].

        Sets the joint angles (default: `walking_ready_pose`; joints missing from
        `joint_positions` keep their value in the context), zero velocities, and a
        floating-base pose with identity orientation whose x, y put the midpoint of the two
        sole points (`ankle_height` below each ankle) at `feet_midpoint_xy` and whose height
        (from forward kinematics) puts the lowest sole contact point at z = 0. Raises
        ValueError if the soles are then not flat on the ground (any contact point higher than
        `flat_tolerance` [m]).
        """
        q = self.walking_ready_pose if joint_positions is None else joint_positions
        for joint_name, value in q.items():
            if not np.isfinite(value):
                raise ValueError(f"stand_on_ground: joint_positions[{joint_name!r}] = {value}")
            plant.GetJointByName(joint_name, model_instance).set_angle(plant_context, float(value))
        zero_v = np.zeros(plant.num_velocities(model_instance))
        plant.SetVelocities(plant_context, model_instance, zero_v)
        pelvis = plant.GetBodyByName(self.pelvis_body, model_instance)
        plant.SetFreeBodyPose(plant_context, pelvis, RigidTransform())
        points = []
        soles = []
        for foot in self.foot_bodies:
            X_WF = plant.GetBodyByName(foot, model_instance).EvalPoseInWorld(plant_context)
            points.append(X_WF.multiply(self.sole_contact_points.T).T)
            soles.append(X_WF.multiply(np.array([0.0, 0.0, -self.ankle_height])))
        points = np.vstack(points)
        mid = 0.5 * (soles[0] + soles[1])
        offset = np.array(
            [feet_midpoint_xy[0] - mid[0], feet_midpoint_xy[1] - mid[1], -points[:, 2].min()]
        )
        height_spread = points[:, 2].max() - points[:, 2].min()
        if height_spread > flat_tolerance:
            raise ValueError(
                "stand_on_ground: soles not flat on the ground for these joint positions "
                f"(contact points span {height_spread:.2e} m in z > flat_tolerance "
                f"{flat_tolerance})"
            )
        plant.SetFreeBodyPose(plant_context, pelvis, RigidTransform(offset))
        return float(offset[2])

    def walking_ready_com_height(self) -> float:
        """CoM height [m] above the soles of the robot standing in the walking-ready pose:
        forward kinematics on a private plant, computed once per spec and kept."""
        if "walking_ready_com_height" not in self._cache:
            plant = MultibodyPlant(0.0)
            instance = self.add_to_plant(plant)
            plant.Finalize()
            context = plant.CreateDefaultContext()
            self.stand_on_ground(plant, context, instance)
            com_z = float(plant.CalcCenterOfMassPositionInWorld(context)[2])
            self._cache["walking_ready_com_height"] = com_z
        return self._cache["walking_ready_com_height"]
