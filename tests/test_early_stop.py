"""Early stop of sweep trials: the recovery criterion, and on the LIPM the early-stopped run
as the prefix of the full-length one."""

import dataclasses
import math

import pytest

from sweeps.early_stop import LIPM_EARLY_STOP, WHOLEBODY_EARLY_STOP, EarlyStopParams, RecoveryWatch

GOOD = dict(cp_error=0.001, step_shift=0.002, is_ssp=True, ssp_time=0.6, dsp_time=0.3)


def _watch(**params):
    return RecoveryWatch(
        dataclasses.replace(LIPM_EARLY_STOP, **params), t_ssp=0.6, t_dsp=0.3, push_end=6.1
    )


def _feed(watch, t0, t1, **sample):
    t = t0
    while t <= t1 + 1e-9:
        if watch.due(t) and watch.update(t, watch.good(**{**GOOD, **sample})):
            return t
        t += 0.002  # [s] simulator steps
    return None


def test_recovered_after_the_hold_time_counted_from_the_push_end():
    w = _watch()
    assert _feed(w, 5.9, 7.8) is None  # good samples, but the hold starts at the push end
    assert _feed(w, 7.8, 8.5) == pytest.approx(6.1 + 1.8, abs=0.011)
    assert w.recovered and w.update(9.0, False)  # latched
    assert w.summary()["early_stop_time"] == pytest.approx(7.9, abs=0.011)


@pytest.mark.parametrize(
    "bad",
    [
        dict(cp_error=0.02),  # CP error above 1 cm
        dict(step_shift=0.05),  # the landing is off the plan
        dict(ssp_time=0.55),  # re-timed step
        dict(dsp_time=0.2),  # shortened DSP
    ],
)
def test_a_bad_sample_restarts_the_hold(bad):
    w = _watch()
    assert _feed(w, 6.1, 7.5) is None
    assert _feed(w, 7.5, 7.52, **bad) is None  # resets
    assert _feed(w, 7.52, 10.0) == pytest.approx(7.52 + 1.8, abs=0.011)
    assert not _watch().good(**{**GOOD, **bad})


def test_step_shift_only_counts_in_single_support_and_tilt_only_on_the_whole_body():
    w = _watch()
    assert w.good(**{**GOOD, "is_ssp": False, "step_shift": 0.5})
    wb = RecoveryWatch(WHOLEBODY_EARLY_STOP, t_ssp=0.6, t_dsp=0.3, push_end=6.1)
    assert wb.good(**GOOD, tilt=0.02)
    assert not wb.good(**GOOD, tilt=0.08)
    assert not wb.good(**GOOD)  # no tilt given: not recovered


def test_no_decision_gives_nan_and_bad_params_are_refused():
    s = _watch().summary()
    assert math.isnan(s["early_stop_time"]) and math.isnan(s["early_stop_wall"])
    with pytest.raises(ValueError, match="early_stop.hold_time"):
        EarlyStopParams(hold_time=0.0).validate()
    with pytest.raises(ValueError, match="early_stop.cp_error_max"):
        EarlyStopParams(cp_error_max=-0.01).validate()
    with pytest.raises(ValueError, match="early_stop.check_period"):
        EarlyStopParams(hold_time=0.5, check_period=1.0).validate()
    with pytest.raises(ValueError, match="early_stop.tilt_max"):
        EarlyStopParams(tilt_max=0.0).validate()


@pytest.mark.slow
def test_lipm_early_stopped_trial_is_the_prefix_of_the_full_one():
    from diagrams.lipm_walking import LipmScenario
    from sweeps.backends import LipmBackend
    from sweeps.disturbance_polygon import SweepCase

    scenario = LipmScenario()
    scenario.gait.n_steps = 8  # three steps after the push SSP
    backend = LipmBackend(scenario=scenario)
    snap = backend.prepare_case("proposed", SweepCase(name="p70", fraction_left=0.7))
    for impulse in (30.0, 90.0):  # survived (recovers), fallen (no decision)
        plain = backend.run_trial_from(snap, 270.0, impulse)
        full = backend.run_trial_from(
            snap, 270.0, impulse, early_stop=LIPM_EARLY_STOP, observe=True
        )
        early = backend.run_trial_from(snap, 270.0, impulse, early_stop=LIPM_EARLY_STOP)
        assert full.survived == plain.survived  # watching does not change the trial
        assert full.summary["max_cp_error"] == plain.summary["max_cp_error"]
        assert early.survived == full.summary["early_stop_survived"] == full.survived
        t_stop = early.summary["early_stop_time"]
        assert t_stop == full.summary["early_stop_time"] or (
            math.isnan(t_stop) and math.isnan(full.summary["early_stop_time"])
        )
        if impulse == 30.0:
            assert snap.push_start + 0.2 + 1.8 <= t_stop < full.summary["end_time"] - 1.0
        else:
            assert math.isnan(t_stop) and not early.survived
            assert early.summary["fall_time"] == full.summary["fall_time"]


def test_validation_report_counts_flips_and_time_saved(capsys):
    import runpy
    from pathlib import Path

    script = Path(__file__).parents[1] / "scripts" / "validate_early_stop.py"
    report = runpy.run_path(str(script), run_name="lib")["report"]

    def row(full, early, stop, wall, to_decision):
        return dict(
            method="proposed",
            case="p70",
            direction_deg="0.0",
            impulse_Ns="40.0",
            survived_full=str(full),
            survived_early=str(early),
            flip=str(int(full != early)),
            early_stop_time=stop,
            end_time="16.42",
            wall_full_s=wall,
            wall_to_decision_s=to_decision,
        )

    rows = [
        row(1, 1, "8.4", "30", "10"),  # decided early: 20 s saved
        row(0, 0, "nan", "5", ""),  # fell: nothing to save
        row(0, 1, "9.0", "25", "15"),  # a flip: early stop says survived, it fell later
    ]
    report(rows, "lipm")
    text = capsys.readouterr().out
    assert (
        "3 near-limit trials (1 survived full length), 2 decided recovered early, 1 flips" in text
    )
    assert "60 s full length, 30 s after the decisions = 50.0 % saved" in text
    assert "flip: proposed p70 0.0 deg 40.0 N s" in text


def test_a_backend_stops_early_by_default_only_with_200_near_limit_trials_and_no_flip():
    """The default follows the committed validation (scripts/validate_early_stop.py): a
    backend stops early by default exactly when its record (results/early_stop_<backend>.csv)
    holds 200 near-limit trials or more without a flip (the LIPM's and the whole body's do)."""
    import csv
    from pathlib import Path

    from sweeps.backends import LipmBackend
    from sweeps.wholebody import WholeBodyBackend

    results = Path(__file__).resolve().parents[1] / "results"
    for name, backend in (("lipm", LipmBackend), ("wholebody", WholeBodyBackend)):
        with (results / f"early_stop_{name}.csv").open(newline="") as f:
            rows = list(csv.DictReader(f))
        assert rows and {r["backend"] for r in rows} == {name}
        flips = [r for r in rows if r["survived_full"] != r["survived_early"]]
        assert all((r["flip"] == "1") == (r in flips) for r in rows)
        validated = len(rows) >= 200 and not flips
        assert backend.early_stop_validated == validated, (name, len(rows), len(flips))
    assert LipmBackend.early_stop_validated and WholeBodyBackend.early_stop_validated
