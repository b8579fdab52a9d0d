"""Walking pattern generator: reference ZMP, CP and CoM from footsteps and timing (Fig. 1).

ZMP reference p_ref(t): piecewise linear; constant on the support foot during an SSP, moving
linearly from foot to foot during a DSP (initial DSP: held at the middle of the feet, then moved
to the first support foot during the last ``t_init_shift``; final DSP: to the middle of the
feet, then constant). CP reference xi_ref(t): the backward recursion of eq. (2)/(3) with the
closed form per linear segment, ending at the final ZMP (the middle of the final feet).
CoM reference: forward integration of c_dot = omega (xi_ref - c) from the CoM reference state,
so re-planning moves the CP reference but never makes the CoM reference jump.

Online updates (at the stepping rate, ``update_period``): during SSP k, ``step_update``
(F_des, T_ssp_des) moves the landing of SSP k's swing foot and its duration (the SSP ends when
the updated T_ssp has elapsed; a T_ssp shorter than the time already spent ends it now) and
``dsp_time`` sets the DSP after SSP k (latched when SSP k ends). Unconnected inputs keep the plan.
With ``rebase_footholds`` (default) the footstep planner plans locally: a moved landing moves
all later footholds with it, and F_ref of each SSP (F_ref,1 in ``gait_phase``, the zero of
dF) is the planner's landing placed relative to the support foot in force.

Phase output ``gait_phase`` (layout and typed view in systems/gait_phase.py): SSP flag and
index, time in the phase, T_ssp, F0, F_ref,1 and the support side of the SSP, which comes from
the footstep planner's schedule (``GaitParams.first_support``), so every block that reads it
acts on the same foot whichever foot supports SSP 1.

Measured landings (optional input ``measured_foot_positions``, 4: left x, y, right x, y of the
soles, from the state estimator): once the swing foot of SSP k is more than
``measured_landing_threshold`` off its planned landing during the DSP after SSP k, and has
carried more than ``early_touchdown_force`` for ``early_touchdown_hold`` (when
``foot_normal_forces`` is connected: a foot still in the air, or one that hit the ground and
bounced off, has not landed, and following it would make its own IK target chase it; option
``measured_landing_needs_load``) (a swing leg
that lagged the plan after a push comes down 5-9 cm short of F_des and may still slide), the
landing of SSP k follows the measured foot for the rest of that DSP, and later footholds are
re-based on it. The ZMP bounds,
the CP reference and the held feet then refer to the real support foot, so the IK does not
try to stretch the legs between a planned and a real foothold (which slides the lighter foot).
Unconnected (the LIPM, whose feet land exactly): the plan is kept.

Early touchdown (optional input ``foot_normal_forces``, 2: left, right normal force from the
state estimator): when the swing foot of SSP k has carried more than ``early_touchdown_force``
for ``early_touchdown_hold``, after ``early_touchdown_phase`` of its T_ssp and more than
``early_touchdown_margin`` before it, SSP k ends at once (T_ssp = the time spent) and
its landing follows the measured foot through the DSP. After a push the pelvis may pitch so
that the recovery step's heel reaches the ground before T_ssp; without this the foot stays
"swinging" on the ground, the IK keeps driving it along the swing and the stance foot slides.

The MPC horizon (``horizon`` output, an ``MpcHorizon``): xi_ref, p_ref, the ZMP bounds per
sample from the support-foot geometry (``SupportGeometry``), the selection matrix S_f of eq. (6)
and the dF bounds; see ``build_horizon``.
"""

import bisect
import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from systems.capture_point import (
    integrate_com_linear_cp,
    natural_frequency,
)
from systems.footstep_planner import GaitParams, GaitSchedule, plan_footsteps
from systems.gait_phase import GAIT_PHASE_SIZE, NO_SUPPORT, GaitPhase
from systems.mpc_horizon import MpcHorizon, SupportGeometry, build_horizon, to_world
from systems.validation import (
    require_finite,
    require_in_range,
    require_positive,
)

__all__ = [
    "MpcHorizon",
    "PatternGeneratorParams",
    "PatternState",
    "SupportGeometry",
    "WalkingPattern",
    "WalkingPatternGenerator",
    "build_horizon",
]


@dataclass
class PatternGeneratorParams:
    """Timing of the pattern generator's sampled state."""

    update_period: float = 0.002  # period of the phase/footstep/timing update events [s]
    t_ssp_min: float = 0.3  # shortest T_ssp accepted from step_update (never < time spent) [s]
    t_dsp_min: float = 0.02  # shortest T_dsp accepted from dsp_time [s]
    # True: a moved landing shifts all later footholds with it (local footstep planning, F_ref
    # relative to the support foot in force); False: later footholds stay where pre-planned
    rebase_footholds: bool = True
    # True: the landing of each SSP becomes the measured one (input measured_foot_positions,
    # when connected) at the start of the following DSP, if it missed the plan by more than
    # measured_landing_threshold; False: the plan is kept
    measured_landings: bool = True
    # m, a landing closer to its plan than this keeps the plan; 0: every landing is re-based
    # on the measured foot, so each support foot stands where its plan is (a kept miss leaves
    # the support foot off its plan and the ZMP controller's admittance grows it from step
    # to step: docs/decisions.md, "Measured landings")
    measured_landing_threshold: float = 0.0
    # True: a landing is measured only once its foot has carried more than
    # early_touchdown_force for early_touchdown_hold (input foot_normal_forces, when
    # connected); False: from the start of the DSP, also while the foot is still in the air
    # (its IK target then follows the foot it should steer)
    measured_landing_needs_load: bool = True
    # True: an SSP ends as soon as its swing foot carries more than early_touchdown_force
    # (input foot_normal_forces, when connected) once early_touchdown_phase of its T_ssp has
    # passed, and its landing then follows the measured foot; False: the SSP runs to T_ssp
    early_touchdown: bool = True
    # N, normal force on the swing foot that counts as a touchdown (the robot weighs ~940 N;
    # a swing foot brushing the ground stays far below)
    early_touchdown_force: float = 150.0
    # -, fraction of the SSP's T_ssp in force after which a touchdown ends the SSP
    early_touchdown_phase: float = 0.5
    # s, a touchdown with less than this left of T_ssp is the landing itself and the SSP runs
    # to T_ssp (walking in place the swing foot is loaded 10-30 ms before T_ssp: ending those
    # SSPs would re-time every step of an undisturbed walk)
    early_touchdown_margin: float = 0.05
    # s, the swing foot must stay loaded this long: a foot coming down fast hits the ground
    # (1.6-1.9 kN for < 10 ms measured after a push) and bounces off; that impact alone is not
    # a touchdown
    early_touchdown_hold: float = 0.01

    def validate(self, prefix: str = "pattern") -> None:
        require_positive(f"{prefix}.update_period", self.update_period, unit="s")
        require_positive(f"{prefix}.t_ssp_min", self.t_ssp_min, unit="s")
        require_positive(f"{prefix}.t_dsp_min", self.t_dsp_min, unit="s")
        require_in_range(
            f"{prefix}.measured_landing_threshold",
            self.measured_landing_threshold,
            0.0,
            0.2,
            unit="m",
        )
        require_in_range(
            f"{prefix}.early_touchdown_force", self.early_touchdown_force, 20.0, 2000.0, unit="N"
        )
        require_in_range(f"{prefix}.early_touchdown_phase", self.early_touchdown_phase, 0.2, 1.0)
        require_in_range(
            f"{prefix}.early_touchdown_margin", self.early_touchdown_margin, 0.0, 0.3, unit="s"
        )
        require_in_range(
            f"{prefix}.early_touchdown_hold", self.early_touchdown_hold, 0.0, 0.1, unit="s"
        )


class PatternState:
    """Sampled state: the schedule in force, the pre-planned one, the CoM reference and a cache.

    A state is never changed once stored: its copies (Drake clones the abstract state at every
    update and when a Context is cloned) share the schedule and the caches;
    ``WalkingPattern.update`` gives the state it returns a schedule of its own."""

    def __init__(self, *, schedule: GaitSchedule, nominal: GaitSchedule, com, com_time: float):
        self.schedule = schedule
        self.nominal = nominal
        self.com = np.asarray(com, dtype=float).copy()
        self.com_time = float(com_time)
        self.measured_landings = -1  # the SSP whose landing follows the measured foot
        self.swing_loaded_since = None  # (SSP, time [s]) since when its swing foot is loaded
        self.landing_loaded_since = None  # (SSP, time [s]) since when its landed foot is loaded
        self._rows = None  # (segment end times, segment rows) on Python floats
        self._starts = None  # SSP start times [s] of the schedule
        self._segments = None  # the segments as arrays (``WalkingPattern.segments``)
        self._plan_offsets = {}  # plan_cp_offset's cache, shared by the copies (keyed)

    def copy(self, *, own_schedule: bool) -> "PatternState":
        """A copy; with ``own_schedule`` its schedule is a copy too (to be changed), else it
        is shared (with the caches that follow from it)."""
        out = object.__new__(PatternState)
        out.__dict__.update(self.__dict__)  # never changed in place: shared (com replaced)
        if own_schedule:
            out.schedule = self.schedule.copy()
        return out

    def __deepcopy__(self, memo):
        return self.copy(own_schedule=False)

    def schedule_changed(self) -> None:
        """Drop what follows from the schedule (after changing it)."""
        self._rows = self._starts = self._segments = None


class WalkingPattern:
    """Numpy core: segments, evaluation, phase and updates of a ``PatternState``."""

    def __init__(
        self, *, gait: GaitParams, com_height: float, params: PatternGeneratorParams | None = None
    ):
        gait.validate()
        self.params = params or PatternGeneratorParams()
        self.params.validate()
        self.gait = gait
        self.omega = natural_frequency(com_height)
        self.nominal = plan_footsteps(gait)

    def initial_state(self) -> PatternState:
        s = self.nominal
        mid = 0.5 * (s.initial_left + s.initial_right)
        return PatternState(schedule=s.copy(), nominal=s, com=mid, com_time=0.0)

    # ---- ZMP segments and the CP backward recursion (eq. 2/3) ----
    def segments(self, st: PatternState):
        """(t_begin, t_end, p_begin, p_end, slope, xi_end) of ``_build_segments`` as arrays,
        one row per segment (cached with the state)."""
        if st._segments is None:
            ends, rows = self._segment_rows(st)
            st._segments = tuple(np.array(c, dtype=float) for c in zip(*rows, strict=True))
        return st._segments

    def _segment_rows(self, st: PatternState):
        """(segment end times, rows (t_begin, t_end, p_begin, p_end, slope, xi_end)) on
        Python floats, and the SSP start times (cached with the state)."""
        if st._rows is None:
            columns = self._build_segments(st.schedule)
            st._rows = (columns[1], list(zip(*columns, strict=True)))
            st._starts = st.schedule.ssp_start_times().tolist()
        return st._rows

    def _build_segments(self, s: GaitSchedule):
        """ZMP segments (begin and end time [s], begin and end ZMP [m], slope [m/s]) and the CP
        at the end of each [m] (eq. 3 backwards from the final ZMP): six lists, one entry per
        segment, on Python floats (a re-planned step rebuilds them every tick; numpy's
        per-call cost on 2-vectors is larger than the arithmetic), in eq. (3)'s order of
        operations."""
        mid = (0.5 * (s.initial_left + s.initial_right)).tolist()
        support, landing = s.support_pos.tolist(), s.landing_pos.tolist()
        t_ssp, t_dsp = s.t_ssp.tolist(), s.t_dsp_after.tolist()
        t_init, t_shift = float(s.t_init), float(s.t_init_shift)
        tb, te = [0.0, t_init - t_shift], [t_init - t_shift, t_init]
        pb, pe = [mid, mid], [mid, support[0]]
        t = t_init
        n = len(t_ssp)
        for i in range(n):
            tb.append(t)
            te.append(t + t_ssp[i])
            pb.append(support[i])
            pe.append(support[i])
            t += t_ssp[i]
            if i < n - 1:
                nxt = support[i + 1]
            else:
                nxt = [0.5 * (a + b) for a, b in zip(support[i], landing[i], strict=True)]
            tb.append(t)
            te.append(t + t_dsp[i])
            pb.append(support[i])
            pe.append(nxt)
            t += t_dsp[i]
        w = self.omega
        slope = []
        for t0, t1, (a0, a1), (b0, b1) in zip(tb, te, pb, pe, strict=True):
            dur = t1 - t0
            slope.append(
                [(b0 - a0) / max(dur, 1e-12), (b1 - a1) / max(dur, 1e-12)]
                if dur > 0.0
                else [0.0, 0.0]
            )
        xi_end = [None] * len(tb)
        x0, x1 = pe[-1]  # after the final DSP the ZMP stays: xi ends at the final ZMP
        for j in range(len(tb) - 1, -1, -1):
            xi_end[j] = [x0, x1]
            decay = math.exp(-w * (te[j] - tb[j]))
            (a0, a1), (b0, b1), (s0, s1) = pb[j], pe[j], slope[j]
            o0, o1 = s0 / w, s1 / w
            x0, x1 = a0 + o0 + (x0 - b0 - o0) * decay, a1 + o1 + (x1 - b1 - o1) * decay
        return tb, te, pb, pe, slope, xi_end

    def evaluate(self, st: PatternState, times):
        """(p_ref, xi_ref) at ``times`` (array, s): rows (x, y)."""
        tb, te, pb, pe, slope, xi_end = self.segments(st)
        t = np.atleast_1d(np.asarray(times, dtype=float))
        j = np.clip(np.searchsorted(te, t, side="right"), 0, len(te) - 1)
        tt = np.clip(t, tb[j], te[j])[:, None]
        p = pb[j] + slope[j] * (tt - tb[j][:, None])
        off = slope[j] / self.omega
        xi = p + off + (xi_end[j] - pe[j] - off) * np.exp(self.omega * (tt - te[j][:, None]))
        return p, xi

    def reference_at(self, st: PatternState, t: float):
        """(p_ref, xi_ref) at one time t [s], each (x, y): ``evaluate`` at one time, by the
        same operations on Python floats (the same values, without numpy's per-call cost)."""
        ends, rows = self._segment_rows(st)
        t = float(t)
        tb, te, pb, pe, slope, xi_end = rows[min(bisect.bisect_right(ends, t), len(ends) - 1)]
        tt = min(max(t, tb), te)
        w = self.omega
        decay = math.exp(w * (tt - te))
        p, xi = np.empty(2), np.empty(2)
        for i in range(2):
            p[i] = pb[i] + slope[i] * (tt - tb)
            off = slope[i] / w
            xi[i] = p[i] + off + (xi_end[i] - pe[i] - off) * decay
        return p, xi

    # ---- phase clock ----
    def phase_of(self, st: PatternState, t: float):
        """``phase`` of the schedule in force in ``st`` (cached start times)."""
        self._segment_rows(st)
        return self.phase(st.schedule, t, starts=st._starts)

    @staticmethod
    def phase(s: GaitSchedule, t: float, starts=None):
        """(is_ssp, q, t_in_phase): q = 0-based index of the current SSP, or of the SSP the
        current DSP follows (-1 in the initial DSP)."""
        starts = s.ssp_start_times().tolist() if starts is None else starts
        q = bisect.bisect_right(starts, t) - 1
        if q < 0:
            return False, -1, t
        end = starts[q] + s.t_ssp[q]
        if t < end:
            return True, q, t - starts[q]
        return False, q, t - end

    # ---- sampled update (phase, footsteps, timing, CoM reference) ----
    def _move_landing(self, st: PatternState, new: PatternState, q: int, xy) -> bool:
        """Sets the landing of SSP q (and re-bases the later footholds); True if it moved."""
        s = new.schedule
        xy = np.asarray(xy, dtype=float)[:2]
        if np.max(np.abs(s.landing_pos[q] - xy)) <= 1e-7:  # ignore solver noise
            return False
        s.landing_pos[q] = xy
        if self.params.rebase_footholds:  # later footholds keep their placement
            shift = xy - st.nominal.landing_pos[q]
            s.landing_pos[q + 1 :] = st.nominal.landing_pos[q + 1 :] + shift
        s.support_pos[q + 1 :] = s.landing_pos[q:-1]
        s.lift_pos[q + 2 :] = s.landing_pos[q:-2]
        return True

    def update(
        self,
        st: PatternState,
        t: float,
        step_update=None,
        dsp_time=None,
        measured_feet=None,
        normal_forces=None,
    ) -> PatternState:
        """The state at time t from st and the inputs (None: not connected); st is not changed.

        step_update (3: F_des x, y, T_ssp_des), dsp_time (1: T_dsp after the current SSP),
        measured_feet (4: left x, y, right x, y of the soles), normal_forces (2: left, right
        contact normal force [N]; ends the SSP on an early touchdown of its swing foot)."""
        new = st.copy(own_schedule=True)
        xi_start, xi_now = self.reference_at(st, st.com_time)[1], self.reference_at(st, t)[1]
        new.com = integrate_com_linear_cp(st.com, xi_start, xi_now, self.omega, t - st.com_time)
        new.com_time = t
        is_ssp, q, t_in = self.phase_of(st, t)
        if not is_ssp:
            if measured_feet is not None and q >= 0:
                m = np.asarray(measured_feet, dtype=float)
                require_finite("measured_foot_positions", m)
                right_landed = new.schedule.support_side[q] > 0  # left support: right swung
                landed = m[2:4] if right_landed else m[0:2]
                miss = np.linalg.norm(landed - new.schedule.landing_pos[q])
                # a foot still in the air has not landed: measured only once it carries load
                # (when the forces are connected), so that its target is not the foot itself
                down = (
                    normal_forces is None
                    or not self.params.measured_landing_needs_load
                    or self._landing_loaded(new, q, t, normal_forces, right_landed)
                )
                # a foot that missed keeps being followed through the DSP: it may still be
                # sliding towards its target when the DSP begins
                if st.measured_landings == q or (
                    down and miss > self.params.measured_landing_threshold
                ):
                    new.measured_landings = q
                    if self._move_landing(st, new, q, landed):
                        new.schedule_changed()
            return new
        s = new.schedule
        changed = False
        if step_update is not None:
            u = np.asarray(step_update, dtype=float)
            require_finite("step_update", u)
            changed = self._move_landing(st, new, q, u[:2])
            t_ssp = max(float(u[2]), self.params.t_ssp_min, t_in)
            if abs(t_ssp - s.t_ssp[q]) > 1e-7:
                s.t_ssp[q] = t_ssp
                changed = True
        if dsp_time is not None and q < s.n_steps - 1:
            d = float(np.asarray(dsp_time, dtype=float).ravel()[0])
            require_finite("dsp_time", d)
            d = max(d, self.params.t_dsp_min)
            if abs(d - s.t_dsp_after[q]) > 1e-7:
                s.t_dsp_after[q] = d
                changed = True
        if (
            normal_forces is not None
            and self.params.early_touchdown
            and self._touched_down(new, q, t, t_in, normal_forces)
        ):
            s.t_ssp[q] = t_in  # the SSP ends now: the DSP after it starts at t
            if measured_feet is not None:
                new.measured_landings = q  # the DSP follows where the foot came down
            changed = True
        if changed:
            new.schedule_changed()
        return new

    def _landing_loaded(self, new, q: int, t: float, normal_forces, right: bool) -> bool:
        """True if the foot that landed after SSP q (the right one if ``right``) has carried
        more than early_touchdown_force for early_touchdown_hold (an impact that bounces off is
        not a landing; updates ``new.landing_loaded_since``)."""
        p = self.params
        f = np.asarray(normal_forces, dtype=float)
        require_finite("foot_normal_forces", f)
        if not (f[1] if right else f[0]) > p.early_touchdown_force:
            new.landing_loaded_since = None
            return False
        since = new.landing_loaded_since
        if since is None or since[0] != q:
            since = (q, t)
        new.landing_loaded_since = since
        return t - since[1] >= p.early_touchdown_hold - 1e-9

    def _touched_down(self, new, q: int, t: float, t_in: float, normal_forces) -> bool:
        """True if the swing foot of SSP q has been loaded for early_touchdown_hold, inside the
        early-touchdown window of the SSP (updates ``new.swing_loaded_since``)."""
        p = self.params
        s = new.schedule
        f = np.asarray(normal_forces, dtype=float)
        require_finite("foot_normal_forces", f)
        swing_force = f[1] if s.support_side[q] > 0 else f[0]  # left support: the right swings
        t_ssp = s.t_ssp[q]
        early = p.early_touchdown_phase * t_ssp <= t_in < t_ssp - p.early_touchdown_margin
        if not (early and swing_force > p.early_touchdown_force):
            new.swing_loaded_since = None
            return False
        since = new.swing_loaded_since  # as in the previous state (new is its copy)
        if since is None or since[0] != q:
            since = (q, t)
        new.swing_loaded_since = since
        return t - since[1] >= p.early_touchdown_hold - 1e-9

    def reference_landing(self, st: PatternState, q: int) -> np.ndarray:
        """F_ref of SSP q (0-based): the planner's landing, re-based on the support foot in force
        when ``rebase_footholds`` (the footstep planner plans locally), else the pre-planned one."""
        nom = st.nominal
        if not self.params.rebase_footholds:
            return nom.landing_pos[q].copy()
        return nom.landing_pos[q] + st.schedule.support_pos[q] - nom.support_pos[q]

    def plan_cp_offset(self, st: PatternState, q: int) -> np.ndarray:
        """The walking pattern's CP offset at the end of SSP q (0-based) for the plan:
        b = xi_ref(T_q) - F_ref,q with the landing of SSP q on F_ref,q and the footholds after
        it placed from there (the nominal gait, whatever the landing in force). xi_ref at the
        end of an SSP depends only on the ZMP after it (the DSP to the landing and the steps
        that follow), so b does not depend on T_ssp of SSP q. Cached per SSP, F_ref and the
        timing of the phases after the SSP."""
        s = st.schedule
        ref = self.reference_landing(st, q)
        key = (q, *ref, *s.t_dsp_after[q:], *s.t_ssp[q + 1 :])
        b = st._plan_offsets.get(key)
        if b is None:
            plan = PatternState(schedule=s.copy(), nominal=st.nominal, com=st.com, com_time=0.0)
            self._move_landing(st, plan, q, ref)
            xi_end = self._build_segments(plan.schedule)[5]
            b = np.array(xi_end[2 + 2 * q]) - ref  # segments: 2 initial, then SSP / DSP per step
            st._plan_offsets[key] = b
        return b.copy()

    def com_at(self, st: PatternState, t: float):
        xi_start, xi_now = self.reference_at(st, st.com_time)[1], self.reference_at(st, t)[1]
        return integrate_com_linear_cp(st.com, xi_start, xi_now, self.omega, t - st.com_time)

    # ---- outputs ----
    def gait_phase(self, st: PatternState, t: float) -> np.ndarray:
        """The ``gait_phase`` vector at t (layout: systems/gait_phase.py)."""
        s = st.schedule
        is_ssp, q, t_in = self.phase_of(st, t)
        k_next = q if is_ssp else min(q + 1, s.n_steps - 1)
        return GaitPhase(
            is_ssp=is_ssp,
            ssp_index=q + 1,
            time_in_phase=t_in,
            ssp_time=s.t_ssp[k_next],
            support_foot=s.support_pos[k_next],
            reference_landing=self.reference_landing(st, k_next),
            support_side=s.support_side[q] if q >= 0 else NO_SUPPORT,
            support_yaw=s.support_yaw[k_next],
            landing_yaw=s.landing_yaw[k_next],
        ).to_vector()

    def feet(self, st: PatternState, t: float):
        """(left, right): where each foot is now, a swinging foot reports its target."""
        s = st.schedule
        _, q, _ = self.phase_of(st, t)
        if q < 0:
            return s.initial_left.copy(), s.initial_right.copy()
        sup = s.support_pos[q]
        land = s.landing_pos[q]
        return (sup, land) if s.support_side[q] > 0 else (land, sup)

    def support_polygon(self, st: PatternState, t: float, geom: "SupportGeometry") -> np.ndarray:
        """Box (x_min, x_max, y_min, y_max) of the physical support region now (no margins;
        around the turned soles when the feet are turned)."""
        s = st.schedule
        is_ssp, q, _ = self.phase_of(st, t)
        if is_ssp:
            feet, yaws = [s.support_pos[q]], [float(s.support_yaw[q])]
        else:
            feet = list(self.feet(st, t))  # left, right
            yaws = [0.0, 0.0]
            if q >= 0:
                yaws = [float(s.support_yaw[q]), float(s.landing_yaw[q])]
                if s.support_side[q] < 0:
                    yaws.reverse()
        (lo_x, lo_y), (hi_x, hi_y) = (b.tolist() for b in geom.foot_box(np.zeros(2), margins=False))
        if any(yaws):  # turned feet: the box around their turned soles
            corners = np.array([[lo_x, lo_y], [hi_x, lo_y], [hi_x, hi_y], [lo_x, hi_y]])
            pts = np.vstack(
                [np.asarray(f) + to_world(y, corners) for f, y in zip(feet, yaws, strict=True)]
            )
            return np.array([pts[:, 0].min(), pts[:, 0].max(), pts[:, 1].min(), pts[:, 1].max()])
        xs, ys = [float(f[0]) for f in feet], [float(f[1]) for f in feet]
        return np.array([min(xs) + lo_x, max(xs) + hi_x, min(ys) + lo_y, max(ys) + hi_y])

    def horizon(self, st: PatternState, t0: float, geom: "SupportGeometry", n: int, ts: float):
        """MPC horizon at t0 (see ``build_horizon``)."""
        return build_horizon(self, st, t0, geom, n, ts)


class WalkingPatternGenerator(LeafSystem):
    """LeafSystem adapter. Inputs ``step_update`` (3), ``dsp_time`` (1),
    ``measured_foot_positions`` (4, optional), ``foot_normal_forces`` (2, optional); outputs
    ``gait_phase`` (GAIT_PHASE_SIZE, layout in systems/gait_phase.py), ``cp_reference``,
    ``zmp_reference``, ``com_reference``, ``com_velocity_reference`` (2 each), ``support_polygon``
    (4), ``foot_positions`` (4), ``plan_cp_offset`` (2: ``WalkingPattern.plan_cp_offset`` of
    the SSP in force or upcoming, the nominal CP offset of [24]'s stepping) and ``horizon``
    (abstract ``MpcHorizon`` for the CP-MPC)."""

    def __init__(
        self,
        *,
        gait: GaitParams,
        com_height: float,
        geometry: "SupportGeometry",
        horizon_samples: int,
        sample_time: float,
        params: PatternGeneratorParams | None = None,
    ):
        LeafSystem.__init__(self)
        self.core = WalkingPattern(gait=gait, com_height=com_height, params=params)
        geometry.validate()
        self.geometry = geometry
        self._n = int(horizon_samples)
        self._ts = float(sample_time)
        self._step_in = self.DeclareVectorInputPort("step_update", 3)
        self._dsp_in = self.DeclareVectorInputPort("dsp_time", 1)
        self._feet_in = self.DeclareVectorInputPort("measured_foot_positions", 4)
        self._forces_in = self.DeclareVectorInputPort("foot_normal_forces", 2)
        self._state = self.DeclareAbstractState(AbstractValue.Make(self.core.initial_state()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            self.core.params.update_period, 0.0, self._do_update
        )
        deps = {self.time_ticket(), self.all_state_ticket()}
        # (p_ref, xi_ref) at the context's time, once per time and state: three outputs read it
        self._reference = self.DeclareCacheEntry(
            "ZMP and CP reference",
            ValueProducer(
                allocate=lambda: AbstractValue.Make((np.zeros(2), np.zeros(2))),
                calc=self._calc_reference,
            ),
            deps,
        )
        outputs = [  # (name, size, calc, prerequisites) in port order
            ("gait_phase", GAIT_PHASE_SIZE, self._make_calc(self.core.gait_phase), deps),
            ("cp_reference", 2, self._make_reference_calc(1), {self._reference.ticket()}),
            ("zmp_reference", 2, self._make_reference_calc(0), {self._reference.ticket()}),
            ("com_reference", 2, self._make_calc(self.core.com_at), deps),
            (
                "com_velocity_reference",
                2,
                self._calc_com_velocity,
                deps | {self._reference.ticket()},
            ),
            (
                "support_polygon",
                4,
                self._make_calc(lambda st, t: self.core.support_polygon(st, t, geometry)),
                deps,
            ),
            (
                "foot_positions",
                4,
                self._make_calc(lambda st, t: np.concatenate(self.core.feet(st, t))),
                deps,
            ),
            ("plan_cp_offset", 2, self._make_calc(self._plan_cp_offset), deps),
        ]
        for name, size, calc, prerequisites in outputs:
            self.DeclareVectorOutputPort(
                name, BasicVector(size), calc, prerequisites_of_calc=prerequisites
            )
        self.DeclareAbstractOutputPort(
            "horizon",
            lambda: AbstractValue.Make(object()),
            self._calc_horizon,
            prerequisites_of_calc=deps,
        )

    def _calc_reference(self, context, value) -> None:
        st = context.get_abstract_state(self._state).get_value()
        value.set_value(self.core.reference_at(st, context.get_time()))

    def _make_reference_calc(self, index: int):
        def calc(context, output):
            output.SetFromVector(self._reference.Eval(context)[index])

        return calc

    def _calc_com_velocity(self, context, output) -> None:
        st = context.get_abstract_state(self._state).get_value()
        xi = self._reference.Eval(context)[1]
        output.SetFromVector(self.core.omega * (xi - self.core.com_at(st, context.get_time())))

    def _plan_cp_offset(self, st, t):
        """plan_cp_offset of the SSP in force or upcoming (the one ``gait_phase`` reports)."""
        is_ssp, q, _ = self.core.phase_of(st, t)
        k_next = q if is_ssp else min(q + 1, st.schedule.n_steps - 1)
        return self.core.plan_cp_offset(st, k_next)

    def _make_calc(self, fn):
        def calc(context, output):
            st = context.get_abstract_state(self._state).get_value()
            output.SetFromVector(fn(st, context.get_time()))

        return calc

    def _calc_horizon(self, context, output):
        st = context.get_abstract_state(self._state).get_value()
        output.set_value(
            self.core.horizon(st, context.get_time(), self.geometry, self._n, self._ts)
        )

    def _do_update(self, context, state):
        st = context.get_abstract_state(self._state).get_value()
        step = self._step_in.Eval(context) if self._step_in.HasValue(context) else None
        dsp = self._dsp_in.Eval(context) if self._dsp_in.HasValue(context) else None
        feet = None
        if self.core.params.measured_landings and self._feet_in.HasValue(context):
            feet = self._feet_in.Eval(context)
        forces = self._forces_in.Eval(context) if self._forces_in.HasValue(context) else None
        new = self.core.update(st, context.get_time(), step, dsp, feet, forces)
        state.get_mutable_abstract_state(self._state).set_value(new)
