"""Why a whole-body walk lands off F_des: per landing, how late F_des moved and how far the
swing foot trailed its command.

    python scripts/landing_errors.py out/walk_in_place_zmp_mpc_stepping.npz [more.npz ...]

Reads the npz log that ``examples/walk_in_place.py`` writes. For every completed SSP prints the
landing error |sole - F_des| (``diagrams.walking_report.landings``: the sole in the middle of
the following DSP against F_des frozen at the end of the SSP), the distance F_des moved in the
last ``--window`` seconds before the SSP ended (``step_update``: the stepping controller's
F_des, frozen ``stepping.freeze_time`` before the end), and the swing foot's lag at the end of
the SSP (measured sole against the swing-foot command ``<side>_foot_pose``, x and y). Then,
per landing, what pitches the swing leg: the pelvis pitch at the end of the SSP (the IK solves
for an upright pelvis, so the swing foot is carried with a pitched one), the support foot's
distance from its planned foothold (``foot_positions`` of the pattern generator, mean x over
the SSP: a miss below ``pattern.measured_landing_threshold`` keeps the plan) and that foot's
ankle-admittance pitch offset (``<side>_foot_offset``, mean over the SSP). And why F_des
moved: ``--window`` seconds before the SSP ended, how far eq. (3)'s forecast of the CP at the
end of the SSP (the stepping controller's, the ZMP held on F0: (xi - F0) e^{w (T - t)} + F0)
and the balance block's own forecast (``cp_end_of_ssp``, xi_T) were from the CP measured when
the SSP ended; the stepping controller moves F_des by about 2/3 of their difference (w_F = 500
against w_b = 1000). Then the largest of each column.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

import models
from diagrams.walking_report import landings, measured_feet
from systems.capture_point import natural_frequency
from systems.gait_phase import SSP_TIME, SUPPORT_FOOT, TIME_IN_PHASE


def pelvis_pitch(log: dict) -> np.ndarray:
    """(samples,) measured pelvis pitch [rad] (world roll-pitch-yaw) from the plant state."""
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    models.add_tocabi(plant)
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    nq = plant.num_positions()
    pelvis = plant.GetBodyByName(models.PELVIS_BODY)
    out = np.zeros(len(log["time"]))
    for i, x in enumerate(log["plant_state"]):
        plant.SetPositions(ctx, x[:nq])
        out[i] = pelvis.EvalPoseInWorld(ctx).rotation().ToRollPitchYaw().pitch_angle()
    return out


def rows_of(log: dict, window: float, com_height: float | None = None) -> list[dict]:
    """One row per landing: ssp, side, error, late F_des motion, swing lag [m]; pelvis pitch
    at the SSP end [rad], support foot off its plan (x) [m], its admittance pitch [rad]; the
    errors of eq. (3)'s and the balance block's forecasts of the end-of-SSP CP [m].
    ``com_height``: the LIPM height of the run (None: the model's walking-ready CoM height,
    the walking default)."""
    omega = natural_frequency(com_height or models.TOCABI.walking_ready_com_height())
    t = log["time"]
    g = log["gait_phase"]
    feet = measured_feet(log)
    pitch = pelvis_pitch(log)
    out = []
    for row in landings(log, feet):
        side = row["side"]
        ssp = row["ssp"]
        on = np.flatnonzero((log["gait_phase"][:, 0] > 0.5) & (log["gait_phase"][:, 1] == ssp))
        i_end = on[-1]
        i_early = int(np.searchsorted(t, t[i_end] - window))
        fdes = log["step_update"][:, 0:2]
        command = log[f"{side}_foot_pose"][i_end, 0:2]  # pose = x, y, z, yaw
        support = "left" if side == "right" else "right"
        o = 0 if support == "left" else 2  # foot_positions = left x, y, right x, y
        off_plan = feet[support][on, 0] - log["foot_positions"][on, o]
        i_w = max(i_early, on[0])  # the forecasts made `window` before the SSP ended
        f0, xi = g[i_w, SUPPORT_FOOT], log["capture_point"][i_w]
        eq3 = (xi - f0) * np.exp(omega * (g[i_w, SSP_TIME] - g[i_w, TIME_IN_PHASE])) + f0
        xi_end = log["capture_point"][i_end]
        out.append(
            {
                "ssp": ssp,
                "side": side,
                "error": row["position_error"],
                "late_move": float(np.linalg.norm(fdes[i_end] - fdes[max(i_early, on[0])])),
                "lag": float(np.linalg.norm(feet[side][i_end, :2] - command)),
                "command_gap": float(np.linalg.norm(command - fdes[i_end])),
                "pitch": float(pitch[i_end]),
                "support_off_plan": float(np.mean(off_plan)),
                "admittance_pitch": float(np.mean(log[f"{support}_foot_offset"][on, 2])),
                "eq3_miss": float(np.linalg.norm(eq3 - xi_end)),
                "mpc_miss": float(np.linalg.norm(log["cp_end_of_ssp"][i_w] - xi_end)),
            }
        )
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("logs", nargs="+", type=Path, help="npz logs of examples/walk_in_place.py")
    p.add_argument("--window", type=float, default=0.3, help="late window before the SSP end [s]")
    p.add_argument(
        "--com-height",
        type=float,
        default=None,
        help="LIPM height of the run [m] (default: the model's walking-ready CoM height)",
    )
    args = p.parse_args(argv)
    if not args.window > 0:
        p.error(f"--window = {args.window}: must be > 0 s")
    for path in args.logs:
        if not path.is_file():
            p.error(f"{path}: no such npz log")
        log = dict(np.load(path))
        rows = rows_of(log, args.window, args.com_height)
        print(f"{path}: {len(rows)} landings")
        print(
            f"  columns: error = |sole - F_des| [mm]; late = F_des moved in the last "
            f"{args.window:g} s [mm]; lag = |sole - command| at the SSP end [mm]; gap = "
            "|command - F_des| there [mm]; pitch = pelvis pitch there [mrad]; off = support "
            "foot - its planned foothold, x, mean over the SSP [mm]; adm = its ankle-admittance "
            "pitch offset, mean [mrad]; eq3, mpc = |forecast - CP at the SSP end| of eq. (3) "
            "and of the balance block, made at the start of the window [mm]"
        )
        print("  ssp side   error   late    lag    gap   pitch    off    adm   eq3    mpc")
        for r in rows:
            print(
                f"  {r['ssp']:3d} {r['side']:5s}"
                + "".join(
                    f" {1e3 * r[k]:6.1f}" for k in ("error", "late_move", "lag", "command_gap")
                )
                + f" {1e3 * r['pitch']:7.1f} {1e3 * r['support_off_plan']:6.1f}"
                f" {1e3 * r['admittance_pitch']:6.1f} {1e3 * r['eq3_miss']:6.1f}"
                f" {1e3 * r['mpc_miss']:6.1f}"
            )
        if rows:
            worst = {
                k: max(r[k] for r in rows) for k in ("error", "late_move", "lag", "command_gap")
            }
            pitch = [1e3 * r["pitch"] for r in rows]
            off = max(abs(r["support_off_plan"]) for r in rows)
            print(
                f"  largest: error {1e3 * worst['error']:.1f} mm, late F_des move "
                f"{1e3 * worst['late_move']:.1f} mm, lag {1e3 * worst['lag']:.1f} mm, "
                f"command gap {1e3 * worst['command_gap']:.1f} mm; pelvis pitch at the SSP "
                f"end {min(pitch):.1f}..{max(pitch):.1f} mrad, support foot off its plan up to "
                f"{1e3 * off:.1f} mm; forecasts of the end-of-SSP CP {args.window:g} s before "
                f"the end off by up to {1e3 * max(r['eq3_miss'] for r in rows):.1f} mm (eq. (3)) "
                f"and {1e3 * max(r['mpc_miss'] for r in rows):.1f} mm (balance block)"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
