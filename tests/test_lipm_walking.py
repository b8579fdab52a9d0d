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
