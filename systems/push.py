"""External pushes on the pelvis, in the paper's convention.

The paper (Sec. V, Fig. 3(b)) gives a push by its magnitude F [N] and direction theta [deg]
measured so that "force in 90 deg indicates the push from back to front (+x axis)"; with the
force vector pointing from the robot outward this is

    F_x = F sin(theta),   F_y = -F cos(theta),   F_z = 0.

So theta = 270 deg pushes in -x (from the front, the Fig. 3(a) case) and theta = 0 deg pushes
in -y (from the left side).

A push starts either at an absolute ``start_time`` or, for walking, when a fraction
``fraction_left`` = p of the NOMINAL duration of SSP k = ``ssp_index`` is left:
t = t_start(k) + (1 - p) T_ssp_nominal. The second form is resolved to the first by
:meth:`Push.resolved`, given the nominal schedule: that is the seam the walking issue uses.

Blocks:
- :class:`Push`: plain dataclass (YAML-loadable) with ``force(t)`` and ``impulse()``.
- :class:`PushForce`: LeafSystem, output ``force`` (3, world N), the sum of several pushes.
- :class:`PelvisPush`: LeafSystem, output ``spatial_force`` (abstract
  list[ExternallyAppliedSpatialForce], for the plant's ``applied_spatial_force`` input) and
  ``force`` (3, world N) for plots and markers. The force acts at the pelvis body origin
  (the pelvis frame, where the IMU sits and where the paper's tool pushes), so it also
  applies a moment about the CoM; ``point_in_body`` moves the point of application.

Both keep their pushes in the Context: an abstract parameter holding the list of resolved
``Push`` (any number of pushes, each with its own timing; a cloned Context deep-copies it, so
a branch owns its pushes). The constructor's pushes are the default value;
``set_pushes(context, pushes)`` validates and replaces them in one Context, e.g. in a clone
of a snapshot to branch a trial with another push.
"""

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from systems.validation import (
    require_finite,
    require_in_range,
    require_nonnegative,
    require_positive,
)

# Not imported from models so that push.py has no dependency on the model package.
DEFAULT_PELVIS_BODY = "Pelvis_Link"


@dataclass
class Push:
    """One push: magnitude, direction (paper convention), duration and start.

    Exactly one timing form is set: ``start_time``, or ``ssp_index`` with ``fraction_left``.
    """

    magnitude: float = 0.0  # F [N], >= 0
    direction_deg: float = 270.0  # theta [deg], paper convention: Fx = F sin, Fy = -F cos
    duration: float = 0.2  # [s], > 0; force acts on [start, start + duration)
    start_time: float | None = None  # [s] absolute start time (form 1)
    ssp_index: int | None = None  # k, SSP numbered from 1 (form 2, with fraction_left)
    fraction_left: float | None = None  # p in [0, 1]: fraction of nominal T_ssp left (form 2)

    def validate(self, prefix: str = "push") -> None:
        """Raise ValueError naming the field if a value is out of range."""
        require_nonnegative(f"{prefix}.magnitude", self.magnitude, unit="N")
        require_finite(f"{prefix}.direction_deg", self.direction_deg)
        require_positive(f"{prefix}.duration", self.duration, unit="s")
        absolute = self.start_time is not None
        relative = self.ssp_index is not None or self.fraction_left is not None
        if absolute == relative:
            raise ValueError(
                f"{prefix}: give exactly one timing form, either start_time or "
                f"ssp_index + fraction_left (got start_time={self.start_time}, "
                f"ssp_index={self.ssp_index}, fraction_left={self.fraction_left})"
            )
        if absolute:
            require_nonnegative(f"{prefix}.start_time", self.start_time, unit="s")
        else:
            if self.ssp_index is None or self.fraction_left is None:
                raise ValueError(
                    f"{prefix}: ssp_index and fraction_left must be given together "
                    f"(got ssp_index={self.ssp_index}, fraction_left={self.fraction_left})"
                )
            if isinstance(self.ssp_index, bool) or int(self.ssp_index) != self.ssp_index:
                raise ValueError(f"{prefix}.ssp_index = {self.ssp_index!r}: must be an integer")
            if self.ssp_index < 1:
                raise ValueError(f"{prefix}.ssp_index = {self.ssp_index}: must be >= 1")
            require_in_range(f"{prefix}.fraction_left", self.fraction_left, 0.0, 1.0)

    @property
    def is_resolved(self) -> bool:
        """True when the push has an absolute start time."""
        return self.start_time is not None

    def resolved(self, start_time_of_ssp: Callable[[int], float], t_ssp_nominal: float) -> "Push":
        """A copy with ``start_time`` filled in (and the SSP form cleared).

        ``start_time_of_ssp(k)`` is the nominal start time [s] of SSP k; ``t_ssp_nominal`` is
        the nominal SSP duration [s]. t = t_start(k) + (1 - p) T_ssp. An absolute push is
        returned unchanged (as a copy).
        """
        self.validate()
        if self.is_resolved:
            return dataclasses.replace(self)
        require_positive("t_ssp_nominal", t_ssp_nominal, unit="s")
        t0 = float(start_time_of_ssp(int(self.ssp_index)))
        require_finite("start_time_of_ssp(k)", t0)
        start = t0 + (1.0 - float(self.fraction_left)) * float(t_ssp_nominal)
        return dataclasses.replace(self, start_time=start, ssp_index=None, fraction_left=None)

    def direction(self) -> np.ndarray:
        """Unit world direction (3) of the force: [sin(theta), -cos(theta), 0]."""
        th = math.radians(self.direction_deg)
        return np.array([math.sin(th), -math.cos(th), 0.0])

    def is_active(self, t: float) -> bool:
        """True while the force acts: start <= t < start + duration."""
        if self.start_time is None:
            raise ValueError("push has no start_time: call resolved() first")
        return self.start_time <= t < self.start_time + self.duration

    def force(self, t: float) -> np.ndarray:
        """World force (3) [N] at time t [s]; zero outside [start, start + duration)."""
        if not self.is_active(t):
            return np.zeros(3)
        return self.magnitude * self.direction()

    def impulse(self) -> float:
        """Impulse magnitude F * duration [N s]."""
        return float(self.magnitude * self.duration)


def _checked_pushes(pushes: Sequence[Push]) -> list[Push]:
    out = []
    for i, push in enumerate(pushes):
        push.validate(prefix=f"pushes[{i}]")
        if not push.is_resolved:
            raise ValueError(
                f"pushes[{i}] is given by ssp_index/fraction_left: resolve it against the "
                "gait schedule (Push.resolved) before building the system"
            )
        out.append(dataclasses.replace(push))
    return out


def require_pushes_during_walk(pushes: Sequence[Push], schedule, t_ssp_nominal: float, *, prefix):
    """Raise ValueError naming the push field if a push names an SSP that the walk does not
    have or starts at or after the walk's end (``schedule.end_time()`` [s], the end of the
    final DSP): such a push would never act on the walk. ``schedule`` is the nominal
    ``GaitSchedule`` (``n_steps``, ``ssp_start_time(k)``, ``end_time()``); every push must
    have passed :meth:`Push.validate`."""
    walk_end = float(schedule.end_time())
    for i, push in enumerate(pushes):
        name = f"{prefix}[{i}]"
        if push.is_resolved:
            start = float(push.start_time)
            what = f"{name}.start_time = {start:g} s"
        else:
            if push.ssp_index > schedule.n_steps:
                raise ValueError(
                    f"{name}.ssp_index = {push.ssp_index}: the walk has SSPs 1 to "
                    f"{schedule.n_steps}"
                )
            start = push.resolved(schedule.ssp_start_time, t_ssp_nominal).start_time
            p_left = push.fraction_left
            what = f"{name} (SSP {push.ssp_index}, fraction_left {p_left:g}) at {start:g} s"
        if start >= walk_end:
            raise ValueError(f"{what}: must start before the walk ends at {walk_end:g} s")


def total_force(pushes: Sequence[Push], t: float) -> np.ndarray:
    """Sum of the world forces (3) [N] of ``pushes`` at time t [s]."""
    f = np.zeros(3)
    for push in pushes:
        f += push.force(t)
    return f


class _PushParameterSystem(LeafSystem):
    """Base of the push blocks: the list of resolved pushes as an abstract parameter."""

    def __init__(self, *, pushes: Sequence[Push]):
        super().__init__()
        self._default_pushes = _checked_pushes(pushes)
        self._pushes_index = self.DeclareAbstractParameter(
            AbstractValue.Make(list(self._default_pushes))
        )

    @property
    def pushes(self) -> list[Push]:
        """The default pushes (the constructor's), those of a new Context."""
        return list(self._default_pushes)

    def get_pushes(self, context) -> list[Push]:
        """Copies of the pushes in force in ``context`` (this system's context)."""
        return [dataclasses.replace(push) for push in self._pushes_of(context)]

    def set_pushes(self, context, pushes: Sequence[Push]) -> None:
        """Validate ``pushes`` (each resolved, i.e. with a start time) and make them the
        pushes of ``context`` (this system's context); the forces it caches go out of date."""
        checked = _checked_pushes(pushes)
        context.get_mutable_abstract_parameter(self._pushes_index).set_value(checked)

    def _pushes_of(self, context) -> list[Push]:
        return context.get_abstract_parameter(self._pushes_index).get_value()


class PushForce(_PushParameterSystem):
    """Output ``force`` (3, world N): the sum of the pushes (a Context parameter) at time t."""

    def __init__(self, *, pushes: Sequence[Push]):
        super().__init__(pushes=pushes)
        self.DeclareVectorOutputPort("force", 3, self._calc_force)

    def _calc_force(self, context, output):
        output.SetFromVector(total_force(self._pushes_of(context), context.get_time()))


class PelvisPush(_PushParameterSystem):
    """The pushes as an externally applied spatial force on the pelvis body.

    Outputs: ``spatial_force`` (abstract list[ExternallyAppliedSpatialForce], one entry, at
    ``point_in_body`` in the body frame, default the pelvis origin; connect to the plant's
    ``applied_spatial_force`` input) and ``force`` (3, world N).
    """

    def __init__(
        self,
        *,
        plant,
        pushes: Sequence[Push],
        body_name: str = DEFAULT_PELVIS_BODY,
        model_instance=None,
        point_in_body: Sequence[float] = (0.0, 0.0, 0.0),
    ):
        super().__init__(pushes=pushes)
        if model_instance is None:
            body = plant.GetBodyByName(body_name)
        else:
            body = plant.GetBodyByName(body_name, model_instance)
        self._body_index = body.index()
        require_finite("point_in_body", point_in_body)
        self._p_BoBq_B = np.asarray(point_in_body, dtype=float).reshape(3)
        self.DeclareAbstractOutputPort(
            "spatial_force",
            lambda: Value[list[ExternallyAppliedSpatialForce]]([]),
            self._calc_spatial_force,
        )
        self.DeclareVectorOutputPort("force", 3, self._calc_force)

    def _calc_force(self, context, output):
        output.SetFromVector(total_force(self._pushes_of(context), context.get_time()))

    def _calc_spatial_force(self, context, output):
        applied = ExternallyAppliedSpatialForce()
        applied.body_index = self._body_index
        applied.p_BoBq_B = self._p_BoBq_B
        applied.F_Bq_W = SpatialForce(
            tau=np.zeros(3), f=total_force(self._pushes_of(context), context.get_time())
        )
        output.set_value([applied])
