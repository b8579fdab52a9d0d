"""LIPM push recovery: the paper's Fig. 3(a) and Fig. 4(a) on the linear inverted pendulum.

Fig. 3(a): 225 N in -x for 0.2 s at 70 % of SSP 5 (left support) left, proposed CP-MPC and
stepping controller without the DSP scaler. Fig. 4(a): the same push at 30 % left, with and
without the DSP scaler. Writes <out>/lipm_fig3a.png and <out>/lipm_fig4a.png and prints, per
run, survived/fell and the shortest DSP.

    .venv/bin/python examples/lipm_push_recovery.py                  # both figures
    .venv/bin/python examples/lipm_push_recovery.py --figure 4a --scenario my_4a.yaml --out o
"""

import argparse
import dataclasses
import logging
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from diagrams.lipm_walking import load_lipm_scenario, simulate_lipm  # noqa: E402
from diagrams.methods import Proposed  # noqa: E402

HERE = Path(__file__).resolve().parent
OUT = HERE.parent / "out"
SCENARIOS = {  # figure -> default LIPM scenario
    "3a": HERE / "scenarios" / "lipm_fig3a.yaml",
    "4a": HERE / "scenarios" / "lipm_fig4a.yaml",
}


def shortest_dsp(log) -> float:
    """Shortest DSP actually walked between two SSPs [s] (from the SSP flag)."""
    t, ssp = log["time"], log["gait_phase"][:, 0] > 0.5
    k = log["gait_phase"][:, 1]
    falls = np.nonzero(ssp[:-1] & ~ssp[1:])[0]
    rises = np.nonzero(~ssp[:-1] & ssp[1:])[0]
    gaps = [t[r] - t[f] for f in falls for r in rises[rises > f][:1] if k[r + 1] > 1]
    return float(min(gaps)) if gaps else float("nan")


def report(name, result):
    state = "survived" if result.survived else f"FELL at {result.fall_time:.2f} s"
    print(
        f"{name:32s} {state:18s} shortest DSP {shortest_dsp(result.log):.3f} s, "
        f"max |dF_x,1| {np.abs(result.log['footstep_displacement'][:, 0]).max():.3f} m"
    )


def feet_axes(ax, log, push_window):
    t = log["time"]
    ax.plot(t, log["foot_positions"][:, 0], label="left foot x (target)")
    ax.plot(t, log["foot_positions"][:, 2], label="right foot x (target)")
    ax.set_ylabel("foot x [m]")
    ax.axvspan(*push_window, color="red", alpha=0.15, label="push")
    ax2 = ax.twinx()
    ax2.plot(t, log["step_update"][:, 2], "k--", lw=1, label="T_ssp opt")
    ax2.set_ylabel("T_ssp [s]")
    ax.legend(loc="lower left", fontsize=7)
    ax2.legend(loc="lower right", fontsize=7)


def push_window(push):
    """(start, end) [s] of the push, or an empty span at t = 0 without a push."""
    return (0.0, 0.0) if push is None else (push.start_time, push.start_time + push.duration)


def push_text(push) -> str:
    if push is None:
        return "no push"
    return f"{push.magnitude:g} N at {push.direction_deg:g} deg for {push.duration:g} s"


def plot_fig3a(result, push, path):
    log, t = result.log, result.log["time"]
    win = push_window(push)
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    ax.plot(t, log["zmp_reference"][:, 0], label="p_x ref")
    ax.plot(t, log["desired_zmp"][:, 0], label="p_x desired (P_0)")
    ax.plot(t, log["footstep_displacement"][:, 0], label="dF_x,1")
    ax.plot(t, log["capture_point"][:, 0] - log["cp_reference"][:, 0], label="CP error x")
    ax.axvspan(*win, color="red", alpha=0.15)
    ax.set_ylabel("x [m]")
    ax.legend(fontsize=7, ncol=4)
    ax.set_title(f"LIPM, Fig. 3(a): {push_text(push)} (no DSP scaler)")
    feet_axes(bx, log, win)
    bx.set_xlabel("time [s]")
    bx.set_xlim(4.5, 10.0)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_fig4a(with_dsp, without_dsp, push, path):
    win = push_window(push)
    fig, axes = plt.subplots(3, 1, figsize=(9, 8.5), sharex=True)
    log, t = with_dsp.log, with_dsp.log["time"]
    ax = axes[0]
    ax.plot(t, log["optimal_step"][:, 0], label="F_x opt")
    ax.plot(t, log["step_update"][:, 0], label="F_x fix (step_update)")
    ax.plot(t, log["dsp_scale"][:, 0], label="scale s")
    ax.axvspan(*win, color="red", alpha=0.15)
    ax.legend(fontsize=7, ncol=3)
    ax.set_title(f"LIPM, Fig. 4(a): {push_text(push)}, with the DSP scaler")
    bx = axes[1]
    bx.plot(t, log["gait_phase"][:, 0], label="SSP flag (with scaler)")
    bx.plot(t, log["dsp_time"][:, 0], label="T_dsp (with scaler)")
    bx.plot(
        without_dsp.log["time"],
        without_dsp.log["gait_phase"][:, 0] * 0.9,
        ":",
        label="SSP flag x0.9 (without)",
    )
    bx.set_ylabel("flag / T_dsp [s]")
    bx.legend(fontsize=7, ncol=3)
    feet_axes(axes[2], log, win)
    axes[2].set_xlabel("time [s]")
    axes[2].set_xlim(4.5, 10.0)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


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
        report("Fig. 3(a) 70 % left, no scaler", r3)
        written.append(args.out / "lipm_fig3a.png")
        plot_fig3a(r3, first_push(fig3), written[-1])
    if "4a" in scenarios:
        fig4 = scenarios["4a"]
        r4 = simulate_lipm(fig4)
        report("Fig. 4(a) 30 % left, scaler on", r4)
        off = dataclasses.replace(fig4, method=Proposed())
        r4off = simulate_lipm(off)
        report("Fig. 4(a) 30 % left, scaler off", r4off)
        written.append(args.out / "lipm_fig4a.png")
        plot_fig4a(r4, r4off, first_push(fig4), written[-1])
    print("wrote " + " and ".join(str(w) for w in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
