"""State estimator: CoM, measured CP, foot wrenches, CoPs, total ZMP and contact state.

What the robot's IMU/encoders and foot force/torque sensors give (paper Sec. VI-A: an FTS on
each foot), read from the simulated plant: the CoM c and its velocity c_dot from the plant state
(CalcCenterOfMassPositionInWorld / ...TranslationalVelocityInWorld), the measured capture point
xi = c_xy + c_dot_xy / omega with omega = sqrt(g / c_z) (eq. 1; c_z the fixed LIPM height, the
same one the pattern generator and the MPC use), and the sole contact forces from the plant's
`contact_results` output turned into each foot's wrench about its ankle point (the foot-link
origin) in world-aligned axes, [torque x, y, z, force x, y, z], like an ankle FTS rotated into
world. From the wrenches: each foot's centre of pressure (CoP) and the total ZMP, both on the
ground plane z = `ground_height`, and the contact flags (normal force > threshold).

Contact results: point pairs (SAP point contact of the sole spheres) and hydroelastic
surfaces are both read; a foot is identified by its body index (point pairs) or by its
collision geometry ids (hydroelastic). Deformable contacts are ignored.

The robot comes in as constructor arguments: the names of the two foot bodies (left, right;
their origins are the ankles) and `sole_point_depth`, the depth of the sole point below the
ankle along the foot's z axis (the robot's ankle height; the swing-foot and IK reference
point).
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from systems.capture_point import capture_point, natural_frequency
from systems.validation import require_finite, require_nonnegative, require_positive


@dataclass
class StateEstimatorParams:
    contact_force_threshold: float = 20.0  # a foot is in contact above this normal force [N]
    min_cop_normal_force: float = 1.0  # CoP/ZMP computed only above this normal force [N]
    ground_height: float = 0.0  # z of the plane the CoPs and the ZMP lie on [m]

    def validate(self, prefix: str = "state_estimator") -> None:
        require_nonnegative(
            f"{prefix}.contact_force_threshold", self.contact_force_threshold, unit="N"
        )
        require_positive(f"{prefix}.min_cop_normal_force", self.min_cop_normal_force, unit="N")
        require_finite(f"{prefix}.ground_height", self.ground_height)


# ---- numpy core ---------------------------------------------------------------------------
def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a x b for (3,) or (n, 3) arrays (np.cross costs ~15 us per call)."""
    if a.ndim == 1 and b.ndim == 1:
        (a0, a1, a2), (b0, b1, b2) = a.tolist(), b.tolist()
        return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def wrench_about_point(points, forces, point, torques=None) -> np.ndarray:
    """[sum (p_i - a) x f_i + tau_i ; sum f_i] (6) of forces f_i applied at points p_i about a."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    forces = np.atleast_2d(np.asarray(forces, dtype=float))
    if points.shape != forces.shape or points.shape[1] != 3:
        raise ValueError(f"points {points.shape} and forces {forces.shape} must both be (n, 3)")
    r = points - np.asarray(point, dtype=float)
    tau = _cross(r, forces).sum(axis=0)
    if torques is not None:
        tau = tau + np.atleast_2d(np.asarray(torques, dtype=float)).sum(axis=0)
    return np.concatenate([tau, forces.sum(axis=0)])


def shift_wrench(wrench, from_point, to_point) -> np.ndarray:
    """The same wrench taken about another point: tau_b = tau_a + (a - b) x f."""
    w = np.asarray(wrench, dtype=float)
    d = np.asarray(from_point, dtype=float) - np.asarray(to_point, dtype=float)
    return np.concatenate([w[:3] + _cross(d, w[3:]), w[3:]])


def cop_from_wrench(
    wrench, about_point, *, plane_height: float = 0.0, min_normal_force: float = 1e-6
):
    """Point of the plane z = plane_height where the wrench has no horizontal moment.

    With wrench (tau, f) about point a and d = a_z - plane_height:
    p_x = a_x - (tau_y + d f_x) / f_z,  p_y = a_y + (tau_x - d f_y) / f_z.
    Returns None when f_z <= min_normal_force (no CoP exists).
    """
    t0, t1, _, f0, f1, f2 = np.asarray(wrench, dtype=float).tolist()  # floats: every tick
    ax, ay, az = np.asarray(about_point, dtype=float).tolist()
    if not f2 > min_normal_force:
        return None
    d = az - plane_height
    return np.array([ax - (t1 + d * f0) / f2, ay + (t0 - d * f1) / f2])


def cop_from_point_forces(points, forces, *, plane_height: float = 0.0):
    """Centre of pressure (2) on z = plane_height of point forces (None if no normal force).

    For points on the plane it is the normal-force-weighted mean sum(f_z,i p_i) / sum(f_z,i).
    """
    origin = np.zeros(3)
    return cop_from_wrench(
        wrench_about_point(points, forces, origin), origin, plane_height=plane_height
    )


def total_zmp(
    left_wrench,
    left_point,
    right_wrench,
    right_point,
    *,
    plane_height: float = 0.0,
    min_normal_force: float = 1e-6,
):
    """ZMP (2) of both feet: both wrenches moved to o = (0, 0, plane_height)
    (tau_o = tau + (a - o) x f, as `shift_wrench`), summed, then their CoP (None below
    min_normal_force). On Python floats: it runs every tick."""
    tx, ty, fz = 0.0, 0.0, 0.0
    for wrench, point in ((left_wrench, left_point), (right_wrench, right_point)):
        t0, t1, _, f0, f1, f2 = np.asarray(wrench, dtype=float).tolist()
        ax, ay, az = np.asarray(point, dtype=float).tolist()
        d = az - plane_height
        tx += t0 + (ay * f2 - d * f1)
        ty += t1 + (d * f0 - ax * f2)
        fz += f2
    if not fz > min_normal_force:
        return None
    return np.array([-ty / fz, tx / fz])


# ---- reading the plant ----------------------------------------------------------------------
class StateEstimator:
    """Estimates from a plant state and its ContactResults (see module docstring).

    `plant` is the simulated MultibodyPlant (its body indices and geometry ids are what the
    contact results refer to); the estimator does kinematics on a private context of it.
    `foot_bodies`: names of the (left, right) foot bodies, whose origins are the ankles;
    `sole_point_depth`: the sole point below the ankle along the foot's z axis [m].
    `model_instance`: if given, the `state` vector is that instance's state and the CoM is that
    instance's; otherwise the whole plant's.
    """

    def __init__(
        self,
        *,
        plant,
        foot_bodies: tuple[str, str],
        sole_point_depth: float,
        com_height: float,
        params: StateEstimatorParams | None = None,
        model_instance=None,
    ):
        self.params = params or StateEstimatorParams()
        self.params.validate()
        require_positive("state estimator com_height", com_height, unit="m")
        self.com_height = float(com_height)  # LIPM c_z for omega = sqrt(g / c_z) [m]
        require_nonnegative("sole_point_depth", sole_point_depth, unit="m")
        if len(foot_bodies) != 2:
            raise ValueError(f"foot_bodies: must name (left, right), got {foot_bodies!r}")
        self.sole_point_depth = float(sole_point_depth)
        self.plant = plant
        self.omega = natural_frequency(self.com_height)
        self._ctx = plant.CreateDefaultContext()
        self._instance = model_instance
        self._instances = [model_instance] if model_instance is not None else None
        self._feet = [plant.GetBodyByName(n) for n in foot_bodies]
        self._foot_index = [int(b.index()) for b in self._feet]
        self._foot_of = {index: k for k, index in enumerate(self._foot_index)}
        self._foot_geoms = [set(plant.GetCollisionGeometriesForBody(b)) for b in self._feet]
        self.state_size = (
            plant.num_multibody_states(model_instance)
            if model_instance is not None
            else plant.num_multibody_states()
        )

    def set_state(self, x) -> None:
        if self._instance is None:
            self.plant.SetPositionsAndVelocities(self._ctx, x)
        else:
            self.plant.SetPositionsAndVelocities(self._ctx, self._instance, x)

    def com(self) -> tuple[np.ndarray, np.ndarray]:
        """(c, c_dot) at the state last given to `set_state`."""
        p, ctx = self.plant, self._ctx
        which = () if self._instances is None else (self._instances,)
        return (
            p.CalcCenterOfMassPositionInWorld(ctx, *which),
            p.CalcCenterOfMassTranslationalVelocityInWorld(ctx, *which),
        )

    def ankle_and_sole_points(self, *, with_yaw: bool = False):
        """World positions of the foot-link origins (the ankle points) and of the sole points
        (`sole_point_depth` below the ankle along the foot's z axis: the swing-foot and IK
        reference point), each left then right; one pose evaluation per foot. With
        ``with_yaw`` also each foot's yaw [rad] (of its x axis about world z)."""
        ankles, soles, yaws = [], [], []
        depth = self.sole_point_depth
        for b in self._feet:
            X = self.plant.EvalBodyPoseInWorld(self._ctx, b)
            R = X.rotation().matrix()
            ankles.append(X.translation())
            soles.append(X.translation() - depth * R[:, 2])
            yaws.append(math.atan2(R[1, 0], R[0, 0]))
        return (ankles, soles, yaws) if with_yaw else (ankles, soles)

    def foot_wrenches(self, contact_results, ankle_points) -> list[np.ndarray]:
        """Each foot's contact wrench (6: torque, force; world axes) about its ankle point.

        The point-contact sums run on Python floats (a numpy call per contact costs more than
        the arithmetic); the order of the sums is the contacts' order."""
        foot_of = self._foot_of  # body index -> 0 (left) / 1 (right)
        sums = [[0.0] * 6, [0.0] * 6]  # per foot: torque about the ankle, force ON the foot
        anchors = [a.tolist() for a in ankle_points]
        pair = contact_results.point_pair_contact_info
        for i in range(contact_results.num_point_pair_contacts()):
            info = pair(i)
            k = foot_of.get(int(info.bodyB_index()))
            if k is not None:  # contact_force() is on body B at the point, world
                fx, fy, fz = info.contact_force().tolist()
            else:
                k = foot_of.get(int(info.bodyA_index()))
                if k is None:
                    continue
                fx, fy, fz = info.contact_force().tolist()
                fx, fy, fz = -fx, -fy, -fz
            px, py, pz = info.contact_point().tolist()
            ax, ay, az = anchors[k]
            rx, ry, rz = px - ax, py - ay, pz - az
            w = sums[k]
            w[0] += ry * fz - rz * fy
            w[1] += rz * fx - rx * fz
            w[2] += rx * fy - ry * fx
            w[3] += fx
            w[4] += fy
            w[5] += fz
        wrenches = [np.array(w) for w in sums]
        for i in range(contact_results.num_hydroelastic_contacts()):
            info = contact_results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            F = info.F_Ac_W()  # on the body of geometry M, at the surface centroid, world
            m, f = F.rotational(), F.translational()
            for k in range(2):
                geoms = self._foot_geoms[k]
                sign = 1.0 if surface.id_M() in geoms else -1.0 if surface.id_N() in geoms else 0.0
                if sign != 0.0:
                    r = surface.centroid() - ankle_points[k]
                    wrenches[k][:3] += sign * (m + _cross(r, f))
                    wrenches[k][3:] += sign * f
        return wrenches

    def estimate(self, x, contact_results) -> dict[str, np.ndarray]:
        """All outputs (keys = the LeafSystem's output port names) for state x."""
        p = self.params
        self.set_state(x)
        c, cdot = self.com()
        ankles, soles, yaws = self.ankle_and_sole_points(with_yaw=True)
        wrenches = self.foot_wrenches(contact_results, ankles)
        h, f_min = p.ground_height, p.min_cop_normal_force
        cops = []
        for k in range(2):
            cop = cop_from_wrench(wrenches[k], ankles[k], plane_height=h, min_normal_force=f_min)
            cops.append(ankles[k][:2].copy() if cop is None else cop)  # no load: under the ankle
        zmp = total_zmp(
            wrenches[0], ankles[0], wrenches[1], ankles[1], plane_height=h, min_normal_force=f_min
        )
        if zmp is None:  # airborne: the CoM ground projection
            zmp = c[:2].copy()
        return {
            "com": c,
            "com_velocity": cdot,
            "foot_positions": np.concatenate([soles[0][:2], soles[1][:2]]),
            "foot_yaws": np.array(yaws),
            "capture_point": capture_point(c[:2], cdot[:2], self.omega),
            "left_foot_wrench": wrenches[0],
            "right_foot_wrench": wrenches[1],
            "left_cop": cops[0],
            "right_cop": cops[1],
            "zmp": zmp,
            "contact": np.array([float(w[5] > p.contact_force_threshold) for w in wrenches]),
            "normal_forces": np.array([wrenches[0][5], wrenches[1][5]]),
        }


OUTPUT_SIZES = {
    "com": 3,
    "com_velocity": 3,
    "capture_point": 2,
    "left_foot_wrench": 6,
    "right_foot_wrench": 6,
    "left_cop": 2,
    "right_cop": 2,
    "zmp": 2,
    "contact": 2,
    "normal_forces": 2,
    "foot_positions": 4,
    "foot_yaws": 2,
}


class StateEstimatorSystem(LeafSystem):
    """LeafSystem adapter of `StateEstimator`: on-demand outputs, no state, no delay.

    Inputs: `state` (the plant state [q; v], whole plant or `model_instance`), `contact_results`
    (abstract ContactResults from the plant's `contact_results` output).
    Outputs (world frame, metres): `com` (3), `com_velocity` (3), `capture_point` (2),
    `left_foot_wrench`, `right_foot_wrench` (6 each: torque xyz [N m] then force xyz [N], about
    the ankle point, world axes), `left_cop`, `right_cop` (2 each, ground plane; a foot under
    `min_cop_normal_force` reports its ankle's ground projection), `zmp` (2; the CoM ground
    projection when airborne), `contact` (2: left, right, 1.0 if normal force > threshold),
    `normal_forces` (2: left, right contact normal force f_z [N]), `foot_positions` (4: left
    x, y, right x, y of the sole points, measured), `foot_yaws` (2: left, right foot yaw [rad]).
    All outputs come from one cache entry (computed once per state and contact results).
    Constructor arguments as `StateEstimator`'s.
    """

    def __init__(
        self,
        *,
        plant,
        foot_bodies: tuple[str, str],
        sole_point_depth: float,
        com_height: float,
        params: StateEstimatorParams | None = None,
        model_instance=None,
    ):
        LeafSystem.__init__(self)
        self.estimator = StateEstimator(
            plant=plant,
            foot_bodies=foot_bodies,
            sole_point_depth=sole_point_depth,
            com_height=com_height,
            params=params,
            model_instance=model_instance,
        )
        self._state_port = self.DeclareVectorInputPort("state", self.estimator.state_size)
        self._contact_port = self.DeclareAbstractInputPort(
            "contact_results", plant.get_contact_results_output_port().Allocate()
        )
        self._cache = self.DeclareCacheEntry(
            "state estimate",
            ValueProducer(allocate=lambda: AbstractValue.Make({}), calc=self._calc_estimate),
            {self._state_port.ticket(), self._contact_port.ticket()},
        )
        for name, size in OUTPUT_SIZES.items():
            self.DeclareVectorOutputPort(name, size, self._make_calc(name), {self._cache.ticket()})

    def _calc_estimate(self, context, value) -> None:
        x = self._state_port.Eval(context)
        value.set_value(self.estimator.estimate(x, self._contact_port.Eval(context)))

    def _make_calc(self, name):
        def calc(context, output):
            output.SetFromVector(self._cache.Eval(context)[name])

        return calc
