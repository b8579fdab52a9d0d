"""The Meshcat recording: a static HTML whose animation moves the robot's bodies and the
markers, with the push arrow visible only while pushing."""

import numpy as np
import pytest
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.scenario import Scenario
from diagrams.tocabi_station import build_standing_simulation, simulate_standing
from systems.meshcat_recording import (
    CAMERA_IN_WORLD,
    CAMERA_TARGET,
    MarkerRecorder,
    read_html_commands,
    read_recorded_animation,
    save_recording,
    start_recording,
)
from systems.push import Push


@pytest.fixture(scope="module")
def meshcat():
    return Meshcat()


def test_marker_recorder_animates_points_and_arrows(meshcat, tmp_path):
    meshcat.Delete()
    builder = DiagramBuilder()
    markers = builder.AddSystem(MarkerRecorder(meshcat=meshcat, publish_period=0.1))
    point = builder.AddSystem(ConstantVectorSource([0.2, -0.1]))
    builder.Connect(point.get_output_port(), markers.add_point("zmp"))
    arrow = builder.AddSystem(ConstantVectorSource([0, 0, 1.0, 0, 0, 0]))  # zero force
    builder.Connect(arrow.get_output_port(), markers.add_arrow("force"))
    simulator = Simulator(builder.Build())
    start_recording(meshcat, publish_period=0.1)
    simulator.AdvanceTo(0.5)
    html = save_recording(meshcat, tmp_path / "markers.html").read_text()
    tracks = read_recorded_animation(html)
    positions = tracks["/markers/zmp"][".position"]
    assert len(positions) >= 5
    np.testing.assert_allclose(positions[-1][1], [0.2, -0.1, 0.003])
    assert not any(v for _, v in tracks["/markers/force"][".visible"])  # no force, no arrow


def test_recording_opens_with_the_camera_on_the_robot(meshcat, tmp_path):
    meshcat.Delete()
    start_recording(meshcat, publish_period=0.1)
    html = save_recording(meshcat, tmp_path / "camera.html").read_text()
    commands = [c for c in read_html_commands(html) if isinstance(c, dict)]
    position = [
        c["value"]
        for c in commands
        if c.get("type") == "set_property"
        and c.get("path") == "/Cameras/default/rotated/<object>"
        and c.get("property") == "position"
    ]
    target = [c["value"] for c in commands if c.get("type") == "set_target"]
    x, y, z = CAMERA_IN_WORLD  # three.js is y up: (x, z, -y)
    np.testing.assert_allclose(position[-1], [x, z, -y])
    tx, ty, tz = CAMERA_TARGET
    np.testing.assert_allclose(target[-1], [tx, tz, -ty])
    # the robot (about the origin, 1.6 m tall) is in view: within 3 m of the camera
    assert np.linalg.norm(np.subtract(CAMERA_IN_WORLD, CAMERA_TARGET)) < 3.0


@pytest.mark.slow
def test_html_holds_robot_and_marker_animation(meshcat, tmp_path):
    meshcat.Delete()
    scenario = Scenario(name="recording", output_dir=str(tmp_path))
    scenario.duration = 1.0
    scenario.pushes = [Push(magnitude=75.0, direction_deg=270.0, duration=0.2, start_time=0.5)]
    sim = build_standing_simulation(scenario=scenario, meshcat=meshcat)
    outcome, _ = simulate_standing(sim)
    assert outcome.survived
    path = save_recording(meshcat, scenario.html_path())
    html = path.read_text()
    assert "<html" in html.lower() and "viewer.handle_command" in html
    tracks = read_recorded_animation(html)
    fps = 1.0 / scenario.visualization.publish_period
    body_paths = [p for p in tracks if p.startswith("/drake/illustration/") and "Pelvis" in p]
    assert body_paths, sorted(tracks)[:10]
    pelvis = tracks[body_paths[0]][".position"]
    assert len(pelvis) >= 0.9 * fps * scenario.duration  # a frame per period
    xs = np.array([v[0] for _, v in pelvis])
    assert xs.max() - xs.min() > 1e-3  # the pushed robot moves in the recording
    n_bodies = sum(p.startswith("/drake/illustration/") for p in tracks)
    assert n_bodies >= 30  # every link is animated
    com = tracks["/markers/com_ground"][".position"]
    assert all(abs(v[2] - 0.003) < 1e-9 for _, v in com)  # on the ground
    visible = dict(tracks["/markers/push"][".visible"])
    on = sorted(frame for frame, v in visible.items() if v)
    assert on and on[0] / fps >= 0.5 - 1e-9 and on[-1] / fps < 0.7  # only while pushing
    assert not visible[max(visible)]
