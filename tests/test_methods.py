"""The compared methods (paper Sec. VI-B) as typed values: one definition read by YAML, the
--method flag and the sweeps; the blocks each builds; walking and the Fig. 3(a) push per method
on the LIPM."""

import logging
import re

import numpy as np
import pytest

from diagrams.lipm_walking import (
    LipmScenario,
    load_lipm_scenario,
    make_lipm_walking_diagram,
    simulate_lipm,
)
from diagrams.methods import METHODS, apply_method, method_tags
from diagrams.walking_scenario import WalkingScenario, load_walking_scenario
from systems.cp_feedback import CpFeedbackController
from systems.cp_mpc import CpMpcController
from systems.push import Push
from systems.step_adjustment import KHADIV_WEIGHTS, PAPER_WEIGHTS
from systems.zmp_mpc import ZmpMpcController

BLOCKS = {"cp_mpc": CpMpcController, "cp_feedback": CpFeedbackController}
BLOCKS["zmp_mpc"] = ZmpMpcController
FIG3A_PUSH = Push(
    magnitude=225.0, direction_deg=270.0, duration=0.2, ssp_index=5, fraction_left=0.7
)
# what each method must build (paper Sec. VI-B): balance block, dF, stepping on, its nominal
# source and weights, DSP scaler on
EXPECTED = {
    "proposed": ("cp_mpc", True, True, "mpc", PAPER_WEIGHTS, False),
    "proposed_dsp": ("cp_mpc", True, True, "mpc", PAPER_WEIGHTS, True),
    "cpmpc_khadiv": ("cp_mpc", False, True, "pattern", KHADIV_WEIGHTS, False),
    "cp_feedback_khadiv": ("cp_feedback", None, True, "pattern", KHADIV_WEIGHTS, False),
    "zmp_mpc_stepping": ("zmp_mpc", True, True, "mpc", PAPER_WEIGHTS, False),
    "no_stepping": ("cp_mpc", False, False, None, None, False),
}


def built_configuration(diagram):
    """What a diagram's balance loop really runs: (block, dF, stepping on, nominal source,
    weights, DSP scaler on), read from the built systems."""
    block = diagram.GetSubsystemByName("cp_mpc")
    kind = next(k for k, cls in BLOCKS.items() if type(block) is cls)
    df = getattr(block.core, "footstep_adjustment", None)
    step = diagram.GetSubsystemByName("stepping").core
    dsp = diagram.GetSubsystemByName("dsp_scaler").core
    if not step.enabled:
        return (kind, df, False, None, None, dsp.enabled)
    return (kind, df, True, step.nominal_source, step.qp.weights, dsp.enabled)


def signature(diagram):
    """The wiring (Graphviz of the whole diagram, without Drake's per-instance system ids)
    and the balance loop's configuration."""
    graph = re.sub(r"\d+", "#", diagram.GetGraphvizString(max_depth=1))
    return graph, built_configuration(diagram)


def test_every_method_builds_its_paper_configuration():
    assert set(EXPECTED) == set(METHODS)
    base = LipmScenario()
    for name in METHODS:
        diagram = make_lipm_walking_diagram(scenario=apply_method(base, name))
        assert built_configuration(diagram) == EXPECTED[name], name
    assert isinstance(base.method, METHODS["proposed"])  # apply_method copies
    # one shared parameter set: the methods differ only in their method value
    a, b = apply_method(base, "zmp_mpc_stepping"), apply_method(base, "proposed")
    a.method = b.method
    assert a == b


@pytest.mark.parametrize("form", ["tag", "name"])
def test_yaml_method_builds_the_diagram_of_the_method_flag_lipm(form):
    seen = set()
    for name, tag in method_tags().items():
        text = f"method: !{tag} {{}}\n" if form == "tag" else f"method: {name}\n"
        from_yaml = load_lipm_scenario("gait: {n_steps: 6}\n" + text)
        flag = apply_method(load_lipm_scenario("gait: {n_steps: 6}\n"), name)
        assert from_yaml == flag, name
        sig = signature(make_lipm_walking_diagram(scenario=from_yaml))
        assert sig == signature(make_lipm_walking_diagram(scenario=flag)), name
        seen.add(sig)
    assert len(seen) == len(METHODS)  # and no two methods build the same diagram


def test_yaml_method_builds_the_diagram_of_the_method_flag_whole_body():
    from diagrams.walking import build_walking_simulation

    base = "name: m\ngait: {n_steps: 2}\nrecording: {enabled: false}\n"
    for name, tag in method_tags().items():
        from_yaml = load_walking_scenario(base + f"method: !{tag} {{}}\n")
        flag = apply_method(load_walking_scenario(base), name)
        assert from_yaml == flag, name
        a = build_walking_simulation(scenario=from_yaml).diagram
        b = build_walking_simulation(scenario=flag).diagram
        assert signature(a) == signature(b), name
        assert built_configuration(a) == EXPECTED[name], name


def test_method_settings_can_be_changed_inside_the_tag():
    s = load_lipm_scenario("method: !Proposed {stepping_weights: [500, 1, 500]}\n")
    diagram = make_lipm_walking_diagram(scenario=s)
    assert diagram.GetSubsystemByName("stepping").core.qp.weights == (500.0, 1.0, 500.0)


@pytest.mark.parametrize(
    "text, match",
    [
        ("method: zmp_mpc\n", "scenario.method = 'zmp_mpc': must be one of proposed"),
        ("method: !Nonsense {}\n", "scenario.method: unknown tag !Nonsense"),
        ("method: !Proposed {dsp: true}\n", "scenario.method.dsp: unknown field"),
        ("method: !Proposed {stepping_weights: [1, 2]}\n", "stepping_weights"),
        ("method: !Proposed {stepping_nominal: magic}\n", "method.stepping_nominal"),
        ("method: [proposed]\n", "scenario.method"),
    ],
)
def test_bad_method_is_refused_with_its_field(text, match):
    with pytest.raises(ValueError, match=match):
        load_lipm_scenario(text)
    with pytest.raises(ValueError, match=match):
        load_walking_scenario(text)


def test_whole_body_scenario_defaults_to_the_proposed_method():
    assert isinstance(WalkingScenario().method, METHODS["proposed"])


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
