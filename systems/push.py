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
"""

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import Value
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


def total_force(pushes: Sequence[Push], t: float) -> np.ndarray:
    """Sum of the world forces (3) [N] of ``pushes`` at time t [s]."""
    f = np.zeros(3)
    for push in pushes:
        f += push.force(t)
    return f


class PushForce(LeafSystem):
    """Output ``force`` (3, world N): the sum of the given (resolved) pushes at time t."""

    def __init__(self, *, pushes: Sequence[Push]):
        super().__init__()
        self._pushes = _checked_pushes(pushes)
        self.DeclareVectorOutputPort("force", 3, self._calc_force)

    @property
    def pushes(self) -> list[Push]:
        return list(self._pushes)

    def _calc_force(self, context, output):
        output.SetFromVector(total_force(self._pushes, context.get_time()))


class PelvisPush(LeafSystem):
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
        super().__init__()
        self._pushes = _checked_pushes(pushes)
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

    @property
    def pushes(self) -> list[Push]:
        return list(self._pushes)

    def _calc_force(self, context, output):
        output.SetFromVector(total_force(self._pushes, context.get_time()))

    def _calc_spatial_force(self, context, output):
        applied = ExternallyAppliedSpatialForce()
        applied.body_index = self._body_index
        applied.p_BoBq_B = self._p_BoBq_B
        applied.F_Bq_W = SpatialForce(
            tau=np.zeros(3), f=total_force(self._pushes, context.get_time())
        )
        output.set_value([applied])
