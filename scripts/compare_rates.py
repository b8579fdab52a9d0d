"""Whole-body runs at two rate settings side by side: the evidence for the default rates.

    python scripts/compare_rates.py [--out out/rates] [--settings 0.0005:0.0005 0.001:0.001]
                                    [--runs walk fig3a fig4a] [--jobs 2]

Each setting is plant_config.time_step : control_period [s], optionally : the update period
of the pattern generator, the stepping controller and the DSP scaler [s] (default: their
scenario values, 2 ms; e.g. 0.004:0.004:0.004 for everything at 4 ms). For each one it runs, without
recording, the 14-step walk in place (examples/scenarios/walk_in_place.yaml), the Fig. 3(a)
push (push_recovery.yaml) and the Fig. 4(a) push with and without the DSP scaler
(dsp_scaler_push.yaml), and prints one markdown table: survival, the largest landing error of
the walk, the landings x, y of SSPs 5-7 after the Fig. 3(a) push, the shortest T_dsp after the
Fig. 4(a) push, and the CPU time of each run. The rows go to <out>/rates.json as well. Every
setting logs at LOG_PERIOD (the measured landings come from the log).
"""

from __future__ import annotations

import argparse
import copy
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

SCENARIOS = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
RUNS = ("walk", "fig3a", "fig4a")
# one log period for every setting (a whole number of 0.5, 1 and 2 ms): the measured landings
# are read from the log, so every setting is measured at the same resolution [s]
LOG_PERIOD = 0.004


def _scenario(
    run: str,
    plant_step: float,
    control_period: float,
    with_scaler: bool = True,
    block_period: float | None = None,
):
    from diagrams.methods import Proposed, ProposedDsp
    from diagrams.walking_scenario import load_walking_scenario

    file = {"walk": "walk_in_place", "fig3a": "push_recovery", "fig4a": "dsp_scaler_push"}[run]
    s = load_walking_scenario(SCENARIOS / f"{file}.yaml")
    s.plant_config.time_step = plant_step
    s.control_period = control_period
    s.recording.enabled = False
    s.log_period = LOG_PERIOD
    if block_period is not None:
        for block in (s.pattern, s.stepping, s.dsp_scaler):
            block.update_period = block_period
    if run == "fig4a":
        s.method = ProposedDsp() if with_scaler else Proposed()
    s.validate()
    return s


def run_one(job: tuple) -> dict:
    """One (run, plant step, control period, scaler) job: the numbers of its table row."""
    from diagrams.walking import build_walking_simulation, simulate_walking
    from diagrams.walking_report import measured_feet, save_log, summarise

    run, (plant_step, control_period, block_period), with_scaler, out = job
    scenario = _scenario(run, plant_step, control_period, with_scaler, block_period)
    start = time.process_time()
    sim = build_walking_simulation(scenario=copy.deepcopy(scenario))
    outcome, log, _ = simulate_walking(sim)
    cpu = time.process_time() - start
    summary = summarise(log, measured_feet(log))
    tag = f"{run}{'' if with_scaler else '_noscaler'}_{1e3 * plant_step:g}_{1e3 * control_period:g}"
    if block_period is not None:
        tag += f"_{1e3 * block_period:g}"
    save_log(Path(out) / f"{tag}.npz", log)
    row = {
        "run": run + ("" if run != "fig4a" else (" scaler on" if with_scaler else " scaler off")),
        "plant_step": plant_step,
        "control_period": control_period,
        "block_period": block_period,
        "survived": bool(outcome.survived),
        "outcome": str(outcome),
        "cpu_s": cpu,
        "sim_s": float(outcome.end_time),
        "max_landing_error_mm": 1e3 * float(summary["max_landing_error"]),
        "landings": [
            [r["ssp"], float(r["measured"][0]), float(r["measured"][1])]
            for r in summary["landings"]
            if 5 <= r["ssp"] <= 7
        ],
    }
    if run == "fig4a":
        after = log["time"] >= summary["push"][0] if summary["push"] else log["time"] >= 0
        row["min_dsp_after_push_s"] = float(np.min(log["dsp_time"][after, 0]))
    return row


def table(rows: list[dict]) -> str:
    lines = [
        "| run | plant step / control period [/ block period] [ms] | outcome "
        "| largest landing error [mm] | SSP 5-7 landings x, y [m] "
        "| shortest T_dsp after the push [s] | CPU [s] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        rate = f"{1e3 * r['plant_step']:g} / {1e3 * r['control_period']:g}"
        if r.get("block_period") is not None:
            rate += f" / {1e3 * r['block_period']:g}"
        lands = "; ".join(f"{x:+.3f}, {y:+.3f}" for _, x, y in r["landings"])
        dsp = f"{r['min_dsp_after_push_s']:.3f}" if "min_dsp_after_push_s" in r else "-"
        lines.append(
            f"| {r['run']} | {rate} "
            f"| {r['outcome']} | {r['max_landing_error_mm']:.2f} | {lands or '-'} | {dsp} "
            f"| {r['cpu_s']:.0f} |"
        )
    return "\n".join(lines)


def parse_setting(text: str) -> tuple[float, float, float | None]:
    try:
        values = [float(v) for v in text.split(":")]
        if len(values) not in (2, 3):
            raise ValueError
    except ValueError:
        msg = f"{text!r}: must be <plant step>:<control period>[:<block period>] [s]"
        raise argparse.ArgumentTypeError(msg) from None
    return values[0], values[1], values[2] if len(values) == 3 else None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out") / "rates")
    parser.add_argument(
        "--settings",
        type=parse_setting,
        nargs="+",
        default=[(0.0005, 0.0005, None), (0.001, 0.001, None)],
        help="plant_step:control_period[:block_period] [s]",
    )
    parser.add_argument("--runs", nargs="+", choices=RUNS, default=list(RUNS))
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (>= 1)")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error("--jobs must be >= 1")
    jobs = []
    for setting in args.settings:
        for run in args.runs:
            for scaler in (True, False) if run == "fig4a" else (True,):
                jobs.append((run, setting, scaler, str(args.out)))
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(run_one, jobs))
    rows.sort(
        key=lambda r: (r["run"], r["plant_step"], r["control_period"], r["block_period"] or 0)
    )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "rates.json").write_text(json.dumps(rows, indent=1))
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
