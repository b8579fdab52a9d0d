"""Swing-foot trajectory: cubic x/y to the stepping controller's F_des, re-targeted online.

The paper (Sec. VI-B): "the reference foot trajectories are interpolated using the cubic
polynomial function from the initial swing foot position to F_x^des", with F^des and
T_ssp^opt from the stepping controller, eq. (7), changing during the swing.

- x, y: a cubic Hermite segment from (p0, v0) at t0 to (F_des, 0) at T_ssp. The first segment
  of an SSP starts at the lift-off point with zero velocity at t0 = 0. When F_des or T_ssp
  changes mid-swing, a new segment starts from the CURRENT position and velocity of the old
  one, so that position and velocity stay continuous and the foot still lands on the new
  target, at zero velocity, at the new T_ssp. Changes with less than `retarget_lock_time`
  left are ignored (the stepping controller freezes 0.1 s before landing anyway).
- z: cubic up to the apex and cubic down to the ground (the published profile, apex 0.055 m),
  as a function of a normalised phase s in [0, 1], s = t / T_ssp nominally, run over
  s in [0, touchdown_phase]: with touchdown_phase < 1 the height reference is on the ground,
  at rest, for the last part of the SSP. x, y reach F_des at horizontal_phase T_ssp or
  horizontal_lead_time before T_ssp, whichever is earlier (at least retarget_lock_time after a
  re-target), and hold. All three default to the published timing (1, 1 and 0 s).
  horizontal_lead_time = the stepping controller's freeze time, 0.1 s (after which F_des
  does not move) leaves the leg the last 0.1 s of the swing to settle on F_des; measured on
  the whole-body walk in place without a push, methods 3 and 4 (whose F_des moves 30-95 mm in
  the last 0.3 s of the SSP) then land within 16.3 and 9.8 mm instead of 33.1 and 29.9 mm,
  the proposed method within 9.1 mm instead of 4.0 mm, and in the paper's Fig. 3(a) push the
  proposed method survives but steps back to x = -0.354 m (dF_1 on its -0.2 m bound for two
  steps) instead of -0.157 m (docs/decisions.md, "Method 2's landings"), so it is off.
  Measured (whole-body walk in place, 14 steps): with the joint PD's inertial feed-forward
  (systems/joint_pd.py) the feet land within 3.6 mm of F_des at the published timing (17-22 mm
  without it). Without the feed-forward, touchdown_phase 0.9 lands within 8 mm, but the
  paper's Fig. 3(a) push is then not survived (the foot is on the ground while the stepping
  controller still moves F_des), so the defaults stay at the published timing.
  On a change of T_ssp the phase is re-timed from its current value and rate:
  s(t0 + tau) = s0 + sd0 tau + c tau^2 with s(T_ssp) = 1, so z and zdot stay continuous and
  the foot lands at T_ssp with zero vertical velocity. If that quadratic would not be
  monotone (T_ssp lengthened a lot late in the swing), s is re-timed linearly instead
  (z continuous, zdot jumps). Either way s stays in [0, 1], so z >= stance_z.
- orientation: flat (roll = pitch = 0); the swing foot turns from its lift-off yaw to its
  landing's (the gait phase's landing yaw, from the footstep planner, plus `foot_yaw`) along
  the height phase, and a foot on the ground holds its yaw. With `follow_measured_yaw`
  (input `foot_yaws`, the measured yaw of each sole) the stance foot's yaw target becomes its
  measured yaw when an SSP begins (after the DSP, the foot has settled): a stance foot that
  slipped in yaw is then targeted where it really is, so the IK's joint angles put the swing
  foot at its planned yaw in the world and the slip does not carry over from step to step.
  (Following the measured yaw all the time would also follow a foot twisting at touchdown.)
- landing: when the SSP ends (gait_phase turns to DSP) the swing foot is held where it was
  last commanded, on the ground: F_des after a full swing; short of it when the SSP ended
  early (the pattern generator ends it on an early touchdown), so the target does not jump.
- feet hold still in DSP; the support foot holds still in SSP, except that a foot on the
  ground moves (at most `foothold_follow_speed`) to the foothold the pattern generator reports
  in `foot_positions`, which is the MEASURED landing once the DSP has begun (see
  systems/pattern_generator.py): the IK then targets the foot where it really is.

Timing: the time in the SSP is the gait phase's time in phase; the landing time is the
pattern generator's T_ssp in force, the gait phase's SSP_TIME (`landing_time_source =
"gait_phase"`, default: the pattern generator owns the clock that ends the SSP), or
step_update[2]. The target is step_update[0:2] (F_des), or the gait phase's F_ref,1 when
`step_update` is not connected. The swing foot of an SSP is the one opposite the gait phase's
support side (systems/gait_phase.py).

Ports of `SwingFootTrajectory`:
- inputs: `gait_phase` (systems/gait_phase.py), `step_update` (3: F_des x, y, T_ssp_des;
  optional), `foot_positions` (4: left x, y, right x, y; optional: on the first call the held
  foot positions, else the constructor's `initial_left_xy`/`initial_right_xy`; later the
  footholds that the feet on the ground follow), `foot_yaws` (2: left, right measured sole
  yaw [rad]; optional, read with `follow_measured_yaw`).
- outputs: `foot_yaw_targets` (2: the yaw targets of the left, right foot [rad]),
  `pelvis_orientation` (3: roll 0, pitch 0 and the mean yaw of the two foot targets,
  the whole-body IK's pelvis target: the pelvis turns with the feet),
  `left_foot_pose`, `right_foot_pose` (4: x, y, z, yaw; the desired position of the
  foot reference point and the yaw, world frame; roll = pitch = 0), `left_foot_velocity`,
  `right_foot_velocity` (3: xdot, ydot, zdot), `left_foot_acceleration`,
  `right_foot_acceleration` (3). The reference point is the point of the sole directly below
  the ankle joint; its z on the ground is `stance_z` (0.0; the ankle joint is 0.1585 m above).

State (discrete, one vector; see `_I`): the held position of each foot, the lift-off point and
the current Hermite segment, updated by a periodic event at `control_period` (SSP start latches
the lift-off, a change of step_update re-targets, SSP end lands). Outputs are computed on demand:
they apply the same update logic to the current inputs first, so they never lag the state.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from systems.gait_phase import GAIT_PHASE_SIZE, GaitPhase
from systems.validation import (
    require_all_finite,
    require_choice,
    require_finite,
    require_in_range,
    require_length,
)


@dataclass
class SwingFootParams:
    """Parameters of the swing-foot trajectory."""

    apex_height: float = 0.06  # m, swing apex above the higher of lift-off/landing (pub. 0.055)
    # -, phase s of the swing at which the height reference reaches the ground (zero vertical
    # velocity), 1 = at T_ssp (published); < 1 gives the lagging leg time to touch down and load
    # the foot before the DSP begins (see the module docstring for what it does and costs)
    touchdown_phase: float = 1.0
    # -, fraction of T_ssp at which x, y reach F_des (zero velocity; held from there), 1 = at
    # T_ssp; <= touchdown_phase, so the foot does not touch down while it still moves sideways
    horizontal_phase: float = 1.0
    # s, x, y reach F_des at the latest this long before T_ssp; 0 = x, y to T_ssp (the
    # published timing). The stepping controller's freeze_time (0.1 s) would leave the last
    # part of the swing to lower the foot onto a target that no longer moves (measured in the
    # module docstring: the baselines land closer, the proposed method's Fig. 3(a) changes)
    horizontal_lead_time: float = 0.0
    stance_z: float = 0.0  # m, z of the foot reference point when the foot is on the ground
    foot_yaw: float = 0.0  # rad, added to the planned yaw of every landing (0: the plan's)
    # True: the stance foot's yaw target is its measured yaw (input foot_yaws) from the start
    # of each SSP; False: a foot on the ground holds the planned yaw it landed with
    follow_measured_yaw: bool = False
    retarget_lock_time: float = 0.02  # s, no re-targeting when less than this is left of the SSP
    retarget_tolerance: float = 1e-9  # m or s, smaller changes of F_des / T_ssp are ignored
    # m/s, a foot on the ground follows the pattern generator's foothold (`foot_positions`,
    # e.g. a measured landing) at most this fast; 0 = hold where it landed (F_des)
    foothold_follow_speed: float = 0.5
    landing_time_source: str = "gait_phase"  # "gait_phase" (T_ssp in force) or "step_update"

    def validate(self, prefix: str = "swing_foot") -> None:
        require_in_range(f"{prefix}.apex_height", self.apex_height, 0.02, 0.15, unit="m")
        require_in_range(f"{prefix}.touchdown_phase", self.touchdown_phase, 0.5, 1.0)
        require_in_range(
            f"{prefix}.horizontal_phase", self.horizontal_phase, 0.5, self.touchdown_phase
        )
        require_in_range(
            f"{prefix}.horizontal_lead_time", self.horizontal_lead_time, 0.0, 0.3, unit="s"
        )
        require_in_range(f"{prefix}.stance_z", self.stance_z, 0.0, 0.5, unit="m")
        require_in_range(f"{prefix}.foot_yaw", self.foot_yaw, -np.pi, np.pi, unit="rad")
        require_in_range(
            f"{prefix}.retarget_lock_time", self.retarget_lock_time, 1e-3, 0.2, unit="s"
        )
        require_in_range(f"{prefix}.retarget_tolerance", self.retarget_tolerance, 0.0, 1e-3)
        require_in_range(
            f"{prefix}.foothold_follow_speed", self.foothold_follow_speed, 0.0, 5.0, unit="m/s"
        )
        require_choice(
            f"{prefix}.landing_time_source", self.landing_time_source, ["gait_phase", "step_update"]
        )


class _I:
    """Layout of the state vector."""

    INIT = 0  # 1.0 once the held positions are initialised
    ACTIVE = 1  # 1.0 while a swing is in progress
    RIGHT = 2  # 1.0 if the right foot swings
    K = 3  # ssp index of the swing in progress
    HELD_L = slice(4, 7)  # held left foot x, y, z
    HELD_R = slice(7, 10)  # held right foot x, y, z
    LIFT = slice(10, 13)  # lift-off point x, y, z
    T0 = 13  # start time (in SSP) of the current Hermite segment
    P0 = slice(14, 16)  # its start position x, y
    V0 = slice(16, 18)  # its start velocity x, y
    TARGET = slice(18, 20)  # its end position (F_des x, y)
    T = 20  # its end time (T_ssp)
    S0 = 21  # height phase at T0
    SD0 = 22  # height phase rate ds/dt at T0
    LAST_T = 23  # time in SSP of the last update during the swing
    HELD_YAW = slice(24, 26)  # yaw target of the left, right foot on the ground
    LIFT_YAW = 26  # yaw target of the swing foot at lift-off
    TARGET_YAW = 27  # yaw of its landing (the gait phase's landing yaw + foot_yaw)
    SIZE = 28


def cubic_hermite(p0, v0, p1, v1, t0: float, t1: float, t: float):
    """Cubic through (p0, v0) at t0 and (p1, v1) at t1; returns position, velocity, accel at t.

    Per component of the (equal-length) vectors; t is clamped to [t0, t1].
    """
    d = t1 - t0
    u = min(max((t - t0) / d, 0.0), 1.0)
    u2, u3 = u * u, u * u * u
    h00, h10, h01, h11 = 2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2
    g00, g10, g01, g11 = 6 * u2 - 6 * u, 3 * u2 - 4 * u + 1, -6 * u2 + 6 * u, 3 * u2 - 2 * u
    k00, k10, k01, k11 = 12 * u - 6, 6 * u - 4, -12 * u + 6, 6 * u - 2
    n = len(p0)
    p, v, a = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        a0, b0, a1, b1 = float(p0[i]), d * float(v0[i]), float(p1[i]), d * float(v1[i])
        p[i] = h00 * a0 + h10 * b0 + h01 * a1 + h11 * b1
        v[i] = (g00 * a0 + g10 * b0 + g01 * a1 + g11 * b1) / d
        a[i] = (k00 * a0 + k10 * b0 + k01 * a1 + k11 * b1) / (d * d)
    return p, v, a


def height_profile(s: float, z_lift: float, z_land: float, apex: float):
    """Swing height z(s) and dz/ds, d2z/ds2 for the phase s in [0, 1].

    Cubic from z_lift up to z_top = max(z_lift, z_land) + apex at s = 0.5, cubic down to z_land
    at s = 1, zero slope at s = 0, 0.5, 1. Each piece is monotone, so z >= min(z_lift, z_land).
    """
    s = min(max(s, 0.0), 1.0)
    z_top = max(z_lift, z_land) + apex
    if s <= 0.5:
        z_a, dz, u = z_lift, z_top - z_lift, 2.0 * s
    else:
        z_a, dz, u = z_top, z_land - z_top, 2.0 * s - 1.0
    z = z_a + dz * (3 * u * u - 2 * u**3)
    dz_ds = dz * (6 * u - 6 * u * u) * 2.0
    d2z_ds2 = dz * (6 - 12 * u) * 4.0
    return z, dz_ds, d2z_ds2


class SwingFootCore:
    """Numpy core: `advance` applies the update logic, `evaluate` gives poses and rates.
    ``control_period`` [s]: the update period (the walking loop's control period);
    ``initial_left_xy``, ``initial_right_xy`` [m]: where the feet stand before the first step
    (until measured foot positions are connected)."""

    def __init__(
        self,
        *,
        params: SwingFootParams,
        control_period: float = 0.0005,
        initial_left_xy=(0.0, 0.1225),
        initial_right_xy=(0.0, -0.1225),
    ):
        params.validate()
        require_in_range("swing_foot control_period", control_period, 1e-5, 0.01, unit="s")
        for name, value in (
            ("initial_left_xy", initial_left_xy),
            ("initial_right_xy", initial_right_xy),
        ):
            require_length(f"swing_foot {name}", value, 2)
            require_finite(f"swing_foot {name}", value)
        self.params = params
        self.control_period = float(control_period)
        self.initial_xy = (np.array(initial_left_xy, float), np.array(initial_right_xy, float))

    def initial_state(self) -> np.ndarray:
        x = np.zeros(_I.SIZE)
        p = self.params
        x[_I.HELD_L] = [*self.initial_xy[0], p.stance_z]
        x[_I.HELD_R] = [*self.initial_xy[1], p.stance_z]
        x[_I.HELD_YAW] = p.foot_yaw
        x[_I.LIFT_YAW] = x[_I.TARGET_YAW] = p.foot_yaw
        x[_I.T] = 1.0
        return x

    def advance(
        self, x, gait_phase, target_xy, landing_time, foot_positions=None, foot_yaws=None
    ) -> np.ndarray:
        """New state from state x and the inputs (pure: x is not modified).

        gait_phase: the ``gait_phase`` vector (systems/gait_phase.py); target_xy: F_des (2);
        landing_time: T_ssp in force; foot_positions (4) initialise the held feet on the first
        call, if given, and later a foot on the ground moves towards its foot_positions entry
        at no more than foothold_follow_speed (a landing the pattern generator replaced by the
        measured one); foot_yaws (2: left, right measured yaw [rad]) give the stance foot's
        yaw target at the start of an SSP with ``follow_measured_yaw``.
        """
        p = self.params
        x = np.array(x, dtype=float)
        gait_phase = np.asarray(gait_phase, dtype=float)
        require_all_finite(
            (
                ("gait_phase", gait_phase),
                ("swing target F_des", target_xy),
                ("swing landing time T_ssp", landing_time),
            )
        )
        if x[_I.INIT] < 0.5:
            if foot_positions is not None:
                require_finite("foot_positions", foot_positions)
                x[_I.HELD_L] = [foot_positions[0], foot_positions[1], p.stance_z]
                x[_I.HELD_R] = [foot_positions[2], foot_positions[3], p.stance_z]
            x[_I.INIT] = 1.0
            follow = False  # the feet start where they are
        else:
            follow = foot_positions is not None and p.foothold_follow_speed > 0.0
        phase = GaitPhase.from_vector(gait_phase)
        is_ssp, k, t = phase.is_ssp, phase.ssp_index, phase.time_in_phase
        if x[_I.ACTIVE] > 0.5 and (not is_ssp or k != int(x[_I.K])):
            # Landing: the swing ends where it was last commanded (its target, F_des, when it
            # ran to T_ssp; short of it when the SSP ended early), on the ground.
            held = _I.HELD_R if x[_I.RIGHT] > 0.5 else _I.HELD_L
            if x[_I.LAST_T] >= self._xy_end(x) - 2.0 * self.control_period:  # ran to its end
                xy = x[_I.TARGET].copy()
            else:
                o = 10 if x[_I.RIGHT] > 0.5 else 0
                xy = self.evaluate(x, x[_I.LAST_T])[o : o + 2]
            x[held] = [xy[0], xy[1], p.stance_z]
            x[_I.HELD_YAW.start + (1 if x[_I.RIGHT] > 0.5 else 0)] = x[_I.TARGET_YAW]
            x[_I.ACTIVE] = 0.0
        if follow:  # feet on the ground move to the generator's footholds, rate-limited
            swing_side = phase.left_support if is_ssp else None  # True: the right foot swings
            step = p.foothold_follow_speed * self.control_period
            for right, held in ((False, _I.HELD_L), (True, _I.HELD_R)):
                if right == swing_side:
                    continue
                goal = np.asarray(foot_positions[2:4] if right else foot_positions[0:2], float)
                d = goal - x[held][:2]
                n = float(np.hypot(d[0], d[1]))
                if n > 1e-12:
                    x[held.start : held.start + 2] += d * min(1.0, step / n)
        if not is_ssp:
            return x
        lock = p.retarget_lock_time
        if x[_I.ACTIVE] < 0.5:
            if k < 1:
                raise ValueError(f"gait_phase: SSP with ssp_index = {k}: must be >= 1")
            right = phase.left_support  # left support: the right foot swings
            held = _I.HELD_R if right else _I.HELD_L
            x[_I.ACTIVE], x[_I.RIGHT], x[_I.K] = 1.0, float(right), float(k)
            x[_I.LIFT] = x[held]
            x[_I.LIFT_YAW] = x[_I.HELD_YAW.start + int(right)]
            x[_I.TARGET_YAW] = phase.landing_yaw + p.foot_yaw
            if p.follow_measured_yaw and foot_yaws is not None:  # the stance foot as it stands
                require_finite("foot_yaws", foot_yaws)
                stance = int(not right)
                planned = x[_I.HELD_YAW.start + stance]  # may be past +-pi: unwrap to it
                measured = float(foot_yaws[stance])
                x[_I.HELD_YAW.start + stance] = measured + 2 * math.pi * round(
                    (planned - measured) / (2 * math.pi)
                )
            x[_I.T0], x[_I.S0] = 0.0, 0.0
            x[_I.P0] = x[held][:2]
            x[_I.V0] = 0.0
            x[_I.TARGET] = target_xy
            x[_I.T] = max(float(landing_time), t + lock, lock)
            x[_I.SD0] = 1.0 / x[_I.T]
            x[_I.LAST_T] = t
            return x
        x[_I.LAST_T] = t
        tol = p.retarget_tolerance
        changed = (
            abs(target_xy[0] - x[18]) > tol
            or abs(target_xy[1] - x[19]) > tol
            or abs(landing_time - x[_I.T]) > tol
        )
        t_c = min(max(t, x[_I.T0]), x[_I.T])
        if changed and x[_I.T] - t_c > lock:
            pos, vel, _ = cubic_hermite(
                x[_I.P0], x[_I.V0], x[_I.TARGET], np.zeros(2), x[_I.T0], self._xy_end(x), t_c
            )
            s, sd, _ = self._phase(x, t_c)
            x[_I.T0], x[_I.P0], x[_I.V0], x[_I.S0] = t_c, pos, vel, s
            x[_I.TARGET] = target_xy
            x[_I.T] = max(float(landing_time), t_c + lock)
            # Keep ds/dt continuous (quadratic phase) if the phase then stays monotone, i.e.
            # ds/dt <= 2 (1 - s) / D; else re-time linearly (z continuous, zdot jumps).
            remaining = x[_I.T] - t_c
            x[_I.SD0] = sd if sd <= 2.0 * (1.0 - s) / remaining else (1.0 - s) / remaining
        return x

    def _xy_end(self, x) -> float:
        """End time of the x, y segment: horizontal_phase T_ssp or T_ssp -
        horizontal_lead_time, whichever is earlier, but at least retarget_lock_time after the
        segment's start (and at most T_ssp)."""
        p = self.params
        end = min(p.horizontal_phase * x[_I.T], x[_I.T] - p.horizontal_lead_time)
        return min(max(end, x[_I.T0] + p.retarget_lock_time), x[_I.T])

    def _height(self, x, s):
        """z, dz/ds, d2z/ds2 at phase s: the height profile run over s in [0, touchdown_phase]
        (on the ground, at rest, from there to s = 1)."""
        p = self.params
        f = p.touchdown_phase
        z, dz, d2z = height_profile(min(s / f, 1.0), x[_I.LIFT][2], p.stance_z, p.apex_height)
        return z, dz / f, d2z / (f * f)

    @staticmethod
    def _phase(x, t):
        """Height phase s(t), ds/dt, d2s/dt2 of the current segment.

        s(t0 + tau) = s0 + sd0 tau + c tau^2 with s(T) = 1 (c = 0 for a nominal swing).
        """
        t0, s0, sd0, T = x[_I.T0], x[_I.S0], x[_I.SD0], x[_I.T]
        d = T - t0
        c = (1.0 - s0 - sd0 * d) / (d * d)
        tau = min(max(t, t0), T) - t0
        if t >= T:
            return 1.0, 0.0, 0.0
        return s0 + sd0 * tau + c * tau * tau, sd0 + 2.0 * c * tau, 2.0 * c

    def evaluate(self, x, t_in_phase: float):
        """Poses (4: x, y, z, yaw), velocities (3), accelerations (3) of the left, right foot.

        Returns a 20-vector [pose_L, vel_L, acc_L, pose_R, vel_R, acc_R].
        """
        out = np.zeros(20)
        out[0:3], out[10:13] = x[_I.HELD_L], x[_I.HELD_R]
        out[3], out[13] = x[_I.HELD_YAW]
        if x[_I.ACTIVE] > 0.5:
            t = min(max(float(t_in_phase), x[_I.T0]), x[_I.T])
            t_xy = self._xy_end(x)
            pos, vel, acc = cubic_hermite(
                x[_I.P0], x[_I.V0], x[_I.TARGET], np.zeros(2), x[_I.T0], t_xy, t
            )
            if t >= t_xy:
                vel, acc = np.zeros(2), np.zeros(2)
            s, sd, sdd = self._phase(x, t)
            z, dz, d2z = self._height(x, s)
            o = 10 if x[_I.RIGHT] > 0.5 else 0
            out[o : o + 3] = [pos[0], pos[1], z]
            yaw0, yaw1 = x[_I.LIFT_YAW], x[_I.TARGET_YAW]
            if yaw0 != yaw1:  # turns from its lift-off yaw to the landing's (smoothstep in s)
                u = min(max(s, 0.0), 1.0)
                out[o + 3] = yaw0 + (yaw1 - yaw0) * u * u * (3 - 2 * u)
            else:
                out[o + 3] = yaw1
            out[o + 4 : o + 7] = [vel[0], vel[1], dz * sd]
            out[o + 7 : o + 10] = [acc[0], acc[1], d2z * sd * sd + dz * sdd]
        return out


def pelvis_orientation(poses) -> np.ndarray:
    """(roll, pitch, yaw) of the pelvis target for the feet of ``SwingFootCore.evaluate``
    (a 20-vector): upright, turned to the mean of the two foot yaws [rad]."""
    return np.array([0.0, 0.0, 0.5 * (poses[3] + poses[13])])


class SwingFootTrajectory(LeafSystem):
    """Desired poses, velocities and accelerations of both feet (see the module docstring)."""

    def __init__(
        self,
        *,
        params: SwingFootParams | None = None,
        control_period: float = 0.0005,
        initial_left_xy=(0.0, 0.1225),
        initial_right_xy=(0.0, -0.1225),
    ):
        super().__init__()
        self._core = SwingFootCore(
            params=params or SwingFootParams(),
            control_period=control_period,
            initial_left_xy=initial_left_xy,
            initial_right_xy=initial_right_xy,
        )
        self._p = self._core.params
        self._gait = self.DeclareVectorInputPort("gait_phase", GAIT_PHASE_SIZE)
        self._step = self.DeclareVectorInputPort("step_update", 3)
        self._feet = self.DeclareVectorInputPort("foot_positions", 4)
        self._yaws = self.DeclareVectorInputPort("foot_yaws", 2)
        self._xd = self.DeclareDiscreteState(self._core.initial_state())
        self.DeclarePeriodicDiscreteUpdateEvent(self._core.control_period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        # the state after this tick's inputs, shared by the update and the outputs (one
        # advance per tick), and the outputs evaluated at it
        self._next = self.DeclareCacheEntry(
            "swing foot state advanced by the inputs",
            ValueProducer(allocate=lambda: AbstractValue.Make((None, None)), calc=self._advance),
            {self.xd_ticket(), self.all_input_ports_ticket()},
        )
        self._cache = self.DeclareCacheEntry(
            "swing foot poses and rates",
            ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros(20)), calc=self._calc),
            {self._next.ticket()},
        )
        ticket = {self._cache.ticket()}
        self.DeclareVectorOutputPort(
            "foot_yaw_targets",
            2,
            lambda c, out: out.SetFromVector(self._cache.Eval(c)[[3, 13]]),
            prerequisites_of_calc=ticket,
        )
        self.DeclareVectorOutputPort(
            "pelvis_orientation",
            3,
            lambda c, out: out.SetFromVector(pelvis_orientation(self._cache.Eval(c))),
            prerequisites_of_calc=ticket,
        )
        for side, o in (("left", 0), ("right", 10)):
            for name, lo, n in (("pose", 0, 4), ("velocity", 4, 3), ("acceleration", 7, 3)):
                self.DeclareVectorOutputPort(
                    f"{side}_foot_{name}",
                    n,
                    lambda c, out, a=o + lo, n=n: out.SetFromVector(self._cache.Eval(c)[a : a + n]),
                    prerequisites_of_calc=ticket,
                )

    def _advance(self, context, abstract_value) -> None:
        """(advanced state, gait phase view) at this context."""
        gait = self._gait.Eval(context)
        phase = GaitPhase.from_vector(gait)
        if self._step.HasValue(context):
            step = self._step.Eval(context)
            require_finite("step_update", step)
            target = step[0:2]
            landing = step[2] if self._p.landing_time_source == "step_update" else phase.ssp_time
        else:
            target, landing = phase.reference_landing, phase.ssp_time
        feet = self._feet.Eval(context) if self._feet.HasValue(context) else None
        yaws = None
        if self._p.follow_measured_yaw and self._yaws.HasValue(context):
            yaws = self._yaws.Eval(context)
        x = context.get_discrete_state(self._xd).get_value()
        new = self._core.advance(x, gait, target, float(landing), feet, yaws)
        abstract_value.set_value((new, phase))

    def _update(self, context, discrete_state):
        x, _ = self._next.Eval(context)
        discrete_state.get_mutable_vector(self._xd).SetFromVector(x)

    def _calc(self, context, abstract_value):
        x, phase = self._next.Eval(context)
        abstract_value.set_value(self._core.evaluate(x, phase.time_in_phase))
