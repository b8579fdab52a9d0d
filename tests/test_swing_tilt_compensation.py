"""Swing-foot tilt compensation: the compensated IK solution, realised on a TILTED pelvis, puts
the foot on its world target (independent forward kinematics); weights; ports; bad input."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant

import models
from diagrams.robot_blocks import make_whole_body_ik
from systems.gait_phase import LEFT, RIGHT
from systems.swing_tilt_compensation import (
    SwingTiltCompensation,
    SwingTiltCompensationParams,
    compensate,
    rotation_from_vector,
    swing_weights,
)
from systems.whole_body_ik import rotation_error, standing_targets


def _plant():
    """A continuous TOCABI plant (forward kinematics only)."""
    plant = MultibodyPlant(0.0)
    models.add_tocabi(plant)
    plant.Finalize()
    return plant


def _real_foot(plant, ctx, q_full, q_joints, R_pelvis):
    """Right sole frame (the IK's target point) in world when the IK's joint angles are
    realised on a pelvis at the IK's position but with orientation R_pelvis: what the joint
    PD does on a tilted robot."""
    plant.SetPositions(ctx, q_full)
    for name, value in zip(models.ACTUATED_JOINT_NAMES, q_joints, strict=True):
        plant.GetJointByName(name).set_angle(ctx, float(value))
    pelvis = plant.GetBodyByName(models.PELVIS_BODY)
    p_pelvis = pelvis.EvalPoseInWorld(ctx).translation()
    plant.SetFreeBodyPose(ctx, pelvis, RigidTransform(RotationMatrix(R_pelvis), p_pelvis))
    X_WS = plant.GetFrameByName(models.RIGHT_SOLE_FRAME).CalcPoseInWorld(ctx)
    return X_WS.translation(), X_WS.rotation().matrix()


@pytest.mark.parametrize("tilt_rpy", [(0.0, -0.06, 0.0), (0.04, 0.03, 0.02)])
def test_the_foot_reaches_its_world_target_on_a_tilted_pelvis(tilt_rpy):
    ik, plant = make_whole_body_ik(models.TOCABI), _plant()
    ctx = plant.CreateDefaultContext()
    QB = plant.GetBodyByName(models.PELVIS_BODY).floating_positions_start()
    targets = standing_targets(com_height=0.86)
    swing = np.array([-0.15, -0.11, 0.04, 0.0, 0.0, 0.0])  # right foot in the air, flat
    targets.right_foot = swing.copy()
    q_joints, info = ik.solve(targets, ik.initial_guess(targets), max_iterations=100)
    assert info["converged"]
    R_m = RollPitchYaw(tilt_rpy).ToRotationMatrix().matrix()
    p_upright, _ = _real_foot(plant, ctx, info["q"], q_joints, np.eye(3))
    np.testing.assert_allclose(p_upright, swing[:3], atol=1e-4)  # the IK itself is exact
    p_tilted, _ = _real_foot(plant, ctx, info["q"], q_joints, R_m)
    assert np.linalg.norm(p_tilted - swing[:3]) > 0.02  # uncompensated: ~ tilt * 0.9 m off
    # compensated about the IK's pelvis position (iterated: the pelvis moves a little with
    # the new swing target, the CoM target being fixed)
    for _ in range(4):
        targets.right_foot = compensate(
            swing,
            weight=1.0,
            R_desired=np.eye(3),
            R_measured=R_m,
            p_pelvis=info["q"][QB + 4 : QB + 7],
        )
        q_joints, info = ik.solve(targets, max_iterations=100)
        assert info["converged"]
    p_real, R_real = _real_foot(plant, ctx, info["q"], q_joints, R_m)
    np.testing.assert_allclose(p_real, swing[:3], atol=1e-4)
    assert np.linalg.norm(rotation_error(np.eye(3), R_real)) < 1e-4  # flat in world


def test_rotation_from_vector_matches_drake():
    r = np.array([0.3, -0.2, 0.5])
    angle = np.linalg.norm(r)
    q = Quaternion(np.r_[np.cos(angle / 2), np.sin(angle / 2) * r / angle])
    np.testing.assert_allclose(rotation_from_vector(r), RotationMatrix(q).matrix(), atol=1e-12)
    np.testing.assert_allclose(rotation_from_vector(np.zeros(3)), np.eye(3))


def _phase(ssp, k, t, support, t_ssp=0.6):
    """gait_phase of SSP k (or the DSP after it) with the given support side (+1 / -1 / 0)."""
    return [1.0 if ssp else 0.0, k, t, t_ssp, 0, 0, 0, 0, support]


def test_weights_follow_the_swing_foot_and_fade():
    p = SwingTiltCompensationParams(enabled=True, gain=0.8, fade_in=0.1, fade_out=0.2)
    # SSP 5 (left support): right swings, half-way up the ramp
    assert swing_weights(p, _phase(True, 5, 0.05, LEFT)) == pytest.approx((0.0, 0.4))
    # SSP 6 (right support): left swings, ramp done
    assert swing_weights(p, _phase(True, 6, 0.3, RIGHT)) == pytest.approx((0.8, 0.0))
    # SSP 5 of a walk with first_support: right: the left foot swings
    assert swing_weights(p, _phase(True, 5, 0.05, RIGHT)) == pytest.approx((0.4, 0.0))
    # DSP after SSP 6: the left foot has landed, fading out
    assert swing_weights(p, _phase(False, 6, 0.05, RIGHT)) == pytest.approx((0.6, 0.0))
    assert swing_weights(p, _phase(False, 6, 0.25, RIGHT)) == (0.0, 0.0)
    assert swing_weights(p, _phase(False, 0, 0.05, 0.0)) == (0.0, 0.0)  # the initial DSP
    late = SwingTiltCompensationParams(enabled=True, start_phase=0.5, fade_in=0.1)
    # the ramp starts at 0.5 * T_ssp = 0.3 s
    assert swing_weights(late, _phase(True, 5, 0.25, LEFT)) == (0.0, 0.0)
    assert swing_weights(late, _phase(True, 5, 0.35, LEFT)) == pytest.approx((0.0, 0.5))
    off = SwingTiltCompensationParams(enabled=False)
    assert swing_weights(off, _phase(True, 5, 0.3, LEFT)) == (0.0, 0.0)


def test_half_weight_is_half_the_rotation():
    R_m = RollPitchYaw(0.0, -0.08, 0.0).ToRotationMatrix().matrix()
    target = np.array([0.0, -0.1, 0.0, 0.0, 0.0, 0.0])
    pelvis = np.array([0.0, 0.0, 0.9])
    full = compensate(target, weight=1.0, R_desired=np.eye(3), R_measured=R_m, p_pelvis=pelvis)
    half = compensate(target, weight=0.5, R_desired=np.eye(3), R_measured=R_m, p_pelvis=pelvis)
    # a pelvis pitched back (-0.08 rad about y) swings the legs forward: the target moves back
    assert full[0] == pytest.approx(-0.9 * np.sin(0.08), rel=1e-9)
    assert half[0] == pytest.approx(-0.9 * np.sin(0.04), rel=1e-9)
    assert full[4] == pytest.approx(0.08) and half[4] == pytest.approx(0.04)


def test_system_reads_the_pelvis_from_the_plant_state():
    plant = _plant()
    system = SwingTiltCompensation(
        plant=plant,
        pelvis_body_name=models.PELVIS_BODY,
        params=SwingTiltCompensationParams(enabled=True),
    )
    ctx = system.CreateDefaultContext()
    left = np.array([0.0, 0.12, 0.0, 0.0, 0.0, 0.0])
    right = np.array([-0.1, -0.12, 0.05, 0.0, 0.0, 0.0])
    system.GetInputPort("left_foot_target").FixValue(ctx, left)
    system.GetInputPort("right_foot_target").FixValue(ctx, right)
    system.GetInputPort("gait_phase").FixValue(ctx, _phase(True, 5, 0.3, LEFT))
    system.GetInputPort("pelvis_orientation_target").FixValue(ctx, np.zeros(3))
    plant_ctx = plant.CreateDefaultContext()
    R_m = RollPitchYaw(0.02, -0.05, 0.01).ToRotationMatrix()
    pelvis = plant.GetBodyByName(models.PELVIS_BODY)
    p_pelvis = np.array([0.01, 0.02, 0.92])
    plant.SetFreeBodyPose(plant_ctx, pelvis, RigidTransform(R_m, p_pelvis))
    system.GetInputPort("state").FixValue(ctx, plant.GetPositionsAndVelocities(plant_ctx))
    np.testing.assert_allclose(system.GetOutputPort("left_foot_target").Eval(ctx), left)
    expected = compensate(
        right, weight=1.0, R_desired=np.eye(3), R_measured=R_m.matrix(), p_pelvis=p_pelvis
    )
    np.testing.assert_allclose(system.GetOutputPort("right_foot_target").Eval(ctx), expected)
    assert abs(expected[0] - right[0]) > 0.03


@pytest.mark.parametrize(
    "field,value,message",
    [
        ("gain", 1.5, r"swing_tilt_compensation.gain = 1.5.*\[0, 1\]"),
        ("gain", float("nan"), "swing_tilt_compensation.gain"),
        ("fade_in", 0.0, "swing_tilt_compensation.fade_in = 0 s: must be > 0"),
        ("fade_out", -1.0, "swing_tilt_compensation.fade_out"),
        ("start_phase", 1.0, "swing_tilt_compensation.start_phase"),
    ],
)
def test_bad_parameters_are_refused_by_name(field, value, message):
    p = SwingTiltCompensationParams(**{field: value})
    with pytest.raises(ValueError, match=message):
        p.validate()
