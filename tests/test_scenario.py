"""Scenario loading: defaults, the example file, and each bad input refused by field name."""

from pathlib import Path

import pytest

import models
from diagrams.scenario import Scenario, load_scenario

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "stand_and_push.yaml"


def test_example_scenario_loads():
    scenario = load_scenario(EXAMPLE, joint_names=models.ACTUATED_JOINT_NAMES)
    assert scenario.name == "stand_and_push"
    assert scenario.plant_config.time_step == 5e-4
    assert scenario.plant_config.discrete_contact_approximation == "sap"
    (push,) = scenario.pushes
    assert push.impulse() == pytest.approx(15.0)
    assert push.force(1.1)[0] == pytest.approx(-75.0)  # from the front: -x
    assert scenario.html_path() == Path("out/stand_and_push.html")


def test_defaults_and_partial_yaml():
    scenario = load_scenario("duration: 1.5\n")
    assert scenario.duration == 1.5
    assert scenario.plant_config.time_step == Scenario().plant_config.time_step
    assert scenario.pushes == []
    text = "pushes:\n  - {magnitude: 225, ssp_index: 5, fraction_left: 0.7}\n"
    (push,) = load_scenario(text).pushes
    assert (push.ssp_index, push.fraction_left, push.start_time) == (5, 0.7, None)


def test_name_from_file_stem(tmp_path):
    path = tmp_path / "my_run.yaml"
    path.write_text("duration: 1.0\n")
    assert load_scenario(path).name == "my_run"


BAD = [
    ("simulaton: {duration: 1}", "scenario.simulaton: unknown field"),
    ("plant_config: {tim_step: 0.001}", "scenario.plant_config.tim_step: unknown field"),
    ("simulator_config: {target_realtime_rate: -1}", "simulator_config.target_realtime_rate"),
    ("visualization: {publish_proximity: 3}", "publish_proximity = 3: must be true or false"),
    ("pushes: [{magnitude: 5, start_time: 1, strength: 3}]", r"scenario.pushes\[0\].strength"),
    ("joint_pd: {joint_gains: {L_Knee_Joint: {kp: 1, kv: 2}}}", "kv: unknown field"),
    ("duration: -1.0", "scenario.duration"),
    ("pushes: [{magnitude: 5, start_time: 1, duration: -0.2}]", r"pushes\[0\].duration"),
    ("pushes: [{magnitude: .nan, start_time: 1}]", r"pushes\[0\].magnitude = nan"),
    ("pushes: [{magnitude: 5, direction_deg: .inf, start_time: 1}]", "direction_deg"),
    ("joint_pd: {joint_gains: {L_Knee_Joint: {kp: -100, kd: 5}}}", r"L_Knee_Joint'\].kp"),
    ("joint_pd: {group_gains: {legs: {kp: 100, kd: -5}}}", r"'legs'\].kd"),
    ("joint_pd: {joint_acceleration_span: 0.0}", r"joint_pd.joint_acceleration_span = 0 s"),
    ("joint_pd: {joint_gains: {L_Kne_Joint: {kp: 1, kd: 1}}}", "L_Kne_Joint.*unknown joint"),
    ("plant_config: {discrete_contact_approximation: tamsi}", "discrete_contact_approximation"),
    ("plant_config: {time_step: abc}", "time_step = 'abc': must be a number"),
    ("initial_pose: {joint_overrides: {L_Knee_Joint: .nan}}", "joint_overrides"),
    ("fall_detection: {min_pelvis_height: -0.1}", "min_pelvis_height"),
    ("visualization: {publish_period: 0}", "publish_period"),
    ("recording: {html_path: out/x.png}", "recording.html_path"),
    ("pushes: {magnitude: 5}", "scenario.pushes: expected a list"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_bad_input_refused_naming_the_field(text, message):
    with pytest.raises(ValueError, match=message):
        load_scenario(text, joint_names=models.ACTUATED_JOINT_NAMES)


def test_missing_file_refused():
    with pytest.raises(ValueError, match="does not exist"):
        load_scenario("no_such_file.yaml")


def test_scenarios_pickle_for_sweep_workers():
    """A scenario (Drake's config structs inside) survives the trip to a worker process."""
    import pickle

    from diagrams.walking_scenario import load_walking_scenario
    from sweeps.wholebody import WholeBodyBackend

    s = load_walking_scenario(
        "examples/scenarios/push_recovery.yaml",
        overrides="{plant_config: {time_step: 0.0005}, visualization: {publish_period: 0.05}}",
    )
    back = pickle.loads(pickle.dumps(s))
    assert back == s and back is not s
    assert back.plant_config.time_step == 0.0005 and back.visualization.publish_period == 0.05
    backend = pickle.loads(pickle.dumps(WholeBodyBackend(scenario=s)))
    assert backend.scenario.plant_config.time_step == 0.0005
    assert backend.cache_key() == WholeBodyBackend(scenario=s).cache_key()
