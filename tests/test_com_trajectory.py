"""Desired-CoM integrator (systems/com_trajectory.py): closed forms and the pull's stability."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from systems.capture_point import natural_frequency
from systems.com_trajectory import (
    ComTrajectory,
    ComTrajectoryCore,
    ComTrajectoryParams,
    expm,
    lipm_closed_form,
)

DT = 0.0005  # [s] the 2 kHz control period


def test_expm_matches_rotation_and_diagonal():
    theta = 0.7
    r = expm(np.array([[0.0, -theta], [theta, 0.0]]))
    np.testing.assert_allclose(
        r, [[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]], atol=1e-12
    )
    np.testing.assert_allclose(
        expm(np.diag([3.0, -2.0])), np.diag([math.exp(3.0), math.exp(-2.0)]), rtol=1e-12
    )


def test_no_pull_equals_lipm_closed_form_for_constant_zmp():
    params = ComTrajectoryParams(cp_pull_gain=0.0, com_pull_gain=0.0)
    core = ComTrajectoryCore(params=params, com_height=0.9, control_period=DT)
    xi0, c0, p0 = np.array([0.03, -0.05]), np.array([0.01, 0.02]), np.array([-0.02, 0.1])
    s = np.concatenate([xi0, c0])
    n = 1200  # 0.6 s at 2 kHz
    for _ in range(n):
        # the measured inputs must not matter without pulls
        s = core.step(s, p0, capture_point=[5.0, 5.0], com=[9.0, 9.0, 1.0])
    xi, c = lipm_closed_form(xi0, c0, p0, core.omega, n * DT)
    np.testing.assert_allclose(s[:2], xi, atol=1e-10)
    np.testing.assert_allclose(s[2:], c, atol=1e-10)
    # and eq. (1): c_ddot = omega^2 (c - p), checked by finite differences of the closed form
    h = 1e-4
    t = 0.3
    cm, cc, cp = (lipm_closed_form(xi0, c0, p0, core.omega, tt)[1] for tt in (t - h, t, t + h))
    np.testing.assert_allclose((cp - 2 * cc + cm) / h**2, core.omega**2 * (cc - p0), rtol=1e-5)
    # the output for the inertial feed-forward is that acceleration of the integrated c_des:
    # the change of its LIPM velocity over one step of the exact discretisation
    s1 = core.step(s, p0, capture_point=[5.0, 5.0], com=[9.0, 9.0, 1.0])
    dv = (core.com_velocity(s1) - core.com_velocity(s)) / DT
    a_mid = 0.5 * (core.com_acceleration(s, p0) + core.com_acceleration(s1, p0))
    np.testing.assert_allclose(dv, a_mid, rtol=1e-6)


@pytest.mark.parametrize("gain_factor, stable", [(2.0, True), (0.5, False)])
def test_cp_pull_stabilises_only_above_omega(gain_factor, stable):
    omega = natural_frequency(0.9)
    params = ComTrajectoryParams(cp_pull_gain=gain_factor * omega, com_pull_gain=0.0)
    core = ComTrajectoryCore(params=params, com_height=0.9, control_period=DT)
    p0, xi_m = np.array([0.0, 0.0]), np.array([0.02, -0.01])
    k = params.cp_pull_gain
    fixed = (k * xi_m - omega * p0) / (k - omega)  # 0 = w (xi - p) - k (xi - xi_m)
    s = np.array([0.05, 0.03, 0.0, 0.0])
    for _ in range(12000):  # 6 s
        s = core.step(s, p0, xi_m, [0.0, 0.0, 0.9])
    err = np.abs(s[:2] - fixed)
    if stable:
        assert np.all(err < 1e-6)
        np.testing.assert_allclose(s[2:], fixed, atol=1e-4)  # the CoM converges to the CP
    else:
        assert np.all(err > 0.05)  # e^{(w - k) t} growth


def test_system_matches_core_and_starts_from_measurement():
    params = ComTrajectoryParams(cp_pull_gain=7.0, com_pull_gain=1.0)
    builder = DiagramBuilder()
    sys = builder.AddSystem(ComTrajectory(params=params, com_height=0.9, control_period=DT))
    zmp = builder.AddSystem(ConstantVectorSource([0.01, -0.02]))
    cp = builder.AddSystem(ConstantVectorSource([0.03, 0.04]))
    com = builder.AddSystem(ConstantVectorSource([0.02, 0.01, 0.9]))
    builder.Connect(zmp.get_output_port(), sys.GetInputPort("desired_zmp"))
    builder.Connect(cp.get_output_port(), sys.GetInputPort("capture_point"))
    builder.Connect(com.get_output_port(), sys.GetInputPort("com"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.Initialize()
    ctx = sys.GetMyContextFromRoot(simulator.get_context())
    np.testing.assert_allclose(sys.GetOutputPort("cp_desired").Eval(ctx), [0.03, 0.04])
    np.testing.assert_allclose(sys.GetOutputPort("com_desired").Eval(ctx), [0.02, 0.01, 0.9])
    simulator.AdvanceTo(0.1)
    core = ComTrajectoryCore(params=params, com_height=0.9, control_period=DT)
    s = core.initial_state([0.03, 0.04], [0.02, 0.01, 0.9])
    for _ in range(200):
        s = core.step(s, [0.01, -0.02], [0.03, 0.04], [0.02, 0.01, 0.9])
    np.testing.assert_allclose(sys.GetOutputPort("cp_desired").Eval(ctx), s[:2], atol=1e-12)
    np.testing.assert_allclose(sys.GetOutputPort("com_desired").Eval(ctx)[:2], s[2:], atol=1e-12)
    v = sys.GetOutputPort("com_velocity_desired").Eval(ctx)
    np.testing.assert_allclose(v[:2], core.omega * (s[:2] - s[2:]), atol=1e-12)


def test_bad_parameters_name_the_field():
    with pytest.raises(ValueError, match="com_trajectory.cp_pull_gain"):
        ComTrajectoryParams(cp_pull_gain=-1.0).validate()
    for name, value in (("com_height", -0.9), ("control_period", 0.0)):
        with pytest.raises(ValueError, match=f"com_trajectory {name}"):
            ComTrajectoryCore(params=ComTrajectoryParams(), **{name: value})


def test_nan_input_is_refused():
    core = ComTrajectoryCore(params=ComTrajectoryParams())
    with pytest.raises(ValueError, match="desired_zmp"):
        core.step(np.zeros(4), [math.nan, 0.0], [0.0, 0.0], [0.0, 0.0, 0.9])
