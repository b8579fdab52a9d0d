"""The paper's Fig. 4(a): 225 N in -x for 0.2 s at SSP 5 with only 30 % of the swing left, run
with and without the DSP scaler (eq. 8).

    python examples/dsp_scaler_push.py [--scenario path.yaml] [--scenario-text YAML]
                                       [--out dir] [--force N]

For each run writes <out>/dsp_scaler_push_{with,without}_scaler.{html,png,npz} and prints the
shortest T_dsp used after the push and whether the robot stayed up.
"""

import argparse
import copy
from pathlib import Path

from diagrams.methods import Proposed, ProposedDsp
from diagrams.walking_report import run_walking
from diagrams.walking_scenario import load_walking_scenario

DEFAULT_SCENARIO = Path(__file__).parent / "scenarios" / "dsp_scaler_push.yaml"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--scenario-text", default=None, help="YAML overrides of the scenario")
    parser.add_argument("--out", type=Path, default=None, help="output directory")
    parser.add_argument("--force", type=float, default=None, help="push magnitude [N]")
    args = parser.parse_args(argv)

    try:
        base = load_walking_scenario(args.scenario, overrides=args.scenario_text)
    except ValueError as error:  # a bad field: one line naming it, exit 2
        parser.error(str(error))
    if args.out is not None:
        base.output_dir = str(args.out)
    if args.force is not None:
        for push in base.pushes:
            push.magnitude = args.force
    push = base.resolved_pushes()[0]
    window = (push.start_time - 1.5, push.start_time + 3.0)
    for enabled in (True, False):
        scenario = copy.deepcopy(base)
        scenario.method = ProposedDsp() if enabled else Proposed()
        scenario.name = f"{base.name}_{'with' if enabled else 'without'}_scaler"
        outcome, log, summary, paths = run_walking(scenario, window=window)
        for path in paths.values():
            if path is not None:
                print(f"wrote {path}")
        after = log["time"] >= push.start_time
        t_dsp = float(log["dsp_time"][after, 0].min()) if after.any() else float("nan")
        print(
            f"DSP scaler {'on ' if enabled else 'off'}: shortest T_dsp after the push "
            f"{t_dsp:.3f} s (nominal {base.gait.t_dsp:g} s, largest s "
            f"{summary['max_dsp_scale']:.2f}); {outcome}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
