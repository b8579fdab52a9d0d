"""Fall detection: the simulation ends early with a "fell" result, never a crash or NaN.

A robot has fallen when its pelvis origin is below ``min_pelvis_height`` or the pelvis or the
upper body is tilted (angle between the body's z axis and the world's z axis) beyond
``max_tilt_deg``. A non-finite state also ends the run (reason "non-finite state").

- :class:`FallDetectorParams`: thresholds.
- :func:`fall_reason`: numpy core, from pelvis height and tilts.
- :class:`FallDetector`: LeafSystem with input ``state`` and on-demand outputs ``fallen``
  (1: 1.0 fell / 0.0 upright), ``com`` (3), ``com_velocity`` (3), ``pelvis_position`` (3),
  ``tilt`` (1, rad, the larger of pelvis and upper-body tilt): the whole-body quantities it
  watches, exported for plots and markers.
- :func:`simulate_until_fall`: advances a Simulator with a monitor that returns
  ``EventStatus.ReachedTermination`` on a fall, and returns a :class:`SimulationOutcome`.
"""

import logging
import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import EventStatus, LeafSystem

from systems.validation import require_in_range, require_positive

_log = logging.getLogger(__name__)


@dataclass
class FallDetectorParams:
    """Thresholds of the fall check."""

    min_pelvis_height: float = 0.55  # [m] pelvis origin above ground; walking-ready ~0.93
    max_tilt_deg: float = 40.0  # [deg] pelvis / upper-body z axis from vertical
    check_period: float = 0.005  # [s] how often the simulator monitor checks
    enabled: bool = True  # stop the simulation on a fall

    def validate(self, prefix: str = "fall_detection") -> None:
        require_positive(f"{prefix}.min_pelvis_height", self.min_pelvis_height, unit="m")
        require_in_range(
            f"{prefix}.max_tilt_deg", self.max_tilt_deg, 0.0, 180.0, unit="deg", low_open=True
        )
        require_positive(f"{prefix}.check_period", self.check_period, unit="s")


def tilt_angle(R_WB: np.ndarray) -> float:
    """Angle [rad] between body z axis and world z axis, from the rotation matrix R_WB."""
    return math.acos(min(max(float(R_WB[2, 2]), -1.0), 1.0))


def fall_reason(
    params: FallDetectorParams, *, pelvis_height: float, tilts: list[float]
) -> str | None:
    """None if upright, else a short reason ("pelvis height 0.41 m < 0.55 m", ...)."""
    if not (math.isfinite(pelvis_height) and all(math.isfinite(t) for t in tilts)):
        return "non-finite state"
    if pelvis_height < params.min_pelvis_height:
        return f"pelvis height {pelvis_height:.3f} m < {params.min_pelvis_height:g} m"
    worst = max(tilts)
    if math.degrees(worst) > params.max_tilt_deg:
        return f"tilt {math.degrees(worst):.1f} deg > {params.max_tilt_deg:g} deg"
    return None


class FallDetector(LeafSystem):
    """Whole-body monitor of the plant state (see module docstring for the ports)."""

    def __init__(
        self,
        *,
        plant,
        params: FallDetectorParams,
        pelvis_body_name: str = "Pelvis_Link",
        torso_body_name: str = "Upperbody_Link",
    ):
        super().__init__()
        params.validate()
        self.params = params
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._loaded = None  # the state last loaded into _context
        self._pelvis = plant.GetBodyByName(pelvis_body_name)
        self._torso = plant.GetBodyByName(torso_body_name)
        self._state = self.DeclareVectorInputPort("state", plant.num_multibody_states())
        self.DeclareVectorOutputPort("fallen", 1, self._calc_fallen)
        self.DeclareVectorOutputPort("com", 3, self._calc_com)
        self.DeclareVectorOutputPort("com_velocity", 3, self._calc_com_velocity)
        self.DeclareVectorOutputPort("pelvis_position", 3, self._calc_pelvis)
        self.DeclareVectorOutputPort("tilt", 1, self._calc_tilt)

    def _update(self, context) -> bool:
        """Load the input state into the internal plant context (unless it holds that state
        already: its kinematics stay cached for the next output); False if non-finite."""
        x = self._state.Eval(context)
        if not math.isfinite(sum(x.tolist())):
            return False
        if self._loaded is None or not np.array_equal(x, self._loaded):
            self._plant.SetPositionsAndVelocities(self._context, x)
            self._loaded = x.copy()
        return True

    def reason(self, context) -> str | None:
        """Why the robot counts as fallen (None if upright), from this system's context."""
        if not self._update(context):
            return "non-finite state"
        X_pelvis = self._plant.EvalBodyPoseInWorld(self._context, self._pelvis)
        X_torso = self._plant.EvalBodyPoseInWorld(self._context, self._torso)
        tilts = [tilt_angle(X.rotation().matrix()) for X in (X_pelvis, X_torso)]
        return fall_reason(self.params, pelvis_height=X_pelvis.translation()[2], tilts=tilts)

    def _calc_fallen(self, context, output):
        output.SetAtIndex(0, 0.0 if self.reason(context) is None else 1.0)

    def _calc_com(self, context, output):
        ok = self._update(context)
        output.SetFromVector(
            self._plant.CalcCenterOfMassPositionInWorld(self._context) if ok else np.zeros(3)
        )

    def _calc_com_velocity(self, context, output):
        ok = self._update(context)
        v = self._plant.CalcCenterOfMassTranslationalVelocityInWorld(self._context)
        output.SetFromVector(v if ok else np.zeros(3))

    def _calc_pelvis(self, context, output):
        ok = self._update(context)
        X = self._plant.EvalBodyPoseInWorld(self._context, self._pelvis)
        output.SetFromVector(X.translation() if ok else np.zeros(3))

    def _calc_tilt(self, context, output):
        if not self._update(context):
            output.SetAtIndex(0, 0.0)
            return
        tilts = [
            tilt_angle(self._plant.EvalBodyPoseInWorld(self._context, b).rotation().matrix())
            for b in (self._pelvis, self._torso)
        ]
        output.SetAtIndex(0, max(tilts))


@dataclass
class SimulationOutcome:
    """How a run ended."""

    fell: bool  # True if the robot fell (or the state became non-finite / the solver failed)
    reason: str  # "" when it survived
    end_time: float  # [s] simulated time reached

    @property
    def survived(self) -> bool:
        return not self.fell

    def __str__(self) -> str:
        if self.fell:
            return f"fell at t = {self.end_time:.3f} s ({self.reason})"
        return f"survived (t = {self.end_time:.3f} s)"


def simulate_until_fall(
    simulator, *, fall_detector: FallDetector, duration: float
) -> SimulationOutcome:
    """Advance ``simulator`` to ``duration`` [s], stopping early when ``fall_detector``
    reports a fall (a Simulator monitor checks every ``check_period`` seconds)."""
    require_positive("duration", duration, unit="s")
    root = simulator.get_context()
    diagram = simulator.get_system()
    fd_context = fall_detector.GetMyContextFromRoot(root)
    reasons: list[str] = []
    period = fall_detector.params.check_period

    def after(t: float) -> float:
        """The first check time after t: the checks sit on multiples of the period, so a run
        started from a snapshot checks at the same instants as the run from t = 0."""
        return (math.floor(t / period + 1e-6) + 1) * period - 1e-9

    t0 = root.get_time()
    k0 = math.ceil(t0 / period - 1e-6)
    next_check = [k0 * period - 1e-9]  # the first multiple of the period at or after t0

    def monitor(root_context):
        t = root_context.get_time()
        if t < next_check[0]:
            return EventStatus.Succeeded()
        next_check[0] = after(t)
        reason = fall_detector.reason(fd_context)
        if reason is not None and fall_detector.params.enabled:
            reasons.append(reason)
            return EventStatus.ReachedTermination(diagram, reason)
        if reason == "non-finite state":
            reasons.append(reason)
            return EventStatus.ReachedTermination(diagram, reason)
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    try:
        simulator.AdvanceTo(duration)
    except RuntimeError as err:  # e.g. a contact solver failure after a violent fall
        _log.warning("simulation stopped by an error at t = %g s: %s", root.get_time(), err)
        return SimulationOutcome(fell=True, reason=f"solver error: {err}", end_time=root.get_time())
    finally:
        simulator.clear_monitor()
    t = root.get_time()
    if reasons:
        return SimulationOutcome(fell=True, reason=reasons[0], end_time=t)
    return SimulationOutcome(fell=False, reason="", end_time=t)
