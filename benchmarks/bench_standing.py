"""Benchmark: simulated seconds per wall second of TOCABI standing under the 2 kHz joint PD.

    python benchmarks/bench_standing.py [--duration 10] [--contact sap|lagged]

Plant step 0.5 ms (SAP, PD-controlled actuators + contact-consistent gravity feed-forward),
no visualisation, no push. Prints the realtime factor (simulated s / wall s), and per CPU
second of this process (the figure to compare when other jobs share the machine).
"""

import argparse
import time

from diagrams.scenario import Scenario
from diagrams.tocabi_station import build_standing_simulation, simulate_standing


def main(argv=None) -> float:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    parser.add_argument("--contact", default="sap", help="sap (default) or lagged")
    args = parser.parse_args(argv)

    scenario = Scenario(name="bench_standing")
    scenario.duration = args.duration
    scenario.plant_config.discrete_contact_approximation = args.contact
    scenario.recording.enabled = False
    sim = build_standing_simulation(scenario=scenario)
    start, start_cpu = time.perf_counter(), time.process_time()
    outcome, _ = simulate_standing(sim)
    wall = time.perf_counter() - start
    cpu = time.process_time() - start_cpu
    rate = outcome.end_time / wall
    print(
        f"standing, {scenario.plant_config.time_step * 1e3:g} ms step "
        f"({scenario.plant_config.discrete_contact_approximation}): "
        f"{outcome.end_time:.1f} s simulated in "
        f"{wall:.2f} s wall = {rate:.2f} simulated s per wall s "
        f"({outcome.end_time / cpu:.2f} per CPU s of this process; {outcome})"
    )
    return rate


if __name__ == "__main__":
    main()
