"""TOCABI walks where it is told (examples/walk.py, examples/scenarios/walk.yaml).

Physical tests (slow): undisturbed walks forward (0.1 and 0.2 m per step), backward (0.1 m),
sideways (0.05 m), turning in place (0.1 rad per step) and in place with the right foot first;
every landing within 10 mm of the stepping controller's F_des and 0.02 rad of the planned
orientation, and the end within 2 cm and 0.02 rad of the footstep planner's plan. Short
form: 4 steps after a shorter standing start; CPSTEP_FULL=1: the 14-step walks. The LIPM twin
is built from the same gait and must get the same footholds.
"""

import re
import runpy

import numpy as np
import pytest

from diagrams.lipm_walking import LipmScenario, make_lipm_walking_diagram, simulate_lipm
from diagrams.methods import NoStepping
from diagrams.walking import build_walking_simulation, simulate_walking
from diagrams.walking_report import measured_feet, summarise, walk_end
from diagrams.walking_scenario import load_walking_scenario
from systems.footstep_planner import GaitParams, plan_footsteps

PERIOD = 0.9  # s, one step: 0.6 s SSP + 0.3 s DSP
WALKS = {  # name: gait fields
    "forward 0.1 m per step": {"velocity_x": 0.1 / PERIOD},
    "forward 0.2 m per step": {"velocity_x": 0.2 / PERIOD},
    "backward 0.1 m per step": {"velocity_x": -0.1 / PERIOD},
    "left 0.05 m per step": {"velocity_y": 0.05 / PERIOD},
    "turning 0.1 rad per step": {"yaw_rate": 0.1 / PERIOD},
    "in place, right foot first": {"first_support": "right"},
}
LANDING_TOLERANCE = 0.010  # m, each landing from F_des
ORIENTATION_TOLERANCE = 0.02  # rad, each landing's roll, pitch and yaw
END_TOLERANCE = 0.02  # m, the end of the walk from the plan


def walk_scenario(gait: dict, *, full: bool):
    s = load_walking_scenario("examples/scenarios/walk.yaml")
    s.recording.enabled = False
    for name, value in gait.items():
        setattr(s.gait, name, value)
    if not full:  # a shorter standing start (the gait clock only moves) and 4 steps
        s.gait.n_steps = 4
        s.gait.t_init = 1.2
        s.gait.t_init_shift = 0.9
    s.stand_after_walk = 0.5
    s.validate()
    return s


@pytest.mark.slow
@pytest.mark.parametrize("name", list(WALKS))
def test_walks_where_told_and_lands_on_the_plan(name, full_run):
    scenario = walk_scenario(WALKS[name], full=full_run)
    outcome, log, _ = simulate_walking(build_walking_simulation(scenario=scenario))
    assert outcome.survived, str(outcome)
    feet = measured_feet(log)
    summary = summarise(log, feet)
    assert len(summary["landings"]) == scenario.gait.n_steps
    for r in summary["landings"]:
        assert r["position_error"] <= LANDING_TOLERANCE, r
        assert r["orientation_error"] <= ORIENTATION_TOLERANCE, r
    end = walk_end(log, plan_footsteps(scenario.gait), feet)
    assert end["position_error"] <= END_TOLERANCE, end
    assert end["yaw_error"] <= ORIENTATION_TOLERANCE, end
    # it walked: the end is where the velocity command puts it, not where it started
    g = scenario.gait
    if g.yaw_rate == 0.0:
        travel = np.array([g.velocity_x, g.velocity_y]) * PERIOD * (g.n_steps - 1)
        np.testing.assert_allclose(end["planned_position"], travel, atol=1e-9)
    assert end["planned_yaw"] == pytest.approx(g.yaw_rate * PERIOD * (g.n_steps - 1), abs=1e-12)


@pytest.mark.slow
def test_fig3a_push_while_walking_forward_is_survived_by_stepping_and_not_without():
    """The paper's Fig. 3(a) push (225 N, 270 deg, 0.2 s, SSP 5, 70 % left) during the 0.1 m
    forward walk: always the whole 14-step walk (near the limit the outcome depends on it)."""
    scenario = load_walking_scenario("examples/scenarios/push_while_walking.yaml")
    scenario.recording.enabled = False
    outcome, log, _ = simulate_walking(build_walking_simulation(scenario=scenario))
    assert outcome.survived, str(outcome)
    feet = measured_feet(log)
    rows = summarise(log, feet)["landings"]
    push_ssp = scenario.pushes[0].ssp_index
    assert min(r["planned"][0] for r in rows if r["ssp"] == push_ssp) < 0.45  # stepped back
    later = [r for r in rows if r["ssp"] >= push_ssp + 2]  # from the 3rd landing after it
    assert later and all(r["position_error"] <= LANDING_TOLERANCE for r in later), later
    end = walk_end(log, plan_footsteps(scenario.gait), feet)
    assert end["position_error"] <= END_TOLERANCE, end

    scenario.method = NoStepping()
    outcome, _, _ = simulate_walking(build_walking_simulation(scenario=scenario))
    assert not outcome.survived, str(outcome)


@pytest.mark.parametrize(
    "name", ["forward 0.1 m per step", "left 0.05 m per step", "turning 0.1 rad per step"]
)
def test_lipm_twin_gets_the_whole_body_footholds_and_walks_them(name):
    wb = walk_scenario(WALKS[name], full=True)
    lipm = LipmScenario(gait=wb.gait, pattern=wb.pattern)
    schedules = []
    for diagram in (
        build_walking_simulation(scenario=wb).diagram,
        make_lipm_walking_diagram(scenario=lipm),
    ):
        gen = diagram.GetSubsystemByName("pattern_generator")
        schedules.append(gen.core.initial_state().schedule)
    a, b = schedules
    fields = ("support_side", "support_pos", "landing_pos", "lift_pos", "t_ssp")
    for field in fields + ("support_yaw", "landing_yaw", "lift_yaw"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    moved = np.abs(np.r_[a.landing_pos[-2], a.landing_yaw[-2]])
    assert moved.max() > 0.5  # the plan does walk (or turn)
    result = simulate_lipm(lipm)  # and the LIPM twin walks it
    assert result.survived, name


@pytest.mark.parametrize(
    "field, value, allowed",
    [
        ("velocity_x", 0.3, "[-0.277778, 0.277778]"),  # 0.27 m per step > max_step_length
        ("velocity_y", -0.08, "[-0.0722222, 0.0722222]"),  # feet closer than min_foot_spacing
        ("yaw_rate", 0.25, "[-0.222222, 0.222222]"),  # 0.225 rad per step > max_step_yaw
    ],
)
def test_planner_refuses_velocities_beyond_tocabis_limits(field, value, allowed):
    with pytest.raises(ValueError, match=rf"gait\.{field} = .*must lie in {re.escape(allowed)}"):
        GaitParams(**{field: value}).validate()


def test_walk_example_refuses_a_velocity_beyond_the_limits_before_simulating(capsys):
    main = runpy.run_path("examples/walk.py", run_name="cli")["main"]
    with pytest.raises(SystemExit) as exit_info:
        main(["--vx", "0.4"])
    assert exit_info.value.code == 2
    assert "gait.velocity_x = 0.4 m/s: must lie in [-0.277778, 0.277778]" in capsys.readouterr().err
