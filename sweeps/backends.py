"""Simulator backends of the disturbance-polygon sweep (interface: sweeps.runner).

- :class:`LipmBackend`: the LIPM walking diagram of ``diagrams.lipm_walking``. The walk of a
  (method, case) is built and simulated once up to the push start and the Drake context is
  cloned there (``Context.Clone``); each trial clones that snapshot again, sets its push in
  the clone (the ``push`` system's Context parameter, ``PushForce.set_pushes``) and simulates
  the same diagram from the push to the end of the walk (initialization events suppressed:
  they already ran).
- :class:`SyntheticBackend`: a closed-form survival threshold per direction, for tests and
  benchmarks of the runner (optionally slow, or raising after k trials to mimic a kill).

Methods: the names of ``diagrams.methods.METHODS``; ``apply_method`` gives the scenario of
a trial its method (the shared parameters are never changed per method).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import math
from dataclasses import dataclass

from diagrams.methods import METHODS as METHOD_CLASSES
from diagrams.methods import apply_method
from sweeps.disturbance_polygon import SweepCase
from sweeps.early_stop import LIPM_EARLY_STOP, EarlyStopParams, RecoveryWatch
from sweeps.runner import SimulatorBackend, TrialResult
from systems.gait_phase import GaitPhase
from systems.push import Push

METHODS = tuple(METHOD_CLASSES)


def apply_case(scenario, case: SweepCase):
    """``scenario`` (modified in place) with the case's nominal DSP time, if it sets one."""
    if case.t_dsp is not None:
        scenario.gait.t_dsp = float(case.t_dsp)
    return scenario


@dataclass
class LipmSnapshot:
    """State of the walk of one (method, case) at the push start."""

    scenario: object  # LipmScenario with method and case applied, no pushes
    case: SweepCase
    push_start: float  # [s]
    context: object  # Drake context (clone) at push_start, or None if fallen before
    fell_before_push: bool
    diagram: object = None  # the walking diagram of ``context``; every trial reuses it


class ScenarioBackend(SimulatorBackend):
    """A backend around one scenario dataclass tree: the scenario is given or loaded from a
    path, copied and stripped of its pushes (each trial adds its own); its hash names the CSV
    cache; ``_push`` makes a trial's push (impulse / push_duration, timed by the case)."""

    def _init_scenario(self, scenario, scenario_path, *, loader, default, push_duration):
        if scenario is not None and scenario_path is not None:
            raise ValueError(f"{type(self).__name__}: give scenario or scenario_path, not both")
        if scenario_path is not None:
            scenario = loader(str(scenario_path))
        self.scenario = copy.deepcopy(scenario) if scenario is not None else default()
        self.scenario.pushes = []
        if not push_duration > 0:
            raise ValueError(f"push_duration = {push_duration!r}: must be > 0 s")
        self.push_duration = float(push_duration)

    def cache_key(self) -> str:
        text = repr(dataclasses.asdict(self.scenario)) + repr(self.push_duration)
        return f"{self.name}:" + hashlib.sha1(text.encode()).hexdigest()

    def _push(self, case: SweepCase, direction_deg: float, impulse: float) -> Push:
        return Push(
            magnitude=float(impulse) / self.push_duration,
            direction_deg=float(direction_deg),
            duration=self.push_duration,
            ssp_index=int(case.ssp_index),
            fraction_left=float(case.fraction_left),
        )


class LipmBackend(ScenarioBackend):
    """Trials on the LIPM walking diagram (diagrams.lipm_walking).

    Survived: the LIPM fall criterion of ``simulate_lipm`` (CP never more than
    ``fall_cp_distance`` outside the support box, CP within ``final_cp_tolerance`` of the final
    box at the end) up to ``scenario.end_time()`` (end of the walk + 1 s). Summary (from the
    push on, every simulator step): ``push_start`` [s]; ``fall_time`` [s] (nan if survived);
    ``max_cp_error`` [m] max |xi - xi_ref|; ``min_dsp_time`` [s] min T_dsp^opt;
    ``max_dsp_scale`` [-] max s; ``max_step_shift`` [m] max |F_des - F_ref,1| during SSPs.
    """

    name = "lipm"
    summary_fields = (
        "push_start",
        "fall_time",
        "max_cp_error",
        "min_dsp_time",
        "max_dsp_scale",
        "max_step_shift",
        "early_stop_time",
    )
    early_stop_criterion = LIPM_EARLY_STOP
    # on by default: 200 near-limit trials without a flip (results/early_stop_lipm.csv,
    # docs/decisions.md, "Early stop"); --early-stop off runs every trial to the walk's end
    early_stop_validated = True

    def __init__(self, *, scenario=None, scenario_path: str | None = None, push_duration=0.2):
        super().__init__()
        from diagrams.lipm_walking import LipmScenario, load_lipm_scenario

        self._init_scenario(
            scenario,
            scenario_path,
            loader=load_lipm_scenario,
            default=LipmScenario,
            push_duration=push_duration,
        )
        self.scenario.validate()

    @staticmethod
    def _diagram(scenario):
        from diagrams.lipm_walking import make_lipm_walking_diagram

        return make_lipm_walking_diagram(scenario=scenario)

    def _simulator(self, diagram, scenario, summary: dict | None, context=None, watch=None):
        """(simulator, fell flag dict) of ``diagram`` (on ``context`` if given, else a new
        default context) with the LIPM fall monitor installed; with ``watch`` (a
        :class:`~sweeps.early_stop.RecoveryWatch`) the monitor also feeds it and, if it stops,
        ends the run when it decides the trial has recovered (flag ``recovered``)."""
        from pydrake.systems.analysis import Simulator
        from pydrake.systems.framework import EventStatus

        from systems.capture_point import cp_distance_outside

        sim = Simulator(diagram) if context is None else Simulator(diagram, context)
        gen = diagram.GetSubsystemByName("pattern_generator")
        lipm = diagram.GetSubsystemByName("lipm")
        dsp = diagram.GetSubsystemByName("dsp_scaler")
        step = diagram.GetSubsystemByName("stepping")
        fall = {"t": None, "recovered": False}

        def monitor(root):
            g = gen.GetMyContextFromRoot(root)
            cp = lipm.GetOutputPort("capture_point").Eval(lipm.GetMyContextFromRoot(root))
            poly = gen.GetOutputPort("support_polygon").Eval(g)
            t = root.get_time()
            watching = watch is not None and watch.due(t)
            if summary is not None or watching:
                err = cp - gen.GetOutputPort("cp_reference").Eval(g)
                d = dsp.GetMyContextFromRoot(root)
                phase = GaitPhase.from_vector(gen.GetOutputPort("gait_phase").Eval(g))
                upd = step.GetOutputPort("step_update").Eval(step.GetMyContextFromRoot(root))
                fref = phase.reference_landing
                shift = math.hypot(upd[0] - fref[0], upd[1] - fref[1]) if phase.is_ssp else 0
                t_dsp = float(dsp.GetOutputPort("dsp_time").Eval(d)[0])
                if summary is not None:
                    summary["max_cp_error"] = max(summary["max_cp_error"], math.hypot(*err))
                    summary["min_dsp_time"] = min(summary["min_dsp_time"], t_dsp)
                    s = float(dsp.GetOutputPort("dsp_scale").Eval(d)[0])
                    summary["max_dsp_scale"] = max(summary["max_dsp_scale"], s)
                    summary["max_step_shift"] = max(summary["max_step_shift"], shift)
            if cp_distance_outside(cp, poly) > scenario.fall_cp_distance:
                fall["t"] = t
                return EventStatus.ReachedTermination(diagram, "LIPM fell: CP outside reach")
            if watching:
                good = watch.good(
                    cp_error=math.hypot(*err),
                    step_shift=shift,
                    is_ssp=phase.is_ssp,
                    ssp_time=phase.ssp_time,
                    dsp_time=t_dsp,
                )
                if watch.update(t, good) and watch.stop:
                    fall["recovered"] = True
                    return EventStatus.ReachedTermination(diagram, "recovered (early stop)")
            return EventStatus.Succeeded()

        sim.set_monitor(monitor)
        return sim, fall

    @staticmethod
    def _set_initial_com(diagram, context) -> None:
        gen = diagram.GetSubsystemByName("pattern_generator")
        lipm = diagram.GetSubsystemByName("lipm")
        mid = 0.5 * (gen.core.nominal.initial_left + gen.core.nominal.initial_right)
        lipm.set_initial_state(lipm.GetMyMutableContextFromRoot(context), com=mid)

    def check_method(self, method: str) -> None:
        apply_method(self.scenario, method)

    def _scenario_for(self, method: str, case: SweepCase):
        return apply_case(apply_method(self.scenario, method), case)

    def prepare_case(self, method: str, case: SweepCase) -> LipmSnapshot:
        scenario = self._scenario_for(method, case)
        t_push = (
            self._push(case, 0.0, 1.0)
            .resolved(lambda k: _ssp_start(scenario, k), scenario.gait.t_ssp)
            .start_time
        )
        diagram = self._diagram(scenario)
        sim, fall = self._simulator(diagram, scenario, None)
        ctx = sim.get_mutable_context()
        self._set_initial_com(diagram, ctx)
        sim.Initialize()
        sim.AdvanceTo(t_push)
        fell = fall["t"] is not None
        return LipmSnapshot(
            scenario=scenario,
            case=case,
            push_start=float(t_push),
            context=None if fell else ctx.Clone(),
            fell_before_push=fell,
            diagram=diagram,
        )

    def _new_summary(self, t_push: float) -> dict:
        return {
            "push_start": t_push,
            "fall_time": math.nan,
            "max_cp_error": 0.0,
            "min_dsp_time": math.inf,
            "max_dsp_scale": 0.0,
            "max_step_shift": 0.0,
            "early_stop_time": math.nan,
        }

    def run_trial_from(
        self,
        snapshot: LipmSnapshot,
        direction_deg,
        impulse,
        *,
        early_stop: EarlyStopParams | None = None,
        observe: bool = False,
    ) -> TrialResult:
        """One trial branched from ``snapshot``. With ``early_stop`` the run ends (survived)
        when the robot has recovered (:mod:`sweeps.early_stop`); with ``observe`` as well, it
        goes on to the end and the summary says when it would have stopped
        (``early_stop_time``, ``early_stop_wall``, ``early_stop_survived``)."""
        from pydrake.systems.analysis import InitializeParams

        summary = self._new_summary(snapshot.push_start)
        if snapshot.fell_before_push:
            summary["fall_time"] = snapshot.push_start
            return TrialResult(survived=False, summary=summary)
        scenario = copy.deepcopy(snapshot.scenario)
        scenario.pushes = [self._push(snapshot.case, direction_deg, impulse)]
        diagram = snapshot.diagram
        ctx = snapshot.context.Clone()  # the branch: the snapshot with this trial's push
        push = diagram.GetSubsystemByName("push")
        push.set_pushes(push.GetMyMutableContextFromRoot(ctx), scenario.resolved_pushes())
        watch = RecoveryWatch.for_trial(early_stop, scenario, observe=observe)
        sim, fall = self._simulator(diagram, scenario, summary, context=ctx, watch=watch)
        sim.Initialize(InitializeParams(suppress_initialization_events=True))
        sim.AdvanceTo(scenario.end_time())
        return self._finish(scenario, diagram, ctx, fall, summary, watch)

    def _finish(self, scenario, diagram, ctx, fall, summary, watch=None) -> TrialResult:
        from diagrams.lipm_walking import ends_inside

        if fall["recovered"]:  # stopped early: decided survived
            summary.update(watch.summary())
            return TrialResult(survived=True, summary=summary)
        survived = fall["t"] is None and ends_inside(scenario, diagram, ctx)
        if fall["t"] is not None:
            summary["fall_time"] = fall["t"]
        if watch is not None:  # observe mode: the run went on to its end
            summary.update(watch.summary())
            summary["early_stop_survived"] = survived or watch.recovered
            summary["end_time"] = ctx.get_time()
        return TrialResult(survived=survived, summary=summary)

    def run_full_trial(self, method: str, case: SweepCase, direction_deg, impulse) -> TrialResult:
        """The same trial simulated from t = 0 with the push in the diagram (no branching);
        the summary covers the whole walk."""
        scenario = self._scenario_for(method, case)
        scenario.pushes = [self._push(case, direction_deg, impulse)]
        t_push = scenario.resolved_pushes()[0].start_time
        summary = self._new_summary(t_push)
        diagram = self._diagram(scenario)
        sim, fall = self._simulator(diagram, scenario, summary)
        ctx = sim.get_mutable_context()
        self._set_initial_com(diagram, ctx)
        sim.Initialize()
        sim.AdvanceTo(scenario.end_time())
        return self._finish(scenario, diagram, ctx, fall, summary)


def _ssp_start(scenario, k: int) -> float:
    from systems.footstep_planner import plan_footsteps

    return plan_footsteps(scenario.gait).ssp_start_time(k)


class SyntheticBackend(SimulatorBackend):
    """Survives iff impulse <= threshold(method, case, direction): a smooth closed form.

    threshold = base * scale[method] * (1 - 0.4 (1 - p)) * (1 + 0.3 cos(theta - 90 deg)),
    with p the case's fraction left. ``delay`` [s] sleeps per trial (benchmarks);
    ``fail_after`` raises RuntimeError at trial number fail_after + 1 in this process (a kill).
    """

    name = "synthetic"
    summary_fields = ("threshold",)

    def __init__(self, *, base=60.0, scales=None, delay=0.0, fail_after=None, push_duration=0.2):
        super().__init__()
        self.base = float(base)
        # default: one smooth threshold scale per method of the registry, in its order
        self.scales = dict(scales or {m: 1.0 - 0.08 * i for i, m in enumerate(METHODS)})
        self.delay = float(delay)
        self.fail_after = fail_after
        self.push_duration = float(push_duration)
        self.trials = 0
        self.prepared = 0

    def cache_key(self) -> str:
        return f"synthetic:{self.base}:{sorted(self.scales.items())}:{self.delay}:{self.fail_after}"

    def result_fingerprint(self) -> str:
        return f"synthetic:{self.base}:{sorted(self.scales.items())}"  # delay, kill: no effect

    def threshold(self, method: str, case: SweepCase, direction_deg: float) -> float:
        th = math.radians(direction_deg - 90.0)
        p = case.fraction_left
        return self.base * self.scales[method] * (1 - 0.4 * (1 - p)) * (1 + 0.3 * math.cos(th))

    def check_method(self, method: str) -> None:
        if method not in self.scales:
            raise NotImplementedError(f"method {method!r} not in the synthetic backend")

    def prepare_case(self, method: str, case: SweepCase):
        self.check_method(method)
        self.prepared += 1
        return (method, case)

    def run_trial_from(self, snapshot, direction_deg, impulse, *, early_stop=None) -> TrialResult:
        import time

        if self.fail_after is not None and self.trials >= self.fail_after:
            raise RuntimeError(f"synthetic backend killed after {self.trials} trials")
        self.trials += 1
        if self.delay > 0:
            time.sleep(self.delay)
        method, case = snapshot
        thr = self.threshold(method, case, direction_deg)
        return TrialResult(survived=impulse <= thr, summary={"threshold": thr})
