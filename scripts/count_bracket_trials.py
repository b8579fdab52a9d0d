"""Trials of plain bisection against neighbour brackets, replayed on measured vertices.

    .venv/bin/python scripts/count_bracket_trials.py                        # results/, paper grid
    .venv/bin/python scripts/count_bracket_trials.py --setting quick FILE   # e.g. a LIPM sweep

Each (method, case) polygon CSV row (``*_polygons.csv``: method, case, direction_deg,
max_impulse_Ns, status) gives a survival threshold of vertex + half a tolerance (survival
assumed monotone in the impulse); the script runs both searches of the sweep on that
threshold (no simulation) and prints the trials each needs and the largest vertex difference.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sweeps.disturbance_polygon import PAPER_DIRECTIONS_DEG, SweepCase, SweepSpec  # noqa: E402
from sweeps.runner import SimulatorBackend, TrialResult, run_sweep  # noqa: E402

SETTINGS = {  # as examples/disturbance_polygon.py
    "quick": dict(directions=(0.0, 90.0, 180.0, 270.0), tolerance=10.0, low=5.0, high=125.0),
    "full": dict(directions=PAPER_DIRECTIONS_DEG, tolerance=1.0, low=5.0, high=150.0),
}


class TableBackend(SimulatorBackend):
    """Survives iff impulse <= threshold[(method, case name, direction)]."""

    name = "table"

    def __init__(self, *, thresholds: dict):
        super().__init__()
        self.thresholds = thresholds

    def cache_key(self) -> str:
        return "table"

    def prepare_case(self, method, case):
        return (method, case.name)

    def run_trial_from(self, snapshot, direction_deg, impulse, *, early_stop=None):
        method, case = snapshot
        return TrialResult(
            survived=impulse <= self.thresholds[(method, case, float(direction_deg))]
        )


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("files", nargs="*", type=Path, help="*_polygons.csv (default: results/)")
    p.add_argument("--setting", choices=sorted(SETTINGS), default="full")
    p.add_argument("--margin", type=float, default=0.1, help="SweepSpec.bracket_margin [-]")
    args = p.parse_args(argv)
    files = args.files or sorted((ROOT / "results").glob("*_polygons.csv"))
    setting = SETTINGS[args.setting]
    thresholds = {}
    for path in files:
        with path.open(newline="") as f:
            for r in csv.DictReader(f):
                if r["status"] == "bracketed":
                    key = (r["method"], r["case"], float(r["direction_deg"]))
                    thresholds[key] = float(r["max_impulse_Ns"]) + 0.5 * setting["tolerance"]
    backend = TableBackend(thresholds=thresholds)
    total_plain = total_bracket = 0
    worst = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for method, case in sorted({(m, c) for m, c, _ in thresholds}):
            if not all((method, case, d) in thresholds for d in setting["directions"]):
                continue
            spec = SweepSpec(
                methods=(method,),
                cases=(SweepCase(name=case),),
                directions_deg=setting["directions"],
                impulse_low=setting["low"],
                impulse_high=setting["high"],
                tolerance=setting["tolerance"],
                bracket_margin=args.margin,
            )
            out = {}
            for brackets in (False, True):
                out[brackets] = run_sweep(
                    backend,
                    dataclasses.replace(spec, neighbour_brackets=brackets),
                    csv_path=Path(tmp) / f"{method}_{case}_{brackets}.csv",
                    executor="serial",
                    progress=False,
                )
            diff = max(
                abs(out[True].searches[k].result - s.result) for k, s in out[False].searches.items()
            )
            worst = max(worst, diff)
            n_plain, n_bracket = out[False].trials_run, out[True].trials_run
            total_plain += n_plain
            total_bracket += n_bracket
            print(f"  {method:18s} {case:12s} plain {n_plain:4d}  brackets {n_bracket:4d}")
    if total_plain == 0:
        print("no complete polygon for this setting")
        return 1
    saved = 100.0 * (1.0 - total_bracket / total_plain)
    print(
        f"{args.setting} setting, margin {args.margin:g}: plain {total_plain} trials, neighbour "
        f"brackets {total_bracket} ({saved:.1f} % saved); largest vertex difference {worst:.3g} N s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
