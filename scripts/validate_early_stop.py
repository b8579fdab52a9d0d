"""Validate the sweep's early stop against full-length trials: near-limit trials, flips, time.

    .venv/bin/python scripts/validate_early_stop.py --backend lipm --trials 200
    .venv/bin/python scripts/validate_early_stop.py --backend wholebody --trials 200
    .venv/bin/python scripts/validate_early_stop.py --backend lipm --report   # no new trials
    .venv/bin/python scripts/validate_early_stop.py --backend lipm --report \
        --out results/early_stop_lipm --fingerprint 7b1a5c24bf701298   # the committed trials

Each trial is run once to the end of the walk (without early stop) with the backend's
recovery criterion (sweeps.early_stop) watching in observe mode: the run gives the
full-length outcome and the moment and wall time at which the early-stopped run would have
ended (the early-stopped run is this run's prefix; ``--paired`` also runs every trial with
early stop on, as a sweep does, and checks that it ends at the same time with the same
outcome). A *flip* is a trial that early stop counts as survived and the full-length run
counts as fallen (or the reverse).

Near-limit trials: for each (method, case, direction) of a fixed list, a vertex estimate v
and the impulses v + offsets (default -6, -3, -1.5, -0.5, 0.5, 1.5, 3, 6 N s: within a few
1 N s bisection steps of the vertex). The estimate is, for the LIPM, the midpoint of the
bracket of a coarse sweep (tolerance 8 N s, early stop on; its CSV is ``<out>_locate.csv``);
for the whole body, the committed paper-grid vertex (results/*_polygons.csv) + 0.5 N s.

Every trial is appended to ``<out>.csv`` as it ends; a rerun skips the trials already there
(same fingerprint), so the command resumes and ``--trials`` can be raised later. The report
(stdout) counts trials, near-limit trials, decided early, flips, and the trial time saved
(sum of wall time after the decision over the sum of full-length wall time).

Runs in this process (one core); run it niced on a shared machine.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sweeps.backends import LipmBackend  # noqa: E402
from sweeps.csv_cache import CsvSink, code_version, sweep_fingerprint  # noqa: E402
from sweeps.disturbance_polygon import SweepCase, SweepSpec, impulse_key  # noqa: E402
from sweeps.runner import run_sweep  # noqa: E402

OFFSETS = (-6.0, -3.0, -1.5, -0.5, 0.5, 1.5, 3.0, 6.0)  # [N s] around the vertex estimate
CASES = {
    "p70": SweepCase(name="p70", fraction_left=0.7),
    "p50": SweepCase(name="p50", fraction_left=0.5),
    "p30": SweepCase(name="p30", fraction_left=0.3),
}
# (method, case) pairs in the order they are used; each with every direction of DIRECTIONS
PAIRS = (
    ("proposed", "p70"),
    ("proposed", "p30"),
    ("proposed_dsp", "p30"),
    ("proposed", "p50"),
    ("zmp_mpc_stepping", "p70"),
    ("no_stepping", "p70"),
    ("cpmpc_khadiv", "p70"),  # method 2 lands off F_ref,1 by 5 cm unpushed: never decided
    ("cpmpc_khadiv", "p30"),
)
DIRECTIONS = (0.0, 90.0, 180.0, 270.0)  # [deg]
LOCATE = dict(impulse_low=5.0, impulse_high=150.0, tolerance=8.0)  # [N s]
FIELDS = (
    "fingerprint",
    "backend",
    "method",
    "case",
    "direction_deg",
    "vertex_estimate_Ns",
    "impulse_Ns",
    "survived_full",
    "survived_early",
    "flip",
    "early_stop_time",
    "end_time",
    "wall_full_s",
    "wall_to_decision_s",
    "paired_survived",
    "paired_stop_time",
    "paired_wall_s",
)


def make_backend(name: str):
    if name == "lipm":
        from diagrams.lipm_walking import load_lipm_scenario

        path = ROOT / "examples" / "scenarios" / "dp_lipm.yaml"
        return LipmBackend(scenario=load_lipm_scenario(str(path)))
    from diagrams.walking_scenario import WalkingScenario
    from sweeps.wholebody import WholeBodyBackend

    return WholeBodyBackend(scenario=WalkingScenario())


def lipm_vertices(backend, method: str, case: SweepCase, out: Path) -> dict:
    """{direction: vertex estimate [N s]} from a coarse early-stopped sweep (resumable)."""
    spec = SweepSpec(
        methods=(method,), cases=(case,), directions_deg=DIRECTIONS, early_stop=True, **LOCATE
    )
    outcome = run_sweep(
        backend,
        spec,
        csv_path=out.parent / f"{out.name}_locate.csv",
        executor="serial",
        progress=False,
    )
    found = {}
    for (_, _, d), s in outcome.searches.items():
        lo, hi = s.bracket
        if s.status == "bracketed":
            found[d] = 0.5 * (lo + hi)
    return found


def committed_vertices(method: str, case: SweepCase) -> dict:
    """{direction: vertex + 0.5 N s} of the committed whole-body paper grid."""
    found = {}
    for path in sorted((ROOT / "results").glob("dp_wholebody_3b_full_*_polygons.csv")):
        with path.open(newline="") as f:
            for row in csv.DictReader(f):
                d = float(row["direction_deg"])
                if row["method"] == method and row["case"] == case.name and d in DIRECTIONS:
                    if row["status"] == "bracketed":
                        found[d] = float(row["max_impulse_Ns"]) + 0.5
    return found


def read_done(path: Path, fingerprint: str) -> list[dict]:
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return [r for r in csv.DictReader(f) if r.get("fingerprint") == fingerprint]


def run_one(backend, method, case, d, impulse, paired: bool) -> dict:
    """Full-length trial with the criterion observing (and optionally the early-stopped one)."""
    crit = backend.early_stop_criterion
    snap = backend.snapshot(method, case)
    t0 = time.perf_counter()
    full = backend.run_trial_from(snap, d, impulse, early_stop=crit, observe=True)
    wall_full = time.perf_counter() - t0
    s = full.summary
    row = {
        "survived_full": int(full.survived),
        "survived_early": int(bool(s["early_stop_survived"])),
        "early_stop_time": s["early_stop_time"],
        "end_time": s.get("end_time", math.nan),
        "wall_full_s": f"{wall_full:.4g}",
        "wall_to_decision_s": (
            f"{s['early_stop_wall']:.4g}" if math.isfinite(s["early_stop_time"]) else ""
        ),
    }
    row["flip"] = int(row["survived_full"] != row["survived_early"])
    if paired:
        t0 = time.perf_counter()
        early = backend.run_trial_from(snap, d, impulse, early_stop=crit)
        row["paired_wall_s"] = f"{time.perf_counter() - t0:.4g}"
        row["paired_survived"] = int(early.survived)
        row["paired_stop_time"] = early.summary["early_stop_time"]
    return row


def report(rows: list[dict], backend_name: str) -> None:
    n = len(rows)
    if n == 0:
        print(f"{backend_name}: no trials yet")
        return
    decided = [r for r in rows if r["early_stop_time"] not in ("", "nan")]
    flips = [r for r in rows if r["flip"] == "1"]
    wall_full = sum(float(r["wall_full_s"]) for r in rows)
    saved = sum(float(r["wall_full_s"]) - float(r["wall_to_decision_s"]) for r in decided)
    survived = sum(r["survived_full"] == "1" for r in rows)
    paired = [r for r in rows if r.get("paired_survived") not in ("", None)]
    paired_bad = [
        r
        for r in paired
        if r["paired_survived"] != r["survived_early"]
        or (r["paired_stop_time"] != r["early_stop_time"])
    ]
    print(
        f"{backend_name}: {n} near-limit trials ({survived} survived full length), "
        f"{len(decided)} decided recovered early, {len(flips)} flips"
    )
    print(
        f"  trial wall time: {wall_full:.0f} s full length, {saved:.0f} s after the decisions "
        f"= {100 * saved / wall_full:.1f} % saved"
    )
    surv_wall = sum(float(r["wall_full_s"]) for r in rows if r["survived_full"] == "1")
    if surv_wall > 0:
        print(f"  of the survived trials' wall time: {100 * saved / surv_wall:.1f} % saved")
    if decided:
        sim_saved = [float(r["end_time"]) - float(r["early_stop_time"]) for r in decided]
        mean = sum(sim_saved) / len(sim_saved)
        print(f"  simulated time saved per decided trial: mean {mean:.2f} s")
    if paired:
        print(f"  paired early-stopped runs: {len(paired)}, {len(paired_bad)} differ")
    for r in flips:
        print(f"  flip: {r['method']} {r['case']} {r['direction_deg']} deg {r['impulse_Ns']} N s")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--backend", choices=("lipm", "wholebody"), required=True)
    p.add_argument("--trials", type=int, default=200, help="near-limit trials in total (>= 1)")
    p.add_argument("--out", type=Path, default=None, help="CSV stem (default out/early_stop_B)")
    p.add_argument("--paired", action="store_true", help="also run each trial early-stopped")
    p.add_argument("--report", action="store_true", help="only print the report of the CSV")
    p.add_argument(
        "--fingerprint",
        default=None,
        help="with --report: the rows of this code fingerprint (default: the current code's)",
    )
    args = p.parse_args(argv)
    if args.trials < 1:
        p.error(f"--trials = {args.trials}: must be >= 1")
    out = args.out or ROOT / "out" / f"early_stop_{args.backend}"
    out.parent.mkdir(parents=True, exist_ok=True)
    backend = make_backend(args.backend)
    crit = backend.early_stop_criterion
    fingerprint = sweep_fingerprint(backend, early_stop=crit)
    path = out.with_suffix(".csv")
    if args.fingerprint is not None and not args.report:
        p.error("--fingerprint: only with --report (new trials run on the current code)")
    rows = read_done(path, args.fingerprint or fingerprint)
    if args.report:
        report(rows, args.backend)
        return 0
    done = {
        (r["method"], r["case"], impulse_key(float(r["direction_deg"])), r["impulse_Ns"])
        for r in rows
    }
    sink = CsvSink(path, FIELDS)
    print(f"code {code_version()[:10]}, fingerprint {fingerprint}, {len(rows)} trials in {path}")
    try:
        for method, case_name in PAIRS:
            if len(rows) >= args.trials:
                break
            case = CASES[case_name]
            if args.backend == "lipm":
                vertices = lipm_vertices(backend, method, case, out)
            else:
                vertices = committed_vertices(method, case)
            # nearest the vertex first, every direction, so that a partial run is spread
            for off, d in ((o, d) for o in sorted(OFFSETS, key=abs) for d in DIRECTIONS):
                if d not in vertices:
                    continue
                if len(rows) >= args.trials:
                    break
                impulse = round(vertices[d] + off, 6)
                key = (method, case_name, impulse_key(d), repr(impulse))
                if impulse <= 0 or key in done:
                    continue
                row = run_one(backend, method, case, d, impulse, args.paired)
                row.update(
                    fingerprint=fingerprint,
                    backend=args.backend,
                    method=method,
                    case=case_name,
                    direction_deg=repr(d),
                    vertex_estimate_Ns=f"{vertices[d]:.6g}",
                    impulse_Ns=repr(impulse),
                )
                sink.write(row)
                rows.append({k: str(v) for k, v in row.items()})
                done.add(key)
                print(
                    f"  {len(rows):4d} {method} {case_name} {d:5.0f} deg {impulse:7.2f} N s: "
                    f"full {row['survived_full']}, early {row['survived_early']} "
                    f"(stop t = {row['early_stop_time']}), {row['wall_full_s']} s",
                    flush=True,
                )
    finally:
        sink.close()
    report(rows, args.backend)
    return 0


if __name__ == "__main__":
    sys.exit(main())
