"""Write docs/signals.md: every port of the walking diagrams and every logged signal.

    .venv/bin/python scripts/make_signals_md.py           # (re)write docs/signals.md
    .venv/bin/python scripts/make_signals_md.py --check   # exit 1 if docs/signals.md is stale

Names and sizes come from Drake: the script builds the whole-body walking diagram, the LIPM
diagram and the two other balance blocks, and reads every subsystem's ports. Meaning and
units come from ``MEANING`` below, keyed by port name (or ``system.port`` where a name means
different things on different blocks). A port without an entry stops the script, so a new
port cannot go undocumented.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from pydrake.systems.framework import PortDataType  # noqa: E402

from scripts.generated_doc import write_or_check  # noqa: E402

OUTPUT = ROOT / "docs" / "signals.md"

Q_DES = "q_des (33) [rad] then v_des (33) [rad/s] of the actuated joints, model joint order"
FOOT_TARGET = "sole point x, y, z [m], roll, pitch, yaw [rad], world"
WRENCH = "torque x, y, z [N m] then force x, y, z [N] about the ankle point, world axes"
FEET_XY = "left x, y, right x, y [m], world"
GAIT_PHASE = (
    "`systems/gait_phase.py`: [0] SSP flag (1 in an SSP, 0 in a DSP); [1] SSP index k "
    "(from 1; in a DSP the SSP just ended, 0 before the first); [2] time in the phase [s]; "
    "then of the SSP in force or upcoming: [3] T_ssp [s], [4:6] support foot F0 x, y [m], "
    "[6:8] F_ref,1 x, y (the planned landing, zero of dF) [m]; [8] support side of SSP k "
    "(+1 left, -1 right, 0 before SSP 1); [9] yaw of F0, [10] yaw of F_ref,1 [rad]"
)
MEANING = {
    # the TOCABI station (diagrams/tocabi_station.py)
    "station.desired_state": Q_DES + " (the joint PD's set point)",
    "station.support_shares": "left, right share of the weight for the gravity compensation [-]",
    "station.com_acceleration": "desired CoM acceleration a for the inertial feed-forward "
    "[m/s^2], world",
    "station.joint_accelerations": "desired joint accelerations of the 33 actuated joints for "
    "the inertial feed-forward [rad/s^2], actuator order (wired unless "
    "joint_pd.joint_acceleration_feedforward is false)",
    "station.state": "plant state: q (pelvis quaternion w, x, y, z, pelvis x, y, z [m], 33 "
    "joints [rad]) then v (pelvis angular, linear velocity [rad/s, m/s], 33 joints [rad/s])",
    "station.com": "CoM [m], world",
    "station.com_velocity": "CoM velocity [m/s], world",
    "station.pelvis_position": "pelvis origin [m], world",
    "station.tilt": "larger of pelvis and upper-body tilt from vertical [rad]",
    "station.fallen": "1 once a fall condition holds, else 0",
    "station.push_force": "push force on the pelvis [N], world",
    "station.gravity_compensation": "gravity (and inertial) feed-forward torque [N m], "
    "actuator order",
    "station.contact_results": "abstract: Drake ContactResults",
    "station.body_poses": "abstract: body poses (RigidTransform per body)",
    "station.query_object": "abstract: SceneGraph QueryObject",
    # state estimator (systems/state_estimator.py)
    "state_estimator.state": "plant state [q; v] (as station.state)",
    "state_estimator.contact_results": "abstract: Drake ContactResults",
    "state_estimator.com": "measured CoM [m], world",
    "state_estimator.com_velocity": "measured CoM velocity [m/s], world",
    "capture_point": "CP xi = c + c_dot / w, x, y [m], world (measured)",
    "left_foot_wrench": WRENCH,
    "right_foot_wrench": WRENCH,
    "left_cop": "left foot CoP x, y [m] (ankle projection under min_cop_normal_force)",
    "right_cop": "right foot CoP x, y [m] (ankle projection under min_cop_normal_force)",
    "state_estimator.zmp": "measured ZMP x, y from the contact forces [m] (CoM projection "
    "when airborne)",
    "contact": "left, right: 1 if the normal force exceeds the threshold, else 0",
    "normal_forces": "left, right contact normal force f_z [N]",
    "state_estimator.foot_positions": "measured sole points, " + FEET_XY,
    "state_estimator.foot_yaws": "measured foot yaw, left, right [rad]",
    # pattern generator (systems/pattern_generator.py)
    "step_update": "F_des x, y [m], T_ssp_des [s] (frozen in the last t_freeze of the SSP)",
    "dsp_time": "T_dsp^opt of the DSP after the current SSP [s]",
    "measured_foot_positions": "measured sole points, " + FEET_XY + " (measured landings)",
    "foot_normal_forces": "left, right normal force [N] (early touchdown)",
    "pattern_generator.gait_phase": GAIT_PHASE,
    "gait_phase": "gait phase (9), as `pattern_generator.gait_phase`",
    "cp_reference": "xi_ref x, y [m]",
    "zmp_reference": "p_ref x, y [m]",
    "com_reference": "c_ref x, y [m]",
    "com_velocity_reference": "c_dot_ref x, y [m/s]",
    "support_polygon": "support box x_min, x_max, y_min, y_max [m] (no margins)",
    "pattern_generator.foot_positions": "planned feet, " + FEET_XY + " (a swinging foot "
    "reports its landing)",
    "plan_cp_offset": "b_nom of [24]: the plan's xi_ref(T) - F_ref,1 of the SSP in force or "
    "upcoming, x, y [m]",
    "horizon": "abstract: MpcHorizon (xi_ref, p_ref, ZMP and dF bounds, S_f over N samples)",
    # balance blocks (systems/cp_mpc.py, systems/cp_feedback.py, systems/zmp_mpc.py)
    "desired_zmp": "P_0, the ZMP to realise now, x, y [m]",
    "footstep_displacement": "dF_1, displacement of the next footstep, x, y [m]",
    "cp_end_of_ssp": "xi_T, predicted CP at the end of the SSP, x, y [m]",
    "mpc_status": "0 solved, 1 fallback used",
    "solver_stats": "latest solve: OSQP wall time x, y axis [s], thread CPU time x, y [s] "
    "(zeros for the CP feedback)",
    "plan": "abstract: CpMpcPlan (the last solve)",
    "cp_mpc.com": "measured CoM x, y [m] (ZMP-MPC)",
    "cp_mpc.com_velocity": "measured CoM velocity x, y [m/s] (ZMP-MPC)",
    # stepping controller and DSP scaler (systems/step_adjustment.py, systems/dsp_scaler.py)
    "optimal_step": "F_opt x, y [m], T_ssp_opt [s], CP offset b_x, b_y [m] (not frozen)",
    "stepping_status": "bit sum: 1 fallback used, 2 frozen, 4 b bounds dropped; 0 solved",
    "dsp_scale": "s = 1 - T_dsp^opt / T_dsp [-]",
    # swing foot, ZMP controller, desired CoM
    "swing_foot.foot_positions": "footholds the feet on the ground follow, " + FEET_XY,
    "swing_foot.pelvis_orientation": "pelvis target: roll 0, pitch 0, the mean yaw of the two"
    " foot targets [rad]",
    "swing_foot.foot_yaw_targets": "yaw targets of the left, right foot [rad]",
    "zmp_controller.foot_yaws": "yaw targets of the left, right foot [rad] (the admittance's"
    " tilts turned into each foot's roll and pitch)",
    "swing_foot.foot_yaws": "measured foot yaw, left, right [rad] (the stance foot's yaw"
    " target at the start of an SSP, with follow_measured_yaw)",
    "left_foot_pose": "x, y, z [m], yaw [rad] of the left sole point, world",
    "right_foot_pose": "x, y, z [m], yaw [rad] of the right sole point, world",
    "left_foot_velocity": "x_dot, y_dot, z_dot [m/s]",
    "right_foot_velocity": "x_dot, y_dot, z_dot [m/s]",
    "left_foot_acceleration": "x_ddot, y_ddot, z_ddot [m/s^2]",
    "right_foot_acceleration": "x_ddot, y_ddot, z_ddot [m/s^2]",
    "zmp_controller.foot_positions": "planned sole points, " + FEET_XY,
    "left_foot_offset": "de_L: dz [m], roll, pitch [rad] added to the left foot target",
    "right_foot_offset": "de_R: dz [m], roll, pitch [rad] added to the right foot target",
    "desired_foot_loads": "alpha [-], f_Lz [N], tau_Lx, tau_Ly [N m], f_Rz [N], tau_Rx, "
    "tau_Ry [N m]",
    "com_trajectory.com": "measured CoM [m], world",
    "com_desired": "c_des x, y and the LIPM height z [m]",
    "com_velocity_desired": "c_dot_des [m/s] (z = 0)",
    "cp_desired": "xi of the desired-CoM integrator, x, y [m]",
    "com_acceleration_desired": "c_ddot_des [m/s^2] (z = 0)",
    # whole-body IK, feed-forward
    "com_target": "c_des x, y, z [m], world",
    "left_foot_target": FOOT_TARGET,
    "right_foot_target": FOOT_TARGET,
    "pelvis_orientation_target": "roll, pitch, yaw [rad] (upright: 0, 0, yaw)",
    "whole_body_ik.desired_state": Q_DES,
    "ik_status": "Newton iterations of the solve, max position error [m], max orientation "
    "error [rad]",
    "velocity_feedforward.desired_state": Q_DES + " (in: from the IK; out: v_des of the "
    "dropped joints set to 0)",
    "desired_acceleration.desired_state": Q_DES + " (from the IK; q_des is used)",
    "acceleration": "desired joint accelerations of the swing leg [rad/s^2], actuator order "
    "(the second difference of q_des over 4 ticks; 0 on the other joints and in the DSP)",
    # LIPM diagram (systems/lipm_plant.py, systems/push.py)
    "zmp_command": "commanded ZMP x, y [m]",
    "external_force": "push force [N], world (z ignored)",
    "lipm.com": "CoM x, y [m]",
    "lipm.com_velocity": "CoM velocity x, y [m/s]",
    "lipm.zmp": "realised ZMP x, y [m] (the command clipped to the support box)",
    "force": "push force [N], world",
}
# Drake primitives that only wire (their ports are u0.. / y0): what each does.
WIRING = {
    "left_foot_target_mux": "stacks left_foot_pose (4) and left_foot_offset (3)",
    "right_foot_target_mux": "stacks right_foot_pose (4) and right_foot_offset (3)",
    "left_foot_target": "maps pose + offset to the IK's foot target (6)",
    "right_foot_target": "maps pose + offset to the IK's foot target (6)",
    "support_shares": "desired_foot_loads[0] = alpha to the shares (alpha, 1 - alpha)",
    "com_xy": "CoM x, y for the ZMP-MPC",
    "com_velocity_xy": "CoM velocity x, y for the ZMP-MPC",
}


def meaning(system: str, port: str) -> str:
    for key in (f"{system}.{port}", port):
        if key in MEANING:
            return MEANING[key]
    raise KeyError(f"scripts/make_signals_md.py: no meaning for port {system}.{port}")


def size_of(port) -> str:
    return str(port.size()) if port.get_data_type() == PortDataType.kVectorValued else "abstract"


def port_rows(system, name: str) -> list[str]:
    rows = []
    for kind, count, get in (
        ("in", system.num_input_ports(), system.get_input_port),
        ("out", system.num_output_ports(), system.get_output_port),
    ):
        for i in range(count):
            p = get(i)
            rows.append(
                f"| `{name}` | {kind} | `{p.get_name()}` | {size_of(p)} | "
                f"{meaning(name, p.get_name())} |"
            )
    return rows


def block_table(systems) -> list[str]:
    out = ["| block | dir | port | size | meaning, units |", "|---|---|---|---|---|"]
    for name, system in systems:
        out += port_rows(system, name)
    return out


def whole_body():
    from diagrams.walking import build_walking_simulation
    from diagrams.walking_scenario import WalkingScenario

    return build_walking_simulation(scenario=WalkingScenario())


def other_balance_blocks(sim):
    """The CP feedback [15] and the ZMP-MPC [21] blocks, built as the walking diagram builds
    them for methods 3 and 4."""
    from diagrams.balance_loop import make_balance_block
    from diagrams.methods import apply_method

    return [
        (
            "cp_mpc",
            label,
            make_balance_block(apply_method(sim.scenario, method), com_height=sim.com_height),
        )
        for label, method in (
            ("CP feedback", "cp_feedback_khadiv"),
            ("ZMP-MPC", "zmp_mpc_stepping"),
        )
    ]


def logged_table(logged: dict, systems: dict, key_of) -> list[str]:
    out = ["| log key | from | size | meaning, units |", "|---|---|---|---|"]
    for sysname, ports in logged.items():
        for port in ports:
            size = systems[sysname].GetOutputPort(port).size()
            out.append(
                f"| `{key_of(sysname, port)}` | `{sysname}.{port}` | {size} | "
                f"{meaning(sysname, port)} |"
            )
    return out


def render() -> str:
    from diagrams.lipm_walking import LIPM_LOGGED, LipmScenario, make_lipm_walking_diagram
    from diagrams.walking import LOGGED, log_key

    sim = whole_body()
    diagram = sim.diagram
    named = [
        (s.get_name(), s)
        for s in diagram.GetSystems()
        if not s.get_name().startswith("log_") and s.get_name() not in WIRING
    ]
    wiring = [s for s in diagram.GetSystems() if s.get_name() in WIRING]
    lipm = make_lipm_walking_diagram(scenario=LipmScenario())
    lipm_blocks = [(n, lipm.GetSubsystemByName(n)) for n in ("lipm", "push")]
    out = [
        "# Signals",
        "",
        "<!-- generated by scripts/make_signals_md.py from the built diagrams: do not edit -->",
        "",
        "Every port of the blocks as the diagrams build them (names and sizes read from "
        "Drake), and every signal the runs log. World frame: x forward, y left, z up. The "
        "`.npz` of a run (`diagrams/walking_report.py`) holds each logged signal under its log "
        "key, as a (samples, size) array, and `time`.",
        "",
        "## Whole-body walking (`diagrams/walking.py`)",
        "",
        "The station is a Diagram (`diagrams/tocabi_station.py`); its exported ports are "
        "listed (inside it: the plant, the gravity compensation of `systems/joint_pd.py`, the "
        "pelvis push of `systems/push.py` and the fall detector of `systems/fall_detector.py`).",
        "",
        *block_table(named),
        "",
        "The balance block is named `cp_mpc` whichever method builds it; the other two:",
        "",
        "| block | dir | port | size | meaning, units |",
        "|---|---|---|---|---|",
    ]
    for name, label, system in other_balance_blocks(sim):
        out += [
            r.replace(f"| `{name}` |", f"| `{name}` ({label}) |", 1)
            for r in port_rows(system, name)
        ]
    out += ["", "Wiring (Drake primitives):", "", "| system | type | in | out | does |"]
    out.append("|---|---|---|---|---|")
    for s in wiring:
        ins = ", ".join(size_of(s.get_input_port(i)) for i in range(s.num_input_ports()))
        outs = ", ".join(size_of(s.get_output_port(i)) for i in range(s.num_output_ports()))
        out.append(
            f"| `{s.get_name()}` | {type(s).__name__} | {ins} | {outs} | {WIRING[s.get_name()]} |"
        )
    out += [
        "",
        "## LIPM walking (`diagrams/lipm_walking.py`)",
        "",
        "`pattern_generator`, `cp_mpc`, `stepping` and `dsp_scaler` as above (the pattern "
        "generator's measured inputs unconnected); the plant and the push:",
        "",
        *block_table(lipm_blocks),
        "",
        "## Logged signals",
        "",
        f"Whole body (`diagrams.walking.LOGGED`, every `log_period` = "
        f"{sim.scenario.log_period:g} s):",
        "",
        *logged_table(LOGGED, sim.systems, log_key),
        "",
        "LIPM (`diagrams.lipm_walking.LIPM_LOGGED`):",
        "",
        *logged_table(
            LIPM_LOGGED,
            {n: lipm.GetSubsystemByName(n) for n in LIPM_LOGGED},
            lambda sysname, port: port,
        ),
    ]
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="exit 1 if docs/signals.md is stale")
    args = p.parse_args(argv)
    return write_or_check(
        OUTPUT, render(), check=args.check, root=ROOT, command="scripts/make_signals_md.py"
    )


if __name__ == "__main__":
    sys.exit(main())
