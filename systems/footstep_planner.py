"""Footstep planner: footholds and phase timing from a target velocity (paper Fig. 1).

The walk is: an initial DSP of ``t_init`` (the robot stands, then the ZMP moves over to the
first support foot during the last ``t_init_shift`` of it), then ``n_steps`` single-support
phases (SSPs, numbered from 1, supported alternately by each foot; ``first_support`` picks
the foot of SSP 1, the left one by default), each followed by a DSP of ``t_dsp``; the DSP
after the last SSP lasts ``t_final`` and moves the ZMP to the middle of the feet, after which
the robot stands. This planner is the one place that decides the support side of each SSP; the
pattern generator passes it on in ``gait_phase`` (systems/gait_phase.py).

The body path: heading psi_k = yaw_rate (t_ssp + t_dsp) k and point d_k = d_{k-1} +
R(psi_{k-1}) v (t_ssp + t_dsp), with v = (velocity_x, velocity_y) in the body frame (forward,
left) and d_0 = 0. The swing foot of SSP k lands at d_k + R(psi_k) (0, +-foot_y) with yaw
psi_k; the last step lands beside the support foot, with its yaw. With the default v = 0 and
no yaw rate this is the paper's walk in place (14 steps, 0.6 s SSP + 0.3 s DSP, feet at
y = +-0.1225 m).

TOCABI's limits bound the target velocity (``validate``): a landing is at most
``max_step_length`` ahead of or behind its support foot, and its lateral distance from it,
2 foot_y +- v_y (t_ssp + t_dsp), stays within [``min_foot_spacing``, ``max_foot_spacing``]
(leg collision, kinematics); a step turns by at most ``max_step_yaw``. A velocity beyond
them is an error naming the field and the allowed range, never a clipped plan.
"""

from dataclasses import dataclass

import numpy as np

from systems.gait_phase import LEFT, RIGHT
from systems.mpc_horizon import to_world as _rotate
from systems.validation import (
    require_choice,
    require_finite,
    require_in_range,
    require_nonnegative,
    require_positive,
)

__all__ = ["LEFT", "RIGHT", "GaitParams", "GaitSchedule", "plan_footsteps", "push_start_time"]


@dataclass
class GaitParams:
    """Gait of the footstep planner (defaults: the paper's 14 steps in place)."""

    n_steps: int = 14  # number of SSPs (steps) [-]
    t_ssp: float = 0.6  # nominal single-support time T_ssp [s]
    t_dsp: float = 0.3  # nominal double-support time T_dsp between steps [s]
    # initial DSP before SSP 1 [s]; 2.12 s puts "SSP 5, 70 % left" at 5.9 s as in the paper
    t_init: float = 2.12
    t_init_shift: float = 0.9  # last part of t_init in which the ZMP moves to the 1st support [s]
    t_final: float = 1.0  # DSP after the last SSP, ZMP to the middle of the feet [s]
    foot_y: float = 0.1225  # lateral ankle position of each foot, +-foot_y [m]
    velocity_x: float = 0.0  # target walking velocity forward [m/s] (0 = in place)
    velocity_y: float = 0.0  # target walking velocity to the left [m/s]
    yaw_rate: float = 0.0  # target turning rate, to the left (counter-clockwise) [rad/s]
    first_support: str = "left"  # support foot of SSP 1: "left" or "right"
    # TOCABI's limits on the plan (each step moves the body by v (t_ssp + t_dsp)):
    # largest |x| distance of a landing from the support foot [m] (0.35 m thigh and shank)
    max_step_length: float = 0.25
    # lateral ankle-to-ankle distance of a landing from the support foot [m]: at least this
    # (leg collision: 0.13 m sole width and 0.05 m clearance) ...
    min_foot_spacing: float = 0.18
    # ... and at most this (kinematics; published next-foot bound |y| <= 0.33 m)
    max_foot_spacing: float = 0.33
    # largest turn of one step [rad] (hip yaw range; the inner feet stay min_foot_spacing apart)
    max_step_yaw: float = 0.2

    def validate(self, prefix: str = "gait") -> None:
        require_in_range(f"{prefix}.n_steps", self.n_steps, 1, 1000)
        require_positive(f"{prefix}.t_ssp", self.t_ssp, unit="s")
        require_positive(f"{prefix}.t_dsp", self.t_dsp, unit="s")
        require_positive(f"{prefix}.t_init", self.t_init, unit="s")
        require_in_range(
            f"{prefix}.t_init_shift", self.t_init_shift, 0.0, self.t_init, unit="s", low_open=True
        )
        require_positive(f"{prefix}.t_final", self.t_final, unit="s")
        require_in_range(f"{prefix}.foot_y", self.foot_y, 0.0, 0.5, unit="m", low_open=True)
        require_choice(f"{prefix}.first_support", self.first_support, ["left", "right"])
        require_in_range(f"{prefix}.max_step_length", self.max_step_length, 0.0, 0.5, unit="m")
        require_in_range(
            f"{prefix}.min_foot_spacing", self.min_foot_spacing, 0.0, 2 * self.foot_y, unit="m"
        )
        require_in_range(
            f"{prefix}.max_foot_spacing", self.max_foot_spacing, 2 * self.foot_y, 0.6, unit="m"
        )
        period = self.t_ssp + self.t_dsp
        # |x| of a landing from its support foot is |v_x| period: v_x within +-L / period
        v_max = self.max_step_length / period
        require_in_range(f"{prefix}.velocity_x", self.velocity_x, -v_max, v_max, unit="m/s")
        # the lateral distance alternates 2 foot_y + |v_y| period (the foot on the side of
        # the motion) and 2 foot_y - |v_y| period (the other one): both within the spacing
        vy_max = min(
            self.max_foot_spacing - 2 * self.foot_y, 2 * self.foot_y - self.min_foot_spacing
        )
        vy_max /= period
        require_in_range(f"{prefix}.velocity_y", self.velocity_y, -vy_max, vy_max, unit="m/s")
        require_in_range(f"{prefix}.max_step_yaw", self.max_step_yaw, 0.0, 0.5, unit="rad")
        w_max = self.max_step_yaw / period
        require_in_range(f"{prefix}.yaw_rate", self.yaw_rate, -w_max, w_max, unit="rad/s")


@dataclass
class GaitSchedule:
    """Footholds and timing per SSP (arrays indexed k - 1 for SSP k = 1..n).

    support_side: +1 left / -1 right foot in support; support_pos F0 (n, 2); landing_pos F_ref
    of the swing foot (n, 2); lift_pos where the swing foot lifts off (n, 2); t_ssp (n,);
    t_dsp_after (n,) the DSP after each SSP (the last one is t_final); support_yaw,
    landing_yaw, lift_yaw (n,) the yaw of those feet [rad] (the feet start at yaw 0).
    """

    t_init: float
    t_init_shift: float
    initial_left: np.ndarray
    initial_right: np.ndarray
    support_side: np.ndarray
    support_pos: np.ndarray
    landing_pos: np.ndarray
    lift_pos: np.ndarray
    t_ssp: np.ndarray
    t_dsp_after: np.ndarray
    support_yaw: np.ndarray
    landing_yaw: np.ndarray
    lift_yaw: np.ndarray

    @property
    def n_steps(self) -> int:
        return len(self.t_ssp)

    def copy(self) -> "GaitSchedule":
        """A copy with its own arrays (the pattern generator copies one every tick)."""
        out = object.__new__(GaitSchedule)
        out.__dict__ = {
            k: v.copy() if isinstance(v, np.ndarray) else v for k, v in self.__dict__.items()
        }
        return out

    def ssp_start_times(self) -> np.ndarray:
        """Start time of every SSP [s] (index k - 1)."""
        step = self.t_ssp + self.t_dsp_after
        return self.t_init + np.concatenate(([0.0], np.cumsum(step[:-1])))

    def ssp_start_time(self, k: int) -> float:
        """Start time [s] of SSP k (1-based) on this schedule."""
        require_in_range("ssp_index", k, 1, self.n_steps)
        return float(self.ssp_start_times()[int(k) - 1])

    def end_time(self) -> float:
        """Time [s] at which the final DSP ends and the robot stands."""
        return float(self.t_init + np.sum(self.t_ssp + self.t_dsp_after))

    def feet_middle_final(self) -> np.ndarray:
        """Middle of the two feet after the last step (the final ZMP and CP) [m]."""
        return 0.5 * (self.support_pos[-1] + self.landing_pos[-1])

    def final_yaw(self) -> float:
        """Yaw of the feet after the last step [rad]."""
        return float(self.landing_yaw[-1])


def plan_footsteps(params: GaitParams) -> GaitSchedule:
    """Footholds and nominal timing for ``params`` (see module docstring)."""
    params.validate()
    n = int(params.n_steps)
    period = params.t_ssp + params.t_dsp
    v = np.array([params.velocity_x, params.velocity_y])
    turn = params.yaw_rate * period  # yaw of one step [rad]
    first = LEFT if params.first_support == "left" else RIGHT
    left = np.array([0.0, params.foot_y])
    right = np.array([0.0, -params.foot_y])
    feet = {LEFT: left.copy(), RIGHT: right.copy()}
    yaws = {LEFT: 0.0, RIGHT: 0.0}
    side = np.empty(n)
    support = np.empty((n, 2))
    landing = np.empty((n, 2))
    lift = np.empty((n, 2))
    support_yaw, landing_yaw, lift_yaw = np.empty(n), np.empty(n), np.empty(n)
    centre, heading = np.zeros(2), 0.0  # the body path d_k, psi_k
    for i in range(n):
        s = first if i % 2 == 0 else -first
        swing = -s
        side[i] = s
        support[i], support_yaw[i] = feet[s], yaws[s]
        lift[i], lift_yaw[i] = feet[swing], yaws[swing]
        if i == n - 1:  # last step: beside the support foot
            heading = yaws[s]
            centre = feet[s] - _rotate(heading, (0.0, s * params.foot_y))
        elif turn == 0.0:  # straight (the same arithmetic as before any turning)
            centre = v * period * (i + 1)
        else:
            centre = centre + _rotate(heading, v * period)
            heading = turn * (i + 1)
        landing[i] = centre + _rotate(heading, (0.0, swing * params.foot_y))
        landing_yaw[i] = heading
        feet[swing], yaws[swing] = landing[i].copy(), heading
    t_dsp_after = np.full(n, params.t_dsp)
    t_dsp_after[-1] = params.t_final
    sched = GaitSchedule(
        t_init=params.t_init,
        t_init_shift=params.t_init_shift,
        initial_left=left,
        initial_right=right,
        support_side=side,
        support_pos=support,
        landing_pos=landing,
        lift_pos=lift,
        t_ssp=np.full(n, params.t_ssp),
        t_dsp_after=t_dsp_after,
        support_yaw=support_yaw,
        landing_yaw=landing_yaw,
        lift_yaw=lift_yaw,
    )
    require_finite("gait schedule", sched.landing_pos)
    require_nonnegative("gait schedule t_ssp", sched.t_ssp)
    return sched


def push_start_time(params: GaitParams, *, ssp_index: int, fraction_left: float) -> float:
    """Instant [s] when ``fraction_left`` of the NOMINAL SSP ``ssp_index`` is left (conventions).

    t = t_start(k) + (1 - p) T_ssp_nominal on the unperturbed schedule.
    """
    require_in_range("fraction_left", fraction_left, 0.0, 1.0)
    sched = plan_footsteps(params)
    return sched.ssp_start_time(ssp_index) + (1.0 - fraction_left) * params.t_ssp
