"""Benchmark: the closed loop's real-time rate beside a reference plant, and their ratio.

    python benchmarks/bench_walking.py [--steps 14] [--plant-seconds 3] [--profile]
                                       [--plant-step S --control-period S] [--plant-alone]
                                       [--repeats N]

1. The reference plant: TOCABI standing under the joint PD (SAP, 0.5 ms, whatever the
   scenario default) with CONSTANT inputs (desired state and the gravity feed-forward of the
   initial pose): no Python system at all. It is run before and after the closed loop.
2. The whole closed loop of the paper's Fig. 1 (diagrams/walking.py) walking in place at the
   scenario's rates (default 14 steps of 0.9 s, no push, no recording).
(--plant-alone: also the station standing with its Python gravity compensation.)
Each is timed by the process's CPU time (time.process_time), so that other jobs on a shared
machine change the figures as little as possible: "x real time" is simulated seconds per CPU
second, the wall-clock rate on an idle core. The last line is

    closed loop X x real time; reference plant Y x; ratio R

with Y the mean of the two reference runs; R does not depend on the machine's speed. With
--repeats N the whole is run N times and the last line gives the medians (of X, Y and R).
With --profile the closed loop runs under cProfile and the time per module is printed.
"""

import argparse
import collections
import cProfile
import math
import pstats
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
from diagrams.walking import build_walking_simulation, simulate_walking
from diagrams.walking_scenario import WalkingScenario
from systems.joint_pd import GravityCompensationCore


def bare_plant(seconds: float) -> float:
    """Sim s / wall s of the plant with constant inputs (no Python system in the loop): the
    station's plant, the desired state holding the initial pose and the gravity feed-forward
    of that pose, computed once."""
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


def closed_loop(steps: int, profile: bool, plant_step=None, control_period=None):
    scenario = WalkingScenario(name="bench_walking")
    scenario.gait.n_steps = steps
    if plant_step is not None:
        scenario.plant_config.time_step = plant_step
    scenario.control_period = control_period
    tick = scenario.tick()  # the log period must be a whole number of control periods
    scenario.log_period = math.ceil(scenario.log_period / tick - 1e-9) * tick
    scenario.recording.enabled = False
    sim = build_walking_simulation(scenario=scenario)
    profiler = cProfile.Profile() if profile else None
    start = time.process_time()
    if profiler:
        profiler.enable()
    outcome, _, _ = simulate_walking(sim)
    if profiler:
        profiler.disable()
    wall = time.process_time() - start
    return outcome, wall, profiler


def print_profile(profiler, top: int = 12) -> None:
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


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=14, help="steps of the walk in place")
    parser.add_argument("--plant-seconds", type=float, default=3.0, help="bare-plant run [s]")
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
    if args.steps < 1 or args.plant_seconds <= 0.0 or args.repeats < 1:
        parser.error("--steps and --repeats must be >= 1 and --plant-seconds > 0")

    rates, bares, ratios = [], [], []
    for _ in range(args.repeats):
        rate, bare = one_round(args)
        rates.append(rate)
        bares.append(bare)
        ratios.append(rate / bare)
    if args.repeats > 1:
        print("ratios of the rounds: " + ", ".join(f"{r:.3f}" for r in ratios))
    rate, bare, ratio = (float(np.median(v)) for v in (rates, bares, ratios))
    print(f"closed loop {rate:.3f} x real time; reference plant {bare:.3f} x; ratio {ratio:.3f}")
    return {"reference_plant": bare, "closed_loop": rate, "ratio": ratio}


def one_round(args) -> tuple[float, float]:
    """(closed loop, mean of the reference plant before and after it) [x real time]."""
    # the reference plant before and after the closed loop: both see the same machine load
    bare_before = bare_plant(args.plant_seconds)
    print(f"reference plant (bare, 0.5 ms SAP, constant inputs): {bare_before:.3f} x real time")
    if args.plant_alone:
        plant_rate = plant_alone(args.plant_seconds)
        print(f"plant alone (standing, PD + gravity compensation): {plant_rate:.3f} x real time")
    outcome, wall, profiler = closed_loop(
        args.steps, args.profile, args.plant_step, args.control_period
    )
    rate = outcome.end_time / wall
    print(
        f"closed loop, {args.steps}-step walk in place: {outcome.end_time:.2f} s simulated in "
        f"{wall:.1f} s CPU = {rate:.3f} x real time ({outcome})"
        + (" [under cProfile]" if profiler else "")
    )
    if profiler:
        print_profile(profiler)
    bare_after = bare_plant(args.plant_seconds)
    print(f"reference plant again: {bare_after:.3f} x real time")
    return rate, 0.5 * (bare_before + bare_after)


if __name__ == "__main__":
    main()
