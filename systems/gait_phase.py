"""Gait phase: the layout of the pattern generator's ``gait_phase`` vector and a typed view.

The pattern generator (systems/pattern_generator.py) outputs the phase of the walk as one
vector of ``GAIT_PHASE_SIZE`` entries. Blocks read it through ``GaitPhase.from_vector`` or the
named indices below, never by position, and take the support foot from ``SUPPORT_SIDE``: the
footstep planner (systems/footstep_planner.py, ``GaitParams.first_support``) is the one place
that decides which foot supports which SSP.

Layout (index, name: meaning [unit]); SSP k is the current single-support phase, or in a
double-support phase (DSP) the SSP that just ended:

- 0 ``SSP_FLAG``: 1 in an SSP, 0 in a DSP [-]
- 1 ``SSP_INDEX``: k, 1-based; 0 in the initial DSP, before SSP 1 [-]
- 2 ``TIME_IN_PHASE``: time since the current SSP or DSP began [s]
- 3 ``SSP_TIME``: T_ssp in force of the SSP in force or upcoming (SSP k in an SSP, SSP k + 1 in
  a DSP, the last SSP after it) [s]
- 4:6 ``SUPPORT_FOOT``: F0 x, y, the support foot of that same SSP [m]
- 6:8 ``REFERENCE_LANDING``: F_ref,1 x, y, the planner's landing of that SSP's swing foot (the
  zero of dF_1, eq. (6)) [m]
- 8 ``SUPPORT_SIDE``: the support foot of SSP k, ``LEFT`` (+1) or ``RIGHT`` (-1); ``NO_SUPPORT``
  (0) in the initial DSP [-]. In a DSP the foot that has just landed is the other one.
- 9 ``SUPPORT_YAW``: the yaw of that SSP's support foot F0 (the footstep planner's) [rad]
- 10 ``LANDING_YAW``: the yaw of its swing foot's landing [rad]
"""

import math
from dataclasses import dataclass

import numpy as np

from systems.validation import require_finite, require_length

LEFT = 1.0  # support-side code: the left foot supports [-]
RIGHT = -1.0  # the right foot supports [-]
NO_SUPPORT = 0.0  # no SSP yet (the initial DSP) [-]

SSP_FLAG = 0
SSP_INDEX = 1
TIME_IN_PHASE = 2
SSP_TIME = 3
SUPPORT_FOOT = slice(4, 6)
REFERENCE_LANDING = slice(6, 8)
SUPPORT_SIDE = 8
SUPPORT_YAW = 9
LANDING_YAW = 10
GAIT_PHASE_SIZE = 11

# the view of the latest vector read, per class: a tick's blocks all read the same vector, and
# a view is immutable (frozen, read-only arrays), so one view serves them all
_LAST_VIEW: dict = {}


@dataclass(frozen=True)
class GaitPhase:
    """Typed view of one ``gait_phase`` vector (see the module docstring for each entry)."""

    is_ssp: bool  # True in a single-support phase [-]
    ssp_index: int  # k: the current SSP, or the one a DSP follows; 0 before SSP 1 [-]
    time_in_phase: float  # time since the current SSP or DSP began [s]
    ssp_time: float  # T_ssp in force of the SSP in force or upcoming [s]
    support_foot: np.ndarray  # (2,) F0 of the SSP in force or upcoming [m]
    reference_landing: np.ndarray  # (2,) F_ref,1 of that SSP's swing foot [m]
    support_side: float  # LEFT (+1) / RIGHT (-1) support foot of SSP k, NO_SUPPORT (0) [-]
    support_yaw: float = 0.0  # yaw of F0 [rad]
    landing_yaw: float = 0.0  # yaw of the swing foot's landing F_ref,1 [rad]

    @classmethod
    def from_vector(cls, vector, name: str = "gait_phase") -> "GaitPhase":
        """The view of ``vector`` (GAIT_PHASE_SIZE entries); ValueError naming ``name`` if the
        size is wrong, an entry is not finite or the support side does not match the index."""
        v = vector
        if not (type(v) is np.ndarray and v.ndim == 1 and v.dtype == float):
            v = np.asarray(vector, dtype=float).ravel()
        if v.shape[0] != GAIT_PHASE_SIZE:
            require_length(name, v, GAIT_PHASE_SIZE)
        values = tuple(v.tolist())
        cached = _LAST_VIEW.get(cls)
        if cached is not None and cached[0] == values:  # every block reads the same vector
            return cached[1]
        flag, index, time_in_phase, ssp_time, f0x, f0y, f1x, f1y, side, yaw0, yaw1 = values
        if not math.isfinite(sum(values)):
            require_finite(name, v)
        support_foot, reference_landing = np.array((f0x, f0y)), np.array((f1x, f1y))
        support_foot.flags.writeable = reference_landing.flags.writeable = False  # shared
        phase = cls(
            is_ssp=flag > 0.5,
            ssp_index=int(round(index)),
            time_in_phase=time_in_phase,
            ssp_time=ssp_time,
            support_foot=support_foot,
            reference_landing=reference_landing,
            support_side=side,
            support_yaw=yaw0,
            landing_yaw=yaw1,
        )
        allowed = (NO_SUPPORT,) if phase.ssp_index < 1 else (LEFT, RIGHT)
        if phase.support_side not in allowed:
            raise ValueError(
                f"{name}[{SUPPORT_SIDE}] (support side) = {phase.support_side:g} with ssp_index"
                f" {phase.ssp_index}: must be "
                + ("0 before SSP 1" if phase.ssp_index < 1 else "+1 (left) or -1 (right)")
            )
        _LAST_VIEW[cls] = (values, phase)
        return phase

    def to_vector(self) -> np.ndarray:
        """The ``gait_phase`` vector (GAIT_PHASE_SIZE entries) of this view."""
        v = np.empty(GAIT_PHASE_SIZE)
        v[SSP_FLAG] = 1.0 if self.is_ssp else 0.0
        v[SSP_INDEX] = float(self.ssp_index)
        v[TIME_IN_PHASE] = self.time_in_phase
        v[SSP_TIME] = self.ssp_time
        v[SUPPORT_FOOT] = self.support_foot
        v[REFERENCE_LANDING] = self.reference_landing
        v[SUPPORT_SIDE] = self.support_side
        v[SUPPORT_YAW] = self.support_yaw
        v[LANDING_YAW] = self.landing_yaw
        return v

    @property
    def left_support(self) -> bool:
        """The left foot supports SSP k (in an SSP: the right foot swings)."""
        return self.support_side == LEFT

    @property
    def right_support(self) -> bool:
        """The right foot supports SSP k (in an SSP: the left foot swings)."""
        return self.support_side == RIGHT

    @property
    def swing_side(self) -> float:
        """LEFT / RIGHT code of the swing foot of SSP k (NO_SUPPORT before SSP 1) [-]."""
        return -self.support_side if self.support_side != NO_SUPPORT else NO_SUPPORT
