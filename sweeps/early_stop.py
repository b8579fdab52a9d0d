"""Early end of a sweep trial whose outcome is decided: the robot has recovered from the push.

A trial is *recovered* at time t when, for the last ``hold_time`` seconds, all of these held
at every check (every ``check_period``), starting no earlier than the end of the push:

- the CP error to its reference, |xi - xi_ref|, is at most ``cp_error_max``;
- in an SSP, the stepping controller's landing is on the plan: |F_des - F_ref,1| is at most
  ``step_shift_max`` (footholds are planned relative to the support foot, so a walk that has
  stepped away and is back on its relative plan counts);
- the step timing is nominal: the SSP time in force and the DSP time are within
  ``timing_tolerance`` of the scenario's t_ssp and t_dsp;
- whole body only (``tilt_max`` not None): the pelvis and upper-body tilt are at most
  ``tilt_max``.

A recovered trial is counted as survived and its simulation stops. The walk after that point
is the unpushed walk, translated, to within these bounds. ``RecoveryWatch`` is the numpy
core (fed one sample per check); the backends feed it from the Simulator monitor. In
``observe`` mode the watch only records when it would have stopped (the validation script
runs the full trial once and gets both outcomes from it; the early-stopped run is that run's
prefix, tested in tests/test_early_stop.py).

No "decided fallen" criterion: the fall detectors already end a fallen trial.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

from systems.validation import require_nonnegative, require_positive


@dataclass(frozen=True)
class EarlyStopParams:
    """Bounds of the recovered state (see the module docstring)."""

    hold_time: float = 1.8  # [s] the bounds must hold this long (two nominal step cycles)
    cp_error_max: float = 0.01  # [m] |xi - xi_ref|
    step_shift_max: float = 0.01  # [m] |F_des - F_ref,1| in an SSP
    timing_tolerance: float = 0.005  # [s] |T_ssp - t_ssp|, |T_dsp - t_dsp|
    tilt_max: float | None = None  # [rad] pelvis / upper-body tilt; None: not checked (LIPM)
    check_period: float = 0.01  # [s] time between two checks

    def validate(self, prefix: str = "early_stop") -> None:
        require_positive(f"{prefix}.hold_time", self.hold_time, unit="s")
        require_positive(f"{prefix}.cp_error_max", self.cp_error_max, unit="m")
        require_positive(f"{prefix}.step_shift_max", self.step_shift_max, unit="m")
        require_nonnegative(f"{prefix}.timing_tolerance", self.timing_tolerance, unit="s")
        if self.tilt_max is not None:
            require_positive(f"{prefix}.tilt_max", self.tilt_max, unit="rad")
        require_positive(f"{prefix}.check_period", self.check_period, unit="s")
        if self.check_period > self.hold_time:
            raise ValueError(
                f"{prefix}.check_period = {self.check_period:g} s: must be <= hold_time = "
                f"{self.hold_time:g} s"
            )

    def fingerprint(self) -> str:
        """What goes into the sweep CSV's fingerprint when early stop is on."""
        return "early_stop:" + repr(sorted(asdict(self).items()))


# The criteria of the two backends (docs/decisions.md, "Early stop").
LIPM_EARLY_STOP = EarlyStopParams()
WHOLEBODY_EARLY_STOP = EarlyStopParams(
    cp_error_max=0.03, step_shift_max=0.03, timing_tolerance=0.01, tilt_max=0.05
)


class RecoveryWatch:
    """Decides, one sample at a time, when a trial has recovered (latched once true)."""

    def __init__(
        self,
        params: EarlyStopParams,
        *,
        t_ssp: float,
        t_dsp: float,
        push_end: float,
        stop: bool = True,
    ):
        params.validate()
        self.params = params
        self.t_ssp = float(t_ssp)  # [s] nominal SSP time
        self.t_dsp = float(t_dsp)  # [s] nominal DSP time
        self.push_end = float(push_end)  # [s]
        self.stop = bool(stop)  # False: observe only (the simulation goes on)
        self._since: float | None = None  # start of the current run of good samples [s]
        self._next_check = -math.inf  # [s]
        self.recovered_time: float | None = None  # [s] simulated time of the decision
        self.recovered_wall: float | None = None  # time.perf_counter() at the decision
        self.wall_start = time.perf_counter()

    @classmethod
    def for_trial(cls, params: EarlyStopParams | None, scenario, *, observe: bool = False):
        """The watch of one pushed trial of ``scenario`` (its first push, its nominal gait), or
        None without ``params``; ``observe``: decide but let the simulation go on."""
        if params is None:
            return None
        push = scenario.resolved_pushes()[0]
        return cls(
            params,
            t_ssp=scenario.gait.t_ssp,
            t_dsp=scenario.gait.t_dsp,
            push_end=push.start_time + push.duration,
            stop=not observe,
        )

    @property
    def recovered(self) -> bool:
        return self.recovered_time is not None

    def due(self, t: float) -> bool:
        """True if a sample at ``t`` [s] should be taken (every ``check_period``)."""
        return self.recovered_time is None and t >= self._next_check

    def good(self, *, cp_error, step_shift, is_ssp, ssp_time, dsp_time, tilt=None) -> bool:
        """Whether one sample is within the bounds (lengths [m], times [s], tilt [rad])."""
        p = self.params
        ok = cp_error <= p.cp_error_max
        ok = ok and (not is_ssp or step_shift <= p.step_shift_max)
        ok = ok and abs(ssp_time - self.t_ssp) <= p.timing_tolerance
        ok = ok and abs(dsp_time - self.t_dsp) <= p.timing_tolerance
        if p.tilt_max is not None:
            ok = ok and tilt is not None and tilt <= p.tilt_max
        return bool(ok)

    def update(self, t: float, good: bool) -> bool:
        """Feed the sample at ``t`` [s] (``good``: :meth:`good`); True once recovered."""
        if self.recovered_time is not None:
            return True
        self._next_check = t + self.params.check_period - 1e-9
        if t < self.push_end or not good:
            self._since = None
            return False
        if self._since is None:
            self._since = t
        if t - self._since >= self.params.hold_time - 1e-9:
            self.recovered_time = float(t)
            self.recovered_wall = time.perf_counter()
            return True
        return False

    def summary(self) -> dict:
        """``early_stop_time`` [s] (nan if not recovered) and ``early_stop_wall`` [s], the
        wall time from the watch's creation to the decision (nan if not recovered)."""
        if self.recovered_time is None:
            return {"early_stop_time": math.nan, "early_stop_wall": math.nan}
        return {
            "early_stop_time": self.recovered_time,
            "early_stop_wall": self.recovered_wall - self.wall_start,
        }
