"""The walk with every block's periodic update in the plant's phase, against the default.

    .venv/bin/python scripts/compare_update_phase.py [--steps 4] [--rounds 2]

The discrete MultibodyPlant steps in Drake's unrestricted-update phase, before the discrete
updates of the same instant. By default the stepping controller, the DSP scaler, the swing
feet, the ZMP controller and the desired CoM declare periodic discrete updates, so they update
from the state after the plant's step. This script declares those five updates unrestricted
instead (the phase of the plant, the pattern generator, the CP-MPC and the IK: every update
of an instant then reads one context), walks in place both ways in alternation, and prints
each way's CPU time [s], the IK's mean Newton iterations per logged sample, and the largest
differences of the logged signals between the two. docs/decisions.md ("Rates") quotes it.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from pydrake.systems.framework import EventStatus  # noqa: E402

from benchmarks.bench_walking import walking_scenario  # noqa: E402
from diagrams.walking import build_walking_simulation, simulate_walking  # noqa: E402
from systems.com_trajectory import ComTrajectory  # noqa: E402
from systems.dsp_scaler import DspScaler  # noqa: E402
from systems.step_adjustment import SteppingController  # noqa: E402
from systems.swing_foot import SwingFootTrajectory  # noqa: E402
from systems.zmp_controller import ZmpController  # noqa: E402

DISCRETE_BLOCKS = (ComTrajectory, DspScaler, SteppingController, SwingFootTrajectory, ZmpController)


def _unrestricted(self, period, offset, update):
    """DeclarePeriodicDiscreteUpdateEvent, declared as an unrestricted update instead."""

    def handler(context, state):
        status = update(context, state.get_mutable_discrete_state())
        return EventStatus.Succeeded() if status is None else status

    self.DeclarePeriodicUnrestrictedUpdateEvent(period, offset, handler)


def walk(steps: int, in_plant_phase: bool):
    """(outcome, log, CPU s) of the walk in place, the five updates moved or not."""
    for cls in DISCRETE_BLOCKS:
        if in_plant_phase:
            cls.DeclarePeriodicDiscreteUpdateEvent = _unrestricted
        elif "DeclarePeriodicDiscreteUpdateEvent" in cls.__dict__:
            del cls.DeclarePeriodicDiscreteUpdateEvent
    try:
        sim = build_walking_simulation(scenario=walking_scenario(steps))
    finally:
        for cls in DISCRETE_BLOCKS:
            if "DeclarePeriodicDiscreteUpdateEvent" in cls.__dict__:
                del cls.DeclarePeriodicDiscreteUpdateEvent
    start = time.process_time()
    outcome, log, _ = simulate_walking(sim)
    return outcome, log, time.process_time() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4, help="steps of the walk in place")
    parser.add_argument("--rounds", type=int, default=2, help="alternated pairs of walks")
    parser.add_argument("--top", type=int, default=8, help="signals listed by difference")
    args = parser.parse_args(argv)
    if args.steps < 1 or args.rounds < 1 or args.top < 1:
        parser.error("--steps, --rounds and --top must be >= 1")
    cpu = {False: [], True: []}
    logs = {}
    for _ in range(args.rounds):
        for moved in (False, True):
            outcome, log, seconds = walk(args.steps, moved)
            cpu[moved].append(seconds)
            logs[moved] = log
            print(f"{'plant phase' if moved else 'default':12s}: {outcome}, CPU {seconds:.2f} s")
    for moved in (False, True):
        iterations = float(np.mean(logs[moved]["ik_status"][:, 0]))
        print(
            f"{'plant phase' if moved else 'default':12s}: CPU "
            + " / ".join(f"{s:.2f}" for s in cpu[moved])
            + f" s; IK Newton iterations per logged sample {iterations:.2f}"
        )
    diffs = []
    for key, a in logs[False].items():
        b = logs[True].get(key)
        if key in ("solver_stats", "time") or b is None or a.shape != b.shape or not a.size:
            continue
        diffs.append((float(np.nanmax(np.abs(a - b))), key))
    print("largest differences of the logged signals (default against plant phase):")
    for value, key in sorted(diffs, reverse=True)[: args.top]:
        print(f"  {key}: {value:.4g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
