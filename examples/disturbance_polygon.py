"""Disturbance polygons (paper Fig. 3(b), 4(b)): largest survived impulse per push direction.

    python examples/disturbance_polygon.py                      # quick, LIPM, Fig. 3(b)
    python examples/disturbance_polygon.py --setting full       # 12 directions, 1 N s
    python examples/disturbance_polygon.py --figure 4b          # DSP scaler, T_dsp 0.3/0.2/0.1
    python examples/disturbance_polygon.py --dask               # on a Dask LocalCluster
    python examples/disturbance_polygon.py --dask tcp://host:8786   # on a running scheduler
    python examples/disturbance_polygon.py --backend wholebody      # TOCABI (hours: see README)

For each method, case (SSP 5, 70/50/30 % of the SSP left) and direction (paper convention,
90 deg = push from back to front, +x) the largest impulse of a 0.2 s pelvis push that the
robot survives (no fall until the planned walk ends) is found by bisection. Writes
<out>.csv (one row per trial; rerun the same command to resume an interrupted sweep),
<out>_polygons.csv (vertices, status, area) and <out>.png (polar plot); prints the areas.
Every other direction starts its bisection from a checked bracket around its neighbours'
vertices (``--no-neighbour-brackets``: all from [low, high]). ``--early-stop on|off`` ends a
trial, survived, once the robot has recovered (sweeps.early_stop; default: on for both
backends, whose criteria passed 200 near-limit trials without a flip; docs/decisions.md
"Early stop").
Bad flags (a direction that is not a finite number or repeats, a bracket or count out of range,
an unreachable Dask scheduler, early stop for a backend without a criterion) stop it with one
line before any trial.
"""

import argparse
import sys
from pathlib import Path

from diagrams.lipm_walking import load_lipm_scenario
from diagrams.methods import FIGURE_METHODS, METHODS
from sweeps.backends import LipmBackend, SyntheticBackend
from sweeps.disturbance_polygon import (
    PAPER_CASES,
    PAPER_DIRECTIONS_DEG,
    SweepCase,
    SweepSpec,
    check_directions,
)
from sweeps.runner import run_sweep

DEFAULT_SCENARIO = Path(__file__).parent / "scenarios" / "dp_lipm.yaml"
FIG3B_METHODS = FIGURE_METHODS["3b"]  # the paper's four methods and the no-stepping floor
SETTINGS = {
    # few directions, coarse bisection: minutes on 2 cores
    "quick": dict(directions=(0.0, 90.0, 180.0, 270.0), tolerance=10.0, low=5.0, high=125.0),
    # the paper's grid: every 30 deg, bisection to 1 N s
    "full": dict(directions=PAPER_DIRECTIONS_DEG, tolerance=1.0, low=5.0, high=150.0),
}


def figure_cases(figure: str):
    """(methods, cases) of a figure: 3b = three timings; 4b = 30 % left, T_dsp 0.3/0.2/0.1."""
    if figure == "3b":
        return FIG3B_METHODS, PAPER_CASES
    cases = tuple(
        SweepCase(name=f"p30_dsp{t:.1f}", fraction_left=0.3, t_dsp=t) for t in (0.3, 0.2, 0.1)
    )
    return FIGURE_METHODS["4b"], cases


def output_path(stem: Path, suffix: str) -> Path:
    """<stem><suffix>: a dot in the stem stays (dp_0.0005 -> dp_0.0005.csv); a stem given
    with .csv or .png loses that extension first."""
    name = stem.name[: -len(stem.suffix)] if stem.suffix in (".csv", ".png") else stem.name
    return stem.parent / f"{name}{suffix}"


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer (>= 1), got {value}")
    return value


def direction_list(text: str) -> tuple[float, ...]:
    """argparse type: comma list of distinct finite directions [deg]."""
    try:
        return check_directions("directions", [d.strip() for d in text.split(",")])
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error).removeprefix("directions: ")) from None


def make_backend(args):
    """The trial backend of ``args.backend`` with the scenario of ``args.scenario`` and the
    overrides of ``args.scenario_text``."""
    if args.backend == "lipm":
        scenario = load_lipm_scenario(str(args.scenario), overrides=args.scenario_text)
        return LipmBackend(scenario=scenario)
    if args.backend == "synthetic":
        return SyntheticBackend(delay=args.synthetic_delay)
    # whole body: WalkingScenario defaults unless --scenario names a walking YAML
    from diagrams.walking_scenario import load_walking_scenario
    from sweeps.wholebody import WholeBodyBackend

    path = "" if args.scenario == DEFAULT_SCENARIO else str(args.scenario)
    return WholeBodyBackend(scenario=load_walking_scenario(path, overrides=args.scenario_text))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--setting", choices=sorted(SETTINGS), default="quick")
    p.add_argument("--figure", choices=("3b", "4b"), default="3b")
    p.add_argument("--backend", choices=("lipm", "synthetic", "wholebody"), default="lipm")
    p.add_argument(
        "--scenario",
        type=Path,
        default=DEFAULT_SCENARIO,
        help="scenario YAML (LIPM: dp_lipm.yaml; whole body: a walking scenario)",
    )
    p.add_argument("--scenario-text", default=None, help="YAML overrides of the scenario")
    p.add_argument("--methods", help=f"comma list from {list(METHODS)}")
    p.add_argument("--cases", help="comma list of case names (e.g. p70,p30)")
    p.add_argument("--directions", type=direction_list, help="comma list of directions [deg]")
    p.add_argument("--tolerance", type=float, help="bisection tolerance [N s]")
    p.add_argument("--low", type=float, help="low end of the bracket [N s]")
    p.add_argument("--high", type=float, help="upper bound of the bracket [N s]")
    p.add_argument(
        "--early-stop",
        choices=("default", "on", "off"),
        default="default",
        help="end a trial once the robot has recovered (sweeps.early_stop); default: on only "
        "where the criterion is validated against full-length trials (the LIPM and the whole "
        "body: docs/decisions.md, Early stop)",
    )
    p.add_argument(
        "--no-neighbour-brackets",
        action="store_true",
        help="every direction bisects from [low, high] (default: every other direction "
        "starts from a checked bracket around its neighbours' vertices)",
    )
    p.add_argument(
        "--bracket-margin",
        type=float,
        default=0.1,
        help="neighbour bracket margin, fraction of the larger neighbour vertex [-]",
    )
    p.add_argument(
        "--workers", type=positive_int, default=2, help="local processes or Dask workers"
    )
    p.add_argument(
        "--dask",
        nargs="?",
        const="",
        default=None,
        metavar="ADDRESS",
        help="run on Dask: a scheduler address, or none for a LocalCluster",
    )
    p.add_argument("--serial", action="store_true", help="run trials in this process")
    p.add_argument(
        "--max-trials", type=positive_int, default=None, help="stop after N (>= 1) new trials"
    )
    p.add_argument("--out", type=Path, default=None, help="output stem (default out/dp_...)")
    p.add_argument("--synthetic-delay", type=float, default=0.0, help="s per synthetic trial")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)

    setting = SETTINGS[args.setting]
    methods, cases = figure_cases(args.figure)
    if args.methods:
        methods = tuple(m.strip() for m in args.methods.split(","))
    if args.cases:
        wanted = [c.strip() for c in args.cases.split(",")]
        by_name = {c.name: c for c in cases}
        unknown = [c for c in wanted if c not in by_name]
        if unknown:
            p.error(f"unknown case(s) {unknown}; known: {list(by_name)}")
        cases = tuple(by_name[c] for c in wanted)
    directions = args.directions or setting["directions"]
    spec = SweepSpec(
        methods=methods,
        cases=cases,
        directions_deg=directions,
        impulse_low=args.low if args.low is not None else setting["low"],
        impulse_high=args.high if args.high is not None else setting["high"],
        tolerance=args.tolerance if args.tolerance is not None else setting["tolerance"],
        neighbour_brackets=not args.no_neighbour_brackets,
        bracket_margin=args.bracket_margin,
        early_stop={"default": None, "on": True, "off": False}[args.early_stop],
    )
    try:
        spec.validate()  # the bracket, tolerance and cases, before any backend or trial
    except ValueError as error:
        p.error(str(error))
    try:
        backend = make_backend(args)
    except ValueError as error:  # a bad scenario field: one line naming it, exit 2
        p.error(str(error))
    try:
        early_stop = backend.early_stop_params(spec.early_stop)
    except ValueError as error:  # --early-stop on for a backend without a criterion
        p.error(f"--early-stop: {error}")
    if early_stop is not None:
        print(f"early stop on: a trial ends survived once recovered ({early_stop})")
    out = args.out or Path("out") / f"dp_{args.backend}_{args.figure}_{args.setting}"
    out.parent.mkdir(parents=True, exist_ok=True)
    executor = "serial" if args.serial else ("dask" if args.dask is not None else "process")
    try:
        outcome = run_sweep(
            backend,
            spec,
            csv_path=output_path(out, ".csv"),
            executor=executor,
            workers=args.workers,
            dask_address=args.dask or None,
            max_trials=args.max_trials,
            progress=not args.no_progress,
        )
    except ConnectionError as error:  # no Dask scheduler at the address
        print(f"{p.prog}: error: --dask: {error}", file=sys.stderr)
        return 2

    outcome.write_polygons_csv(output_path(out, "_polygons.csv"))
    print(
        f"{outcome.trials_run} trials run, {outcome.trials_replayed} replayed from "
        f"{output_path(out, '.csv')}, {outcome.wall_time:.0f} s"
    )
    if not outcome.complete:
        print("sweep incomplete: rerun the same command to resume")
        return 1
    outcome.plot(output_path(out, ".png"))
    for (method, case, d), search in outcome.searches.items():
        if search.status == "at_upper_bound":
            print(
                f"note: {method} {case.name} {d:g} deg survived the upper bound "
                f"{spec.impulse_high:g} N s (vertex is a floor): raise --high"
            )
        elif search.status == "below_lowest":
            print(
                f"note: {method} {case.name} {d:g} deg fell at the lowest impulse "
                f"{spec.impulse_low:g} N s (vertex 0)"
            )
    print("vertices: largest impulse survived / smallest fallen [N s] (force over the push [N])")
    for (method, case, d), search in outcome.searches.items():
        lo, hi = search.bracket
        f = backend.push_duration
        text = f"{lo:.2f} ({lo / f:.0f} N)" if lo is not None else "none"
        text += f" / {hi:.2f} ({hi / f:.0f} N)" if hi is not None else " / none"
        print(f"  {method:18s} {case.name:12s} {d:5.0f} deg: {text}")
    areas = outcome.areas()
    print(f"DP area [(N s)^2] ({len(directions)} directions, tolerance {spec.tolerance:g} N s)")
    print("method".ljust(16) + "".join(c.name.rjust(14) for c in cases))
    for m in methods:
        print(m.ljust(16) + "".join(f"{areas[(m, c.name)]:14.0f}" for c in cases))
    # the paper's ratios: Fig. 3(b) proposed vs methods 2 and 4 (and our no-stepping floor);
    # Fig. 4(b) scaler on vs off
    pairs = (
        (
            ("proposed", "cpmpc_khadiv"),
            ("proposed", "zmp_mpc_stepping"),
            ("proposed", "no_stepping"),
        )
        if args.figure == "3b"
        else (("proposed_dsp", "proposed"),)
    )
    for top, base in pairs:
        if base not in methods or top not in methods:
            continue
        ratios = [
            100.0 * (areas[(top, c.name)] / areas[(base, c.name)] - 1.0)
            if areas[(base, c.name)] > 0
            else float("nan")
            for c in cases
        ]
        print(f"{top} / {base} - 1 [%]".ljust(16) + "".join(f"{r:+14.1f}" for r in ratios))
    print(f"wrote {output_path(out, '.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
