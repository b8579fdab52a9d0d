"""Whole-body walking: the paper's Fig. 1 closed around the 33-DOF TOCABI station (wiring only).

    state estimator --CP--> CP-MPC (50 Hz) --P_0, dF_1, xi_T--> stepping controller (500 Hz)
    stepping --step_update--> pattern generator, swing feet, DSP scaler --dsp_time--> pattern
    pattern --gait_phase, horizon, foot_positions--> MPC, stepping, swing feet, ZMP controller
    MPC P_0 --> ZMP controller (foot admittance de_L, de_R) and desired-CoM integrator (c_des)
    swing-foot poses + de_L/de_R --> foot targets
    c_des, foot targets, upright pelvis --> whole-body IK --q_des, v_des-->
    station (joint PD + gravity compensation at the plant step, pelvis push, fall check)

Named subsystems: station, state_estimator, pattern_generator, cp_mpc, stepping, dsp_scaler,
swing_foot, zmp_controller, com_trajectory, whole_body_ik, velocity_feedforward; every
logged signal has a sink named ``log_<signal>`` (see ``LOGGED``). The gravity compensation
gets the ZMP controller's weight split (alpha, 1 - alpha) as its support shares, so that in
SSP the swing leg carries no weight in the feed-forward.

The blocks' rates and the quantities derived from the scenario are given to their
constructors here (none is written into the scenario): the control period is
``scenario.tick()`` (``control_period``, by default the plant step),
the LIPM height c_z is ``lipm_height`` or the robot's walking-ready CoM height, the swing feet
start at y = +-gait.foot_y, and the IK differentiates its solutions unless
``velocity_feedforward`` is "none".

The run starts standing: the plant's initial configuration is the IK solution of the
initial targets (CoM at the middle of the feet at the LIPM height, soles flat at
y = +-gait.foot_y), so the first IK output equals the initial state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Rgba
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    AffineSystem,
    MatrixGain,
    Multiplexer,
)

import models
from diagrams.balance_loop import (
    CONTROL_LOGGED,
    add_balance_loop,
    add_log_sinks,
    clear_logs,
    read_logs,
)
from diagrams.robot_blocks import (
    make_state_estimator,
    make_velocity_feedforward,
    make_whole_body_ik,
)
from diagrams.tocabi_station import TocabiStation, make_tocabi_station
from diagrams.walking_scenario import WalkingScenario
from systems.capture_point import cp_distance_outside
from systems.com_trajectory import ComTrajectory
from systems.desired_acceleration import DesiredAcceleration, span_ticks
from systems.fall_detector import SimulationOutcome, simulate_until_fall
from systems.gait_phase import GAIT_PHASE_SIZE, REFERENCE_LANDING
from systems.meshcat_recording import MarkerRecorder, start_recording
from systems.standing_pose import ik_for_standing
from systems.swing_foot import SwingFootTrajectory
from systems.whole_body_ik import WholeBodyIk, WholeBodyIkSystem
from systems.zmp_controller import ZmpController

# (subsystem name, output port) of every logged signal; the log key is the port name, except
# for the station's "state" (key "plant_state").
LOGGED = {
    **CONTROL_LOGGED,
    "state_estimator": (
        "com",
        "com_velocity",
        "capture_point",
        "zmp",
        "left_cop",
        "right_cop",
        "contact",
        "left_foot_wrench",
        "right_foot_wrench",
    ),
    "com_trajectory": ("com_desired", "cp_desired"),
    "swing_foot": ("left_foot_pose", "right_foot_pose"),
    "zmp_controller": ("left_foot_offset", "right_foot_offset", "desired_foot_loads"),
    "whole_body_ik": ("ik_status",),
    "station": ("push_force", "pelvis_position", "tilt", "state"),
}
# log keys that differ from the port name
RENAMED = {("station", "state"): "plant_state"}


def log_key(system_name: str, port: str) -> str:
    return RENAMED.get((system_name, port), port)


def lipm_height(scenario: WalkingScenario) -> float:
    """c_z [m] of every block: ``scenario.lipm_height``, or the walking-ready CoM height of
    the robot (forward kinematics)."""
    if scenario.lipm_height is not None:
        return float(scenario.lipm_height)
    return models.TOCABI.walking_ready_com_height()


@dataclass
class WalkingSimulation:
    """What :func:`build_walking_simulation` returns."""

    diagram: Diagram
    station: TocabiStation
    scenario: WalkingScenario  # as given (validated)
    com_height: float  # c_z [m], the LIPM height of every block
    initial_positions: np.ndarray  # plant q of the standing start (IK solution)
    meshcat: object = None
    systems: dict = field(default_factory=dict)  # name -> subsystem

    def clear_logs(self, root_context) -> None:
        """Empty the signal log. It lives in the Context outside its state, so a branch
        restored from a saved Context keeps appending to it unless cleared."""
        clear_logs(self.diagram, root_context)

    def log(self, root_context) -> dict[str, np.ndarray]:
        """Every logged signal: key -> (samples, size) array; 'time' -> (samples,)."""
        return read_logs(self.diagram, root_context, LOGGED, key=log_key)


def _add_markers(builder, meshcat, period, sub) -> None:
    markers = builder.AddNamedSystem(
        "markers", MarkerRecorder(meshcat=meshcat, publish_period=period)
    )
    est, mpc, gen, step = (
        sub[n] for n in ("state_estimator", "cp_mpc", "pattern_generator", "stepping")
    )
    station = sub["station"]
    c = builder.Connect
    c(
        est.GetOutputPort("com"),
        markers.add_point("com", size=3, on_ground=True, rgba=Rgba(0.9, 0.1, 0.1, 1)),
    )
    c(
        est.GetOutputPort("capture_point"),
        markers.add_point("measured_cp", rgba=Rgba(0.1, 0.3, 0.9, 1), radius=0.025),
    )
    c(
        mpc.GetOutputPort("desired_zmp"),
        markers.add_point("desired_zmp", rgba=Rgba(0.1, 0.8, 0.2, 1), radius=0.02),
    )
    c(
        est.GetOutputPort("zmp"),
        markers.add_point("measured_zmp", rgba=Rgba(0.9, 0.8, 0.1, 1), radius=0.02),
    )
    planned = builder.AddNamedSystem(
        "planned_step_select", MatrixGain(np.eye(GAIT_PHASE_SIZE)[REFERENCE_LANDING])
    )
    c(gen.GetOutputPort("gait_phase"), planned.get_input_port())
    c(
        planned.get_output_port(),
        markers.add_point("planned_step", rgba=Rgba(0.6, 0.6, 0.6, 1), radius=0.04),
    )
    adjusted = builder.AddNamedSystem("adjusted_step_select", MatrixGain(np.eye(3)[0:2]))
    c(step.GetOutputPort("step_update"), adjusted.get_input_port())
    c(
        adjusted.get_output_port(),
        markers.add_point("adjusted_step", rgba=Rgba(0.8, 0.2, 0.8, 1), radius=0.04),
    )
    arrow = builder.AddNamedSystem("push_arrow_mux", Multiplexer([3, 3]))
    c(station.GetOutputPort("pelvis_position"), arrow.get_input_port(0))
    c(station.GetOutputPort("push_force"), arrow.get_input_port(1))
    c(arrow.get_output_port(), markers.add_arrow("push"))


def build_walking_simulation(*, scenario: WalkingScenario, meshcat=None) -> WalkingSimulation:
    """The closed loop of Fig. 1 for ``scenario`` (validated here), with loggers and, when
    ``meshcat`` is given and ``recording.markers`` is on, the markers."""
    scenario.validate(joint_names=models.ACTUATED_JOINT_NAMES)
    s = scenario
    zc = lipm_height(s)
    dt = s.tick()  # the control period of the blocks that run every tick [s]
    b = DiagramBuilder()
    station = make_tocabi_station(scenario=s.station_scenario(), meshcat=meshcat)
    st = b.AddNamedSystem("station", station.diagram)
    sub = {"station": st}

    def add(name, system):
        sub[name] = b.AddNamedSystem(name, system)
        return sub[name]

    est = add(
        "state_estimator",
        make_state_estimator(
            models.TOCABI, plant=station.plant, com_height=zc, params=s.state_estimator
        ),
    )
    loop = add_balance_loop(b, scenario=s, com_height=zc)
    sub.update(loop.systems())
    gen, mpc, step = loop.pattern_generator, loop.balance, loop.stepping
    swing = add(
        "swing_foot",
        SwingFootTrajectory(
            params=s.swing_foot,
            control_period=dt,
            initial_left_xy=(0.0, s.gait.foot_y),
            initial_right_xy=(0.0, -s.gait.foot_y),
        ),
    )
    zmp = add("zmp_controller", ZmpController(params=s.zmp_controller, control_period=dt))
    com = add(
        "com_trajectory",
        ComTrajectory(params=s.com_trajectory, com_height=zc, control_period=dt),
    )
    ik_core = make_whole_body_ik(models.TOCABI, params=s.whole_body_ik)
    q0 = standing_positions(s, ik_core, com_height=zc)  # also the IK's first warm start
    ik = add(
        "whole_body_ik",
        WholeBodyIkSystem(
            ik=ik_core,
            update_period=dt,
            initial_positions=q0,
            velocity_from_finite_difference=s.velocity_feedforward != "none",
        ),
    )
    c = b.Connect
    c(st.GetOutputPort("state"), est.GetInputPort("state"))
    c(st.GetOutputPort("contact_results"), est.GetInputPort("contact_results"))
    for dst in (*loop.capture_point_inputs(), com.GetInputPort("capture_point")):
        c(est.GetOutputPort("capture_point"), dst)
    for port, dst in loop.com_inputs().items():  # the ZMP-MPC of method 4: the CoM x, y
        xy = b.AddNamedSystem(f"{port}_xy", MatrixGain(np.eye(2, 3)))
        c(est.GetOutputPort(port), xy.get_input_port())
        c(xy.get_output_port(), dst)
    c(est.GetOutputPort("com"), com.GetInputPort("com"))
    c(est.GetOutputPort("foot_positions"), gen.GetInputPort("measured_foot_positions"))
    c(est.GetOutputPort("normal_forces"), gen.GetInputPort("foot_normal_forces"))
    c(est.GetOutputPort("left_foot_wrench"), zmp.GetInputPort("left_foot_wrench"))
    c(est.GetOutputPort("right_foot_wrench"), zmp.GetInputPort("right_foot_wrench"))
    for dst in (swing, zmp):
        c(gen.GetOutputPort("gait_phase"), dst.GetInputPort("gait_phase"))
    c(gen.GetOutputPort("foot_positions"), swing.GetInputPort("foot_positions"))
    c(est.GetOutputPort("foot_yaws"), swing.GetInputPort("foot_yaws"))
    c(swing.GetOutputPort("foot_yaw_targets"), zmp.GetInputPort("foot_yaws"))
    feet_source = est if s.zmp_controller.foot_points == "measured" else gen
    c(feet_source.GetOutputPort("foot_positions"), zmp.GetInputPort("foot_positions"))
    for dst in (zmp, com):
        c(mpc.GetOutputPort("desired_zmp"), dst.GetInputPort("desired_zmp"))
    c(step.GetOutputPort("step_update"), swing.GetInputPort("step_update"))
    # foot target [x, y, z + dz, roll, pitch, yaw] = M [pose (x, y, z, yaw); offset (dz, r, p)]
    m = np.zeros((6, 7))
    m[0, 0] = m[1, 1] = m[2, 2] = m[2, 4] = m[3, 5] = m[4, 6] = m[5, 3] = 1.0
    c(swing.GetOutputPort("pelvis_orientation"), ik.GetInputPort("pelvis_orientation_target"))
    for side in ("left", "right"):
        mux = b.AddNamedSystem(f"{side}_foot_target_mux", Multiplexer([4, 3]))
        gain = b.AddNamedSystem(f"{side}_foot_target", MatrixGain(m))
        c(swing.GetOutputPort(f"{side}_foot_pose"), mux.get_input_port(0))
        c(zmp.GetOutputPort(f"{side}_foot_offset"), mux.get_input_port(1))
        c(mux.get_output_port(), gain.get_input_port())
        c(gain.get_output_port(), ik.GetInputPort(f"{side}_foot_target"))
    c(com.GetOutputPort("com_desired"), ik.GetInputPort("com_target"))
    vff = add(
        "velocity_feedforward",
        make_velocity_feedforward(models.TOCABI, mode=s.velocity_feedforward),
    )
    c(ik.GetOutputPort("desired_state"), vff.GetInputPort("desired_state"))
    c(gen.GetOutputPort("gait_phase"), vff.GetInputPort("gait_phase"))
    c(vff.GetOutputPort("desired_state"), st.GetInputPort("desired_state"))
    d = np.zeros((2, 7))
    d[0, 0], d[1, 0] = 1.0, -1.0  # shares (alpha, 1 - alpha) from desired_foot_loads[0]
    shares = b.AddNamedSystem("support_shares", AffineSystem(D=d, y0=np.array([0.0, 1.0])))
    c(zmp.GetOutputPort("desired_foot_loads"), shares.get_input_port())
    c(shares.get_output_port(), st.GetInputPort("support_shares"))
    if s.joint_pd.inertial_feedforward:
        c(com.GetOutputPort("com_acceleration_desired"), st.GetInputPort("com_acceleration"))
    if s.joint_pd.joint_acceleration_feedforward:
        names = list(models.ACTUATED_JOINT_NAMES)
        spec = models.TOCABI
        qdd = add(
            "desired_acceleration",
            DesiredAcceleration(
                n=len(names),
                left_leg=[names.index(j) for j in spec.left_leg_joints],
                right_leg=[names.index(j) for j in spec.right_leg_joints],
                period=dt,
                span=span_ticks(s.joint_pd.joint_acceleration_span, dt),
            ),
        )
        c(ik.GetOutputPort("desired_state"), qdd.GetInputPort("desired_state"))
        c(gen.GetOutputPort("gait_phase"), qdd.GetInputPort("gait_phase"))
        c(qdd.GetOutputPort("acceleration"), st.GetInputPort("joint_accelerations"))

    add_log_sinks(b, sub, LOGGED, s.log_period, key=log_key)
    if meshcat is not None and s.recording.markers:
        _add_markers(b, meshcat, s.visualization.publish_period, sub)
    diagram = b.Build()
    diagram.set_name("walking")
    return WalkingSimulation(
        diagram=diagram,
        station=station,
        scenario=s,
        com_height=zc,
        initial_positions=q0,
        meshcat=meshcat,
        systems=sub,
    )


def standing_positions(s: WalkingScenario, ik: WholeBodyIk, *, com_height: float) -> np.ndarray:
    """Plant q of the standing start: IK of CoM over the feet midpoint at ``com_height``."""
    _, q_full, _ = ik_for_standing(com_height=com_height, foot_y=s.gait.foot_y, ik=ik)
    return q_full


def simulate_walking(sim: WalkingSimulation, *, simulator: Simulator | None = None):
    """Run from the standing start to ``scenario.end_time()``, stopping on a fall.

    Returns (outcome, log dict, simulator)."""
    simulator = start_walking(sim, simulator=simulator)
    outcome: SimulationOutcome = simulate_until_fall(
        simulator, fall_detector=sim.station.fall_detector, duration=sim.scenario.end_time()
    )
    log = sim.log(simulator.get_context())
    return final_cp_check(sim.scenario, outcome, log), log, simulator


def start_walking(sim: WalkingSimulation, *, simulator: Simulator | None = None) -> Simulator:
    """The simulator at the standing start (initialized, recording started if any): what
    :func:`simulate_walking` advances, for callers that advance it themselves (in pieces,
    with `simulate_until_fall`)."""
    if simulator is None:
        simulator = Simulator(sim.diagram)
        ApplySimulatorConfig(sim.scenario.simulator_config, simulator)
    root = simulator.get_mutable_context()
    plant = sim.station.plant
    plant_ctx = plant.GetMyMutableContextFromRoot(root)
    plant.SetPositions(plant_ctx, sim.initial_positions)
    plant.SetVelocities(plant_ctx, np.zeros(plant.num_velocities()))
    if sim.meshcat is not None:
        start_recording(
            sim.meshcat,
            publish_period=sim.scenario.visualization.publish_period,
            camera_in_world=sim.scenario.recording.camera_position,
            camera_target=sim.scenario.recording.camera_target,
        )
    simulator.Initialize()
    return simulator


def final_cp_check(
    scenario: WalkingScenario, outcome: SimulationOutcome, log: dict
) -> SimulationOutcome:
    """A run that did not fall still counts as fallen if its last logged CP is more than
    ``scenario.final_cp_tolerance`` outside the support region (still up, but about to fall).
    Shared by :func:`simulate_walking` and the whole-body sweep backend."""
    if not outcome.survived:
        return outcome
    outside = cp_distance_outside(log["capture_point"][-1], log["support_polygon"][-1])
    if outside <= scenario.final_cp_tolerance:
        return outcome
    return SimulationOutcome(
        fell=True,
        reason=f"CP {outside:.3f} m outside the support region at the end",
        end_time=outcome.end_time,
    )
