"""ZMP controller: ZMP split, ankle-torque admittance, foot-force-difference control."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.zmp_controller import (
    ZmpController,
    ZmpControllerCore,
    ZmpControllerParams,
    combined_cop,
    distribution_ratio,
    leaky_integrator_step,
    split_zmp,
)

M, G = 95.6, 9.81
LEFT, RIGHT = np.array([0.01, 0.1225]), np.array([-0.02, -0.1225])
FEET = np.concatenate([LEFT, RIGHT])
DSP = np.array([0.0, 4, 0.1, 0.6, 0.0, 0.1225, 0.0, -0.1225, -1.0, 0.0, 0.0])  # DSP after SSP 4
SSP_LEFT = np.array(
    [1.0, 5, 0.2, 0.6, 0.0, 0.1225, 0.0, -0.1225, 1.0, 0.0, 0.0]
)  # SSP 5: left support
SSP_RIGHT = np.array(
    [1.0, 4, 0.2, 0.6, 0.0, -0.1225, 0.0, 0.1225, -1.0, 0.0, 0.0]
)  # SSP 4: right support
# SSP 5 of a walk with first_support: right (odd SSPs are right support)
SSP_RIGHT_ODD = np.array([1.0, 5, 0.2, 0.6, 0.0, -0.1225, 0.0, 0.1225, -1.0, 0.0, 0.0])
H = 0.1585

DT = 0.0005  # [s] the default control period of the ZMP controller


def ankle_wrench(f_z, tau_sole, f_xy=(0.0, 0.0), tau_z=0.0):
    """Wrench about the ankle point (H above the sole point) that has the given sole torques."""
    fx, fy = f_xy
    # tau_sole = tau_ankle + (-H fy, H fx)  =>  tau_ankle = tau_sole - (-H fy, H fx)
    return np.array([tau_sole[0] + H * fy, tau_sole[1] - H * fx, tau_z, fx, fy, f_z])


def test_split_forces_sum_to_mg_and_cop_is_p0_inside_the_segment():
    rng = np.random.default_rng(0)
    for _ in range(50):
        lam = rng.uniform(0.0, 1.0)
        p0 = lam * LEFT + (1 - lam) * RIGHT
        alpha = distribution_ratio(p0, LEFT, RIGHT)
        assert alpha == pytest.approx(lam, abs=1e-12)
        f_l, f_r, tau_l, tau_r = split_zmp(p0, LEFT, RIGHT, alpha, M * G)
        assert f_l + f_r == pytest.approx(M * G, abs=1e-9)
        np.testing.assert_allclose(combined_cop(LEFT, RIGHT, f_l, f_r, tau_l, tau_r), p0, atol=1e-9)
        np.testing.assert_allclose(np.r_[tau_l, tau_r], 0.0, atol=1e-9)  # on the segment


def test_split_is_exact_off_the_segment_and_for_a_lagging_alpha():
    rng = np.random.default_rng(1)
    for _ in range(50):
        p0 = np.array([rng.uniform(-0.05, 0.08), rng.uniform(-0.1, 0.1)])
        alpha = rng.uniform(0.0, 1.0)  # e.g. the filtered ratio, not P_0's own
        f_l, f_r, tau_l, tau_r = split_zmp(p0, LEFT, RIGHT, alpha, M * G)
        assert f_l == pytest.approx(alpha * M * G) and f_l + f_r == pytest.approx(M * G)
        np.testing.assert_allclose(combined_cop(LEFT, RIGHT, f_l, f_r, tau_l, tau_r), p0, atol=1e-9)
    # Projection: beyond the left foot everything is on the left, beyond the right on the right.
    assert distribution_ratio(LEFT + (LEFT - RIGHT), LEFT, RIGHT) == 1.0
    assert distribution_ratio(RIGHT - (LEFT - RIGHT), LEFT, RIGHT) == 0.0


@pytest.mark.parametrize(
    "gait, support", [(SSP_LEFT, "left"), (SSP_RIGHT, "right"), (SSP_RIGHT_ODD, "right")]
)
def test_ssp_puts_everything_on_the_support_foot(gait, support):
    core = ZmpControllerCore(params=ZmpControllerParams())
    a_s = LEFT if support == "left" else RIGHT
    p0 = a_s + np.array([0.03, -0.01])
    x = core.initial_state()  # alpha_f = 0.5: SSP ignores the filter
    alpha, f_l, f_r, tau_l, tau_r = core.desired_loads(x, p0, gait, FEET)
    f_s, f_w, tau_w = (f_l, f_r, tau_r) if support == "left" else (f_r, f_l, tau_l)
    assert alpha == (1.0 if support == "left" else 0.0)
    assert f_s == pytest.approx(M * G) and f_w == 0.0
    np.testing.assert_array_equal(tau_w, 0.0)
    np.testing.assert_allclose(combined_cop(LEFT, RIGHT, f_l, f_r, tau_l, tau_r), p0, atol=1e-9)


@pytest.mark.parametrize("gait, support", [(SSP_LEFT, "left"), (SSP_RIGHT_ODD, "right")])
def test_ssp_ankle_admittance_acts_on_the_support_foot_only(gait, support):
    """The same torque error on both ankles turns only the support foot of the gait phase."""
    core = ZmpControllerCore(params=ZmpControllerParams())
    a_s = LEFT if support == "left" else RIGHT
    p0 = a_s + np.array([0.01, 0.0])
    x = core.initial_state()
    _, f_l, f_r, tau_l, tau_r = core.desired_loads(x, p0, gait, FEET)
    err = np.array([5.0, -3.0])
    x = core.update(
        x, p0, gait, FEET, ankle_wrench(f_l, tau_l + err), ankle_wrench(f_r, tau_r + err)
    )
    turned, held = (x[2:4], x[4:6]) if support == "left" else (x[4:6], x[2:4])
    assert np.all(np.abs(turned) > 0.0)
    np.testing.assert_array_equal(held, 0.0)


def test_alpha_low_pass_follows_the_first_order_closed_form():
    p = ZmpControllerParams()
    core = ZmpControllerCore(params=p)
    x = core.initial_state(LEFT, DSP, FEET)  # P_0 on the left foot: alpha = 1
    assert x[0] == pytest.approx(1.0)
    p0 = 0.5 * (LEFT + RIGHT)  # P_0 steps to the middle
    for n in range(1, 201):
        loads = core.desired_loads(x, p0, DSP, FEET)
        w = (M * G * np.ones(2)) * [loads[0], 1 - loads[0]]
        x = core.update(
            x, p0, DSP, FEET, ankle_wrench(w[0], loads[3]), ankle_wrench(w[1], loads[4])
        )
        expected = 0.5 + 0.5 * np.exp(-2 * np.pi * p.alpha_cutoff_hz * n * DT)
        assert x[0] == pytest.approx(expected, abs=1e-12)


def test_measured_equal_to_desired_keeps_offsets_zero():
    core = ZmpControllerCore(params=ZmpControllerParams())
    rng = np.random.default_rng(2)
    x = core.initial_state(LEFT, DSP, FEET)
    for gait in [DSP] * 300 + [SSP_LEFT] * 300 + [DSP] * 300 + [SSP_RIGHT] * 300:
        p0 = 0.5 * (LEFT + RIGHT) + rng.uniform(-0.04, 0.04, 2)
        _, f_l, f_r, tau_l, tau_r = core.desired_loads(x, p0, gait, FEET)
        # Horizontal forces at the ankle point: the controller must shift them to the sole.
        w_l = ankle_wrench(f_l, tau_l, rng.uniform(-30, 30, 2), rng.uniform(-5, 5))
        w_r = ankle_wrench(f_r, tau_r, rng.uniform(-30, 30, 2), rng.uniform(-5, 5))
        x = core.update(x, p0, gait, FEET, w_l, w_r)
        np.testing.assert_allclose(x[1:], 0.0, atol=1e-12)


def test_constant_torque_error_converges_to_k_err_over_leak_and_clamps():
    p = ZmpControllerParams()
    core = ZmpControllerCore(params=p)
    K, leak, dt = p.ankle_torque_gain, p.ankle_torque_leak, DT
    p0 = 0.5 * (LEFT + RIGHT)
    x = core.initial_state(p0, DSP, FEET)
    err = np.array([4.0, -6.0])  # N m, measured - desired, left foot roll and pitch
    for n in range(1, 1001):
        _, f_l, f_r, tau_l, tau_r = core.desired_loads(x, p0, DSP, FEET)
        x = core.update(x, p0, DSP, FEET, ankle_wrench(f_l, tau_l + err), ankle_wrench(f_r, tau_r))
        expected = K * err / leak * (1 - np.exp(-leak * n * dt))  # leaky integrator, closed form
        np.testing.assert_allclose(x[2:4], expected, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(x[4:6], 0.0, atol=1e-15)
    np.testing.assert_allclose(x[2:4], K * err / leak, rtol=1e-9)
    de_l, de_r = core.offsets(x)
    np.testing.assert_allclose(de_l[1:], K * err / leak, rtol=1e-9)
    # A large error saturates at the clamp.
    big = np.array([500.0, -500.0])
    for _ in range(2000):
        _, f_l, f_r, tau_l, tau_r = core.desired_loads(x, p0, DSP, FEET)
        x = core.update(x, p0, DSP, FEET, ankle_wrench(f_l, tau_l), ankle_wrench(f_r, tau_r + big))
    np.testing.assert_allclose(x[4:6], [p.ankle_angle_limit, -p.ankle_angle_limit])


def test_ankle_admittance_sign_reduces_the_torque_error_of_a_compliant_contact():
    # Compliant sole: a roll (pitch) offset theta changes the ground torque by -k theta.
    p = ZmpControllerParams()
    core = ZmpControllerCore(params=p)
    K, leak, k_rot = p.ankle_torque_gain, p.ankle_torque_leak, 2000.0
    p0 = 0.5 * (LEFT + RIGHT)
    x = core.initial_state(p0, DSP, FEET)
    e0 = np.array([8.0, -5.0])  # error without control
    for _ in range(4000):
        _, f_l, f_r, tau_l, tau_r = core.desired_loads(x, p0, DSP, FEET)
        meas_l = tau_l + e0 - k_rot * x[2:4]
        x = core.update(x, p0, DSP, FEET, ankle_wrench(f_l, meas_l), ankle_wrench(f_r, tau_r))
    residual = e0 - k_rot * x[2:4]
    np.testing.assert_allclose(residual, e0 * leak / (leak + K * k_rot), rtol=1e-6)
    assert np.all(np.abs(residual) < 0.25 * np.abs(e0))


def test_force_difference_lifts_the_heavier_foot_and_converges():
    p = ZmpControllerParams()
    core = ZmpControllerCore(params=p)
    Kf, leak, dt = p.force_diff_gain, p.force_diff_leak, DT
    p0 = 0.5 * (LEFT + RIGHT)
    x = core.initial_state(p0, DSP, FEET)
    extra = 40.0  # N the left foot carries above its desired share (the right one less)
    for n in range(1, 4001):
        _, f_l, f_r, tau_l, tau_r = core.desired_loads(x, p0, DSP, FEET)
        w_l, w_r = ankle_wrench(f_l + extra, tau_l), ankle_wrench(f_r - extra, tau_r)
        x = core.update(x, p0, DSP, FEET, w_l, w_r)
        expected = -Kf * 2 * extra / leak * (1 - np.exp(-leak * n * dt))
        assert x[1] == pytest.approx(expected, rel=1e-9)
    de_l, de_r = core.offsets(x)
    assert de_l[0] > 0.0 > de_r[0]  # the heavier (left) foot goes up, the other down
    assert de_l[0] == pytest.approx(-x[1] / 2) and de_r[0] == pytest.approx(x[1] / 2)
    # A stiff contact (the left-minus-right force rises by k per m of dz): the loop converges
    # to the closed-form residual, a fraction leak / (leak + Kf k) of the open-loop error.
    x = core.initial_state(p0, DSP, FEET)
    k_z = 2e5
    for _ in range(3000):
        _, f_l, f_r, tau_l, tau_r = core.desired_loads(x, p0, DSP, FEET)
        df = 2 * extra + k_z * x[1]
        x = core.update(
            x, p0, DSP, FEET, ankle_wrench(f_l + df / 2, tau_l), ankle_wrench(f_r - df / 2, tau_r)
        )
    assert 2 * extra + k_z * x[1] == pytest.approx(2 * extra * leak / (leak + Kf * k_z), rel=1e-6)
    # Large error: clamped at +-0.02 m; in SSP (c) is off and dz leaks back to zero.
    for _ in range(4000):
        _, f_l, f_r, tau_l, tau_r = core.desired_loads(x, p0, DSP, FEET)
        x = core.update(x, p0, DSP, FEET, ankle_wrench(f_l - 900, tau_l), ankle_wrench(f_r, tau_r))
    assert x[1] == pytest.approx(p.force_diff_limit)
    for _ in range(4000):
        _, f_l, f_r, tau_l, tau_r = core.desired_loads(x, p0, SSP_LEFT, FEET)
        x = core.update(x, p0, SSP_LEFT, FEET, ankle_wrench(f_l - 900, tau_l), np.zeros(6))
    assert abs(x[1]) < p.force_diff_limit * np.exp(-leak * 2.0 * 0.99)


def test_leaky_integrator_step_without_leak_is_a_plain_integrator():
    assert leaky_integrator_step(0.1, 2.0, 0.0, 0.01, 1.0) == pytest.approx(0.12)


def test_leaf_system_offsets_and_loads():
    sys = ZmpController(params=ZmpControllerParams())
    ctx = sys.CreateDefaultContext()
    p0 = 0.3 * LEFT + 0.7 * RIGHT
    sys.GetInputPort("desired_zmp").FixValue(ctx, p0)
    sys.GetInputPort("gait_phase").FixValue(ctx, DSP)
    sys.GetInputPort("foot_positions").FixValue(ctx, FEET)
    f_l, f_r = 0.3 * M * G, 0.7 * M * G
    sys.GetInputPort("left_foot_wrench").FixValue(ctx, ankle_wrench(f_l + 50.0, [0, 0]))
    sys.GetInputPort("right_foot_wrench").FixValue(ctx, ankle_wrench(f_r - 50.0, [0, 0]))
    sim = Simulator(sys, ctx)
    sim.AdvanceTo(4.0)
    loads = sys.GetOutputPort("desired_foot_loads").Eval(ctx)
    np.testing.assert_allclose(loads[[0, 1, 4]], [0.3, f_l, f_r], rtol=1e-9)
    de_l = sys.GetOutputPort("left_foot_offset").Eval(ctx)
    de_r = sys.GetOutputPort("right_foot_offset").Eval(ctx)
    dz_ss = -ZmpControllerParams().force_diff_gain * 100.0 / ZmpControllerParams().force_diff_leak
    assert de_l[0] == pytest.approx(-dz_ss / 2, rel=1e-3) and de_l[0] > 0 > de_r[0]
    np.testing.assert_allclose(de_l[1:], 0.0, atol=1e-12)


def test_bad_parameters_and_inputs_are_refused():
    with pytest.raises(ValueError, match="ankle_angle_limit"):
        ZmpControllerParams(ankle_angle_limit=-0.1).validate()
    with pytest.raises(ValueError, match="alpha_cutoff_hz"):
        ZmpControllerParams(alpha_cutoff_hz=0.0).validate()
    with pytest.raises(ValueError, match="foot_points"):
        ZmpControllerParams(foot_points="ankles").validate()
    core = ZmpControllerCore(params=ZmpControllerParams())
    with pytest.raises(ValueError, match="desired_zmp"):
        core.desired_loads(core.initial_state(), [np.nan, 0.0], DSP, FEET)
    x = core.initial_state()
    with pytest.raises(ValueError, match="wrench"):
        core.update(x, [0.0, 0.0], DSP, FEET, np.full(6, np.nan), np.zeros(6))


def test_params_load_from_yaml_and_unknown_fields_are_refused():
    from pydrake.common.yaml import yaml_load_typed

    p = yaml_load_typed(schema=ZmpControllerParams, data="force_offset: 52.0\n")
    assert p.force_offset == 52.0 and p.ankle_torque_gain == 0.1
    p.validate()
    with pytest.raises(RuntimeError, match="ankle_gain"):
        yaml_load_typed(schema=ZmpControllerParams, data="ankle_gain: 0.1\n")
