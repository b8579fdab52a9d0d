"""Whole-body IK: targets reached (checked by independent forward kinematics), tracking, ports."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

import models
from diagrams.robot_blocks import make_state_estimator, make_whole_body_ik
from diagrams.scenario import Scenario
from diagrams.tocabi_station import make_tocabi_station
from models import TOCABI
from systems.standing_pose import ik_for_standing, standing_targets
from systems.whole_body_ik import (
    IkTargets,
    WholeBodyIk,
    WholeBodyIkParams,
    WholeBodyIkSystem,
    rotation_error,
    rpy_to_matrix,
)

COM_HEIGHT = 0.86  # [m] walking height used in these tests (knees bent)
DT = 0.0005  # [s] IK update period (the plant step of the walking diagrams)
POS_TOL = 1e-3  # [m]
ROT_TOL = 1e-3  # [rad]


class ForwardKinematics:
    """A fresh plant and context, set from the IK's joint angles BY NAME plus its base pose."""

    def __init__(self):
        self.plant = MultibodyPlant(0.0)
        models.add_tocabi(self.plant)
        self.plant.Finalize()
        self.ctx = self.plant.CreateDefaultContext()

    def measure(self, q_joints, q_full):
        plant, ctx = self.plant, self.ctx
        pelvis = plant.GetBodyByName(models.PELVIS_BODY)
        plant.SetPositions(ctx, np.asarray(q_full))  # base pose (and a first guess of joints)
        for name, value in zip(models.ACTUATED_JOINT_NAMES, q_joints, strict=True):
            plant.GetJointByName(name).set_angle(ctx, float(value))
        com = plant.CalcCenterOfMassPositionInWorld(ctx)
        feet = [
            plant.GetFrameByName(f).CalcPoseInWorld(ctx)
            for f in (models.LEFT_SOLE_FRAME, models.RIGHT_SOLE_FRAME)
        ]
        return com, feet, pelvis.EvalPoseInWorld(ctx).rotation()


def rotation_angle(R_des, R) -> float:
    """Angle [rad] of R_des^T R."""
    return float(np.abs(R_des.inverse().multiply(R).ToAngleAxis().angle()))


def task_errors(fk: ForwardKinematics, targets: IkTargets, q_joints, q_full):
    com, feet, R_pelvis = fk.measure(q_joints, q_full)
    pos = [np.abs(com - targets.com).max()]
    rot = [rotation_angle(RollPitchYaw(targets.pelvis_rpy).ToRotationMatrix(), R_pelvis)]
    for X, target in zip(feet, (targets.left_foot, targets.right_foot), strict=True):
        pos.append(np.abs(X.translation() - target[:3]).max())
        rot.append(rotation_angle(RollPitchYaw(target[3:]).ToRotationMatrix(), X.rotation()))
    return max(pos), max(rot)


def shifted(**changes) -> IkTargets:
    t = standing_targets(com_height=COM_HEIGHT)
    for key, (index, delta) in changes.items():
        getattr(t, key)[index] += delta
    return t


POSES = {
    "com+x": shifted(com=(0, 0.05)),
    "com-x": shifted(com=(0, -0.05)),
    "com+y": shifted(com=(1, 0.05)),
    "com-y": shifted(com=(1, -0.05)),
    "left_lift_fwd": shifted(com=(1, 0.05), left_foot=(2, 0.06)),
    "left_fwd_10": shifted(left_foot=(0, 0.10)),
    "right_back_10": shifted(right_foot=(0, -0.10)),
    "right_lift_back": shifted(com=(1, -0.05), right_foot=(2, 0.06)),
    "right_out_10": shifted(right_foot=(1, -0.10)),
    "pelvis_yaw+": shifted(pelvis_rpy=(2, 0.1)),
    "pelvis_yaw-": shifted(pelvis_rpy=(2, -0.1), left_foot=(5, -0.1), right_foot=(5, -0.1)),
    "foot_roll_pitch": shifted(left_foot=(3, 0.05), right_foot=(4, -0.05)),
}
for _pose in ("left_lift_fwd", "right_lift_back"):  # a lifted foot also moved 10 cm
    _side = "left_foot" if _pose.startswith("left") else "right_foot"
    getattr(POSES[_pose], _side)[0] += 0.10 if _pose.startswith("left") else -0.10


@pytest.fixture(scope="module")
def ik() -> WholeBodyIk:
    return make_whole_body_ik(TOCABI)


@pytest.fixture(scope="module")
def fk() -> ForwardKinematics:
    return ForwardKinematics()


@pytest.fixture(scope="module")
def standing(ik):
    return ik_for_standing(com_height=COM_HEIGHT, ik=ik)


@pytest.mark.parametrize("name", list(POSES))
def test_ik_reaches_targets_verified_by_independent_fk(ik, fk, standing, name):
    targets = POSES[name]
    q_joints, info = ik.solve(targets, standing[1], max_iterations=30)
    assert info["converged"], info
    pos_err, rot_err = task_errors(fk, targets, q_joints, info["q"])
    assert pos_err < POS_TOL and rot_err < ROT_TOL, (name, pos_err, rot_err)
    # the upper body stays at its posture; the legs really moved away from it
    upper = [models.ACTUATED_JOINT_NAMES.index(n) for n in models.UPPER_BODY_JOINT_NAMES]
    np.testing.assert_array_equal(q_joints[upper], ik.posture[upper])


def test_standing_pose_reaches_com_height_with_flat_feet(ik, fk, standing):
    q_joints, q_full, info = standing
    targets = standing_targets(com_height=COM_HEIGHT)
    pos_err, rot_err = task_errors(fk, targets, q_joints, q_full)
    assert pos_err < 1e-4 and rot_err < 1e-4
    knees = [models.ACTUATED_JOINT_NAMES.index(f"{s}_Knee_Joint") for s in "LR"]
    assert np.all(q_joints[knees] > 0.3)  # knees bent forward, not a stretched singular leg
    with pytest.raises(RuntimeError, match="did not converge"):
        ik_for_standing(com_height=1.2, ik=make_whole_body_ik(TOCABI))  # beyond the legs' reach


def test_warm_started_tracking_of_a_moving_target_within_its_iteration_budget(fk, standing):
    """Walking-like targets at 2 kHz: each tick gets only its budget of Newton iterations."""
    params = WholeBodyIkParams(max_iterations_per_tick=1)
    ik = make_whole_body_ik(TOCABI, params=params)
    t = standing_targets(com_height=COM_HEIGHT)
    ik.solve(t, standing[1], max_iterations=30)
    dt, period = 0.0005, 1.8
    worst = (0.0, 0.0)
    for k in range(2400):  # 1.2 s: a sway of the CoM, a left foot swinging forward 10 cm
        s = 2.0 * np.pi * k * dt / period
        t.com[1] = 0.07 * np.sin(s)
        t.com[0] = 0.03 * np.sin(0.5 * s)
        t.left_foot[0] = 0.10 * np.sin(0.5 * s)
        t.left_foot[2] = 0.06 * max(0.0, np.sin(s))
        t.pelvis_rpy[2] = 0.05 * np.sin(0.5 * s)
        q_joints, info = ik.solve(t)
        assert info["iterations"] <= params.max_iterations_per_tick  # no catch-up needed
        if k % 40 == 0:
            errors = task_errors(fk, t, q_joints, info["q"])
            worst = (max(worst[0], errors[0]), max(worst[1], errors[1]))
    assert worst[0] < POS_TOL and worst[1] < ROT_TOL, worst  # (its cost: bench_walking.py)


def test_unreachable_com_height_degrades_gracefully(fk, standing):
    """CoM raised beyond the legs' reach: knees stop at their minimum, the feet stay on target,
    the CoM falls short, and the solution stays steady (no chatter) within the tick budget."""
    params = WholeBodyIkParams()
    ik = make_whole_body_ik(TOCABI, params=params)
    t = standing_targets(com_height=COM_HEIGHT)
    ik.solve(t, standing[1], max_iterations=30)
    knees = [models.ACTUATED_JOINT_NAMES.index(f"{s}_Knee_Joint") for s in "LR"]
    previous = None
    for k in range(300):
        t.com[2] = COM_HEIGHT + 0.0005 * min(k, 200)  # up to 0.96 m: out of reach
        q_joints, info = ik.solve(t)
        assert np.all(np.isfinite(q_joints))
        assert np.all(q_joints[knees] >= params.min_knee_angle - 1e-12)
        assert info["iterations"] <= params.max_iterations_per_tick or k < 5
        if k > 250:
            assert np.abs(q_joints - previous).max() < 1e-3  # steady, no chatter
        previous = q_joints
    np.testing.assert_allclose(q_joints[knees], params.min_knee_angle, atol=1e-9)
    com, feet, _ = fk.measure(q_joints, info["q"])
    assert t.com[2] - com[2] > 0.02  # the CoM gives way ...
    for X, target in zip(feet, (t.left_foot, t.right_foot), strict=True):
        assert np.abs(X.translation() - target[:3]).max() < POS_TOL  # ... the feet do not


def _ik_diagram(targets: IkTargets, *, initial_positions=None, update_period=DT):
    builder = DiagramBuilder()
    ik_sys = builder.AddSystem(
        WholeBodyIkSystem(
            ik=make_whole_body_ik(TOCABI),
            update_period=update_period,
            initial_positions=initial_positions,
        )
    )
    sources = {}
    for port, value in (
        ("com_target", targets.com),
        ("left_foot_target", targets.left_foot),
        ("right_foot_target", targets.right_foot),
        ("pelvis_orientation_target", targets.pelvis_rpy),
    ):
        sources[port] = builder.AddSystem(ConstantVectorSource(np.array(value, dtype=float)))
        builder.Connect(sources[port].get_output_port(), ik_sys.GetInputPort(port))
    diagram = builder.Build()
    return diagram, ik_sys, sources


def _set_source(sources, port, root, value) -> None:
    source = sources[port]
    source.get_mutable_source_value(source.GetMyMutableContextFromRoot(root)).set_value(value)


def test_system_output_follows_inputs_at_the_same_instant_with_fd_velocity(fk):
    """No sample delay: changing an input changes the output at the same context time; the
    velocity is the finite difference to the solve stored by the previous tick's update."""
    t0 = standing_targets(com_height=COM_HEIGHT)
    diagram, ik_sys, sources = _ik_diagram(t0)
    simulator = Simulator(diagram)
    ctx = simulator.get_mutable_context()
    ik_ctx = ik_sys.GetMyContextFromRoot(ctx)
    x0 = ik_sys.GetOutputPort("desired_state").Eval(ik_ctx).copy()
    assert x0.shape == (66,)
    n = len(models.ACTUATED_JOINT_NAMES)
    posture = ik_sys.ik.posture
    upper = [models.ACTUATED_JOINT_NAMES.index(nm) for nm in models.UPPER_BODY_JOINT_NAMES]
    np.testing.assert_array_equal(x0[upper], posture[upper])
    np.testing.assert_array_equal(x0[n:], 0.0)  # first call: no history, zero velocity
    assert ik_sys.GetOutputPort("ik_status").Eval(ik_ctx)[0] > 2  # cold start: catch-up

    simulator.AdvanceTo(DT)  # the update at t = 0 stores the solve of t = 0
    t1 = shifted(com=(1, 0.002))
    _set_source(sources, "com_target", ctx, t1.com)
    x1 = ik_sys.GetOutputPort("desired_state").Eval(ik_ctx).copy()
    status = ik_sys.GetOutputPort("ik_status").Eval(ik_ctx)
    assert status[1] < 1e-4 and status[2] < 1e-4
    assert status[0] <= ik_sys.ik.params.max_iterations_per_tick  # warm-started
    # the output solves the NEW targets (independent FK with the IK's own base pose)
    pos_err, _ = task_errors(fk, t1, x1[:n], ik_sys.ik.last_solution)
    assert pos_err < POS_TOL
    # desired velocity = finite difference of the two solutions
    np.testing.assert_allclose(x1[n:], (x1[:n] - x0[:n]) / DT, atol=1e-9)
    assert np.abs(x1[n:]).max() > 0.01  # the legs did move


def test_system_memory_is_in_the_context_so_a_clone_branches_the_ik():
    """Two branches from one cloned Context run the same ticks to the same bits; a context
    taken back to an earlier time restarts the velocity history (v = 0)."""
    t0 = standing_targets(com_height=COM_HEIGHT)
    _, q_start, _ = ik_for_standing(com_height=COM_HEIGHT, ik=make_whole_body_ik(TOCABI))
    diagram, ik_sys, sources = _ik_diagram(t0, initial_positions=q_start)
    n = len(models.ACTUATED_JOINT_NAMES)

    def run(context, ticks):
        """Tick the IK with a CoM moving left; (desired states, iterations) per tick. The
        times are the update times (k DT, as Drake computes periodic events)."""
        simulator = Simulator(diagram, context)
        out, iterations = [], []
        for k in ticks:
            t = k * DT
            simulator.AdvanceTo(t)  # the update at t - DT stores the previous tick's solve
            _set_source(sources, "com_target", context, t0.com + [0.0, 0.2 * t, 0.0])
            ik_ctx = ik_sys.GetMyContextFromRoot(context)
            out.append(ik_sys.GetOutputPort("desired_state").Eval(ik_ctx).copy())
            iterations.append(ik_sys.GetOutputPort("ik_status").Eval(ik_ctx)[0])
        return np.array(out), iterations

    root = diagram.CreateDefaultContext()
    _, first_iterations = run(root, range(20))
    assert first_iterations[0] <= ik_sys.ik.params.max_iterations_per_tick  # primed warm start
    snapshot = root.Clone()
    a, _ = run(root, range(20, 40))
    b, _ = run(snapshot.Clone(), range(20, 40))
    np.testing.assert_array_equal(a, b)
    assert np.abs(a[1:, n:]).max() > 0.01  # the legs move: the velocity history matters
    np.testing.assert_allclose(a[-1, n:], (a[-1, :n] - a[-2, :n]) / DT, atol=1e-9)
    back = snapshot.Clone()
    back.SetTime(0.0)  # time went back: no finite difference on this solve
    ik_ctx = ik_sys.GetMyContextFromRoot(back)
    np.testing.assert_array_equal(ik_sys.GetOutputPort("desired_state").Eval(ik_ctx)[n:], 0.0)


def test_output_holds_between_updates_when_the_plant_steps_faster():
    """With a control period of two plant steps, the desired state read half-way between two
    updates is the one of the last update (a zero-order hold), also when it is recomputed
    there; the finite-difference velocity uses the update times."""
    t0 = standing_targets(com_height=COM_HEIGHT)
    _, q_start, _ = ik_for_standing(com_height=COM_HEIGHT, ik=make_whole_body_ik(TOCABI))
    period = 2 * DT
    diagram, ik_sys, sources = _ik_diagram(t0, initial_positions=q_start, update_period=period)
    n = len(models.ACTUATED_JOINT_NAMES)
    context = diagram.CreateDefaultContext()
    simulator = Simulator(diagram, context)
    outputs = []
    for k in range(6):
        simulator.AdvanceTo(k * period)
        _set_source(sources, "com_target", context, t0.com + [0.0, 0.002 * k, 0.0])
        ik_ctx = ik_sys.GetMyContextFromRoot(context)
        at_update = ik_sys.GetOutputPort("desired_state").Eval(ik_ctx).copy()
        simulator.AdvanceTo(k * period + DT)  # a plant step between two updates
        held = ik_sys.GetOutputPort("desired_state").Eval(ik_ctx).copy()
        np.testing.assert_array_equal(held, at_update)
        context.SetAllCacheEntriesOutOfDate()  # recomputed off the update time: the same
        np.testing.assert_array_equal(ik_sys.GetOutputPort("desired_state").Eval(ik_ctx), held)
        outputs.append(at_update)
    a = np.array(outputs)
    assert np.abs(a[-1, n:]).max() > 0.01  # the legs move
    np.testing.assert_allclose(a[-1, n:], (a[-1, :n] - a[-2, :n]) / period, atol=1e-9)


def test_an_extra_evaluation_inside_a_tick_changes_nothing():
    """The output is a function of the Context: evaluating it at other inputs in between (as a
    logger does before an upstream update changes the inputs of the same tick) leaves the
    following ticks bit for bit the same."""
    t0 = standing_targets(com_height=COM_HEIGHT)
    _, q_start, _ = ik_for_standing(com_height=COM_HEIGHT, ik=make_whole_body_ik(TOCABI))
    diagram, ik_sys, sources = _ik_diagram(t0, initial_positions=q_start)

    def run(extra_evaluation_at: int | None):
        context = diagram.CreateDefaultContext()
        simulator = Simulator(diagram, context)
        out = []
        for k in range(12):
            simulator.AdvanceTo(k * DT)
            ik_ctx = ik_sys.GetMyContextFromRoot(context)
            if k == extra_evaluation_at:  # a read at a far target the IK cannot finish
                _set_source(sources, "com_target", context, t0.com + [0.0, 0.08, 0.0])
                ik_sys.GetOutputPort("desired_state").Eval(ik_ctx)
            _set_source(sources, "com_target", context, t0.com + [0.0, 0.004 * k, 0.0])
            out.append(ik_sys.GetOutputPort("desired_state").Eval(ik_ctx).copy())
        return np.array(out)

    np.testing.assert_array_equal(run(extra_evaluation_at=5), run(extra_evaluation_at=None))


def test_bad_inputs_are_refused_with_the_field_name(ik):
    t = standing_targets(com_height=COM_HEIGHT)
    t.left_foot[2] = np.nan
    with pytest.raises(ValueError, match="left_foot_target"):
        ik.solve(t)
    with pytest.raises(ValueError, match="com_target"):
        ik.solve(IkTargets(com=np.zeros(2)))
    with pytest.raises(ValueError, match="whole_body_ik.damping"):
        WholeBodyIkParams(damping=-1.0).validate()
    with pytest.raises(ValueError, match="max_iterations_per_tick"):
        make_whole_body_ik(TOCABI, params=WholeBodyIkParams(max_iterations_per_tick=0))


def test_fast_rotation_helpers_match_drake():
    rng = np.random.default_rng(7)
    for _ in range(50):
        rpy_a, rpy_b = rng.uniform(-1.5, 1.5, 3), rng.uniform(-1.5, 1.5, 3)
        R_a = RollPitchYaw(rpy_a).ToRotationMatrix()
        R_b = RollPitchYaw(rpy_b).ToRotationMatrix()
        np.testing.assert_allclose(rpy_to_matrix(rpy_a), R_a.matrix(), atol=1e-14)
        aa = R_a.multiply(R_b.inverse()).ToAngleAxis()  # log(R_a R_b^T), world frame
        np.testing.assert_allclose(
            rotation_error(R_a.matrix(), R_b.matrix()), aa.angle() * aa.axis(), atol=1e-9
        )
    half_turn = RotationMatrix.MakeZRotation(np.pi).matrix()
    np.testing.assert_allclose(np.abs(rotation_error(half_turn, np.eye(3))), [0, 0, np.pi])


@pytest.mark.slow
def test_ik_drives_the_simulated_robot_onto_its_left_foot():
    """Closed loop IK -> joint PD station -> estimator: a 4 cm CoM shift to the left is
    realised on the robot, and the measured ZMP and foot loads follow it."""
    station = make_tocabi_station(scenario=Scenario())
    builder = DiagramBuilder()
    robot = builder.AddSystem(station.diagram)
    ik = make_whole_body_ik(TOCABI)
    _, q_full, _ = ik_for_standing(com_height=COM_HEIGHT, ik=ik)
    ik_sys = builder.AddSystem(
        WholeBodyIkSystem(ik=ik, update_period=station.plant.time_step(), initial_positions=q_full)
    )
    estimator = builder.AddSystem(make_state_estimator(TOCABI, plant=station.plant))
    builder.Connect(robot.GetOutputPort("state"), estimator.GetInputPort("state"))
    builder.Connect(
        robot.GetOutputPort("contact_results"), estimator.GetInputPort("contact_results")
    )
    builder.Connect(ik_sys.GetOutputPort("desired_state"), robot.GetInputPort("desired_state"))
    t = standing_targets(com_height=COM_HEIGHT)
    shift = np.array([0.0, 0.04, 0.0])
    com = np.column_stack([t.com, t.com, t.com + shift, t.com + shift])
    trajectory = PiecewisePolynomial.CubicShapePreserving([0.0, 0.3, 1.3, 2.0], com, True)
    source = builder.AddSystem(TrajectorySource(trajectory))
    builder.Connect(source.get_output_port(), ik_sys.GetInputPort("com_target"))
    for port, value in (
        ("left_foot_target", t.left_foot),
        ("right_foot_target", t.right_foot),
        ("pelvis_orientation_target", t.pelvis_rpy),
    ):
        constant = builder.AddSystem(ConstantVectorSource(np.array(value)))
        builder.Connect(constant.get_output_port(), ik_sys.GetInputPort(port))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    station.plant.SetPositions(station.plant.GetMyMutableContextFromRoot(ctx), q_full)
    Simulator(diagram, ctx).AdvanceTo(2.0)
    out = {
        name: estimator.GetOutputPort(name).Eval(estimator.GetMyContextFromRoot(ctx))
        for name in ("com", "zmp", "left_foot_wrench", "right_foot_wrench", "contact")
    }
    np.testing.assert_allclose(out["com"], t.com + shift, atol=0.01)
    assert out["zmp"][1] > 0.02  # the centre of pressure moved left with the CoM
    assert out["left_foot_wrench"][5] > out["right_foot_wrench"][5] + 30.0
    np.testing.assert_array_equal(out["contact"], [1.0, 1.0])


def test_params_load_from_yaml():
    params = yaml_load_typed(
        schema=WholeBodyIkParams, data="max_iterations_per_tick: 1\nfoot_task_weight: 4.0\n"
    )
    assert params.max_iterations_per_tick == 1 and params.foot_task_weight == 4.0
    params.validate()
