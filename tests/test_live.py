"""Live mode (examples/live.py): the browser's controls, driven through Meshcat's own API (the
sliders by SetSliderValue, a button click as the websocket message a browser sends), push the
walking robot with the chosen force and switch the DSP scaler in the live Context."""

import math
import runpy
from pathlib import Path

import numpy as np
import pytest
from pydrake.geometry import Meshcat

from diagrams.walking_scenario import load_walking_scenario
from systems.footstep_planner import plan_footsteps

LIVE = runpy.run_path(
    str(Path(__file__).resolve().parents[1] / "examples" / "live.py"), run_name="live"
)


def click(meshcat, name: str) -> None:
    """Click the button ``name`` as a browser does: the msgpack map {type: button, name}."""

    def packed(text: str) -> bytes:
        raw = text.encode()
        assert len(raw) < 32  # a msgpack fixstr
        return bytes([0xA0 | len(raw)]) + raw

    message = bytes([0x82]) + packed("type") + packed("button") + packed("name") + packed(name)
    meshcat._InjectWebsocketMessage(message=message)


def default_scenario():
    return load_walking_scenario(LIVE["DEFAULT_SCENARIO"])


@pytest.mark.parametrize("duration", [0.5, 3.0, 3.7, 10.0, 100.0, None])
def test_the_walk_lasts_the_duration_with_the_fewest_steps(duration):
    scenario = default_scenario()
    live = LIVE["live_scenario"](scenario, duration=duration)
    wanted = LIVE["OPEN_ENDED_WALK"] if duration is None else duration
    assert plan_footsteps(live.gait).end_time() >= wanted - 1e-9
    if live.gait.n_steps > 1:
        live.gait.n_steps -= 1
        assert plan_footsteps(live.gait).end_time() < wanted
    assert not live.recording.enabled and live.recording.markers
    assert len(live.pushes) == 1 and live.pushes[0].impulse() == 0.0  # the placeholder
    assert scenario.gait.n_steps == 14 and scenario.pushes == []  # the input is untouched


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_bad_duration_is_refused_naming_the_option(value, capsys):
    with pytest.raises(SystemExit) as exit_info:
        LIVE["main"](["--duration", value])
    assert exit_info.value.code == 2
    assert "--duration" in capsys.readouterr().err


def test_bad_scenario_field_is_refused_naming_it(capsys):
    with pytest.raises(SystemExit) as exit_info:
        LIVE["main"](["--duration", "1", "--scenario-text", "gait: {t_dsp: -0.2}"])
    assert exit_info.value.code == 2
    assert "scenario.gait.t_dsp" in capsys.readouterr().err


@pytest.mark.slow
def test_browser_push_and_scaler_switch_act_on_the_live_walk():
    magnitude, direction_deg, duration = 80.0, 30.0, 0.1  # [N], [deg], [s]
    push_at, switch_at = 0.1, 0.3  # [s] simulated time of the clicks
    meshcat = Meshcat()
    scenario = LIVE["live_scenario"](default_scenario(), duration=0.6)
    assert scenario.method.dsp_scaler  # walk_in_place.yaml: the scaler starts on
    done, lines = set(), []

    def browser(t):
        if t >= push_at and "push" not in done:
            done.add("push")
            meshcat.SetSliderValue(LIVE["DIRECTION_SLIDER"][0], direction_deg)
            meshcat.SetSliderValue(LIVE["MAGNITUDE_SLIDER"][0], magnitude)
            meshcat.SetSliderValue(LIVE["DURATION_SLIDER"][0], duration)
            click(meshcat, LIVE["PUSH_BUTTON"][0])
        if t >= switch_at and "switch" not in done:
            done.add("switch")
            click(meshcat, LIVE["SCALER_BUTTON"][0])

    run = LIVE["run_live"](
        scenario,
        meshcat=meshcat,
        duration=0.6,
        realtime_rate=0.0,  # as fast as it goes: the test waits for nothing
        on_chunk=browser,
        echo=lines.append,
    )
    assert run.stopped_by == "duration" and run.outcome.survived
    assert run.outcome.end_time == pytest.approx(0.6)

    # one push, the sliders' values, a few ms after the click was read
    assert len(run.pushes) == 1, lines
    push = run.pushes[0]
    assert (push.magnitude, push.direction_deg) == (magnitude, direction_deg)
    assert push.duration == pytest.approx(duration)
    assert push_at <= push.start_time <= push_at + 0.05 + 0.01
    assert any("push 80 N at 30 deg for 0.1 s" in line for line in lines), lines

    # the pelvis force of the log: F (sin theta, -cos theta, 0) during the push, 0 elsewhere
    log = run.sim.log(run.simulator.get_context())
    t, force = log["time"], log["push_force"]
    acting = np.linalg.norm(force, axis=1) > 0.0
    assert acting.any(), "no pelvis force in the log"
    th = math.radians(direction_deg)
    expected = magnitude * np.array([math.sin(th), -math.cos(th), 0.0])
    np.testing.assert_allclose(force[acting], np.tile(expected, (acting.sum(), 1)), atol=1e-9)
    period = scenario.log_period
    start, end = t[acting][0], t[acting][-1]
    assert push.start_time <= start < push.start_time + period + 1e-9
    assert push.start_time + push.duration - period - 1e-9 <= end < push.start_time + duration
    assert np.all(acting[(t >= start) & (t <= end)])  # one contiguous push
    assert abs(acting.sum() - round(duration / period)) <= 1

    # the scaler switch flipped the Context parameter, once
    scaler = run.sim.systems["dsp_scaler"]
    ctx = scaler.GetMyContextFromRoot(run.simulator.get_context())
    assert not scaler.is_enabled(ctx)
    assert len(run.scaler_switches) == 1 and run.scaler_switches[0][1] is False
    assert switch_at <= run.scaler_switches[0][0] <= switch_at + 0.05 + 1e-9
    assert any("DSP scaler off" in line for line in lines), lines
