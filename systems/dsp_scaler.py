"""DSP scaler: double-support time adjustment, the paper's eq. (8) (Sec. V-B).

    S_dot = K_s |F_opt - F_fix| - D_s S      (per axis; K_s, D_s diagonal)
    s = ||S||^2,   T_dsp^opt = T_dsp (1 - s),   0 <= s < 1

The error |F_opt - F_fix| is counted only inside the frozen window [T_fix, T_ssp] of an SSP
(t_in_phase >= T_ssp_des - t_freeze); elsewhere the input is 0 and S decays at D_s. s is
clamped to ``max_scale`` < 1 and T_dsp^opt to >= ``min_dsp_time``. During the SSP,
``dsp_time`` is the live T_dsp (1 - s) of the DSP that follows it; when the SSP ends the value
is latched and held through that DSP.

Gains. The published ones (K_s 350/100, D_s 20/20 [1/s]) drove a DSP *reduction in seconds*
clamped to [0, 0.08] s, not the dimensionless S of eq. (8). D_s multiplies S, so its unit is
1/s whatever S's unit: it is kept (20 1/s, time constant 50 ms). K_s is re-derived for eq. (8)
as written: for a constant error e held over the window h = 0.1 s from S = 0,
S(h) = (K_s e / D_s)(1 - e^{-D_s h}); asking that e = 2 cm gives s = S^2 = 0.5 (Fig. 4(a): an
error of about 2 cm took T_dsp from 0.3 s to 0.14 s, s ~ 0.53) gives
K_s,x = sqrt(0.5) D_s / (e (1 - e^{-2})) = 818 1/(m s). K_s,y keeps the published x/y ratio
(350:100): 234 1/(m s).

Switch: ``enabled`` (the constructor's) is the default of a numeric Context parameter of
:class:`DspScaler`; :meth:`DspScaler.set_enabled` flips it in one Context at run time (off:
the input error is 0, S decays, and T_dsp^opt is the nominal T_dsp from the next output on,
except that a T_dsp already latched for the current DSP is held to its end).

Integration: S is discrete state updated every ``update_period`` with the exact discretisation
of the linear ODE for an error held constant over the period:
S+ = S e^{-D h} + (K e / D)(1 - e^{-D h}).
"""

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem, NumericParameterIndex

from systems.gait_phase import GAIT_PHASE_SIZE, GaitPhase
from systems.validation import (
    require_in_range,
    require_length,
    require_nonnegative,
    require_positive,
    require_sized_finite,
)


@dataclass
class DspScalerParams:
    """Parameters of the DSP scaler (eq. (8))."""

    gain: list[float] = field(default_factory=lambda: [818.0, 234.0])  # K_s x,y, 1/(m s)
    damping: list[float] = field(default_factory=lambda: [20.0, 20.0])  # D_s x,y, 1/s
    max_scale: float = 0.9  # s is clamped to [0, max_scale], max_scale < 1
    min_dsp_time: float = 0.05  # s, T_dsp^opt never below this (nor below the nominal T_dsp)
    freeze_time: float = 0.1  # s, window length t_freeze (same as the stepping controller's)
    update_period: float = 0.002  # s, sample period of S

    def validate(self, prefix: str = "dsp_scaler") -> None:
        """Raise ValueError naming the field and its allowed range on a bad value."""
        require_length(f"{prefix}.gain", self.gain, 2)
        require_length(f"{prefix}.damping", self.damping, 2)
        require_nonnegative(f"{prefix}.gain", self.gain, unit="1/(m s)")
        require_positive(f"{prefix}.damping", self.damping, unit="1/s")
        require_in_range(f"{prefix}.max_scale", self.max_scale, 0.0, 1.0, high_open=True)
        require_positive(f"{prefix}.min_dsp_time", self.min_dsp_time, unit="s")
        require_nonnegative(f"{prefix}.freeze_time", self.freeze_time, unit="s")
        require_in_range(f"{prefix}.update_period", self.update_period, 0.0, 0.01, low_open=True)


def scale_state_closed_form(*, s0, error, gain, damping, duration):
    """Closed-form solution of eq. (8) for a constant error: S(t) per axis."""
    s0, e = np.asarray(s0, float), np.asarray(error, float)
    k, d = np.asarray(gain, float), np.asarray(damping, float)
    if s0.shape == e.shape == k.shape == d.shape == (2,) and np.ndim(duration) == 0:
        # every tick: the same operations on Python floats (numpy's per-call cost is larger)
        out = []
        for s_i, e_i, k_i, d_i in zip(s0.tolist(), e.tolist(), k.tolist(), d.tolist(), strict=True):
            decay = math.exp(-d_i * duration)
            out.append(s_i * decay + k_i * abs(e_i) / d_i * (1.0 - decay))
        return np.array(out)
    decay = np.exp(-d * duration)
    return s0 * decay + k * np.abs(e) / d * (1.0 - decay)


# State layout: [S_x, S_y, latched (0/1), T_latched, previous is_ssp]
_S, _LATCHED, _T_LATCHED, _PREV_SSP = slice(0, 2), 2, 3, 4
STATE_SIZE = 5


class DspScalerCore:
    """Eq. (8) as a sampled system (numpy, no Diagram): update(state, ...) -> next state."""

    def __init__(self, *, params: DspScalerParams, nominal_dsp_time: float, enabled: bool = True):
        params.validate()
        require_positive("nominal_dsp_time", nominal_dsp_time, unit="s")
        self.params = params
        self.enabled = bool(enabled)  # False: dsp_time = nominal T_dsp always, s = 0
        self.nominal_dsp_time = float(nominal_dsp_time)
        self._k = np.asarray(params.gain, float)
        self._d = np.asarray(params.damping, float)

    def initial_state(self) -> np.ndarray:
        x = np.zeros(STATE_SIZE)
        x[_T_LATCHED] = self.nominal_dsp_time
        return x

    def _is_on(self, enabled: bool | None) -> bool:
        return self.enabled if enabled is None else bool(enabled)

    def scaled_time(self, scale_state, *, enabled: bool | None = None) -> tuple[float, float]:
        """(T_dsp^opt, s_effective) from S: s = ||S||^2 clamped, T = T_dsp (1 - s) >= min.
        ``enabled`` overrides the constructor's switch (None: keep it)."""
        if not self._is_on(enabled):
            return self.nominal_dsp_time, 0.0
        s = min(float(np.dot(scale_state, scale_state)), self.params.max_scale)
        t_min = min(self.params.min_dsp_time, self.nominal_dsp_time)
        t_opt = max(self.nominal_dsp_time * (1.0 - s), t_min)
        return t_opt, 1.0 - t_opt / self.nominal_dsp_time

    def in_window(self, *, gait_phase, step_update) -> bool:
        """True inside the frozen window [T_fix, T_ssp] of an SSP."""
        phase = GaitPhase.from_vector(gait_phase)
        is_ssp, t = phase.is_ssp, phase.time_in_phase
        return bool(is_ssp and t >= float(step_update[2]) - self.params.freeze_time - 1e-9)

    def update(
        self, state, *, optimal_step, step_update, gait_phase, enabled: bool | None = None
    ) -> np.ndarray:
        """Advance S by one period (exact discretisation) and latch T_dsp^opt at SSP end.
        ``enabled`` overrides the constructor's switch (None: keep it)."""
        opt, fix, g = (np.asarray(v, float) for v in (optimal_step, step_update, gait_phase))
        inputs = (
            ("optimal_step", opt, 5),
            ("step_update", fix, 3),
            ("gait_phase", g, GAIT_PHASE_SIZE),
        )
        require_sized_finite("DspScaler", inputs)
        prev = np.asarray(state, float)
        new = prev.copy()
        is_ssp = GaitPhase.from_vector(g).is_ssp
        error = np.zeros(2)
        on = self._is_on(enabled)
        if on and self.in_window(gait_phase=g, step_update=fix):
            error = np.abs(opt[:2] - fix[:2])
        new[_S] = scale_state_closed_form(
            s0=prev[_S],
            error=error,
            gain=self._k,
            damping=self._d,
            duration=self.params.update_period,
        )
        if not is_ssp and prev[_PREV_SSP] > 0.5:  # the SSP just ended: latch for this DSP
            new[_LATCHED] = 1.0
            new[_T_LATCHED] = self.scaled_time(prev[_S], enabled=on)[0]
        elif is_ssp:
            new[_LATCHED] = 0.0
        new[_PREV_SSP] = 1.0 if is_ssp else 0.0
        return new

    def outputs(self, state, *, enabled: bool | None = None) -> tuple[float, float]:
        """(dsp_time, dsp_scale) from the state: latched in a DSP, live in an SSP.
        ``enabled`` overrides the constructor's switch (None: keep it)."""
        x = np.asarray(state, float)
        if x[_LATCHED] > 0.5:
            t = float(x[_T_LATCHED])
            return t, 1.0 - t / self.nominal_dsp_time
        return self.scaled_time(x[_S], enabled=enabled)


class DspScaler(LeafSystem):
    """LeafSystem adapter of DspScalerCore (eq. (8)), sampled every ``update_period``.

    Inputs: ``optimal_step`` (5), ``step_update`` (3), ``gait_phase`` (systems/gait_phase.py).
    Outputs (from the state): ``dsp_time`` (1: T_dsp^opt of the DSP after the current SSP),
    ``dsp_scale`` (1: the effective s = 1 - T_dsp^opt / T_dsp).
    Parameter: the on/off switch (numeric, 1: 1.0 on / 0.0 off; default ``enabled``), read
    with :meth:`is_enabled` and set with :meth:`set_enabled`.
    """

    def __init__(self, *, params: DspScalerParams, nominal_dsp_time: float, enabled: bool = True):
        super().__init__()
        self.core = DspScalerCore(params=params, nominal_dsp_time=nominal_dsp_time, enabled=enabled)
        self._state = self.DeclareDiscreteState(self.core.initial_state())
        self._enabled = self.DeclareNumericParameter(BasicVector([1.0 if enabled else 0.0]))
        self._opt = self.DeclareVectorInputPort("optimal_step", 5)
        self._fix = self.DeclareVectorInputPort("step_update", 3)
        self._phase = self.DeclareVectorInputPort("gait_phase", GAIT_PHASE_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(params.update_period, 0.0, self._update)
        tickets = {
            self.discrete_state_ticket(self._state),
            self.numeric_parameter_ticket(NumericParameterIndex(self._enabled)),
        }
        self.DeclareVectorOutputPort(
            "dsp_time", 1, self._make_output(0), prerequisites_of_calc=tickets
        )
        self.DeclareVectorOutputPort(
            "dsp_scale", 1, self._make_output(1), prerequisites_of_calc=tickets
        )

    def _make_output(self, which: int):
        def calc(context, output: BasicVector):
            state = context.get_discrete_state(self._state).value()
            values = self.core.outputs(state, enabled=self.is_enabled(context))
            output.SetAtIndex(0, values[which])

        return calc

    def _update(self, context, discrete_state):
        new = self.core.update(
            context.get_discrete_state(self._state).value(),
            optimal_step=self._opt.Eval(context),
            step_update=self._fix.Eval(context),
            gait_phase=self._phase.Eval(context),
            enabled=self.is_enabled(context),
        )
        discrete_state.get_mutable_vector(self._state).SetFromVector(new)

    def is_enabled(self, context) -> bool:
        """The switch in ``context`` (this system's context)."""
        return bool(context.get_numeric_parameter(self._enabled).GetAtIndex(0) > 0.5)

    def set_enabled(self, context, enabled: bool) -> None:
        """Turn eq. (8) on or off in ``context`` (this system's context) from now on."""
        context.get_mutable_numeric_parameter(self._enabled).SetAtIndex(0, 1.0 if enabled else 0.0)
