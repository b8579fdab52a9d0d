"""Benchmark: the closed loop's real-time rate beside a reference plant, and their ratio.

    python benchmarks/bench_walking.py [--steps 14] [--chunk 0.1] [--plant-share 0.5]
                                       [--plant-step S --control-period S] [--repeats N]
                                       [--profile [--plant-seconds 3]] [--plant-alone]

1. The reference plant: TOCABI standing under the joint PD (SAP, 0.5 ms, whatever the
   scenario default) with CONSTANT inputs (desired state and the gravity feed-forward of the
   initial pose): no Python system at all.
2. The whole closed loop of the paper's Fig. 1 (diagrams/walking.py) walking in place at the
   scenario's rates (default 14 steps of 0.9 s, no push, no recording).
The two are advanced in alternation in one process: ``--chunk`` s of the walk, then
``--plant-share`` times as much of the reference plant, and so on to the walk's end, so that
both see the same machine load at the same moments (a slower or faster spell of a shared
machine changes both). Each is timed by the process's CPU time (time.process_time): "x real
time" is simulated seconds per CPU second, the wall-clock rate on an idle core. The first
line names the interpreter (the venv's base Python: its build sets the Python callbacks'
speed) and the load average; the last line is

    closed loop X x real time; reference plant Y x; ratio R

R does not depend on the machine's speed; it does depend on the interpreter's build. With
--repeats N the whole is run N times and the last line gives the medians (of X, Y and R). With
--profile the closed loop runs alone under
cProfile (the reference plant before and after it, ``--plant-seconds`` each) and the time
per module is printed. (--plant-alone: also the station standing with its Python gravity
compensation, ``--plant-seconds``.)
"""

import argparse
import collections
import cProfile
import math
import os
import platform
import pstats
import sys
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.scenario import Scenario
from diagrams.tocabi_station import (
    GRAVITY_SUPPORT_BODIES,
    TocabiStation,
    add_tocabi_plant,
    build_standing_simulation,
    simulate_standing,
)
from diagrams.walking import build_walking_simulation, simulate_walking, start_walking
from diagrams.walking_scenario import WalkingScenario
from systems.fall_detector import simulate_until_fall
from systems.joint_pd import GravityCompensationCore


def bare_plant_simulator() -> Simulator:
    """The reference: the station's plant with constant inputs (no Python system in the
    loop), the desired state holding the initial pose and the gravity feed-forward of that
    pose, computed once; initialized."""
    scenario = Scenario(name="bench_bare_plant")
    scenario.plant_config.time_step = 5e-4  # the reference: 0.5 ms whatever the default
    builder = DiagramBuilder()
    plant, scene_graph, model = add_tocabi_plant(builder, scenario=scenario)
    station = TocabiStation(  # only for its initial-pose helpers
        diagram=None,
        plant=plant,
        scene_graph=scene_graph,
        model_instance=model,
        scenario=scenario,
        fall_detector=None,
    )
    desired = builder.AddSystem(ConstantVectorSource(station.default_desired_state()))
    builder.Connect(desired.get_output_port(), plant.get_desired_state_input_port(model))
    actuation = builder.AddSystem(ConstantVectorSource(np.zeros(plant.num_actuators())))
    builder.Connect(actuation.get_output_port(), plant.get_actuation_input_port(model))
    simulator = Simulator(builder.Build())
    root = simulator.get_mutable_context()
    station.set_initial_state(root)
    gravity = GravityCompensationCore(plant=plant, **GRAVITY_SUPPORT_BODIES)
    u_g = gravity.calc(plant.GetPositions(plant.GetMyContextFromRoot(root)))
    actuation.get_mutable_source_value(actuation.GetMyMutableContextFromRoot(root)).set_value(u_g)
    simulator.Initialize()
    return simulator


def bare_plant(seconds: float) -> float:
    """Sim s / CPU s of the reference plant over ``seconds`` of simulated time."""
    simulator = bare_plant_simulator()
    start = time.process_time()
    simulator.AdvanceTo(seconds)
    return seconds / (time.process_time() - start)


def plant_alone(seconds: float) -> float:
    scenario = Scenario(name="bench_plant")
    scenario.duration = seconds
    scenario.recording.enabled = False
    sim = build_standing_simulation(scenario=scenario)
    start = time.process_time()
    outcome, _ = simulate_standing(sim)
    return outcome.end_time / (time.process_time() - start)


def walking_scenario(steps: int, plant_step=None, control_period=None) -> WalkingScenario:
    """The benchmark's walk in place: ``steps`` steps, no push, no recording."""
    scenario = WalkingScenario(name="bench_walking")
    scenario.gait.n_steps = steps
    if plant_step is not None:
        scenario.plant_config.time_step = plant_step
    scenario.control_period = control_period
    tick = scenario.tick()  # the log period must be a whole number of control periods
    scenario.log_period = math.ceil(scenario.log_period / tick - 1e-9) * tick
    scenario.recording.enabled = False
    return scenario


def closed_loop(steps: int, profile: bool, plant_step=None, control_period=None):
    """The walk alone: (outcome, CPU seconds, profiler or None, control period [s])."""
    scenario = walking_scenario(steps, plant_step, control_period)
    sim = build_walking_simulation(scenario=scenario)
    profiler = cProfile.Profile() if profile else None
    start = time.process_time()
    if profiler:
        profiler.enable()
    outcome, _, _ = simulate_walking(sim)
    if profiler:
        profiler.disable()
    wall = time.process_time() - start
    return outcome, wall, profiler, scenario.tick()


def interleaved(steps: int, *, chunk: float, share: float, plant_step=None, control_period=None):
    """The walk and the reference plant advanced in alternation (``chunk`` s of the walk,
    then ``share * chunk`` s of the plant): (outcome, closed loop x real time, reference x
    real time)."""
    sim = build_walking_simulation(scenario=walking_scenario(steps, plant_step, control_period))
    simulator = start_walking(sim)
    reference = bare_plant_simulator()
    detector, end = sim.station.fall_detector, sim.scenario.end_time()
    cpu_walk = cpu_reference = 0.0
    t = t_reference = 0.0
    while True:
        t = min(t + chunk, end)
        start = time.process_time()
        outcome = simulate_until_fall(simulator, fall_detector=detector, duration=t)
        cpu_walk += time.process_time() - start
        t_reference += share * chunk
        start = time.process_time()
        reference.AdvanceTo(t_reference)
        cpu_reference += time.process_time() - start
        if outcome.fell or t >= end:
            return outcome, outcome.end_time / cpu_walk, t_reference / cpu_reference


# pybind calls of the blocks into the framework, counted by --profile
ACCESSORS = ("Eval", "SetFromVector", "HasValue", "get_discrete_state", "get_abstract_state")


def print_profile(profiler, ticks: float, top: int = 12) -> None:
    """Own time per source file (C++ time inside pydrake calls is counted where it is called
    from, the Simulator's own stepping under 'AdvanceTo')."""
    stats = pstats.Stats(profiler)
    per_file = collections.Counter()
    for (path, _, func), (_, _, tottime, _, _) in stats.stats.items():
        key = func if path == "~" else path.split("/site-packages/")[-1].split("/work/main/")[-1]
        per_file[key] += tottime
    total = sum(per_file.values())
    print(f"profile: {total:.1f} s own time")
    for key, value in per_file.most_common(top):
        print(f"  {100 * value / total:5.1f} %  {value:7.2f} s  {key}")
    # cumulative time of each block's entry points (its numpy and pydrake calls included)
    blocks = collections.Counter()
    for (path, _, func), (_, _, _, cumtime, _) in stats.stats.items():
        if "/systems/" in path and (func.startswith("_calc") or func.startswith("_update")):
            blocks[f"{path.split('/systems/')[-1]}:{func}"] += cumtime
    print("cumulative time per block entry point (calc / update callbacks):")
    for key, value in blocks.most_common(top):
        print(f"  {100 * value / total:5.1f} %  {value:7.2f} s  {key}")
    # how often the blocks cross into the framework per control tick
    calls = collections.Counter()
    for (path, _, func), (_, ncalls, _, _, _) in stats.stats.items():
        for name in ACCESSORS:
            if path == "~" and func.endswith(f".{name}>"):
                calls[name] += ncalls
    print(f"framework calls per control tick ({ticks:.0f} ticks):")
    for name in ACCESSORS:
        print(f"  {calls[name] / ticks:6.1f}  {name}")


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=14, help="steps of the walk in place")
    parser.add_argument(
        "--chunk", type=float, default=0.1, help="walk advanced between reference runs [s]"
    )
    parser.add_argument(
        "--plant-share",
        type=float,
        default=0.5,
        help="reference plant seconds simulated per second of the walk",
    )
    parser.add_argument(
        "--plant-seconds",
        type=float,
        default=3.0,
        help="reference plant run before and after a --profile run, --plant-alone run [s]",
    )
    parser.add_argument("--profile", action="store_true", help="cProfile the closed loop")
    parser.add_argument(
        "--plant-alone", action="store_true", help="also time the station standing alone"
    )
    parser.add_argument(
        "--plant-step", type=float, help="closed loop's plant time step [s] (default: scenario's)"
    )
    parser.add_argument(
        "--control-period",
        type=float,
        help="closed loop's control period [s] (default: scenario's)",
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=1,
        help="rounds of (reference, closed loop, reference); the last line gives the medians",
    )
    args = parser.parse_args(argv)
    if args.steps < 1 or args.repeats < 1:
        parser.error("--steps and --repeats must be >= 1")
    for name in ("chunk", "plant_share", "plant_seconds"):
        if not getattr(args, name) > 0.0:
            parser.error(f"--{name.replace('_', '-')} = {getattr(args, name)}: must be > 0")

    print(machine_line())
    rates, bares, ratios = [], [], []
    for _ in range(args.repeats):
        rate, bare = one_round(args)
        rates.append(rate)
        bares.append(bare)
        ratios.append(rate / bare)
    if args.repeats > 1:
        print("ratios of the rounds: " + ", ".join(f"{r:.3f}" for r in ratios))
    rate, bare, ratio = (float(np.median(v)) for v in (rates, bares, ratios))
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")
    print(f"closed loop {rate:.3f} x real time; reference plant {bare:.3f} x; ratio {ratio:.3f}")
    return {"reference_plant": bare, "closed_loop": rate, "ratio": ratio}


def machine_line() -> str:
    """The interpreter (its build decides the Python callbacks' speed: docs/runs.md, Speed)
    and the load average (1 min) at the start."""
    base = os.path.realpath(getattr(sys, "_base_executable", sys.executable))
    return (
        f"python {platform.python_version()} ({base}); {os.cpu_count()} cores, "
        f"load average at the start: {os.getloadavg()[0]:.2f}"
    )


def one_round(args) -> tuple[float, float]:
    """(closed loop, reference plant) [x real time] of one round."""
    if args.plant_alone:
        plant_rate = plant_alone(args.plant_seconds)
        print(f"plant alone (standing, PD + gravity compensation): {plant_rate:.3f} x real time")
    if not args.profile:
        outcome, rate, bare = interleaved(
            args.steps,
            chunk=args.chunk,
            share=args.plant_share,
            plant_step=args.plant_step,
            control_period=args.control_period,
        )
        print(
            f"closed loop, {args.steps}-step walk in place ({outcome}): {rate:.3f} x real "
            f"time; reference plant (bare, 0.5 ms SAP, constant inputs), alternated with it "
            f"every {args.chunk:g} s: {bare:.3f} x real time"
        )
        return rate, bare
    # under cProfile: the closed loop alone, the reference plant before and after it
    bare_before = bare_plant(args.plant_seconds)
    print(f"reference plant (bare, 0.5 ms SAP, constant inputs): {bare_before:.3f} x real time")
    outcome, wall, profiler, tick = closed_loop(
        args.steps, args.profile, args.plant_step, args.control_period
    )
    rate = outcome.end_time / wall
    print(
        f"closed loop, {args.steps}-step walk in place: {outcome.end_time:.2f} s simulated in "
        f"{wall:.1f} s CPU = {rate:.3f} x real time ({outcome}) [under cProfile]"
    )
    print_profile(profiler, outcome.end_time / tick)
    bare_after = bare_plant(args.plant_seconds)
    print(f"reference plant again: {bare_after:.3f} x real time")
    return rate, 0.5 * (bare_before + bare_after)


if __name__ == "__main__":
    main()
