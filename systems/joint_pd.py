"""Joint PD control with gravity torque compensation (paper Sec. III, "the desired joint angles
are controlled using the joint PD control with gravity torque compensation"), at the plant rate
(the MultibodyPlant time step: 2 ms in the walking runs, 0.5 ms standing).

    u = Kp (q_des - q) + Kd (v_des - v) + u_g,     |u| <= effort limit

The PD part runs inside the plant as Drake PD-controlled joint actuators
(``JointActuator.set_controller_gains``, desired state on the plant's ``desired_state`` input).
SAP integrates those terms implicitly, so the stiff published gains (Kp ~ 2000 N m/rad on
links with reflected rotor inertia) are stable at 0.5, 1 and 2 ms, where an explicit torque law fed
back through the actuation port would be computed from the previous step's state.

The feed-forward u_g comes from :class:`GravityCompensation` (an on-demand output, no state):
- ``"contact"`` (default): contact-consistent gravity torque for a floating base standing on
  its feet. Static equilibrium M*0 = tau_g + B u + sum_i J_i^T w_i, with w_i the wrench of
  foot i at its sole centre. The 6 base rows fix the feet wrenches (weighted minimum norm,
  share s_i per foot): w_i = s_i A_i^T (sum_j s_j A_j A_j^T)^-1 (-tau_g,base), A_i = base rows
  of J_i^T. Then u = -B^T (tau_g + sum_i J_i^T w_i). The legs carry the body's weight, so the
  PD holds the posture with (almost) no static error.
- ``"plain"``: u = -B^T tau_g, the joint rows of -CalcGravityGeneralizedForces (the torques
  holding the links with the base fixed). Standing, the PD must then supply the torques that
  carry the upper body: a static posture error of a few 0.01 rad.
- ``"off"``: u = 0.

Inertial feed-forward (optional input ``com_acceleration``, a, world, m/s^2; zero when not
connected): the walking CoM accelerates by a = omega^2 (c - P_0) (LIPM, eq. 1), up to
~0.5 m/s^2 sideways, and the stance leg must carry that inertial force too: ~50 N at 0.9 m,
~45 N m on the stance hip roll, which the PD alone would give with a ~0.02 rad posture error
(measured: the swing foot ~12 mm off its plan relative to the stance foot). With the whole
body taken as translating rigidly at a, d'Alembert's inertial forces are a uniform field
-m_b a, i.e. gravity g becomes g - a, and their generalized force is m J_com^T (-a)
(J_com the CoM translational Jacobian). It is added to tau_g before the same base-row
balance, so the feet wrenches then carry m (a - g) with the CoP where the LIPM puts it.
It is computed as inverse dynamics, tau_g - m J_com^T a = -(M vdot - tau_g) at v = 0 with
vdot = a on the base's linear rows (one O(n) pass instead of the O(n^2) CoM Jacobian).
With the optional input ``joint_accelerations`` (qdd, actuator order; zero when not
connected) the joint rows of vdot are qdd: M vdot - tau_g with vdot = [0, a, qdd], so the
joints' own inertia (in walking, the swing leg's, from systems/desired_acceleration.py) is
fed forward too, its reaction on the base balanced by the same contact split
(``JointPdParams.joint_acceleration_feedforward``, on in walking; docs/decisions.md,
"Swing-leg inertial feed-forward").
"""

import re
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces, PdControllerGains
from pydrake.systems.framework import LeafSystem

from systems.validation import require_choice, require_nonnegative, require_positive

GRAVITY_MODES = ("contact", "plain", "off")
JOINT_GROUPS = ("legs", "waist", "arms", "head")

# Published gains (controller_params.json, group joint_pd). Legs and waist: the simulation
# walking PD ("Kp 1800 (hip yaw), 2100 others; Kd 70 / 90", read as hip yaw 1800/70, other leg
# joints 2100/90; waist 2200/90). Arms "as real robot" and neck/head 50/2.
_LEG_HIP_YAW = (1800.0, 70.0)
_LEG_OTHER = (2100.0, 90.0)
_WAIST = (2200.0, 90.0)
_HEAD = (50.0, 2.0)
_ARM = {  # per arm joint, shoulder to wrist: Kp [N m/rad], Kd [N m s/rad]
    "Shoulder1": (400.0, 10.0),
    "Shoulder2": (800.0, 10.0),
    "Shoulder3": (400.0, 10.0),
    "Armlink": (400.0, 10.0),
    "Elbow": (250.0, 2.5),
    "Forearm": (250.0, 2.0),
    "Wrist1": (50.0, 2.0),
    "Wrist2": (50.0, 2.0),
}


@dataclass
class PdGain:
    """Gains of one joint."""

    kp: float = 0.0  # [N m/rad], > 0
    kd: float = 0.0  # [N m s/rad], >= 0

    def validate(self, prefix: str = "gain") -> None:
        require_positive(f"{prefix}.kp", self.kp, unit="N m/rad")
        require_nonnegative(f"{prefix}.kd", self.kd, unit="N m s/rad")


@dataclass
class JointPdParams:
    """Joint PD gains and gravity feed-forward. Gains start from the published table; then
    ``group_gains`` (keys: legs, waist, arms, head) and then ``joint_gains`` (keys: joint
    names) override it."""

    group_gains: dict[str, PdGain] = field(default_factory=dict)  # group -> gains [SI]
    joint_gains: dict[str, PdGain] = field(default_factory=dict)  # joint -> gains [SI]
    gravity_compensation: str = "contact"  # "contact" | "plain" | "off"
    # walking: also compensate the inertial force of the LIPM CoM acceleration (the diagram
    # feeds the CoM trajectory's omega^2 (c_des - P_0) to the input com_acceleration) [bool]
    inertial_feedforward: bool = True
    # walking: also the inertial torques of the desired joint accelerations (the second
    # difference of the IK's q_des, input joint_accelerations), so that the legs' own
    # accelerations (the swing leg's lift) are fed forward too [bool]
    joint_acceleration_feedforward: bool = True
    # s, span of that second difference: a whole, even number of control periods nearest to
    # it (4 at 2 ms, 16 at 0.5 ms), so the acceleration is the same at every rate
    joint_acceleration_span: float = 0.008

    def validate(self, prefix: str = "joint_pd", joint_names: Sequence[str] | None = None):
        require_choice(f"{prefix}.gravity_compensation", self.gravity_compensation, GRAVITY_MODES)
        require_positive(
            f"{prefix}.joint_acceleration_span", self.joint_acceleration_span, unit="s"
        )
        for group, gain in self.group_gains.items():
            require_choice(f"{prefix}.group_gains key", group, JOINT_GROUPS)
            gain.validate(f"{prefix}.group_gains[{group!r}]")
        for name, gain in self.joint_gains.items():
            if joint_names is not None and name not in joint_names:
                raise ValueError(
                    f"{prefix}.joint_gains[{name!r}]: unknown joint (known: actuated joints "
                    f"such as {list(joint_names)[:3]} ...)"
                )
            gain.validate(f"{prefix}.joint_gains[{name!r}]")


def joint_group(joint_name: str) -> str:
    """Group of a TOCABI joint name: legs, waist, arms or head."""
    if re.match(r"^[LR]_(Hip|Knee|Ankle)", joint_name):
        return "legs"
    if joint_name.startswith("Waist") or joint_name == "Upperbody_Joint":
        return "waist"
    if joint_name in ("Neck_Joint", "Head_Joint"):
        return "head"
    if re.match(r"^[LR]_(Shoulder|Armlink|Elbow|Forearm|Wrist)", joint_name):
        return "arms"
    raise ValueError(f"joint {joint_name!r}: not a TOCABI joint name (no gain group)")


def published_gain(joint_name: str) -> PdGain:
    """The published simulation gain of one joint (see the table above)."""
    group = joint_group(joint_name)
    if group == "legs":
        kp, kd = _LEG_HIP_YAW if "HipYaw" in joint_name else _LEG_OTHER
    elif group == "waist":
        kp, kd = _WAIST
    elif group == "head":
        kp, kd = _HEAD
    else:
        kp, kd = _ARM[joint_name[2:].removesuffix("_Joint")]
    return PdGain(kp=kp, kd=kd)


def resolve_gains(
    params: JointPdParams, joint_names: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """Kp, Kd arrays in the order of ``joint_names`` (published -> group -> joint overrides)."""
    params.validate(joint_names=joint_names)
    kp, kd = np.zeros(len(joint_names)), np.zeros(len(joint_names))
    for i, name in enumerate(joint_names):
        gain = published_gain(name)
        gain = params.group_gains.get(joint_group(name), gain)
        gain = params.joint_gains.get(name, gain)
        kp[i], kd[i] = gain.kp, gain.kd
    return kp, kd


def set_pd_gains(plant, *, params: JointPdParams, joint_names: Sequence[str]) -> None:
    """Give each actuator of ``joint_names`` its PD gains (before Finalize; uses the
    no-argument GetJointActuatorIndices, which works before Finalize)."""
    kp, kd = resolve_gains(params, joint_names)
    index_of = {name: i for i, name in enumerate(joint_names)}
    for actuator_index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(actuator_index)
        name = actuator.joint().name()
        if name in index_of:
            i = index_of[name]
            actuator.set_controller_gains(PdControllerGains(p=kp[i], d=kd[i]))


def _base_velocity_rows(plant, base_body_name: str) -> slice:
    """The floating base's 6 velocity rows (contiguous: a slice gives views, not copies);
    empty for a fixed base."""
    body = plant.GetBodyByName(base_body_name)
    if not body.is_floating_base_body():
        return slice(0, 0)
    start = body.floating_velocities_start_in_v()
    return slice(start, start + 6)


class GravityCompensationCore:
    """u_g for a plant configuration (see module docstring); numpy/Drake, no Diagram."""

    def __init__(
        self,
        *,
        plant,
        mode: str = "contact",
        base_body_name: str = "Pelvis_Link",
        foot_body_names: Sequence[str] = (),
        sole_centre_in_foot: Sequence[Sequence[float]] = (),
    ):
        require_choice("gravity_compensation", mode, GRAVITY_MODES)
        self.plant = plant
        self.mode = mode
        self.context = plant.CreateDefaultContext()
        self.B = plant.MakeActuationMatrix()  # nv x nu, 0/1 selection
        # B^T tau as a selection: the velocity row of each actuator, in actuator order
        if not (np.all(np.isin(self.B, (0.0, 1.0))) and np.all(self.B.sum(axis=0) == 1.0)):
            raise ValueError("GravityCompensationCore needs one velocity per actuator (B 0/1)")
        self._actuated_rows = np.argmax(self.B, axis=0)
        self.base_rows = _base_velocity_rows(plant, base_body_name)
        self.total_mass = float(plant.CalcTotalMass(self.context))
        # the inertial feed-forward by inverse dynamics: with v = 0 (this context's velocities
        # are never set) and vdot the base's linear acceleration a, M vdot - tau_g is
        # m J_com^T a - tau_g, without the O(n^2) CoM Jacobian
        self._gravity_forces = MultibodyForces(plant)
        self._vdot = np.zeros(plant.num_velocities())
        self._floating = self.base_rows.stop > self.base_rows.start
        self._base_linear = slice(self.base_rows.start + 3, self.base_rows.stop)
        self.foot_frames = [plant.GetBodyByName(n).body_frame() for n in foot_body_names]
        self.sole_points = [np.asarray(p, dtype=float).reshape(3) for p in sole_centre_in_foot]
        if len(self.sole_points) != len(self.foot_frames):
            raise ValueError("sole_centre_in_foot needs one point per foot body")
        if mode == "contact" and (
            len(self.foot_frames) == 0 or self.base_rows.stop == self.base_rows.start
        ):
            raise ValueError("gravity_compensation 'contact' needs foot bodies and a free base")

    def foot_jacobians(self) -> list[np.ndarray]:
        """Spatial-velocity Jacobians (6 x nv, world) of the sole centres, current context."""
        world = self.plant.world_frame()
        return [
            self.plant.CalcJacobianSpatialVelocity(
                self.context, JacobianWrtVariable.kV, frame, point, world, world
            )
            for frame, point in zip(self.foot_frames, self.sole_points, strict=True)
        ]

    def foot_wrenches(
        self, tau_g: np.ndarray, shares: Sequence[float], jacobians: list[np.ndarray] | None = None
    ) -> list[np.ndarray]:
        """Foot wrenches w_i (6: torque, force; world, at the sole centre) balancing the base
        rows, weighted minimum norm with weight share s_i per foot."""
        jacobians = self.foot_jacobians() if jacobians is None else jacobians
        base = self.base_rows
        Jb = [J[:, base] for J in jacobians]  # 6 x 6 each: A_i = Jb_i^T
        G = shares[0] * (Jb[0].T @ Jb[0])
        for s, Ji in zip(shares[1:], Jb[1:], strict=True):
            G += s * (Ji.T @ Ji)
        b = -tau_g[base]
        try:
            y = np.linalg.solve(G, b)
        except np.linalg.LinAlgError:  # e.g. a singular foot Jacobian: least squares
            y = np.linalg.lstsq(G, b, rcond=None)[0]
        return [s * (Ji @ y) for s, Ji in zip(shares, Jb, strict=True)]

    def calc(
        self,
        q: np.ndarray,
        shares: Sequence[float] | None = None,
        com_acceleration: np.ndarray | None = None,
        joint_accelerations: np.ndarray | None = None,
    ) -> np.ndarray:
        """Feed-forward actuation u_g (nu, actuator order) at positions q; with
        ``com_acceleration`` a (3, world) the inertial forces of the body translating at a
        are compensated too (see the module docstring); with ``joint_accelerations`` (nu,
        actuator order) also those of the joints accelerating (floating base only)."""
        if self.mode == "off":
            return np.zeros(self.B.shape[1])
        plant = self.plant
        plant.SetPositions(self.context, q)
        joints = joint_accelerations is not None and any(np.ravel(joint_accelerations).tolist())
        if joints and self._floating:
            self._vdot[self._actuated_rows] = joint_accelerations
        else:
            self._vdot[self._actuated_rows] = 0.0
            joints = False
        no_com = com_acceleration is None or not any(np.ravel(com_acceleration).tolist())
        if no_com and not joints:
            tau_g = plant.CalcGravityGeneralizedForces(self.context)
        elif self._floating:  # tau_g - m J_com^T a = -(M vdot - tau_g), v = 0
            self._vdot[self._base_linear] = 0.0 if com_acceleration is None else com_acceleration
            plant.CalcForceElementsContribution(self.context, self._gravity_forces)
            tau_g = -plant.CalcInverseDynamics(self.context, self._vdot, self._gravity_forces)
        else:  # fixed base: no base acceleration to express it by
            world = plant.world_frame()
            j_com = plant.CalcJacobianCenterOfMassTranslationalVelocity(
                self.context, JacobianWrtVariable.kV, world, world
            )
            tau_g = plant.CalcGravityGeneralizedForces(self.context)
            tau_g = tau_g - self.total_mass * (j_com.T @ np.asarray(com_acceleration))
        tau = tau_g.copy()
        if self.mode == "contact":
            n = len(self.foot_frames)
            if shares is None:
                s = [1.0 / n] * n
            else:  # clipped to [0, 1] (Python floats: numpy's per-call cost is the larger)
                s = [min(max(v, 0.0), 1.0) for v in np.ravel(shares).tolist()]
            if sum(s) > 1e-9:
                jacobians = self.foot_jacobians()
                wrenches = self.foot_wrenches(tau_g, s, jacobians)
                for J, w in zip(jacobians, wrenches, strict=True):
                    tau += w @ J  # J^T w
        return -tau[self._actuated_rows]


class GravityCompensation(LeafSystem):
    """Input ``state`` (plant state q, v); optional inputs ``support_shares`` (one weight share
    per foot in [0, 1]; unconnected = equal shares) and ``com_acceleration`` (3, world, m/s^2;
    unconnected = 0); output ``actuation`` (nu, actuator order, N m): the gravity (and
    inertial) feed-forward u_g for the plant's actuation input."""

    def __init__(self, *, plant, **core_kwargs):
        super().__init__()
        self.core = GravityCompensationCore(plant=plant, **core_kwargs)
        self._nq = plant.num_positions()
        self._ports = [  # state, then the optional inputs in the order calc takes them
            self.DeclareVectorInputPort("state", plant.num_multibody_states()),
            self.DeclareVectorInputPort("support_shares", max(1, len(self.core.foot_frames))),
            self.DeclareVectorInputPort("com_acceleration", 3),
            self.DeclareVectorInputPort("joint_accelerations", plant.num_actuated_dofs()),
        ]
        self.DeclareVectorOutputPort("actuation", plant.num_actuated_dofs(), self._calc)

    def _calc(self, context, output):
        state, *optional = self._ports
        x = state.Eval(context)
        shares, acc, qdd = (p.Eval(context) if p.HasValue(context) else None for p in optional)
        output.SetFromVector(self.core.calc(x[: self._nq], shares, acc, qdd))
