"""The Scenario: one dataclass tree, loaded from YAML, that configures a simulation run.

Every field has a default and a unit comment; each block's parameters are its own dataclass
(``JointPdParams``, ``Push``, ``FallDetectorParams``, ``RecordingParams``), composed here, and
the plant, the simulator and the visualiser are configured by Drake's own configuration types
(``MultibodyPlantConfig``, ``SimulatorConfig``, ``VisualizationConfig``), as in Drake's
hardware_sim.
:func:`load_scenario` parses YAML with ``pydrake.common.yaml.yaml_load_typed`` and then
validates the whole tree: an unknown field, a negative duration, a NaN force or a gain of the
wrong sign raises ValueError naming the field (e.g. ``scenario.pushes[0].magnitude``).

Derived scenarios (``WalkingScenario``) add sub-configs as further fields with defaults; the
unknown-field check and ``validate()`` pick them up without changes here.
"""

import copyreg
import dataclasses
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_load_typed
from pydrake.geometry import Rgba
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig
from pydrake.visualization import VisualizationConfig

from systems.fall_detector import FallDetectorParams
from systems.joint_pd import JointPdParams
from systems.meshcat_recording import RecordingParams
from systems.push import Push
from systems.validation import (
    require_choice,
    require_finite,
    require_length,
    require_nonnegative,
    require_positive,
)

CONTACT_APPROXIMATIONS = ("sap", "lagged")  # TAMSI ignores the PD gains of the actuators


def default_plant_config() -> MultibodyPlantConfig:
    """Drake's MultibodyPlantConfig with the project's 0.5 ms SAP step (the 2 kHz joint PD);
    every other field at Drake's default."""
    return MultibodyPlantConfig(time_step=5e-4, discrete_contact_approximation="sap")


def _rebuild_config(cls, fields: dict):
    config = cls()
    for name, value in fields.items():
        setattr(config, name, value)
    return config


def _reduce_config(config):
    """Pickle support of Drake's config structs (a scenario goes to sweep worker processes)."""
    fields = {f.name: getattr(config, f.name) for f in type(config).__fields__}
    return _rebuild_config, (type(config), fields)


for _config_type in (MultibodyPlantConfig, SimulatorConfig, VisualizationConfig):
    copyreg.pickle(_config_type, _reduce_config)
copyreg.pickle(Rgba, lambda c: (Rgba, (c.r(), c.g(), c.b(), c.a())))


def default_visualization() -> VisualizationConfig:
    """Drake's VisualizationConfig for the HTML recording: illustration geometry at 32 frames
    per second; no proximity geometry, inertia or contact-force layers."""
    return VisualizationConfig(
        publish_period=1.0 / 32.0,
        publish_proximity=False,
        publish_inertia=False,
        publish_contacts=False,
    )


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
    # Drake's plant settings: time_step [s] (0.5 ms: the 2 kHz joint PD),
    # discrete_contact_approximation ("sap" or "lagged"), ...
    plant_config: MultibodyPlantConfig = field(default_factory=default_plant_config)
    # Drake's simulator settings: target_realtime_rate [-] (0 = as fast as possible), ...
    simulator_config: SimulatorConfig = field(default_factory=SimulatorConfig)
    duration: float = 3.0  # [s] simulated time
    ground: GroundParams = field(default_factory=GroundParams)
    initial_pose: InitialPose = field(default_factory=InitialPose)
    joint_pd: JointPdParams = field(default_factory=JointPdParams)
    pushes: list[Push] = field(default_factory=list)  # pushes on the pelvis
    fall_detection: FallDetectorParams = field(default_factory=FallDetectorParams)
    # Drake's visualiser settings for the recording: publish_period [s] (the frame period of
    # the HTML and of the markers), which geometry layers are drawn, ...
    visualization: VisualizationConfig = field(default_factory=default_visualization)
    recording: RecordingParams = field(default_factory=RecordingParams)  # HTML, markers
    output_dir: str = "out"  # [path] relative to the working directory

    def validate(self, prefix: str = "scenario", joint_names=None) -> None:
        """Validate the whole tree; ``joint_names`` (actuated joints) enables name checks."""
        if not self.name or not all(c.isalnum() or c in "_-." for c in self.name):
            raise ValueError(f"{prefix}.name = {self.name!r}: must be a non-empty file stem")
        require_positive(f"{prefix}.plant_config.time_step", self.plant_config.time_step, unit="s")
        require_choice(
            f"{prefix}.plant_config.discrete_contact_approximation",
            self.plant_config.discrete_contact_approximation,
            CONTACT_APPROXIMATIONS,
        )
        require_nonnegative(
            f"{prefix}.simulator_config.target_realtime_rate",
            self.simulator_config.target_realtime_rate,
        )
        require_positive(f"{prefix}.duration", self.duration, unit="s")
        require_positive(
            f"{prefix}.visualization.publish_period", self.visualization.publish_period, unit="s"
        )
        self.ground.validate(f"{prefix}.ground")
        self.initial_pose.validate(f"{prefix}.initial_pose", joint_names=joint_names)
        self.joint_pd.validate(f"{prefix}.joint_pd", joint_names=joint_names)
        for i, push in enumerate(self.pushes):
            push.validate(f"{prefix}.pushes[{i}]")
        self.fall_detection.validate(f"{prefix}.fall_detection")
        self.recording.validate(f"{prefix}.recording")
        # Any sub-config of a derived scenario with a validate(prefix) method is checked too.
        known = {f.name for f in dataclasses.fields(Scenario)}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name not in known and hasattr(value, "validate"):
                value.validate(f"{prefix}.{f.name}")

    def __eq__(self, other) -> bool:
        """Field-by-field equality, Drake's configuration structs (which compare by identity)
        and the types of typed variants included."""
        return type(self) is type(other) and comparable(self) == comparable(other)

    def html_path(self) -> Path:
        """Where the recording goes."""
        if self.recording.html_path:
            return Path(self.recording.html_path)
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


def comparable(value):
    """A nested tuple that is equal for equal scenario trees: dataclasses by type name and
    fields, pydrake configuration structs by their fields, lists and dicts by their items."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (type(value).__name__,) + tuple(
            (f.name, comparable(getattr(value, f.name))) for f in dataclasses.fields(value)
        )
    if _is_drake_config(type(value)):
        return (type(value).__name__,) + tuple(
            (f.name, comparable(getattr(value, f.name))) for f in type(value).__fields__
        )
    if isinstance(value, np.ndarray):
        return ("ndarray", value.shape, tuple(value.ravel().tolist()))
    if isinstance(value, list | tuple):
        return tuple(comparable(v) for v in value)
    if isinstance(value, Mapping):
        return tuple(sorted((k, comparable(v)) for k, v in value.items()))
    if type(value).__module__.startswith("pydrake"):  # e.g. Rgba
        return repr(value)
    return value


def _is_drake_config(tp) -> bool:
    """True for a pydrake configuration struct (MultibodyPlantConfig, SimulatorConfig, ...)."""
    return isinstance(tp, type) and isinstance(getattr(tp, "__fields__", None), tuple)


def _variants(tp) -> tuple:
    """The dataclass options of a Union of two or more dataclasses (a typed variant), else ()."""
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if len(args) > 1 and all(dataclasses.is_dataclass(a) for a in args):
            return args
    return ()


@dataclass
class _Tagged:
    """A YAML node with a local tag (``!Name {...}``), as read by :class:`_TagLoader`."""

    tag: str
    value: object


class _TagLoader(yaml.SafeLoader):
    """SafeLoader that reads ``!Name node`` into _Tagged(Name, node) (yaml_load_typed's
    variant syntax) instead of failing on the tag."""


def _construct_tagged(loader, suffix, node):
    if isinstance(node, yaml.MappingNode):
        value = loader.construct_mapping(node, deep=True)
    elif isinstance(node, yaml.SequenceNode):
        value = loader.construct_sequence(node, deep=True)
    else:
        value = loader.construct_scalar(node)
    return _Tagged(suffix, value)


_TagLoader.add_multi_constructor("!", _construct_tagged)


def _variant_value(data, options, prefix: str):
    """(the chosen option, its mapping) of a typed variant; a plain name is accepted where an
    option has a ``name`` class attribute equal to it (``method: no_stepping``)."""
    names = {getattr(o, "name", None): o for o in options}
    tags = {o.__name__: o for o in options}
    allowed = ", ".join(f"!{t} {{}}" for t in tags)
    if isinstance(data, _Tagged):
        if data.tag not in tags:
            raise ValueError(f"{prefix}: unknown tag !{data.tag} (allowed: {allowed})")
        return tags[data.tag], data.value
    if isinstance(data, str):
        if data in names:
            return names[data], {}
        allowed_names = ", ".join(n for n in names if n)
        raise ValueError(
            f"{prefix} = {data!r}: must be one of {allowed_names} (or a tag: {allowed})"
        )
    if isinstance(data, Mapping):
        return options[0], data  # no tag: the first option, as yaml_load_typed reads it
    raise ValueError(f"{prefix} = {data!r}: must be one of {allowed}")


def check_fields(data, schema, prefix: str = "scenario") -> None:
    """Raise ValueError naming the first YAML key that ``schema`` does not know, or a value
    of the wrong kind (e.g. a list where a dataclass is expected), with its full path."""
    options = _variants(schema)
    if options and data is not None:
        option, value = _variant_value(data, options, prefix)
        check_fields(value or {}, option, prefix)
        return
    schema = _unwrap_optional(schema)
    if data is None:
        return
    if isinstance(data, _Tagged):
        raise ValueError(f"{prefix}: unexpected tag !{data.tag}")
    if _is_drake_config(schema):  # Drake's bound config structs list their fields
        if not isinstance(data, Mapping):
            raise ValueError(f"{prefix}: expected a mapping of fields, got {data!r}")
        fields = {f.name: f.type for f in schema.__fields__}
        for key, value in data.items():
            if key not in fields:
                raise ValueError(f"{prefix}.{key}: unknown field (known fields: {sorted(fields)})")
            check_fields(value, fields[key], f"{prefix}.{key}")
        return
    if dataclasses.is_dataclass(schema):
        if not isinstance(data, Mapping):
            raise ValueError(f"{prefix}: expected a mapping of fields, got {data!r}")
        hints = typing.get_type_hints(schema)
        fields = {f.name for f in dataclasses.fields(schema)}
        for key, value in data.items():
            if key not in fields:
                raise ValueError(f"{prefix}.{key}: unknown field (known fields: {sorted(fields)})")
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
    elif schema is bool:
        if not isinstance(data, bool):
            raise ValueError(f"{prefix} = {data!r}: must be true or false")
    elif schema is str:
        if not isinstance(data, str):
            raise ValueError(f"{prefix} = {data!r}: must be a string")


def _plain_names_as_tags(data, schema):
    """``data`` with every typed variant written as a plain name (``method: no_stepping``)
    replaced by its tagged form, or None when there is none (then the text is used as is)."""
    changed = False

    def walk(value, tp):
        nonlocal changed
        options = _variants(tp)
        if options and isinstance(value, str):
            option, _ = _variant_value(value, options, "")
            changed = True
            return _Tagged(option.__name__, {})
        if options and isinstance(value, _Tagged):
            option = {o.__name__: o for o in options}[value.tag]
            return _Tagged(value.tag, walk(value.value or {}, option))
        tp = _unwrap_optional(tp)
        if dataclasses.is_dataclass(tp) and isinstance(value, Mapping):
            hints = typing.get_type_hints(tp)
            return {k: walk(v, hints[k]) for k, v in value.items()}
        return value

    out = walk(data, schema)
    return out if changed else None


class _TagDumper(yaml.SafeDumper):
    """SafeDumper that writes _Tagged back as ``!Name node``."""


_TagDumper.add_representer(
    _Tagged,
    lambda dumper, t: dumper.represent_mapping(f"!{t.tag}", t.value or {}),
)


def _read_yaml(path_or_text: str | Path, what: str) -> tuple[str, str | None]:
    """(text, file stem or None) of a YAML file path or YAML text; ValueError for a missing
    file or a directory."""
    if isinstance(path_or_text, Path) or (
        "\n" not in str(path_or_text) and str(path_or_text).endswith((".yaml", ".yml"))
    ):
        path = Path(path_or_text)
        if path.is_dir():
            raise ValueError(f"{what} {str(path)!r} is a directory, not a YAML file")
        if not path.is_file():
            raise ValueError(f"{what} file {str(path)!r} does not exist")
        return path.read_text(), path.stem
    return str(path_or_text), None


def _parse(text: str, schema, what: str):
    """Check ``text`` against ``schema`` (field paths in errors); returns (data, text to give
    yaml_load_typed)."""
    try:
        data = yaml.load(text, Loader=_TagLoader)
    except yaml.YAMLError as err:
        raise ValueError(f"{what}: invalid YAML: {err}") from err
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ValueError(f"{what}: expected a mapping of fields, got {data!r}")
    check_fields(data, schema)
    tagged = _plain_names_as_tags(data, schema)
    if tagged is not None:
        text = yaml.dump(tagged, Dumper=_TagDumper, sort_keys=False)
    return data, text


def load_typed_yaml(path_or_text: str | Path, schema, *, overrides: str | None = None):
    """Read a ``schema`` dataclass tree from a YAML file path or YAML text (not validated),
    with ``overrides`` (YAML text, e.g. from ``--scenario-text``) applied on top of it.

    Unknown fields and values of the wrong kind are refused with their full path before
    ``yaml_load_typed`` parses the text. A file without a ``name`` entry gets the file stem as
    its name (when the schema has one). Shared by every scenario loader."""
    text, stem = _read_yaml(path_or_text, "scenario")
    data, text = _parse(text, schema, "scenario")
    try:
        result = yaml_load_typed(schema=schema, data=text) if data else schema()
    except (RuntimeError, TypeError, ValueError, AssertionError) as err:
        raise ValueError(f"scenario: {err}") from err
    has_name = any(f.name == "name" for f in dataclasses.fields(schema))
    if stem is not None and "name" not in data and has_name:
        result.name = stem
    if overrides:
        extra, extra_text = _parse(overrides, schema, "scenario text")
        try:
            result = yaml_load_typed(schema=schema, data=extra_text, defaults=result)
        except (RuntimeError, TypeError, ValueError, AssertionError) as err:
            raise ValueError(f"scenario text: {err}") from err
    return result


def load_scenario(path_or_text: str | Path, *, joint_names=None, overrides=None) -> Scenario:
    """Load and validate a Scenario from a YAML file path or YAML text.

    ``joint_names`` (e.g. models.ACTUATED_JOINT_NAMES) enables the joint-name checks of gains
    and pose overrides. A scenario file without ``name`` is named after the file stem.
    """
    scenario = load_typed_yaml(path_or_text, Scenario, overrides=overrides)
    scenario.validate(joint_names=joint_names)
    return scenario
