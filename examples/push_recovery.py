"""The paper's Fig. 3(a) on the whole robot: walking in place, TOCABI is pushed 225 N in -x for
0.2 s at SSP 5 (left support, 70 % of the swing left) and recovers by stepping back.

    python examples/push_recovery.py [--scenario path.yaml] [--scenario-text YAML]
                                     [--out dir] [--force N] [--no-stepping]

Writes <out>/push_recovery.html (Meshcat recording with the CoM, measured CP, desired and
measured ZMP, planned and adjusted footsteps and the push arrow), .png (the paper's layout, x and
y side by side: reference ZMP, desired ZMP, dF_1 and CP error; F_opt and F_fix; feet with the
optimised step time; SSP flag, T_dsp and s) and .npz (every logged signal), and prints whether
the robot stayed up, the first landings after the push (measured x, y) with the MPC's dF_1
(x, y) and the range of dF_1 after the push. --no-stepping runs the floor
of the comparison: fixed footsteps, the MPC's ZMP only (the same as --scenario-text
'method: no_stepping'); --scenario-text changes any field of the scenario. A scenario with
``pushes: []`` walks without a push (and says so); --force then has nothing to scale and is
refused.
"""

import argparse
from pathlib import Path

from diagrams.methods import NoStepping
from diagrams.walking_report import push_report_lines, run_walking
from diagrams.walking_scenario import load_walking_scenario

DEFAULT_SCENARIO = Path(__file__).parent / "scenarios" / "push_recovery.yaml"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--scenario-text", default=None, help="YAML overrides of the scenario")
    parser.add_argument("--out", type=Path, default=None, help="output directory")
    parser.add_argument("--force", type=float, default=None, help="push magnitude [N]")
    parser.add_argument("--no-stepping", action="store_true", help="fixed footsteps")
    args = parser.parse_args(argv)

    try:
        scenario = load_walking_scenario(args.scenario, overrides=args.scenario_text)
    except ValueError as error:  # a bad field: one line naming it, exit 2
        parser.error(str(error))
    if args.out is not None:
        scenario.output_dir = str(args.out)
    if args.force is not None:
        if not scenario.pushes:
            parser.error(f"--force: {args.scenario} has no push to scale (pushes: [])")
        for push in scenario.pushes:
            push.magnitude = args.force
    if args.no_stepping:
        scenario.name += "_no_stepping"
        scenario.method = NoStepping()
    pushes = scenario.resolved_pushes()
    if not pushes:
        print(f"{args.scenario}: no push (pushes: []): walking in place without one")
    push = pushes[0] if pushes else None
    window = None if push is None else (push.start_time - 1.5, push.start_time + 3.5)
    outcome, log, summary, paths = run_walking(scenario, window=window)
    for path in paths.values():
        if path is not None:
            print(f"wrote {path}")
    if push is None:
        print(f"no push: {outcome}")
        return 0 if outcome.survived else 1
    print(
        f"push {push.magnitude:g} N at {push.direction_deg:g} deg for {push.duration:g} s "
        f"({push.impulse():g} N s) from t = {push.start_time:.2f} s: {outcome}"
    )
    for line in push_report_lines(log, summary["landings"], push.start_time):
        print(line)
    return 0 if outcome.survived else 1


if __name__ == "__main__":
    raise SystemExit(main())
