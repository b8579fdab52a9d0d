"""DSP scaler, eq. (8): nominal without error, shorter (never <= 0) with it, closed-form S."""

import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from systems.dsp_scaler import (
    DspScaler,
    DspScalerCore,
    DspScalerParams,
    scale_state_closed_form,
)

T_DSP = 0.3
T_SSP = 0.6
H = 0.002


def run_cycle(core, *, error, t_ssp=T_SSP, dsp_samples=100):
    """One SSP (F_opt - F_fix = error inside the window, a larger one outside) then a DSP.

    Returns the state at SSP end, the dsp_time outputs during the SSP and during the DSP.
    """
    x = core.initial_state()
    fix = np.array([0.0, -0.1225, t_ssp])
    ssp_out, dsp_out = [], []
    n_ssp = int(round(t_ssp / H))
    for i in range(n_ssp):
        t = i * H
        in_window = t >= t_ssp - core.params.freeze_time - 1e-9
        e = np.asarray(error) if in_window else np.array([0.3, 0.3])  # ignored outside
        opt = np.array([fix[0] + e[0], fix[1] - e[1], t_ssp, 0.0, 0.03])
        x = core.update(x, optimal_step=opt, step_update=fix, gait_phase=gait(True, t))
        ssp_out.append(core.outputs(x)[0])
    x_end = x.copy()
    for i in range(dsp_samples):
        opt = np.array([0.0, 0.1225, T_SSP, 0.0, -0.03])
        x = core.update(x, optimal_step=opt, step_update=opt[:3], gait_phase=gait(False, i * H))
        dsp_out.append(core.outputs(x)[0])
    return x_end, np.array(ssp_out), np.array(dsp_out)


def gait(is_ssp, t):
    """gait_phase of SSP 1 (left support) or the DSP after it."""
    return [1.0 if is_ssp else 0.0, 1.0, t, T_SSP, 0.0, 0.1225, 0.0, -0.1225, 1.0, 0.0, 0.0]


def test_zero_error_gives_nominal_dsp():
    core = DspScalerCore(params=DspScalerParams(), nominal_dsp_time=T_DSP)
    x_end, ssp_out, dsp_out = run_cycle(core, error=[0.0, 0.0])
    np.testing.assert_array_equal(x_end[:2], 0.0)  # the error outside the window is ignored
    np.testing.assert_array_equal(ssp_out, T_DSP)
    np.testing.assert_array_equal(dsp_out, T_DSP)


def test_constant_error_matches_closed_form_and_shortens_dsp():
    params = DspScalerParams()
    core = DspScalerCore(params=params, nominal_dsp_time=T_DSP)
    error = np.array([0.02, 0.01])
    x_end, ssp_out, dsp_out = run_cycle(core, error=error)
    n_window = int(round(params.freeze_time / H)) + 0  # samples with t >= T - t_freeze
    s_expected = scale_state_closed_form(
        s0=np.zeros(2),
        error=error,
        gain=params.gain,
        damping=params.damping,
        duration=n_window * H,
    )
    np.testing.assert_allclose(x_end[:2], s_expected, rtol=1e-12)
    s = float(s_expected @ s_expected)
    assert 0.0 < s < params.max_scale
    # latched at SSP end and held through the DSP
    np.testing.assert_allclose(dsp_out, T_DSP * (1.0 - s), rtol=1e-12)
    assert 0.0 < dsp_out[0] < T_DSP
    assert np.all(np.diff(ssp_out[-n_window:]) < 0.0)  # live value falls inside the window


def test_exact_discretisation_matches_ode_by_fine_integration():
    # S_dot = K e - D S integrated with a fine explicit Euler step against the closed form
    k, d, e = np.array([818.0, 234.0]), np.array([20.0, 20.0]), np.array([0.02, 0.03])
    s, dt = np.zeros(2), 1e-6
    for _ in range(int(0.1 / dt)):
        s = s + dt * (k * e - d * s)
    exact = scale_state_closed_form(s0=np.zeros(2), error=e, gain=k, damping=d, duration=0.1)
    np.testing.assert_allclose(s, exact, rtol=1e-4)


def test_calibration_two_cm_over_window_gives_half_scale():
    # The derivation of K_s,x in the module docstring: 2 cm for 0.1 s -> s ~ 0.5 (Fig. 4(a)).
    p = DspScalerParams()
    s_vec = scale_state_closed_form(
        s0=0.0, error=[0.02, 0.0], gain=p.gain, damping=p.damping, duration=0.1
    )
    assert abs(float(s_vec @ s_vec) - 0.5) < 0.01


@pytest.mark.parametrize("error", [[0.2, 0.0], [1.0, 1.0], [5.0, 0.0]])
def test_large_error_never_gives_nonpositive_dsp(error):
    params = DspScalerParams()
    core = DspScalerCore(params=params, nominal_dsp_time=T_DSP)
    _, ssp_out, dsp_out = run_cycle(core, error=error)
    assert np.all(dsp_out > 0.0) and np.all(ssp_out > 0.0)
    assert np.all(dsp_out >= min(params.min_dsp_time, T_DSP * (1 - params.max_scale)) - 1e-12)
    assert dsp_out[0] < T_DSP


def test_decays_after_the_window_and_disabled_is_nominal():
    params = DspScalerParams()
    core = DspScalerCore(params=params, nominal_dsp_time=T_DSP)
    x_end, _, _ = run_cycle(core, error=[0.02, 0.0], dsp_samples=50)
    x = x_end
    for i in range(50):
        x = core.update(
            x,
            optimal_step=[0.0, 0.1225, T_SSP, 0.0, 0.0],
            step_update=[0.0, 0.1225, T_SSP],
            gait_phase=gait(False, i * H),
        )
    np.testing.assert_allclose(x[:2], x_end[:2] * math.exp(-params.damping[0] * 50 * H))
    off = DspScalerCore(params=DspScalerParams(), nominal_dsp_time=T_DSP, enabled=False)
    _, ssp_out, dsp_out = run_cycle(off, error=[0.05, 0.05])
    np.testing.assert_array_equal(dsp_out, T_DSP)


def test_leaf_system_integrates_constant_error_in_window():
    params = DspScalerParams()
    builder = DiagramBuilder()
    scaler = builder.AddSystem(DspScaler(params=params, nominal_dsp_time=T_DSP))
    fix = np.array([0.0, -0.1225, T_SSP])
    for name, value in (
        ("optimal_step", [0.015, -0.1225, T_SSP, 0.0, 0.03]),
        ("step_update", fix),
        ("gait_phase", gait(True, 0.55)),  # held inside the window
    ):
        src = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(src.get_output_port(), scaler.GetInputPort(name))
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(0.05 + 1e-9)  # periodic updates at 0, 2, ..., 50 ms: 26 samples
    ctx = diagram.GetSubsystemContext(scaler, sim.get_context())
    s_vec = scale_state_closed_form(
        s0=0.0, error=[0.015, 0.0], gain=params.gain, damping=params.damping, duration=26 * H
    )
    s = float(s_vec @ s_vec)
    assert scaler.GetOutputPort("dsp_scale").Eval(ctx)[0] == pytest.approx(s, rel=1e-9)
    assert scaler.GetOutputPort("dsp_time").Eval(ctx)[0] == pytest.approx(T_DSP * (1 - s))


def run_leaf_system(*, enabled, switch=None):
    """dsp_time and dsp_scale of a DspScaler after 50 ms of a constant 1.5 cm error inside the
    window; ``switch`` (if given) is set with set_enabled before the run."""
    builder = DiagramBuilder()
    scaler = builder.AddSystem(
        DspScaler(params=DspScalerParams(), nominal_dsp_time=T_DSP, enabled=enabled)
    )
    for name, value in (
        ("optimal_step", [0.015, -0.1225, T_SSP, 0.0, 0.03]),
        ("step_update", [0.0, -0.1225, T_SSP]),
        ("gait_phase", gait(True, 0.55)),
    ):
        src = builder.AddSystem(ConstantVectorSource(np.asarray(value, float)))
        builder.Connect(src.get_output_port(), scaler.GetInputPort(name))
    diagram = builder.Build()
    sim = Simulator(diagram)
    ctx = diagram.GetSubsystemContext(scaler, sim.get_mutable_context())
    assert scaler.is_enabled(ctx) is bool(enabled)  # the default is the constructor's
    if switch is not None:
        scaler.set_enabled(ctx, switch)
        assert scaler.is_enabled(ctx) is switch
    sim.AdvanceTo(0.05 + 1e-9)
    ctx = diagram.GetSubsystemContext(scaler, sim.get_context())
    return tuple(float(scaler.GetOutputPort(p).Eval(ctx)[0]) for p in ("dsp_time", "dsp_scale"))


def test_context_switch_turns_the_scaler_on_and_off():
    on = run_leaf_system(enabled=True)
    assert on[0] < T_DSP - 0.01 and on[1] > 0.0  # it acts on this error
    off_by_constructor = run_leaf_system(enabled=False)
    assert off_by_constructor == (T_DSP, 0.0)
    assert run_leaf_system(enabled=True, switch=False) == off_by_constructor
    assert run_leaf_system(enabled=False, switch=True) == on
    assert run_leaf_system(enabled=True, switch=True) == on


def test_params_validate_names_field():
    with pytest.raises(ValueError, match="dsp_scaler.max_scale"):
        DspScalerParams(max_scale=1.0).validate()
    with pytest.raises(ValueError, match="dsp_scaler.damping"):
        DspScalerParams(damping=[20.0, 0.0]).validate()
    with pytest.raises(ValueError, match="nominal_dsp_time"):
        DspScalerCore(params=DspScalerParams(), nominal_dsp_time=0.0)


def test_params_load_from_yaml():
    params = yaml_load_typed(data="{gain: [1.0, 2.0], max_scale: 0.5}", schema=DspScalerParams)
    assert params.gain == [1.0, 2.0] and params.max_scale == 0.5 and params.damping == [20.0, 20.0]
