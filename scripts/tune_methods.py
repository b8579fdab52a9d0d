"""The comparison methods' free parameters, chosen by one rule (docs/decisions.md,
"Comparison methods", "One tuning rule").

    python scripts/tune_methods.py                  # the grid below, 2 processes
    python scripts/tune_methods.py --methods cp_feedback_khadiv --workers 1

Rule, for every method alike: over the small grid of its free parameters (``GRID``; what the
paper's text fixes stays: the stepping weights 1:5:1000 of [24] and 500:1:1000 of eq. (7), the
ZMP-MPC's published alpha and gamma), keep the points that pass the walk criterion
(``sweeps.walk_criterion``) on the LIPM, screened at the quick directions 0/90/180/270 deg with
the early stop on (``SCREEN``); of those, the chosen point has the largest disturbance-polygon
area of the quick setting at the first case (SSP 5, 70 % left: 4 directions, bisection to 10 N s
from 5-125 N s, early stop on) on the LIPM scenario of the sweeps
(``examples/scenarios/dp_lipm.yaml``). A tie keeps the published value. The chosen values are the
defaults of the blocks each method alone uses (``systems/cp_feedback.py``,
``systems/zmp_mpc.py``); ``tests/test_walk_criterion.py`` checks the full criterion (12
directions) on the LIPM and the whole body.

Every point's result goes to ``<out>/<method>_<label>.json`` and its polygon's trials to a CSV
beside it, so a rerun prints the table without simulating again. Prints one row per point
(method, parameter, value, LIPM area, criterion pass, published value) and the chosen value per
method.
"""

import argparse
import concurrent.futures
import json
import logging
import sys
from pathlib import Path

from diagrams.lipm_walking import load_lipm_scenario
from sweeps.backends import LipmBackend
from sweeps.disturbance_polygon import SweepSpec
from sweeps.runner import run_sweep
from sweeps.walk_criterion import PUSH_CASE, WalkCriterion, check_walk

SCENARIO = Path(__file__).resolve().parent.parent / "examples" / "scenarios" / "dp_lipm.yaml"
QUICK_DIRECTIONS = (0.0, 90.0, 180.0, 270.0)
SCREEN = WalkCriterion(directions_deg=QUICK_DIRECTIONS, early_stop=True)


def _gain(k) -> str:
    kx, ky = (k, k) if isinstance(k, float) else k
    return f"cp_feedback: {{gain_x: {kx}, gain_y: {ky}}}"


# method -> (parameter, published value, [(label, YAML overrides of the LIPM scenario)]);
# the first point of each grid is the project's current default
GRID = {
    "cp_feedback_khadiv": (
        "cp_feedback.gain_x, gain_y (K) [-]",
        "1.4 / 1.3",
        [("1.4/1.3", _gain((1.4, 1.3))), ("1.8", _gain(1.8)), ("2.2", _gain(2.2))],
    ),
    "zmp_mpc_stepping": (
        "zmp_mpc.w_step (dF weight w_f) [1/m^2]",
        "none (no dF in the TOCABI Wieber MPC)",
        [("1", "zmp_mpc: {w_step: 1.0}"), ("100", "zmp_mpc: {w_step: 100.0}")],
    ),
    "cpmpc_khadiv": ("none (F_nom, b_nom from the plan; 1:5:1000 fixed)", "-", [("-", "")]),
    "proposed": (
        "mpc.w_step (dF weight w_f) [1/m^2]",
        "0.001 (kw2024)",
        [("100", "mpc: {w_step: 100.0}"), ("0.01", "mpc: {w_step: 0.01}")],
    ),
}


def quick_spec(method: str) -> SweepSpec:
    """The score's sweep: quick setting, first case, early stop on."""
    return SweepSpec(
        methods=(method,),
        cases=(PUSH_CASE,),
        directions_deg=QUICK_DIRECTIONS,
        impulse_low=5.0,
        impulse_high=125.0,
        tolerance=10.0,
        early_stop=True,
    )


def evaluate(method: str, label: str, overrides: str, out: str) -> dict:
    """One grid point: the screened walk criterion and the quick area on the LIPM."""
    logging.getLogger("systems").setLevel(logging.ERROR)
    stem = Path(out) / f"{method}_{label.replace('/', '-')}"
    cached = stem.with_suffix(".json")
    if cached.is_file():
        return json.loads(cached.read_text())
    backend = LipmBackend(scenario=load_lipm_scenario(str(SCENARIO), overrides=overrides or None))
    check = check_walk(backend, method, SCREEN)
    outcome = run_sweep(
        backend,
        quick_spec(method),
        csv_path=stem.with_suffix(".csv"),
        executor="serial",
        progress=False,
    )
    row = {
        "method": method,
        "label": label,
        "overrides": overrides,
        "passed": check.passed,
        "check": str(check),
        "area": outcome.areas()[(method, PUSH_CASE.name)],
    }
    cached.write_text(json.dumps(row))
    return row


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--methods", help=f"comma list from {list(GRID)}")
    p.add_argument("--workers", type=int, default=2, help="processes (>= 1)")
    p.add_argument("--out", type=Path, default=Path("out") / "tune_methods")
    args = p.parse_args(argv)
    methods = [m.strip() for m in args.methods.split(",")] if args.methods else list(GRID)
    unknown = [m for m in methods if m not in GRID]
    if unknown:
        p.error(f"--methods: unknown {unknown}; known: {list(GRID)}")
    if args.workers < 1:
        p.error(f"--workers = {args.workers}: must be >= 1")
    args.out.mkdir(parents=True, exist_ok=True)
    jobs = [(m, label, text) for m in methods for label, text in GRID[m][2]]
    with concurrent.futures.ProcessPoolExecutor(args.workers) as pool:
        futures = [pool.submit(evaluate, m, label, text, str(args.out)) for m, label, text in jobs]
        rows = [f.result() for f in futures]
    print(
        "method              parameter                                  value     LIPM area  "
        "criterion  published"
    )
    for m in methods:
        param, published, _ = GRID[m]
        mine = [r for r in rows if r["method"] == m]
        for r in mine:
            print(
                f"{m:19s} {param:42s} {r['label']:8s} {r['area']:10.0f}  "
                f"{'pass' if r['passed'] else 'FAIL':9s}  {published}"
            )
        passing = [r for r in mine if r["passed"]]
        if not passing:
            print(f"  {m}: no point passes the walk criterion")
            continue
        best = max(passing, key=lambda r: r["area"])  # max keeps the first (default) on a tie
        print(f"  {m}: chosen {best['label']} ({best['area']:.0f} (N s)^2)")
    for r in rows:
        print(f"  {r['check']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
