"""The TOCABI station: plant + scene graph + ground + joint PD + gravity compensation + pelvis
push + fall detector, as one Diagram with named ports (wiring only; the blocks are in
systems/).

Exported ports of ``TocabiStation.diagram``:
- inputs: ``desired_state`` (66: q_des, v_des of the 33 actuated joints in
  ``models.ACTUATED_JOINT_NAMES`` order, rad and rad/s); ``actuation_feedforward`` (33, N m,
  only when built with ``feedforward_input=True``; added to the gravity feed-forward);
  ``support_shares`` (2: left, right weight shares for the gravity compensation, optional:
  unconnected means half each); ``com_acceleration`` (3, world m/s^2, optional: the inertial
  feed-forward of the gravity compensation, unconnected means 0); ``joint_accelerations`` (33,
  rad/s^2, actuator order, optional: the joints' share of that feed-forward, unconnected
  means 0).
- outputs: ``state`` (plant q, v: 40 + 39), ``com`` (3), ``com_velocity`` (3),
  ``pelvis_position`` (3), ``tilt`` (1, rad), ``fallen`` (1), ``push_force`` (3, world N),
  ``gravity_compensation`` (33, N m), ``contact_results`` (abstract ContactResults),
  ``body_poses`` (abstract), ``query_object`` (abstract, for sensors/visualisers).
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import AddContactMaterial, Box, ProximityProperties
from pydrake.lcm import DrakeLcm
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlant
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    LogVectorOutput,
    Multiplexer,
    SharedPointerSystem,
)
from pydrake.visualization import ApplyVisualizationConfig

import models
from diagrams.robot_blocks import support_geometry
from diagrams.scenario import Scenario
from systems.fall_detector import FallDetector, SimulationOutcome, simulate_until_fall
from systems.joint_pd import GravityCompensation, set_pd_gains
from systems.meshcat_recording import MarkerRecorder, start_recording
from systems.mpc_horizon import SupportGeometry
from systems.push import PelvisPush, Push

ROBOT = models.TOCABI  # the robot of this station
# Gravity compensation resolves the feet wrenches at the sole centre below each ankle.
SOLE_CENTRE_IN_FOOT = (0.5 * sum(ROBOT.sole_x_range), 0.0, -ROBOT.ankle_height)
# the support model of the gravity compensation (GravityCompensationCore keyword arguments)
GRAVITY_SUPPORT_BODIES = dict(
    base_body_name=ROBOT.pelvis_body,
    foot_body_names=ROBOT.foot_bodies,
    sole_centre_in_foot=(SOLE_CENTRE_IN_FOOT, SOLE_CENTRE_IN_FOOT),
)


def tocabi_support_geometry() -> SupportGeometry:
    """The MPC's support geometry with TOCABI's soles (the default of the scenarios)."""
    return support_geometry(ROBOT)


@dataclass
class TocabiStation:
    """What :func:`make_tocabi_station` returns."""

    diagram: Diagram
    plant: MultibodyPlant
    scene_graph: object
    model_instance: object
    scenario: Scenario
    fall_detector: FallDetector
    joint_names: tuple[str, ...] = models.ACTUATED_JOINT_NAMES

    def initial_joint_positions(self) -> dict[str, float]:
        """Joint angles [rad] of the scenario's initial pose (walking-ready + overrides)."""
        pose = self.scenario.initial_pose
        q = models.walking_ready_joint_positions(arms=pose.arms)
        q.update(pose.joint_overrides)
        return q

    def default_desired_state(self) -> np.ndarray:
        """desired_state (66) that holds the initial pose still."""
        q = self.initial_joint_positions()
        return np.concatenate([[q[n] for n in self.joint_names], np.zeros(len(self.joint_names))])

    def set_initial_state(self, root_context) -> float:
        """Stand the robot on the ground in ``root_context`` (the root context of any diagram
        holding the station); returns the pelvis height [m]."""
        plant_context = self.plant.GetMyMutableContextFromRoot(root_context)
        pose = self.scenario.initial_pose
        height = models.standing_initial_state(
            self.plant,
            plant_context,
            self.model_instance,
            joint_positions=self.initial_joint_positions(),
            feet_midpoint_xy=(0.0, 0.0),
        )
        if pose.yaw_deg != 0.0 or any(pose.feet_midpoint_xy):
            pelvis = self.plant.GetBodyByName(models.PELVIS_BODY, self.model_instance)
            X_WP = self.plant.GetFreeBodyPose(plant_context, pelvis)
            X_move = RigidTransform(
                RotationMatrix.MakeZRotation(np.radians(pose.yaw_deg)),
                [pose.feet_midpoint_xy[0], pose.feet_midpoint_xy[1], 0.0],
            )
            self.plant.SetFreeBodyPose(plant_context, pelvis, X_move @ X_WP)
        return height


def _add_ground(plant, ground) -> None:
    props = ProximityProperties()
    AddContactMaterial(
        dissipation=ground.hunt_crossley_dissipation,
        point_stiffness=ground.point_contact_stiffness,
        friction=CoulombFriction(ground.mu_static, ground.mu_dynamic),
        properties=props,
    )
    props.AddProperty("material", "relaxation_time", ground.relaxation_time)
    # A 40 m x 40 m x 1 m box with its top face at z = 0 (a HalfSpace works the same but
    # makes Drake warn on every build that half spaces do not support deformable contact).
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform([0.0, 0.0, -0.5]), Box(40.0, 40.0, 1.0), "ground", props
    )
    plant.RegisterVisualGeometry(  # a 6 m square slab under z = 0 (visual only)
        plant.world_body(),
        RigidTransform([0.0, 0.0, -0.005]),
        Box(6.0, 6.0, 0.01),
        "ground_visual",
        np.array([0.75, 0.8, 0.75, 1.0]),
    )


def add_tocabi_plant(builder, *, scenario: Scenario):
    """(plant, scene_graph, model instance): the finalized TOCABI MultibodyPlant of
    ``scenario.plant_config`` (Drake's MultibodyPlantConfig) on the ground of
    ``scenario.ground``, with the joint PD gains in its actuators; nothing else wired."""
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    plant.set_name("plant")
    model = models.add_tocabi(plant)
    _add_ground(plant, scenario.ground)
    set_pd_gains(plant, params=scenario.joint_pd, joint_names=models.ACTUATED_JOINT_NAMES)
    plant.Finalize()
    actuated = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
    if actuated != list(models.ACTUATED_JOINT_NAMES):
        raise RuntimeError("actuator order differs from models.ACTUATED_JOINT_NAMES")
    return plant, scene_graph, model


def make_tocabi_station(
    *,
    scenario: Scenario,
    meshcat=None,
    feedforward_input: bool = False,
    pushes: Sequence[Push] | None = None,
) -> TocabiStation:
    """Build the station for ``scenario`` (validated here); adds the visualisers of
    ``scenario.visualization`` (Drake's VisualizationConfig) when ``meshcat`` is given. The
    pelvis pushes are ``pushes`` if given, else ``scenario.pushes``; they must have
    absolute start times: a walking diagram resolves "fraction p of SSP k" pushes against its
    gait schedule (Push.resolved) and passes them here."""
    scenario.validate(joint_names=models.ACTUATED_JOINT_NAMES)
    pushes = list(scenario.pushes if pushes is None else pushes)
    builder = DiagramBuilder()
    plant, scene_graph, model = add_tocabi_plant(builder, scenario=scenario)
    gravity = builder.AddNamedSystem(
        "gravity_compensation",
        GravityCompensation(
            plant=plant, mode=scenario.joint_pd.gravity_compensation, **GRAVITY_SUPPORT_BODIES
        ),
    )
    builder.Connect(plant.get_state_output_port(), gravity.GetInputPort("state"))
    builder.ExportInput(gravity.GetInputPort("support_shares"), "support_shares")
    builder.ExportInput(gravity.GetInputPort("com_acceleration"), "com_acceleration")
    builder.ExportInput(gravity.GetInputPort("joint_accelerations"), "joint_accelerations")
    if feedforward_input:
        adder = builder.AddNamedSystem("actuation_sum", Adder(2, plant.num_actuators()))
        builder.Connect(gravity.GetOutputPort("actuation"), adder.get_input_port(0))
        builder.ExportInput(adder.get_input_port(1), "actuation_feedforward")
        builder.Connect(adder.get_output_port(), plant.get_actuation_input_port(model))
    else:
        builder.Connect(gravity.GetOutputPort("actuation"), plant.get_actuation_input_port(model))
    builder.ExportInput(plant.get_desired_state_input_port(model), "desired_state")

    push = builder.AddNamedSystem(
        "pelvis_push",
        PelvisPush(plant=plant, pushes=pushes, body_name=models.PELVIS_BODY, model_instance=model),
    )
    if pushes:  # unconnected when there is no push: no per-step evaluation
        builder.Connect(
            push.GetOutputPort("spatial_force"), plant.get_applied_spatial_force_input_port()
        )

    fall = builder.AddNamedSystem(
        "fall_detector",
        FallDetector(
            plant=plant, params=scenario.fall_detection, pelvis_body_name=models.PELVIS_BODY
        ),
    )
    builder.Connect(plant.get_state_output_port(), fall.GetInputPort("state"))

    builder.ExportOutput(plant.get_state_output_port(), "state")
    for name in ("com", "com_velocity", "pelvis_position", "tilt", "fallen"):
        builder.ExportOutput(fall.GetOutputPort(name), name)
    builder.ExportOutput(push.GetOutputPort("force"), "push_force")
    builder.ExportOutput(gravity.GetOutputPort("actuation"), "gravity_compensation")
    builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")

    if meshcat is not None:
        # LCM in memory (no network traffic; the Meshcat visualiser is what is recorded),
        # owned by the diagram so that it lives as long as the visualisers that publish to it
        lcm = DrakeLcm("memq://")
        builder.AddNamedSystem("visualization_lcm", SharedPointerSystem(lcm))
        ApplyVisualizationConfig(scenario.visualization, builder, meshcat=meshcat, lcm=lcm)
    diagram = builder.Build()
    diagram.set_name("tocabi_station")
    return TocabiStation(
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        model_instance=model,
        scenario=scenario,
        fall_detector=fall,
    )


# --- standing: the station holding its initial pose, logged and (optionally) recorded -------


@dataclass
class StandingSimulation:
    """A station holding its initial pose, plus loggers and markers (see
    :func:`build_standing_simulation`)."""

    diagram: Diagram
    station: TocabiStation
    loggers: dict  # name -> VectorLogSink: "com", "pelvis_position", "push_force", "tilt"
    meshcat: object = None

    def log(self, root_context, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(times [s], data (n, k)) of logger ``name``."""
        log = self.loggers[name].FindLog(root_context)
        return log.sample_times(), log.data().T


def build_standing_simulation(
    *, scenario: Scenario, meshcat=None, log_period: float = 0.005
) -> StandingSimulation:
    """Station + constant desired state (the initial pose) + loggers; with ``meshcat`` and
    ``scenario.recording.markers`` also the CoM ground projection and the push arrow."""
    builder = DiagramBuilder()
    station = make_tocabi_station(scenario=scenario, meshcat=meshcat)
    builder.AddNamedSystem("station", station.diagram)
    desired = builder.AddNamedSystem(
        "desired_state", ConstantVectorSource(station.default_desired_state())
    )
    builder.Connect(desired.get_output_port(), station.diagram.GetInputPort("desired_state"))
    loggers = {
        name: LogVectorOutput(station.diagram.GetOutputPort(name), builder, log_period)
        for name in ("com", "pelvis_position", "push_force", "tilt")
    }
    if meshcat is not None and scenario.recording.markers:
        markers = builder.AddNamedSystem(
            "markers",
            MarkerRecorder(meshcat=meshcat, publish_period=scenario.visualization.publish_period),
        )
        com_port = markers.add_point("com_ground", size=3, on_ground=True)
        builder.Connect(station.diagram.GetOutputPort("com"), com_port)
        arrow_in = builder.AddNamedSystem("push_arrow_mux", Multiplexer([3, 3]))
        builder.Connect(
            station.diagram.GetOutputPort("pelvis_position"), arrow_in.get_input_port(0)
        )
        builder.Connect(station.diagram.GetOutputPort("push_force"), arrow_in.get_input_port(1))
        builder.Connect(arrow_in.get_output_port(), markers.add_arrow("push"))
    diagram = builder.Build()
    diagram.set_name("standing")
    return StandingSimulation(diagram=diagram, station=station, loggers=loggers, meshcat=meshcat)


def simulate_standing(sim: StandingSimulation) -> tuple[SimulationOutcome, object]:
    """Run ``sim`` for the scenario's duration from the standing initial state, stopping on a
    fall. Returns (outcome, root context). Records to Meshcat when ``sim.meshcat`` is set."""
    scenario = sim.station.scenario
    simulator = Simulator(sim.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    root = simulator.get_mutable_context()
    sim.station.set_initial_state(root)
    if sim.meshcat is not None:
        start_recording(
            sim.meshcat,
            publish_period=scenario.visualization.publish_period,
            camera_in_world=scenario.recording.camera_position,
            camera_target=scenario.recording.camera_target,
        )
    simulator.Initialize()
    outcome = simulate_until_fall(
        simulator,
        fall_detector=sim.station.fall_detector,
        duration=scenario.duration,
    )
    return outcome, root
