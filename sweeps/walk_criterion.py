"""The walk criterion: does a method walk, before its disturbance polygon is worth measuring?

A method passes on a backend (``sweeps.backends.LipmBackend`` or
``sweeps.wholebody.WholeBodyBackend``) when

1. it walks the paper's walk in place (Sec. VI-B: 14 steps of 0.6 s SSP + 0.3 s DSP) with no
   push and does not fall (the backend's survival test: LIPM, the CP never more than
   ``fall_cp_distance`` outside the support box and within ``final_cp_tolerance`` of the final
   box; whole body, the fall detector and the end-of-walk CP check);
2. every foot lands within ``landing_tolerance`` (25 mm) of the stepping controller's F_des
   (``diagrams.walking_report.landings``: the sole in the middle of the following DSP against
   F_des frozen at the end of the SSP). Only the whole body has a swing leg; the LIPM places
   each foot at F_des, so there the landing error is not measured (``None``);
3. it survives a push of ``push_impulse`` (5 N s, the low end of the disturbance polygon's
   bracket) from each of ``directions_deg`` (every 30 deg, paper convention: 90 deg pushes
   from back to front) at the polygon's first case, SSP 5 with 70 % of the SSP left, over the
   backend's push duration (0.2 s: 25 N). Each push is a trial of the backend branched from the
   walk at the push start (as in the sweeps), survived = no fall until the walk ends.

A method that passes has no zero vertex at 70 % left: its polygon measures push recovery, not
a walk that falls by itself. :func:`check_walk` runs the three parts; :class:`WalkCheck` holds
what they measured. ``scripts/tune_methods.py`` and ``tests/test_walk_criterion.py`` read it.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

from sweeps.disturbance_polygon import PAPER_DIRECTIONS_DEG, SweepCase, check_directions
from systems.validation import require_in_range, require_positive

PUSH_CASE = SweepCase(name="p70", fraction_left=0.7, ssp_index=5)  # the polygon's first case


@dataclass
class WalkCriterion:
    """What a method must do to count as walking (see the module docstring)."""

    n_steps: int = 14  # [-] SSPs of the walk in place (the paper's 14)
    landing_tolerance: float = 0.025  # [m] |landed sole - F_des|, every step (whole body)
    push_impulse: float = 5.0  # [N s] each push (over the backend's push duration)
    # [deg] push directions (paper convention, 90 deg = from back to front); none: only the
    # walk without a push and its landings
    directions_deg: tuple[float, ...] = PAPER_DIRECTIONS_DEG
    # [-] end a pushed trial, survived, once recovered (sweeps.early_stop); None: the
    # backend's default (off for both backends)
    early_stop: bool | None = None

    def validate(self, prefix: str = "walk_criterion") -> None:
        # SSP 5 is pushed; the walk must go on for at least 3 s after it (polygon survival)
        require_in_range(f"{prefix}.n_steps", self.n_steps, 9, 100)
        if int(self.n_steps) != self.n_steps:
            raise ValueError(f"{prefix}.n_steps = {self.n_steps!r}: must be an integer")
        require_in_range(f"{prefix}.landing_tolerance", self.landing_tolerance, 0.0, 0.2, unit="m")
        require_positive(f"{prefix}.push_impulse", self.push_impulse, unit="N s")
        require_in_range(f"{prefix}.push_impulse", self.push_impulse, 0.0, 200.0, unit="N s")
        if len(self.directions_deg):  # none: the walk and its landings only
            self.directions_deg = check_directions(f"{prefix}.directions_deg", self.directions_deg)


@dataclass
class WalkCheck:
    """What :func:`check_walk` measured for one method on one backend."""

    method: str  # the method name (diagrams.methods.METHODS)
    backend: str  # the backend's name ("lipm", "wholebody")
    walked: bool  # [-] the walk without a push survived
    fall_time: float | None  # [s] when the unpushed walk fell, None if it did not
    # [m] largest |landed sole - F_des| of the unpushed walk; None: not measured (LIPM)
    max_landing_error: float | None
    landings: int  # [-] landings measured (0 on the LIPM)
    # push direction [deg] -> survived, for the pushes of the criterion
    pushes: dict = field(default_factory=dict)
    criterion: WalkCriterion = field(default_factory=WalkCriterion)

    def failures(self) -> list[str]:
        """One line per part of the criterion that failed (empty: passed)."""
        out = []
        if not self.walked:
            out.append(f"fell at t = {self.fall_time:.2f} s of the walk without a push")
        tol = self.criterion.landing_tolerance
        if self.max_landing_error is not None and not self.max_landing_error <= tol:
            out.append(
                f"a landing {1e3 * self.max_landing_error:.1f} mm off F_des (> {1e3 * tol:.0f} mm)"
            )
        fell = [d for d, ok in self.pushes.items() if not ok]
        if fell:
            out.append(
                f"fell from a {self.criterion.push_impulse:g} N s push at "
                + ", ".join(f"{d:g}" for d in fell)
                + " deg"
            )
        return out

    @property
    def passed(self) -> bool:
        return not self.failures()

    def __str__(self) -> str:
        landing = (
            "landings not measured (no swing leg)"
            if self.max_landing_error is None
            else f"{self.landings} landings, largest error {1e3 * self.max_landing_error:.1f} mm"
        )
        survived = sum(self.pushes.values())
        pushes = (
            f"{survived}/{len(self.pushes)} pushes of {self.criterion.push_impulse:g} N s survived"
            if self.pushes
            else "no pushes"
        )
        walk = "walked" if self.walked else "fell in"
        steps = f"{walk} {self.criterion.n_steps} steps"
        head = f"{self.method} on {self.backend}: {steps}, {landing}, {pushes}"
        verdict = "passed" if self.passed else "FAILED (" + "; ".join(self.failures()) + ")"
        return f"{head}: {verdict}"


def _with_steps(backend, n_steps: int):
    """A backend of the same kind and push duration on a copy of ``backend``'s scenario with
    ``n_steps`` SSPs."""
    scenario = copy.deepcopy(backend.scenario)
    scenario.gait.n_steps = int(n_steps)
    return type(backend)(scenario=scenario, push_duration=backend.push_duration)


def _unpushed_walk(backend, method: str, snapshot):
    """(walked, fall time or None, largest landing error or None, landings) of the walk
    without a push: on the LIPM a zero-impulse trial branched from ``snapshot`` (the walk up to
    the push start is the snapshot's), on the whole body the walk from the standing start, for
    its landings."""
    from sweeps.backends import LipmBackend

    if isinstance(backend, LipmBackend):
        if snapshot.fell_before_push:
            return False, snapshot.push_start, None, 0
        trial = backend.run_trial_from(snapshot, 0.0, 0.0)
        fall = trial.summary.get("fall_time", math.nan)
        return trial.survived, None if trial.survived else float(fall), None, 0
    from diagrams.methods import apply_method
    from diagrams.walking import build_walking_simulation, simulate_walking
    from diagrams.walking_report import summarise

    scenario = apply_method(backend.scenario, method)
    scenario.pushes = []
    outcome, log, _ = simulate_walking(build_walking_simulation(scenario=scenario))
    summary = summarise(log)
    error = summary["max_landing_error"]
    return (
        outcome.survived,
        None if outcome.survived else float(outcome.end_time),
        float(error) if math.isfinite(error) else math.inf,
        len(summary["landings"]),
    )


def push_outcomes_of_sweep(outcome, method: str, criterion: WalkCriterion) -> dict:
    """direction -> survived of the criterion's pushes, read from a disturbance-polygon sweep
    (``sweeps.runner.run_sweep``, finished or not) of ``method`` at :data:`PUSH_CASE` whose
    bisections all start at ``criterion.push_impulse`` (``impulse_low``, no neighbour
    brackets): the first trial of each search is the criterion's push. ValueError if the
    sweep has not run one of them."""
    spec = outcome.spec
    if spec.neighbour_brackets or spec.impulse_low != criterion.push_impulse:
        raise ValueError(
            "sweep: its bisections must start at the criterion's push (impulse_low = "
            f"{criterion.push_impulse:g} N s, neighbour_brackets = False)"
        )
    out = {}
    for d in criterion.directions_deg:
        search = outcome.searches.get((method, PUSH_CASE, float(d)))
        if search is None or not search.history:
            raise ValueError(f"sweep: no trial of {method} at {d:g} deg, {PUSH_CASE.name}")
        impulse, survived = search.history[0]
        assert impulse == criterion.push_impulse, (impulse, criterion.push_impulse)
        out[float(d)] = survived
    return out


def check_walk(
    backend, method: str, criterion: WalkCriterion | None = None, *, push_outcomes=None
) -> WalkCheck:
    """The walk criterion for ``method`` on ``backend`` (its scenario, with
    ``criterion.n_steps`` SSPs); every part is run, also after one has failed.
    ``push_outcomes`` (direction -> survived, from :func:`push_outcomes_of_sweep`) gives the
    pushes' outcomes where a sweep has already run them; None: they are run here."""
    criterion = copy.deepcopy(criterion) if criterion is not None else WalkCriterion()
    criterion.validate()
    backend = _with_steps(backend, criterion.n_steps)
    backend.check_method(method)
    early_stop = backend.early_stop_params(criterion.early_stop)
    from sweeps.backends import LipmBackend

    needs_snapshot = isinstance(backend, LipmBackend) or (
        push_outcomes is None and len(criterion.directions_deg)
    )
    snapshot = backend.prepare_case(method, PUSH_CASE) if needs_snapshot else None
    walked, fall_time, error, count = _unpushed_walk(backend, method, snapshot)
    if push_outcomes is not None:
        pushes = {float(d): bool(push_outcomes[float(d)]) for d in criterion.directions_deg}
    else:
        pushes = {
            float(d): backend.run_trial_from(
                snapshot, d, criterion.push_impulse, early_stop=early_stop
            ).survived
            for d in criterion.directions_deg
        }
    return WalkCheck(
        method=method,
        backend=backend.name,
        walked=walked,
        fall_time=fall_time,
        max_landing_error=error,
        landings=count,
        pushes=pushes,
        criterion=criterion,
    )
