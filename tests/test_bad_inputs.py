"""Bad inputs stop with one line naming the flag or field and its allowed range."""

import os
import re
import runpy
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from diagrams.lipm_walking import LipmScenario, load_lipm_scenario
from diagrams.walking_scenario import WalkingScenario
from sweeps.backends import SyntheticBackend
from sweeps.disturbance_polygon import SweepSpec
from sweeps.runner import run_sweep
from systems.footstep_planner import plan_footsteps
from systems.push import Push

ROOT = Path(__file__).parents[1]
EXAMPLES = ROOT / "examples"


def _main(script: str):
    return runpy.run_path(str(EXAMPLES / script), run_name="cli")["main"]


def _last_error_line(capsys) -> str:
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    return lines[-1]


@pytest.mark.parametrize("count", ["-1", "0", "two"])
def test_max_trials_must_be_a_positive_integer(count, capsys, tmp_path):
    main = _main("disturbance_polygon.py")
    argv = ["--backend", "synthetic", "--serial", "--no-progress", "--out", str(tmp_path / "dp")]
    with pytest.raises(SystemExit) as stop:
        main(argv + ["--max-trials", count])
    assert stop.value.code != 0
    line = _last_error_line(capsys)
    assert "--max-trials" in line and "positive integer" in line
    assert not (tmp_path / "dp.csv").exists()  # no trial ran
    spec = SweepSpec(directions_deg=(90.0,))
    with pytest.raises(ValueError, match=r"max_trials = -1: must be a positive integer"):
        run_sweep(SyntheticBackend(), spec, csv_path=tmp_path / "x.csv", max_trials=-1)


@pytest.mark.parametrize(
    ("directions", "says"),
    [
        ("abc", "'abc' is not a direction"),
        ("0,nan", "'nan'"),
        ("0,90,90", "same direction"),
        ("90,450", "90 and 450 deg are the same direction"),
        ("0,inf", "finite"),
    ],
)
def test_bad_directions_are_refused_before_any_trial(directions, says, capsys, tmp_path):
    main = _main("disturbance_polygon.py")
    argv = ["--backend", "synthetic", "--serial", "--no-progress", "--out", str(tmp_path / "dp")]
    with pytest.raises(SystemExit) as stop:
        main(argv + ["--directions", directions])
    assert stop.value.code != 0
    line = _last_error_line(capsys)
    assert "--directions" in line and says in line
    assert not (tmp_path / "dp.csv").exists()


def test_sweep_spec_names_repeated_directions_and_methods():
    with pytest.raises(ValueError, match=r"sweep.directions_deg: 0 and 360 deg are the same"):
        SweepSpec(directions_deg=(0.0, 90.0, 360.0)).validate()
    with pytest.raises(ValueError, match=r"sweep.directions_deg: nan"):
        SweepSpec(directions_deg=(float("nan"),)).validate()
    with pytest.raises(ValueError, match=r"sweep.methods = \['proposed', 'proposed'\]"):
        SweepSpec(methods=("proposed", "proposed")).validate()


def test_unreachable_dask_scheduler_fails_with_one_line(tmp_path):
    run = subprocess.run(
        [sys.executable, str(EXAMPLES / "disturbance_polygon.py"), "--backend", "synthetic"]
        + ["--dask", "tcp://127.0.0.1:1", "--no-progress", "--out", str(tmp_path / "dp")],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg"},
    )
    assert run.returncode != 0
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "tcp://127.0.0.1:1" in lines[0] and "--dask" in lines[0]
    assert "Traceback" not in run.stderr


def test_scheduler_probe_gives_up_after_its_timeout(monkeypatch):
    """A scheduler address that never answers (a filtered port) fails after the probe's
    timeout, which is below the 10 s a user waits at most, not after Dask's 30 s."""
    import socket

    from sweeps import runner

    asked = {}

    def never_answers(address, timeout):
        asked["timeout"] = timeout
        raise TimeoutError("timed out")

    monkeypatch.setattr(socket, "create_connection", never_answers)
    with pytest.raises(ConnectionError, match="no Dask scheduler answered within"):
        runner.check_scheduler("tcp://10.255.255.1:8786")
    assert 0 < asked["timeout"] <= 10.0


def _walk_end(scenario) -> float:
    return plan_footsteps(scenario.gait).end_time()


@pytest.mark.parametrize("scenario_type", [LipmScenario, WalkingScenario])
def test_push_after_the_walk_ends_is_refused_naming_the_field(scenario_type):
    scenario = scenario_type()
    end = _walk_end(scenario)
    scenario.pushes = [Push(magnitude=100.0, start_time=end + 0.5)]
    with pytest.raises(
        ValueError, match=rf"pushes\[0\].start_time = .*before the walk ends at {end:g} s"
    ):
        scenario.validate()
    last = scenario.gait.n_steps
    scenario.pushes = [Push(magnitude=100.0, ssp_index=last + 1, fraction_left=0.5)]
    with pytest.raises(ValueError, match=rf"pushes\[0\].ssp_index = {last + 1}: .*1 to {last}"):
        scenario.validate()
    # the last SSP is still part of the walk, and a push just before the end too
    scenario.pushes = [
        Push(magnitude=100.0, ssp_index=last, fraction_left=0.0),
        Push(magnitude=100.0, start_time=end - 0.01),
    ]
    scenario.validate()
    scenario.pushes.append(Push(magnitude=1.0, start_time=end))
    with pytest.raises(ValueError, match=r"pushes\[2\]"):
        scenario.validate()


def _no_push_scenario(tmp_path) -> Path:
    text = (EXAMPLES / "scenarios" / "push_recovery.yaml").read_text()
    head = text[: text.index("\npushes:")]
    path = tmp_path / "no_push.yaml"
    path.write_text(head + "\npushes: []\n")
    return path


def test_push_recovery_without_a_push_walks_and_says_so(tmp_path, capsys, monkeypatch):
    main = _main("push_recovery.py")
    runs = []

    def fake_run_walking(scenario, *, window=None):  # the whole-body walk is not the point
        runs.append((scenario, window))
        return SimpleNamespace(survived=True), None, {"landings": []}, {}

    monkeypatch.setitem(main.__globals__, "run_walking", fake_run_walking)
    path = _no_push_scenario(tmp_path)
    assert main(["--scenario", str(path), "--out", str(tmp_path)]) == 0
    ((scenario, window),) = runs
    assert scenario.pushes == [] and window is None
    assert "no push" in capsys.readouterr().out
    with pytest.raises(SystemExit) as stop:  # --force has nothing to scale
        main(["--scenario", str(path), "--force", "100"])
    assert stop.value.code != 0 and len(runs) == 1
    line = _last_error_line(capsys)
    assert "--force" in line and "no push" in line


def test_lipm_example_help_runs_nothing(tmp_path):
    run = subprocess.run(
        [sys.executable, str(EXAMPLES / "lipm_push_recovery.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg"},
    )
    assert run.returncode == 0
    assert "--scenario" in run.stdout and "--out" in run.stdout and "--figure" in run.stdout
    assert "survived" not in run.stdout and "wrote" not in run.stdout


def test_lipm_example_scenario_needs_a_figure(tmp_path, capsys):
    main = _main("lipm_push_recovery.py")
    scenario = EXAMPLES / "scenarios" / "lipm_fig3a.yaml"
    with pytest.raises(SystemExit) as stop:
        main(["--scenario", str(scenario), "--out", str(tmp_path)])
    assert stop.value.code != 0
    assert "--scenario needs --figure" in _last_error_line(capsys)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "content, says",
    [
        ("gait: {n_stepz: 3}\n", "scenario.gait.n_stepz: unknown field"),
        ("gait: {n_steps: three}\n", "scenario.gait.n_steps = 'three': must be a number"),
        ("gait: {n_steps: 3.5}\n", "scenario.gait.n_steps = 3.5: must be an integer"),
        ("gait: [1, 2]\n", "scenario.gait: expected a mapping"),
        ("gait: {n_steps: 3\n", "scenario: invalid YAML"),
        ("- 1\n- 2\n", "scenario: expected a mapping of fields"),
        ("lipm: {mass: -1.0}\n", "scenario.lipm.mass"),
    ],
)
def test_lipm_loader_names_the_field_of_a_bad_file(content, says, tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(content)
    with pytest.raises(ValueError, match=re.escape(says)):
        load_lipm_scenario(str(path))


def test_lipm_loader_refuses_missing_files_and_directories_and_reads_an_empty_one(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        load_lipm_scenario(str(tmp_path / "missing.yaml"))
    folder = tmp_path / "folder.yaml"
    folder.mkdir()
    with pytest.raises(ValueError, match="is a directory"):
        load_lipm_scenario(str(folder))
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    assert load_lipm_scenario(str(empty)) == LipmScenario()  # every field at its default


@pytest.mark.parametrize(
    "script, extra",
    [
        ("lipm_push_recovery.py", ["--figure", "3a"]),
        ("walk_in_place.py", []),
        ("push_recovery.py", []),
        ("disturbance_polygon.py", []),
    ],
)
def test_examples_refuse_an_unknown_field_in_one_line(script, extra, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("gait: {n_stepz: 3}\n")
    run = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *extra, "--scenario", str(bad)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"},
    )
    assert run.returncode == 2, run.stderr
    last = run.stderr.strip().splitlines()[-1]
    assert "scenario.gait.n_stepz: unknown field" in last
    assert "Traceback" not in run.stderr


@pytest.mark.parametrize(
    ("overrides", "says"),
    [
        (
            "{plant_config: {time_step: 0.001}, control_period: 0.0015}",
            r"control_period = 0\.0015 s: must be a whole number of plant_config\.time_step",
        ),
        ("{control_period: 0.02}", r"control_period = 0\.02 s: must lie in \(0, 0\.01\]"),
        (
            "{plant_config: {time_step: 0.0005}, control_period: 0.0015}",
            r"pattern\.update_period = 0\.002 s: must be a whole number of the control period",
        ),
        (
            "{plant_config: {time_step: 0.0005}, log_period: 0.00525}",
            r"log_period = 0\.00525 s: must be a whole number of the control period",
        ),
    ],
)
def test_rates_must_be_whole_multiples_of_the_plant_step(overrides, says):
    """The control period is a whole number of plant steps, and every slower period (pattern,
    stepping, scaler, MPC, log) a whole number of control periods."""
    from diagrams.walking_scenario import load_walking_scenario

    with pytest.raises(ValueError, match=says):
        load_walking_scenario(EXAMPLES / "scenarios" / "walk_in_place.yaml", overrides=overrides)


def test_control_period_defaults_to_the_plant_step():
    s = WalkingScenario()
    assert s.tick() == s.plant_config.time_step
    s.plant_config.time_step = 0.001  # (so that the 2 ms stepping period is a multiple)
    s.control_period = 2 * s.plant_config.time_step
    s.log_period = 10 * s.plant_config.time_step  # a whole number of control periods
    s.validate()
    assert s.tick() == 2 * s.plant_config.time_step
