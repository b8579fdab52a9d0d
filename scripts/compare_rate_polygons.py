"""Compare disturbance polygons swept at two rates, trial for trial.

    .venv/bin/python scripts/compare_rate_polygons.py            # every committed pair
    .venv/bin/python scripts/compare_rate_polygons.py A.csv:B.csv ...

A pair is two trial CSVs of `examples/disturbance_polygon.py` with the same methods, cases and
directions, swept at two settings (by default every ``results/rates_wholebody_quick_*_2ms.csv``
with its ``_0p5ms`` partner: the 2 ms default against the paper's 0.5 ms). For each (method,
case) the script prints the vertices [N s] at both, the areas [(N s)^2], how many trials both
sweeps ran at the same impulse and how many of those had the same outcome, and the largest
vertex difference against the bisection step (the larger bracket of the two sweeps). Each
sweep is read with `make_results_md.read_sweep`, which checks it against its own polygons.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from scripts.make_results_md import RESULTS, read_sweep  # noqa: E402


def default_pairs(results_dir: Path = RESULTS) -> list[tuple[Path, Path]]:
    """Each committed ``rates_wholebody_quick_*_2ms.csv`` with its ``_0p5ms`` partner."""
    pairs = []
    for fast in sorted(results_dir.glob("rates_wholebody_quick_*_2ms.csv")):
        slow = fast.with_name(fast.name.replace("_2ms.csv", "_0p5ms.csv"))
        if slow.is_file():
            pairs.append((fast, slow))
    return pairs


def outcomes(path: Path) -> dict:
    """(method, case, direction, impulse) -> survived, of the finished trials."""
    with path.open(newline="") as f:
        return {
            (r["method"], r["case"], float(r["direction_deg"]), float(r["impulse_Ns"])): r[
                "survived"
            ]
            for r in csv.DictReader(f)
            if r.get("survived") in ("0", "1")
        }


def compare(fast: Path, slow: Path) -> list[list[str]]:
    """Table rows (see the module docstring) of one pair."""
    return rows_of(fast, slow, read_sweep(fast), read_sweep(slow))


def rows_of(fast: Path, slow: Path, a, b) -> list[list[str]]:
    """`compare` on the pair's sweeps ``a``, ``b`` already read from ``fast``, ``slow``."""
    if (a.methods, a.cases, a.directions) != (b.methods, b.cases, b.directions):
        raise ValueError(
            f"{fast.name} and {slow.name} sweep different methods, cases or directions"
        )
    oa, ob = outcomes(fast), outcomes(slow)
    step = max(a.bracket, b.bracket)
    rows = []
    for m in a.methods:
        for c in a.cases:
            shared = [k for k in oa if k[:2] == (m, c) and k in ob]
            same = sum(oa[k] == ob[k] for k in shared)
            diff = max(
                abs(a.vertices[(m, c, d)].survived - b.vertices[(m, c, d)].survived)
                for d in a.directions
            )
            rows.append(
                [
                    m,
                    c,
                    " / ".join(f"{a.vertices[(m, c, d)].survived:g}" for d in a.directions),
                    " / ".join(f"{b.vertices[(m, c, d)].survived:g}" for d in b.directions),
                    f"{a.areas[(m, c)]:.0f}",
                    f"{b.areas[(m, c)]:.0f}",
                    f"{len(shared)} of {sum(k[:2] == (m, c) for k in oa)} / "
                    f"{sum(k[:2] == (m, c) for k in ob)}",
                    f"{same} of {len(shared)}",
                    f"{diff:g} (step {step:g})" if math.isfinite(step) else f"{diff:g}",
                ]
            )
    return rows


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "pairs", nargs="*", help="FAST.csv:SLOW.csv (default: every committed pair)"
    )
    args = parser.parse_args(argv)
    pairs = []
    for text in args.pairs:
        fast, sep, slow = text.partition(":")
        if not sep:
            parser.error(f"{text!r}: a pair is FAST.csv:SLOW.csv")
        pairs.append((Path(fast), Path(slow)))
    first, second = ("first", "second") if pairs else ("2 ms", "0.5 ms")
    pairs = pairs or default_pairs()
    if not pairs:
        parser.error(f"no rates_wholebody_quick_*_2ms.csv with a _0p5ms partner in {RESULTS}")
    header = [
        "method",
        "case",
        f"vertices at {first} (0 / 90 / 180 / 270 deg) [N s]",
        f"vertices at {second} [N s]",
        f"area at {first}",
        f"area at {second}",
        f"trials at the same impulse (of {first} / {second})",
        "same outcome",
        "largest vertex difference [N s]",
    ]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    notes = []
    for fast, slow in pairs:
        a, b = read_sweep(fast), read_sweep(slow)
        for row in rows_of(fast, slow, a, b):
            print("| " + " | ".join(row) + " |")
        notes.append(
            f"- {first}: {fast.name} ({a.trials} trials, {a.trial_time_s:.0f} s of trial time); "
            f"{second}: {slow.name} ({b.trials} trials, {b.trial_time_s:.0f} s)"
        )
    print()
    print("\n".join(notes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
