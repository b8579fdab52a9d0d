"""Capture-point helpers: eq. (3) and (4) against the continuous CP dynamics of eq. (2)."""

import math

import numpy as np
import pytest

from systems.capture_point import (
    capture_point,
    com_velocity_from_cp,
    cp_discretisation,
    cp_end_of_step,
    cp_linear_zmp_segment_start,
    cp_prediction_matrices,
    integrate_com_linear_cp,
    natural_frequency,
)

OMEGA = natural_frequency(0.89)


def rk4(f, x, t0, t1, steps=2000):
    h = (t1 - t0) / steps
    t = t0
    for _ in range(steps):
        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += h
    return x


def test_natural_frequency_and_cp():
    assert OMEGA == pytest.approx(math.sqrt(9.81 / 0.89))
    c, v = np.array([0.1, -0.2]), np.array([0.3, 0.05])
    xi = capture_point(c, v, OMEGA)
    np.testing.assert_allclose(com_velocity_from_cp(c, xi, OMEGA), v)
    with pytest.raises(ValueError, match="com_height"):
        natural_frequency(-0.5)


def test_eq4_matches_continuous_solution():
    """xi_{k+1} = A xi_k + B p_k equals RK4 of xi_dot = w (xi - p) over Ts, and eq. (3)."""
    ts = 0.02
    a, b = cp_discretisation(OMEGA, ts)
    rng = np.random.default_rng(0)
    zmp = rng.uniform(-0.1, 0.1, 30)
    xi = 0.05
    for p in zmp:
        xi_cont = rk4(lambda t, x, p=p: OMEGA * (x - p), xi, 0.0, ts, steps=50)
        xi_next = a * xi + b * p
        assert xi_next == pytest.approx(xi_cont, abs=1e-10)
        assert xi_next == pytest.approx(cp_end_of_step(xi, p, OMEGA, ts), abs=1e-12)
        xi = xi_next
    phi, gamma = cp_prediction_matrices(OMEGA, ts, len(zmp))
    stacked = phi * 0.05 + gamma @ zmp
    assert stacked[-1] == pytest.approx(xi, abs=1e-10)


def test_linear_zmp_segment_closed_form():
    """Backward closed form of eq. (2) for a linearly moving ZMP equals forward RK4."""
    pa, pb, dur, xi_end = 0.0, 0.245, 0.3, 0.2
    xi0 = cp_linear_zmp_segment_start(xi_end, pa, pb, OMEGA, dur)

    def f(t, x):
        return OMEGA * (x - (pa + (pb - pa) * t / dur))

    assert rk4(f, xi0, 0.0, dur) == pytest.approx(xi_end, abs=1e-9)


def test_com_integration_matches_rk4():
    xi0, xi1, dt, c0 = 0.02, 0.08, 0.05, -0.01

    def f(t, c):
        return OMEGA * (xi0 + (xi1 - xi0) * t / dt - c)

    assert integrate_com_linear_cp(c0, xi0, xi1, OMEGA, dt) == pytest.approx(
        rk4(f, c0, 0.0, dt), abs=1e-10
    )
