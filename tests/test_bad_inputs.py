"""Bad inputs stop with one line naming the flag or field and its allowed range."""

import runpy
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

from diagrams.lipm_walking import LipmScenario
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


def test_unreachable_dask_scheduler_fails_fast_with_one_line(tmp_path):
    t0 = time.perf_counter()
    run = subprocess.run(
        [sys.executable, str(EXAMPLES / "disturbance_polygon.py"), "--backend", "synthetic"]
        + ["--dask", "tcp://127.0.0.1:1", "--no-progress", "--out", str(tmp_path / "dp")],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "MPLBACKEND": "Agg"},
    )
    wall = time.perf_counter() - t0
    assert run.returncode != 0
    assert wall < 10.0, wall
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "tcp://127.0.0.1:1" in lines[0] and "--dask" in lines[0]
    assert "Traceback" not in run.stderr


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
