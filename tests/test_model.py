"""Tests of our TOCABI model (models/tocabi.urdf, models/__init__.py) against the facts file."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.geometry import Role, Sphere
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint, WeldJoint
from pydrake.systems.framework import DiagramBuilder

import models
from models import generate_tocabi as gen

_AXIS = {"x": 0, "y": 1, "z": 2}


@pytest.fixture(scope="module")
def facts() -> dict:
    if not gen.DEFAULT_FACTS.exists():
        pytest.skip(f"facts file {gen.DEFAULT_FACTS} not available")
    return gen.load_facts()


@pytest.fixture(scope="module")
def robot():
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=5e-4)
    instance = models.add_tocabi(plant)
    plant.Finalize()
    diagram = builder.Build()
    return plant, scene_graph, instance, diagram


def _summary(facts: dict, prefix: str) -> dict:
    (key,) = [k for k in facts["summary"] if k.startswith(prefix)]
    return facts["summary"][key]


def _com_about_cm(body) -> np.ndarray:
    """Rotational inertia of a body about its CoM, in the body frame [kg m^2]."""
    m_bo = body.default_spatial_inertia()
    return m_bo.Shift(m_bo.get_com()).CalcRotationalInertia().CopyToFullMatrix3()


def test_committed_urdf_matches_generator(facts):
    assert models.TOCABI_URDF.read_text() == gen.generate_urdf_text(facts)


def test_joint_names_and_tree_as_in_facts(facts, robot):
    plant, _, instance, _ = robot
    revolute = [j for j in facts["joints"] if j["type"] == "revolute"]
    assert len(revolute) == 33
    assert models.ACTUATED_JOINT_NAMES == tuple(j["name"] for j in revolute)
    assert plant.num_actuators() == 33
    actuated = [plant.get_joint_actuator(a).joint().name() for a in plant.GetJointActuatorIndices()]
    assert tuple(actuated) == models.ACTUATED_JOINT_NAMES
    assert len(models.LEG_JOINT_NAMES) == 12 and len(models.UPPER_BODY_JOINT_NAMES) == 21
    assert set(models.LEG_JOINT_NAMES) | set(models.UPPER_BODY_JOINT_NAMES) == set(actuated)
    assert models.LEG_JOINT_NAMES[:6] == tuple(
        f"L_{s}_Joint" for s in ("HipYaw", "HipRoll", "HipPitch", "Knee", "AnklePitch", "AnkleRoll")
    )
    for j in facts["joints"]:
        joint = plant.GetJointByName(j["name"], instance)
        assert joint.parent_body().name() == j["parent"], j["name"]
        assert joint.child_body().name() == j["child"], j["name"]
        expected = RigidTransform(RollPitchYaw(j["origin_rpy"]), j["origin_xyz"])
        X_PF = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        X_CM = joint.frame_on_child().GetFixedPoseInBodyFrame()
        assert X_PF.IsNearlyEqualTo(expected, 1e-12), j["name"]
        assert X_CM.IsNearlyEqualTo(RigidTransform(), 1e-12), j["name"]
        if j["type"] == "revolute":
            assert isinstance(joint, RevoluteJoint)
            np.testing.assert_allclose(joint.revolute_axis(), j["axis"], atol=1e-12)
        else:
            assert isinstance(joint, WeldJoint)
    # Pelvis is the floating base: 7 + 33 positions, no joint from the world in the URDF.
    assert plant.num_positions() == 40 and plant.num_velocities() == 39
    assert plant.GetBodyByName(models.PELVIS_BODY, instance).is_floating_base_body()
    assert plant.num_bodies() == 1 + len(facts["links"])


def test_masses_and_coms_as_published(facts, robot):
    plant, _, instance, _ = robot
    context = plant.CreateDefaultContext()
    total = plant.CalcTotalMass(context, [instance])
    assert abs(total - 95.6) <= 0.5
    assert total == pytest.approx(facts["summary"]["total_mass_urdf_kg"], abs=1e-9)
    for link in facts["links"]:
        body = plant.GetBodyByName(link["name"], instance)
        assert body.default_mass() == pytest.approx(link["mass"], abs=1e-12)
        np.testing.assert_allclose(body.default_com(), link["com_xyz"], atol=1e-12)


def test_thigh_and_shank_lengths_from_forward_kinematics(facts, robot):
    plant, _, instance, _ = robot
    context = plant.CreateDefaultContext()
    models.standing_initial_state(plant, context, instance)
    for side in ("L", "R"):
        p = {
            name: plant.GetJointByName(f"{side}_{name}_Joint", instance)
            .frame_on_child()
            .CalcPoseInWorld(context)
            .translation()
            for name in ("HipPitch", "Knee", "AnklePitch")
        }
        thigh = np.linalg.norm(p["Knee"] - p["HipPitch"])
        shank = np.linalg.norm(p["AnklePitch"] - p["Knee"])
        assert thigh == pytest.approx(facts["summary"]["thigh_hip_to_knee_m"], abs=1e-6)
        assert shank == pytest.approx(facts["summary"]["shank_knee_to_ankle_m"], abs=1e-6)
    hip_spacing = np.linalg.norm(
        plant.GetJointByName("L_HipPitch_Joint")
        .frame_on_child()
        .CalcPoseInWorld(context)
        .translation()
        - plant.GetJointByName("R_HipPitch_Joint")
        .frame_on_child()
        .CalcPoseInWorld(context)
        .translation()
    )
    assert hip_spacing == pytest.approx(facts["summary"]["hip_lateral_spacing_m"], abs=1e-6)


def test_every_link_inertia_physically_valid(facts, robot):
    plant, _, instance, _ = robot
    published_ok = {
        link["name"] for link in facts["links"] if not link["plausibility"]["implausible"]
    }
    for link in facts["links"]:
        body = plant.GetBodyByName(link["name"], instance)
        spatial = body.default_spatial_inertia()
        assert spatial.IsPhysicallyValid(), link["name"]
        rot = body.default_rotational_inertia()
        assert rot.CouldBePhysicallyValid(), link["name"]
        moments = np.sort(np.linalg.eigvalsh(_com_about_cm(body)))
        assert moments[0] > 0.0, link["name"]
        assert moments[0] + moments[1] >= moments[2], link["name"]
        if link["name"] in published_ok:  # plausible ones keep the published inertia
            np.testing.assert_allclose(
                _com_about_cm(body), gen.inertia_matrix(link["inertia"]), atol=1e-12
            )
    # The published ones really were invalid (so the check above can fail).
    bad = gen.inertia_matrix(facts["links"][1]["inertia"])
    m = np.sort(np.linalg.eigvalsh(bad))
    assert m[0] + m[1] < m[2]


def test_rotor_inertia_restores_the_folded_motor_inertia(facts, robot):
    plant, _, instance, _ = robot
    links = {link["name"]: link for link in facts["links"]}
    entries = facts["implausible_inertia_links"]
    assert len(entries) == 31
    checked_legs = set()
    for entry in entries:
        joint = entry["parent_joint"]
        actuator = plant.GetJointActuatorByName(models.actuator_name(joint), instance)
        assert actuator.joint().name() == joint
        assert actuator.default_gear_ratio() == 100.0
        reflected = actuator.default_reflected_inertia()
        assert reflected == pytest.approx(actuator.default_rotor_inertia() * 100.0**2)
        # Equal to the facts' excess (plus the <= 1.2 % margin that keeps the link strictly valid).
        assert entry["excess"] <= reflected <= 1.012 * entry["excess"], joint
        # Link moment about that axis + reflected inertia = the published moment, exactly.
        k = _AXIS[entry["largest_diag_axis"]]
        body = plant.GetBodyByName(entry["link"], instance)
        published = gen.inertia_matrix(links[entry["link"]]["inertia"])[k, k]
        assert _com_about_cm(body)[k, k] + reflected == pytest.approx(published, abs=1e-10)
        if joint in models.LEG_JOINT_NAMES:
            assert reflected <= 1.008 * entry["excess"], joint
            checked_legs.add(joint)
    assert checked_legs == set(models.LEG_JOINT_NAMES)


def test_effort_limits_and_damping_from_mujoco(facts, robot):
    plant, _, instance, _ = robot
    for j in facts["joints"]:
        if j["type"] != "revolute":
            continue
        actuator = plant.GetJointActuatorByName(models.actuator_name(j["name"]), instance)
        lo, hi = j["mjcf_actuator"]["ctrlrange"]
        assert actuator.effort_limit() == pytest.approx(hi) and lo == -hi
        joint = plant.GetJointByName(j["name"], instance)
        assert joint.default_damping() == pytest.approx(j["mjcf"]["damping"])
    assert plant.GetJointActuatorByName("L_HipYaw_Motor").effort_limit() == 333.0


def test_walking_ready_pose_heights_match_facts(facts, robot):
    plant, _, instance, _ = robot
    context = plant.CreateDefaultContext()
    for arms, prefix in (
        ("zero", "walking_ready_configuration("),
        ("front", "walking_ready_configuration_arms_as_mjcf_front_key"),
    ):
        ref = _summary(facts, prefix)
        q = models.walking_ready_joint_positions(arms=arms)
        assert [q[f"L_{n}_Joint"] for n in ("HipPitch", "Knee", "AnklePitch")] == ref[
            "q_hip_knee_ankle_pitch"
        ]
        pelvis_z = models.standing_initial_state(plant, context, instance, joint_positions=q)
        com = plant.CalcCenterOfMassPositionInWorld(context, [instance])
        assert abs(com[2] - ref["com_height_above_sole"]) <= 0.03, arms
        assert pelvis_z == pytest.approx(ref["pelvis_origin_height_above_sole"], abs=1e-4)
    # The "front" arms are the MJCF keyframe's.
    key = facts["mjcf"]["keyframes"][0]
    assert key["name"] == "front"
    mjcf_names = [j["name"] for j in facts["mjcf"]["joints"][1:]]
    front = dict(zip(mjcf_names, key["qpos"][7:], strict=True))
    assert models.walking_ready_joint_positions() == pytest.approx(front)


def test_standing_helper_puts_both_soles_flat_on_the_ground(robot):
    plant, _, instance, _ = robot
    context = plant.CreateDefaultContext()
    models.standing_initial_state(plant, context, instance, feet_midpoint_xy=(0.3, -0.2))
    soles = []
    for foot, frame in (
        (models.LEFT_FOOT_BODY, models.LEFT_SOLE_FRAME),
        (models.RIGHT_FOOT_BODY, models.RIGHT_SOLE_FRAME),
    ):
        X_WS = plant.GetFrameByName(frame, instance).CalcPoseInWorld(context)
        assert X_WS.translation()[2] == pytest.approx(0.0, abs=1e-9)
        assert X_WS.rotation().IsNearlyIdentity(1e-9)
        X_WF = plant.GetBodyByName(foot, instance).EvalPoseInWorld(context)
        pts = X_WF.multiply(models.SOLE_CONTACT_POINTS_IN_FOOT.T).T
        np.testing.assert_allclose(pts[:, 2], 0.0, atol=1e-9)
        soles.append(X_WS.translation())
    np.testing.assert_allclose(0.5 * (soles[0] + soles[1])[:2], (0.3, -0.2), atol=1e-9)
    assert np.all(plant.GetVelocities(context, instance) == 0.0)
    bent = models.walking_ready_joint_positions()
    bent["L_AnkleRoll_Joint"] = 0.1  # left foot tilted: not flat
    with pytest.raises(ValueError, match="not flat"):
        models.standing_initial_state(plant, context, instance, joint_positions=bent)


def test_only_the_soles_collide_with_spheres_on_the_sole_plane(robot):
    plant, scene_graph, instance, diagram = robot
    inspector = scene_graph.model_inspector()
    feet = {models.LEFT_FOOT_BODY, models.RIGHT_FOOT_BODY}
    for index in plant.GetBodyIndices(instance):
        body = plant.get_body(index)
        geometries = plant.GetCollisionGeometriesForBody(body)
        if body.name() not in feet:
            assert geometries == [], body.name()
            continue
        assert len(geometries) == len(models.SOLE_CONTACT_POINTS_IN_FOOT) == 8
        lowest = []
        for g in geometries:
            shape = inspector.GetShape(g)
            assert isinstance(shape, Sphere)
            assert 0.005 <= shape.radius() <= 0.01
            p = inspector.GetPoseInFrame(g).translation()
            lowest.append(p - [0.0, 0.0, shape.radius()])
            props = inspector.GetProperties(g, Role.kProximity)
            stiffness = props.GetProperty("material", "point_contact_stiffness")
            assert stiffness == models.SOLE_POINT_CONTACT_STIFFNESS
            tau = props.GetProperty("material", "relaxation_time")
            assert tau == models.SOLE_RELAXATION_TIME
            friction = props.GetProperty("material", "coulomb_friction")
            assert 0.8 <= friction.dynamic_friction() <= friction.static_friction() <= 1.0
        lowest = np.array(lowest)
        np.testing.assert_allclose(
            lowest[np.lexsort(lowest.T)],
            models.SOLE_CONTACT_POINTS_IN_FOOT[np.lexsort(models.SOLE_CONTACT_POINTS_IN_FOOT.T)],
            atol=1e-12,
        )
    pts = models.SOLE_CONTACT_POINTS_IN_FOOT
    assert (pts[:, 0].min(), pts[:, 0].max()) == pytest.approx(models.SOLE_X_RANGE)
    assert pts[:, 1].max() - pts[:, 1].min() == pytest.approx(models.SOLE_WIDTH)
    np.testing.assert_allclose(pts[:, 2], -models.ANKLE_HEIGHT)


def test_plausible_inertia_removes_at_least_the_excess():
    # A rod-like link with 0.3 kg m^2 of motor inertia folded in about z.
    matrix = np.diag([0.02, 0.03, 0.35])
    excess = 0.35 - 0.05
    fixed, removed = gen.plausible_inertia(matrix, 2, excess)
    m = np.sort(np.linalg.eigvalsh(fixed))
    assert removed >= excess and removed == pytest.approx(excess + 0.01 * 0.05, rel=1e-6)
    assert m[0] + m[1] - m[2] == pytest.approx(gen.TRIANGLE_SLACK * (m[0] + m[1]), rel=1e-6)
    already_ok = np.diag([0.02, 0.03, 0.04])
    same, removed0 = gen.plausible_inertia(already_ok, 2, 0.0)
    assert removed0 == 0.0 and np.array_equal(same, already_ok)


def test_add_tocabi_with_another_name_and_without_scene_graph():
    plant = MultibodyPlant(time_step=0.0)
    a = models.add_tocabi(plant, name="tocabi_a")
    b = models.add_tocabi(plant, name="tocabi_b")
    plant.Finalize()
    assert plant.GetModelInstanceName(a) == "tocabi_a" and a != b
    assert plant.num_actuators() == 66
    with pytest.raises(ValueError, match="name"):
        models.add_tocabi(MultibodyPlant(0.0), name="")
    with pytest.raises(ValueError, match="arms"):
        models.walking_ready_joint_positions(arms="up")


def test_sole_contact_is_stiff_but_gives_a_few_tenths_of_a_mm():
    """0.3 s standing under joint PD on a rigid-ish ground at the 0.5 ms SAP step."""
    from pydrake.geometry import AddContactMaterial, HalfSpace, ProximityProperties
    from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
    from pydrake.multibody.tree import PdControllerGains
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.primitives import ConstantVectorSource

    builder = DiagramBuilder()
    config = MultibodyPlantConfig(time_step=5e-4, discrete_contact_approximation="sap")
    plant, _ = AddMultibodyPlant(config, builder)
    instance = models.add_tocabi(plant)
    ground = ProximityProperties()
    AddContactMaterial(
        dissipation=5.0, point_stiffness=1e9, friction=CoulombFriction(1.0, 0.9), properties=ground
    )
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(), "g", ground)
    for name in models.ACTUATED_JOINT_NAMES:
        kp, kd = (4500.0, 70.0) if name in models.LEG_JOINT_NAMES else (1000.0, 30.0)
        actuator = plant.GetJointActuatorByName(models.actuator_name(name))
        actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))
    plant.Finalize()
    q = models.walking_ready_joint_positions()
    q_des = [q[plant.get_joint_actuator(a).joint().name()] for a in plant.GetJointActuatorIndices()]
    desired = builder.AddSystem(ConstantVectorSource(np.concatenate([q_des, np.zeros(33)])))
    builder.Connect(desired.get_output_port(), plant.get_desired_state_input_port(instance))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(33)))
    builder.Connect(zero.get_output_port(), plant.get_actuation_input_port(instance))
    simulator = Simulator(builder.Build())
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    z0 = models.standing_initial_state(plant, context, instance)
    simulator.AdvanceTo(0.3)
    depth = []
    for foot in (models.LEFT_FOOT_BODY, models.RIGHT_FOOT_BODY):
        X_WF = plant.GetBodyByName(foot, instance).EvalPoseInWorld(context)
        depth.append(-X_WF.multiply(models.SOLE_CONTACT_POINTS_IN_FOOT.T).T[:, 2])
    depth = np.concatenate(depth)
    # 942 N over 16 spheres of 2e5 N/m: about 0.3 mm each; never through the floor.
    assert 0.05e-3 < depth.mean() < 1.0e-3
    assert depth.max() < 3e-3
    pelvis_z = plant.GetBodyByName(models.PELVIS_BODY, instance).EvalPoseInWorld(context)
    assert abs(pelvis_z.translation()[2] - z0) < 0.01
