"""Whole-body backend of the disturbance-polygon sweep (interface: sweeps.runner).

Branching as in :class:`sweeps.backends.LipmBackend`, on the closed loop of
``diagrams.walking``: ``prepare_case`` builds the walking diagram with a zero placeholder
push (it keeps the pelvis-push port connected), starts it standing (as ``simulate_walking``
does) and simulates to the push start with the fall detector watching; the root context is
cloned there. ``run_trial_from`` REUSES that diagram and simulator (a second diagram cannot
take the snapshot: the plant's sampled contact results carry GeometryIds of its own
SceneGraph): it clones the snapshot, sets the trial's push in the clone (the station's
``pelvis_push`` Context parameter, ``PelvisPush.set_pushes``), hands the clone to the
simulator, marks every cache entry out of date, suppresses the initialization events (they
already ran) and simulates to ``scenario.end_time()`` (end of the walk +
``stand_after_walk``) with ``simulate_until_fall``. Survived = the fall detector (pelvis
height, tilt, non-finite state, solver error) never fired and the CP ends within
``final_cp_tolerance`` of the support region (``diagrams.walking.final_cp_check``, as
``simulate_walking``). The signal logs live in the Context outside its state, so each trial
clears them in its clone: its summary is of its own samples only.

The whole-body IK keeps its Newton warm start and its velocity history in its discrete
state, so restoring the snapshot restores them too and each trial continues as the first one
after ``prepare_case`` does; test_sweep_runner checks that repeated trials agree exactly.

Methods map to the same switches as on the LIPM (``apply_method``): the WalkingScenario has
the same ``mpc``, ``stepping``, ``dsp_scaler`` and ``gait`` sub-configs.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from diagrams.methods import apply_method
from sweeps.backends import ScenarioBackend, apply_case
from sweeps.disturbance_polygon import SweepCase
from sweeps.early_stop import WHOLEBODY_EARLY_STOP, EarlyStopParams, RecoveryWatch
from sweeps.runner import TrialResult


@dataclass
class WholeBodySnapshot:
    """The whole-body walk of one (method, case) at the push start, in this process."""

    scenario: object  # WalkingScenario with method, case and a zero placeholder push
    case: SweepCase
    push_start: float  # [s]
    context: object  # Drake root context (clone) at push_start, or None if fallen before
    fell_before_push: bool
    sim: object = None  # WalkingSimulation the trials reuse (each on its own context clone)
    simulator: object = None  # Simulator of ``sim``


class WholeBodyBackend(ScenarioBackend):
    """Trials on the whole-body walking diagram (diagrams.walking)."""

    name = "wholebody"
    summary_fields = (
        "push_start",
        "fall_time",
        "fall_reason",
        "max_cp_error",
        "min_dsp_time",
        "early_stop_time",
    )
    early_stop_criterion = WHOLEBODY_EARLY_STOP
    early_stop_validated = True  # 200 near-limit trials, no flip: docs/decisions.md, "Early stop"

    def __init__(self, *, scenario=None, scenario_path: str | None = None, push_duration=0.2):
        super().__init__()
        from diagrams.walking_scenario import WalkingScenario, load_walking_scenario

        self._init_scenario(
            scenario,
            scenario_path,
            loader=load_walking_scenario,
            default=WalkingScenario,
            push_duration=push_duration,
        )
        self.scenario.recording.enabled = False  # no Meshcat in sweep workers
        self.scenario.simulator_config.target_realtime_rate = 0.0

    def check_method(self, method: str) -> None:
        apply_method(self.scenario, method)

    def _scenario_for(self, method: str, case: SweepCase):
        return apply_case(apply_method(self.scenario, method), case)

    @staticmethod
    def _build(scenario):
        from pydrake.systems.analysis import Simulator

        from diagrams.walking import build_walking_simulation

        sim = build_walking_simulation(scenario=scenario)
        return sim, Simulator(sim.diagram)

    @staticmethod
    def _start_standing(sim, simulator) -> None:
        plant = sim.station.plant
        plant_ctx = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        plant.SetPositions(plant_ctx, sim.initial_positions)
        plant.SetVelocities(plant_ctx, np.zeros(plant.num_velocities()))
        simulator.Initialize()

    def prepare_case(self, method: str, case: SweepCase) -> WholeBodySnapshot:
        from systems.fall_detector import simulate_until_fall

        scenario = self._scenario_for(method, case)
        # A zero push keeps the pelvis-push port connected (the station leaves it
        # unconnected without pushes); each trial sets its own push in its context.
        scenario.pushes = [self._push(case, 0.0, 0.0)]
        t_push = scenario.resolved_pushes()[0].start_time
        sim, simulator = self._build(scenario)
        self._start_standing(sim, simulator)
        outcome = simulate_until_fall(
            simulator, fall_detector=sim.station.fall_detector, duration=t_push
        )
        return WholeBodySnapshot(
            scenario=scenario,
            case=case,
            push_start=float(t_push),
            context=None if outcome.fell else simulator.get_context().Clone(),
            fell_before_push=outcome.fell,
            sim=sim,
            simulator=simulator,
        )

    def _result(self, sim, root, outcome, t_push, watch=None) -> TrialResult:
        from diagrams.walking import final_cp_check

        log = sim.log(root)
        stopped = watch is not None and watch.stop and watch.recovered and not outcome.fell
        if not stopped:  # an early-stopped run is decided survived: no end-of-walk check
            outcome = final_cp_check(sim.scenario, outcome, log)
        summary = {
            "push_start": t_push,
            "fall_time": outcome.end_time if outcome.fell else math.nan,
            "fall_reason": "recovered (early stop)" if stopped else outcome.reason,
            "max_cp_error": math.nan,
            "min_dsp_time": math.nan,
            "early_stop_time": math.nan,
        }
        if watch is not None:
            summary.update(watch.summary())
            if not watch.stop:  # observe mode: the run went on to its end
                summary["early_stop_survived"] = outcome.survived or watch.recovered
                summary["end_time"] = outcome.end_time
        after = log["time"] >= t_push - 1e-9
        if np.any(after):
            err = log["capture_point"][after] - log["cp_reference"][after]
            summary["max_cp_error"] = float(np.max(np.hypot(err[:, 0], err[:, 1])))
            summary["min_dsp_time"] = float(np.min(log["dsp_time"][after]))
        return TrialResult(survived=not outcome.fell, summary=summary)

    def run_trial_from(
        self,
        snapshot: WholeBodySnapshot,
        direction_deg,
        impulse,
        *,
        early_stop: EarlyStopParams | None = None,
        observe: bool = False,
    ) -> TrialResult:
        """One trial branched from ``snapshot``; ``early_stop`` and ``observe`` as in
        :meth:`sweeps.backends.LipmBackend.run_trial_from`."""
        from pydrake.systems.analysis import InitializeParams

        from systems.fall_detector import simulate_until_fall

        if snapshot.fell_before_push:
            summary = dict.fromkeys(self.summary_fields, math.nan)
            summary.update(push_start=snapshot.push_start, fall_time=snapshot.push_start)
            summary["fall_reason"] = "fell before the push"
            return TrialResult(survived=False, summary=summary)
        scenario = copy.deepcopy(snapshot.scenario)
        scenario.pushes = [self._push(snapshot.case, direction_deg, impulse)]
        sim, simulator = snapshot.sim, snapshot.simulator
        root = snapshot.context.Clone()  # the branch: the snapshot with this trial's push
        pelvis_push = sim.station.diagram.GetSubsystemByName("pelvis_push")
        pelvis_push.set_pushes(
            pelvis_push.GetMyMutableContextFromRoot(root), scenario.resolved_pushes()
        )
        simulator.reset_context(root)
        root.SetAllCacheEntriesOutOfDate()  # recompute every cache from the cloned state
        sim.clear_logs(root)  # the clone holds the samples up to the push
        simulator.Initialize(InitializeParams(suppress_initialization_events=True))
        watch = RecoveryWatch.for_trial(early_stop, scenario, observe=observe)
        if watch is not None:
            simulator = _WatchedSimulator(simulator, sim, watch)
        outcome = simulate_until_fall(
            simulator, fall_detector=sim.station.fall_detector, duration=scenario.end_time()
        )
        return self._result(sim, root, outcome, snapshot.push_start, watch)

    def run_full_trial(self, method: str, case: SweepCase, direction_deg, impulse) -> TrialResult:
        """The same trial from the standing start with the push in the diagram."""
        from systems.fall_detector import simulate_until_fall

        scenario = self._scenario_for(method, case)
        scenario.pushes = [self._push(case, direction_deg, impulse)]
        t_push = scenario.resolved_pushes()[0].start_time
        sim, simulator = self._build(scenario)
        self._start_standing(sim, simulator)
        outcome = simulate_until_fall(
            simulator, fall_detector=sim.station.fall_detector, duration=scenario.end_time()
        )
        return self._result(sim, simulator.get_context(), outcome, t_push)


class _WatchedSimulator:
    """A Simulator whose monitor also feeds a :class:`~sweeps.early_stop.RecoveryWatch`:
    ``simulate_until_fall`` installs its fall monitor through ``set_monitor``; this wraps it
    so that, after the fall check, every ``check_period`` the recovery signals are read from
    the context (output ports of the walking diagram's blocks, which read their state) and,
    if the watch stops, the run ends as a non-fall termination. Everything else is the
    Simulator's."""

    def __init__(self, simulator, sim, watch: RecoveryWatch):
        from systems.gait_phase import GaitPhase

        self._simulator = simulator
        self._watch = watch
        self._from_vector = GaitPhase.from_vector
        d = sim.diagram
        self._ports = {
            "cp": d.GetSubsystemByName("state_estimator").GetOutputPort("capture_point"),
            "cp_ref": d.GetSubsystemByName("pattern_generator").GetOutputPort("cp_reference"),
            "phase": d.GetSubsystemByName("pattern_generator").GetOutputPort("gait_phase"),
            "step": d.GetSubsystemByName("stepping").GetOutputPort("step_update"),
            "dsp": d.GetSubsystemByName("dsp_scaler").GetOutputPort("dsp_time"),
            "tilt": d.GetSubsystemByName("station").GetOutputPort("tilt"),
        }
        self._systems = {k: p.get_system() for k, p in self._ports.items()}

    def __getattr__(self, name):
        return getattr(self._simulator, name)

    def _read(self, root, key):
        port = self._ports[key]
        return port.Eval(self._systems[key].GetMyContextFromRoot(root))

    def set_monitor(self, fall_monitor) -> None:
        from pydrake.systems.framework import EventStatus

        watch = self._watch
        diagram = self._simulator.get_system()

        def monitor(root):
            status = fall_monitor(root)
            if status.severity() != EventStatus.Severity.kDidNothing and (
                status.severity() != EventStatus.Severity.kSucceeded
            ):
                return status
            t = root.get_time()
            if not watch.due(t):
                return status
            phase = self._from_vector(self._read(root, "phase"))
            err = (
                np.asarray(self._read(root, "cp"))[:2] - np.asarray(self._read(root, "cp_ref"))[:2]
            )
            step = self._read(root, "step")
            shift = math.hypot(*(np.asarray(step)[:2] - phase.reference_landing))
            good = watch.good(
                cp_error=float(np.hypot(*err)),
                step_shift=shift if phase.is_ssp else 0.0,
                is_ssp=phase.is_ssp,
                ssp_time=phase.ssp_time,
                dsp_time=float(self._read(root, "dsp")[0]),
                tilt=float(self._read(root, "tilt")[0]),
            )
            if watch.update(t, good) and watch.stop:
                return EventStatus.ReachedTermination(diagram, "recovered (early stop)")
            return status

        self._simulator.set_monitor(monitor)
