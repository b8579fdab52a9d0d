"""Whole-body inverse kinematics: c^des, e_L^des, e_R^des, pelvis orientation -> q^des (Fig. 1).

The paper's last block (Sec. III): "the desired joint angles q^des are obtained through the
inverse kinematics to realize the desired CoM position c^des and the desired position and
orientation of both feet e_{L,R}^des". We add the pelvis orientation (upright, given yaw) so the
problem is square: 18 task rows [CoM position (3), left foot (6), right foot (6), pelvis
orientation (3)] over 18 DOFs [floating base (6), 12 leg joints]. Waist, arms and head are held
at their posture; the floating-base pose is a by-product (it is what the feet imply).

Method: damped least squares (Levenberg-Marquardt flavoured Newton) on Drake Jacobians of a
PRIVATE MultibodyPlant (continuous, no SceneGraph) and one reused context:
    dv = J^T (J J^T + lambda^2 I)^-1 e,    q <- q + N(q) dv,  quaternion renormalised,
with J built from CalcJacobianCenterOfMassTranslationalVelocity and CalcJacobianSpatialVelocity
(JacobianWrtVariable.kV; world frame; rows [angular; translational]), N(q) from
MapVelocityToQDot, rows weighted (feet `foot_task_weight`), lambda^2 = damping + error_damping
|e|^2 (tiny near the solution: Newton's quadratic convergence; large when the targets are out of
reach: no wild steps). Leg joints are clipped to their limits and the knees to
`min_knee_angle`; a joint blocked on a limit is dropped from that step (active set), so with an
unreachable CoM the feet stay on target and the CoM falls short. Each call is warm-started from
the previous solution and runs at most `max_iterations_per_tick` steps (more, up to
`max_iterations_catch_up`, on the first call or while a large residual keeps shrinking).

Foot target convention (ports `left_foot_target` / `right_foot_target`, 6 each):
[x, y, z, roll, pitch, yaw] of the foot's SOLE POINT, the point `sole_point_depth` (default the
model's ANKLE_HEIGHT, 0.1585 m) below the foot-link origin along the foot's z axis, i.e. the
sole directly under the ankle; z = 0 means the sole is on the ground. Orientation is Drake's
RollPitchYaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of the foot link in world. Set
`sole_point_depth = 0` to target the ankle (foot-link origin) instead.
"""

import copy
import logging
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem, ValueProducer

import models
from systems.validation import require_finite, require_nonnegative, require_positive

_LOG = logging.getLogger(__name__)

N_TASK = 18  # CoM 3 + left foot 6 + right foot 6 + pelvis orientation 3
N_SEL = 18  # floating base 6 + 12 leg joints
# task rows: CoM xyz, left [angular, translational], right [angular, translational], pelvis angular
_POS_ROWS = np.r_[0:3, 6:9, 12:15]
_ROT_ROWS = np.r_[3:6, 9:12, 15:18]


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
    sole_point_depth: float = models.ANKLE_HEIGHT  # foot target point below foot-link origin [m]
    velocity_from_finite_difference: bool = True  # desired v = dq/dt of solutions (else zero)
    max_finite_difference_dt: float = 0.02  # longer gaps (or time going back) give v = 0 [s]

    def validate(self, prefix: str = "whole_body_ik") -> None:
        for name in (
            "damping", "max_iterations_per_tick", "max_iterations_catch_up", "catch_up_error",
            "position_tolerance", "orientation_tolerance", "foot_task_weight", "max_step",
            "max_finite_difference_dt",
        ):  # fmt: skip
            require_positive(f"{prefix}.{name}", getattr(self, name))
        for name in ("error_damping", "min_knee_angle", "sole_point_depth"):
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
                return  # fast path (2 kHz); otherwise find and name the bad field below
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

    Scalar arithmetic on purpose: this runs 3 times per Newton step at 2 kHz.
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
    """Newton / damped-least-squares IK on a private TOCABI plant (see module docstring).

    `solve(targets, q_warm)` returns (q_joints, info) with q_joints the 33 actuated joint
    angles in `models.ACTUATED_JOINT_NAMES` order (upper body = posture) and info a dict with
    `q` (the full generalized positions, base included, to warm-start the next call),
    `iterations`, `position_error` [m], `orientation_error` [rad] (max abs over rows, evaluated
    at the returned q) and `converged`.
    """

    def __init__(self, *, params: WholeBodyIkParams | None = None, posture=None):
        self.params = params or WholeBodyIkParams()
        self.params.validate()
        plant = MultibodyPlant(0.0)
        models.add_tocabi(plant, name="tocabi")
        plant.Finalize()
        self.plant = plant
        self._ctx = plant.CreateDefaultContext()
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        self._W = plant.world_frame()
        pelvis = plant.GetBodyByName(models.PELVIS_BODY)
        if not pelvis.is_floating_base_body():
            raise RuntimeError("WholeBodyIk needs a floating pelvis")
        self._pelvis = pelvis
        self._qb = pelvis.floating_positions_start()  # quaternion wxyz then xyz
        vb = pelvis.floating_velocities_start_in_v()
        self._lfoot = plant.GetBodyByName(models.LEFT_FOOT_BODY)
        self._rfoot = plant.GetBodyByName(models.RIGHT_FOOT_BODY)
        self._p_sole_F = np.array([0.0, 0.0, -self.params.sole_point_depth])
        joints = [plant.GetJointByName(n) for n in models.ACTUATED_JOINT_NAMES]
        self._act_q = np.array([j.position_start() for j in joints])
        legs = [plant.GetJointByName(n) for n in models.LEG_JOINT_NAMES]
        self._sel_v = np.concatenate([np.arange(vb, vb + 6), [j.velocity_start() for j in legs]])
        self._leg_q = np.array([j.position_start() for j in legs])
        self._leg_lower = np.array([j.position_lower_limits()[0] for j in legs])
        self._leg_upper = np.array([j.position_upper_limits()[0] for j in legs])
        for i, name in enumerate(models.LEG_JOINT_NAMES):
            if "Knee" in name:
                self._leg_lower[i] = max(self._leg_lower[i], self.params.min_knee_angle)
        if posture is None:  # the walking-ready pose, arms "front"
            ready = models.walking_ready_joint_positions()
            posture = [ready[n] for n in models.ACTUATED_JOINT_NAMES]
        posture = np.asarray(posture, dtype=float)
        if posture.shape != (len(joints),):
            raise ValueError(f"posture has shape {posture.shape}: must be ({len(joints)},)")
        require_finite("posture", posture)
        self.posture = posture
        upper = [
            i for i, n in enumerate(models.ACTUATED_JOINT_NAMES) if n not in models.LEG_JOINT_NAMES
        ]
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
        self._com = np.zeros(3)
        self._R = [np.eye(3)] * 3  # left foot, right foot, pelvis rotations
        self._p = [np.zeros(3)] * 2  # left, right sole points
        self._q_last = None  # warm start (a cache, see WholeBodyIkSystem)
        self.total_iterations = 0

    # ---- kinematics -----------------------------------------------------------------------
    def initial_guess(self, targets: IkTargets) -> np.ndarray:
        """Posture with the pelvis placed above the feet midpoint: a cold-start guess."""
        q = self._q_default.copy()
        p_mid = 0.5 * (targets.left_foot[:3] + targets.right_foot[:3])
        yaw = float(targets.pelvis_rpy[2])
        q[self._qb : self._qb + 4] = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
        q[self._qb + 4 : self._qb + 7] = [targets.com[0], targets.com[1], p_mid[2] + 0.93]
        return q

    def _evaluate(self, q: np.ndarray) -> None:
        """Kinematics and the stacked Jacobian at q (skipped if q is where we last evaluated)."""
        if self._q_eval is not None and np.array_equal(q, self._q_eval):
            return
        plant, ctx, W, kV = self.plant, self._ctx, self._W, JacobianWrtVariable.kV
        plant.SetPositions(ctx, q)
        self._com = plant.CalcCenterOfMassPositionInWorld(ctx)
        J, sel = self._J, self._sel_v
        J[0:3] = plant.CalcJacobianCenterOfMassTranslationalVelocity(ctx, kV, W, W)[:, sel]
        for k, body in enumerate((self._lfoot, self._rfoot)):
            X = plant.EvalBodyPoseInWorld(ctx, body)
            R = X.rotation().matrix()
            self._R[k] = R
            self._p[k] = X.translation() + R @ self._p_sole_F
            Jk = plant.CalcJacobianSpatialVelocity(ctx, kV, body.body_frame(), self._p_sole_F, W, W)
            J[3 + 6 * k : 9 + 6 * k] = Jk[:, sel]
        self._R[2] = plant.EvalBodyPoseInWorld(ctx, self._pelvis).rotation().matrix()
        Jp = plant.CalcJacobianSpatialVelocity(
            ctx, kV, self._pelvis.body_frame(), np.zeros(3), W, W
        )
        J[15:18] = Jp[:3, sel]
        self._q_eval = q.copy()

    def _errors(self, com, R_des, p_des) -> tuple[float, float]:
        e = self._e
        e[0:3] = com - self._com
        for k in range(2):
            e[3 + 6 * k : 6 + 6 * k] = rotation_error(R_des[k], self._R[k])
            e[6 + 6 * k : 9 + 6 * k] = p_des[k] - self._p[k]
        e[15:18] = rotation_error(R_des[2], self._R[2])
        a = np.abs(e)
        return float(a[_POS_ROWS].max()), float(a[_ROT_ROWS].max())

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
        self.total_iterations += it
        self._q_last = q
        info = dict(q=q, iterations=it, converged=converged)
        info.update(position_error=pos_err, orientation_error=rot_err)
        return q[self._act_q].copy(), info

    @property
    def last_solution(self):
        """Full q (base pose included) of the latest solve, or None before the first."""
        return None if self._q_last is None else self._q_last.copy()

    def reset(self) -> None:
        """Forget the warm start (next call cold-starts)."""
        self._q_last = None


def standing_targets(
    *, com_height: float, foot_y: float = 0.1225, com_xy=(0.0, 0.0), yaw: float = 0.0
) -> IkTargets:
    """Both soles flat on the ground at (0, +-foot_y, 0), CoM at (com_xy, com_height)."""
    require_positive("com_height", com_height, unit="m")
    require_positive("foot_y", foot_y, unit="m")
    return IkTargets(
        com=np.array([com_xy[0], com_xy[1], com_height], dtype=float),
        left_foot=np.array([0.0, foot_y, 0.0, 0.0, 0.0, yaw]),
        right_foot=np.array([0.0, -foot_y, 0.0, 0.0, 0.0, yaw]),
        pelvis_rpy=np.array([0.0, 0.0, yaw]),
    )


def ik_for_standing(
    *,
    com_height: float,
    foot_y: float = 0.1225,
    com_xy=(0.0, 0.0),
    ik: WholeBodyIk | None = None,
):
    """Solve the standing pose for a CoM height above the ground (soles flat at z = 0).

    Returns (q_joints (33, ACTUATED_JOINT_NAMES order), q_full (plant q, floating base
    included: a ready initial state for a plant built with `models.add_tocabi`), info).
    Raises RuntimeError if the target is unreachable (e.g. a CoM height the legs cannot reach).
    """
    ik = ik or WholeBodyIk()
    targets = standing_targets(com_height=com_height, foot_y=foot_y, com_xy=com_xy)
    q_joints, info = ik.solve(targets, ik.initial_guess(targets), max_iterations=100)
    if not info["converged"]:
        raise RuntimeError(
            f"ik_for_standing(com_height={com_height:g}) did not converge: "
            f"position error {info['position_error']:.2e} m"
        )
    return q_joints, info["q"], info


class WholeBodyIkSystem(LeafSystem):
    """LeafSystem adapter of `WholeBodyIk` (on-demand output, no state).

    Inputs (world frame): `com_target` (3: c^des x, y, z [m]); `left_foot_target`,
    `right_foot_target` (6 each: sole point x, y, z [m], roll, pitch, yaw [rad], see module
    docstring); `pelvis_orientation_target` (3: roll, pitch, yaw [rad]; upright = 0, 0, yaw).
    Outputs: `desired_state` (66: the 33 joint positions then the 33 joint velocities, in
    `models.ACTUATED_JOINT_NAMES` order; waist, arms, head at the posture with zero velocity;
    leg velocities are the finite difference of successive solutions in time);
    `ik_status` (3: Newton iterations of this solve, max position error [m], max orientation
    error [rad]).

    Why the warm start adds no delay: the output at time t is the IK of the inputs at time t.
    The previous solution (kept in a mutable member, i.e. a cache) is only the Newton starting
    point; it changes how many iterations are needed, not which configuration is returned
    (to the tolerance). No discrete state or periodic update is involved, so nothing is
    sampled and held. The result itself is a Drake cache entry (depends on the four inputs and
    time), so several reads in one step solve once. If time goes backwards (a new simulation,
    or a branch from a saved context) the velocity history is dropped (v = 0 for that call)
    and the large residual triggers the catch-up iteration budget, unless the branch restores
    the history with the context (:meth:`memory`, :meth:`restore_memory`; the sweeps do).
    To start a simulation consistently, `_, q0, _ = ik_for_standing(com_height=...,
    ik=system.ik)` both primes the warm start and gives the plant's initial q (same model, so
    the same q layout).
    """

    def __init__(self, *, params: WholeBodyIkParams | None = None, posture=None):
        LeafSystem.__init__(self)
        self.ik = WholeBodyIk(params=params, posture=posture)
        self._n = len(models.ACTUATED_JOINT_NAMES)
        self._ports = [
            self.DeclareVectorInputPort(name, size)
            for name, size in (
                ("com_target", 3),
                ("left_foot_target", 6),
                ("right_foot_target", 6),
                ("pelvis_orientation_target", 3),
            )
        ]
        tickets = {port.ticket() for port in self._ports} | {self.time_ticket()}
        self._cache = self.DeclareCacheEntry(
            "whole-body IK solution",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros(0)), calc=self._calc_solution
            ),
            tickets,
        )
        self.DeclareVectorOutputPort(
            "desired_state", 2 * self._n, self._calc_desired_state, {self._cache.ticket()}
        )
        self.DeclareVectorOutputPort("ik_status", 3, self._calc_status, {self._cache.ticket()})
        self._t_cur, self._q_cur, self._t_prev, self._q_prev = None, None, None, None

    def _calc_solution(self, context, value) -> None:
        """[desired_state (66), ik_status (3)] from the inputs at this context's time."""
        t = context.get_time()
        x_in = np.concatenate([port.Eval(context) for port in self._ports])
        targets = IkTargets(
            com=x_in[0:3], left_foot=x_in[3:9], right_foot=x_in[9:15], pelvis_rpy=x_in[15:18]
        )
        q_joints, info = self.ik.solve(targets)
        if self._t_cur is not None and t > self._t_cur:
            self._t_prev, self._q_prev = self._t_cur, self._q_cur
        elif self._t_cur is not None and t < self._t_cur:
            self._t_prev, self._q_prev = None, None
        self._t_cur, self._q_cur = t, q_joints
        n = self._n
        out = np.zeros(2 * n + 3)
        out[:n] = q_joints
        p = self.ik.params
        if p.velocity_from_finite_difference and self._t_prev is not None:
            dt = t - self._t_prev
            if 0.0 < dt <= p.max_finite_difference_dt:
                out[n : 2 * n] = (q_joints - self._q_prev) / dt
        out[2 * n :] = [info["iterations"], info["position_error"], info["orientation_error"]]
        value.set_value(out)

    def memory(self) -> dict:
        """A copy of the Python-side memory that is not in the Context: the velocity history
        (last two solutions and their times) and the Newton warm start. A simulation branched
        from a saved Context continues exactly when this is restored with it."""
        return copy.deepcopy(
            dict(
                t_cur=self._t_cur,
                q_cur=self._q_cur,
                t_prev=self._t_prev,
                q_prev=self._q_prev,
                q_last=self.ik._q_last,
            )
        )

    def restore_memory(self, memory: dict) -> None:
        """Undo to a :meth:`memory` copy (the copy itself is not kept, so it can be reused)."""
        m = copy.deepcopy(memory)
        self._t_cur, self._q_cur = m["t_cur"], m["q_cur"]
        self._t_prev, self._q_prev = m["t_prev"], m["q_prev"]
        self.ik._q_last = m["q_last"]

    def _calc_desired_state(self, context, output) -> None:
        output.SetFromVector(self._cache.Eval(context)[: 2 * self._n])

    def _calc_status(self, context, output) -> None:
        output.SetFromVector(self._cache.Eval(context)[2 * self._n :])
