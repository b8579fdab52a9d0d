"""Headless Meshcat recording, exported as a self-contained HTML file, plus animated markers.

- :class:`RecordingParams`: on/off, markers, HTML path (the frame period and the geometry
  layers are Drake's ``VisualizationConfig``, applied by the station).
- :class:`MarkerRecorder`: LeafSystem sampling its input ports at the publish period and
  animating markers under ``/markers/<name>`` (out of ``/drake/illustration``). Meshcat
  recordings cannot change geometry over time, so every marker's geometry is created once in
  ``add_*`` and only its pose, ``scale`` and ``visible`` are animated. A new marker is
  one call of ``add_point`` / ``add_arrow`` before ``Build()``.
  - ``add_point(name, ...)``: input (2: x, y on the ground, or 3: x, y, z); hidden while the
    input is not finite.
  - ``add_arrow(name, ...)``: input (6: application point xyz, force xyz [N]); drawn ending at
    the point, length ``metres_per_newton`` * |F|; visible only while |F| > ``min_force``.
- :func:`start_recording` / :func:`save_recording`: the camera framing the robot and
  StartRecording, then StopRecording +
  PublishRecording + StaticHtml written to a file that plays in a browser with no server.
- :func:`read_recorded_animation`: decodes the HTML's embedded msgpack commands and returns
  the animation tracks per scene path (used by the tests).
"""

import base64
import re
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.geometry import Cylinder, Rgba
from pydrake.geometry import Sphere as SphereShape
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from systems.validation import require_finite, require_length, require_positive

MARKER_ROOT = "/markers"
# The camera the recording opens with: in front of the robot's right side, looking at its
# hips, so that a humanoid walking in place about the world origin fills the view.
CAMERA_IN_WORLD = (1.0, -1.6, 1.0)  # [m] camera position, world (z up)
CAMERA_TARGET = (-0.1, 0.0, 0.7)  # [m] point looked at, world


@dataclass
class RecordingParams:
    """Meshcat recording options."""

    enabled: bool = True  # [-] record the run to a self-contained HTML file
    markers: bool = True  # [-] CoM, CP, ZMP, footstep and push markers
    html_path: str | None = None  # [path] None = <output_dir>/<scenario name>.html
    # the camera the recording opens with [m], world frame (z up)
    camera_position: list[float] = field(default_factory=lambda: list(CAMERA_IN_WORLD))
    camera_target: list[float] = field(default_factory=lambda: list(CAMERA_TARGET))

    def validate(self, prefix: str = "recording") -> None:
        if self.html_path is not None and not str(self.html_path).endswith(".html"):
            raise ValueError(f"{prefix}.html_path = {self.html_path!r}: must end in .html")
        for name in ("camera_position", "camera_target"):
            require_length(f"{prefix}.{name}", getattr(self, name), 3)
            require_finite(f"{prefix}.{name}", getattr(self, name))


def start_recording(
    meshcat,
    *,
    publish_period: float,
    camera_in_world=CAMERA_IN_WORLD,
    camera_target=CAMERA_TARGET,
) -> None:
    """Point the camera at the robot, then start recording at 1 / publish_period frames per
    second (not sent live). The recording opens with this camera pose."""
    meshcat.SetCameraPose(np.asarray(camera_in_world, float), np.asarray(camera_target, float))
    meshcat.StartRecording(
        frames_per_second=1.0 / publish_period, set_visualizations_while_recording=False
    )


def save_recording(meshcat, html_path: str | Path) -> Path:
    """Stop recording, publish it as the animation and write the static HTML file."""
    meshcat.StopRecording()
    meshcat.PublishRecording()
    path = Path(html_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    return path


def _rotation_z_to(direction: np.ndarray) -> RotationMatrix:
    """A rotation taking the z axis onto the unit vector ``direction``."""
    z = direction / np.linalg.norm(direction)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return RotationMatrix(np.column_stack([x, y, z]))


class MarkerRecorder(LeafSystem):
    """Markers animated from input ports, sampled every ``publish_period`` seconds."""

    def __init__(self, *, meshcat, publish_period: float, root: str = MARKER_ROOT):
        super().__init__()
        require_positive("publish_period", publish_period, unit="s")
        self._meshcat = meshcat
        self._root = root.rstrip("/")
        self._markers: list[tuple[str, str, object, dict]] = []  # (kind, path, port, opts)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._publish)

    def add_point(
        self,
        name: str,
        *,
        size: int = 2,
        on_ground: bool = False,
        radius: float = 0.03,
        rgba: Rgba = Rgba(0.9, 0.1, 0.1, 1.0),  # noqa: B008 (immutable value type)
        ground_height: float = 0.003,
    ):
        """A sphere at the input point. Size 2 (x, y), or ``on_ground``: drawn on the ground
        at ``ground_height`` (a ground projection); else size 3 (x, y, z)."""
        if size not in (2, 3):
            raise ValueError(f"marker {name!r}: size = {size}: must be 2 or 3")
        path = f"{self._root}/{name}"
        self._meshcat.SetObject(path, SphereShape(radius), rgba)
        port = self.DeclareVectorInputPort(name, size)
        opts = {"z": ground_height, "on_ground": on_ground or size == 2}
        self._markers.append(("point", path, port, opts))
        return port

    def add_arrow(
        self,
        name: str,
        *,
        metres_per_newton: float = 0.004,
        radius: float = 0.015,
        min_force: float = 1e-6,
        rgba: Rgba = Rgba(1.0, 0.5, 0.0, 1.0),  # noqa: B008 (immutable value type)
    ):
        """A force arrow: input (6: point xyz, force xyz); the arrow ends at the point."""
        require_positive(f"marker {name!r}: metres_per_newton", metres_per_newton)
        path = f"{self._root}/{name}"
        # Unit-length shaft along +z from 0 to 1 (scaled in z by the length) and a head.
        self._meshcat.SetObject(f"{path}/shaft", Cylinder(radius, 1.0), rgba)
        self._meshcat.SetObject(f"{path}/head", SphereShape(2.0 * radius), rgba)
        self._meshcat.SetProperty(path, "visible", False)  # hidden until a force acts
        port = self.DeclareVectorInputPort(name, 6)
        opts = {"scale": metres_per_newton, "min_force": min_force}
        self._markers.append(("arrow", path, port, opts))
        return port

    def _publish(self, context):
        t = context.get_time()
        mc = self._meshcat
        for kind, path, port, opts in self._markers:
            if not port.HasValue(context):
                continue
            u = port.Eval(context)
            if kind == "point":
                p = np.array([u[0], u[1], opts["z"] if opts["on_ground"] else u[2]])
                visible = bool(np.all(np.isfinite(p)))
                if visible:
                    mc.SetTransform(path, RigidTransform(p), time_in_recording=t)
                mc.SetProperty(path, "visible", visible, time_in_recording=t)
            else:
                point, force = np.asarray(u[:3]), np.asarray(u[3:])
                magnitude = float(np.linalg.norm(force)) if np.all(np.isfinite(u)) else 0.0
                visible = magnitude > opts["min_force"]
                if visible:
                    length = opts["scale"] * magnitude
                    R = _rotation_z_to(force)
                    tail = point - length * force / magnitude
                    mc.SetTransform(path, RigidTransform(R, tail), time_in_recording=t)
                    # Drake's Cylinder is along its z axis: scale the shaft node in z.
                    mc.SetTransform(f"{path}/shaft", RigidTransform([0, 0, 0.5 * length]), t)
                    mc.SetProperty(f"{path}/shaft", "scale", [1.0, 1.0, length], t)
                    mc.SetTransform(f"{path}/head", RigidTransform([0, 0, length]), t)
                mc.SetProperty(path, "visible", visible, time_in_recording=t)


# --- reading a static HTML back (tests, tools) -------------------------------------------


def _msgpack_decode(data: bytes):
    """Minimal msgpack decoder for the commands Meshcat embeds in its static HTML."""

    def read(i):
        b = data[i]
        if b <= 0x7F:
            return b, i + 1
        if 0x80 <= b <= 0x8F:
            return read_map(b & 0x0F, i + 1)
        if 0x90 <= b <= 0x9F:
            return read_array(b & 0x0F, i + 1)
        if 0xA0 <= b <= 0xBF:
            n = b & 0x1F
            return data[i + 1 : i + 1 + n].decode(), i + 1 + n
        if b >= 0xE0:
            return b - 0x100, i + 1
        simple = {0xC0: None, 0xC2: False, 0xC3: True}
        if b in simple:
            return simple[b], i + 1
        fixed = {0xCA: ">f", 0xCB: ">d", 0xCC: ">B", 0xCD: ">H", 0xCE: ">I", 0xCF: ">Q"}
        fixed |= {0xD0: ">b", 0xD1: ">h", 0xD2: ">i", 0xD3: ">q"}
        if b in fixed:
            fmt = fixed[b]
            n = struct.calcsize(fmt)
            return struct.unpack(fmt, data[i + 1 : i + 1 + n])[0], i + 1 + n
        lengths = {0xD9: (">B", "str"), 0xDA: (">H", "str"), 0xDB: (">I", "str")}
        lengths |= {0xC4: (">B", "bin"), 0xC5: (">H", "bin"), 0xC6: (">I", "bin")}
        lengths |= {0xDC: (">H", "arr"), 0xDD: (">I", "arr"), 0xDE: (">H", "map")}
        lengths |= {0xDF: (">I", "map")}
        if b in lengths:
            fmt, kind = lengths[b]
            k = struct.calcsize(fmt)
            n = struct.unpack(fmt, data[i + 1 : i + 1 + k])[0]
            j = i + 1 + k
            if kind == "arr":
                return read_array(n, j)
            if kind == "map":
                return read_map(n, j)
            raw = data[j : j + n]
            return (raw.decode() if kind == "str" else bytes(raw)), j + n
        if 0xD4 <= b <= 0xD8 or b in (0xC7, 0xC8, 0xC9):  # ext types: skipped as raw bytes
            if b in (0xC7, 0xC8, 0xC9):
                fmt = {0xC7: ">B", 0xC8: ">H", 0xC9: ">I"}[b]
                k = struct.calcsize(fmt)
                n = struct.unpack(fmt, data[i + 1 : i + 1 + k])[0]
                return None, i + 2 + k + n
            return None, i + 2 + (1 << (b - 0xD4))
        raise ValueError(f"msgpack: unsupported byte 0x{b:02x} at {i}")

    def read_array(n, i):
        out = []
        for _ in range(n):
            v, i = read(i)
            out.append(v)
        return out, i

    def read_map(n, i):
        out = {}
        for _ in range(n):
            k, i = read(i)
            v, i = read(i)
            out[k] = v
        return out, i

    return read(0)[0]


def read_html_commands(html: str) -> list:
    """All msgpack commands embedded in a Meshcat static HTML, decoded."""
    blobs = re.findall(r'data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"', html)
    return [_msgpack_decode(base64.b64decode(b)) for b in blobs]


def read_recorded_animation(html: str) -> dict[str, dict[str, list]]:
    """Animation tracks of a static HTML: {scene path: {track name: [(frame, value), ...]}}
    (track names such as ".position", ".quaternion", ".visible", ".scale")."""
    tracks: dict[str, dict[str, list]] = {}
    for cmd in read_html_commands(html):
        if not isinstance(cmd, dict) or cmd.get("type") != "set_animation":
            continue
        for anim in cmd.get("animations", []):
            per_path = tracks.setdefault(anim["path"], {})
            for track in anim["clip"]["tracks"]:
                keys = [(k["time"], k["value"]) for k in track["keys"]]
                per_path.setdefault(track["name"], []).extend(keys)
    return tracks
