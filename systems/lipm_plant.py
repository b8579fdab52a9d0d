"""Linear inverted pendulum plant (the paper's eq. (1)) with ZMP input and an external force.

Point mass m at constant height c_z above the ground: c_ddot = w^2 (c - p) + f_ext / m, with
w = sqrt(g / c_z) and p the realised ZMP = the commanded ZMP clipped to the support polygon of
the moment (a box [x_min, x_max] x [y_min, y_max]). The capture point xi = c + c_dot / w then
obeys eq. (2), xi_dot = w (xi - p) + f_ext / (m w).
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from systems.validation import require_finite, require_length, require_positive


@dataclass
class LipmParams:
    """Parameters of the LIPM plant."""

    mass: float = 95.6  # kg, total mass (TOCABI)
    com_height: float = 0.90  # m, constant CoM height c_z above the ground (walking-ready pose)
    gravity: float = 9.81  # m/s^2

    def validate(self, prefix: str = "lipm") -> None:
        """Raise ValueError naming the field and its allowed range on a bad value."""
        require_positive(f"{prefix}.mass", self.mass, unit="kg")
        require_positive(f"{prefix}.com_height", self.com_height, unit="m")
        require_positive(f"{prefix}.gravity", self.gravity, unit="m/s^2")

    @property
    def omega(self) -> float:
        """Natural frequency w = sqrt(g / c_z) [1/s]."""
        return math.sqrt(self.gravity / self.com_height)


def clip_to_polygon(zmp, support_polygon) -> np.ndarray:
    """The commanded ZMP clipped to the box support polygon [x_min, x_max, y_min, y_max]."""
    poly = np.asarray(support_polygon, float)
    require_length("LipmPlant.support_polygon", poly, 4)
    require_finite("LipmPlant.support_polygon", poly)
    if poly[0] > poly[1] or poly[2] > poly[3]:
        raise ValueError(
            f"LipmPlant.support_polygon = {poly}: needs x_min <= x_max and y_min <= y_max"
        )
    p = np.asarray(zmp, float)
    require_finite("LipmPlant.zmp_command", p)
    return np.array([min(max(p[0], poly[0]), poly[1]), min(max(p[1], poly[2]), poly[3])])


def lipm_closed_form(*, com0, com_velocity0, zmp, omega, time):
    """LIPM solution for a constant ZMP p: c(t) = p + (c0 - p) cosh(wt) + cdot0 / w sinh(wt)."""
    c0, v0, p = (np.asarray(v, float) for v in (com0, com_velocity0, zmp))
    ch, sh = math.cosh(omega * time), math.sinh(omega * time)
    com = p + (c0 - p) * ch + v0 / omega * sh
    vel = (c0 - p) * omega * sh + v0 * ch
    return com, vel


class LipmPlant(LeafSystem):
    """LIPM LeafSystem. Continuous state [c_x, c_y, cdot_x, cdot_y].

    Inputs: ``zmp_command`` (2, m), ``external_force`` (3, N, world; z ignored),
    ``support_polygon`` (4: x_min, x_max, y_min, y_max). Outputs: ``com`` (2), ``com_velocity``
    (2), ``capture_point`` (2: c + cdot / w), ``zmp`` (2: realised, clipped to the polygon).
    """

    def __init__(self, *, params: LipmParams):
        super().__init__()
        params.validate()
        self.params = params
        self.omega = params.omega
        self._state = self.DeclareContinuousState(2, 2, 0)
        self._zmp_in = self.DeclareVectorInputPort("zmp_command", 2).get_index()
        self._force_in = self.DeclareVectorInputPort("external_force", 3).get_index()
        self._poly_in = self.DeclareVectorInputPort("support_polygon", 4).get_index()
        state = {self.all_state_ticket()}
        self.DeclareVectorOutputPort("com", 2, self._calc_com, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort(
            "com_velocity", 2, self._calc_com_velocity, prerequisites_of_calc=state
        )
        self.DeclareVectorOutputPort(
            "capture_point", 2, self._calc_capture_point, prerequisites_of_calc=state
        )
        inputs = {
            self.input_port_ticket(self.get_input_port(i).get_index())
            for i in (self._zmp_in, self._poly_in)
        }
        self.DeclareVectorOutputPort("zmp", 2, self._calc_zmp, prerequisites_of_calc=inputs)

    def set_initial_state(self, context, *, com, com_velocity=(0.0, 0.0)) -> None:
        """Set [c, cdot] in this system's context."""
        x = np.concatenate([np.asarray(com, float), np.asarray(com_velocity, float)])
        require_finite("LipmPlant initial state", x)
        context.get_mutable_continuous_state_vector().SetFromVector(x)

    def _x(self, context) -> np.ndarray:
        return context.get_continuous_state_vector().CopyToVector()

    def _realised_zmp(self, context) -> np.ndarray:
        return clip_to_polygon(
            self.get_input_port(self._zmp_in).Eval(context),
            self.get_input_port(self._poly_in).Eval(context),
        )

    def DoCalcTimeDerivatives(self, context, derivatives):
        x = self._x(context)
        force = np.asarray(self.get_input_port(self._force_in).Eval(context), float)
        require_finite("LipmPlant.external_force", force)
        acc = self.omega**2 * (x[:2] - self._realised_zmp(context)) + force[:2] / self.params.mass
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([x[2:], acc]))

    def _calc_com(self, context, output: BasicVector):
        output.SetFromVector(self._x(context)[:2])

    def _calc_com_velocity(self, context, output: BasicVector):
        output.SetFromVector(self._x(context)[2:])

    def _calc_capture_point(self, context, output: BasicVector):
        x = self._x(context)
        output.SetFromVector(x[:2] + x[2:] / self.omega)

    def _calc_zmp(self, context, output: BasicVector):
        output.SetFromVector(self._realised_zmp(context))
