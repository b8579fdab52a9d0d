"""Capture-point (CP) helpers of the linear inverted pendulum (LIPM), paper Sec. II.

Symbols follow the paper: c = CoM, p = ZMP, xi = CP, omega = sqrt(g / c_z) with c_z the CoM
height above the ground (eq. 1), xi = c + c_dot / omega, CP-ZMP dynamics
xi_dot = omega (xi - p) (eq. 2), CP at the end of the step (eq. 3) and its discretisation with a
piecewise-constant ZMP (eq. 4). Pure numpy: every function works per axis or on arrays of
(x, y) rows.
"""

import math

import numpy as np

from systems.validation import require_finite, require_positive

GRAVITY = 9.81  # m/s^2, the project's convention


def natural_frequency(com_height: float, *, gravity: float = GRAVITY) -> float:
    """omega = sqrt(g / c_z) [1/s] (eq. 1); ``com_height`` c_z [m] above the ground."""
    require_positive("com_height", com_height, unit="m")
    require_positive("gravity", gravity, unit="m/s^2")
    return math.sqrt(gravity / com_height)


def capture_point(com, com_velocity, omega: float) -> np.ndarray:
    """xi = c + c_dot / omega [m]."""
    return np.asarray(com, dtype=float) + np.asarray(com_velocity, dtype=float) / omega


def com_velocity_from_cp(com, cp, omega: float) -> np.ndarray:
    """c_dot = omega (xi - c) [m/s]: the CoM converges to the CP (first-order dynamics)."""
    return omega * (np.asarray(cp, dtype=float) - np.asarray(com, dtype=float))


def cp_end_of_step(cp, zmp, omega: float, time_left) -> np.ndarray:
    """Eq. (3): xi_T = (xi - p) e^{omega (T - t)} + p, constant ZMP p; ``time_left`` = T - t."""
    cp = np.asarray(cp, dtype=float)
    zmp = np.asarray(zmp, dtype=float)
    return (cp - zmp) * np.exp(omega * np.asarray(time_left, dtype=float)) + zmp


def cp_discretisation(omega: float, sample_time: float) -> tuple[float, float]:
    """Eq. (4): xi_{k+1} = A xi_k + B p_k with A = e^{omega Ts}, B = 1 - e^{omega Ts}."""
    require_positive("omega", omega, unit="1/s")
    require_positive("sample_time", sample_time, unit="s")
    a = math.exp(omega * sample_time)
    return a, 1.0 - a


def cp_prediction_matrices(omega: float, sample_time: float, n: int) -> tuple[np.ndarray, ...]:
    """Stacked eq. (4): [xi_1 .. xi_N] = Phi xi_0 + Gamma [p_0 .. p_{N-1}].

    Returns (Phi (N,), Gamma (N, N) lower triangular) with Gamma[k, i] = A^(k-i) B for i <= k.
    """
    a, b = cp_discretisation(omega, sample_time)
    powers = a ** np.arange(n + 1)
    phi = powers[1:]
    k = np.arange(n)[:, None]
    i = np.arange(n)[None, :]
    gamma = np.where(i <= k, powers[np.clip(k - i, 0, n)] * b, 0.0)
    return phi, gamma


def cp_linear_zmp_segment_start(
    cp_end, zmp_start, zmp_end, omega: float, duration: float
) -> np.ndarray:
    """CP at the start of a segment of ZMP moving linearly from zmp_start to zmp_end.

    Closed-form backward solution of eq. (2) with p(t) = p_a + s t, s = (p_b - p_a) / T:
    xi(t) = p(t) + s / omega + (xi_T - p_b - s / omega) e^{omega (t - T)}.
    """
    pa = np.asarray(zmp_start, dtype=float)
    pb = np.asarray(zmp_end, dtype=float)
    slope = (pb - pa) / duration if duration > 0.0 else np.zeros_like(pa)
    offset = slope / omega
    return (
        pa + offset + (np.asarray(cp_end, dtype=float) - pb - offset) * math.exp(-omega * duration)
    )


def integrate_com_linear_cp(com, cp_start, cp_end, omega: float, dt: float) -> np.ndarray:
    """Exact solution of c_dot = omega (xi - c) over ``dt`` when xi moves linearly.

    With xi(t) = xi_0 + a t, a = (xi_1 - xi_0) / dt:
    c(dt) = xi_1 - a / omega + (c_0 - xi_0 + a / omega) e^{-omega dt}.
    """
    require_finite("com", com)
    c0 = np.asarray(com, dtype=float)
    if dt <= 0.0:
        return c0.copy()
    if c0.shape == (2,) and np.shape(cp_start) == (2,) and np.shape(cp_end) == (2,):
        # every tick: the same operations on Python floats (numpy's per-call cost is larger)
        decay = math.exp(-omega * dt)
        out = []
        for c, a, b in zip(c0.tolist(), list(cp_start), list(cp_end), strict=True):
            rate = (float(b) - float(a)) / dt
            out.append(float(b) - rate / omega + (c - float(a) + rate / omega) * decay)
        return np.array(out)
    x0 = np.asarray(cp_start, dtype=float)
    x1 = np.asarray(cp_end, dtype=float)
    rate = (x1 - x0) / dt
    return x1 - rate / omega + (c0 - x0 + rate / omega) * math.exp(-omega * dt)


def cp_distance_outside(cp, polygon) -> float:
    """Distance [m] of the CP outside the box (x_min, x_max, y_min, y_max); 0 inside."""
    dx = max(polygon[0] - cp[0], 0.0, cp[0] - polygon[1])
    dy = max(polygon[2] - cp[1], 0.0, cp[1] - polygon[3])
    return float(np.hypot(dx, dy))
