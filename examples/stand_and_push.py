"""Stand TOCABI in the walking-ready pose, push its pelvis, record the run.

    python examples/stand_and_push.py [--scenario path.yaml] [--scenario-text YAML] [--out dir]

Writes <out>/<scenario>.html (a Meshcat recording that plays in a browser, no server needed)
and <out>/<scenario>.png (CoM x, y, pelvis height and push force against time), and prints
whether the robot survived or fell.
"""

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from pydrake.geometry import Meshcat  # noqa: E402

from diagrams.scenario import load_scenario  # noqa: E402
from diagrams.tocabi_station import build_standing_simulation, simulate_standing  # noqa: E402
from models import ACTUATED_JOINT_NAMES  # noqa: E402
from systems.meshcat_recording import save_recording  # noqa: E402

DEFAULT_SCENARIO = Path(__file__).parent / "scenarios" / "stand_and_push.yaml"


def plot(sim, root, outcome, path: Path) -> None:
    t, com = sim.log(root, "com")
    _, pelvis = sim.log(root, "pelvis_position")
    _, force = sim.log(root, "push_force")
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    ax[0].plot(t, com[:, 0], label="CoM x")
    ax[0].plot(t, com[:, 1], label="CoM y")
    ax[0].set_ylabel("CoM [m]")
    ax[1].plot(t, pelvis[:, 2], color="tab:green")
    ax[1].set_ylabel("pelvis height [m]")
    ax[2].plot(t, force[:, 0], label="F x")
    ax[2].plot(t, force[:, 1], label="F y")
    ax[2].set_ylabel("push force [N]")
    ax[2].set_xlabel("time [s]")
    for a in ax:
        a.grid(True)
    ax[0].legend()
    ax[2].legend()
    ax[0].set_title(f"{sim.station.scenario.name}: {outcome}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=DEFAULT_SCENARIO)
    parser.add_argument("--scenario-text", default=None, help="YAML overrides of the scenario")
    parser.add_argument("--out", type=Path, default=None, help="output directory")
    args = parser.parse_args(argv)

    try:
        scenario = load_scenario(
            args.scenario, joint_names=ACTUATED_JOINT_NAMES, overrides=args.scenario_text
        )
    except ValueError as error:  # a bad field: one line naming it, exit 2
        parser.error(str(error))
    if args.out is not None:
        scenario.output_dir = str(args.out)
    meshcat = Meshcat() if scenario.recording.enabled else None

    sim = build_standing_simulation(scenario=scenario, meshcat=meshcat)
    outcome, root = simulate_standing(sim)

    if meshcat is not None:
        print(f"wrote {save_recording(meshcat, scenario.html_path())}")
    plot(sim, root, outcome, scenario.png_path())
    print(f"wrote {scenario.png_path()}")
    print(outcome)  # "survived (t = ...)" or "fell at t = ... (reason)"
    return 0 if outcome.survived else 1


if __name__ == "__main__":
    raise SystemExit(main())
