"""Every example takes --scenario and --scenario-text (YAML overrides), as Drake's hardware_sim
does, and the overrides change exactly the fields they name."""

import runpy
from pathlib import Path

import pytest

from diagrams.methods import NoStepping
from diagrams.walking_scenario import load_walking_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCRIPTS = sorted(p.name for p in EXAMPLES.glob("*.py"))


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_example_takes_scenario_and_scenario_text(script, capsys):
    main = runpy.run_path(str(EXAMPLES / script), run_name="cli")["main"]
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert "--scenario " in text or "--scenario SCENARIO" in text, script
    assert "--scenario-text" in text, script


def test_scenario_text_overrides_only_the_named_fields():
    path = EXAMPLES / "scenarios" / "push_recovery.yaml"
    base = load_walking_scenario(path)
    text = "gait: {t_dsp: 0.2}\nmethod: !NoStepping {}\n"
    changed = load_walking_scenario(path, overrides=text)
    assert changed.gait.t_dsp == 0.2 and isinstance(changed.method, NoStepping)
    assert changed.gait.t_ssp == base.gait.t_ssp and changed.mpc == base.mpc  # merged, kept
    changed.gait.t_dsp, changed.method = base.gait.t_dsp, base.method
    assert changed == base


def test_scenario_text_with_a_bad_field_names_it():
    path = EXAMPLES / "scenarios" / "push_recovery.yaml"
    with pytest.raises(ValueError, match="scenario.gait.t_dsb: unknown field"):
        load_walking_scenario(path, overrides="gait: {t_dsb: 0.2}\n")


def test_polygon_outputs_keep_a_dot_in_the_stem():
    import runpy
    from pathlib import Path

    output_path = runpy.run_path("examples/disturbance_polygon.py", run_name="cli")["output_path"]
    assert output_path(Path("out/dp_0.0005"), ".csv") == Path("out/dp_0.0005.csv")
    assert output_path(Path("out/dp_0.0005"), "_polygons.csv") == Path("out/dp_0.0005_polygons.csv")
    assert output_path(Path("out/dp.csv"), ".png") == Path("out/dp.png")
