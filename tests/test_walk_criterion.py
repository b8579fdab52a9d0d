"""The walk criterion (sweeps/walk_criterion.py): every comparison method walks 14 steps in
place, lands within 25 mm of F_des and survives 5 N s from 12 directions, on the LIPM and on
the whole body, with the defaults the tuning rule chose (scripts/tune_methods.py)."""

import logging

import pytest

from diagrams.lipm_walking import load_lipm_scenario
from diagrams.methods import FIGURE_METHODS
from sweeps.backends import LipmBackend
from sweeps.walk_criterion import WalkCheck, WalkCriterion, check_walk

# the methods of Fig. 3(b) whose polygons are compared (the no-stepping floor is not one)
COMPARED = tuple(m for m in FIGURE_METHODS["3b"] if m != "no_stepping")


@pytest.mark.parametrize(
    "text, field",
    [
        (dict(n_steps=6), "walk_criterion.n_steps"),
        (dict(n_steps=12.5), "walk_criterion.n_steps"),
        (dict(landing_tolerance=-0.01), "walk_criterion.landing_tolerance"),
        (dict(push_impulse=0.0), "walk_criterion.push_impulse"),
        (dict(directions_deg=(0.0, 0.0)), "walk_criterion.directions_deg"),
    ],
)
def test_bad_criterion_is_refused_with_its_field(text, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        WalkCriterion(**text).validate()


def test_each_part_of_the_criterion_can_fail_on_its_own():
    def check(**kw):
        base = dict(
            method="m",
            backend="b",
            walked=True,
            fall_time=None,
            max_landing_error=0.010,
            landings=14,
            pushes={0.0: True, 90.0: True},
        )
        return WalkCheck(**{**base, **kw})

    assert check().passed
    assert check(max_landing_error=None).passed  # not measured (LIPM): not a failure
    (line,) = check(walked=False, fall_time=9.69).failures()
    assert "9.69 s" in line
    (line,) = check(max_landing_error=0.108).failures()
    assert "108.0 mm" in line
    (line,) = check(pushes={0.0: True, 180.0: False, 270.0: False}).failures()
    assert "180, 270 deg" in line


def _lipm_backend():
    return LipmBackend(scenario=load_lipm_scenario("examples/scenarios/dp_lipm.yaml"))


@pytest.mark.slow
@pytest.mark.parametrize("method", COMPARED)
def test_every_compared_method_walks_on_the_lipm(method, full_run, caplog):
    """Short form: 9 steps (the walk goes on 5.3 s after the push), 5 N s from behind, the
    early stop on; CPSTEP_FULL=1: the criterion itself (14 steps, 12 directions, no early
    stop)."""
    caplog.set_level(logging.ERROR, logger="systems")
    criterion = (
        WalkCriterion()
        if full_run
        else WalkCriterion(n_steps=9, directions_deg=(90.0,), early_stop=True)
    )
    check = check_walk(_lipm_backend(), method, criterion)
    assert check.passed, str(check)
    assert check.max_landing_error is None  # the LIPM has no swing leg to measure


@pytest.mark.slow
def test_the_criterion_fails_a_push_the_robot_cannot_take(caplog):
    """The pushes are real: without stepping, 60 N s from behind at 70 % left is not caught."""
    caplog.set_level(logging.ERROR, logger="systems")
    criterion = WalkCriterion(n_steps=9, push_impulse=60.0, directions_deg=(90.0,), early_stop=True)
    check = check_walk(_lipm_backend(), "no_stepping", criterion)
    assert check.walked and check.pushes == {90.0: False}
    assert not check.passed


# measured after the tuning rule (scripts/tune_methods.py), with [24]'s b_nom from the walking
# pattern, the swing leg's inertial feed-forward and every landing re-based on the measured
# foot, at the 2 ms default: every compared method passes the full criterion (docs/decisions.md,
# "Swing-leg inertial feed-forward"); without those two, method 4 lands 30.7 mm off F_des
# ("Method 4's horizon and footstep weight")
@pytest.mark.slow
@pytest.mark.parametrize("method", COMPARED)
def test_every_compared_method_walks_on_the_whole_body(method, full_run, caplog):
    """Short form (CI): 9 steps without push (survived, every landing within 25 mm) and
    5 N s from behind; CPSTEP_FULL=1: the 14-step walk and all 12 directions. About half a
    minute per method in the short form, minutes in the full one."""
    from diagrams.walking_scenario import load_walking_scenario
    from sweeps.wholebody import WholeBodyBackend

    caplog.set_level(logging.ERROR, logger="systems")
    scenario = load_walking_scenario("examples/scenarios/walk_in_place.yaml")
    criterion = (
        WalkCriterion()
        if full_run
        else WalkCriterion(n_steps=9, directions_deg=(90.0,), early_stop=True)
    )
    check = check_walk(WholeBodyBackend(scenario=scenario), method, criterion)
    assert check.landings == criterion.n_steps
    assert check.passed, str(check)
