"""The Scenario: one dataclass tree, loaded from YAML, that configures a simulation run.

Every field has a default and a unit comment; each block's parameters are its own dataclass
(``JointPdParams``, ``Push``, ``FallDetectorParams``, ``VisualizationParams``), composed here.
:func:`load_scenario` parses YAML with ``pydrake.common.yaml.yaml_load_typed`` and then
validates the whole tree: an unknown field, a negative duration, a NaN force or a gain of the
wrong sign raises ValueError naming the field (e.g. ``scenario.pushes[0].magnitude``).

Sub-configs (gait, mpc, stepping, ...) are further fields with defaults; the unknown-field
check and ``validate()`` pick up a new one without changes here.
"""

import dataclasses
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from systems.fall_detector import FallDetectorParams
from systems.joint_pd import JointPdParams
from systems.meshcat_recording import VisualizationParams
from systems.push import Push
from systems.validation import (
    require_choice,
    require_finite,
    require_length,
    require_nonnegative,
    require_positive,
)

CONTACT_APPROXIMATIONS = ("sap", "lagged")


@dataclass
class SimulationParams:
    """Plant and simulator settings."""

    time_step: float = 5e-4  # [s] MultibodyPlant discrete step (2 kHz PD)
    contact_approximation: str = "sap"  # "sap" | "lagged" (TAMSI ignores PD gains)
    duration: float = 3.0  # [s] simulated time
    realtime_rate: float = 0.0  # [-] target realtime rate; 0 = as fast as possible

    def validate(self, prefix: str = "simulation") -> None:
        require_positive(f"{prefix}.time_step", self.time_step, unit="s")
        require_choice(
            f"{prefix}.contact_approximation", self.contact_approximation, CONTACT_APPROXIMATIONS
        )
        require_positive(f"{prefix}.duration", self.duration, unit="s")
        require_nonnegative(f"{prefix}.realtime_rate", self.realtime_rate)


@dataclass
class GroundParams:
    """Contact properties of the flat ground (the sole spheres carry their own in the model;
    Drake combines stiffnesses in series, so a much stiffer ground lets the soles govern)."""

    mu_static: float = 1.0  # [-] static friction (equal to the soles': combined value = 1.0)
    mu_dynamic: float = 0.9  # [-] dynamic friction, the one SAP uses
    point_contact_stiffness: float = 1.0e8  # [N/m]
    hunt_crossley_dissipation: float = 0.0  # [s/m] (combined value is close to the sole's)
    relaxation_time: float = 0.0  # [s] SAP linear model; added to the sole's

    def validate(self, prefix: str = "ground") -> None:
        require_positive(f"{prefix}.mu_static", self.mu_static)
        require_positive(f"{prefix}.mu_dynamic", self.mu_dynamic)
        if self.mu_dynamic > self.mu_static:
            raise ValueError(
                f"{prefix}.mu_dynamic = {self.mu_dynamic:g}: must be <= mu_static "
                f"= {self.mu_static:g}"
            )
        require_positive(f"{prefix}.point_contact_stiffness", self.point_contact_stiffness)
        require_nonnegative(f"{prefix}.hunt_crossley_dissipation", self.hunt_crossley_dissipation)
        require_nonnegative(f"{prefix}.relaxation_time", self.relaxation_time, unit="s")


@dataclass
class InitialPose:
    """Standing start: soles flat on z = 0, zero velocity."""

    feet_midpoint_xy: list[float] = field(default_factory=lambda: [0.0, 0.0])  # [m] world
    yaw_deg: float = 0.0  # [deg] heading of the whole robot about the feet midpoint
    arms: str = "front"  # "front" (arms down, MJCF keyframe) | "zero" (arms sideways)
    joint_overrides: dict[str, float] = field(default_factory=dict)  # joint -> angle [rad]

    def validate(self, prefix: str = "initial_pose", joint_names=None) -> None:
        require_length(f"{prefix}.feet_midpoint_xy", self.feet_midpoint_xy, 2)
        require_finite(f"{prefix}.feet_midpoint_xy", self.feet_midpoint_xy)
        require_finite(f"{prefix}.yaw_deg", self.yaw_deg)
        require_choice(f"{prefix}.arms", self.arms, ("front", "zero"))
        for name, value in self.joint_overrides.items():
            if joint_names is not None and name not in joint_names:
                raise ValueError(f"{prefix}.joint_overrides[{name!r}]: unknown joint")
            require_finite(f"{prefix}.joint_overrides[{name!r}]", value)


@dataclass
class Scenario:
    """Everything a run needs. Sub-configs are the blocks' own parameter dataclasses."""

    name: str = "stand_and_push"  # names the outputs: <output_dir>/<name>.html, .png
    simulation: SimulationParams = field(default_factory=SimulationParams)
    ground: GroundParams = field(default_factory=GroundParams)
    initial_pose: InitialPose = field(default_factory=InitialPose)
    joint_pd: JointPdParams = field(default_factory=JointPdParams)
    pushes: list[Push] = field(default_factory=list)  # pushes on the pelvis
    fall_detection: FallDetectorParams = field(default_factory=FallDetectorParams)
    visualization: VisualizationParams = field(default_factory=VisualizationParams)
    output_dir: str = "out"  # [path] relative to the working directory

    def validate(self, prefix: str = "scenario", joint_names=None) -> None:
        """Validate the whole tree; ``joint_names`` (actuated joints) enables name checks."""
        if not self.name or not all(c.isalnum() or c in "_-." for c in self.name):
            raise ValueError(f"{prefix}.name = {self.name!r}: must be a non-empty file stem")
        self.simulation.validate(f"{prefix}.simulation")
        self.ground.validate(f"{prefix}.ground")
        self.initial_pose.validate(f"{prefix}.initial_pose", joint_names=joint_names)
        self.joint_pd.validate(f"{prefix}.joint_pd", joint_names=joint_names)
        for i, push in enumerate(self.pushes):
            push.validate(f"{prefix}.pushes[{i}]")
        self.fall_detection.validate(f"{prefix}.fall_detection")
        self.visualization.validate(f"{prefix}.visualization")
        # Any sub-config added later with a validate(prefix) method is checked too.
        known = {"name", "simulation", "ground", "initial_pose", "joint_pd", "pushes"}
        known |= {"fall_detection", "visualization", "output_dir"}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name not in known and hasattr(value, "validate"):
                value.validate(f"{prefix}.{f.name}")

    def html_path(self) -> Path:
        """Where the recording goes."""
        if self.visualization.html_path:
            return Path(self.visualization.html_path)
        return Path(self.output_dir) / f"{self.name}.html"

    def png_path(self) -> Path:
        return Path(self.output_dir) / f"{self.name}.png"


def _unwrap_optional(tp):
    """X for Optional[X] / X | None, else tp."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def check_fields(data, schema, prefix: str = "scenario") -> None:
    """Raise ValueError naming the first YAML key that ``schema`` does not know, or a value
    of the wrong kind (e.g. a list where a dataclass is expected), with its full path."""
    schema = _unwrap_optional(schema)
    if data is None:
        return
    if dataclasses.is_dataclass(schema):
        if not isinstance(data, Mapping):
            raise ValueError(f"{prefix}: expected a mapping of fields, got {data!r}")
        hints = typing.get_type_hints(schema)
        for key, value in data.items():
            if key not in hints:
                raise ValueError(f"{prefix}.{key}: unknown field (known fields: {sorted(hints)})")
            check_fields(value, hints[key], f"{prefix}.{key}")
        return
    origin = typing.get_origin(schema)
    if origin is list:
        if not isinstance(data, list):
            raise ValueError(f"{prefix}: expected a list, got {data!r}")
        (item,) = typing.get_args(schema)
        for i, value in enumerate(data):
            check_fields(value, item, f"{prefix}[{i}]")
    elif origin is dict:
        if not isinstance(data, Mapping):
            raise ValueError(f"{prefix}: expected a mapping, got {data!r}")
        _, item = typing.get_args(schema)
        for key, value in data.items():
            check_fields(value, item, f"{prefix}[{key!r}]")
    elif schema in (float, int):
        # NaN and inf are numbers here; the blocks' validate() refuses them by name.
        if isinstance(data, bool) or not isinstance(data, (int, float)):
            raise ValueError(f"{prefix} = {data!r}: must be a number")
        if schema is int and isinstance(data, float):
            raise ValueError(f"{prefix} = {data!r}: must be an integer")


def load_typed_yaml(path_or_text: str | Path, schema):
    """Read a ``schema`` dataclass tree from a YAML file path or YAML text (not validated).

    Unknown fields are refused with their full path before ``yaml_load_typed`` parses the
    text. A file without a ``name`` entry gets the file stem as its name. Shared by every
    scenario loader (TOCABI station, whole-body walking)."""
    name_from_file = None
    if isinstance(path_or_text, Path) or (
        "\n" not in str(path_or_text) and str(path_or_text).endswith((".yaml", ".yml"))
    ):
        path = Path(path_or_text)
        if not path.is_file():
            raise ValueError(f"scenario file {str(path)!r} does not exist")
        text = path.read_text()
        name_from_file = path.stem
    else:
        text = str(path_or_text)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ValueError(f"scenario: invalid YAML: {err}") from err
    data = data or {}
    check_fields(data, schema)
    try:
        result = yaml_load_typed(schema=schema, data=text) if data else schema()
    except (RuntimeError, TypeError, ValueError, AssertionError) as err:
        raise ValueError(f"scenario: {err}") from err
    if name_from_file is not None and "name" not in data:
        result.name = name_from_file
    return result


def load_scenario(path_or_text: str | Path, *, joint_names=None) -> Scenario:
    """Load and validate a Scenario from a YAML file path or YAML text.

    ``joint_names`` (e.g. models.ACTUATED_JOINT_NAMES) enables the joint-name checks of gains
    and pose overrides. A scenario file without ``name`` is named after the file stem.
    """
    scenario = load_typed_yaml(path_or_text, Scenario)
    scenario.validate(joint_names=joint_names)
    return scenario
