"""State estimator: CoP/ZMP maths against hand computation, and a robot standing in simulation."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.geometry import (
    AddCompliantHydroelasticProperties,
    AddContactMaterial,
    AddRigidHydroelasticProperties,
    Box,
    HalfSpace,
    ProximityProperties,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

import models
from diagrams.robot_blocks import make_state_estimator
from diagrams.scenario import Scenario
from diagrams.tocabi_station import make_tocabi_station
from systems.state_estimator import (
    OUTPUT_SIZES,
    StateEstimatorParams,
    cop_from_point_forces,
    cop_from_wrench,
    shift_wrench,
    total_zmp,
    wrench_about_point,
)

G = 9.81


def test_cop_of_known_point_forces_hand_computed():
    points = [[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.0, 0.1, 0.0]]
    forces = [[0.0, 0.0, 100.0], [0.0, 0.0, 300.0], [0.0, 0.0, 100.0]]
    # x = (0.2 * 300) / 500 = 0.12, y = (0.1 * 100) / 500 = 0.02
    np.testing.assert_allclose(cop_from_point_forces(points, forces), [0.12, 0.02], atol=1e-12)
    # tangential (friction) forces at points on the ground do not move the CoP
    sheared = [[30.0, -5.0, 100.0], [-10.0, 20.0, 300.0], [4.0, 4.0, 100.0]]
    np.testing.assert_allclose(cop_from_point_forces(points, sheared), [0.12, 0.02], atol=1e-12)
    assert cop_from_point_forces(points, np.zeros((3, 3))) is None  # no load: no CoP


def test_wrench_about_ankle_matches_direct_sum_and_gives_the_same_cop():
    rng = np.random.default_rng(3)
    ankle = np.array([0.05, 0.1, 0.1585])
    points = np.column_stack([rng.uniform(-0.1, 0.2, 6), rng.uniform(0.03, 0.17, 6), np.zeros(6)])
    forces = np.column_stack(
        [rng.uniform(-20, 20, 6), rng.uniform(-20, 20, 6), rng.uniform(0, 200, 6)]
    )
    w = wrench_about_point(points, forces, ankle)
    tau = np.zeros(3)
    for p, f in zip(points, forces, strict=True):
        r = p - ankle
        tau += [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]]
    np.testing.assert_allclose(w[:3], tau, atol=1e-10)
    np.testing.assert_allclose(w[3:], forces.sum(axis=0), atol=1e-10)
    # an ankle FTS (wrench 0.1585 m above the ground) gives the normal-force-weighted mean
    weighted = (forces[:, 2:3] * points[:, :2]).sum(axis=0) / forces[:, 2].sum()
    np.testing.assert_allclose(cop_from_wrench(w, ankle), weighted, atol=1e-12)
    # moving the wrench to another point keeps its CoP
    other = np.array([-0.3, 0.4, 0.7])
    np.testing.assert_allclose(
        cop_from_wrench(shift_wrench(w, ankle, other), other), weighted, atol=1e-12
    )


def test_total_zmp_of_two_feet_hand_computed():
    left_ankle, right_ankle = np.array([0.0, 0.12, 0.16]), np.array([0.1, -0.12, 0.16])
    # left: 600 N at (0.02, 0.12); right: 200 N at (0.1, -0.14)
    wl = wrench_about_point([[0.02, 0.12, 0.0]], [[0.0, 0.0, 600.0]], left_ankle)
    wr = wrench_about_point([[0.1, -0.14, 0.0]], [[0.0, 0.0, 200.0]], right_ankle)
    expected = [(0.02 * 600 + 0.1 * 200) / 800, (0.12 * 600 - 0.14 * 200) / 800]
    np.testing.assert_allclose(total_zmp(wl, left_ankle, wr, right_ankle), expected, atol=1e-12)


def _standing_robot():
    """The project's station (SAP, 0.5 ms, sole spheres, PD + gravity compensation) holding
    the walking-ready pose, with the estimator on its exported `state` / `contact_results`."""
    station = make_tocabi_station(scenario=Scenario())
    builder = DiagramBuilder()
    robot = builder.AddSystem(station.diagram)
    estimator = builder.AddSystem(
        make_state_estimator(
            models.TOCABI, plant=station.plant, com_height=0.89, params=StateEstimatorParams()
        )
    )
    builder.Connect(robot.GetOutputPort("state"), estimator.GetInputPort("state"))
    builder.Connect(
        robot.GetOutputPort("contact_results"), estimator.GetInputPort("contact_results")
    )
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    station.set_initial_state(ctx)
    robot.GetInputPort("desired_state").FixValue(
        robot.GetMyMutableContextFromRoot(ctx), station.default_desired_state()
    )
    return diagram, station.plant, estimator, ctx


@pytest.mark.slow
def test_standing_robot_weight_zmp_and_cp():
    """Standing still: feet carry m g, ZMP = CP = CoM ground projection (static equilibrium)."""
    diagram, plant, estimator, ctx = _standing_robot()
    simulator = Simulator(diagram, ctx)
    simulator.AdvanceTo(1.0)
    est_ctx = estimator.GetMyContextFromRoot(ctx)
    out = {name: estimator.GetOutputPort(name).Eval(est_ctx).copy() for name in OUTPUT_SIZES}
    for name, size in OUTPUT_SIZES.items():
        assert out[name].shape == (size,)
    mass = plant.CalcTotalMass(plant.GetMyContextFromRoot(ctx))
    fz = out["left_foot_wrench"][5] + out["right_foot_wrench"][5]
    assert abs(fz - mass * G) < 0.02 * mass * G, (fz, mass * G)
    np.testing.assert_allclose(out["normal_forces"].sum(), fz, rtol=1e-12)
    assert np.linalg.norm(out["com_velocity"]) < 2e-3  # it is really at rest
    np.testing.assert_allclose(out["zmp"], out["com"][:2], atol=0.01)
    np.testing.assert_allclose(out["capture_point"], out["com"][:2], atol=0.005)
    np.testing.assert_array_equal(out["contact"], [1.0, 1.0])
    # each foot's CoP lies on its sole, and the two CoPs weighted by load give the ZMP
    fl, fr = out["left_foot_wrench"][5], out["right_foot_wrench"][5]
    assert fl > 0.3 * mass * G and fr > 0.3 * mass * G  # symmetric stance: both feet loaded
    plant_ctx = plant.GetMyContextFromRoot(ctx)
    for side, body in (("left", models.LEFT_FOOT_BODY), ("right", models.RIGHT_FOOT_BODY)):
        offset = (
            out[f"{side}_cop"]
            - plant.GetBodyByName(body).EvalPoseInWorld(plant_ctx).translation()[:2]
        )
        assert models.SOLE_X_RANGE[0] < offset[0] < models.SOLE_X_RANGE[1], (side, offset)
        assert abs(offset[1]) < 0.5 * models.SOLE_WIDTH, (side, offset)
    np.testing.assert_allclose(
        out["zmp"], (fl * out["left_cop"] + fr * out["right_cop"]) / (fl + fr), atol=1e-9
    )
    # the estimator's wrench equals the raw contact results summed over the left sole
    contact_results = plant.get_contact_results_output_port().Eval(plant_ctx)
    left = int(plant.GetBodyByName(models.LEFT_FOOT_BODY).index())
    total = np.zeros(3)
    for i in range(contact_results.num_point_pair_contacts()):
        info = contact_results.point_pair_contact_info(i)
        if int(info.bodyB_index()) == left:
            total += info.contact_force()
        elif int(info.bodyA_index()) == left:
            total -= info.contact_force()
    np.testing.assert_allclose(out["left_foot_wrench"][3:], total, atol=1e-9)
    # and the torques, CoPs and ZMP are the hand-checked helpers' on those contacts
    ankles = [
        plant.GetBodyByName(b).EvalPoseInWorld(plant_ctx).translation()
        for b in (models.LEFT_FOOT_BODY, models.RIGHT_FOOT_BODY)
    ]
    for k, body in enumerate((models.LEFT_FOOT_BODY, models.RIGHT_FOOT_BODY)):
        index = int(plant.GetBodyByName(body).index())
        points, forces = [], []
        for i in range(contact_results.num_point_pair_contacts()):
            info = contact_results.point_pair_contact_info(i)
            sign = (int(info.bodyB_index()) == index) - (int(info.bodyA_index()) == index)
            if sign:
                points.append(info.contact_point())
                forces.append(sign * info.contact_force())
        wrench = wrench_about_point(points, forces, ankles[k])
        side = ("left", "right")[k]
        np.testing.assert_allclose(out[f"{side}_foot_wrench"], wrench, atol=1e-9)
        np.testing.assert_allclose(
            out[f"{side}_cop"], cop_from_wrench(wrench, ankles[k]), atol=1e-12
        )
    zmp = total_zmp(out["left_foot_wrench"], ankles[0], out["right_foot_wrench"], ankles[1])
    np.testing.assert_allclose(out["zmp"], zmp, atol=1e-12)
    # the measured sole points are the model's l_sole / r_sole frames (defined in the URDF)
    soles = [
        plant.GetFrameByName(name).CalcPoseInWorld(plant_ctx).translation()[:2]
        for name in ("l_sole", "r_sole")
    ]
    np.testing.assert_allclose(out["foot_positions"], np.concatenate(soles), atol=1e-12)


def test_params_refuse_bad_values():
    _, plant, _, _ = _standing_robot()
    with pytest.raises(ValueError, match="state estimator com_height"):
        make_state_estimator(models.TOCABI, plant=plant, com_height=0.0)
    with pytest.raises(ValueError, match="contact_force_threshold"):
        StateEstimatorParams(contact_force_threshold=-1.0).validate()


def test_airborne_robot_reports_no_contact_and_safe_fallbacks():
    """5 cm above the ground: no contact, zero wrenches, CoPs under the ankles, ZMP = CoM xy."""
    diagram, plant, estimator, ctx = _standing_robot()
    plant_ctx = plant.GetMyMutableContextFromRoot(ctx)
    q = plant.GetPositions(plant_ctx)
    q[6] += 0.05  # floating base z (quaternion first, then xyz)
    plant.SetPositions(plant_ctx, q)
    est_ctx = estimator.GetMyContextFromRoot(ctx)
    out = {name: estimator.GetOutputPort(name).Eval(est_ctx).copy() for name in OUTPUT_SIZES}
    np.testing.assert_array_equal(out["contact"], [0.0, 0.0])
    np.testing.assert_array_equal(out["normal_forces"], [0.0, 0.0])
    np.testing.assert_array_equal(out["left_foot_wrench"], np.zeros(6))
    np.testing.assert_array_equal(out["right_foot_wrench"], np.zeros(6))
    np.testing.assert_allclose(out["zmp"], out["com"][:2])
    for side, body in (("left", models.LEFT_FOOT_BODY), ("right", models.RIGHT_FOOT_BODY)):
        ankle = plant.GetBodyByName(body).EvalPoseInWorld(plant_ctx).translation()
        np.testing.assert_allclose(out[f"{side}_cop"], ankle[:2])


def test_params_load_from_yaml():
    params = yaml_load_typed(schema=StateEstimatorParams, data="min_cop_normal_force: 2.0\n")
    assert params.min_cop_normal_force == 2.0 and params.contact_force_threshold == 20.0
    params.validate()


def test_hydroelastic_contact_two_resting_feet():
    """Hydroelastic path: two compliant boxes named as the feet rest on a rigid ground; each
    carries its own weight, its CoP is under its mass centre (not the box centre, 3 cm ahead),
    and the ZMP is under the common CoM."""
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(
        time_step=1e-3, discrete_contact_approximation="sap", contact_model="hydroelastic"
    )
    plant, _ = AddMultibodyPlant(config, builder)
    ground = ProximityProperties()
    AddRigidHydroelasticProperties(ground)
    AddContactMaterial(friction=CoulombFriction(1.0, 1.0), properties=ground)
    plant.RegisterCollisionGeometry(plant.world_body(), RigidTransform(), HalfSpace(), "g", ground)
    masses = {models.LEFT_FOOT_BODY: 10.0, models.RIGHT_FOOT_BODY: 30.0}
    for name, mass in masses.items():
        body = plant.AddRigidBody(name, SpatialInertia.SolidBoxWithMass(mass, 0.3, 0.13, 0.05))
        props = ProximityProperties()
        AddCompliantHydroelasticProperties(0.01, 1e6, props)
        AddContactMaterial(dissipation=5.0, friction=CoulombFriction(1.0, 1.0), properties=props)
        box_pose = RigidTransform([0.03, 0.0, -0.075])  # sole 0.1 m below the "ankle" origin
        plant.RegisterCollisionGeometry(body, box_pose, Box(0.3, 0.13, 0.05), name, props)
    plant.Finalize()
    estimator = builder.AddSystem(make_state_estimator(models.TOCABI, plant=plant))
    builder.Connect(plant.get_state_output_port(), estimator.GetInputPort("state"))
    builder.Connect(
        plant.get_contact_results_output_port(), estimator.GetInputPort("contact_results")
    )
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    plant_ctx = plant.GetMyMutableContextFromRoot(ctx)
    origins = {models.LEFT_FOOT_BODY: [0.0, 0.2, 0.1], models.RIGHT_FOOT_BODY: [0.5, -0.2, 0.1]}
    for name, origin in origins.items():
        plant.SetFreeBodyPose(plant_ctx, plant.GetBodyByName(name), RigidTransform(origin))
    Simulator(diagram, ctx).AdvanceTo(0.5)
    results = plant.get_contact_results_output_port().Eval(plant_ctx)
    assert results.num_hydroelastic_contacts() == 2 and results.num_point_pair_contacts() == 0
    est_ctx = estimator.GetMyContextFromRoot(ctx)
    out = {name: estimator.GetOutputPort(name).Eval(est_ctx) for name in OUTPUT_SIZES}
    for side, name in (("left", models.LEFT_FOOT_BODY), ("right", models.RIGHT_FOOT_BODY)):
        assert abs(out[f"{side}_foot_wrench"][5] - masses[name] * G) < 0.01 * masses[name] * G
        centre = plant.GetBodyByName(name).EvalPoseInWorld(plant_ctx).translation()[:2]
        np.testing.assert_allclose(out[f"{side}_cop"], centre, atol=2e-3)
    np.testing.assert_allclose(out["zmp"], out["com"][:2], atol=2e-3)
