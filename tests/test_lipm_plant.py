"""LIPM plant: closed-form LIPM solution, CP eq. (2), ZMP clipping, impulse F dt."""

import math

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from systems.lipm_plant import LipmParams, LipmPlant, clip_to_polygon, lipm_closed_form

POLY = np.array([-0.12, 0.18, 0.05, 0.19])  # a left-foot sole box


def make_sim(*, params, zmp, force=(0.0, 0.0, 0.0), poly=POLY, com0=(0.0, 0.12), v0=(0.0, 0.0)):
    plant = LipmPlant(params=params)
    ctx = plant.CreateDefaultContext()
    plant.GetInputPort("zmp_command").FixValue(ctx, np.asarray(zmp, float))
    plant.GetInputPort("external_force").FixValue(ctx, np.asarray(force, float))
    plant.GetInputPort("support_polygon").FixValue(ctx, np.asarray(poly, float))
    plant.set_initial_state(ctx, com=com0, com_velocity=v0)
    sim = Simulator(plant, ctx)
    sim.get_mutable_integrator().set_target_accuracy(1e-10)
    return plant, sim


def test_matches_closed_form_for_constant_zmp_and_cp_obeys_eq2():
    params = LipmParams()
    w = params.omega
    zmp, c0, v0 = np.array([0.05, 0.10]), np.array([0.02, 0.12]), np.array([-0.1, 0.05])
    plant, sim = make_sim(params=params, zmp=zmp, com0=c0, v0=v0)
    ctx = sim.get_context()
    for t in (0.1, 0.3, 0.6):
        sim.AdvanceTo(t)
        com, vel = lipm_closed_form(com0=c0, com_velocity0=v0, zmp=zmp, omega=w, time=t)
        np.testing.assert_allclose(plant.GetOutputPort("com").Eval(ctx), com, atol=1e-7)
        np.testing.assert_allclose(plant.GetOutputPort("com_velocity").Eval(ctx), vel, atol=1e-7)
        # eq. (2) with constant p: xi(t) = p + (xi0 - p) e^{wt}
        xi = zmp + (c0 + v0 / w - zmp) * math.exp(w * t)
        np.testing.assert_allclose(plant.GetOutputPort("capture_point").Eval(ctx), xi, atol=1e-7)
    assert w == pytest.approx(math.sqrt(9.81 / 0.90))


def test_zmp_is_clipped_to_support_polygon():
    params = LipmParams()
    command = np.array([0.4, -0.2])  # far outside the sole box
    plant, sim = make_sim(params=params, zmp=command)
    ctx = sim.get_context()
    realised = plant.GetOutputPort("zmp").Eval(ctx)
    np.testing.assert_allclose(realised, [POLY[1], POLY[2]])
    sim.AdvanceTo(0.3)
    com, _ = lipm_closed_form(
        com0=[0.0, 0.12], com_velocity0=[0.0, 0.0], zmp=realised, omega=params.omega, time=0.3
    )
    np.testing.assert_allclose(plant.GetOutputPort("com").Eval(ctx), com, atol=1e-7)
    np.testing.assert_allclose(clip_to_polygon([0.0, 0.1], POLY), [0.0, 0.1])  # inside: as is


def test_external_force_changes_momentum_by_f_dt():
    # ZMP command = CoM (inside a wide polygon) removes the pendulum term: m dv = F dt exactly.
    params = LipmParams()
    builder = DiagramBuilder()
    plant = builder.AddSystem(LipmPlant(params=params))
    poly = builder.AddSystem(ConstantVectorSource(np.array([-5.0, 5.0, -5.0, 5.0])))
    builder.Connect(poly.get_output_port(), plant.GetInputPort("support_polygon"))
    builder.Connect(plant.GetOutputPort("com"), plant.GetInputPort("zmp_command"))
    builder.ExportInput(plant.GetInputPort("external_force"), "external_force")
    diagram = builder.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    force_port = diagram.GetInputPort("external_force")
    force = np.array([-225.0, 40.0, 500.0])  # z is ignored
    force_port.FixValue(ctx, np.zeros(3))
    sim.AdvanceTo(0.1)
    force_port.FixValue(ctx, force)
    sim.AdvanceTo(0.3)
    force_port.FixValue(ctx, np.zeros(3))
    sim.AdvanceTo(0.5)
    v = plant.GetOutputPort("com_velocity").Eval(diagram.GetSubsystemContext(plant, ctx))
    np.testing.assert_allclose(params.mass * v, force[:2] * 0.2, rtol=1e-9)


def test_constant_force_equals_shifted_zmp():
    # A constant force f is a ZMP shift of -f / (m w^2) in eq. (1).
    params = LipmParams()
    w2 = params.omega**2
    force = np.array([30.0, -20.0, 0.0])
    zmp = np.array([0.0, 0.12])
    plant, sim = make_sim(params=params, zmp=zmp, force=force, com0=(0.01, 0.12))
    sim.AdvanceTo(0.4)
    com, _ = lipm_closed_form(
        com0=[0.01, 0.12],
        com_velocity0=[0.0, 0.0],
        zmp=zmp - force[:2] / (params.mass * w2),
        omega=params.omega,
        time=0.4,
    )
    np.testing.assert_allclose(plant.GetOutputPort("com").Eval(sim.get_context()), com, atol=1e-7)


def test_bad_inputs_raise_with_names():
    with pytest.raises(ValueError, match="lipm.com_height"):
        LipmParams(com_height=0.0).validate()
    with pytest.raises(ValueError, match="support_polygon"):
        clip_to_polygon([0.0, 0.0], [0.1, -0.1, 0.0, 0.1])
    plant, sim = make_sim(params=LipmParams(), zmp=[0.0, 0.1], force=[np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="external_force"):
        sim.AdvanceTo(0.01)


def test_params_load_from_yaml():
    params = yaml_load_typed(data="{mass: 50.0, com_height: 0.8}", schema=LipmParams)
    assert params.mass == 50.0 and params.omega == pytest.approx(math.sqrt(9.81 / 0.8))
