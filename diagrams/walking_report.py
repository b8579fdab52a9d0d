"""What a walking run left behind: the signal log (npz), the measured feet, landing errors,
the run summary and the plot in the paper's layout (Fig. 3(a) / 4(a)).

- :func:`save_log` / :func:`load_log`: every logged signal (``diagrams.walking.LOGGED``) as
  arrays in one ``.npz`` (key ``time`` holds the sample times).
- :func:`measured_feet`: sole-point position and roll/pitch/yaw of each foot from the logged
  plant state (forward kinematics on a private plant).
- :func:`landings`: for each SSP, where the swing foot came down (measured, in the middle of
  the following DSP, when the log has the plant state) against the stepping controller's
  frozen F_des at the end of the SSP, with the MPC's dF_1 there.
- :func:`push_report_lines`, :func:`scaler_report_line`: the printed lines of a push run
  (landings and dF_1 in x and y; eq. (8)'s window error |F^opt - F_fix|, s and the DSP times).
- :func:`summarise`: pelvis height and tilt ranges, the largest landing errors, DSP times.
- :func:`walk_end`: where the walk ended (the middle of the feet and their mean yaw, measured)
  against the footstep planner's plan.
- :func:`plot_paper_layout`: the paper's Fig. 3(a)/4(a) rows with x (the paper's) and y side
  by side: (1) reference ZMP, desired ZMP P_0, dF_1 and CP error; (2) F^opt and F_fix with the
  frozen windows; (3) foot trajectories (reference and measured) with the optimised step time
  T_ssp^opt; (4) the SSP flag, T_dsp in force and the scale s; the push is shaded. It takes
  a whole-body or a LIPM log.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from pydrake.multibody.plant import MultibodyPlant  # noqa: E402

import models  # noqa: E402
from systems.gait_phase import LANDING_YAW, LEFT, SUPPORT_SIDE  # noqa: E402

AXES = ("x", "y")  # the plot columns and printed axes


def save_log(path: str | Path, log: dict) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **log)
    return path


def measured_feet(log: dict) -> dict[str, np.ndarray]:
    """{'left', 'right'}: (samples, 6) sole point x, y, z and roll, pitch, yaw (world)."""
    plant = MultibodyPlant(0.0)
    models.add_tocabi(plant)
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    nq = plant.num_positions()
    bodies = {
        "left": plant.GetBodyByName(models.LEFT_FOOT_BODY),
        "right": plant.GetBodyByName(models.RIGHT_FOOT_BODY),
    }
    sole = np.array([0.0, 0.0, -models.ANKLE_HEIGHT])
    out = {k: np.zeros((len(log["time"]), 6)) for k in bodies}
    for i, x in enumerate(log["plant_state"]):
        plant.SetPositions(ctx, x[:nq])
        for k, body in bodies.items():
            X = body.EvalPoseInWorld(ctx)
            out[k][i, :3] = X.translation() + X.rotation().matrix() @ sole
            out[k][i, 3:] = X.rotation().ToRollPitchYaw().vector()
    return out


def _phase_intervals(log: dict):
    """[(k, t_ssp_start, t_ssp_end, t_dsp_end)] of every SSP k the run completed."""
    t, g = log["time"], log["gait_phase"]
    ssp = g[:, 0] > 0.5
    out = []
    edges = np.flatnonzero(np.diff(ssp.astype(int)))
    starts = [i + 1 for i in edges if ssp[i + 1]]
    for i0 in starts:
        ends = [j + 1 for j in edges if j >= i0 and not ssp[j + 1]]
        if not ends:
            break
        i1 = ends[0]
        nxt = [j + 1 for j in edges if j >= i1 and ssp[j + 1]]
        i2 = nxt[0] if nxt else len(t) - 1
        out.append((int(round(g[i0, 1])), t[i0], t[i1], t[i2]))
    return out


def landings(log: dict, feet: dict | None = None) -> list[dict]:
    """Per completed SSP: swing side, end time, planned landing (x, y: the stepping
    controller's F_des at the end of the SSP, the landing in force) and the MPC's dF_1 there;
    with measured feet (``feet``, or the plant state of a whole-body log) also the measured
    sole point and orientation in the middle of the following DSP and the errors (position
    against F_des; orientation: the largest of |roll|, |pitch| and the yaw's distance from the
    planned landing's yaw)."""
    if feet is None and "plant_state" in log:
        feet = measured_feet(log)
    t = log["time"]
    rows = []
    for k, _, t1, t2 in _phase_intervals(log):
        i = int(np.searchsorted(t, 0.5 * (t1 + t2)))
        i_end = max(int(np.searchsorted(t, t1)) - 1, 0)  # last sample of the SSP
        left_support = log["gait_phase"][i_end, SUPPORT_SIDE] == LEFT
        side = "right" if left_support else "left"  # the swing foot
        plan = log["step_update"][i_end, 0:2]  # F_des of the stepping controller (frozen)
        row = {
            "ssp": k,
            "side": side,
            "time": float(t[i]),
            "planned": plan.copy(),
            "displacement": log["footstep_displacement"][i_end, :2].copy(),
        }
        if feet is not None:
            meas = feet[side][i]
            yaw = float(log["gait_phase"][i_end, LANDING_YAW])  # the planned landing's yaw
            yaw_error = _angle_from(yaw, meas[5])
            row.update(
                measured=meas[:2].copy(),
                position_error=float(np.linalg.norm(meas[:2] - plan)),
                height=float(meas[2]),
                orientation_error=float(max(abs(meas[3]), abs(meas[4]), abs(yaw_error))),
            )
        rows.append(row)
    return rows


def push_force(log: dict):
    """(samples, 3) push force [N] of a whole-body ("push_force") or LIPM ("force") log, or
    None."""
    for key in ("push_force", "force"):
        if key in log:
            return log[key]
    return None


def push_window(log: dict):
    """(start, end) [s] of the push in the log, or None."""
    force = push_force(log)
    if force is None:
        return None
    on = np.flatnonzero(np.linalg.norm(force, axis=1) > 1e-9)
    return None if len(on) == 0 else (float(log["time"][on[0]]), float(log["time"][on[-1]]))


def reference_feet(log: dict) -> dict[str, np.ndarray]:
    """{'left', 'right'}: (samples, 2) reference sole point x, y [m]: the swing-foot poses of a
    whole-body log, or the pattern generator's feet (``foot_positions``) of a LIPM log."""
    if "left_foot_pose" in log:
        return {side: log[f"{side}_foot_pose"][:, :2] for side in ("left", "right")}
    feet = log["foot_positions"]
    return {"left": feet[:, 0:2], "right": feet[:, 2:4]}


def in_frozen_window(log: dict) -> np.ndarray:
    """(samples,) True where the stepping controller holds F_fix, T_fix: the window
    [T_fix, T_ssp] of an SSP (``stepping_status`` bit 2), where eq. (8) counts F^opt - F_fix."""
    frozen = (np.rint(log["stepping_status"][:, 0]).astype(int) & 2) > 0
    return frozen & (log["gait_phase"][:, 0] > 0.5)


def window_step_error(log: dict, t_from: float = -np.inf) -> np.ndarray:
    """(2,) largest |F^opt - F_fix| [m] per axis (x, y) inside the frozen windows from
    ``t_from`` on: the input of eq. (8); zeros when no window was logged."""
    rows = in_frozen_window(log) & (log["time"] >= t_from)
    if not rows.any():
        return np.zeros(2)
    err = np.abs(log["optimal_step"][rows, :2] - log["step_update"][rows, :2])
    return err.max(axis=0)


def walked_dsp_times(log: dict, t_from: float = -np.inf) -> list[tuple[int, float]]:
    """[(k, duration [s])] of every DSP walked between SSP k and SSP k + 1 that ended after
    ``t_from`` (from the SSP flag; the initial DSP and the one after the last SSP excluded)."""
    intervals = _phase_intervals(log)
    return [
        (k, t2 - t1)
        for (k, _, t1, t2), nxt in zip(intervals, intervals[1:], strict=False)
        if t2 >= t_from and nxt[0] == k + 1
    ]


def push_report_lines(log: dict, rows: list[dict], t_push: float, n_steps: int = 3) -> list[str]:
    """Printed lines of a push run: the first ``n_steps`` landings after ``t_push`` (x and y:
    measured when the row has it, else the landing in force F_des) with the MPC's dF_1 at the
    end of that SSP, and the range of dF_1 (x and y) after the push."""
    out = []
    for r in [r for r in rows if r["time"] > t_push][:n_steps]:
        where = r.get("measured", r["planned"])
        d = r["displacement"]
        out.append(
            f"  SSP {r['ssp']} {r['side']} foot landed at x = {where[0]:+.3f} m, "
            f"y = {where[1]:+.3f} m; dF_1 at the end of the SSP x = {d[0]:+.3f} m, "
            f"y = {d[1]:+.3f} m"
        )
    after = log["time"] >= t_push
    if after.any():
        df = log["footstep_displacement"][after, :2]
        lo, hi = df.min(axis=0), df.max(axis=0)
        out.append(
            f"  dF_1 after the push: x {lo[0]:+.3f}..{hi[0]:+.3f} m, y {lo[1]:+.3f}..{hi[1]:+.3f} m"
        )
    return out


def scaler_report_line(log: dict, t_push: float, nominal_dsp_time: float) -> str:
    """One line on eq. (8) after ``t_push``: max |F^opt - F_fix| in the frozen windows (x, y),
    the largest s, the shortest T_dsp^opt commanded and the shortest DSP walked."""
    err = window_step_error(log, t_push)
    after = log["time"] >= t_push
    walked = [d for _, d in walked_dsp_times(log, t_push)]
    return (
        f"  window |F_opt - F_fix| x = {err[0]:.3f} m, y = {err[1]:.3f} m; largest s "
        f"{log['dsp_scale'][after, 0].max():.2f}; shortest T_dsp commanded "
        f"{log['dsp_time'][after, 0].min():.3f} s, walked "
        f"{min(walked) if walked else float('nan'):.3f} s (nominal {nominal_dsp_time:g} s)"
    )


def summarise(log: dict, feet: dict | None = None) -> dict:
    """Numbers a test or a README needs from one run."""
    rows = landings(log, feet)
    dsp = [r for r in _phase_intervals(log)]
    return {
        "landings": rows,
        "max_landing_error": max((r["position_error"] for r in rows), default=np.nan),
        "max_landing_orientation_error": max(
            (r["orientation_error"] for r in rows), default=np.nan
        ),
        "pelvis_height_range": (
            float(log["pelvis_position"][:, 2].min()),
            float(log["pelvis_position"][:, 2].max()),
        ),
        "max_tilt": float(log["tilt"].max()),
        "dsp_durations": [(k, t2 - t1) for k, _, t1, t2 in dsp],
        "max_dsp_scale": float(log["dsp_scale"].max()),
        "min_dsp_time": float(log["dsp_time"].min()),
        "push": push_window(log),
    }


def landing_line(summary: dict) -> str:
    """The printed line of a walk's landings, pelvis height and tilt (``summarise``'s)."""
    lo, hi = summary["pelvis_height_range"]
    return (
        f"{len(summary['landings'])} landings: largest position error "
        f"{1e3 * summary['max_landing_error']:.1f} mm, orientation error "
        f"{summary['max_landing_orientation_error']:.4f} rad; pelvis height {lo:.3f}..{hi:.3f} m,"
        f" largest tilt {summary['max_tilt']:.3f} rad"
    )


def _angle_from(reference: float, angle: float) -> float:
    """``angle`` minus ``reference``, wrapped to [-pi, pi) [rad]."""
    return (angle - reference + np.pi) % (2 * np.pi) - np.pi


def walk_end(log: dict, schedule, feet: dict | None = None) -> dict:
    """The end of the walk against the plan ``schedule`` (a ``GaitSchedule``): the measured
    middle of the feet (x, y [m]) and their mean yaw [rad] at the last sample, the planned
    middle after the last step (``feet_middle_final``) and yaw (``final_yaw``), the distance
    between the two positions [m] and between the yaws [rad]."""
    if feet is None:
        feet = measured_feet(log)
    position = 0.5 * (feet["left"][-1, :2] + feet["right"][-1, :2])
    planned = np.asarray(schedule.feet_middle_final(), dtype=float)
    planned_yaw = schedule.final_yaw()
    # each foot's yaw unwrapped to the plan's (which may be past +-pi), then their mean
    yaws = [planned_yaw + _angle_from(planned_yaw, feet[k][-1, 5]) for k in ("left", "right")]
    yaw = float(0.5 * (yaws[0] + yaws[1]))
    return {
        "position": position,
        "planned_position": planned,
        "position_error": float(np.linalg.norm(position - planned)),
        "yaw": yaw,
        "planned_yaw": planned_yaw,
        "yaw_error": abs(yaw - planned_yaw),
    }


MIN_SPAN = 0.02  # smallest y-axis span of a position panel [m]: round-off is not drawn as motion


def _at_least(a, span: float = MIN_SPAN) -> None:
    """Widen the y range of axes ``a`` to ``span`` about its centre when it is narrower."""
    lo, hi = a.get_ylim()
    if hi - lo < span:
        mid = 0.5 * (lo + hi)
        a.set_ylim(mid - 0.5 * span, mid + 0.5 * span)


def plot_paper_layout(log: dict, path: str | Path, *, title: str = "", feet=None, window=None):
    """The paper's Fig. 3(a)/4(a) layout, written to ``path`` (PNG): x in the left column (the
    paper's), y in the right one. Rows: (1) reference ZMP, desired ZMP P_0 (and the measured
    ZMP), dF_1 of eq. (6) and the CP error; (2) F^opt and F_fix, the input of eq. (8), with the
    frozen windows shaded; (3) foot positions (reference; measured when ``feet`` is given or
    the log holds the plant state) with T_ssp^opt and the frozen T_ssp; (4) across both
    columns the SSP flag, T_dsp^opt and the scale s. The push is shaded red.

    Works on a whole-body log (``diagrams.walking.LOGGED``) and on a LIPM log
    (``diagrams.lipm_walking.LIPM_LOGGED``)."""
    if feet is None and "plant_state" in log:
        feet = measured_feet(log)
    t = log["time"]
    fig = plt.figure(figsize=(15, 12))
    grid = fig.add_gridspec(4, 2, height_ratios=[3, 2.2, 3, 1.6])
    top = fig.add_subplot(grid[0, 0])
    ax = [[top, fig.add_subplot(grid[0, 1], sharex=top)]]
    for row in (1, 2):
        ax.append([fig.add_subplot(grid[row, c], sharex=top) for c in range(2)])
    bottom = fig.add_subplot(grid[3, :], sharex=top)
    ref_feet = reference_feet(log)
    window_rows = in_frozen_window(log)
    for c, name in enumerate(AXES):
        a = ax[0][c]
        a.plot(t, log["zmp_reference"][:, c], "k--", label=f"reference ZMP $p^{{ref}}_{name}$")
        a.plot(
            t, log["desired_zmp"][:, c], "tab:green", label=f"desired ZMP $p_{name}$ (MPC $P_0$)"
        )
        if "zmp" in log:
            a.plot(t, log["zmp"][:, c], color="tab:olive", lw=0.6, alpha=0.7, label="ZMP (plant)")
        a.plot(
            t, log["footstep_displacement"][:, c], "tab:purple", label=f"$\\Delta F_{{{name},1}}$"
        )
        err = log["capture_point"][:, c] - log["cp_reference"][:, c]
        a.plot(t, err, "tab:red", label=f"CP error $\\xi_{{err,{name}}}$")
        a.set_ylabel(f"{name} [m]")
        _at_least(a)
        a.legend(loc="lower left", fontsize=7, ncol=2)
        a = ax[1][c]
        a.plot(t, log["optimal_step"][:, c], "gold", lw=2.4, label=f"$F^{{opt}}_{name}$")
        a.plot(
            t,
            log["step_update"][:, c],
            "tab:red",
            lw=0.9,
            ls="--",
            label=f"$F^{{opt}}_{{{name},fix}}$",
        )
        _at_least(a)
        lo, hi = a.get_ylim()
        a.fill_between(
            t,
            lo,
            hi,
            where=window_rows,
            color="pink",
            alpha=0.5,
            step="post",
            label="frozen window",
        )
        a.set_ylim(lo, hi)
        a.set_ylabel(f"step {name} [m]")
        a.legend(loc="lower left", fontsize=7, ncol=3)
        b = a.twinx()  # eq. (8)'s input, only where it is counted
        gap = np.abs(log["optimal_step"][:, c] - log["step_update"][:, c])
        b.plot(t, np.where(window_rows, gap, np.nan), "tab:purple", lw=1.2)
        b.set_ylim(0.0, max(0.02, 1.1 * float(np.nanmax(np.where(window_rows, gap, 0.0)))))
        b.set_ylabel("$|F^{opt} - F_{fix}|$ [m]", color="tab:purple", fontsize=8)
        a = ax[2][c]
        for side, colour in (("left", "tab:blue"), ("right", "tab:orange")):
            a.plot(t, ref_feet[side][:, c], color=colour, label=f"{side} foot {name} (reference)")
            if feet is not None:
                a.plot(
                    t,
                    feet[side][:, c],
                    color=colour,
                    ls=":",
                    label=f"{side} foot {name} (measured)",
                )
        a.set_ylabel(f"foot {name} [m]")
        _at_least(a)
        a.legend(loc="lower left", fontsize=7)
        b = a.twinx()
        b.plot(t, log["optimal_step"][:, 2], "tab:gray", lw=0.8, label=r"$T^{opt}_{ssp}$")
        b.plot(t, log["step_update"][:, 2], "k", lw=0.8, ls="--", label=r"$T_{ssp}$ (frozen)")
        b.set_ylabel("step time [s]")
        b.legend(loc="lower right", fontsize=7)
    a = bottom
    a.fill_between(t, 0, log["gait_phase"][:, 0] * 0.3, step="post", alpha=0.25, label="SSP flag")
    a.plot(t, log["dsp_time"][:, 0], "tab:brown", label=r"$T^{opt}_{dsp}$ [s]")
    a.plot(t, log["dsp_scale"][:, 0], "tab:cyan", label="scale s")
    a.set_ylabel("DSP")
    a.set_xlabel("time [s]")
    a.legend(loc="upper left", fontsize=8, ncol=3)
    push = push_window(log)
    for a in [*ax[0], *ax[1], *ax[2], bottom]:
        a.grid(True, alpha=0.4)
        if push is not None:
            a.axvspan(*push, color="tab:red", alpha=0.12)
    if window is not None:
        top.set_xlim(*window)
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def run_walking(scenario, *, title: str | None = None, window=None):
    """Build, simulate and write everything for one WalkingScenario: the HTML recording
    (when ``recording.enabled``), the PNG in the paper's layout and the npz log.

    Returns (outcome, log, summary, paths) with paths = {"html", "png", "npz"} (html None
    when not recorded)."""
    from pydrake.geometry import Meshcat

    from diagrams.walking import build_walking_simulation, simulate_walking
    from systems.meshcat_recording import save_recording

    meshcat = Meshcat() if scenario.recording.enabled else None
    sim = build_walking_simulation(scenario=scenario, meshcat=meshcat)
    outcome, log, _ = simulate_walking(sim)
    paths = {"html": None}
    if meshcat is not None:
        paths["html"] = save_recording(meshcat, scenario.html_path())
    paths["npz"] = save_log(scenario.npz_path(), log)
    feet = measured_feet(log)
    summary = summarise(log, feet)
    paths["png"] = plot_paper_layout(
        log,
        scenario.png_path(),
        title=title or f"{scenario.name}: {outcome}",
        feet=feet,
        window=window,
    )
    return outcome, log, summary, paths
