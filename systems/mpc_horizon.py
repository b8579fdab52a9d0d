"""MPC horizon of the walking pattern: what the CP-MPC of eq. (6) needs over N samples.

``SupportGeometry`` holds the sole extents, the ZMP-bound margins and the footstep-displacement
(dF) bounds; ``build_horizon`` samples the pattern (``systems/pattern_generator.py``) into an
``MpcHorizon``: xi_ref and p_ref per sample, the ZMP bounds from the support-foot geometry, the
selection matrix S_f of eq. (6) (kept per bound side and axis) and the dF bounds.
"""

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from systems.capture_point import cp_discretisation
from systems.validation import require_in_range, require_nonnegative, require_positive

if TYPE_CHECKING:
    from systems.pattern_generator import PatternState, WalkingPattern


@dataclass
class SupportGeometry:
    """Sole geometry, ZMP margins (MPC bounds) and footstep-displacement (dF) bounds.

    The sole extents have no default: they are the robot's (``for_sole`` builds them from a
    robot description's sole x range and width)."""

    sole_x_back: float  # sole extent behind the ankle [m]
    sole_x_front: float  # sole extent in front of the ankle [m]
    sole_half_width: float  # sole half width [m]
    margin_back: float = 0.03  # ZMP-bound margin at the heel [m] (published bound -0.09)
    margin_front: float = 0.06  # ZMP-bound margin at the toe [m] (published bound +0.12)
    margin_side: float = 0.015  # ZMP-bound margin at the sides [m] (bound +-0.05)
    step_dx_max: float = 0.2  # |dF_x| bound about the pre-planned landing [m] (kw2024)
    step_dy_outward: float = 0.12  # dF_y bound away from the support foot [m] (kinematics)
    step_dy_inward: float = 0.05  # dF_y bound towards the support foot [m] (leg collision)
    max_footsteps: int = 3  # m_max: dF variables per axis in the MPC [-]
    freeze_time: float = 0.1  # t_freeze: the frozen window [T_fix, T_ssp] at the end of an SSP [s]
    # True: dF_1 is pinned to the landing in force (F_fix) inside the window; False (Sec. V-B):
    # dF_1 stays free there, the MPC's demand that F_nom = F_ref,1 + dF_1 of eq. (7) follows [-]
    pin_landing_in_window: bool = False

    @classmethod
    def for_sole(cls, x_range, width: float, **fields) -> "SupportGeometry":
        """The geometry of a sole spanning ``x_range`` = (back < 0, front > 0) [m] along the
        foot from the ankle and ``width`` [m] across it; the other fields as given in
        ``fields`` or their defaults."""
        return cls(
            sole_x_back=-float(x_range[0]),
            sole_x_front=float(x_range[1]),
            sole_half_width=0.5 * float(width),
            **fields,
        )

    def validate(self, prefix: str = "geometry") -> None:
        for name in (
            "sole_x_back",
            "sole_x_front",
            "sole_half_width",
            "step_dx_max",
            "step_dy_outward",
        ):
            require_positive(f"{prefix}.{name}", getattr(self, name), unit="m")
        require_in_range(
            f"{prefix}.margin_back",
            self.margin_back,
            0.0,
            self.sole_x_back,
            unit="m",
            high_open=True,
        )
        require_in_range(
            f"{prefix}.margin_front",
            self.margin_front,
            0.0,
            self.sole_x_front,
            unit="m",
            high_open=True,
        )
        require_in_range(
            f"{prefix}.margin_side",
            self.margin_side,
            0.0,
            self.sole_half_width,
            unit="m",
            high_open=True,
        )
        require_nonnegative(f"{prefix}.step_dy_inward", self.step_dy_inward, unit="m")
        require_in_range(f"{prefix}.max_footsteps", self.max_footsteps, 1, 10)
        require_nonnegative(f"{prefix}.freeze_time", self.freeze_time, unit="s")
        if not isinstance(self.pin_landing_in_window, bool):
            raise ValueError(
                f"{prefix}.pin_landing_in_window must be true or false, "
                f"got {self.pin_landing_in_window!r}"
            )

    def foot_box(self, ankle, *, margins: bool = True, yaw: float = 0.0):
        """(lower (2,), upper (2,)) corners of the ZMP region of one foot at ``ankle``, in axes
        turned by ``yaw`` from the foot's: a box in those axes whose every point lies inside
        the foot's rectangle (each side moved in by the other side's reach times |sin yaw|,
        then divided by cos yaw; the foot's own box at yaw 0)."""
        mb, mf, ms = (
            (self.margin_back, self.margin_front, self.margin_side) if margins else (0.0, 0.0, 0.0)
        )
        a = np.asarray(ankle, dtype=float)
        back, front = self.sole_x_back - mb, self.sole_x_front - mf
        side = self.sole_half_width - ms
        if yaw != 0.0:
            c, s = math.cos(yaw), abs(math.sin(yaw))
            back, front = (back - side * s) / c, (front - side * s) / c
            side = (side - max(back, front) * s) / c
            if min(back, front, side) < 0.0:
                raise ValueError(f"foot_box: yaw {yaw:g} rad leaves no box inside the foot")
        lo = a + np.array([-back, -side])
        hi = a + np.array([front, side])
        return lo, hi


@dataclass
class MpcHorizon:
    """What the CP-MPC needs at t0 (rows: horizon samples; columns x, y)."""

    t0: float  # time of the first sample [s]
    sample_time: float  # Ts [s]
    xi_ref: np.ndarray  # (N, 2) CP reference at t0 + (k+1) Ts, k = 0..N-1 [m]
    p_ref: np.ndarray  # (N, 2) ZMP reference at t0 + k Ts [m]
    p_ref_prev: np.ndarray  # (2,) ZMP reference at t0 - Ts [m]
    zmp_lb: np.ndarray  # (N, 2) ZMP lower bound before the S_f dF shift [m]
    zmp_ub: np.ndarray  # (N, 2) ZMP upper bound before the S_f dF shift [m]
    s_lower: np.ndarray  # (N, m_max, 2) S_f of eq. (6) for the lower ZMP bound, per axis
    s_upper: np.ndarray  # (N, m_max, 2) S_f of eq. (6) for the upper ZMP bound, per axis
    df_lb: np.ndarray  # (m_max, 2) lower bound of dF [m] (= upper bound when pinned)
    df_ub: np.ndarray  # (m_max, 2) upper bound of dF [m]
    df_planned: np.ndarray  # (m_max, 2) landings in force minus the pre-planned ones [m]
    t_ssp_end: float  # end of the current (or upcoming) SSP [s]
    in_ssp: bool  # t0 lies in an SSP
    first_landing: int  # 0-based SSP index whose swing landing is dF_1 (n_steps: none)
    # [rad] the axes of every position above: the world's turned by this yaw (the support
    # foot's of the SSP in force or upcoming), so that x is along that foot and the bounds
    # follow it; 0 without turning
    yaw: float = 0.0


def to_axes(yaw: float, xy) -> np.ndarray:
    """World vectors xy (..., 2) in axes turned by yaw: R(yaw)^T xy (xy itself at yaw 0)."""
    xy = np.asarray(xy, dtype=float)
    if yaw == 0.0:
        return xy
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([c * xy[..., 0] + s * xy[..., 1], -s * xy[..., 0] + c * xy[..., 1]], -1)


def to_world(yaw: float, xy) -> np.ndarray:
    """Vectors xy (..., 2) of axes turned by yaw, in world axes: R(yaw) xy."""
    return to_axes(-yaw, xy)


def build_horizon(
    core: "WalkingPattern", st: "PatternState", t0: float, geom: SupportGeometry, n: int, ts: float
) -> MpcHorizon:
    """ZMP/CP references, ZMP bounds per sample, S_f and dF bounds over N samples from t0.

    dF_j is the displacement of the j-th next landing (j = 1: the swing foot of the current SSP,
    or of the upcoming one in a DSP) from its reference F_ref (see
    ``WalkingPattern.reference_landing``). A sample whose support foot
    is landing j gets S_f[i, j] = 1 (its bounds move with dF_j) until that foot lifts again. In a
    DSP the bounds are the box of both feet: per axis the lower bound comes from the foot whose
    sole reaches lower (in the plan in force) and the upper bound from the other one, so S_f is
    kept per bound side and axis (``s_lower``, ``s_upper``, entries 0/1); the box is inside the
    true two-foot box for any dF. Unused dF are pinned to 0.

    Frozen window (the last ``freeze_time`` of an SSP, where the stepping controller holds
    F_fix): by default dF_1 keeps its leg-reach box and the bounds of the samples on landing 1
    keep moving with it, as if the step could still follow. This is Sec. V-B's reading: F^opt
    is still calculated by eq. (7) from F_nom = F_ref,1 + dF_1, so F^opt - F_fix of eq. (8)
    is the MPC's demand for a further step. The swing foot still lands at F_fix (the pattern
    follows ``step_update``), and from the touchdown on the horizon is built on the landing in
    force. Bounds on F_fix with dF_1 free would leave dF_1 in the cost term w_f ||dF||^2 only,
    i.e. dF_1 = 0 (the plan), not a demand. ``pin_landing_in_window`` pins dF_1 to the landing
    in force instead (dF_lb = dF_ub = F_fix - F_ref,1).
    """
    s = st.schedule
    nst = s.n_steps
    m = int(geom.max_footsteps)
    is_ssp0, q0, _ = core.phase_of(st, t0)
    k1 = q0 if is_ssp0 else q0 + 1
    yaw = float(s.support_yaw[min(max(k1, 0), nst - 1)])  # the horizon's axes
    times = t0 + ts * np.arange(-1, n + 1)
    _, xi_all = core.evaluate(st, times)
    xi_all = to_axes(yaw, xi_all)
    # per-sample ZMP reference: the constant ZMP that takes xi_ref(t_k) exactly to
    # xi_ref(t_k+1) under eq. (4), so that P = p_ref reproduces the CP reference
    a_d, b_d = cp_discretisation(core.omega, ts)
    p_eq = (xi_all[1:] - a_d * xi_all[:-1]) / b_d
    p_ref = p_eq[1:]
    starts = s.ssp_start_times()
    ends = starts + s.t_ssp
    boxes = {}  # foot yaw -> its box offsets in the horizon's axes

    def box(foot_yaw):
        if foot_yaw not in boxes:
            boxes[foot_yaw] = geom.foot_box(np.zeros(2), yaw=foot_yaw - yaw)
        return boxes[foot_yaw]

    def landing(q):  # (centre for the bounds, position in the schedule, dF column or -1, yaw)
        j = q - k1
        y = float(s.landing_yaw[q])
        if 0 <= j < m:
            return to_axes(yaw, core.reference_landing(st, q)), to_axes(yaw, s.landing_pos[q]), j, y
        landed = to_axes(yaw, s.landing_pos[q])
        return landed, landed, -1, y

    def support(q):
        if q >= 1 and q - 1 >= k1:
            return landing(q - 1)
        foot = to_axes(yaw, s.support_pos[q])
        return foot, foot, -1, float(s.support_yaw[q])

    ts_s = times[1 : n + 1]
    qs = np.searchsorted(starts, ts_s, side="right") - 1
    ssp = (qs >= 0) & (ts_s < ends[np.clip(qs, 0, nst - 1)])
    lb = np.empty((n, 2))
    ub = np.empty((n, 2))
    s_lo = np.zeros((n, m, 2))
    s_hi = np.zeros((n, m, 2))
    for key in sorted(set(zip(qs.tolist(), ssp.tolist(), strict=True))):
        q, in_ssp = key
        rows = np.nonzero((qs == q) & (ssp == in_ssp))[0]
        if in_ssp:
            a_c, a_p, a_j, a_y = support(q)
            b_c, b_p, b_j, b_y = a_c, a_p, a_j, a_y
        elif q < 0:
            first_left = s.support_side[0] > 0
            other = to_axes(yaw, s.initial_right if first_left else s.initial_left)
            a_c, a_p, a_j, a_y = other, other, -1, 0.0
            b_c, b_p, b_j, b_y = support(0)
        else:
            a_c, a_p, a_j, a_y = support(q)
            b_c, b_p, b_j, b_y = landing(q)
        for ax in range(2):  # DSP: box of both feet; each side from the foot that spans it
            lo_c, lo_j, lo_y = (b_c, b_j, b_y) if b_p[ax] <= a_p[ax] else (a_c, a_j, a_y)
            hi_c, hi_j, hi_y = (a_c, a_j, a_y) if b_p[ax] <= a_p[ax] else (b_c, b_j, b_y)
            lb[rows, ax] = lo_c[ax] + box(lo_y)[0][ax]
            ub[rows, ax] = hi_c[ax] + box(hi_y)[1][ax]
            if lo_j >= 0:
                s_lo[rows, lo_j, ax] = 1.0
            if hi_j >= 0:
                s_hi[rows, hi_j, ax] = 1.0
    used = np.any(s_lo > 0.0, axis=(0, 2)) | np.any(s_hi > 0.0, axis=(0, 2))
    df_lb = np.zeros((m, 2))
    df_ub = np.zeros((m, 2))
    for j in range(m):
        q = k1 + j
        if q >= nst or not used[j]:
            continue
        swing = -s.support_side[q]
        out, inw = geom.step_dy_outward, geom.step_dy_inward
        df_lb[j] = [-geom.step_dx_max, -inw if swing > 0 else -out]
        df_ub[j] = [geom.step_dx_max, out if swing > 0 else inw]
    df_planned = np.zeros((m, 2))
    for j in range(min(m, nst - k1)):
        if used[j]:
            df_planned[j] = to_axes(yaw, s.landing_pos[k1 + j] - core.reference_landing(st, k1 + j))
    in_window = is_ssp0 and ends[q0] - t0 <= geom.freeze_time
    if in_window and geom.pin_landing_in_window:
        df_lb[0] = df_ub[0] = df_planned[0]
    return MpcHorizon(
        t0=t0,
        sample_time=ts,
        xi_ref=xi_all[2:],
        p_ref=p_ref,
        p_ref_prev=p_eq[0],
        zmp_lb=lb,
        zmp_ub=ub,
        s_lower=s_lo,
        s_upper=s_hi,
        df_lb=df_lb,
        df_ub=df_ub,
        df_planned=df_planned,
        t_ssp_end=float(ends[k1]) if k1 < nst else t0,
        in_ssp=bool(is_ssp0),
        first_landing=k1,
        yaw=yaw,
    )
