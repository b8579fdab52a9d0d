"""Closed loop on the LIPM: walk in place, the Fig. 3(a) push with and without stepping."""

import logging
from pathlib import Path

import numpy as np
import pytest

from diagrams.lipm_walking import (
    LipmScenario,
    load_lipm_scenario,
    simulate_lipm,
)
from diagrams.methods import NoStepping
from models import walking_ready_com_height

SCENARIOS = Path(__file__).resolve().parents[1] / "examples" / "scenarios"


@pytest.mark.slow
def test_walks_fourteen_steps_in_place_with_bounded_cp_error():
    result = simulate_lipm(LipmScenario())
    log = result.log
    assert result.survived and result.mpc_failures == 0
    assert log["gait_phase"][:, 1].max() == 14.0
    err = log["capture_point"] - log["cp_reference"]
    assert np.abs(err).max() < 0.02
    assert np.abs(log["footstep_displacement"]).max() < 0.01
    # and it ends standing between the feet
    np.testing.assert_allclose(log["com"][-1], [0.0, 0.0], atol=0.01)


@pytest.mark.slow
def test_fig3a_push_survived_with_stepping_and_fails_without(caplog):
    caplog.set_level(logging.ERROR, logger="systems")
    scenario = load_lipm_scenario(str(SCENARIOS / "lipm_fig3a.yaml"))
    scenario.duration = 9.5  # > 3 s after the push
    proposed = simulate_lipm(scenario)
    assert proposed.survived
    log = proposed.log
    assert log["footstep_displacement"][:, 0].min() < -0.05  # dF_x,1 moves the step back
    assert log["foot_positions"][:, 2].min() < -0.05  # the right foot steps back
    scenario.method = NoStepping()
    fixed = simulate_lipm(scenario)
    assert not fixed.survived


def test_lipm_com_height_is_the_models_walking_ready_com():
    # the default is the model's walking-ready CoM height (forward kinematics) to the
    # millimetre; the YAML scenarios must write the same number
    com_height = LipmScenario().lipm.com_height
    assert abs(com_height - walking_ready_com_height()) <= 5e-4
    for name in ("walk_in_place", "fig3a", "fig4a"):
        scenario = load_lipm_scenario(str(SCENARIOS / f"lipm_{name}.yaml"))
        assert scenario.lipm.com_height == com_height


def test_scenario_yaml_rejects_bad_values(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("gait:\n  t_ssp: -0.6\n")
    with pytest.raises(ValueError, match="gait.t_ssp"):
        load_lipm_scenario(str(bad))
    bad.write_text("mpc:\n  w_step: 0.0\n")
    with pytest.raises(ValueError, match="mpc.w_step"):
        load_lipm_scenario(str(bad))


def _dsp_after_ssp(log, k):
    """(T_dsp^opt latched for the DSP after SSP k [s], s then, largest |F_opt - F_fix| in SSP
    k's frozen window (x, y) [m])."""
    from diagrams.walking_report import in_frozen_window

    t, phase = log["time"], log["gait_phase"]
    window = in_frozen_window(log) & (phase[:, 1] == k)
    assert window.any()
    dsp = (t > t[window][-1]) & (phase[:, 0] < 0.5) & (phase[:, 1] == k)
    err = np.abs(log["optimal_step"][window, :2] - log["step_update"][window, :2]).max(axis=0)
    return log["dsp_time"][dsp, 0].min(), log["dsp_scale"][dsp, 0].max(), err


@pytest.mark.slow
def test_fig4a_free_window_lets_the_scaler_act_more_than_the_pinned_landing(caplog):
    """Sec. V-B: in the frozen window F^opt keeps following the MPC's dF_1 (free by default),
    so the error of eq. (8) grows and the next DSP is shorter than with dF_1 pinned to F_fix."""
    caplog.set_level(logging.ERROR, logger="systems")
    runs = {}
    for pin in (False, True):
        scenario = load_lipm_scenario(
            str(SCENARIOS / "lipm_fig4a.yaml"),
            overrides=f"geometry: {{pin_landing_in_window: {str(pin).lower()}}}",
        )
        scenario.duration = 6.5  # SSP 5 ends at 6.32 s; its DSP has begun
        runs[pin] = _dsp_after_ssp(simulate_lipm(scenario).log, 5)
    (t_free, s_free, e_free), (t_pin, s_pin, e_pin) = runs[False], runs[True]
    assert e_free[0] > e_pin[0] + 0.003  # F_opt moves further from F_fix along the push
    assert s_free > s_pin + 0.08  # measured: 0.35 free, 0.19 pinned
    assert t_free < t_pin - 0.025  # measured: 0.195 s free, 0.244 s pinned (nominal 0.3 s)
    assert t_free == pytest.approx(0.3 * (1.0 - s_free), abs=1e-9)  # T_dsp^opt = T_dsp (1 - s)
