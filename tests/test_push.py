"""Push: paper direction convention, timing forms, validation, and momentum delivered."""

import math

import numpy as np
import pytest
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

import models
from systems.push import PelvisPush, Push, PushForce, total_force


@pytest.mark.parametrize(
    "theta, expected",
    [(90.0, [1, 0, 0]), (270.0, [-1, 0, 0]), (0.0, [0, -1, 0]), (180.0, [0, 1, 0])],
)
def test_direction_follows_paper_convention(theta, expected):
    # "force in 90 deg indicates the push from back to front (+x axis)"; Fy = -F cos(theta).
    push = Push(magnitude=10.0, direction_deg=theta, duration=0.2, start_time=0.0)
    np.testing.assert_allclose(push.force(0.1), 10.0 * np.array(expected), atol=1e-12)


def test_force_window_and_impulse():
    push = Push(magnitude=75.0, direction_deg=30.0, duration=0.2, start_time=1.0)
    assert np.all(push.force(0.999) == 0.0) and np.all(push.force(1.2) == 0.0)
    assert np.linalg.norm(push.force(1.0)) == pytest.approx(75.0)
    # Riemann sum of |F| over a fine grid equals F * duration.
    dt = 1e-5
    ts = np.arange(0.0, 2.0, dt)
    integral = sum(np.linalg.norm(push.force(t)) for t in ts) * dt
    assert integral == pytest.approx(push.impulse(), rel=1e-3)
    assert push.impulse() == pytest.approx(15.0)


def test_resolved_from_ssp_fraction():
    # SSP k starts at t_init + (k - 1) * 0.9 s; 70 % of 0.6 s left -> 0.18 s into the SSP.
    push = Push(magnitude=225.0, direction_deg=270.0, duration=0.2, ssp_index=5, fraction_left=0.7)
    resolved = push.resolved(lambda k: 2.0 + 0.9 * (k - 1), 0.6)
    assert resolved.start_time == pytest.approx(2.0 + 3.6 + 0.3 * 0.6)
    assert resolved.ssp_index is None and resolved.fraction_left is None
    assert push.start_time is None  # the original is untouched
    with pytest.raises(ValueError, match="resolved"):
        push.force(1.0)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"magnitude": float("nan"), "start_time": 1.0}, "magnitude"),
        ({"magnitude": -1.0, "start_time": 1.0}, "magnitude"),
        ({"magnitude": 1.0, "duration": -0.1, "start_time": 1.0}, "duration"),
        ({"magnitude": 1.0, "duration": 0.0, "start_time": 1.0}, "duration"),
        ({"magnitude": 1.0}, "exactly one timing form"),
        ({"magnitude": 1.0, "start_time": 1.0, "ssp_index": 2, "fraction_left": 0.5}, "exactly"),
        ({"magnitude": 1.0, "ssp_index": 2}, "together"),
        ({"magnitude": 1.0, "ssp_index": 0, "fraction_left": 0.5}, "ssp_index"),
        ({"magnitude": 1.0, "ssp_index": 2, "fraction_left": 1.5}, "fraction_left"),
        ({"magnitude": 1.0, "start_time": -1.0}, "start_time"),
    ],
)
def test_bad_push_refused_by_name(kwargs, field):
    with pytest.raises(ValueError, match=field):
        Push(**kwargs).validate()


def test_push_force_sums_several_pushes():
    a = Push(magnitude=10.0, direction_deg=90.0, duration=1.0, start_time=0.0)
    b = Push(magnitude=5.0, direction_deg=0.0, duration=0.5, start_time=0.25)
    system = PushForce(pushes=[a, b])
    context = system.CreateDefaultContext()
    for t, expected in [(0.1, [10, 0, 0]), (0.5, [10, -5, 0]), (0.9, [10, 0, 0]), (1.1, [0, 0, 0])]:
        context.SetTime(t)
        np.testing.assert_allclose(system.get_output_port().Eval(context), expected, atol=1e-12)
    with pytest.raises(ValueError, match="resolve"):
        PushForce(pushes=[Push(magnitude=1.0, ssp_index=1, fraction_left=0.5)])


def test_pushes_are_a_context_parameter_set_per_context():
    default = Push(magnitude=10.0, direction_deg=90.0, duration=0.2, start_time=0.0)
    system = PushForce(pushes=[default])
    context = system.CreateDefaultContext()
    context.SetTime(0.1)
    port = system.get_output_port()
    np.testing.assert_allclose(port.Eval(context), [10.0, 0.0, 0.0], atol=1e-12)
    branch = context.Clone()
    other = Push(magnitude=4.0, direction_deg=0.0, duration=0.3, start_time=0.05)
    system.set_pushes(branch, [other])
    # the clone's force follows its own parameter (the cached output went out of date) ...
    np.testing.assert_allclose(port.Eval(branch), [0.0, -4.0, 0.0], atol=1e-12)
    assert system.get_pushes(branch) == [other]
    # ... and the original context and the default keep the constructor's push
    np.testing.assert_allclose(port.Eval(context), [10.0, 0.0, 0.0], atol=1e-12)
    assert system.get_pushes(system.CreateDefaultContext()) == [default] == system.pushes
    system.set_pushes(branch, [])
    np.testing.assert_allclose(port.Eval(branch), np.zeros(3))
    with pytest.raises(ValueError, match=r"pushes\[0\].*resolve"):
        system.set_pushes(branch, [Push(magnitude=1.0, ssp_index=1, fraction_left=0.5)])
    with pytest.raises(ValueError, match=r"pushes\[1\]\.duration"):
        system.set_pushes(branch, [other, Push(magnitude=1.0, duration=0.0, start_time=0.0)])


def _free_floating_tocabi(pushes):
    """TOCABI with gravity off and no ground, pushed on the pelvis; joints unactuated."""
    builder = DiagramBuilder()
    config = MultibodyPlantConfig(time_step=5e-4, discrete_contact_approximation="sap")
    plant, _ = AddMultibodyPlant(config, builder)
    model = models.add_tocabi(plant)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.Finalize()
    push = builder.AddSystem(PelvisPush(plant=plant, pushes=pushes, model_instance=model))
    builder.Connect(
        push.GetOutputPort("spatial_force"), plant.get_applied_spatial_force_input_port()
    )
    diagram = builder.Build()
    return diagram, plant, model


def test_pelvis_push_delivers_impulse_to_free_floating_robot():
    pushes = [
        Push(magnitude=75.0, direction_deg=270.0, duration=0.2, start_time=0.05),
        Push(magnitude=40.0, direction_deg=30.0, duration=0.1, start_time=0.1),
    ]
    diagram, plant, model = _free_floating_tocabi(pushes)
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(root)
    plant.get_actuation_input_port(model).FixValue(plant_context, np.zeros(33))
    for name, value in models.walking_ready_joint_positions().items():
        plant.GetJointByName(name, model).set_angle(plant_context, value)
    mass = plant.CalcTotalMass(plant_context)
    p0 = mass * plant.CalcCenterOfMassTranslationalVelocityInWorld(plant_context)
    simulator.AdvanceTo(0.4)
    p1 = mass * plant.CalcCenterOfMassTranslationalVelocityInWorld(plant_context)
    expected = sum(p.impulse() * p.direction() for p in pushes)
    assert np.linalg.norm(expected) > 10.0
    error = np.linalg.norm(p1 - p0 - expected) / np.linalg.norm(expected)
    print(f"momentum change {p1 - p0} N s, impulse {expected} N s, relative error {error:.2e}")
    assert error <= 0.02
    # The direction too: the change of momentum is parallel to the summed impulse.
    cos = np.dot(p1 - p0, expected) / (np.linalg.norm(p1 - p0) * np.linalg.norm(expected))
    assert cos > math.cos(math.radians(1.0))


def test_pelvis_push_output_is_on_the_pelvis():
    push = Push(magnitude=20.0, direction_deg=90.0, duration=0.2, start_time=0.0)
    diagram, plant, model = _free_floating_tocabi([push])
    system = PelvisPush(plant=plant, pushes=[push], model_instance=model)
    context = system.CreateDefaultContext()
    context.SetTime(0.1)
    (applied,) = system.GetOutputPort("spatial_force").Eval(context)
    assert applied.body_index == plant.GetBodyByName(models.PELVIS_BODY).index()
    np.testing.assert_allclose(applied.F_Bq_W.translational(), [20.0, 0, 0], atol=1e-12)
    force = system.GetOutputPort("force").Eval(context)
    np.testing.assert_allclose(force, total_force([push], 0.1))
    pulled = Push(magnitude=30.0, direction_deg=180.0, duration=0.2, start_time=0.0)
    system.set_pushes(context, [pulled])  # the parameter, not a rebuilt system
    (applied,) = system.GetOutputPort("spatial_force").Eval(context)
    np.testing.assert_allclose(applied.F_Bq_W.translational(), [0, 30.0, 0], atol=1e-12)
