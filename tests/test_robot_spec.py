"""Robot spec: the IK, the state estimator and the velocity feed-forward built from a spec
whose every body, joint and frame name differs from TOCABI's behave as with TOCABI's spec, so
no block hard-codes a name; systems/ imports nothing from models/; spec validation."""

from __future__ import annotations

import dataclasses
import pathlib
import re

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, ContactResults, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from diagrams.robot_blocks import (
    make_state_estimator,
    make_velocity_feedforward,
    make_whole_body_ik,
    support_geometry,
)
from models import TOCABI, TOCABI_URDF
from models.robot_spec import RobotSpec
from systems.gait_phase import LEFT, RIGHT
from systems.standing_pose import ik_for_standing

COM_HEIGHT = 0.86  # [m] standing CoM height of the IK target (knees bent)
# every body, joint and frame name of the URDF changes (in this order)
RENAMES = (
    ("L_", "Left_"),
    ("R_", "Right_"),
    ("_Link", "_Body"),
    ("_Joint", "_J"),
    ("Knee", "Shin"),
    ("Ankle", "Talus"),
    ("Pelvis", "Hips"),
    ("l_sole", "left_plate"),
    ("r_sole", "right_plate"),
    ('robot name="tocabi"', 'robot name="biped"'),
)


def rename(name: str) -> str:
    for old, new in RENAMES:
        name = name.replace(old, new)
    return name


def add_renamed_robot(plant):
    """The plant factory of the renamed robot: TOCABI's URDF with every name substituted."""
    (instance,) = Parser(plant).AddModelsFromString(rename(TOCABI_URDF.read_text()), "urdf")
    return instance


def renamed(names):
    return tuple(rename(n) for n in names)


RENAMED = dataclasses.replace(
    TOCABI,
    add_to_plant=add_renamed_robot,
    pelvis_body=rename(TOCABI.pelvis_body),
    left_foot_body=rename(TOCABI.left_foot_body),
    right_foot_body=rename(TOCABI.right_foot_body),
    left_sole_frame=rename(TOCABI.left_sole_frame),
    right_sole_frame=rename(TOCABI.right_sole_frame),
    actuated_joints=renamed(TOCABI.actuated_joints),
    left_leg_joints=renamed(TOCABI.left_leg_joints),
    right_leg_joints=renamed(TOCABI.right_leg_joints),
    walking_ready_pose={rename(k): v for k, v in TOCABI.walking_ready_pose.items()},
)


def _plant(spec: RobotSpec):
    """A discrete plant with a SceneGraph (the estimator reads collision geometry)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0005), builder)
    instance = spec.add_to_plant(plant)
    plant.Finalize()
    return plant, instance


def test_the_renamed_robot_shares_no_name_with_tocabi():
    def names(spec):
        plant, instance = _plant(spec)
        bodies = {plant.get_body(i).name() for i in plant.GetBodyIndices(instance)}
        joints = {plant.get_joint(i).name() for i in plant.GetJointIndices(instance)}
        frames = {plant.get_frame(i).name() for i in plant.GetFrameIndices(instance)}
        return plant, {n for n in bodies | joints | frames if not n.startswith("__")}

    tocabi, ours = names(TOCABI)
    other, theirs = names(RENAMED)
    assert len(ours) == len(theirs) > 100
    assert not ours & theirs, sorted(ours & theirs)[:5]
    assert other.num_positions() == tocabi.num_positions()


def test_ik_solves_the_same_standing_pose_with_other_names():
    results = []
    for spec in (TOCABI, RENAMED):
        q_joints, q_full, info = ik_for_standing(com_height=COM_HEIGHT, ik=make_whole_body_ik(spec))
        assert info["converged"]
        results.append((q_joints, q_full))
    np.testing.assert_allclose(results[1][0], results[0][0], atol=1e-12)
    np.testing.assert_allclose(results[1][1], results[0][1], atol=1e-12)
    # and the joints it moved are the legs, named by the spec
    ready = TOCABI.walking_ready_positions()
    moved = {TOCABI.actuated_joints[i] for i in np.flatnonzero(results[0][0] != ready)}
    assert moved and moved <= set(TOCABI.leg_joints)


def test_estimator_gives_the_same_com_cp_and_soles_with_other_names():
    estimates = []
    for spec in (TOCABI, RENAMED):
        plant, instance = _plant(spec)
        system = make_state_estimator(spec, plant=plant)
        context = plant.CreateDefaultContext()
        spec.stand_on_ground(plant, context, instance)
        v = np.zeros(plant.num_velocities())
        v[3:6] = [0.2, -0.1, 0.0]  # the floating base moves: CP ahead of the CoM
        plant.SetVelocities(context, v)
        x = plant.GetPositionsAndVelocities(context)
        estimates.append(system.estimator.estimate(x, ContactResults()))
    tocabi, other = estimates
    for key in ("com", "com_velocity", "capture_point", "foot_positions"):
        np.testing.assert_allclose(other[key], tocabi[key], atol=1e-12, err_msg=key)
    feet = tocabi["foot_positions"]
    assert feet[1] > 0.05 and feet[3] < -0.05  # left sole left, right sole right
    assert np.linalg.norm(tocabi["capture_point"] - tocabi["com"][:2]) > 0.01


# (SSP flag, SSP index, support side): left support, right support, a DSP
@pytest.mark.parametrize("phase", [[1.0, 3.0, LEFT], [1.0, 4.0, RIGHT], [0.0, 4.0, RIGHT]])
def test_feedforward_keeps_the_same_joints_with_other_names(phase):
    kept = []
    for spec in (TOCABI, RENAMED):
        system = make_velocity_feedforward(spec, mode="legs_swing_ankle")
        context = system.CreateDefaultContext()
        n = len(spec.actuated_joints)
        system.GetInputPort("desired_state").FixValue(context, np.ones(2 * n))
        gait = np.array(phase[:2] + [0.0] * 6 + phase[2:] + [0.0, 0.0])
        system.GetInputPort("gait_phase").FixValue(context, gait)
        v = system.GetOutputPort("desired_state").Eval(context)[n:]
        kept.append({TOCABI.actuated_joints[i] for i in np.flatnonzero(v)})
    assert kept[0] == kept[1]
    assert set(TOCABI.knee_joints) <= kept[0] < set(TOCABI.leg_joints)  # some ankles dropped


def test_walking_ready_com_height_comes_from_the_plant_factory():
    assert RENAMED.walking_ready_com_height() == TOCABI.walking_ready_com_height()
    assert 0.7 < TOCABI.walking_ready_com_height() < 1.0


def test_support_geometry_is_the_spec_sole():
    geometry = support_geometry(TOCABI)
    lo, hi = geometry.foot_box(np.zeros(2), margins=False)
    np.testing.assert_allclose([lo[0], hi[0]], TOCABI.sole_x_range)
    assert hi[1] - lo[1] == pytest.approx(TOCABI.sole_width)
    # the sole contact points span the same rectangle
    points = TOCABI.sole_contact_points
    np.testing.assert_allclose([points[:, 0].min(), points[:, 0].max()], [lo[0], hi[0]])
    np.testing.assert_allclose([points[:, 1].min(), points[:, 1].max()], [lo[1], hi[1]])


def test_systems_import_nothing_from_models():
    root = pathlib.Path(__file__).resolve().parents[1] / "systems"
    pattern = re.compile(r"^\s*(from models|import models)\b", re.MULTILINE)
    offenders = [p.name for p in sorted(root.glob("*.py")) if pattern.search(p.read_text())]
    assert not offenders


def test_inconsistent_specs_are_refused_naming_the_field():
    with pytest.raises(ValueError, match="left_leg_joints"):
        dataclasses.replace(TOCABI, left_leg_joints=TOCABI.left_leg_joints[:5])
    with pytest.raises(ValueError, match="walking_ready_pose"):
        dataclasses.replace(TOCABI, walking_ready_pose={"L_Knee_Joint": 0.6})
    with pytest.raises(ValueError, match="sole_x_range"):
        dataclasses.replace(TOCABI, sole_x_range=(0.1, 0.2))
    with pytest.raises(ValueError, match="right_leg_joints"):
        dataclasses.replace(TOCABI, right_leg_joints=("R_Knee_Joint",) * 5 + ("Nope",))
