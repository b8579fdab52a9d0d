"""Whole-body walking (diagrams/walking.py): TOCABI walks in place and survives the paper's push.

Physical tests (slow). The walk in place runs in a short form unless CPSTEP_FULL=1 (a shorter
initial DSP and 4 steps instead of 14); the pushed runs are always the example scenarios of
the paper's Fig. 3(a) and 4(a) (see push_scenario). Each run is simulated once per module and
shared by the tests that read it.
"""

import copy

import numpy as np
import pytest

import models
from diagrams.methods import NoStepping, apply_method
from diagrams.walking import build_walking_simulation, simulate_walking
from diagrams.walking_report import _phase_intervals, measured_feet, summarise
from diagrams.walking_scenario import WalkingScenario, load_walking_scenario
from systems.cp_feedback import CpFeedbackController, CpFeedbackParams
from systems.zmp_mpc import ZmpMpcController


def base_scenario(full: bool, *, steps: int) -> WalkingScenario:
    s = WalkingScenario(name="test_walking")
    s.recording.enabled = False
    s.gait.n_steps = 14 if full else steps
    if not full:  # a shorter standing start: the gait clock only moves
        s.gait.t_init = 1.2
        s.gait.t_init_shift = 0.9
    s.stand_after_walk = 0.5
    return s


def push_scenario(*, late: bool = False, stepping: bool = True) -> WalkingScenario:
    """The example scenario of the paper's Fig. 3(a) (or Fig. 4(a) when ``late``), unrecorded.

    Always the full 14-step walk: 225 N is close to the largest push the whole-body loop
    survives, and near that limit the outcome depends on the whole walk (a shorter walk is a
    different experiment, not a shorter form of this one)."""
    name = "dsp_scaler_push" if late else "push_recovery"
    s = load_walking_scenario(f"examples/scenarios/{name}.yaml")
    s.recording.enabled = False
    if not stepping:  # the floor of the comparison: fixed footsteps, MPC ZMP only
        s.method = NoStepping()
    return s


def run(scenario: WalkingScenario):
    sim = build_walking_simulation(scenario=scenario)
    outcome, log, _ = simulate_walking(sim)
    return outcome, log, summarise(log, measured_feet(log))


@pytest.fixture(scope="module")
def walk(full_run):
    return run(base_scenario(full_run, steps=4))


UNPUSHED_MAX_SCALE = 0.05  # [-] largest DSP scale s of eq. (8) without a push (5 % of T_dsp)


@pytest.fixture(scope="module")
def early_push():
    return run(push_scenario())


@pytest.fixture(scope="module")
def late_push():
    return run(push_scenario(late=True))


@pytest.mark.slow
def test_walks_in_place_and_lands_on_the_plan(walk, full_run):
    outcome, log, summary = walk
    assert outcome.survived, str(outcome)
    n = 14 if full_run else 4
    assert len(summary["landings"]) == n
    for r in summary["landings"]:
        # 1 cm of F_des (measured <= 3.6 mm with the inertial feed-forward; without it the
        # stance hip gave ~12 mm under the LIPM's sideways acceleration: systems/joint_pd.py)
        assert r["position_error"] < 0.01, r
        assert r["orientation_error"] < 0.02, r  # flat and straight to 0.02 rad
        assert abs(r["height"]) < 0.005, r  # on the ground
    lo, hi = summary["pelvis_height_range"]
    assert 0.85 < lo and hi < 0.97, summary["pelvis_height_range"]
    assert summary["max_tilt"] < 0.1
    # the measured CP follows the reference (bounded CP error) and the feet did step
    err = np.abs(log["capture_point"] - log["cp_reference"]).max(axis=0)
    assert np.all(err < 0.05), err
    lift = np.maximum(log["left_foot_pose"][:, 2], log["right_foot_pose"][:, 2]).max()
    assert lift > 0.04
    # no early touchdown in an undisturbed walk: every SSP runs its 0.6 s (log period 5 ms)
    for k, t_start, t_end, _ in _phase_intervals(log):
        if k >= 1:
            assert abs((t_end - t_start) - 0.6) < 0.0101, (k, t_end - t_start)


@pytest.mark.slow
def test_fig3a_push_is_survived_by_stepping_back(early_push):
    outcome, log, summary = early_push
    assert outcome.survived, str(outcome)
    t0, _ = summary["push"]
    after = [r for r in summary["landings"] if r["time"] > t0]
    # the swing foot of the pushed SSP lands behind the plan: a step back
    assert after[0]["measured"][0] < -0.05, after[0]
    assert np.min(log["footstep_displacement"][:, 0]) < -0.05  # dF_x,1 moved the step back
    # the pushed SSP was re-timed (eq. (7)'s step time, shorter than the nominal 0.6 s) and its
    # foot landed on the step the controller froze (the swing leg's inertial feed-forward and
    # the re-based landings: within 11.5 mm measured)
    t = log["time"]
    for k, t_start, t_end, _ in _phase_intervals(log):
        if t_start <= t0 < t_end:
            in_ssp = (t >= t_start) & (t < t_end)
            t_ssp = log["gait_phase"][in_ssp][-1, 3]  # the T_ssp in force as it ended
            assert t_ssp < 0.6 - 0.03, (k, t_ssp)
            assert after[0]["position_error"] < 0.02, after[0]  # against the frozen F_des
            break
    else:
        raise AssertionError("no completed SSP contains the push")


@pytest.mark.slow
def test_fig3a_push_falls_with_stepping_off():
    outcome, _, _ = run(push_scenario(stepping=False))
    assert outcome.fell, str(outcome)


def _dsp_after_the_pushed_ssp(summary, log):
    """(largest s, duration) of the DSP that follows the SSP in which the push began."""
    t0, _ = summary["push"]
    t, s = log["time"], log["dsp_scale"][:, 0]
    for _, t_start, t_end, t_next in _phase_intervals(log):
        if t_start <= t0 < t_end:
            window = (t >= t_end - 0.15) & (t < t_next)  # the freeze window and the DSP
            return s[window].max(), t_next - t_end
    raise AssertionError("no completed SSP contains the push")


@pytest.mark.slow
def test_dsp_is_shortened_after_a_late_push_and_not_without_one(late_push, walk):
    _, log, summary = late_push
    t0, _ = summary["push"]
    s = log["dsp_scale"][:, 0]
    # No shortening before the push beyond the free window's residual: unpushed, F_opt differs
    # from F_fix by the MPC's few-mm demand (measured max s 0.029-0.033 over 0.5-2 ms ticks,
    # a DSP cut of 9-10 ms); 0.05 is a cut of 5 % of T_dsp. The late push gives s ~ 0.8.
    assert s[log["time"] < t0].max() < UNPUSHED_MAX_SCALE
    s_late, dsp_late = _dsp_after_the_pushed_ssp(summary, log)
    assert s_late > 0.05  # the step froze before it could move enough: s > 0 ...
    assert dsp_late < 0.3 - 0.015  # ... and that DSP is shorter than the nominal 0.3 s
    # (The same push early in the SSP is no contrast: the foot reaches its far F_des and its
    # heel strike inside the frozen window moves the measured CP, so F_opt leaves F_fix by
    # about 9 cm and s saturates there too: docs/decisions.md, "DSP scaler".)
    assert walk[2]["max_dsp_scale"] < UNPUSHED_MAX_SCALE  # nor in a walk without push


def test_example_scenarios_load_and_resolve_the_paper_push():
    s = load_walking_scenario("examples/scenarios/push_recovery.yaml")
    (push,) = s.resolved_pushes()
    assert push.start_time == pytest.approx(5.9)  # the paper's 5.9 s
    np.testing.assert_allclose(push.magnitude * push.direction()[:2], [-225.0, 0.0], atol=1e-9)
    late = load_walking_scenario("examples/scenarios/dsp_scaler_push.yaml")
    assert late.resolved_pushes()[0].start_time == pytest.approx(5.72 + 0.7 * 0.6)
    # method 3 at K = 2: the walk in place with only the method and the CP-feedback gains
    # changed, and apply_method (walk_in_place.py --method) keeps those gains
    k2 = load_walking_scenario("examples/scenarios/walk_in_place_cp_feedback_k2.yaml")
    walk = load_walking_scenario("examples/scenarios/walk_in_place.yaml")
    k2 = apply_method(k2, "cp_feedback_khadiv")
    assert k2.method.name == "cp_feedback_khadiv"
    assert (k2.cp_feedback.gain_x, k2.cp_feedback.gain_y) == (2.0, 2.0)
    default = CpFeedbackParams().gain_x  # the published 1.4, kept by the tuning rule
    assert apply_method(walk, "cp_feedback_khadiv").cp_feedback.gain_x == default
    k2.cp_feedback, k2.name = walk.cp_feedback, walk.name
    assert k2 == apply_method(walk, "cp_feedback_khadiv")


@pytest.mark.parametrize(
    "text, field",
    [
        ("gait:\n  n_stepz: 3\n", "gait.n_stepz"),
        ("stepping:\n  ssp_time_min: -1.0\n", "stepping.ssp_time_min"),
        ("velocity_feedforward: sometimes\n", "velocity_feedforward"),
        ("com_trajectory:\n  cp_pull_gain: .nan\n", "com_trajectory.cp_pull_gain"),
    ],
)
def test_bad_walking_scenarios_name_the_field(text, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        load_walking_scenario("name: bad\n" + text)


def test_one_lipm_height_everywhere_and_derived_values_left_out_of_the_scenario():
    s = WalkingScenario()
    s.recording.enabled = False
    given = copy.deepcopy(s)
    sim = build_walking_simulation(scenario=s)
    assert s == given  # the builder writes nothing back into the scenario
    zc = sim.com_height
    assert s.lipm_height is None and zc == pytest.approx(models.TOCABI.walking_ready_com_height())
    assert 0.85 < zc < 0.93
    dt = s.plant_config.time_step  # every per-tick block runs at the plant step by default
    assert s.control_period is None and s.tick() == dt
    assert sim.systems["swing_foot"]._core.control_period == dt
    assert sim.systems["com_trajectory"].core.control_period == dt
    assert sim.systems["zmp_controller"]._core.control_period == dt
    s2 = copy.deepcopy(s)
    s2.plant_config.time_step = dt = 0.001  # (so that the 2 ms stepping period is a multiple)
    s2.control_period = 2 * dt  # a slower chain: every per-tick block follows it
    s2.log_period = 10 * dt  # (a whole number of control periods)
    sim2 = build_walking_simulation(scenario=s2)
    assert sim2.systems["swing_foot"]._core.control_period == 2 * dt
    assert sim2.systems["zmp_controller"]._core.control_period == 2 * dt
    assert sim2.systems["com_trajectory"].core.control_period == 2 * dt
    assert sim2.systems["whole_body_ik"]._period == 2 * dt
    omega = np.sqrt(9.81 / zc)
    for name in ("pattern_generator", "state_estimator", "com_trajectory"):
        system = sim.systems[name]
        core = getattr(system, "core", None) or system.estimator
        assert core.omega == pytest.approx(omega)
    assert sim.systems["cp_mpc"].core.omega == pytest.approx(omega)


def _source_of(sim, system, input_name: str):
    """(system, output index) wired into ``system``'s input ``input_name``."""
    index = system.GetInputPort(input_name).get_index()
    ((source, output),) = [
        out
        for (dst, i), out in sim.diagram.connection_map().items()
        if dst is system and i == index
    ]
    return source, output


@pytest.mark.parametrize(
    "foot_points, source", [("plan", "pattern_generator"), ("measured", "state_estimator")]
)
def test_zmp_controller_foot_points_come_from_the_named_source(foot_points, source):
    s = WalkingScenario()
    s.recording.enabled = False
    s.zmp_controller.foot_points = foot_points
    sim = build_walking_simulation(scenario=s)
    system, output = _source_of(sim, sim.systems["zmp_controller"], "foot_positions")
    assert system.get_name() == source
    assert system.get_output_port(output).get_name() == "foot_positions"


def test_joint_acceleration_feedforward_is_wired_unless_switched_off():
    s = WalkingScenario()
    s.recording.enabled = False
    assert s.joint_pd.joint_acceleration_feedforward  # on by default
    sim = build_walking_simulation(scenario=s)
    qdd = sim.systems["desired_acceleration"]
    system, output = _source_of(sim, sim.systems["station"], "joint_accelerations")
    assert system is qdd and system.get_output_port(output).get_name() == "acceleration"
    s.joint_pd.joint_acceleration_feedforward = False
    assert "desired_acceleration" not in build_walking_simulation(scenario=s).systems


def test_feedforward_mask_drops_the_stance_ankles():
    from models import ACTUATED_JOINT_NAMES as names
    from models import TOCABI
    from systems.velocity_feedforward import FeedforwardJoints, feedforward_mask

    joints = FeedforwardJoints.from_names(
        names,
        leg_joints=TOCABI.leg_joints,
        left_ankle_joints=TOCABI.left_ankle_joints,
        right_ankle_joints=TOCABI.right_ankle_joints,
    )

    def kept(mode, phase):  # phase: SSP flag, SSP index, support side
        mask = feedforward_mask(
            mode, np.array(phase[:2] + [0.0] * 6 + phase[2:] + [0.0, 0.0]), joints
        )
        return {n for n, m in zip(names, mask, strict=True) if m > 0.5}

    legs = {n for n in names if n[2:].startswith(("Hip", "Knee", "Ankle"))}
    left_ankles = {"L_AnklePitch_Joint", "L_AnkleRoll_Joint"}
    right_ankles = {"R_AnklePitch_Joint", "R_AnkleRoll_Joint"}
    assert kept("legs_swing_ankle", [1, 3, 1]) == legs - left_ankles  # SSP 3: left support
    assert kept("legs_swing_ankle", [1, 4, -1]) == legs - right_ankles
    assert kept("legs_swing_ankle", [1, 3, -1]) == legs - right_ankles  # first_support: right
    assert kept("legs_swing_ankle", [0, 4, -1]) == legs - left_ankles - right_ankles  # DSP
    assert kept("none", [1, 3, 1]) == set()
    assert len(kept("all", [0, 0, 0])) == 33


@pytest.mark.parametrize("mode, oscillates", [("all", True), ("legs_swing_ankle", False)])
def test_stance_ankle_feedforward_oscillates_standing(mode, oscillates):
    """v_des on the stance ankles closes the admittance loop through Kd: a period-2
    oscillation of the ankle offsets at the 2 kHz sample rate; without it they are quiet."""
    s = base_scenario(False, steps=1)
    s.run_to_walk_end = False
    s.duration = 0.25
    s.plant_config.time_step = 0.0005  # the paper's 2 kHz, where the oscillation was found
    s.log_period = 0.0005
    s.velocity_feedforward = mode
    outcome, log, _ = simulate_walking(build_walking_simulation(scenario=s))
    pitch = log["left_foot_offset"][log["time"] > 0.15, 2]  # the admittance's ankle pitch
    alternation = np.abs(np.diff(pitch)).mean()  # per 0.5 ms sample [rad]
    assert (alternation > 3e-4) == oscillates, alternation


def test_recording_has_the_walking_markers(tmp_path):
    from pydrake.geometry import Meshcat

    from systems.meshcat_recording import read_recorded_animation, save_recording
    from systems.push import Push

    s = base_scenario(False, steps=1)
    s.run_to_walk_end = False
    s.duration = 0.3
    s.pushes = [Push(magnitude=40.0, start_time=0.1, duration=0.1)]
    meshcat = Meshcat()
    simulate_walking(build_walking_simulation(scenario=s, meshcat=meshcat))
    tracks = read_recorded_animation(save_recording(meshcat, tmp_path / "w.html").read_text())
    for name in ("com", "measured_cp", "desired_zmp", "measured_zmp", "planned_step"):
        assert ".position" in tracks[f"/markers/{name}"], name
    assert ".position" in tracks["/markers/adjusted_step"]
    visible = [v for _, v in tracks["/markers/push"][".visible"]]
    assert True in visible and visible[0] is False and visible[-1] is False  # only while pushed


@pytest.mark.slow
@pytest.mark.parametrize("method", ["cp_feedback_khadiv", "zmp_mpc_stepping"])
def test_comparison_methods_walk_on_the_whole_body(method):
    """Methods 3 and 4 of Fig. 3(b) swap the balance controller of the whole-body loop."""
    scenario = apply_method(base_scenario(False, steps=3), method)
    sim = build_walking_simulation(scenario=scenario)
    block = sim.diagram.GetSubsystemByName("cp_mpc")
    kind = {"cp_feedback_khadiv": CpFeedbackController, "zmp_mpc_stepping": ZmpMpcController}
    assert type(block) is kind[method]
    outcome, log, _ = simulate_walking(sim)
    assert outcome.survived, str(outcome)
    summary = summarise(log, measured_feet(log))
    assert len(summary["landings"]) == 3  # it stepped (landings measured 40-75 mm off F_des:
    # their stepping keeps moving F_des until the freeze, later than the swing leg follows)
    lo, hi = summary["pelvis_height_range"]
    assert 0.85 < lo and hi < 0.97 and summary["max_tilt"] < 0.1


def test_final_cp_check_counts_a_cp_outside_the_feet_as_a_fall():
    from diagrams.walking import final_cp_check
    from systems.fall_detector import SimulationOutcome

    s = WalkingScenario()  # final_cp_tolerance 0.02 m
    up = SimulationOutcome(fell=False, reason="", end_time=16.4)
    box = np.array([[-0.1, 0.2, -0.2, 0.2]])  # support box x_min, x_max, y_min, y_max
    inside = {"capture_point": np.array([[0.21, 0.0]]), "support_polygon": box}
    outside = {"capture_point": np.array([[-0.13, 0.0]]), "support_polygon": box}
    assert final_cp_check(s, up, inside) is up  # 1 cm out: within the tolerance
    fell = final_cp_check(s, up, outside)
    assert fell.fell and "0.030 m outside" in fell.reason and fell.end_time == 16.4
    down = SimulationOutcome(fell=True, reason="pelvis height", end_time=8.0)
    assert final_cp_check(s, down, inside) is down
