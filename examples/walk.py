"""TOCABI walks where it is told: a target velocity in, footholds from the footstep planner.

    python examples/walk.py [--vx M_PER_S] [--vy M_PER_S] [--yaw-rate RAD_PER_S] [--steps N]
                            [--scenario path.yaml] [--scenario-text YAML] [--out dir]

``--vx`` (forward) and ``--vy`` (to the left) [m/s], in the body's axes, and ``--yaw-rate``
(to the left) [rad/s] set the footstep planner's target velocity (``gait.velocity_x``,
``velocity_y``, ``yaw_rate``): each step of 0.9 s moves the body by v * 0.9 s and turns it
by yaw_rate * 0.9 s, so ``--vx 0.111`` is 0.1 m per step and ``--yaw-rate 0.111`` 0.1 rad.
The planner refuses a velocity beyond TOCABI's step limits with the allowed range.
Writes <out>/walk.html (Meshcat recording), .png (x and y in the paper's layout) and .npz
(every logged signal); prints whether the robot stayed up, how well each foot landed on the
stepping controller's F_des (position and yaw), and where the walk ended against the plan.
"""

import argparse
from pathlib import Path

import models
from diagrams.walking_report import landing_line, run_walking, walk_end
from diagrams.walking_scenario import load_walking_scenario
from systems.footstep_planner import plan_footsteps

DEFAULT_SCENARIO = Path(__file__).parent / "scenarios" / "walk.yaml"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vx", type=float, default=None, help="forward velocity [m/s]")
    parser.add_argument("--vy", type=float, default=None, help="velocity to the left [m/s]")
    parser.add_argument("--yaw-rate", type=float, default=None, help="turn to the left [rad/s]")
    parser.add_argument("--steps", type=int, default=None, help="number of steps (SSPs)")
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--scenario-text", default=None, help="YAML overrides of the scenario")
    parser.add_argument("--out", type=Path, default=None, help="output directory")
    args = parser.parse_args(argv)

    try:
        scenario = load_walking_scenario(args.scenario, overrides=args.scenario_text)
        velocity = (("velocity_x", args.vx), ("velocity_y", args.vy), ("yaw_rate", args.yaw_rate))
        for field, value in velocity:
            if value is not None:
                setattr(scenario.gait, field, value)
        if args.steps is not None:
            scenario.gait.n_steps = args.steps
        scenario.validate(joint_names=models.ACTUATED_JOINT_NAMES)
    except ValueError as error:  # a bad field or a velocity beyond the limits: exit 2
        parser.error(str(error))
    if args.out is not None:
        scenario.output_dir = str(args.out)
    outcome, log, summary, paths = run_walking(scenario)
    for path in paths.values():
        if path is not None:
            print(f"wrote {path}")
    print(outcome)
    print(landing_line(summary))
    end = walk_end(log, plan_footsteps(scenario.gait))
    (x, y), (px, py) = end["position"], end["planned_position"]
    print(
        f"end: x {x:.3f} m, y {y:.3f} m, yaw {end['yaw']:.4f} rad; planned x {px:.3f} m, "
        f"y {py:.3f} m, yaw {end['planned_yaw']:.4f} rad; {1e3 * end['position_error']:.1f} mm "
        "off the plan"
    )
    return 0 if outcome.survived else 1


if __name__ == "__main__":
    raise SystemExit(main())
