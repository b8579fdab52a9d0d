"""The blocks of systems/ that need a robot, built from a `models.robot_spec.RobotSpec`.

Each function passes the spec's names, joint groups and sole geometry to a block's
constructor (the blocks take them as arguments and know no robot). The robot-specific builders
(diagrams/tocabi_station.py, diagrams/walking.py) call them with `models.TOCABI`.
"""

from __future__ import annotations

from models.robot_spec import RobotSpec
from systems.mpc_horizon import SupportGeometry
from systems.state_estimator import StateEstimatorParams, StateEstimatorSystem
from systems.velocity_feedforward import VelocityFeedforward
from systems.whole_body_ik import WholeBodyIk, WholeBodyIkParams


def make_whole_body_ik(
    spec: RobotSpec, *, params: WholeBodyIkParams | None = None, posture=None
) -> WholeBodyIk:
    """The whole-body IK of `spec`'s robot; `posture` (actuated-joint angles [rad], the upper
    body is held there) defaults to the walking-ready pose."""
    return WholeBodyIk(
        add_robot=spec.add_to_plant,
        pelvis_body=spec.pelvis_body,
        foot_bodies=spec.foot_bodies,
        actuated_joints=spec.actuated_joints,
        leg_joints=spec.leg_joints,
        knee_joints=spec.knee_joints,
        posture=spec.walking_ready_positions() if posture is None else posture,
        sole_point_depth=spec.ankle_height,
        pelvis_height_guess=spec.pelvis_height_guess,
        params=params,
    )


def make_state_estimator(
    spec: RobotSpec,
    *,
    plant,
    com_height: float | None = None,
    params: StateEstimatorParams | None = None,
    model_instance=None,
) -> StateEstimatorSystem:
    """The state estimator on `plant` (the simulated plant holding `spec`'s robot); its LIPM
    height `com_height` [m] defaults to the spec's walking-ready CoM height."""
    return StateEstimatorSystem(
        plant=plant,
        foot_bodies=spec.foot_bodies,
        sole_point_depth=spec.ankle_height,
        com_height=spec.walking_ready_com_height() if com_height is None else com_height,
        params=params,
        model_instance=model_instance,
    )


def make_velocity_feedforward(spec: RobotSpec, *, mode: str) -> VelocityFeedforward:
    """The velocity feed-forward selection over `spec`'s actuated joints."""
    return VelocityFeedforward(
        mode=mode,
        joint_names=spec.actuated_joints,
        leg_joints=spec.leg_joints,
        left_ankle_joints=spec.left_ankle_joints,
        right_ankle_joints=spec.right_ankle_joints,
    )


def support_geometry(spec: RobotSpec, **fields) -> SupportGeometry:
    """The MPC's support geometry with `spec`'s sole extents; other fields as given or their
    defaults."""
    return SupportGeometry.for_sole(spec.sole_x_range, spec.sole_width, **fields)
