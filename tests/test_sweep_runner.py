"""Sweep runner: results, CSV, resume after a kill, process pool and Dask paths, LIPM branch."""

import csv
import dataclasses
import math

import numpy as np
import pytest

from diagrams.methods import METHODS as METHOD_CLASSES
from diagrams.methods import apply_method
from sweeps import csv_cache
from sweeps.backends import LipmBackend, SyntheticBackend
from sweeps.csv_cache import read_results
from sweeps.disturbance_polygon import SweepCase, SweepSpec, polygon_area
from sweeps.runner import run_sweep
from systems.step_adjustment import KHADIV_WEIGHTS

CASES = (SweepCase(name="p70", fraction_left=0.7), SweepCase(name="p30", fraction_left=0.3))
SPEC = SweepSpec(
    methods=("proposed", "no_stepping"),
    cases=CASES,
    directions_deg=(0.0, 90.0, 180.0, 270.0),
    impulse_low=5.0,
    impulse_high=150.0,
    tolerance=1.0,
)


def _rows(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    return sorted(
        (r["method"], r["case"], float(r["direction_deg"]), float(r["impulse_Ns"]), r["survived"])
        for r in rows
        if None not in r.values()  # a row cut short by a kill is ignored, as the runner does
    )


def _results(outcome):
    return {k: (s.status, s.result) for k, s in outcome.searches.items()}


def test_serial_sweep_finds_the_synthetic_thresholds(tmp_path):
    backend = SyntheticBackend()
    out = run_sweep(backend, SPEC, csv_path=tmp_path / "a.csv", executor="serial", progress=False)
    assert out.complete
    for (method, case, d), s in out.searches.items():
        thr = backend.threshold(method, case, d)
        assert s.result <= thr < s.result + 1.0, (method, case.name, d)
    # one CSV row per trial, each consistent with the closed form
    rows = _rows(tmp_path / "a.csv")
    assert len(rows) == out.trials_run == sum(len(s.history) for s in out.searches.values())
    for method, case_name, d, impulse, survived in rows:
        case = next(c for c in CASES if c.name == case_name)
        assert survived == str(int(impulse <= backend.threshold(method, case, d)))
    # one prepare per (method, case): the trials branch from the snapshot
    assert backend.prepared == len(SPEC.methods) * len(SPEC.cases)
    areas = out.areas()
    assert set(areas) == {(m, c.name) for m in SPEC.methods for c in CASES}
    dirs, radii = out.polygons()["p70"]["proposed"]
    assert areas[("proposed", "p70")] == pytest.approx(polygon_area(dirs, radii))
    assert areas[("proposed", "p70")] > areas[("no_stepping", "p70")]


def test_killed_sweep_resumes_to_the_same_results(tmp_path):
    straight = run_sweep(
        SyntheticBackend(),
        SPEC,
        csv_path=tmp_path / "straight.csv",
        executor="serial",
        progress=False,
    )
    path = tmp_path / "killed.csv"
    k = 13
    with pytest.raises(RuntimeError, match="killed"):
        run_sweep(
            SyntheticBackend(fail_after=k), SPEC, csv_path=path, executor="serial", progress=False
        )
    assert len(_rows(path)) == k  # every finished trial was written before the kill
    with open(path, "a") as f:  # and the kill left half a row behind
        f.write("synthetic,proposed,p70,5,0.7,,0.0,9")
    # a run with a limit stops early, then a run without finishes
    partial = run_sweep(
        SyntheticBackend(), SPEC, csv_path=path, executor="serial", max_trials=7, progress=False
    )
    assert partial.trials_run == 7 and partial.trials_replayed == k and not partial.complete
    resumed = run_sweep(SyntheticBackend(), SPEC, csv_path=path, executor="serial", progress=False)
    assert resumed.complete
    assert resumed.trials_replayed == k + 7
    assert resumed.trials_replayed + resumed.trials_run == straight.trials_run  # nothing rerun
    assert _results(resumed) == _results(straight)
    assert _rows(path) == _rows(tmp_path / "straight.csv")
    again = run_sweep(SyntheticBackend(), SPEC, csv_path=path, executor="serial", progress=False)
    assert again.trials_run == 0 and _results(again) == _results(straight)


def test_rows_of_other_code_or_configuration_are_not_replayed(tmp_path, monkeypatch):
    spec = dataclasses.replace(SPEC, cases=CASES[:1], methods=("proposed",))
    path = tmp_path / "sweep.csv"
    first = run_sweep(SyntheticBackend(), spec, csv_path=path, executor="serial", progress=False)
    n = first.trials_run
    with open(path, newline="") as f:
        assert n > 0 and len({r["fingerprint"] for r in csv.DictReader(f)}) == 1
    # another configuration (a different synthetic threshold): every trial again
    other = run_sweep(
        SyntheticBackend(base=50.0), spec, csv_path=path, executor="serial", progress=False
    )
    assert other.trials_replayed == 0 and other.rows_stale == n and other.trials_run > 0
    # other code: the same configuration, but code_version changed
    monkeypatch.setattr(csv_cache, "code_version", lambda: "edited")
    again = run_sweep(SyntheticBackend(), spec, csv_path=path, executor="serial", progress=False)
    assert again.trials_replayed == 0 and again.trials_run == n
    assert _results(again) == _results(first)


def test_code_version_changes_with_a_code_file_and_not_with_others(tmp_path, monkeypatch):
    (tmp_path / "systems").mkdir()
    (tmp_path / "systems" / "block.py").write_text("GAIN = 1.0\n")
    (tmp_path / "systems" / "notes.txt").write_text("not code\n")
    monkeypatch.setattr(csv_cache, "_PROJECT_ROOT", tmp_path)

    def version():
        csv_cache.code_version.cache_clear()
        return csv_cache.code_version()

    v0 = version()
    (tmp_path / "systems" / "notes.txt").write_text("edited\n")
    assert version() == v0
    (tmp_path / "systems" / "block.py").write_text("GAIN = 2.0\n")
    assert version() != v0
    csv_cache.code_version.cache_clear()


def test_process_pool_gives_the_serial_results(tmp_path):
    spec = dataclasses.replace(SPEC, cases=CASES[:1], methods=("proposed",))
    serial = run_sweep(
        SyntheticBackend(), spec, csv_path=tmp_path / "s.csv", executor="serial", progress=False
    )
    pooled = run_sweep(
        SyntheticBackend(),
        spec,
        csv_path=tmp_path / "p.csv",
        executor="process",
        workers=2,
        progress=False,
    )
    assert _results(pooled) == _results(serial)
    assert _rows(tmp_path / "p.csv") == _rows(tmp_path / "s.csv")


def test_dask_local_cluster_runs_a_tiny_sweep_and_shuts_down(tmp_path):
    from dask.distributed import default_client

    spec = SweepSpec(
        methods=("proposed",),
        cases=CASES[:1],
        directions_deg=(90.0, 270.0),
        impulse_low=5.0,
        impulse_high=150.0,
        tolerance=4.0,
    )
    serial = run_sweep(
        SyntheticBackend(), spec, csv_path=tmp_path / "s.csv", executor="serial", progress=False
    )
    out = run_sweep(
        SyntheticBackend(),
        spec,
        csv_path=tmp_path / "d.csv",
        executor="dask",
        workers=1,
        dask_processes=False,
        progress=False,
    )
    assert out.complete and _results(out) == _results(serial)
    assert len(read_results(tmp_path / "d.csv")) == serial.trials_run
    with pytest.raises(ValueError):
        default_client()  # no client left running
    # the scheduler-address path, against a cluster that outlives the sweep
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster:
        remote = run_sweep(
            SyntheticBackend(),
            spec,
            csv_path=tmp_path / "r.csv",
            executor="dask",
            dask_address=cluster.scheduler_address,
            progress=False,
        )
        assert _results(remote) == _results(serial)
        assert cluster.status.name == "running"  # the sweep closed its client, not the cluster


def test_apply_method_sets_the_method_and_keeps_the_shared_parameters():
    from diagrams.lipm_walking import LipmScenario

    base = LipmScenario()
    m2 = apply_method(base, "cpmpc_khadiv")
    assert type(m2.method) is METHOD_CLASSES["cpmpc_khadiv"] and not m2.method.footstep_adjustment
    assert m2.method.stepping_nominal == "pattern"
    assert tuple(m2.method.stepping_weights) == KHADIV_WEIGHTS
    assert type(base.method) is METHOD_CLASSES["proposed"]  # the base scenario is untouched
    assert m2.stepping == base.stepping and m2.mpc == base.mpc
    assert apply_method(base, "no_stepping").method.stepping is False
    assert apply_method(base, "proposed_dsp").method.dsp_scaler is True
    with pytest.raises(ValueError, match="method = 'nonsense': must be one of proposed"):
        apply_method(base, "nonsense")


@pytest.mark.slow
def test_lipm_trial_branched_from_snapshot_equals_full_simulation():
    from diagrams.lipm_walking import LipmScenario

    scenario = LipmScenario()
    scenario.gait.n_steps = 6  # one step after the push SSP; the walk ends 3.3 s after it
    backend = LipmBackend(scenario=scenario)
    case = SweepCase(name="p70", fraction_left=0.7)
    snap = backend.prepare_case("proposed", case)
    assert not snap.fell_before_push and scenario.end_time() - snap.push_start > 3.0
    for impulse, expect in ((30.0, True), (90.0, False)):
        branched = backend.run_trial_from(snap, 270.0, impulse)
        full = backend.run_full_trial("proposed", case, 270.0, impulse)
        assert branched.survived == full.survived == expect, impulse
        if expect:
            assert math.isnan(branched.summary["fall_time"])
        else:
            assert branched.summary["fall_time"] == pytest.approx(
                full.summary["fall_time"], abs=2e-3
            )
        assert branched.summary["max_cp_error"] == pytest.approx(
            full.summary["max_cp_error"], rel=0.02
        )
    # the fall criterion is the one of the LIPM example's own run, simulate_lipm
    from diagrams.lipm_walking import simulate_lipm

    reference = apply_method(scenario, "proposed")
    reference.pushes = [backend._push(case, 270.0, 90.0)]
    own = simulate_lipm(reference)
    assert not own.survived
    assert own.fall_time == pytest.approx(branched.summary["fall_time"], abs=2e-3)


def test_example_cli_writes_csvs_and_plot(tmp_path, capsys):
    import runpy
    from pathlib import Path

    script = Path(__file__).parents[1] / "examples" / "disturbance_polygon.py"
    main = runpy.run_path(str(script), run_name="cli")["main"]
    out = tmp_path / "dp"
    argv = ["--backend", "synthetic", "--serial", "--no-progress", "--out", str(out)]
    assert main(argv + ["--directions", "0,90,180,270", "--max-trials", "5"]) == 1  # stopped
    assert main(argv + ["--directions", "0,90,180,270"]) == 0  # resumed to the end
    text = capsys.readouterr().out
    assert "5 replayed" in text and "proposed / cpmpc_khadiv" in text
    assert "proposed / zmp_mpc_stepping" in text and "proposed / no_stepping" in text
    assert out.with_suffix(".png").stat().st_size > 10_000
    with open(tmp_path / "dp_polygons.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    methods = runpy.run_path(str(script), run_name="cli")["FIG3B_METHODS"]
    assert len(rows) == len(methods) * 3 * 4  # methods x cases x directions
    assert all(r["status"] == "bracketed" for r in rows)


def test_example_cli_refuses_early_stop_for_a_backend_without_a_criterion(tmp_path, capsys):
    import runpy
    from pathlib import Path

    script = Path(__file__).parents[1] / "examples" / "disturbance_polygon.py"
    main = runpy.run_path(str(script), run_name="cli")["main"]
    argv = ["--backend", "synthetic", "--serial", "--out", str(tmp_path / "dp")]
    with pytest.raises(SystemExit) as exit_info:
        main(argv + ["--early-stop", "on"])
    assert exit_info.value.code == 2
    assert "--early-stop: sweep.early_stop = True" in capsys.readouterr().err
    assert not (tmp_path / "dp.csv").exists()  # refused before any trial
    with pytest.raises(SystemExit):
        main(argv + ["--bracket-margin", "-1"])
    assert "sweep.bracket_margin" in capsys.readouterr().err


@pytest.mark.slow
def test_wholebody_trials_branched_from_snapshot_equal_full_simulation():
    from diagrams.walking_scenario import WalkingScenario
    from sweeps.wholebody import WholeBodyBackend

    scenario = WalkingScenario()
    scenario.gait.n_steps = 2  # push in SSP 1 (left support): a short prepare
    backend = WholeBodyBackend(scenario=scenario)
    case = SweepCase(name="s1p70", ssp_index=1, fraction_left=0.7)
    snap = backend.prepare_case("proposed", case)
    assert not snap.fell_before_push

    def plant_log():
        return snap.sim.log(snap.simulator.get_context())["plant_state"].copy()

    t_push = snap.push_start

    first = backend.run_trial_from(snap, 270.0, 150.0)
    first_log = plant_log()
    other = backend.run_trial_from(snap, 90.0, 150.0)  # a different push in between
    again = backend.run_trial_from(snap, 270.0, 150.0)
    again_log = plant_log()
    full = backend.run_full_trial("proposed", case, 270.0, 150.0)
    assert not first.survived and not other.survived and not full.survived
    # Trials do not leak into each other: the snapshot restores the IK's Python-side memory
    # (velocity history, warm start) with the context, so a repeated trial is the same run.
    assert again.summary["fall_time"] == first.summary["fall_time"]
    # each trial's log is its own: from the push on (the snapshot clears the logs)
    log_times = snap.sim.log(snap.simulator.get_context())["time"]
    assert log_times[0] >= t_push - 1e-9 and np.all(np.diff(log_times) > 0)
    assert other.summary["max_cp_error"] != first.summary["max_cp_error"]
    assert again_log.shape == first_log.shape
    assert np.max(np.abs(again_log - first_log)) < 1e-9  # the same run, to round-off
    assert again.summary["max_cp_error"] == pytest.approx(first.summary["max_cp_error"], rel=1e-9)
    # the branch equals the full run to round-off, which can move the detected fall by one
    # plant step (measured: one 2 ms step)
    step = scenario.plant_config.time_step
    assert first.summary["fall_time"] == pytest.approx(full.summary["fall_time"], abs=1.5 * step)
    assert first.summary["max_cp_error"] == pytest.approx(full.summary["max_cp_error"], rel=0.02)
    assert other.summary["fall_time"] != first.summary["fall_time"]  # the push was swapped


@pytest.mark.parametrize("executor", ["serial", "process"])
def test_neighbour_brackets_find_the_plain_vertices_with_fewer_trials(tmp_path, executor):
    spec = SweepSpec(
        methods=("proposed", "cpmpc_khadiv"),
        cases=CASES,
        directions_deg=tuple(30.0 * i for i in range(12)),
        impulse_low=5.0,
        impulse_high=150.0,
        tolerance=1.0,
    )
    assert spec.neighbour_brackets  # on by default
    plain_spec = dataclasses.replace(spec, neighbour_brackets=False)
    plain = run_sweep(
        SyntheticBackend(), plain_spec, csv_path=tmp_path / "p.csv", executor="serial"
    )
    backend = SyntheticBackend()
    kw = dict(executor=executor, workers=2) if executor == "process" else dict(executor="serial")
    out = run_sweep(backend, spec, csv_path=tmp_path / "b.csv", progress=False, **kw)
    assert out.complete and plain.complete
    for key, s in out.searches.items():
        method, case, d = key
        assert abs(s.result - plain.searches[key].result) <= spec.tolerance, key
        assert s.result <= backend.threshold(method, case, d) < s.result + spec.tolerance
    assert out.trials_run < plain.trials_run
    # wave-1 directions (every other one) started from their neighbours' bracket
    assert out.searches[("proposed", CASES[0], 30.0)].history[0][0] > spec.impulse_low
    assert out.searches[("proposed", CASES[0], 0.0)].history[0][0] == spec.impulse_low
    # a rerun replays every trial, wave by wave
    again = run_sweep(SyntheticBackend(), spec, csv_path=tmp_path / "b.csv", executor="serial")
    assert again.trials_run == 0 and again.trials_replayed == out.trials_run
    assert _results(again) == _results(out)


def test_early_stop_option_and_fingerprint():
    from sweeps.csv_cache import sweep_fingerprint
    from sweeps.early_stop import LIPM_EARLY_STOP

    synthetic = SyntheticBackend()
    assert synthetic.early_stop_params(None) is None  # no criterion: off by default
    with pytest.raises(ValueError, match="early_stop = True: the synthetic backend"):
        run_sweep(
            synthetic,
            dataclasses.replace(SPEC, early_stop=True),
            csv_path="unused.csv",
            executor="serial",
        )
    with pytest.raises(ValueError, match="sweep.early_stop = 'yes'"):
        dataclasses.replace(SPEC, early_stop="yes").validate()
    with pytest.raises(ValueError, match="sweep.bracket_margin"):
        dataclasses.replace(SPEC, bracket_margin=-0.1).validate()
    lipm = LipmBackend.__new__(LipmBackend)  # the class defaults only, no scenario needed
    assert lipm.early_stop_params(None) is LIPM_EARLY_STOP  # validated: on by default
    assert lipm.early_stop_params(True) is LIPM_EARLY_STOP
    assert lipm.early_stop_params(False) is None
    # rows with and without early stop never share a fingerprint
    with_stop = sweep_fingerprint(synthetic, early_stop=LIPM_EARLY_STOP)
    assert with_stop != sweep_fingerprint(synthetic)
    other = dataclasses.replace(LIPM_EARLY_STOP, hold_time=1.0)
    assert sweep_fingerprint(synthetic, early_stop=other) != with_stop
