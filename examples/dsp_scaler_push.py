"""The paper's Fig. 4(a): 225 N in -x for 0.2 s at SSP 5 with only 30 % of the swing left, run
with and without the DSP scaler (eq. 8).

    python examples/dsp_scaler_push.py [--scenario path.yaml] [--scenario-text YAML]
                                       [--out dir] [--force N]

For each run writes <out>/dsp_scaler_push_{with,without}_scaler.{html,png,npz} (the PNG in the
paper's layout, x and y side by side) and prints whether the robot stayed up, the landings
after the push (measured x, y) with the MPC's dF_1 (x, y), the range of dF_1, and for eq. (8)
the largest |F_opt - F_fix| in the frozen window (x, y), the largest s and the shortest
T_dsp commanded and walked.
"""

import argparse
import copy
from pathlib import Path

from diagrams.methods import Proposed, ProposedDsp
from diagrams.walking_report import push_report_lines, run_walking, scaler_report_line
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
        print(f"DSP scaler {'on ' if enabled else 'off'}: {outcome}")
        for line in push_report_lines(log, summary["landings"], push.start_time):
            print(line)
        print(scaler_report_line(log, push.start_time, base.gait.t_dsp))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
