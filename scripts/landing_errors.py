"""Why a whole-body walk lands off F_des: per landing, how late F_des moved and how far the
swing foot trailed its command.

    python scripts/landing_errors.py out/walk_in_place_zmp_mpc_stepping.npz [more.npz ...]

Reads the npz log that ``examples/walk_in_place.py`` writes. For every completed SSP prints the
landing error |sole - F_des| (``diagrams.walking_report.landings``: the sole in the middle of
the following DSP against F_des frozen at the end of the SSP), the distance F_des moved in the
last ``--window`` seconds before the SSP ended (``step_update``: the stepping controller's
F_des, frozen ``stepping.freeze_time`` before the end), and the swing foot's lag at the end of
the SSP (measured sole against the swing-foot command ``<side>_foot_pose``, x and y). Then the
largest of each column.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from diagrams.walking_report import landings, measured_feet


def rows_of(log: dict, window: float) -> list[dict]:
    """One row per landing: ssp, side, error, late F_des motion, swing lag [m]."""
    t = log["time"]
    feet = measured_feet(log)
    out = []
    for row in landings(log, feet):
        side = row["side"]
        ssp = row["ssp"]
        on = np.flatnonzero((log["gait_phase"][:, 0] > 0.5) & (log["gait_phase"][:, 1] == ssp))
        i_end = on[-1]
        i_early = int(np.searchsorted(t, t[i_end] - window))
        fdes = log["step_update"][:, 0:2]
        command = log[f"{side}_foot_pose"][i_end, 0:2]  # pose = x, y, z, yaw
        out.append(
            {
                "ssp": ssp,
                "side": side,
                "error": row["position_error"],
                "late_move": float(np.linalg.norm(fdes[i_end] - fdes[max(i_early, on[0])])),
                "lag": float(np.linalg.norm(feet[side][i_end, :2] - command)),
                "command_gap": float(np.linalg.norm(command - fdes[i_end])),
            }
        )
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("logs", nargs="+", type=Path, help="npz logs of examples/walk_in_place.py")
    p.add_argument("--window", type=float, default=0.3, help="late window before the SSP end [s]")
    args = p.parse_args(argv)
    if not args.window > 0:
        p.error(f"--window = {args.window}: must be > 0 s")
    for path in args.logs:
        if not path.is_file():
            p.error(f"{path}: no such npz log")
        log = dict(np.load(path))
        rows = rows_of(log, args.window)
        print(f"{path}: {len(rows)} landings")
        print(
            f"  ssp side   error [mm]  F_des moved in the last {args.window:g} s [mm]  "
            "sole - command at SSP end [mm]  command - F_des at SSP end [mm]"
        )
        for r in rows:
            print(
                f"  {r['ssp']:3d} {r['side']:5s} {1e3 * r['error']:9.1f}"
                f"  {1e3 * r['late_move']:30.1f}  {1e3 * r['lag']:30.1f}"
                f"  {1e3 * r['command_gap']:30.1f}"
            )
        if rows:
            worst = {
                k: max(r[k] for r in rows) for k in ("error", "late_move", "lag", "command_gap")
            }
            print(
                f"  largest: error {1e3 * worst['error']:.1f} mm, late F_des move "
                f"{1e3 * worst['late_move']:.1f} mm, lag {1e3 * worst['lag']:.1f} mm, "
                f"command gap {1e3 * worst['command_gap']:.1f} mm"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
