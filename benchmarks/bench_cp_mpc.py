"""CP-MPC solve time per axis (median, p99) across a pushed LIPM walk (the Fig. 3(a) push).

    .venv/bin/python benchmarks/bench_cp_mpc.py

Targets: median <= 1 ms and p99 <= 3 ms per axis. The time is the OsqpSolver.Solve call
(Drake's conversion of the program plus OSQP) measured inside CpMpc.solve, as wall time and
as thread CPU time (the latter is not inflated when other processes share the cores).
"""

import logging
import time
from pathlib import Path

import numpy as np

from diagrams.lipm_walking import load_lipm_scenario, simulate_lipm

SCENARIO = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "lipm_fig3a.yaml"


def main():
    logging.basicConfig(level=logging.ERROR)
    scenario = load_lipm_scenario(str(SCENARIO))
    t0 = time.perf_counter()
    result = simulate_lipm(scenario)
    wall = time.perf_counter() - t0
    times = result.mpc_solve_times * 1e3
    sim_time = result.log["time"][-1]
    print(
        f"pushed LIPM walk: {sim_time:.1f} s simulated in {wall:.1f} s wall, "
        f"survived={result.survived}, {len(times)} MPC solves, {result.mpc_failures} failed"
    )
    for label, data in (("wall", times), ("thread CPU", result.mpc_solve_cpu_times * 1e3)):
        for axis, name in enumerate("xy"):
            med, p99 = np.median(data[:, axis]), np.percentile(data[:, axis], 99)
            print(
                f"CP-MPC axis {name} ({label}): median {med:.3f} ms, p99 {p99:.3f} ms, "
                f"max {data[:, axis].max():.3f} ms (targets 1 / 3 ms)"
            )


if __name__ == "__main__":
    main()
