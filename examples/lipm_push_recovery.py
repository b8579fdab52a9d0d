"""LIPM push recovery: the paper's Fig. 3(a) and Fig. 4(a) on the linear inverted pendulum.

Fig. 3(a): 225 N in -x for 0.2 s at 70 % of SSP 5 (left support) left, proposed CP-MPC and
stepping controller without the DSP scaler. Fig. 4(a): the same push at 30 % left, with and
without the DSP scaler. Writes <out>/lipm_fig3a.png, <out>/lipm_fig4a.png (with the scaler)
and <out>/lipm_fig4a_without_scaler.png in the paper's layout, x and y side by side
(``diagrams.walking_report.plot_paper_layout``), and prints, per run, survived/fell, the
landings after the push (x, y) with the MPC's dF_1 (x, y), the range of dF_1, and for eq. (8)
the largest |F_opt - F_fix| in the frozen window, the largest s and the shortest DSP.

    .venv/bin/python examples/lipm_push_recovery.py                  # both figures
    .venv/bin/python examples/lipm_push_recovery.py --figure 4a --scenario my_4a.yaml --out o
"""

import argparse
import dataclasses
import logging
import sys
from pathlib import Path

from diagrams.lipm_walking import load_lipm_scenario, simulate_lipm
from diagrams.methods import Proposed
from diagrams.walking_report import (
    landings,
    plot_paper_layout,
    push_report_lines,
    scaler_report_line,
)

HERE = Path(__file__).resolve().parent
OUT = HERE.parent / "out"
SCENARIOS = {  # figure -> default LIPM scenario
    "3a": HERE / "scenarios" / "lipm_fig3a.yaml",
    "4a": HERE / "scenarios" / "lipm_fig4a.yaml",
}


def report(name, result, push, nominal_dsp_time):
    """Print survived/fell, the landings after the push (x, y) with dF_1 (x, y), and eq. (8)'s
    window error, s and DSP times."""
    state = "survived" if result.survived else f"FELL at {result.fall_time:.2f} s"
    print(f"{name}: {state}")
    t_push = push.start_time if push is not None else 0.0
    for line in push_report_lines(result.log, landings(result.log), t_push):
        print(line)
    print(scaler_report_line(result.log, t_push, nominal_dsp_time))


def push_text(push) -> str:
    if push is None:
        return "no push"
    return f"{push.magnitude:g} N at {push.direction_deg:g} deg for {push.duration:g} s"


def plot(result, push, path, title):
    """The paper's layout (``diagrams.walking_report.plot_paper_layout``) from 4.5 s to 10 s."""
    state = "survived" if result.survived else f"fell at {result.fall_time:.2f} s"
    plot_paper_layout(
        result.log, path, title=f"LIPM, {title}: {push_text(push)}; {state}", window=(4.5, 10.0)
    )


def first_push(scenario):
    pushes = scenario.resolved_pushes()
    return pushes[0] if pushes else None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--figure", choices=sorted(SCENARIOS), default=None, help="run one figure (default both)"
    )
    p.add_argument(
        "--scenario",
        type=Path,
        default=None,
        help="LIPM scenario YAML of the chosen --figure (default "
        + ", ".join(f"{k}: scenarios/{v.name}" for k, v in SCENARIOS.items())
        + ")",
    )
    p.add_argument(
        "--scenario-text",
        default=None,
        help="YAML overrides of the scenario(s), e.g. 'gait: {t_dsp: 0.2}'",
    )
    p.add_argument("--out", type=Path, default=OUT, help="output directory (default out/)")
    args = p.parse_args(argv)
    if args.scenario is not None and args.figure is None:
        p.error("--scenario needs --figure 3a or 4a (the figure the scenario is for)")
    figures = [args.figure] if args.figure else sorted(SCENARIOS)
    paths = {f: args.scenario if args.scenario is not None else SCENARIOS[f] for f in figures}
    logging.basicConfig(level=logging.ERROR)
    try:
        scenarios = {
            f: load_lipm_scenario(str(path), overrides=args.scenario_text)
            for f, path in paths.items()
        }
    except ValueError as error:  # a bad field: one line naming it, exit 2
        p.error(str(error))
    args.out.mkdir(parents=True, exist_ok=True)
    written = []
    if "3a" in scenarios:
        fig3 = scenarios["3a"]
        r3 = simulate_lipm(fig3)
        report("Fig. 3(a) 70 % left, no scaler", r3, first_push(fig3), fig3.gait.t_dsp)
        written.append(args.out / "lipm_fig3a.png")
        plot(r3, first_push(fig3), written[-1], "Fig. 3(a), no DSP scaler")
    if "4a" in scenarios:
        fig4 = scenarios["4a"]
        push = first_push(fig4)
        r4 = simulate_lipm(fig4)
        report("Fig. 4(a) 30 % left, scaler on", r4, push, fig4.gait.t_dsp)
        written.append(args.out / "lipm_fig4a.png")
        plot(r4, push, written[-1], "Fig. 4(a), with the DSP scaler")
        r4off = simulate_lipm(dataclasses.replace(fig4, method=Proposed()))
        report("Fig. 4(a) 30 % left, scaler off", r4off, push, fig4.gait.t_dsp)
        written.append(args.out / "lipm_fig4a_without_scaler.png")
        plot(r4off, push, written[-1], "Fig. 4(a), without the DSP scaler")
    print("wrote " + " and ".join(str(w) for w in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
