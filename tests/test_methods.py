"""Controller variants of issue 5 on the LIPM: method field, blocks, walking, Fig. 3(a) push."""

import logging

import numpy as np
import pytest

from diagrams.lipm_walking import (
    METHOD_CONTROLLERS,
    LipmScenario,
    load_lipm_scenario,
    make_lipm_walking_diagram,
    simulate_lipm,
)
from sweeps.backends import (
    KHADIV_STEPPING_WEIGHTS,
    METHODS,
    OUR_STEPPING_WEIGHTS,
    apply_method,
)
from systems.cp_feedback import CpFeedbackController
from systems.cp_mpc import CpMpcController
from systems.push import Push
from systems.zmp_mpc import ZmpMpcController

BLOCKS = {"cp_mpc": CpMpcController, "cp_feedback": CpFeedbackController}
BLOCKS["zmp_mpc"] = ZmpMpcController
FIG3A_PUSH = Push(
    magnitude=225.0, direction_deg=270.0, duration=0.2, ssp_index=5, fraction_left=0.7
)


def test_method_names_agree_and_pick_the_block_and_the_stepping_weights():
    assert set(METHODS) == set(METHOD_CONTROLLERS)
    base = LipmScenario()
    for method in METHODS:
        scenario = apply_method(base, method)
        assert scenario.method == method
        diagram = make_lipm_walking_diagram(scenario=scenario)
        block = diagram.GetSubsystemByName("cp_mpc")
        assert type(block) is BLOCKS[METHOD_CONTROLLERS[method]], method
        st = scenario.stepping
        weights = (st.weight_step_location[0], st.weight_step_time, st.weight_cp_offset[0])
        if method in ("cpmpc_khadiv", "cp_feedback_khadiv"):  # [24]
            assert weights == KHADIV_STEPPING_WEIGHTS and st.nominal_source == "plan"
        elif method != "no_stepping":
            assert weights == OUR_STEPPING_WEIGHTS and st.nominal_source == "mpc"
    assert base.method == "proposed"  # untouched
    # one shared parameter set: the methods differ only in the switches
    a, b = apply_method(base, "zmp_mpc_stepping"), apply_method(base, "proposed")
    assert a.gait == b.gait and a.geometry == b.geometry and a.mpc == b.mpc


def test_unknown_method_is_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("method: zmp_mpc\n")
    with pytest.raises(ValueError, match="scenario.method"):
        load_lipm_scenario(str(bad))


def _short(method: str, pushes=()) -> LipmScenario:
    scenario = apply_method(LipmScenario(), method)
    scenario.gait.n_steps = 7  # SSP 5 is pushed; the walk ends 3.5 s after the push
    scenario.pushes = list(pushes)
    return scenario


@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
def test_each_method_walks_in_place_without_a_fall(method, caplog):
    caplog.set_level(logging.ERROR, logger="systems")
    scenario = _short(method)
    scenario.gait.n_steps = 6
    result = simulate_lipm(scenario)
    log = result.log
    assert result.survived and result.fall_time is None
    assert log["gait_phase"][:, 1].max() == 6.0
    assert result.mpc_failures == 0
    err = np.abs(log["capture_point"] - log["cp_reference"]).max()
    assert err < 0.03, err  # bounded CP error without a push
    # it ends standing between its final feet ([24]'s weights let the steps drift by cm)
    feet = log["foot_positions"][-1]
    np.testing.assert_allclose(log["com"][-1], 0.5 * (feet[:2] + feet[2:]), atol=0.01)
    assert np.abs(feet[[0, 2]]).max() < 0.05


@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
def test_fig3a_push_per_method(method, caplog, capsys):
    """225 N in -x for 0.2 s at 70 % of SSP 5 left: printed per method; asserted only where
    it is physics: fixed footsteps cannot catch it, the proposed method does."""
    caplog.set_level(logging.ERROR, logger="systems")
    result = simulate_lipm(_short(method, [FIG3A_PUSH]))
    dfx = result.log["footstep_displacement"][:, 0].min()
    with capsys.disabled():
        print(
            f"\nFig. 3(a) push, {method}: {'survived' if result.survived else 'fell'}"
            f" (fall time {result.fall_time}, min dF_x,1 {dfx:+.3f} m)"
        )
    if method == "no_stepping":
        assert not result.survived
    elif method in ("proposed", "proposed_dsp"):
        assert result.survived
