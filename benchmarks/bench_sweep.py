"""Disturbance-polygon sweep throughput: trials per minute with 2 workers against 1, and the
wall time that branching from the pre-push snapshot saves (LIPM; whole body with --wholebody).

1. Throughput: the same small LIPM sweep (proposed, SSP 5 at 70 % left, 4 directions,
   coarse bisection: about 16 trials) run on a process pool of 1 and of 2 workers (fresh CSVs),
   trials/min; the wall time includes each worker's own walk to the push (prepare_case).
   The sweep has the spec's defaults: neighbour brackets and, on the LIPM, early stop.
2. Branching: one (method, case) prepared once (walk to the push), then the same trials
   branched from the snapshot and simulated in full from t = 0; the wall time of a sweep of
   N trials per case is t_prepare + N t_branch against N t_full.
3. Whole body (``--wholebody``): a fixed set of near-limit trials (proposed, SSP 5 at 70 %
   left, the committed paper-grid vertex + 0.5 N s at 0, 90, 180, 270 deg, then again at
   the next directions of the grid; ``--wholebody-trials N``, default 4) run on a process
   pool of 1 and of 2 workers, trials/min and the scaling 1 -> 2 workers. The wall time
   includes each worker's walk to the push (one prepare per worker). Early stop is off (its
   default on the whole body).

On a 2-core machine shared with other jobs the 2-worker figure is bounded by the free cores.

Run: .venv/bin/python benchmarks/bench_sweep.py [--synthetic] [--wholebody
[--wholebody-trials N] [--no-lipm]]   (--synthetic: runner only, a 0.2 s sleep per trial,
to see the scaling without the simulator)
"""

from __future__ import annotations

import argparse
import concurrent.futures
import csv
import os
import tempfile
import time
from pathlib import Path

from sweeps.backends import LipmBackend, SyntheticBackend
from sweeps.disturbance_polygon import SweepCase, SweepSpec
from sweeps.runner import _trial_task, run_sweep

CASE = SweepCase(name="p70", fraction_left=0.7)
ROOT = Path(__file__).resolve().parents[1]
GRID_ORDER = (0.0, 90.0, 180.0, 270.0, 30.0, 120.0, 210.0, 300.0, 60.0, 150.0, 240.0, 330.0)


def wholebody_trials(n: int) -> list[tuple[float, float]]:
    """n (direction [deg], impulse [N s]) near-limit trials: the committed vertex + 0.5 N s of
    the proposed method at 70 % left (results/dp_wholebody_3b_full_p70_polygons.csv)."""
    path = ROOT / "results" / "dp_wholebody_3b_full_p70_polygons.csv"
    with path.open(newline="") as f:
        vertex = {
            float(r["direction_deg"]): float(r["max_impulse_Ns"])
            for r in csv.DictReader(f)
            if r["method"] == "proposed"
        }
    dirs = [GRID_ORDER[i % len(GRID_ORDER)] for i in range(n)]
    # past 12 trials the directions repeat with the impulse 1 N s higher each round
    return [(d, vertex[d] + 0.5 + i // len(GRID_ORDER)) for i, d in enumerate(dirs)]


def wholebody_throughput(trials, workers: int) -> float:
    from sweeps.wholebody import WholeBodyBackend

    backend = WholeBodyBackend()
    t0 = time.perf_counter()
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [
            pool.submit(_trial_task, backend, "proposed", CASE, d, impulse, None)
            for d, impulse in trials
        ]
        results = [f.result() for f in futures]
    wall = time.perf_counter() - t0
    rate = 60.0 * len(trials) / wall
    survived = sum(r.survived for r, _ in results)
    print(
        f"  {workers} worker(s): {len(trials)} trials ({survived} survived) in {wall:7.1f} s "
        f"= {rate:6.2f} trials/min (each worker walks to the push once)"
    )
    return rate


def throughput(backend, spec, workers: int, tmp: Path) -> float:
    out = run_sweep(
        backend,
        spec,
        csv_path=tmp / f"w{workers}.csv",
        executor="process",
        workers=workers,
        progress=False,
    )
    rate = 60.0 * out.trials_run / out.wall_time
    print(
        f"  {workers} worker(s): {out.trials_run} trials in {out.wall_time:6.1f} s "
        f"= {rate:6.1f} trials/min"
    )
    return rate


def branching(backend: LipmBackend, impulses, direction=270.0) -> None:
    t0 = time.perf_counter()
    snap = backend.prepare_case("proposed", CASE)
    t_prep = time.perf_counter() - t0
    t_branch, t_full = [], []
    for impulse in impulses:
        t0 = time.perf_counter()
        b = backend.run_trial_from(snap, direction, impulse)
        t_branch.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        f = backend.run_full_trial("proposed", CASE, direction, impulse)
        t_full.append(time.perf_counter() - t0)
        print(
            f"  {impulse:5.1f} N s at {direction:.0f} deg: survived branched {b.survived}, "
            f"full {f.survived}; {t_branch[-1]:5.2f} s branched vs {t_full[-1]:5.2f} s full"
        )
    mb, mf = sum(t_branch) / len(t_branch), sum(t_full) / len(t_full)
    print(
        f"  prepare (walk to t = {snap.push_start:.2f} s): {t_prep:.2f} s; mean trial "
        f"{mb:.2f} s branched vs {mf:.2f} s full"
    )
    for n in (10, 40, 120):
        saved = 1.0 - (t_prep + n * mb) / (n * mf)
        print(
            f"  {n:4d} trials per case: {t_prep + n * mb:7.1f} s branched vs {n * mf:7.1f} s "
            f"full, {100 * saved:.0f} % saved"
        )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--synthetic", action="store_true", help="runner only (sleeping backend)")
    p.add_argument("--wholebody", action="store_true", help="also the whole-body trials/min")
    p.add_argument(
        "--wholebody-trials", type=int, default=4, help="near-limit whole-body trials (>= 1)"
    )
    p.add_argument("--no-lipm", action="store_true", help="skip the LIPM (or synthetic) part")
    args = p.parse_args()
    if args.wholebody_trials < 1:
        p.error(f"--wholebody-trials = {args.wholebody_trials}: must be >= 1")
    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.1f}")
    if not args.no_lipm:
        lipm_part(args)
    if args.wholebody:
        trials = wholebody_trials(args.wholebody_trials)
        print(f"whole body (proposed, SSP 5 at 70 % left, {len(trials)} near-limit trials):")
        r1 = wholebody_throughput(trials, 1)
        r2 = wholebody_throughput(trials, 2)
        print(f"  scaling 1 -> 2 workers: {r2 / r1:.2f}x")


def lipm_part(args) -> None:
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if args.synthetic:
            backend = SyntheticBackend(delay=0.2)
            spec = SweepSpec(
                methods=("proposed",),
                cases=(CASE,),
                directions_deg=(0.0, 90.0, 180.0, 270.0),
                tolerance=10.0,
                impulse_high=125.0,
            )
        else:
            backend = LipmBackend()
            spec = SweepSpec(
                methods=("proposed",),
                cases=(CASE,),
                directions_deg=(0.0, 90.0, 180.0, 270.0),
                impulse_low=5.0,
                impulse_high=125.0,
                tolerance=40.0,
            )
        print("throughput (process pool):")
        r1 = throughput(backend, spec, 1, tmp)
        r2 = throughput(backend, spec, 2, tmp)
        print(f"  speed-up 2 workers / 1: {r2 / r1:.2f}x")
    if not args.synthetic:
        print("branching (LIPM, proposed, SSP 5 at 70 % left):")
        branching(LipmBackend(), impulses=(30.0, 90.0))


if __name__ == "__main__":
    main()
