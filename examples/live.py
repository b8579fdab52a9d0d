"""Live mode: TOCABI walks in place in Meshcat at real-time pace and you push it from the browser.

    python examples/live.py [--scenario path.yaml] [--scenario-text YAML] [--duration S]

Prints the Meshcat URL; open it and use the controls on the right: the sliders set the push
direction [deg] (paper convention: 90 deg pushes from back to front, 270 deg from the front),
its magnitude [N] and duration [s]; "Push" (key P) pushes the pelvis a few ms later; "DSP
scaler on/off" (key D) switches eq. (8) at run time; "Stop" (key Q) ends the run. The CoM, the
measured CP, the desired and measured ZMP, the planned and adjusted footsteps and the push
arrow update live. Each push and each switch is printed. The run ends after ``--duration``
seconds of simulated time, on Ctrl-C, on "Stop" or when the robot falls (it says which); the
walk is planned long enough for the duration (without one, for 2 minutes of simulated time,
after which the robot stands until stopped). Nothing is recorded or written. The simulator
aims at real time (``set_target_realtime_rate(1.0)``); a slower machine runs slower than real
time and prints the rate it reached.
"""

import argparse
import copy
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from diagrams.walking import WalkingSimulation, build_walking_simulation
from diagrams.walking_scenario import WalkingScenario, load_walking_scenario
from systems.fall_detector import SimulationOutcome, simulate_until_fall
from systems.footstep_planner import plan_footsteps
from systems.push import Push

DEFAULT_SCENARIO = Path(__file__).parent / "scenarios" / "walk_in_place.yaml"
MAX_STEPS = 1000  # [-] the footstep planner's largest n_steps
# [s] the walk of a run without --duration; then the robot stands until stopped (each planned
# step costs time in the pattern generator: 1000 steps ran 1.3x slower than 3)
OPEN_ENDED_WALK = 120.0

# Meshcat controls: (name, min, max, step, initial value) of each slider, the buttons' names
DIRECTION_SLIDER = ("push direction [deg]", 0.0, 360.0, 5.0, 270.0)  # paper convention
MAGNITUDE_SLIDER = ("push magnitude [N]", 0.0, 600.0, 5.0, 150.0)
DURATION_SLIDER = ("push duration [s]", 0.01, 1.0, 0.01, 0.2)
PUSH_BUTTON = ("Push", "KeyP")  # (name, keyboard key code)
SCALER_BUTTON = ("DSP scaler on/off", "KeyD")
STOP_BUTTON = ("Stop", "KeyQ")


@dataclass
class LiveRun:
    """What :func:`run_live` returns."""

    outcome: SimulationOutcome  # fell or not, and the simulated time reached [s]
    stopped_by: str  # "duration" | "fall" | "Ctrl-C" | "Stop button"
    sim: WalkingSimulation
    simulator: Simulator  # its context holds the logs (sim.log(simulator.get_context()))
    pushes: list[Push] = field(default_factory=list)  # every push applied from the browser
    scaler_switches: list[tuple[float, bool]] = field(default_factory=list)  # (t [s], on)
    wall_time: float = 0.0  # [s] wall-clock time of the simulation loop


def steps_for_duration(gait, duration: float | None) -> int:
    """The fewest SSPs whose walk (initial DSP, n SSPs with their DSPs, final DSP) lasts at
    least ``duration`` [s] (None: ``OPEN_ENDED_WALK``), at most ``MAX_STEPS``."""
    if duration is None:
        duration = OPEN_ENDED_WALK
    rest = duration - gait.t_init - gait.t_ssp - gait.t_final  # after SSP 1 and the final DSP
    n = 1 + max(0, math.ceil(rest / (gait.t_ssp + gait.t_dsp)))
    return int(min(n, MAX_STEPS))


def live_scenario(scenario: WalkingScenario, *, duration: float | None) -> WalkingScenario:
    """A copy of ``scenario`` for live mode: markers on, no recording, a walk long enough for
    ``duration`` [s] (None: ``OPEN_ENDED_WALK``), the scenario's pushes kept, and a zero-impulse
    placeholder push when it has none (the station wires the pelvis force only with a push)."""
    s = copy.deepcopy(scenario)
    s.recording.enabled = False
    s.recording.markers = True
    s.gait.n_steps = steps_for_duration(s.gait, duration)
    s.pushes = s.resolved_pushes() or [Push(magnitude=0.0, duration=0.01, start_time=0.0)]
    s.validate()
    return s


def add_controls(meshcat) -> None:
    """The sliders and buttons of live mode (any earlier ones of the same names are reset)."""
    for name, lo, hi, step, value in (DIRECTION_SLIDER, MAGNITUDE_SLIDER, DURATION_SLIDER):
        if name in meshcat.GetSliderNames():
            meshcat.DeleteSlider(name)
        meshcat.AddSlider(name=name, min=lo, max=hi, step=step, value=value)
    for name, key in (PUSH_BUTTON, SCALER_BUTTON, STOP_BUTTON):
        meshcat.AddButton(name=name, keycode=key)  # an existing button's count is reset


def push_from_sliders(meshcat, *, start_time: float) -> Push:
    """The push the sliders describe, starting at ``start_time`` [s]."""
    return Push(
        magnitude=meshcat.GetSliderValue(MAGNITUDE_SLIDER[0]),
        direction_deg=meshcat.GetSliderValue(DIRECTION_SLIDER[0]),
        duration=meshcat.GetSliderValue(DURATION_SLIDER[0]),
        start_time=start_time,
    )


def describe(push: Push) -> str:
    """One line of a push: magnitude, direction, duration, impulse and start."""
    return (
        f"push {push.magnitude:g} N at {push.direction_deg:g} deg for {push.duration:g} s "
        f"({push.impulse():g} N s) from t = {push.start_time:.3f} s"
    )


def run_live(
    scenario: WalkingScenario,
    *,
    meshcat,
    duration: float | None = None,  # [s] simulated time of the run; None: until stopped
    realtime_rate: float = 1.0,  # [-] the Simulator's target real-time rate (0: flat out)
    chunk: float = 0.05,  # [s] simulated time between two reads of the browser's controls
    push_lead: float = 0.005,  # [s] a push starts this long after the click is read
    on_chunk: Callable[[float], None] | None = None,  # called with t [s] before each read
    echo: Callable[[str], None] = print,  # where the run's lines go
) -> LiveRun:
    """Walk ``scenario`` (prepared by :func:`live_scenario`) live in ``meshcat``: advance
    ``chunk`` by ``chunk`` and, between chunks, apply the pushes and scaler switches asked for
    in the browser. Stops at ``duration``, on a fall, on Ctrl-C or on the Stop button."""
    if duration is not None and not duration > 0.0:
        raise ValueError(f"duration = {duration!r} s: must be > 0")
    if not chunk > 0.0:
        raise ValueError(f"chunk = {chunk!r} s: must be > 0")
    if not push_lead >= 0.0:
        raise ValueError(f"push_lead = {push_lead!r} s: must be >= 0")
    sim = build_walking_simulation(scenario=scenario, meshcat=meshcat)
    simulator = Simulator(sim.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    simulator.set_target_realtime_rate(realtime_rate)
    root = simulator.get_mutable_context()
    plant = sim.station.plant
    plant_ctx = plant.GetMyMutableContextFromRoot(root)
    plant.SetPositions(plant_ctx, sim.initial_positions)
    plant.SetVelocities(plant_ctx, np.zeros(plant.num_velocities()))
    pelvis_push = sim.station.diagram.GetSubsystemByName("pelvis_push")
    scaler = sim.systems["dsp_scaler"]
    add_controls(meshcat)
    clicks = {name: 0 for name, _ in (PUSH_BUTTON, SCALER_BUTTON, STOP_BUTTON)}

    def new_clicks(name: str) -> int:
        count = meshcat.GetButtonClicks(name)
        fresh, clicks[name] = count - clicks[name], count
        return fresh

    run = LiveRun(outcome=None, stopped_by="duration", sim=sim, simulator=simulator)
    scaler_ctx = scaler.GetMyMutableContextFromRoot(root)
    echo(f"DSP scaler {'on' if scaler.is_enabled(scaler_ctx) else 'off'} at the start")
    for push in pelvis_push.get_pushes(pelvis_push.GetMyContextFromRoot(root)):
        if push.impulse() > 0.0:
            echo(f"scheduled by the scenario: {describe(push)}")
    simulator.Initialize()
    end = math.inf if duration is None else float(duration)
    wall_start = time.perf_counter()
    try:
        while True:
            t = root.get_time()
            if t >= end - 1e-9:
                run.outcome = SimulationOutcome(fell=False, reason="", end_time=t)
                break
            if on_chunk is not None:
                on_chunk(t)
            if new_clicks(STOP_BUTTON[0]):
                run.stopped_by = "Stop button"
                run.outcome = SimulationOutcome(fell=False, reason="", end_time=t)
                break
            if new_clicks(PUSH_BUTTON[0]):
                push = push_from_sliders(meshcat, start_time=t + push_lead)
                ctx = pelvis_push.GetMyMutableContextFromRoot(root)
                ongoing = [p for p in pelvis_push.get_pushes(ctx) if p.start_time + p.duration > t]
                pelvis_push.set_pushes(ctx, [*ongoing, push])
                run.pushes.append(push)
                echo(f"t = {t:.3f} s: {describe(push)}")
            if new_clicks(SCALER_BUTTON[0]) % 2:
                on = not scaler.is_enabled(scaler_ctx)
                scaler.set_enabled(scaler_ctx, on)
                run.scaler_switches.append((t, on))
                echo(f"t = {t:.3f} s: DSP scaler {'on' if on else 'off'}")
            run.outcome = simulate_until_fall(
                simulator, fall_detector=sim.station.fall_detector, duration=min(t + chunk, end)
            )
            if run.outcome.fell:
                run.stopped_by = "fall"
                break
    except KeyboardInterrupt:
        t = root.get_time()
        run.stopped_by = "Ctrl-C"
        run.outcome = SimulationOutcome(fell=False, reason="", end_time=t)
    run.wall_time = time.perf_counter() - wall_start
    return run


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--scenario-text", default=None, help="YAML overrides of the scenario")
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated time of the run [s], > 0 (default: until Ctrl-C, Stop or a fall)",
    )
    args = parser.parse_args(argv)
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        parser.error(f"--duration = {args.duration:g} s: must be a finite number > 0")
    try:
        scenario = live_scenario(
            load_walking_scenario(args.scenario, overrides=args.scenario_text),
            duration=args.duration,
        )
    except ValueError as error:  # a bad field: one line naming it, exit 2
        parser.error(str(error))
    walk_end = plan_footsteps(scenario.gait).end_time()
    meshcat = Meshcat()
    print(f"Meshcat: {meshcat.web_url()}  (open it in a browser; Ctrl-C ends the run)")
    n = scenario.gait.n_steps
    print(f"walking in place: {n} step(s); the walk ends at t = {walk_end:.1f} s")
    run = run_live(scenario, meshcat=meshcat, duration=args.duration)
    t = run.outcome.end_time
    rate = t / run.wall_time if run.wall_time > 0 else math.nan
    if run.stopped_by == "fall":
        print(f"the robot fell at t = {t:.3f} s ({run.outcome.reason}): stopped")
    else:
        print(f"stopped ({run.stopped_by}) at t = {t:.3f} s, the robot still up")
    print(
        f"{len(run.pushes)} push(es), {len(run.scaler_switches)} DSP-scaler switch(es); "
        f"{t:.2f} s simulated in {run.wall_time:.1f} s (real-time rate {rate:.2f})"
    )
    return 1 if run.outcome.fell else 0


if __name__ == "__main__":
    raise SystemExit(main())
