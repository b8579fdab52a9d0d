"""Swing-foot trajectory: end points, online re-targeting continuity, height profile, holds."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from systems.gait_phase import GAIT_PHASE_SIZE, LEFT, RIGHT
from systems.swing_foot import SwingFootCore, SwingFootParams, SwingFootTrajectory

DT = 0.0005
LEFT0, RIGHT0 = np.array([0.0, 0.1225]), np.array([0.0, -0.1225])
FEET = np.concatenate([LEFT0, RIGHT0])


def gait(t, k=1, T=0.6, ssp=True, fref=(0.0, -0.1225), side=LEFT):
    """gait_phase of SSP k (default: left support, the right foot swings to fref)."""
    return np.array([1.0 if ssp else 0.0, k, t, T, 0.0, side * 0.1225, *fref, side, 0.0, 0.0])


def run_swing(core, schedule, n_end):
    """Tick the core at 2 kHz; schedule(t) -> (target_xy, T). Returns t, states, evaluations."""
    x = core.initial_state()
    ts, xs, evs = [], [], []
    for i in range(n_end + 1):
        t = i * DT
        target, T = schedule(t)
        g = gait(t, T=T)
        x = core.advance(x, g, np.asarray(target), T, FEET)
        ts.append(t)
        xs.append(x)
        evs.append(core.evaluate(x, t))
    return np.array(ts), xs, np.array(evs)


def test_nominal_swing_end_points_and_apex():
    # the published timing: height profile and x, y both over the whole SSP
    p = SwingFootParams(
        apex_height=0.06, touchdown_phase=1.0, horizontal_phase=1.0, horizontal_lead_time=0.0
    )
    core = SwingFootCore(params=p)
    target, T = np.array([0.08, -0.14]), 0.6
    ts, _, ev = run_swing(core, lambda t: (target, T), int(round(T / DT)))
    right_pos, right_vel = ev[:, 10:13], ev[:, 14:17]
    np.testing.assert_allclose(right_pos[0], [*RIGHT0, 0.0], atol=1e-12)
    np.testing.assert_allclose(right_vel[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(right_pos[-1], [*target, 0.0], atol=1e-12)
    np.testing.assert_allclose(right_vel[-1], 0.0, atol=1e-12)
    # Cubic with zero end velocities: x(T/2) is the mid-point, peak speed 1.5 d / T there.
    mid = int(round(T / 2 / DT))
    np.testing.assert_allclose(right_pos[mid, :2], (RIGHT0 + target) / 2, atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.norm(right_vel[mid, :2]), 1.5 * np.linalg.norm(target - RIGHT0) / T, rtol=1e-9
    )
    # Apex height at mid-swing, and it is the maximum; z >= 0 everywhere.
    assert right_pos[mid, 2] == pytest.approx(0.06, abs=1e-12)
    assert np.argmax(right_pos[:, 2]) == mid
    assert np.all(right_pos[:, 2] >= 0.0)
    # The support (left) foot does not move.
    np.testing.assert_allclose(ev[:, 0:3], np.tile([*LEFT0, 0.0], (len(ts), 1)), atol=0)
    np.testing.assert_allclose(ev[:, 4:10], 0.0, atol=0)


def test_early_horizontal_stop_then_vertical_descent_to_rest():
    """horizontal_phase 0.85, touchdown_phase 0.9: x, y reach F_des at 0.85 T at rest and
    hold; z peaks at 0.45 T, comes down vertically and is on the ground at rest from 0.9 T
    to T (the lagging leg touches down before the DSP, not while moving sideways)."""
    f_xy, f_z, T, target = 0.85, 0.9, 0.6, np.array([0.06, -0.15])
    p = SwingFootParams(
        apex_height=0.06, touchdown_phase=f_z, horizontal_phase=f_xy, horizontal_lead_time=0.0
    )
    ts, _, ev = run_swing(SwingFootCore(params=p), lambda t: (target, T), int(round(T / DT)))
    pos, vel = ev[:, 10:13], ev[:, 14:17]
    i_xy, i_apex, i_z = (int(round(f * T / DT)) for f in (f_xy, f_z / 2, f_z))
    assert np.linalg.norm(pos[i_xy - 20, :2] - target) > 1e-5  # 10 ms before: not there yet
    np.testing.assert_allclose(pos[i_xy:, :2], np.tile(target, (len(ts) - i_xy, 1)), atol=1e-12)
    np.testing.assert_allclose(vel[i_xy:, :2], 0.0, atol=1e-9)
    assert pos[i_xy, 2] > 1e-3  # still in the air when the horizontal motion stops
    assert pos[i_apex, 2] == pytest.approx(0.06, abs=1e-12)
    assert np.argmax(pos[:, 2]) == i_apex
    assert pos[i_z - 20, 2] > 1e-5
    np.testing.assert_allclose(pos[i_z:, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(vel[i_z:, 2], 0.0, atol=1e-9)
    fd = (pos[2:] - pos[:-2]) / (2 * DT)  # the velocities are the derivative of position
    np.testing.assert_allclose(fd, vel[1:-1], atol=3e-3)


def test_x_y_reach_f_des_the_lead_time_before_t_ssp_and_a_late_retarget_too():
    """horizontal_lead_time 0.1 s (the stepping freeze): x, y at rest on F_des from T - 0.1 s,
    also after a re-target 0.35 s into the swing; z still comes down at T."""
    lead, T = 0.1, 0.6
    old, new = np.array([0.06, -0.15]), np.array([0.03, -0.13])
    core = SwingFootCore(params=SwingFootParams(horizontal_lead_time=lead))
    ts, _, ev = run_swing(core, lambda t: (new if t >= 0.35 else old, T), int(round(T / DT)))
    pos, vel = ev[:, 10:13], ev[:, 14:17]
    i_xy = int(round((T - lead) / DT))
    assert np.linalg.norm(pos[i_xy - 20, :2] - new) > 1e-5  # 10 ms before: not there yet
    np.testing.assert_allclose(pos[i_xy:, :2], np.tile(new, (len(ts) - i_xy, 1)), atol=1e-12)
    np.testing.assert_allclose(vel[i_xy:, :2], 0.0, atol=1e-9)
    assert pos[i_xy, 2] > 1e-3 and pos[-1, 2] == pytest.approx(0.0, abs=1e-12)


def test_velocity_output_is_the_derivative_of_position():
    core = SwingFootCore(params=SwingFootParams())
    ts, _, ev = run_swing(core, lambda t: ((0.1, -0.2), 0.6), 1200)
    pos, vel = ev[:, 10:13], ev[:, 14:17]
    fd = (pos[2:] - pos[:-2]) / (2 * DT)
    np.testing.assert_allclose(fd, vel[1:-1], atol=2e-3)  # O(a dt) at the profile's kinks


def test_retarget_mid_swing_is_continuous_and_lands_on_new_target():
    core = SwingFootCore(params=SwingFootParams())
    t_sw, T_old, T_new = 0.25, 0.6, 0.5
    old, new = np.array([0.10, -0.1225]), np.array([-0.12, -0.16])  # forward, then back

    def schedule(t):
        return (new, T_new) if t >= t_sw - 1e-12 else (old, T_old)

    ts, xs, ev = run_swing(core, schedule, int(round(T_new / DT)))
    i = int(round(t_sw / DT))
    pos, vel = ev[:, 10:13], ev[:, 14:17]
    # Finite differences across the switch match the velocity on both sides.
    for j in (i - 1, i):
        fd = (pos[j + 1] - pos[j]) / DT
        np.testing.assert_allclose(fd, 0.5 * (vel[j] + vel[j + 1]), atol=1e-3)
    # Velocity continuous: the jump is only one tick of acceleration.
    acc = ev[:, 17:20]
    assert np.max(np.abs(vel[i] - vel[i - 1])) <= np.max(np.abs(acc[i - 1 : i + 1])) * DT + 1e-9
    # A naive re-plan from the lift-off point would jump (what this test guards against).
    naive_x = RIGHT0[0] + (new[0] - RIGHT0[0]) * (3 * (t_sw / T_new) ** 2 - 2 * (t_sw / T_new) ** 3)
    assert abs(naive_x - pos[i, 0]) > 0.01
    # Lands on the new target, at the new T_ssp, with zero velocity, on the ground.
    np.testing.assert_allclose(pos[-1], [*new, 0.0], atol=1e-12)
    np.testing.assert_allclose(vel[-1], 0.0, atol=1e-12)
    assert xs[-1][20] == pytest.approx(T_new)
    assert np.all(pos[:, 2] >= 0.0)
    # z stayed continuous through the re-timing (no step larger than max |zdot| dt).
    assert np.max(np.abs(np.diff(pos[:, 2]))) <= np.max(np.abs(vel[:, 2])) * DT * 1.01


def test_many_retargets_keep_z_nonnegative_and_land():
    core = SwingFootCore(params=SwingFootParams(apex_height=0.08))
    rng = np.random.default_rng(3)
    times = [(0.05, 0.7), (0.15, 0.45), (0.3, 0.55), (0.42, 0.75), (0.745, 0.6)]
    changes = {
        int(round(t / DT)): (np.array([rng.uniform(-0.2, 0.2), rng.uniform(-0.3, -0.1)]), T)
        for t, T in times
    }
    state = {"target": np.array([0.0, -0.1225]), "T": 0.6}

    def schedule(t):
        c = changes.get(int(round(t / DT)))
        if c is not None:
            state["target"], state["T"] = c
        return state["target"], state["T"]

    ts, xs, ev = run_swing(core, schedule, int(round(0.75 / DT)))
    pos, vel = ev[:, 10:13], ev[:, 14:17]
    assert np.all(pos[:, 2] >= 0.0)
    assert np.max(np.abs(np.diff(pos, axis=0))) < 0.005  # no jumps at 2 kHz
    # The change at 0.745 s came inside the 0.02 s lock window: ignored. The foot lands at
    # 0.75 s on the target of the change at 0.42 s, at rest.
    assert xs[-1][20] == pytest.approx(0.75)
    np.testing.assert_allclose(pos[-1], [*changes[int(round(0.42 / DT))][0], 0.0], atol=1e-12)
    np.testing.assert_allclose(vel[-1], 0.0, atol=1e-12)


class _ScriptedGait(LeafSystem):
    """gait_phase of a walk in place: initial DSP, then SSP 0.6 s / DSP 0.3 s."""

    def __init__(self, t_init=0.3, t_ssp=0.6, t_dsp=0.3):
        super().__init__()
        self._t = (t_init, t_ssp, t_dsp)
        self.DeclareVectorOutputPort("gait_phase", GAIT_PHASE_SIZE, self._calc)

    def _calc(self, context, out: BasicVector):
        t_init, t_ssp, t_dsp = self._t
        t = context.get_time()
        if t < t_init:
            out.SetFromVector([0, 0, t, t_ssp, 0, 0.1225, 0, -0.1225, 0, 0, 0])
            return
        k, tau = divmod(t - t_init, t_ssp + t_dsp)
        k = int(k) + 1
        ssp = tau < t_ssp - 1e-12
        side = LEFT if k % 2 == 1 else RIGHT  # SSP 1: left support
        sup_y = side * 0.1225
        t_in = tau if ssp else tau - t_ssp
        out.SetFromVector([float(ssp), k, t_in, t_ssp, 0, sup_y, 0, -sup_y, side, 0.0, 0.0])


@pytest.mark.slow
def test_leaf_system_walk_in_place_holds_feet_in_dsp_and_support():
    builder = DiagramBuilder()
    gait_src = builder.AddSystem(_ScriptedGait())
    swing = builder.AddSystem(SwingFootTrajectory(params=SwingFootParams()))
    feet = builder.AddSystem(ConstantVectorSource(FEET))
    builder.Connect(gait_src.get_output_port(), swing.GetInputPort("gait_phase"))
    builder.Connect(feet.get_output_port(), swing.GetInputPort("foot_positions"))
    logs = {}
    for name in ("left_foot_pose", "right_foot_pose", "left_foot_velocity", "right_foot_velocity"):
        logs[name] = builder.AddSystem(VectorLogSink(swing.GetOutputPort(name).size(), DT))
        builder.Connect(swing.GetOutputPort(name), logs[name].get_input_port())
    logs["gait"] = builder.AddSystem(VectorLogSink(GAIT_PHASE_SIZE, DT))
    builder.Connect(gait_src.get_output_port(), logs["gait"].get_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(2.1)  # initial DSP, SSP 1 (right swings), DSP, SSP 2 (left swings), DSP
    ctx = sim.get_context()
    data = {k: v.FindLog(ctx).data().T for k, v in logs.items()}
    g = data["gait"]
    is_ssp, k = g[:, 0] > 0.5, np.round(g[:, 1])
    dsp = ~is_ssp
    for side in ("left", "right"):
        pose, vel = data[f"{side}_foot_pose"], data[f"{side}_foot_velocity"]
        assert np.all(vel[dsp] == 0.0)
        assert np.all(pose[:, 2] >= 0.0)
        assert np.max(np.abs(np.diff(pose, axis=0))) < 0.005  # continuous at 2 kHz
        support = is_ssp & ((k % 2 == 1) if side == "left" else (k % 2 == 0))
        assert np.all(vel[support] == 0.0)
        assert np.ptp(pose[support | dsp][:, :2], axis=0).max() < 1e-12  # in-place: never moves
    assert data["right_foot_pose"][is_ssp & (k == 1), 2].max() == pytest.approx(0.06, abs=1e-4)
    assert data["left_foot_pose"][is_ssp & (k == 2), 2].max() == pytest.approx(0.06, abs=1e-4)


def test_a_right_support_ssp_swings_the_left_foot():
    """The swing foot is the one opposite the gait phase's support side, whatever the SSP
    index: SSP 1 with the right foot in support (first_support: right) lifts the left foot."""
    core = SwingFootCore(params=SwingFootParams())
    target, T = np.array([0.05, 0.14]), 0.6
    x = core.initial_state()
    ev = []
    for i in range(int(round(T / DT)) + 1):
        g = gait(i * DT, k=1, T=T, fref=(0.0, 0.1225), side=RIGHT)
        x = core.advance(x, g, target, T, FEET)
        ev.append(core.evaluate(x, i * DT))
    ev = np.array(ev)
    assert ev[:, 2].max() == pytest.approx(0.06, abs=1e-4)  # the left foot lifts to the apex
    np.testing.assert_allclose(ev[-1, 0:3], [*target, 0.0], atol=1e-12)  # and lands on F_des
    np.testing.assert_allclose(ev[:, 10:13], np.tile([*RIGHT0, 0.0], (len(ev), 1)))  # support


def test_bad_parameters_and_inputs_are_refused():
    with pytest.raises(ValueError, match="apex_height"):
        SwingFootParams(apex_height=0.2).validate()
    with pytest.raises(ValueError, match="landing_time_source"):
        SwingFootParams(landing_time_source="pg").validate()
    core = SwingFootCore(params=SwingFootParams())
    x = core.initial_state()
    with pytest.raises(ValueError, match="gait_phase"):
        core.advance(x, gait(0.1) * np.nan, np.zeros(2), 0.6, FEET)
    with pytest.raises(ValueError, match="F_des"):
        core.advance(x, gait(0.1), np.array([np.nan, 0.0]), 0.6, FEET)
    with pytest.raises(ValueError, match="support side"):  # an SSP needs a support foot
        core.advance(x, gait(0.1, side=0.0), np.zeros(2), 0.6, FEET)
    with pytest.raises(ValueError, match="gait_phase has 8 entries"):
        core.advance(x, gait(0.1)[:8], np.zeros(2), 0.6, FEET)


def test_long_late_extension_retimes_linearly_and_still_lands():
    # T_ssp 0.6 -> 0.8 at 0.45 s: the continuous-rate phase would overshoot, so the phase is
    # re-timed linearly: z stays continuous and >= 0, and the foot lands at 0.8 s at rest.
    core = SwingFootCore(params=SwingFootParams())
    target = np.array([0.05, -0.15])

    def schedule(t):
        return target, (0.8 if t >= 0.45 - 1e-12 else 0.6)

    ts, xs, ev = run_swing(core, schedule, int(round(0.8 / DT)))
    z, zdot = ev[:, 12], ev[:, 16]
    assert np.all(z >= 0.0)
    assert np.max(np.abs(np.diff(z))) <= np.max(np.abs(zdot)) * DT * 1.01
    assert z[-1] == 0.0 and zdot[-1] == 0.0
    assert np.all(np.diff(z[int(round(0.45 / DT)) :]) <= 1e-15)  # keeps descending
    np.testing.assert_allclose(ev[-1, 10:12], target, atol=1e-12)


def test_params_load_from_yaml_and_unknown_fields_are_refused():
    from pydrake.common.yaml import yaml_load_typed

    p = yaml_load_typed(schema=SwingFootParams, data="apex_height: 0.055\nstance_z: 0.1585\n")
    assert p.apex_height == 0.055 and p.stance_z == 0.1585
    p.validate()
    with pytest.raises(RuntimeError, match="apex_hieght"):
        yaml_load_typed(schema=SwingFootParams, data="apex_hieght: 0.05\n")


def test_feet_on_the_ground_follow_the_footholds_at_the_rate_limit():
    speed = 0.5
    core = SwingFootCore(params=SwingFootParams(foothold_follow_speed=speed))
    target, T = np.array([0.08, -0.14]), 0.6
    n = int(round(T / DT))
    x = core.initial_state()
    for i in range(n + 1):  # SSP 1: the right foot swings; the generator reports its target
        x = core.advance(x, gait(i * DT, T=T), target, T, np.concatenate([LEFT0, target]))
    landed = np.array([0.03, -0.13])  # the measured landing, 5 cm short, replaces the target
    feet = np.concatenate([LEFT0, landed])
    xs = []
    for i in range(400):  # DSP
        x = core.advance(x, gait(i * DT, ssp=False, T=T), target, T, feet)
        xs.append(core.evaluate(x, i * DT)[10:12])
    xs = np.array(xs)
    steps = np.linalg.norm(np.diff(xs, axis=0), axis=1)
    assert steps.max() <= speed * DT * (1 + 1e-9)  # rate-limited: no jump of the IK target
    np.testing.assert_allclose(xs[-1], landed, atol=1e-12)  # and it gets there
    assert np.linalg.norm(xs[0] - target) < 2 * speed * DT  # starting from F_des
    np.testing.assert_allclose(core.evaluate(x, 0.0)[0:2], LEFT0)  # the other foot stays
    # speed 0: the landed foot is held on F_des
    hold = SwingFootCore(params=SwingFootParams(foothold_follow_speed=0.0))
    y = hold.initial_state()
    for i in range(n + 1):
        y = hold.advance(y, gait(i * DT, T=T), target, T, np.concatenate([LEFT0, target]))
    for i in range(50):
        y = hold.advance(y, gait(i * DT, ssp=False, T=T), target, T, feet)
    np.testing.assert_allclose(hold.evaluate(y, 0.0)[10:12], target)


def test_a_swing_ended_early_lands_where_it_was_commanded():
    core = SwingFootCore(params=SwingFootParams(foothold_follow_speed=0.0, horizontal_lead_time=0))
    target, T = np.array([0.08, -0.14]), 0.6
    n_end = int(round(0.45 / DT))  # the SSP ends at 0.45 s of 0.6 s (early touchdown)
    x = core.initial_state()
    for i in range(n_end + 1):
        x = core.advance(x, gait(i * DT, T=T), target, T, FEET)
    commanded = core.evaluate(x, n_end * DT)[10:13]
    assert np.linalg.norm(commanded[:2] - target) > 0.005  # still on its way, in the air
    assert commanded[2] > 0.005
    x = core.advance(x, gait(0.0, ssp=False, T=T), target, T, FEET)
    # held at the last commanded x, y (no jump to F_des), on the ground
    np.testing.assert_allclose(core.evaluate(x, 0.0)[10:13], [*commanded[:2], 0.0], atol=1e-12)


@pytest.mark.parametrize("follow", [False, True])
def test_measured_stance_yaw_is_held_and_the_swing_foot_turns_back_to_the_plan(follow):
    """With follow_measured_yaw the stance foot's yaw target is its measured yaw when the SSP
    begins (later changes of the measurement do not move it); in the next SSP that foot swings
    and turns from it back to foot_yaw along the height phase, landing on it. Without it both
    targets stay at foot_yaw."""
    p = SwingFootParams(follow_measured_yaw=follow)
    core = SwingFootCore(params=p, control_period=DT)
    T, n, n_dsp = 0.6, int(round(0.6 / DT)), int(round(0.3 / DT))
    x = core.initial_state()
    rows = []  # (SSP index, left yaw, right yaw)
    for k, side, fref in ((1, LEFT, (0.0, -0.1225)), (2, RIGHT, (0.0, 0.1225))):
        base = np.array([0.012, -0.008]) * k  # measured yaws when SSP k begins
        for i in range(n + 1 + n_dsp):
            t = i * DT if i <= n else (i - n) * DT
            measured = base if i == 0 else base + 0.05  # moves after the SSP began
            g = gait(t, k=k, T=T, ssp=i <= n, fref=fref, side=side)
            g[4:6] = (0.0, side * 0.1225)
            x = core.advance(x, g, np.asarray(fref), T, FEET, measured)
            ev = core.evaluate(x, t)
            rows.append((k, i <= n, ev[3], ev[13]))
    k, ssp, left, right = (np.array(c) for c in zip(*rows, strict=True))
    if not follow:
        assert np.all(left == p.foot_yaw) and np.all(right == p.foot_yaw)
        return
    ssp1, ssp2 = (k == 1) & ssp, (k == 2) & ssp
    np.testing.assert_array_equal(left[ssp1], 0.012)  # stance, latched when SSP 1 began
    np.testing.assert_array_equal(right[ssp2], -0.016)  # stance of SSP 2, latched at its start
    swing = left[ssp2]  # the left foot swings in SSP 2: from its latched yaw to foot_yaw
    assert swing[0] == pytest.approx(0.012, abs=1e-12)
    assert swing[-1] == pytest.approx(p.foot_yaw, abs=1e-12)
    assert np.all(np.diff(swing) <= 1e-15)  # monotone (smoothstep in the height phase)
