"""TOCABI walks in place: 14 steps of 0.9 s (0.6 s SSP + 0.3 s DSP), the paper's Fig. 1 loop.

    python examples/walk_in_place.py [--scenario path.yaml] [--scenario-text YAML]
                                     [--out dir] [--steps N] [--method NAME]

Writes <out>/walk_in_place.html (Meshcat recording: robot, CoM, measured CP, desired and
measured ZMP, planned and adjusted footsteps), .png (the paper's plot layout) and .npz (every
logged signal), and prints whether the robot stayed up and how well each foot landed.
``--method NAME`` walks with one of the comparison methods of Sec. VI-B instead (the same as
``--scenario-text 'method: NAME'``); ``--scenario-text`` changes any field of the scenario.
"""

import argparse
from pathlib import Path

from diagrams.methods import METHODS, apply_method
from diagrams.walking_report import landing_line, run_walking
from diagrams.walking_scenario import load_walking_scenario

DEFAULT_SCENARIO = Path(__file__).parent / "scenarios" / "walk_in_place.yaml"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--scenario-text", default=None, help="YAML overrides of the scenario")
    parser.add_argument("--out", type=Path, default=None, help="output directory")
    parser.add_argument("--steps", type=int, default=None, help="number of steps (SSPs)")
    parser.add_argument("--method", choices=METHODS, default=None, help="comparison method")
    args = parser.parse_args(argv)

    try:
        scenario = load_walking_scenario(args.scenario, overrides=args.scenario_text)
    except ValueError as error:  # a bad field: one line naming it, exit 2
        parser.error(str(error))
    if args.out is not None:
        scenario.output_dir = str(args.out)
    if args.steps is not None:
        scenario.gait.n_steps = args.steps
    if args.method is not None:
        scenario = apply_method(scenario, args.method)
        scenario.name = f"{scenario.name}_{args.method}"
    elif args.scenario_text and "method" in args.scenario_text:
        scenario.name = f"{scenario.name}_{scenario.method.name}"
    outcome, _, summary, paths = run_walking(scenario)
    for path in paths.values():
        if path is not None:
            print(f"wrote {path}")
    print(outcome)
    print(landing_line(summary))
    return 0 if outcome.survived else 1


if __name__ == "__main__":
    raise SystemExit(main())
