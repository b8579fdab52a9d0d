"""Whole-body inverse kinematics: c^des, e_L^des, e_R^des, pelvis orientation -> q^des (Fig. 1).

The paper's last block (Sec. III): "the desired joint angles q^des are obtained through the
inverse kinematics to realize the desired CoM position c^des and the desired position and
orientation of both feet e_{L,R}^des". We add the pelvis orientation (upright, given yaw) so the
problem is square: 18 task rows [CoM position (3), left foot (6), right foot (6), pelvis
orientation (3)] over 18 DOFs [floating base (6), 12 leg joints]. Waist, arms and head are held
at their posture; the floating-base pose is a by-product (it is what the feet imply).

Method: damped least squares (Levenberg-Marquardt flavoured Newton) on Drake Jacobians of a
PRIVATE MultibodyPlant (continuous, no SceneGraph; the robot added by the plant factory passed
in) and one reused context:
    dv = J^T (J J^T + lambda^2 I)^-1 e,    q <- q + N(q) dv,  quaternion renormalised,
with J built from the mass matrix (the CoM rows: J_com = M[base linear rows, :] / m, the
momentum of a floating base, at a third of CalcJacobianCenterOfMassTranslationalVelocity's
cost) and CalcJacobianSpatialVelocity (JacobianWrtVariable.kV; world frame; rows [angular;
translational]), N(q) from
MapVelocityToQDot, rows weighted (feet `foot_task_weight`), lambda^2 = damping + error_damping
|e|^2 (tiny near the solution: Newton's quadratic convergence; large when the targets are out of
reach: no wild steps). Leg joints are clipped to their limits and the knees to
`min_knee_angle`; a joint blocked on a limit is dropped from that step (active set), so with an
unreachable CoM the feet stay on target and the CoM falls short. Each call is warm-started from
the previous solution and runs at most `max_iterations_per_tick` steps (more, up to
`max_iterations_catch_up`, on the first call or while a large residual keeps shrinking).

Foot target convention (ports `left_foot_target` / `right_foot_target`, 6 each):
[x, y, z, roll, pitch, yaw] of the foot's SOLE POINT, the point `sole_point_depth` (the
robot's ankle height, e.g. TOCABI's 0.1585 m) below the foot-link origin along the foot's z
axis, i.e. the sole directly under the ankle; z = 0 means the sole is on the ground.
Orientation is Drake's RollPitchYaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of the foot link in world.
With `sole_point_depth = 0` the ankle (foot-link origin) is the target instead.

The robot comes in as constructor arguments (`WholeBodyIk`): a plant factory (adds the robot
to a MultibodyPlant, returns its model instance), the pelvis (floating base) and foot body
names, the actuated joints in actuator order, the 12 leg joints (left leg then right), the two
knees, the upper-body posture and the sole-point depth.
"""

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem, ValueProducer

from systems.validation import require_finite, require_nonnegative, require_positive

_LOG = logging.getLogger(__name__)

N_TASK = 18  # CoM 3 + left foot 6 + right foot 6 + pelvis orientation 3
N_SEL = 18  # floating base 6 + 12 leg joints
# task rows: CoM xyz, left [angular, translational], right [angular, translational], pelvis angular
_POS_ROWS = (slice(0, 3), slice(6, 9), slice(12, 15))  # CoM, left and right sole position
_ROT_ROWS = (slice(3, 6), slice(9, 12), slice(15, 18))  # left, right sole and pelvis rotation


@dataclass
class WholeBodyIkParams:
    damping: float = 1e-6  # lambda^2 of the damped least squares [m^2], small: keeps it Newton
    max_iterations_per_tick: int = 2  # Newton steps per call at steady tracking [-]
    max_iterations_catch_up: int = 30  # cap when the residual is large or on the first call [-]
    catch_up_error: float = 2e-3  # residual above which the catch-up cap applies [m or rad]
    position_tolerance: float = 1e-5  # converged when every position error is below [m]
    orientation_tolerance: float = 1e-5  # converged when every orientation error is below [rad]
    foot_task_weight: float = 10.0  # feet rows vs CoM/pelvis rows; matters when infeasible [-]
    error_damping: float = 1.0  # adds error_damping * |e|^2 to the damping (LM) [-]
    max_step: float = 0.3  # largest norm of one Newton step dv (line-limited) [rad, m]
    min_knee_angle: float = 0.05  # knees never straighter than this (no back-bent knee) [rad]
    max_finite_difference_dt: float = 0.02  # longer gaps (or time going back) give v = 0 [s]

    def validate(self, prefix: str = "whole_body_ik") -> None:
        for name in (
            "damping", "max_iterations_per_tick", "max_iterations_catch_up", "catch_up_error",
            "position_tolerance", "orientation_tolerance", "foot_task_weight", "max_step",
            "max_finite_difference_dt",
        ):  # fmt: skip
            require_positive(f"{prefix}.{name}", getattr(self, name))
        for name in ("error_damping", "min_knee_angle"):
            require_nonnegative(f"{prefix}.{name}", getattr(self, name))


@dataclass
class IkTargets:
    """Task targets, all in world. Feet: [x, y, z, roll, pitch, yaw] of the sole point."""

    com: np.ndarray = field(default_factory=lambda: np.zeros(3))  # c^des [m]
    left_foot: np.ndarray = field(default_factory=lambda: np.zeros(6))  # e_L^des [m, rad]
    right_foot: np.ndarray = field(default_factory=lambda: np.zeros(6))  # e_R^des [m, rad]
    pelvis_rpy: np.ndarray = field(default_factory=lambda: np.zeros(3))  # pelvis rpy [rad]

    def validate(self) -> None:
        shapes = (np.shape(self.com), np.shape(self.left_foot), np.shape(self.right_foot))
        if shapes == ((3,), (6,), (6,)) and np.shape(self.pelvis_rpy) == (3,):
            stacked = np.concatenate([self.com, self.left_foot, self.right_foot, self.pelvis_rpy])
            if np.isfinite(stacked).all():
                return  # fast path (every tick); otherwise find and name the bad field below
        for name, value, n in (
            ("com_target", self.com, 3),
            ("left_foot_target", self.left_foot, 6),
            ("right_foot_target", self.right_foot, 6),
            ("pelvis_orientation_target", self.pelvis_rpy, 3),
        ):
            if np.shape(value) != (n,):
                raise ValueError(f"{name} has shape {np.shape(value)}: must be ({n},)")
            require_finite(name, value)


def rotation_error(R_des: np.ndarray, R: np.ndarray) -> np.ndarray:
    """World-frame rotation vector log(R_des R^T): the angular error the Jacobian rows see.

    Scalar arithmetic on purpose: this runs 3 times per Newton step, every tick.
    """
    Re = R_des @ R.T
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = Re.tolist()
    vx, vy, vz = 0.5 * (r21 - r12), 0.5 * (r02 - r20), 0.5 * (r10 - r01)
    cos_a = min(1.0, max(-1.0, 0.5 * (r00 + r11 + r22 - 1.0)))
    s = math.sqrt(vx * vx + vy * vy + vz * vz)  # = sin(angle)
    if s < 1e-9:
        if cos_a > 0.0:
            return np.array([vx, vy, vz])
        # angle ~ pi: axis from the symmetric part (never expected in walking)
        w, vecs = np.linalg.eigh(0.5 * (Re + Re.T))
        return math.pi * vecs[:, np.argmax(w)]
    k = math.atan2(s, cos_a) / s
    return np.array([k * vx, k * vy, k * vz])


def rpy_to_matrix(rpy) -> np.ndarray:
    """Drake's RollPitchYaw convention R = Rz(yaw) Ry(pitch) Rx(roll) (closed form, fast)."""
    cr, sr = math.cos(rpy[0]), math.sin(rpy[0])
    cp, sp = math.cos(rpy[1]), math.sin(rpy[1])
    cy, sy = math.cos(rpy[2]), math.sin(rpy[2])
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


class WholeBodyIk:
    """Newton / damped-least-squares IK on a private plant of the robot (see module docstring).

    Robot: `add_robot(plant)` adds it to a MultibodyPlant (before Finalize) and returns its
    model instance; `pelvis_body` is its floating base, `foot_bodies` (left, right) the bodies
    whose origins are the ankles; `actuated_joints` (all, in actuator order: the order of
    q_joints), `leg_joints` (12: left hip yaw, roll, pitch, knee, ankle pitch, roll, then the
    right leg; the joints the IK moves), `knee_joints` (kept at least `min_knee_angle`);
    `posture` (angles of `actuated_joints` [rad]: the upper body is held there);
    `sole_point_depth` (foot target point below the ankle [m]); `pelvis_height_guess` (pelvis
    height above the soles of the cold-start guess [m]).

    `solve(targets, q_warm)` returns (q_joints, info) with q_joints the actuated joint angles
    in `actuated_joints` order (upper body = posture) and info a dict with `q` (the full
    generalized positions, base included, to warm-start the next call), `iterations`,
    `position_error` [m], `orientation_error` [rad] (max abs over rows, evaluated at the
    returned q) and `converged`.
    """

    def __init__(
        self,
        *,
        add_robot: Callable[[MultibodyPlant], object],
        pelvis_body: str,
        foot_bodies: tuple[str, str],
        actuated_joints: Sequence[str],
        leg_joints: Sequence[str],
        knee_joints: Sequence[str],
        posture,
        sole_point_depth: float,
        pelvis_height_guess: float,
        params: WholeBodyIkParams | None = None,
    ):
        self.params = params or WholeBodyIkParams()
        self.params.validate()
        require_nonnegative("sole_point_depth", sole_point_depth, unit="m")
        require_positive("pelvis_height_guess", pelvis_height_guess, unit="m")
        if len(leg_joints) != 12:
            raise ValueError(f"leg_joints: must name 12 joints (6 per leg), got {len(leg_joints)}")
        unknown = [n for n in knee_joints if n not in leg_joints]
        if unknown:
            raise ValueError(f"knee_joints: {unknown} are not in leg_joints")
        plant = MultibodyPlant(0.0)
        add_robot(plant)
        plant.Finalize()
        self.plant = plant
        self._ctx = plant.CreateDefaultContext()
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        self._W = plant.world_frame()
        pelvis = plant.GetBodyByName(pelvis_body)
        if not pelvis.is_floating_base_body():
            raise RuntimeError("WholeBodyIk needs a floating pelvis")
        self._pelvis = pelvis
        self._qb = pelvis.floating_positions_start()  # quaternion wxyz then xyz
        vb = pelvis.floating_velocities_start_in_v()
        self._base_linear = slice(vb + 3, vb + 6)  # world-frame linear velocity of the base
        self._mass = float(plant.CalcTotalMass(self._ctx))
        self._lfoot = plant.GetBodyByName(foot_bodies[0])
        self._rfoot = plant.GetBodyByName(foot_bodies[1])
        self._p_sole_F = np.array([0.0, 0.0, -float(sole_point_depth)])
        self._pelvis_height_guess = float(pelvis_height_guess)
        joints = [plant.GetJointByName(n) for n in actuated_joints]
        self._act_q = np.array([j.position_start() for j in joints])
        legs = [plant.GetJointByName(n) for n in leg_joints]
        self._sel_v = np.concatenate([np.arange(vb, vb + 6), [j.velocity_start() for j in legs]])
        self._leg_q = np.array([j.position_start() for j in legs])
        self._leg_lower = np.array([j.position_lower_limits()[0] for j in legs])
        self._leg_upper = np.array([j.position_upper_limits()[0] for j in legs])
        for i, name in enumerate(leg_joints):
            if name in knee_joints:
                self._leg_lower[i] = max(self._leg_lower[i], self.params.min_knee_angle)
        posture = np.asarray(posture, dtype=float)
        if posture.shape != (len(joints),):
            raise ValueError(f"posture has shape {posture.shape}: must be ({len(joints)},)")
        require_finite("posture", posture)
        self.posture = posture
        self.num_actuated = len(joints)
        upper = [i for i, n in enumerate(actuated_joints) if n not in leg_joints]
        self._upper_q = self._act_q[upper]
        self._upper_posture = posture[upper]
        self._q_default = plant.GetPositions(self._ctx).copy()
        self._q_default[self._act_q] = posture
        # preallocated work arrays
        self._J = np.zeros((N_TASK, N_SEL))
        self._e = np.zeros(N_TASK)
        self._damping_eye = self.params.damping * np.eye(N_TASK)
        self._w = np.ones(N_TASK)
        self._w[3:15] = self.params.foot_task_weight
        self._dv = np.zeros(self._nv)
        self._q_eval = None  # q at which the cached kinematics below were computed
        self._jacobians_current = False  # the foot and pelvis Jacobian rows are at _q_eval
        self._com = np.zeros(3)
        self._R = [np.eye(3)] * 3  # left foot, right foot, pelvis rotations
        self._p = [np.zeros(3)] * 2  # left, right sole points
        self._q_last = None  # warm start of `solve` calls without q_warm

    # ---- kinematics -----------------------------------------------------------------------
    def initial_guess(self, targets: IkTargets) -> np.ndarray:
        """Posture with the pelvis placed above the feet midpoint: a cold-start guess."""
        q = self._q_default.copy()
        p_mid = 0.5 * (targets.left_foot[:3] + targets.right_foot[:3])
        yaw = float(targets.pelvis_rpy[2])
        q[self._qb : self._qb + 4] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        z = p_mid[2] + self._pelvis_height_guess
        q[self._qb + 4 : self._qb + 7] = [targets.com[0], targets.com[1], z]
        return q

    def _evaluate(self, q: np.ndarray) -> None:
        """Kinematics (CoM, sole points, rotations) at q (skipped if q is where we last
        evaluated); the Jacobians follow on demand (`_jacobians`)."""
        if self._q_eval is not None and np.array_equal(q, self._q_eval):
            return
        plant, ctx = self.plant, self._ctx
        plant.SetPositions(ctx, q)
        self._com = plant.CalcCenterOfMassPositionInWorld(ctx)
        for k, body in enumerate((self._lfoot, self._rfoot)):
            X = plant.EvalBodyPoseInWorld(ctx, body)
            R = X.rotation().matrix()
            self._R[k] = R
            self._p[k] = X.translation() + R @ self._p_sole_F
        self._R[2] = plant.EvalBodyPoseInWorld(ctx, self._pelvis).rotation().matrix()
        self._q_eval = q.copy()
        self._jacobians_current = False

    def _jacobians(self, *, com: bool) -> None:
        """The foot and pelvis rows of the stacked Jacobian at the evaluated q, and with
        ``com`` the CoM rows too (else they keep their last value: one CoM Jacobian, the most
        expensive of them, per solve)."""
        plant, ctx, W, kV = self.plant, self._ctx, self._W, JacobianWrtVariable.kV
        J, sel = self._J, self._sel_v
        if com:  # m J_com = the base's linear rows of M (momentum m v_com = M[lin, :] v)
            J[0:3] = plant.CalcMassMatrix(ctx)[self._base_linear][:, sel] / self._mass
        if self._jacobians_current:
            return
        for k, body in enumerate((self._lfoot, self._rfoot)):
            Jk = plant.CalcJacobianSpatialVelocity(ctx, kV, body.body_frame(), self._p_sole_F, W, W)
            J[3 + 6 * k : 9 + 6 * k] = Jk[:, sel]
        Jp = plant.CalcJacobianSpatialVelocity(
            ctx, kV, self._pelvis.body_frame(), np.zeros(3), W, W
        )
        J[15:18] = Jp[:3, sel]
        self._jacobians_current = True

    def _errors(self, com, R_des, p_des) -> tuple[float, float]:
        e = self._e
        e[0:3] = com - self._com
        for k in range(2):
            e[3 + 6 * k : 6 + 6 * k] = rotation_error(R_des[k], self._R[k])
            e[6 + 6 * k : 9 + 6 * k] = p_des[k] - self._p[k]
        e[15:18] = rotation_error(R_des[2], self._R[2])
        a = [abs(v) for v in e.tolist()]  # 18 rows: Python floats cost less than numpy calls
        return max(max(a[r]) for r in _POS_ROWS), max(max(a[r]) for r in _ROT_ROWS)

    # ---- solve ----------------------------------------------------------------------------
    def solve(self, targets: IkTargets, q_warm=None, *, max_iterations: int | None = None):
        """Newton/DLS from q_warm (full q; default: previous solution, else a cold guess)."""
        targets.validate()
        p = self.params
        first = q_warm is None and self._q_last is None
        if q_warm is None:
            q_warm = self.initial_guess(targets) if first else self._q_last
        q = np.array(q_warm, dtype=float)
        if q.shape != (self._nq,):
            raise ValueError(f"q_warm has shape {q.shape}: must be ({self._nq},)")
        q[self._upper_q] = self._upper_posture
        R_des = [rpy_to_matrix(r) for r in (targets.left_foot[3:], targets.right_foot[3:])]
        R_des.append(rpy_to_matrix(targets.pelvis_rpy))
        p_des = [np.asarray(foot[:3], float) for foot in (targets.left_foot, targets.right_foot)]
        com = np.asarray(targets.com, dtype=float)
        budget = max_iterations or (
            p.max_iterations_catch_up if first else p.max_iterations_per_tick
        )
        it, previous = 0, math.inf
        while True:
            self._evaluate(q)
            pos_err, rot_err = self._errors(com, R_des, p_des)
            converged = pos_err < p.position_tolerance and rot_err < p.orientation_tolerance
            if converged:
                break
            error = max(pos_err, rot_err)
            if it >= budget:  # catch up on a large residual, but not on a stalled one
                catch_up = error > p.catch_up_error and error < 0.7 * previous
                if not (catch_up and it < p.max_iterations_catch_up):
                    break
            previous = error
            self._jacobians(com=it == 0)
            J, e = self._w[:, None] * self._J, self._w * self._e  # weighted rows
            lm = self._damping_eye * (1.0 + p.error_damping * float(e @ e) / p.damping)
            step = J.T @ np.linalg.solve(J @ J.T + lm, e)
            q_leg, dq_leg = q[self._leg_q], step[6:]
            blocked = ((q_leg <= self._leg_lower + 1e-9) & (dq_leg < 0.0)) | (
                (q_leg >= self._leg_upper - 1e-9) & (dq_leg > 0.0)
            )
            if blocked.any():  # a joint on its limit: solve again without it (active set)
                J[:, 6:][:, blocked] = 0.0
                step = J.T @ np.linalg.solve(J @ J.T + lm, e)
            norm = float(np.linalg.norm(step))
            if norm > p.max_step:
                step *= p.max_step / norm
            dv = self._dv
            dv[:] = 0.0
            dv[self._sel_v] = step
            q = q + self.plant.MapVelocityToQDot(self._ctx, dv)  # ctx holds the current q
            quat = q[self._qb : self._qb + 4]
            q[self._qb : self._qb + 4] = quat / np.linalg.norm(quat)
            q[self._leg_q] = np.clip(q[self._leg_q], self._leg_lower, self._leg_upper)
            it += 1
        if not np.all(np.isfinite(q)):  # cannot happen with finite targets; never emit NaN
            _LOG.error("whole-body IK produced non-finite q; keeping the warm start")
            q = np.array(q_warm, dtype=float)
        self._q_last = q
        info = dict(q=q, iterations=it, converged=converged)
        info.update(position_error=pos_err, orientation_error=rot_err)
        return q[self._act_q].copy(), info

    @property
    def last_solution(self):
        """Full q (base pose included) of the latest solve, or None before the first."""
        return None if self._q_last is None else self._q_last.copy()


class WholeBodyIkSystem(LeafSystem):
    """LeafSystem adapter of `WholeBodyIk`: output on demand, memory in the Context.

    Inputs (world frame): `com_target` (3: c^des x, y, z [m]); `left_foot_target`,
    `right_foot_target` (6 each: sole point x, y, z [m], roll, pitch, yaw [rad], see module
    docstring); `pelvis_orientation_target` (3: roll, pitch, yaw [rad]; upright = 0, 0, yaw).
    Outputs: `desired_state` (2 n: the n actuated joint positions then their velocities, in
    the IK's `actuated_joints` order; the upper body at the posture with zero velocity; leg
    velocities are the finite difference of successive solutions in time); `ik_status` (3:
    Newton iterations of this solve, max position error [m], max orientation error [rad]).

    Memory (one discrete state vector, written by a periodic unrestricted update every
    `update_period`, the control period, in the same phase as the discrete plant's own step): the
    Newton warm start (full q of the latest stored solve) and the velocity history (times and
    joint angles of the last two stored solves). Cloning or restoring a Context branches the
    IK with it. The default warm start is `initial_positions` (the plant's initial q, e.g. from
    `ik_for_standing` with the same IK); without it the first solve cold-starts from
    `WholeBodyIk.initial_guess` with the catch-up iteration budget.

    Why the warm start adds no delay: the output at time t is the IK of the inputs at time t;
    the stored solve (of the previous tick) is only the Newton starting point. It changes how
    many iterations are needed, not which configuration is returned (to the tolerance). The
    update at t stores what the output computed for the plant's step at t: both read one
    cache entry (inputs and memory) at the same context, so each tick solves once. Time is not
    a prerequisite: when the plant steps faster than `update_period` the output holds between
    updates (zero-order hold), and t below is the latest update time. The desired velocity is
    (q(t) - q(t_p)) / (t - t_p) with t_p the latest stored solve before t; 0 on the first
    solve, when time went back (a new simulation from an old context) or
    when t - t_p exceeds `max_finite_difference_dt`.
    """

    def __init__(
        self,
        *,
        ik: WholeBodyIk,
        update_period: float,
        initial_positions=None,
        velocity_from_finite_difference: bool = True,
    ):
        LeafSystem.__init__(self)
        require_positive("update_period", update_period, unit="s")
        self.ik = ik
        # desired joint velocities: the finite difference of successive solutions (else zero)
        self.velocity_from_finite_difference = bool(velocity_from_finite_difference)
        n, nq = ik.num_actuated, ik.plant.num_positions()
        self._n = n
        memory = np.full(2 + n + nq, np.nan)  # [t_cur, t_prev, q_prev (n), warm start (nq)]
        if initial_positions is not None:
            q0 = np.asarray(initial_positions, dtype=float)
            if q0.shape != (nq,):
                raise ValueError(f"initial_positions has shape {q0.shape}: must be ({nq},)")
            require_finite("initial_positions", q0)
            memory[2 + n :] = q0
        self._q_prev = slice(2, 2 + n)
        self._warm = slice(2 + n, 2 + n + nq)
        self._memory_in_out = slice(2 * n + 3, 2 * n + 3 + memory.size)
        self._memory = self.DeclareDiscreteState(BasicVector(memory))
        # unrestricted, as the discrete MultibodyPlant's step: computed from the same context
        # (before any update of this instant), so the stored solve is the one the plant used
        self.DeclarePeriodicUnrestrictedUpdateEvent(update_period, 0.0, self._store_memory)
        self._ports = [
            self.DeclareVectorInputPort(name, size)
            for name, size in (
                ("com_target", 3),
                ("left_foot_target", 6),
                ("right_foot_target", 6),
                ("pelvis_orientation_target", 3),
            )
        ]
        # Not time: the output holds between updates (a zero-order hold when the plant steps
        # faster than `update_period`); every update writes the memory, which re-solves.
        tickets = {port.ticket() for port in self._ports}
        tickets |= {self.discrete_state_ticket(self._memory)}
        self._period = float(update_period)
        self._cache = self.DeclareCacheEntry(
            "whole-body IK solution",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(0)), calc=self._calc_solution
            ),
            tickets,
        )
        self.DeclareVectorOutputPort(
            "desired_state", 2 * n, self._calc_desired_state, {self._cache.ticket()}
        )
        self.DeclareVectorOutputPort("ik_status", 3, self._calc_status, {self._cache.ticket()})

    def _calc_solution(self, context, value) -> None:
        """[desired_state (2 n), ik_status (3), memory after this solve] at this context."""
        t = self._tick_time(context.get_time())
        x_in = np.concatenate([port.Eval(context) for port in self._ports])
        targets = IkTargets(
            com=x_in[0:3], left_foot=x_in[3:9], right_foot=x_in[9:15], pelvis_rpy=x_in[15:18]
        )
        memory = context.get_discrete_state(self._memory).get_value()
        t_cur, q_warm = memory[0], memory[self._warm]
        ik, p = self.ik, self.ik.params
        if np.isnan(q_warm[0]):  # no warm start: cold guess, catch-up budget
            guess = ik.initial_guess(targets)
            q_joints, info = ik.solve(targets, guess, max_iterations=p.max_iterations_catch_up)
        else:
            q_joints, info = ik.solve(targets, q_warm)
        if t > t_cur:  # the stored solve is the previous one (False while t_cur is NaN)
            t_prev, q_prev = t_cur, q_warm[ik._act_q]
        elif t < t_cur:  # time went back: no history
            t_prev, q_prev = math.nan, np.full(self._n, np.nan)
        else:  # same instant as the stored solve, or no stored solve
            t_prev, q_prev = memory[1], memory[self._q_prev]
        n = self._n
        out = np.empty(2 * n + 3 + memory.size)
        out[:n] = q_joints
        out[n : 2 * n] = 0.0
        if self.velocity_from_finite_difference and not math.isnan(t_prev):
            dt = t - t_prev
            if 0.0 < dt <= p.max_finite_difference_dt:
                out[n : 2 * n] = (q_joints - q_prev) / dt
        out[2 * n : 2 * n + 3] = [
            info["iterations"], info["position_error"], info["orientation_error"],
        ]  # fmt: skip
        m = self._memory_in_out.start
        out[m : m + 2] = [t, t_prev]
        out[m + 2 : m + 2 + n] = q_prev
        out[m + 2 + n :] = info["q"]
        value.set_value(out)

    def _tick_time(self, t: float) -> float:
        """The latest update time at or before t (t itself at an update)."""
        k = math.floor(t / self._period + 1e-6)
        tick = k * self._period
        return t if abs(t - tick) <= 1e-9 * max(1.0, t) else tick

    def _store_memory(self, context, state) -> EventStatus:
        """The periodic update: keep what the output computed at this context."""
        memory = self._cache.Eval(context)[self._memory_in_out]
        state.get_mutable_discrete_state(self._memory).SetFromVector(memory)
        return EventStatus.Succeeded()

    def _calc_desired_state(self, context, output) -> None:
        output.SetFromVector(self._cache.Eval(context)[: 2 * self._n])

    def _calc_status(self, context, output) -> None:
        output.SetFromVector(self._cache.Eval(context)[2 * self._n : 2 * self._n + 3])
