"""Our own TOCABI model for Drake, generated from ../shared/tocabi/tocabi_facts.json.

`models/tocabi.urdf` is written by `python -m models.generate_tocabi` (deterministic; a test
checks that the committed file equals the generator output). This module is the API that the
rest of the project codes against: names, sole geometry, parsing and the standing pose, and
`TOCABI`, the `models.robot_spec.RobotSpec` that the robot-specific builders pass to the blocks.

Frames: the foot-link origin is the ankle (pitch and roll axes intersect there); the sole plane
lies `ANKLE_HEIGHT` below it; the URDF also defines the frames "l_sole" / "r_sole" on the
foot links at (0, 0, -ANKLE_HEIGHT), i.e. on the sole plane directly below the ankle.
"""

from __future__ import annotations

import pathlib

import numpy as np
from pydrake.multibody.parsing import Parser
from pydrake.multibody.tree import ModelInstanceIndex

from models.robot_spec import RobotSpec

TOCABI_URDF: pathlib.Path = pathlib.Path(__file__).resolve().parent / "tocabi.urdf"
MODEL_NAME = "tocabi"  # robot name inside the URDF (default model instance name)

# The 33 actuated revolute joints, in the order of the facts file (right leg first).
ACTUATED_JOINT_NAMES: tuple[str, ...] = (
    "R_HipYaw_Joint",
    "R_HipRoll_Joint",
    "R_HipPitch_Joint",
    "R_Knee_Joint",
    "R_AnklePitch_Joint",
    "R_AnkleRoll_Joint",
    "L_HipYaw_Joint",
    "L_HipRoll_Joint",
    "L_HipPitch_Joint",
    "L_Knee_Joint",
    "L_AnklePitch_Joint",
    "L_AnkleRoll_Joint",
    "Waist1_Joint",
    "Waist2_Joint",
    "Upperbody_Joint",
    "Neck_Joint",
    "Head_Joint",
    "L_Shoulder1_Joint",
    "L_Shoulder2_Joint",
    "L_Shoulder3_Joint",
    "L_Armlink_Joint",
    "L_Elbow_Joint",
    "L_Forearm_Joint",
    "L_Wrist1_Joint",
    "L_Wrist2_Joint",
    "R_Shoulder1_Joint",
    "R_Shoulder2_Joint",
    "R_Shoulder3_Joint",
    "R_Armlink_Joint",
    "R_Elbow_Joint",
    "R_Forearm_Joint",
    "R_Wrist1_Joint",
    "R_Wrist2_Joint",
)
_LEG_ORDER = ("HipYaw", "HipRoll", "HipPitch", "Knee", "AnklePitch", "AnkleRoll")
LEFT_LEG_JOINT_NAMES: tuple[str, ...] = tuple(f"L_{j}_Joint" for j in _LEG_ORDER)
RIGHT_LEG_JOINT_NAMES: tuple[str, ...] = tuple(f"R_{j}_Joint" for j in _LEG_ORDER)
# 12 leg joints: left leg (yaw, roll, pitch, knee, ankle pitch, ankle roll), then right leg.
LEG_JOINT_NAMES: tuple[str, ...] = LEFT_LEG_JOINT_NAMES + RIGHT_LEG_JOINT_NAMES
# 21 waist, neck/head and arm joints, in facts-file order.
UPPER_BODY_JOINT_NAMES: tuple[str, ...] = tuple(
    n for n in ACTUATED_JOINT_NAMES if n not in LEG_JOINT_NAMES
)


def actuator_name(joint_name: str) -> str:
    """Name of the URDF actuator driving `joint_name` (MuJoCo convention: X_Joint -> X_Motor)."""
    return joint_name.removesuffix("_Joint") + "_Motor"


GEAR_RATIO = 100.0  # harmonic-drive reduction of every TOCABI joint [-]

PELVIS_BODY = "Pelvis_Link"
LEFT_FOOT_BODY = "L_Foot_Link"
RIGHT_FOOT_BODY = "R_Foot_Link"
LEFT_SOLE_FRAME = "l_sole"
RIGHT_SOLE_FRAME = "r_sole"

# Sole geometry (MuJoCo model), in the foot-link frame whose origin is the ankle.
SOLE_X_RANGE: tuple[float, float] = (-0.12, 0.18)  # sole extent along foot x [m]
SOLE_WIDTH = 0.13  # sole width along foot y [m]
ANKLE_HEIGHT = 0.1585  # sole plane below the foot-link origin (ankle) [m]
SOLE_THICKNESS = 0.027  # thickness of the sole box (visual only) [m]
CONTACT_SPHERE_RADIUS = 0.008  # radius of the sole contact spheres [m]


def _sole_contact_points() -> np.ndarray:
    """4 corners + 4 mid-edge points of the sole rectangle, z on the sole plane."""
    x0, x1 = SOLE_X_RANGE
    xm = 0.5 * (x0 + x1)
    hw = 0.5 * SOLE_WIDTH
    pts = [(x, y) for x in (x0, xm, x1) for y in (-hw, 0.0, hw) if not (x == xm and y == 0.0)]
    return np.array([[x, y, -ANKLE_HEIGHT] for x, y in pts])


# (8, 3): lowest points of the sole contact spheres in the foot frame (all on z = -ANKLE_HEIGHT).
SOLE_CONTACT_POINTS_IN_FOOT: np.ndarray = _sole_contact_points()
SOLE_CONTACT_POINTS_IN_FOOT.flags.writeable = False

# Point-contact parameters of the sole spheres (written into <drake:proximity_properties>).
# Drake combines two geometries' stiffnesses in series: give the ground a much stiffer value
# (e.g. 1e8 N/m) so that these govern, or the same values to halve the stiffness.
SOLE_MU_STATIC = 1.0  # static friction coefficient [-] (MuJoCo foot geom friction 1)
SOLE_MU_DYNAMIC = 0.9  # dynamic friction coefficient [-] (the one SAP uses)
SOLE_POINT_CONTACT_STIFFNESS = 2.0e5  # per sphere [N/m]: 0.6 mm sinkage on one flat foot
SOLE_HUNT_CROSSLEY_DISSIPATION = 5.0  # [s/m] (TAMSI / lagged / similar approximations)
SOLE_RELAXATION_TIME = 0.01  # SAP linear dissipation time scale d/k [s] (~0.6 critical)

# Walking-ready pose (paper / DYROS walking controller): both legs.
WALKING_READY_LEG = {"HipPitch": -0.24, "Knee": 0.6, "AnklePitch": -0.36}
# Arms as in the MJCF keyframe "front" (arms down beside the torso, elbows bent).
FRONT_KEY_ARMS: dict[str, float] = {
    "L_Shoulder1_Joint": 0.3,
    "L_Shoulder2_Joint": 0.3,
    "L_Shoulder3_Joint": 1.5,
    "L_Armlink_Joint": -1.27,
    "L_Elbow_Joint": -1.0,
    "L_Forearm_Joint": 0.0,
    "L_Wrist1_Joint": -1.0,
    "L_Wrist2_Joint": 0.0,
    "R_Shoulder1_Joint": -0.3,
    "R_Shoulder2_Joint": -0.3,
    "R_Shoulder3_Joint": -1.5,
    "R_Armlink_Joint": 1.27,
    "R_Elbow_Joint": 1.0,
    "R_Forearm_Joint": 0.0,
    "R_Wrist1_Joint": 1.0,
    "R_Wrist2_Joint": 0.0,
}


def add_tocabi(plant, *, name: str = MODEL_NAME) -> ModelInstanceIndex:
    """Parses models/tocabi.urdf into `plant` (before Finalize) as model instance `name`.

    Register the plant with a SceneGraph first to get the geometry. Pelvis_Link is left
    without a joint to the world, so Drake gives it a floating (quaternion) joint.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"add_tocabi: name must be a non-empty string, got {name!r}")
    text = TOCABI_URDF.read_text()
    if name != MODEL_NAME:
        text = text.replace(f'<robot name="{MODEL_NAME}"', f'<robot name="{name}"', 1)
    (instance,) = Parser(plant).AddModelsFromString(text, "urdf")
    return instance


def walking_ready_joint_positions(*, arms: str = "front") -> dict[str, float]:
    """Joint angles [rad] of the walking-ready pose, for all 33 actuated joints.

    Legs: hip pitch -0.24, knee 0.6, ankle pitch -0.36 (feet flat, knees bent), others 0.
    arms="front": arms as in the MJCF "front" keyframe (down, off the torso); "zero": arms at 0
    (stretched sideways, the facts file's "walking_ready_configuration").
    """
    if arms not in ("front", "zero"):
        raise ValueError(
            f"walking_ready_joint_positions: arms must be 'front' or 'zero', got {arms!r}"
        )
    q = dict.fromkeys(ACTUATED_JOINT_NAMES, 0.0)
    for side in ("L", "R"):
        for joint, value in WALKING_READY_LEG.items():
            q[f"{side}_{joint}_Joint"] = value
    if arms == "front":
        q.update(FRONT_KEY_ARMS)
    return q


def standing_initial_state(
    plant,
    plant_context,
    model_instance,
    *,
    joint_positions: dict[str, float] | None = None,
    feet_midpoint_xy: tuple[float, float] = (0.0, 0.0),
    flat_tolerance: float = 1e-6,
) -> float:
    """Puts TOCABI standing on the ground z = 0 in `plant_context`; returns the pelvis height
    [m]. `TOCABI.stand_on_ground` (see there); the default joint positions are
    `walking_ready_joint_positions()`."""
    return TOCABI.stand_on_ground(
        plant,
        plant_context,
        model_instance,
        joint_positions=joint_positions,
        feet_midpoint_xy=feet_midpoint_xy,
        flat_tolerance=flat_tolerance,
    )


def walking_ready_com_height() -> float:
    """CoM height [m] above the soles of TOCABI standing in the walking-ready pose (forward
    kinematics, computed once per process: `TOCABI.walking_ready_com_height`)."""
    return TOCABI.walking_ready_com_height()


# TOCABI as the blocks of systems/ see it (the robot-specific builders pass it to them).
TOCABI = RobotSpec(
    add_to_plant=add_tocabi,
    pelvis_body=PELVIS_BODY,
    left_foot_body=LEFT_FOOT_BODY,
    right_foot_body=RIGHT_FOOT_BODY,
    left_sole_frame=LEFT_SOLE_FRAME,
    right_sole_frame=RIGHT_SOLE_FRAME,
    actuated_joints=ACTUATED_JOINT_NAMES,
    left_leg_joints=LEFT_LEG_JOINT_NAMES,
    right_leg_joints=RIGHT_LEG_JOINT_NAMES,
    sole_x_range=SOLE_X_RANGE,
    sole_width=SOLE_WIDTH,
    ankle_height=ANKLE_HEIGHT,
    sole_contact_points=SOLE_CONTACT_POINTS_IN_FOOT,
    walking_ready_pose=walking_ready_joint_positions(),
    pelvis_height_guess=0.93,
)
