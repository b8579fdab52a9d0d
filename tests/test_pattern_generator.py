"""Walking pattern generator: eq. (2) consistency, re-planning continuity, horizon, S_f."""

import copy
import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from diagrams.tocabi_station import tocabi_support_geometry
from systems.footstep_planner import GaitParams
from systems.gait_phase import LEFT, NO_SUPPORT, RIGHT, GaitPhase
from systems.pattern_generator import (
    PatternGeneratorParams,
    WalkingPattern,
    WalkingPatternGenerator,
)

ZC = 0.89


@pytest.fixture
def core():
    return WalkingPattern(gait=GaitParams(), com_height=ZC)


def test_cp_reference_satisfies_eq2_and_ends_at_final_feet(core):
    st = core.initial_state()
    t = np.arange(1e-3, core.nominal.end_time() + 3.0, 1e-3)
    p, xi = core.evaluate(st, t)
    h = 1e-5
    _, xi_p = core.evaluate(st, t + h)
    _, xi_m = core.evaluate(st, t - h)
    dxi = (xi_p - xi_m) / (2 * h)
    np.testing.assert_allclose(dxi, core.omega * (xi - p), atol=1e-5)
    final = core.nominal.feet_middle_final()
    np.testing.assert_allclose(xi[-1], final, atol=1e-4)
    np.testing.assert_allclose(p[-1], final, atol=1e-12)
    # the ZMP reference sits on the support foot in every SSP
    for k in range(1, 15):
        t_mid = core.nominal.ssp_start_time(k) + 0.3
        np.testing.assert_allclose(
            core.evaluate(st, [t_mid])[0][0], core.nominal.support_pos[k - 1], atol=1e-12
        )


def test_reference_at_one_time_equals_the_vectorised_evaluation(core):
    """The scalar path the blocks use every tick gives evaluate's values exactly, on the plan
    and on a re-planned schedule (a moved landing, a shorter SSP and DSP)."""
    st = core.initial_state()
    moved = core.update(core.update(st, 5.9), 5.9, step_update=[-0.15, -0.2, 0.45], dsp_time=[0.1])
    for state in (st, moved):
        t = np.concatenate(([-1.0, 0.0], np.arange(0.0005, state.schedule.end_time() + 1.0, 7e-3)))
        p, xi = core.evaluate(state, t)
        for i, ti in enumerate(t):
            p1, xi1 = core.reference_at(state, ti)
            assert np.array_equal(p1, p[i]) and np.array_equal(xi1, xi[i]), ti
    assert not np.allclose(core.reference_at(moved, 6.5)[1], core.reference_at(st, 6.5)[1])


def test_update_leaves_the_stored_state_and_its_copies_unchanged(core):
    """Copies of a stored state (Drake's clones) share its schedule; an update that re-plans
    works on a schedule of its own, so neither the state nor a copy of it changes."""
    st = core.update(core.initial_state(), 5.9)
    clone = copy.deepcopy(st)
    assert clone.schedule is st.schedule
    before = st.schedule.copy()
    new = core.update(clone, 5.9, step_update=[-0.15, -0.2, 0.45], dsp_time=[0.1])
    assert new.schedule is not st.schedule
    assert new.schedule.landing_pos[4] == pytest.approx([-0.15, -0.2])
    for name in ("landing_pos", "support_pos", "lift_pos", "t_ssp", "t_dsp_after"):
        assert np.array_equal(getattr(st.schedule, name), getattr(before, name)), name
    np.testing.assert_array_equal(core.reference_at(st, 6.5)[1], core.evaluate(st, [6.5])[1][0])


def test_replanning_keeps_com_reference_continuous(core):
    st = core.initial_state()
    t = 0.0
    while t < 5.9:  # walk the sampled state to SSP 5, 30 % elapsed
        t = round(t + 0.002, 6)
        st = core.update(st, t)
    before_cp = core.evaluate(st, [t])[1][0]
    before_com = core.com_at(st, t)
    new = core.update(st, t, step_update=[-0.15, -0.15, 0.45], dsp_time=[0.15])
    s = new.schedule
    np.testing.assert_allclose(s.landing_pos[4], [-0.15, -0.15])
    np.testing.assert_allclose(s.support_pos[5], [-0.15, -0.15])
    assert s.t_ssp[4] == pytest.approx(0.45) and s.t_dsp_after[4] == pytest.approx(0.15)
    # local footstep planning: the later footholds move with the landing (same step width)
    shift = np.array([-0.15, -0.15]) - core.nominal.landing_pos[4]
    np.testing.assert_allclose(s.landing_pos[5:], core.nominal.landing_pos[5:] + shift)
    np.testing.assert_allclose(core.reference_landing(new, 5), s.landing_pos[5])
    assert core.gait_phase(new, t)[6:8] == pytest.approx(core.nominal.landing_pos[4])
    after_cp = core.evaluate(new, [t])[1][0]
    assert np.linalg.norm(after_cp - before_cp) > 0.01  # the CP reference re-planned
    np.testing.assert_allclose(core.com_at(new, t), before_com, atol=1e-12)
    # and it stays continuous (no jump) over the next samples
    nxt = core.update(new, t + 0.002)
    assert np.linalg.norm(nxt.com - before_com) < 0.002
    # a T_ssp below the time already spent (0.36 s > t_ssp_min) ends the SSP now
    t_late = core.nominal.ssp_start_time(5) + 0.36
    assert core.phase(new.schedule, t_late)[0]
    ended = core.update(new, t_late, step_update=[-0.15, -0.15, 0.0])
    is_ssp, q, _ = core.phase(ended.schedule, t_late)
    assert not is_ssp and q == 4


def test_horizon_selection_matrix_and_bounds(core):
    st = core.initial_state()
    geom = tocabi_support_geometry()
    t0 = 5.9  # SSP 5 (left support), 0.42 s left
    hz = core.horizon(st, t0, geom, 75, 0.02)
    times = t0 + 0.02 * np.arange(75)
    end5 = core.nominal.ssp_start_time(5) + 0.6
    in_ssp5 = times < end5 - 1e-9
    for sel in (hz.s_lower, hz.s_upper):
        assert np.all(sel[in_ssp5] == 0.0)
        # in SSP 6 the support foot is landing 1 (the right foot of SSP 5): S_f = e_1
        start6 = core.nominal.ssp_start_time(6)
        in_ssp6 = (times >= start6) & (times < start6 + 0.6)
        assert np.all(sel[in_ssp6, 0, :] == 1.0) and np.all(sel[in_ssp6, 1:, :] == 0.0)
    # in the DSP in between: both feet's box; the landing right foot spans the lower y bound
    # (and, feet side by side, the lower x bound), the left support foot the upper ones
    dsp = (times >= end5) & (times < start6)
    assert np.all(hz.s_lower[dsp, 0, :] == 1.0) and np.all(hz.s_upper[dsp, 0, :] == 0.0)
    np.testing.assert_allclose(hz.zmp_lb[dsp, 1], -0.1225 - 0.05)
    np.testing.assert_allclose(hz.zmp_ub[dsp, 1], 0.1225 + 0.05)
    # ZMP bounds in SSP 5: the left sole with margins
    lo, hi = geom.foot_box(core.nominal.support_pos[4])
    np.testing.assert_allclose(hz.zmp_lb[in_ssp5], np.tile(lo, (in_ssp5.sum(), 1)))
    np.testing.assert_allclose(hz.zmp_ub[in_ssp5], np.tile(hi, (in_ssp5.sum(), 1)))
    assert np.all(hz.p_ref >= hz.zmp_lb - 1e-9) and np.all(hz.p_ref <= hz.zmp_ub + 1e-9)
    # dF_1 (right foot swings): outward is -y; dF_3 lands after the horizon: pinned to 0
    np.testing.assert_allclose(hz.df_lb[0], [-0.2, -0.12])
    np.testing.assert_allclose(hz.df_ub[0], [0.2, 0.05])
    np.testing.assert_allclose(hz.df_lb[2], 0.0)
    np.testing.assert_allclose(hz.df_ub[2], 0.0)
    assert hz.t_ssp_end == pytest.approx(end5)


def test_frozen_window_leaves_df1_free_unless_pinned(core):
    """In the last t_freeze of an SSP dF_1 keeps its leg-reach box (Sec. V-B: F_nom of eq. (7)
    keeps the MPC's demand) and the bounds on landing 1 still move with it; the option
    ``pin_landing_in_window`` pins it to the landing in force, F_fix - F_ref,1."""
    st = core.initial_state()
    t = 0.0
    while t < 5.9:  # SSP 5, 0.42 s left: the stepping controller moves the landing
        t = round(t + 0.002, 6)
        st = core.update(st, t)
    st = core.update(st, t, step_update=[-0.08, -0.14, 0.6])
    f_fix = st.schedule.landing_pos[4]
    df_fix = f_fix - core.reference_landing(st, 4)
    assert np.linalg.norm(df_fix) > 0.05
    end5 = core.nominal.ssp_start_time(5) + 0.6
    free_geom = tocabi_support_geometry()
    assert not free_geom.pin_landing_in_window  # the paper's behaviour is the default
    pinned_geom = dataclasses.replace(free_geom, pin_landing_in_window=True)
    for t0 in (end5 - 0.3, end5 - 0.05):  # before and inside the window
        free = core.horizon(st, t0, free_geom, 75, 0.02)
        np.testing.assert_allclose(free.df_lb[0], [-0.2, -0.12])
        np.testing.assert_allclose(free.df_ub[0], [0.2, 0.05])
        np.testing.assert_allclose(free.df_planned[0], df_fix, atol=1e-12)
        # the samples on landing 1 (SSP 6 support) are bounded about F_ref,1 + dF_1
        on_landing = free.s_lower[:, 0, 0] * free.s_upper[:, 0, 0] > 0.5
        assert on_landing.any()
        lo, _ = free_geom.foot_box(core.reference_landing(st, 4))
        np.testing.assert_allclose(free.zmp_lb[on_landing], np.tile(lo, (on_landing.sum(), 1)))
        pinned = core.horizon(st, t0, pinned_geom, 75, 0.02)
        if t0 < end5 - pinned_geom.freeze_time:
            np.testing.assert_allclose(pinned.df_lb, free.df_lb)
            np.testing.assert_allclose(pinned.df_ub, free.df_ub)
        else:  # pinned at F_fix: the landing bounds sit on the foot that will land
            np.testing.assert_allclose(pinned.df_lb[0], df_fix, atol=1e-12)
            np.testing.assert_allclose(pinned.df_ub[0], df_fix, atol=1e-12)
            np.testing.assert_allclose(pinned.df_lb[1:], free.df_lb[1:])
            np.testing.assert_allclose(pinned.df_ub[1:], free.df_ub[1:])


def test_pin_landing_in_window_must_be_a_bool():
    geom = dataclasses.replace(tocabi_support_geometry(), pin_landing_in_window=1)
    with pytest.raises(ValueError, match="geometry.pin_landing_in_window"):
        geom.validate()


def test_leaf_system_phase_clock_and_outputs():
    gen = WalkingPatternGenerator(
        gait=GaitParams(),
        com_height=ZC,
        geometry=tocabi_support_geometry(),
        horizon_samples=75,
        sample_time=0.02,
    )
    sim = Simulator(gen)
    ctx = sim.get_mutable_context()
    gen.GetInputPort("step_update").FixValue(ctx, [0.0, -0.1225, 0.5])
    gen.GetInputPort("dsp_time").FixValue(ctx, [0.2])
    sim.AdvanceTo(2.5)  # SSP 1 began at 2.12 s: shortened to 0.5 s, DSP 0.2 s
    phase = gen.GetOutputPort("gait_phase").Eval(ctx)
    assert phase[0] == 1.0 and phase[1] == 1.0 and phase[3] == pytest.approx(0.5)
    sim.AdvanceTo(2.12 + 0.55)
    phase = gen.GetOutputPort("gait_phase").Eval(ctx)
    assert phase[0] == 0.0 and phase[1] == 1.0
    assert phase[2] == pytest.approx(0.05, abs=0.0021)
    poly = gen.GetOutputPort("support_polygon").Eval(ctx)
    np.testing.assert_allclose(poly, [-0.12, 0.18, -0.1225 - 0.065, 0.1225 + 0.065])
    sim.AdvanceTo(2.12 + 0.71)  # the 0.2 s DSP is over: SSP 2 (right support)
    phase = gen.GetOutputPort("gait_phase").Eval(ctx)
    assert phase[0] == 1.0 and phase[1] == 2.0
    np.testing.assert_allclose(phase[4:6], [0.0, -0.1225])


def _walk_into_the_dsp_after_ssp5(core):
    """(state, t) one 2 ms update into the DSP after SSP 5 (left support: the right foot
    has just landed), updated every 2 ms from the start."""
    st = core.initial_state()
    t, end5 = 0.0, core.nominal.ssp_start_time(5) + core.nominal.t_ssp[4]
    while t < end5 - 1e-9:
        t = round(t + 0.002, 6)
        st = core.update(st, t)
    return st, round(t + 0.002, 6)


def test_a_missed_landing_replaces_the_plan_and_rebases_later_footholds(core):
    st, t = _walk_into_the_dsp_after_ssp5(core)
    assert not core.phase(st.schedule, t)[0]  # now in the DSP after SSP 5
    planned = st.schedule.landing_pos[4].copy()
    landed = planned + [-0.05, 0.01]  # the swing foot came down 5 cm short
    left = st.schedule.support_pos[4]
    new = core.update(st, t, measured_feet=[*left, *landed])
    s = new.schedule
    np.testing.assert_allclose(s.landing_pos[4], landed)
    np.testing.assert_allclose(s.support_pos[5], landed)  # SSP 6 stands on the real foot
    shift = landed - core.nominal.landing_pos[4]
    np.testing.assert_allclose(s.landing_pos[5:], core.nominal.landing_pos[5:] + shift)
    np.testing.assert_allclose(core.feet(new, t)[1], landed)
    # then it follows the foot through the DSP (it may still slide), even by less than 1.5 cm
    settled = landed + [-0.008, 0.0]
    again = core.update(new, round(t + 0.002, 6), measured_feet=[*left, *settled])
    np.testing.assert_allclose(again.schedule.landing_pos[4], settled)
    # not connected: the plan is kept
    kept = core.update(st, t)
    np.testing.assert_allclose(kept.schedule.landing_pos[4], planned)
    # the default threshold 0 re-bases every landing, a 1 cm miss too ...
    near_foot = planned + [0.01, 0.0]
    near = core.update(st, t, measured_feet=[*left, *near_foot])
    np.testing.assert_allclose(near.schedule.landing_pos[4], near_foot)
    # ... and with measured_landing_threshold 1.5 cm a 1 cm miss keeps the plan
    tolerant = WalkingPattern(
        gait=GaitParams(),
        com_height=ZC,
        params=PatternGeneratorParams(measured_landing_threshold=0.015),
    )
    st15, t15 = _walk_into_the_dsp_after_ssp5(tolerant)
    kept15 = tolerant.update(st15, t15, measured_feet=[*left, *near_foot])
    np.testing.assert_allclose(kept15.schedule.landing_pos[4], planned)
    with pytest.raises(ValueError, match="measured_foot_positions"):
        core.update(st, t, measured_feet=[np.nan, 0.0, 0.0, 0.0])


def test_an_early_touchdown_ends_the_ssp_and_the_landing_follows_the_foot(core):
    st = core.initial_state()
    start5, t_ssp = core.nominal.ssp_start_time(5), core.nominal.t_ssp[4]
    t = 0.0
    while t < start5 + 0.4 * t_ssp - 1e-9:  # into SSP 5 (left support: the right foot swings)
        t = round(t + 0.002, 6)
        st = core.update(st, t)
    left = st.schedule.support_pos[4].copy()
    planned = st.schedule.landing_pos[4].copy()
    down = planned + [-0.04, 0.0]  # where the heel came down, 4 cm short of the plan
    feet = [*left, *down]
    loaded = [700.0, 300.0]  # 300 N on the swing (right) foot
    # too early in the SSP (40 % of T_ssp < early_touchdown_phase 50 %): the swing goes on
    early = core.update(st, t, measured_feet=feet, normal_forces=loaded)
    assert core.phase(early.schedule, t)[0]
    assert early.schedule.t_ssp[4] == pytest.approx(t_ssp)
    while t < start5 + 0.7 * t_ssp - 1e-9:
        t = round(t + 0.002, 6)
        st = core.update(st, t)
    # a foot brushing the ground (100 N < early_touchdown_force 150 N) does not end it
    brush = core.update(st, t, measured_feet=feet, normal_forces=[840.0, 100.0])
    assert core.phase(brush.schedule, t)[0]
    # the support foot's load does not count: only the swing foot's
    support_only = core.update(st, t, measured_feet=feet, normal_forces=[940.0, 0.0])
    assert core.phase(support_only.schedule, t)[0]
    # an impact (loaded for one 2 ms sample, then bounced off) does not end it
    hit = core.update(st, t, measured_feet=feet, normal_forces=loaded)
    assert core.phase(hit.schedule, t)[0]
    t_hit = round(t + 0.002, 6)
    bounced = core.update(hit, t_hit, measured_feet=feet, normal_forces=[940.0, 0.0])
    assert core.phase(bounced.schedule, t_hit)[0]
    # loaded from 70 % of T_ssp on for early_touchdown_hold (10 ms): the SSP ends then and the
    # DSP follows the measured foot
    new, t_load = st, t
    while core.phase(new.schedule, t)[0]:
        assert t - t_load < 0.01 + 1e-9
        new = core.update(new, t, measured_feet=feet, normal_forces=loaded)
        if core.phase(new.schedule, t)[0]:
            t = round(t + 0.002, 6)
    assert t - t_load == pytest.approx(0.01)
    is_ssp, q, t_in = core.phase(new.schedule, t)
    assert (is_ssp, q, t_in) == (False, 4, pytest.approx(0.0))
    assert new.schedule.t_ssp[4] == pytest.approx(t - start5)
    t2 = round(t + 0.002, 6)
    after = core.update(new, t2, measured_feet=feet, normal_forces=loaded)
    np.testing.assert_allclose(after.schedule.landing_pos[4], down)
    np.testing.assert_allclose(core.feet(after, t2)[1], down)
    # the next SSP starts after the nominal DSP from the early touchdown
    np.testing.assert_allclose(
        after.schedule.ssp_start_time(6), t + after.schedule.t_dsp_after[4], atol=1e-9
    )
    # off (or not connected): the SSP runs to its T_ssp
    assert core.phase(core.update(st, t, measured_feet=feet).schedule, t)[0]
    # loaded in the last early_touchdown_margin (50 ms) of T_ssp: that is the landing itself
    late = st
    while late.com_time < start5 + t_ssp - 0.04 - 1e-9:
        late = core.update(late, round(late.com_time + 0.002, 6))
    for _ in range(10):  # loaded for 20 ms, from 40 ms before T_ssp
        tl = round(late.com_time + 0.002, 6)
        late = core.update(late, tl, measured_feet=feet, normal_forces=loaded)
        assert core.phase(late.schedule, tl)[0]
    assert late.schedule.t_ssp[4] == pytest.approx(t_ssp)
    off = WalkingPattern(
        gait=GaitParams(), com_height=ZC, params=PatternGeneratorParams(early_touchdown=False)
    )
    assert core.phase(off.update(st, t, measured_feet=feet, normal_forces=loaded).schedule, t)[0]
    with pytest.raises(ValueError, match="foot_normal_forces"):
        core.update(st, t, normal_forces=[np.nan, 0.0])


@pytest.mark.parametrize("first, side1", [("left", LEFT), ("right", RIGHT)])
def test_gait_phase_carries_the_planned_support_side(first, side1):
    core = WalkingPattern(gait=GaitParams(first_support=first, n_steps=4), com_height=ZC)
    st = core.initial_state()
    s = core.nominal
    assert s.support_side[0] == side1
    initial = GaitPhase.from_vector(core.gait_phase(st, 1.0))
    assert not initial.is_ssp and initial.ssp_index == 0 and initial.support_side == NO_SUPPORT
    for k in range(1, 5):
        start = s.ssp_start_time(k)
        ssp = GaitPhase.from_vector(core.gait_phase(st, start + 0.3))
        dsp = GaitPhase.from_vector(core.gait_phase(st, start + 0.6 + 0.1))
        side = side1 if k % 2 == 1 else -side1  # the feet alternate from first_support
        assert ssp.is_ssp and ssp.ssp_index == k and ssp.support_side == side
        assert ssp.left_support == (side == LEFT) and ssp.swing_side == -side
        # the support foot F0 of the SSP is on the side's foot
        assert np.sign(ssp.support_foot[1]) == side
        # the DSP after SSP k keeps SSP k's side (its swing foot has just landed)
        assert not dsp.is_ssp and dsp.ssp_index == k and dsp.support_side == side


def test_right_first_pattern_is_the_mirrored_left_first_one():
    """The references, feet and MPC horizon of a right-first walk are the left-first ones
    mirrored (y -> -y): the ZMP moves to the right foot in the initial DSP, the MPC's ZMP
    bounds sit under the right sole in SSP 1 and the dF bounds open outward to the left."""
    cores = {
        f: WalkingPattern(gait=GaitParams(first_support=f), com_height=ZC)
        for f in ("left", "right")
    }
    lc, rc = cores["left"], cores["right"]
    ls, rs = lc.initial_state(), rc.initial_state()
    t = np.arange(0.0, lc.nominal.end_time() + 1.0, 0.01)
    (pl, xl), (pr, xr) = lc.evaluate(ls, t), rc.evaluate(rs, t)
    np.testing.assert_allclose(pr[:, 0], pl[:, 0], atol=1e-12)
    np.testing.assert_allclose(pr[:, 1], -pl[:, 1], atol=1e-12)
    np.testing.assert_allclose(xr[:, 1], -xl[:, 1], atol=1e-12)
    # at the end of the initial DSP the ZMP reference is on the right foot
    np.testing.assert_allclose(rc.evaluate(rs, [rc.nominal.t_init])[0][0], [0.0, -0.1225])
    geom = tocabi_support_geometry()
    for t0 in (1.5, 2.12 + 0.2, 2.12 + 0.65, 5.9):  # initial DSP, SSP 1, DSP, SSP 5
        left, right = lc.feet(ls, t0), rc.feet(rs, t0)
        np.testing.assert_allclose(right[0], left[1] * [1, -1], atol=1e-12)
        hl, hr = lc.horizon(ls, t0, geom, 75, 0.02), rc.horizon(rs, t0, geom, 75, 0.02)
        np.testing.assert_allclose(hr.zmp_lb[:, 0], hl.zmp_lb[:, 0], atol=1e-12)
        np.testing.assert_allclose(hr.zmp_lb[:, 1], -hl.zmp_ub[:, 1], atol=1e-12)
        np.testing.assert_allclose(hr.zmp_ub[:, 1], -hl.zmp_lb[:, 1], atol=1e-12)
        np.testing.assert_array_equal(hr.s_lower[:, :, 1], hl.s_upper[:, :, 1])
        np.testing.assert_array_equal(hr.s_lower[:, :, 0], hl.s_lower[:, :, 0])
        np.testing.assert_allclose(hr.df_lb[:, 1], -hl.df_ub[:, 1], atol=1e-12)
        np.testing.assert_allclose(hr.df_ub[:, 1], -hl.df_lb[:, 1], atol=1e-12)
    # SSP 1 right support: the left foot swings, dF_1,y may go 0.12 m out (+y), 0.05 m in
    hz = rc.horizon(rs, 2.12 + 0.2, geom, 75, 0.02)
    np.testing.assert_allclose(hz.df_lb[0], [-0.2, -0.05])
    np.testing.assert_allclose(hz.df_ub[0], [0.2, 0.12])


def _periodic_offset_y(omega, t_ssp, t_dsp, half_width):
    """b_y at the end of an SSP of the in-place gait (feet at +-a, the ZMP moving linearly over
    the DSP), from periodicity: xi_T of the next SSP is -xi_T."""
    a, es, ed = half_width, np.exp(omega * t_ssp), np.exp(omega * t_dsp)
    v_w = -2.0 * a / t_dsp / omega  # ZMP velocity over the DSP / omega
    xi_t = (a + es * ((a + v_w) * ed - v_w)) / (ed * es + 1.0)  # support foot at +a
    return xi_t + a  # relative to the landing at -a


@pytest.mark.parametrize("t_dsp", [0.3, 0.1, 1e-4])
def test_the_plans_cp_offset_is_the_periodic_gaits_and_khadivs_without_dsp(t_dsp):
    core = WalkingPattern(gait=GaitParams(t_dsp=t_dsp), com_height=ZC)
    st = core.initial_state()
    w, t_ssp, a = core.omega, core.gait.t_ssp, core.gait.foot_y
    expected = _periodic_offset_y(w, t_ssp, t_dsp, a)
    for q in range(3, 9):  # the middle of the walk (the end is 5 steps away: 1e-5 m)
        sign = 1.0 if core.nominal.support_side[q] > 0 else -1.0
        np.testing.assert_allclose(core.plan_cp_offset(st, q), [0.0, sign * expected], atol=1e-5)
    if t_dsp < 1e-3:  # [24]'s closed form for a gait without DSP: -d_y / (1 + e^{wT})
        np.testing.assert_allclose(expected, 2 * a / (1 + np.exp(w * t_ssp)), rtol=1e-3)
    # the landing in force does not change it: it is the plan's
    moved = core.update(st, core.nominal.ssp_start_time(4) + 0.1, step_update=[0.05, 0.0, t_ssp])
    np.testing.assert_allclose(core.plan_cp_offset(moved, 3), core.plan_cp_offset(st, 3))


def test_a_landing_is_measured_once_its_foot_carries_load(core):
    st, t = _walk_into_the_dsp_after_ssp5(core)
    planned = st.schedule.landing_pos[4].copy()
    left = st.schedule.support_pos[4]
    feet = [*left, *(planned + [0.03, 0.0])]  # 3 cm past the plan
    air = core.update(st, t, measured_feet=feet, normal_forces=[900.0, 20.0])
    np.testing.assert_allclose(air.schedule.landing_pos[4], planned)  # still in the air
    hit = core.update(st, t, measured_feet=feet, normal_forces=[700.0, 300.0])
    np.testing.assert_allclose(hit.schedule.landing_pos[4], planned)  # loaded, not for 10 ms
    bounced = core.update(hit, round(t + 0.002, 6), measured_feet=feet, normal_forces=[900, 0])
    down = bounced
    for i in range(6):  # loaded from t_down on: measured after early_touchdown_hold (10 ms)
        t_i = round(t + 0.004 + 0.002 * i, 6)
        down = core.update(down, t_i, measured_feet=feet, normal_forces=[700.0, 300.0])
        if i < 5:
            np.testing.assert_allclose(down.schedule.landing_pos[4], planned)
    np.testing.assert_allclose(down.schedule.landing_pos[4], feet[2:])
    loose = WalkingPattern(
        gait=GaitParams(),
        com_height=ZC,
        params=PatternGeneratorParams(measured_landing_needs_load=False),
    )
    either = loose.update(st, t, measured_feet=feet, normal_forces=[900.0, 20.0])
    np.testing.assert_allclose(either.schedule.landing_pos[4], feet[2:])
