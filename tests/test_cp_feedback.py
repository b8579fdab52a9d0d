"""Instantaneous CP feedback [15]: reference passthrough, exponential decay, saturation."""

import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from diagrams.tocabi_station import tocabi_support_geometry
from systems.capture_point import cp_end_of_step
from systems.cp_feedback import CpFeedback, CpFeedbackController, CpFeedbackParams
from systems.footstep_planner import GaitParams
from systems.lipm_plant import LipmParams, LipmPlant
from systems.mpc_horizon import MpcHorizon
from systems.pattern_generator import WalkingPattern

ZC = 0.886


@pytest.fixture(scope="module")
def pattern():
    core = WalkingPattern(gait=GaitParams(), com_height=ZC)
    return core, core.initial_state()


def standing_horizon(p0, *, half_width=1.0, t_ssp_end=0.5, n=75, ts=0.02, m=3) -> MpcHorizon:
    """Constant reference p_ref = xi_ref = p0 (standing) with a box of +-half_width about it."""
    p0 = np.asarray(p0, float)
    rows = np.tile(p0, (n, 1))
    return MpcHorizon(
        t0=0.0,
        sample_time=ts,
        xi_ref=rows.copy(),
        p_ref=rows.copy(),
        p_ref_prev=p0.copy(),
        zmp_lb=rows - half_width,
        zmp_ub=rows + half_width,
        s_lower=np.zeros((n, m, 2)),
        s_upper=np.zeros((n, m, 2)),
        df_lb=np.zeros((m, 2)),
        df_ub=np.zeros((m, 2)),
        df_planned=np.zeros((m, 2)),
        t_ssp_end=t_ssp_end,
        in_ssp=True,
        first_landing=1,
    )


@pytest.mark.parametrize("t0", [1.0, 2.5, 3.3, 5.9, 6.4, 14.5])
def test_cp_on_reference_gives_reference_zmp(pattern, t0):
    core, st = pattern
    hz = core.horizon(st, t0, tocabi_support_geometry(), 75, 0.02)
    _, xi_ref = core.evaluate(st, [t0])
    fb = CpFeedback(params=CpFeedbackParams(), com_height=ZC)
    # the reference recovered from the horizon is the pattern's CP at t0
    np.testing.assert_allclose(fb.references(hz)[0], xi_ref[0], atol=1e-9)
    p, xi_t = fb.evaluate(hz, xi_ref[0])
    np.testing.assert_allclose(p, hz.p_ref[0], atol=1e-9)
    np.testing.assert_allclose(
        xi_t, cp_end_of_step(xi_ref[0], p, fb.omega, hz.t_ssp_end - t0), atol=1e-12
    )


def test_closed_loop_cp_error_decays_at_rate_k():
    """LIPM + the law: e(t) = e(0) exp(-k t), k = omega (K - 1), per axis (eq. (2))."""
    p0 = np.array([0.02, -0.01])
    e0 = np.array([0.03, -0.02])
    params = CpFeedbackParams(gain_x=1.4, gain_y=1.8)
    b = DiagramBuilder()
    plant = b.AddSystem(LipmPlant(params=LipmParams(com_height=ZC)))
    ctrl = b.AddSystem(CpFeedbackController(params=params, com_height=ZC))
    hz = b.AddSystem(ConstantValueSource(AbstractValue.Make(standing_horizon(p0))))
    poly = b.AddSystem(ConstantVectorSource([-1.0, 1.0, -1.0, 1.0]))
    force = b.AddSystem(ConstantVectorSource(np.zeros(3)))
    b.Connect(hz.get_output_port(), ctrl.GetInputPort("horizon"))
    b.Connect(plant.GetOutputPort("capture_point"), ctrl.GetInputPort("capture_point"))
    b.Connect(ctrl.GetOutputPort("desired_zmp"), plant.GetInputPort("zmp_command"))
    b.Connect(poly.get_output_port(), plant.GetInputPort("support_polygon"))
    b.Connect(force.get_output_port(), plant.GetInputPort("external_force"))
    diagram = b.Build()
    sim = Simulator(diagram)
    sim.get_mutable_integrator().set_target_accuracy(1e-10)
    ctx = sim.get_mutable_context()
    pc = plant.GetMyMutableContextFromRoot(ctx)
    plant.set_initial_state(pc, com=p0, com_velocity=plant.omega * e0)  # xi = p0 + e0
    k = ctrl.core.decay_rate()
    np.testing.assert_allclose(k, plant.omega * np.array([0.4, 0.8]))
    for t in (0.2, 0.5, 1.0):
        sim.AdvanceTo(t)
        err = plant.GetOutputPort("capture_point").Eval(pc) - p0
        np.testing.assert_allclose(err, e0 * np.exp(-k * t), rtol=1e-5, atol=1e-9)


def test_large_cp_error_is_clipped_to_the_current_zmp_bounds(pattern):
    core, st = pattern
    hz = core.horizon(st, 5.9, tocabi_support_geometry(), 75, 0.02)
    fb = CpFeedback(params=CpFeedbackParams(), com_height=ZC)
    xi_ref0 = fb.references(hz)[0]
    for sign in (-1.0, 1.0):
        p, xi_t = fb.evaluate(hz, xi_ref0 + np.array([sign * 0.3, 0.01]))
        bound = hz.zmp_lb[0, 0] if sign < 0 else hz.zmp_ub[0, 0]
        assert p[0] == pytest.approx(bound, abs=1e-12)  # saturated in x
        assert p[1] == pytest.approx(hz.p_ref[0, 1] + fb.gain[1] * 0.01, abs=1e-12)  # not y
        assert sign * (xi_t[0] - xi_ref0[0]) > 0.3  # the CP keeps diverging past the bound


def test_leaf_system_outputs_match_the_core(pattern):
    core, st = pattern
    hz = core.horizon(st, 5.9, tocabi_support_geometry(), 75, 0.02)
    ctrl = CpFeedbackController(params=CpFeedbackParams(), com_height=ZC)
    ctx = ctrl.CreateDefaultContext()
    cp = ctrl.core.references(hz)[0] + np.array([-0.05, 0.02])
    ctrl.GetInputPort("horizon").FixValue(ctx, AbstractValue.Make(hz))
    ctrl.GetInputPort("capture_point").FixValue(ctx, cp)
    p, xi_t = ctrl.core.evaluate(hz, cp)
    np.testing.assert_allclose(ctrl.GetOutputPort("desired_zmp").Eval(ctx), p)
    np.testing.assert_allclose(ctrl.GetOutputPort("cp_end_of_ssp").Eval(ctx), xi_t)
    np.testing.assert_array_equal(ctrl.GetOutputPort("footstep_displacement").Eval(ctx), [0, 0])
    np.testing.assert_array_equal(ctrl.GetOutputPort("mpc_status").Eval(ctx), [0])
    # on demand: a new CP changes the output without any event
    ctrl.GetInputPort("capture_point").FixValue(ctx, cp + 0.001)  # inside the ZMP bounds
    gain_y = ctrl.core.gain[1]
    assert ctrl.GetOutputPort("desired_zmp").Eval(ctx)[1] == pytest.approx(p[1] + gain_y * 0.001)
    assert math.isfinite(ctrl.GetOutputPort("cp_end_of_ssp").Eval(ctx)[0])


@pytest.mark.parametrize("value", [1.0, 0.5, float("nan")])
def test_gain_without_decay_is_refused(value):
    with pytest.raises(ValueError, match="cp_feedback.gain_y"):
        CpFeedbackParams(gain_y=value).validate()
