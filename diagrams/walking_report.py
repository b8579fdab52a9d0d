"""What a walking run left behind: the signal log (npz), the measured feet, landing errors,
the run summary and the plot in the paper's layout (Fig. 3(a) / 4(a)).

- :func:`save_log` / :func:`load_log`: every logged signal (``diagrams.walking.LOGGED``) as
  arrays in one ``.npz`` (key ``time`` holds the sample times).
- :func:`measured_feet`: sole-point position and roll/pitch/yaw of each foot from the logged
  plant state (forward kinematics on a private plant).
- :func:`landings`: for each SSP, where the swing foot came down (measured, in the middle of
  the following DSP) against the stepping controller's frozen F_des at the end of the SSP.
- :func:`summarise`: pelvis height and tilt ranges, the largest landing errors, DSP times.
- :func:`plot_paper_layout`: (1) reference ZMP, desired ZMP P_0, dF_x,1 and CP error in x;
  (2) foot x trajectories (reference and measured) with the optimised step time T_ssp^opt;
  (3) the SSP flag, T_dsp in force and the scale s; the push is shaded.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from pydrake.multibody.plant import MultibodyPlant  # noqa: E402

import models  # noqa: E402
from systems.gait_phase import LEFT, SUPPORT_SIDE  # noqa: E402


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
    """Per completed SSP: swing side, planned landing (x, y: the stepping controller's F_des
    at the end of the SSP), measured sole point and orientation in the middle of the following
    DSP, and the errors."""
    feet = feet if feet is not None else measured_feet(log)
    t = log["time"]
    rows = []
    for k, _, t1, t2 in _phase_intervals(log):
        i = int(np.searchsorted(t, 0.5 * (t1 + t2)))
        i_end = max(int(np.searchsorted(t, t1)) - 1, 0)  # last sample of the SSP
        left_support = log["gait_phase"][i_end, SUPPORT_SIDE] == LEFT
        side = "right" if left_support else "left"  # the swing foot
        plan = log["step_update"][i_end, 0:2]  # F_des of the stepping controller (frozen)
        meas = feet[side][i]
        rows.append(
            {
                "ssp": k,
                "side": side,
                "time": float(t[i]),
                "planned": plan.copy(),
                "measured": meas[:2].copy(),
                "position_error": float(np.linalg.norm(meas[:2] - plan)),
                "height": float(meas[2]),
                "orientation_error": float(np.max(np.abs(meas[3:]))),
            }
        )
    return rows


def push_window(log: dict):
    """(start, end) [s] of the push in the log, or None."""
    f = np.linalg.norm(log["push_force"], axis=1)
    on = np.flatnonzero(f > 1e-9)
    return None if len(on) == 0 else (float(log["time"][on[0]]), float(log["time"][on[-1]]))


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


def plot_paper_layout(log: dict, path: str | Path, *, title: str = "", feet=None, window=None):
    """The paper's Fig. 3(a)/4(a) layout (x direction), written to ``path`` (PNG)."""
    feet = feet if feet is not None else measured_feet(log)
    t = log["time"]
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(9, 9), height_ratios=[3, 3, 1.6])
    a = ax[0]
    a.plot(t, log["zmp_reference"][:, 0], "k--", label="reference ZMP $p^{ref}_x$")
    a.plot(t, log["desired_zmp"][:, 0], "tab:green", label="desired ZMP $p_x$ (MPC $P_0$)")
    a.plot(t, log["zmp"][:, 0], color="tab:olive", lw=0.6, alpha=0.7, label="measured ZMP")
    a.plot(t, log["footstep_displacement"][:, 0], "tab:purple", label=r"$\Delta F_{x,1}$")
    err = log["capture_point"][:, 0] - log["cp_reference"][:, 0]
    a.plot(t, err, "tab:red", label=r"CP error $\xi_{err,x}$")
    a.set_ylabel("x [m]")
    a.legend(loc="lower left", fontsize=8, ncol=2)
    a = ax[1]
    for side, colour in (("left", "tab:blue"), ("right", "tab:orange")):
        a.plot(t, log[f"{side}_foot_pose"][:, 0], color=colour, label=f"{side} foot x (reference)")
        a.plot(t, feet[side][:, 0], color=colour, ls=":", label=f"{side} foot x (measured)")
    a.set_ylabel("foot x [m]")
    a.legend(loc="lower left", fontsize=8)
    b = a.twinx()
    b.plot(t, log["optimal_step"][:, 2], "tab:gray", lw=0.8, label=r"$T^{opt}_{ssp}$")
    b.plot(t, log["step_update"][:, 2], "k", lw=0.8, ls="--", label=r"$T_{ssp}$ (frozen)")
    b.set_ylabel("step time [s]")
    b.legend(loc="lower right", fontsize=8)
    a = ax[2]
    a.fill_between(t, 0, log["gait_phase"][:, 0] * 0.3, step="post", alpha=0.25, label="SSP flag")
    a.plot(t, log["dsp_time"][:, 0], "tab:brown", label=r"$T^{opt}_{dsp}$ [s]")
    a.plot(t, log["dsp_scale"][:, 0], "tab:cyan", label="scale s")
    a.set_ylabel("DSP")
    a.set_xlabel("time [s]")
    a.legend(loc="upper left", fontsize=8, ncol=3)
    push = push_window(log)
    for a in ax:
        a.grid(True, alpha=0.4)
        if push is not None:
            a.axvspan(*push, color="tab:red", alpha=0.12)
    if window is not None:
        ax[0].set_xlim(*window)
    ax[0].set_title(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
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
