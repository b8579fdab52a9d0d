"""Joint PD gains and gravity compensation (plain and contact-consistent)."""

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

import models
from diagrams.tocabi_station import SOLE_CENTRE_IN_FOOT
from systems.joint_pd import (
    GravityCompensation,
    GravityCompensationCore,
    JointPdParams,
    PdGain,
    published_gain,
    resolve_gains,
    set_pd_gains,
)

NAMES = models.ACTUATED_JOINT_NAMES


def _plant(params=None):
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(time_step=5e-4, discrete_contact_approximation="sap")
    plant, _ = AddMultibodyPlant(config, builder)
    model = models.add_tocabi(plant)
    if params is not None:
        set_pd_gains(plant, params=params, joint_names=NAMES)
    plant.Finalize()
    return plant, model


def _core(plant, mode):
    return GravityCompensationCore(
        plant=plant,
        mode=mode,
        base_body_name=models.PELVIS_BODY,
        foot_body_names=(models.LEFT_FOOT_BODY, models.RIGHT_FOOT_BODY),
        sole_centre_in_foot=(SOLE_CENTRE_IN_FOOT, SOLE_CENTRE_IN_FOOT),
    )


def _standing_q(plant, model, tweak=0.0):
    context = plant.CreateDefaultContext()
    models.standing_initial_state(plant, context, model)
    q = plant.GetPositions(context)
    if tweak:  # a perturbed, non-symmetric configuration
        rng = np.random.default_rng(3)
        q[7:] += tweak * rng.standard_normal(len(q) - 7)
    return q


def test_published_gains_and_overrides():
    assert published_gain("L_HipYaw_Joint") == PdGain(kp=1800.0, kd=70.0)
    assert published_gain("R_Knee_Joint") == PdGain(kp=2100.0, kd=90.0)
    assert published_gain("Waist2_Joint") == PdGain(kp=2200.0, kd=90.0)
    assert published_gain("L_Shoulder2_Joint") == PdGain(kp=800.0, kd=10.0)
    assert published_gain("Head_Joint") == PdGain(kp=50.0, kd=2.0)
    params = JointPdParams(
        group_gains={"legs": PdGain(kp=3000.0, kd=100.0)},
        joint_gains={"L_Knee_Joint": PdGain(kp=4000.0, kd=120.0)},
    )
    kp, kd = resolve_gains(params, NAMES)
    i_knee, i_rknee, i_waist = NAMES.index("L_Knee_Joint"), NAMES.index("R_Knee_Joint"), 12
    assert (kp[i_knee], kd[i_knee]) == (4000.0, 120.0)  # joint beats group
    assert (kp[i_rknee], kd[i_rknee]) == (3000.0, 100.0)  # group beats published
    assert (kp[i_waist], kd[i_waist]) == (2200.0, 90.0)  # untouched


@pytest.mark.parametrize(
    "params, field",
    [
        (JointPdParams(joint_gains={"L_Knee_Joint": PdGain(kp=-1.0, kd=1.0)}), "L_Knee_Joint'].kp"),
        (JointPdParams(joint_gains={"R_Knee_Joint": PdGain(kp=1.0, kd=-1.0)}), "R_Knee_Joint'].kd"),
        (JointPdParams(group_gains={"arms": PdGain(kp=float("nan"), kd=1.0)}), "'arms'].kp"),
        (JointPdParams(group_gains={"tail": PdGain(kp=1.0, kd=1.0)}), "group_gains key"),
        (JointPdParams(joint_gains={"Tail_Joint": PdGain(kp=1.0, kd=1.0)}), "Tail_Joint"),
        (JointPdParams(gravity_compensation="magic"), "gravity_compensation"),
    ],
)
def test_bad_gains_refused_by_name(params, field):
    with pytest.raises(ValueError, match=field.replace("[", r"\[")):
        resolve_gains(params, NAMES)


def test_gains_reach_the_plant_actuators():
    params = JointPdParams(joint_gains={"L_Elbow_Joint": PdGain(kp=333.0, kd=3.0)})
    plant, _ = _plant(params)
    kp, kd = resolve_gains(params, NAMES)
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        i = NAMES.index(actuator.joint().name())
        gains = actuator.get_controller_gains()
        assert (gains.p, gains.d) == (kp[i], kd[i])


def test_plain_gravity_compensation_equals_joint_rows_of_gravity_forces():
    plant, model = _plant()
    core = _core(plant, "plain")
    q = _standing_q(plant, model, tweak=0.3)
    u = core.calc(q)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    tau_g = plant.CalcGravityGeneralizedForces(context)
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        row = actuator.joint().velocity_start()
        assert u[actuator.input_start()] == pytest.approx(-tau_g[row], abs=1e-9)
    assert np.max(np.abs(u)) > 1.0  # not trivially zero


@pytest.mark.parametrize("shares", [None, (1.0, 0.0), (0.3, 0.7)])
def test_contact_gravity_compensation_is_a_static_equilibrium(shares):
    plant, model = _plant()
    core = _core(plant, "contact")
    q = _standing_q(plant, model, tweak=0.05)
    u = core.calc(q, shares)
    # Recompute independently: the feet wrenches from the core, everything else from the plant.
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    tau_g = plant.CalcGravityGeneralizedForces(context)
    core.plant.SetPositions(core.context, q)
    s = np.full(2, 0.5) if shares is None else np.asarray(shares)
    wrenches = core.foot_wrenches(tau_g, s)
    residual = tau_g + plant.MakeActuationMatrix() @ u
    for J, w in zip(core.foot_jacobians(), wrenches, strict=True):
        residual += J.T @ w
    assert np.max(np.abs(residual)) < 1e-6  # M * 0 = tau_g + B u + sum J^T w
    weight = plant.CalcTotalMass(context) * 9.81
    assert sum(w[5] for w in wrenches) == pytest.approx(weight, rel=1e-6)  # feet carry m g
    if shares == (1.0, 0.0):
        assert np.allclose(wrenches[1], 0.0)  # all on the left foot
    # Not the plain answer: the legs carry the body.
    plain = _core(plant, "plain").calc(q)
    knee = NAMES.index("L_Knee_Joint")
    assert abs(u[knee] - plain[knee]) > 20.0


@pytest.mark.parametrize("shares", [(1.0, 0.0), (0.3, 0.7)])
def test_inertial_feedforward_matches_inverse_dynamics_of_a_translating_body(shares):
    """With com_acceleration a, B u + sum J^T w must equal the inverse dynamics
    M vdot - tau_g of the whole body translating at a (v = 0, vdot = base linear a only),
    and the feet carry m (a - g): checked against Drake's CalcInverseDynamics."""
    plant, model = _plant()
    core = _core(plant, "contact")
    q = _standing_q(plant, model, tweak=0.05)
    a = np.array([0.4, -0.6, 0.2])  # [m/s^2]
    u = core.calc(q, shares, a)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    vdot = np.zeros(plant.num_velocities())
    vdot[3:6] = a  # floating base: [angular, linear] velocity in world
    tau_id = plant.CalcInverseDynamics(context, vdot, MultibodyForces(plant))  # M vdot (v = 0)
    tau_g = plant.CalcGravityGeneralizedForces(context)
    # The wrenches the core balanced: its tau_g with the inertial field g - a.
    core.plant.SetPositions(core.context, q)
    mass = plant.CalcTotalMass(context)
    world = plant.world_frame()
    j_com = plant.CalcJacobianCenterOfMassTranslationalVelocity(
        context, JacobianWrtVariable.kV, world, world
    )
    tau_eff = tau_g - mass * j_com.T @ a
    wrenches = core.foot_wrenches(tau_eff, np.asarray(shares))
    generalized = plant.MakeActuationMatrix() @ u
    for J, w in zip(core.foot_jacobians(), wrenches, strict=True):
        generalized += J.T @ w
    np.testing.assert_allclose(tau_g + generalized, tau_id, atol=1e-6)  # M vdot = tau_g + ...
    total_force = sum(w[3:6] for w in wrenches)
    np.testing.assert_allclose(total_force, mass * (a + [0.0, 0.0, 9.81]), rtol=1e-9)
    # and it differs from the static compensation by the inertial torques
    assert np.max(np.abs(u - core.calc(q, shares))) > 5.0


def test_gravity_compensation_system_matches_core():
    plant, model = _plant()
    system = GravityCompensation(
        plant=plant,
        mode="contact",
        base_body_name=models.PELVIS_BODY,
        foot_body_names=(models.LEFT_FOOT_BODY, models.RIGHT_FOOT_BODY),
        sole_centre_in_foot=(SOLE_CENTRE_IN_FOOT, SOLE_CENTRE_IN_FOOT),
    )
    context = system.CreateDefaultContext()
    q = _standing_q(plant, model, tweak=0.02)
    x = np.concatenate([q, np.zeros(plant.num_velocities())])
    system.GetInputPort("state").FixValue(context, x)
    expected = _core(plant, "contact").calc(q)
    np.testing.assert_allclose(system.GetOutputPort("actuation").Eval(context), expected)
    system.GetInputPort("support_shares").FixValue(context, [1.0, 0.0])
    expected = _core(plant, "contact").calc(q, (1.0, 0.0))
    np.testing.assert_allclose(system.GetOutputPort("actuation").Eval(context), expected)
    system.GetInputPort("com_acceleration").FixValue(context, [0.3, -0.5, 0.0])
    expected = _core(plant, "contact").calc(q, (1.0, 0.0), np.array([0.3, -0.5, 0.0]))
    np.testing.assert_allclose(system.GetOutputPort("actuation").Eval(context), expected)


@pytest.mark.parametrize("shares", [(1.0, 0.0), (0.3, 0.7)])
def test_joint_acceleration_feedforward_matches_inverse_dynamics(shares):
    """With joint accelerations qdd (and a CoM acceleration a), B u + sum J^T w equals Drake's
    inverse dynamics M vdot - tau_g with vdot = [0, a, qdd] (v = 0)."""
    plant, model = _plant()
    core = _core(plant, "contact")
    q = _standing_q(plant, model, tweak=0.05)
    a = np.array([0.3, -0.2, 0.1])  # [m/s^2]
    qdd = np.zeros(plant.num_actuators())
    for name, value in (("R_HipPitch_Joint", -12.0), ("R_Knee_Joint", 20.0)):
        qdd[NAMES.index(name)] = value  # [rad/s^2]
    u = core.calc(q, shares, a, qdd)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    vdot = plant.MakeActuationMatrix() @ qdd
    vdot[3:6] = a
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    tau_id = plant.CalcInverseDynamics(context, vdot, forces)  # M vdot - tau_g (v = 0)
    core.plant.SetPositions(core.context, q)
    wrenches = core.foot_wrenches(-tau_id, np.asarray(shares))
    generalized = plant.MakeActuationMatrix() @ u
    for J, w in zip(core.foot_jacobians(), wrenches, strict=True):
        generalized += J.T @ w
    np.testing.assert_allclose(generalized, tau_id, atol=1e-6)
    # the swing hip carries the leg's inertia: more than the CoM term alone
    hip = NAMES.index("R_HipPitch_Joint")
    assert abs(u[hip] - core.calc(q, shares, a)[hip]) > 5.0
    # zero accelerations are the CoM term exactly
    np.testing.assert_allclose(core.calc(q, shares, a, np.zeros_like(qdd)), core.calc(q, shares, a))


def _gait(ssp: bool, left_support: bool = True, k: int = 1):
    from systems.gait_phase import LEFT, RIGHT, GaitPhase

    return GaitPhase(
        is_ssp=ssp,
        ssp_index=k,
        time_in_phase=0.0,
        ssp_time=0.6,
        support_foot=np.zeros(2),
        reference_landing=np.zeros(2),
        support_side=LEFT if left_support else RIGHT,
    ).to_vector()


def test_desired_acceleration_is_the_swing_legs_second_difference():
    """A quadratic q(t) = q0 + c t^2 on the swing leg gives 2 c there after 2 m ticks; a
    half-rate ripple cancels; the support leg and a DSP give 0."""
    from systems.desired_acceleration import DesiredAcceleration

    n, dt, m = 4, 0.002, 4
    sys = DesiredAcceleration(n=n, left_leg=[0, 1], right_leg=[2, 3], period=dt, span=m)
    simulator = Simulator(sys)  # the update is periodic (every dt from t = 0)
    context = simulator.get_mutable_context()
    c = np.array([1.0, -2.0, 3.0, 4.0])  # [rad/s^2] / 2
    out = []
    for k in range(3 * m):
        t = k * dt
        ripple = 1e-4 * (-1.0) ** k  # [rad] the IK's half-rate ripple
        q = 0.1 + c * t * t + ripple
        sys.get_input_port(0).FixValue(context, np.concatenate([q, np.zeros(n)]))
        sys.get_input_port(1).FixValue(context, _gait(True, left_support=True))
        simulator.AdvanceTo(t + 0.5 * dt)  # the update at t reads these inputs
        out.append(sys.get_output_port(0).Eval(context).copy())
    np.testing.assert_allclose(out[2 * m - 1], 0.0)  # not yet 2 m ticks of history
    np.testing.assert_allclose(out[-1], [0.0, 0.0, 2 * c[2], 2 * c[3]], rtol=1e-6)
    sys.get_input_port(1).FixValue(context, _gait(False))
    simulator.AdvanceTo(3 * m * dt + 0.5 * dt)
    np.testing.assert_allclose(sys.get_output_port(0).Eval(context), 0.0)  # DSP


def test_the_acceleration_span_is_the_same_time_at_every_rate():
    from systems.desired_acceleration import span_ticks

    # 8 ms: 4 ticks at 2 ms, 8 at 1 ms, 16 at 0.5 ms; always even (the IK's half-rate ripple
    # cancels) and at least 2
    assert [span_ticks(0.008, dt) for dt in (0.002, 0.001, 0.0005)] == [4, 8, 16]
    assert span_ticks(0.006, 0.002) == 4 and span_ticks(0.001, 0.002) == 2
