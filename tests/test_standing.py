"""TOCABI standing on the station: still under PD + gravity compensation, survives a moderate
push, falls cleanly under a far larger one. Plus the fall detector's checks."""

import math

import numpy as np
import pytest

import models
from diagrams.scenario import Scenario
from diagrams.tocabi_station import (
    build_standing_simulation,
    make_tocabi_station,
    simulate_standing,
)
from systems.fall_detector import FallDetectorParams, fall_reason
from systems.push import Push


def _run(duration, pushes=()):
    scenario = Scenario(name="test_standing", pushes=list(pushes))
    scenario.duration = duration
    scenario.recording.enabled = False
    sim = build_standing_simulation(scenario=scenario)
    outcome, root = simulate_standing(sim)
    return sim, outcome, root


def test_fall_reason_thresholds():
    params = FallDetectorParams(min_pelvis_height=0.55, max_tilt_deg=40.0)
    assert fall_reason(params, pelvis_height=0.93, tilts=[0.0, 0.1]) is None
    assert "pelvis height" in fall_reason(params, pelvis_height=0.5, tilts=[0.0, 0.0])
    assert "tilt" in fall_reason(params, pelvis_height=0.9, tilts=[0.0, math.radians(41)])
    assert fall_reason(params, pelvis_height=float("nan"), tilts=[0.0]) == "non-finite state"
    with pytest.raises(ValueError, match="max_tilt_deg"):
        FallDetectorParams(max_tilt_deg=-5.0).validate()


def test_fall_detector_ports_on_a_tilted_robot():
    scenario = Scenario(name="tilted")
    scenario.recording.enabled = False
    sim = build_standing_simulation(scenario=scenario)
    root = sim.diagram.CreateDefaultContext()
    sim.station.set_initial_state(root)
    station_context = sim.station.diagram.GetMyContextFromRoot(root)
    out = sim.station.diagram
    assert out.GetOutputPort("fallen").Eval(station_context)[0] == 0.0
    com = out.GetOutputPort("com").Eval(station_context)
    assert 0.85 < com[2] < 0.95  # walking-ready CoM height above the sole
    # Tip the whole robot 50 deg about x: the detector reports the fall and the tilt.
    plant = sim.station.plant
    plant_context = plant.GetMyMutableContextFromRoot(root)
    q = plant.GetPositions(plant_context)
    half = math.radians(50.0) / 2
    q[:4] = [math.cos(half), math.sin(half), 0.0, 0.0]
    plant.SetPositions(plant_context, q)
    assert out.GetOutputPort("fallen").Eval(station_context)[0] == 1.0
    assert out.GetOutputPort("tilt").Eval(station_context)[0] == pytest.approx(2 * half)


@pytest.mark.slow
def test_stands_still_on_gravity_compensation():
    sim, outcome, root = _run(3.0)
    assert outcome.survived and outcome.end_time == pytest.approx(3.0)
    _, com = sim.log(root, "com")
    drift = np.max(np.linalg.norm(com[:, :2] - com[0, :2], axis=1))
    print(f"CoM drift over 3 s: {drift * 1e3:.2f} mm")
    assert drift < 5e-3
    # Distributed sole support: at rest the centre of pressure of the 16 sole contacts is
    # under the CoM and the normal forces carry the weight.
    station_context = sim.station.diagram.GetMyContextFromRoot(root)
    contacts = sim.station.diagram.GetOutputPort("contact_results").Eval(station_context)
    points, normal = [], []
    for i in range(contacts.num_point_pair_contacts()):
        info = contacts.point_pair_contact_info(i)
        points.append(info.contact_point()[:2])
        normal.append(abs(info.contact_force()[2]))
    points, normal = np.array(points), np.array(normal)
    assert len(normal) == 16
    weight = sim.station.plant.CalcTotalMass(sim.station.plant.CreateDefaultContext()) * 9.81
    assert normal.sum() == pytest.approx(weight, rel=0.01)
    cop = normal @ points / normal.sum()
    np.testing.assert_allclose(cop, com[-1, :2], atol=2e-3)


@pytest.mark.slow
def test_moderate_push_from_the_front_is_survived():
    push = Push(magnitude=75.0, direction_deg=270.0, duration=0.2, start_time=1.0)  # 15 N s
    sim, outcome, root = _run(3.0, [push])
    assert outcome.survived, str(outcome)
    _, com = sim.log(root, "com")
    # The push moved the CoM backwards (so it was felt), and the robot came back.
    assert com[:, 0].min() < com[0, 0] - 0.005
    assert abs(com[-1, 0] - com[0, 0]) < 0.02


@pytest.mark.slow
def test_far_larger_push_ends_in_fell_cleanly():
    push = Push(magnitude=500.0, direction_deg=270.0, duration=0.2, start_time=0.5)  # 100 N s
    sim, outcome, root = _run(3.0, [push])
    assert outcome.fell and outcome.end_time < 3.0, str(outcome)
    assert "tilt" in outcome.reason or "pelvis" in outcome.reason
    x = sim.station.plant.GetPositionsAndVelocities(sim.station.plant.GetMyContextFromRoot(root))
    assert np.all(np.isfinite(x))


def test_station_ports_and_resolved_pushes():
    scenario = Scenario(name="ports")
    scenario.recording.enabled = False
    scenario.pushes = [Push(magnitude=50.0, ssp_index=2, fraction_left=0.5)]
    with pytest.raises(ValueError, match="resolve"):
        make_tocabi_station(scenario=scenario)
    resolved = [p.resolved(lambda k: 1.0 + 0.9 * (k - 1), 0.6) for p in scenario.pushes]
    station = make_tocabi_station(scenario=scenario, feedforward_input=True, pushes=resolved)
    diagram = station.diagram
    assert diagram.GetInputPort("desired_state").size() == 66
    assert diagram.GetInputPort("actuation_feedforward").size() == 33
    assert diagram.GetInputPort("support_shares").size() == 2
    assert diagram.GetOutputPort("state").size() == 40 + 39
    context = diagram.CreateDefaultContext()
    context.SetTime(1.9 + 0.3 + 0.1)  # SSP 2 starts at 1.9 s; half of 0.6 s left at 2.2 s
    force = diagram.GetOutputPort("push_force").Eval(context)
    np.testing.assert_allclose(force, [-50.0, 0.0, 0.0], atol=1e-9)
    context.SetTime(2.19)
    assert np.all(diagram.GetOutputPort("push_force").Eval(context) == 0.0)


def test_initial_pose_offset_and_yaw():
    scenario = Scenario(name="moved")
    scenario.recording.enabled = False
    scenario.initial_pose.feet_midpoint_xy = [0.5, -0.2]
    scenario.initial_pose.yaw_deg = 90.0
    station = make_tocabi_station(scenario=scenario)
    root = station.diagram.CreateDefaultContext()
    station.set_initial_state(root)
    plant = station.plant
    context = plant.GetMyContextFromRoot(root)
    soles = [
        plant.GetFrameByName(name).CalcPoseInWorld(context).translation()
        for name in (models.LEFT_SOLE_FRAME, models.RIGHT_SOLE_FRAME)
    ]
    np.testing.assert_allclose(0.5 * (soles[0] + soles[1]), [0.5, -0.2, 0.0], atol=1e-9)
    assert soles[0][0] < soles[1][0] - 0.1  # facing +y, the left foot is on the -x side
