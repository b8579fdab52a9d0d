"""The step each method decides after a push, side by side, on the LIPM.

    PYTHONPATH=. .venv/bin/python scripts/compare_step_decisions.py \
        [--methods proposed,cpmpc_khadiv] [--fraction-left 0.3] [--directions 0,90,180,270] \
        [--impulses 40,50,60] [--duration 0.2] [--scenario-text YAML] [--stepping-nominal mpc]

For every method, direction and impulse: the push at SSP 5 (left support) with the given
fraction of the SSP left (examples/scenarios/lipm_fig4a.yaml's gait and LIPM), and per run one
line: survived or the fall time; the step the stepping controller held when it froze
(F_fix - F_ref,1, x and y [m], and the SSP time T_fix [s]); the largest |dF_1| the balance
block asked for during the SSP [m]; the CP offset b = xi - F at the landing (the CP relative to
the new foot when it lands) [m]; and the shortest DSP [s].
"""

from __future__ import annotations

import argparse
import copy
import logging
from pathlib import Path

import numpy as np

from diagrams.lipm_walking import load_lipm_scenario, simulate_lipm
from diagrams.methods import method_named
from diagrams.walking_report import walked_dsp_times
from systems.gait_phase import REFERENCE_LANDING, SSP_FLAG, SSP_INDEX
from systems.push import Push

SCENARIO = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "lipm_fig4a.yaml"
FROZEN = 2  # bit 1 of stepping_status


def decision(log, ssp: int) -> dict:
    """What the stepping controller did in SSP ``ssp`` of a logged LIPM run."""
    t = log["time"]
    phase = log["gait_phase"]
    in_ssp = (phase[:, SSP_FLAG] > 0.5) & (np.rint(phase[:, SSP_INDEX]) == ssp)
    idx = np.nonzero(in_ssp)[0]
    if idx.size == 0:
        return {}
    status = np.rint(log["stepping_status"][idx, 0]).astype(int)
    frozen = idx[(status & FROZEN) > 0]
    k = frozen[0] if frozen.size else idx[-1]
    f_ref = phase[idx[0], REFERENCE_LANDING]
    end = idx[-1] + 1 if idx[-1] + 1 < len(t) else idx[-1]
    f_fix = log["step_update"][k, :2]
    return {
        "shift": f_fix - f_ref,
        "t_fix": float(log["step_update"][k, 2]),
        "df_max": np.abs(log["footstep_displacement"][idx]).max(axis=0),
        "offset": log["capture_point"][end] - f_fix,
        "t_land": float(t[end]),
    }


def shortest_dsp(log) -> float:
    """Shortest DSP walked between two SSPs [s]."""
    times = [duration for _, duration in walked_dsp_times(log)]
    return min(times) if times else float("nan")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", default="proposed,cpmpc_khadiv")
    ap.add_argument("--fraction-left", type=float, default=0.3)
    ap.add_argument("--directions", default="0,90,180,270", help="[deg], 90 = back to front")
    ap.add_argument("--impulses", default="40,50,60", help="[N s]")
    ap.add_argument("--duration", type=float, default=0.2, help="push duration [s]")
    ap.add_argument("--scenario-text", default=None, help="YAML overrides of the scenario")
    ap.add_argument(
        "--stepping-nominal",
        choices=("plan", "pattern", "mpc"),
        default=None,
        help="override the methods' nominal source of eq. (7) (default: each method's own)",
    )
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.ERROR)
    base = load_lipm_scenario(str(SCENARIO), overrides=args.scenario_text)
    print(
        "method | dir [deg] | impulse [N s] | outcome | F_fix - F_ref x, y [m] | T_fix [s] | "
        "max |dF_1| x, y [m] | b at landing x, y [m] | shortest DSP [s]"
    )
    for name in args.methods.split(","):
        for direction in (float(d) for d in args.directions.split(",")):
            for impulse in (float(i) for i in args.impulses.split(",")):
                sc = copy.deepcopy(base)
                sc.method = method_named(name)
                if args.stepping_nominal is not None:
                    sc.method.stepping_nominal = args.stepping_nominal
                sc.pushes = [
                    Push(
                        magnitude=impulse / args.duration,
                        direction_deg=direction,
                        duration=args.duration,
                        ssp_index=5,
                        fraction_left=args.fraction_left,
                    )
                ]
                r = simulate_lipm(sc)
                d = decision(r.log, 5)
                outcome = "survived" if r.survived else f"fell {r.fall_time:.2f} s"
                print(
                    f"{name} | {direction:g} | {impulse:g} | {outcome} | "
                    f"{d['shift'][0]:+.3f}, {d['shift'][1]:+.3f} | {d['t_fix']:.3f} | "
                    f"{d['df_max'][0]:.3f}, {d['df_max'][1]:.3f} | "
                    f"{d['offset'][0]:+.3f}, {d['offset'][1]:+.3f} | {shortest_dsp(r.log):.3f}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
