"""The walking scenario: the station's Scenario plus every walking block's parameters.

``WalkingScenario`` extends :class:`diagrams.scenario.Scenario` (plant, simulator, ground,
initial pose, joint PD, pushes, fall detection, visualisation, recording, output_dir) with one
sub-config per block of the paper's Fig. 1 (each the block's own dataclass, defaults in its module):
gait (footstep planner), pattern, geometry (support and dF bounds), mpc (CP-MPC),
cp_feedback and zmp_mpc (the balance blocks of comparison methods 3 and 4), stepping (eq. 7),
dsp_scaler (eq. 8), swing_foot, zmp_controller, com_trajectory,
whole_body_ik and state_estimator; ``method`` (``diagrams/methods.py``) picks the balance
block and the stepping and DSP-scaler settings; plus the walking run's own settings below.
Two walking defaults differ from the blocks' own (reasons at _default_mpc /
_default_zmp): mpc.w_step 0.01 and zmp_controller.ankle_angle_limit 0.05 rad.

One LIPM height: ``lipm_height`` (None = the CoM height of the walking-ready standing pose of
the model, computed at build time) is given to the pattern generator, the CP-MPC, the state
estimator and the desired-CoM integrator; their own ``com_height`` fields are overwritten
with it, so omega = sqrt(g / c_z) is the same everywhere.

Pushes may use either timing form; the walking builder resolves ``ssp_index`` +
``fraction_left`` against the nominal gait schedule (conventions: t = t_start(k) + (1 - p)
T_ssp).

:func:`load_walking_scenario` reads YAML with ``yaml_load_typed``; an unknown field or a bad
value raises ValueError naming it.
"""

import copy
import dataclasses
import typing
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.multibody.plant import MultibodyPlantConfig

import models
from diagrams.methods import Method, Proposed
from diagrams.scenario import Scenario, _unwrap_optional, load_typed_yaml
from diagrams.tocabi_station import tocabi_support_geometry
from systems.com_trajectory import ComTrajectoryParams
from systems.cp_feedback import CpFeedbackParams
from systems.cp_mpc import CpMpcParams
from systems.dsp_scaler import DspScalerParams
from systems.footstep_planner import GaitParams, plan_footsteps
from systems.pattern_generator import PatternGeneratorParams, SupportGeometry
from systems.push import Push, require_pushes_during_walk
from systems.state_estimator import StateEstimatorParams
from systems.step_adjustment import SteppingParams
from systems.swing_foot import SwingFootParams
from systems.validation import (
    require_choice,
    require_in_range,
    require_nonnegative,
    require_whole_multiple,
)
from systems.velocity_feedforward import MODES as FEEDFORWARD_MODES
from systems.whole_body_ik import WholeBodyIkParams
from systems.zmp_controller import ZmpControllerParams
from systems.zmp_mpc import ZmpMpcParams


def _default_mpc() -> CpMpcParams:
    # w_f = 0.01, the published foot-adjustment weight (cpmpc_2022, ICRA) instead of the LIPM
    # default 100: dF is relative to the PRE-PLANNED landing (walking in place: x = 0), and a
    # heavy w_f keeps pulling the pushed robot back to it, which needs late, large step
    # changes the swing leg cannot follow; with 0.01 the MPC lets the walk continue where the
    # push has put it (the paper's Fig. 3(a) run survives all 14 steps with it, not with 100).
    return CpMpcParams(w_step=0.01)


def walking_plant_config() -> MultibodyPlantConfig:
    """Drake's MultibodyPlantConfig of the walking runs: SAP at 2 ms (the joint PD and the
    control chain at 500 Hz); every other field at Drake's default."""
    return MultibodyPlantConfig(time_step=2e-3, discrete_contact_approximation="sap")


def _default_zmp() -> ZmpControllerParams:
    # Ankle offsets clamped to 0.05 rad (published simulation clamp 0.15 rad): when a push
    # drives the CoP to the heel the admittance keeps integrating and, with 0.15 rad, tilts the
    # support foot onto its heel (the robot then falls backwards over it).
    return ZmpControllerParams(ankle_angle_limit=0.05)


@dataclass(eq=False)  # Scenario.__eq__: Drake's config structs compare by identity
class WalkingScenario(Scenario):
    """Everything a whole-body walking run needs (see the module docstring)."""

    name: str = "walk_in_place"
    # Drake's plant settings, as the station's but at a 2 ms step: the plant step is the
    # control period unless control_period says otherwise (the paper's 2 kHz: time_step
    # 0.0005; the comparison in docs/decisions.md#rates)
    plant_config: MultibodyPlantConfig = field(default_factory=walking_plant_config)
    # the compared method: balance block, stepping and DSP-scaler settings (YAML: a tag,
    # e.g. !NoStepping {}; see diagrams/methods.py)
    method: Method = field(default_factory=Proposed)
    gait: GaitParams = field(default_factory=GaitParams)
    pattern: PatternGeneratorParams = field(default_factory=PatternGeneratorParams)
    geometry: SupportGeometry = field(default_factory=tocabi_support_geometry)
    mpc: CpMpcParams = field(default_factory=lambda: _default_mpc())
    cp_feedback: CpFeedbackParams = field(default_factory=CpFeedbackParams)  # method 3 [15]
    zmp_mpc: ZmpMpcParams = field(default_factory=ZmpMpcParams)  # method 4 [21]
    stepping: SteppingParams = field(default_factory=SteppingParams)
    dsp_scaler: DspScalerParams = field(default_factory=DspScalerParams)
    swing_foot: SwingFootParams = field(default_factory=SwingFootParams)
    zmp_controller: ZmpControllerParams = field(default_factory=lambda: _default_zmp())
    com_trajectory: ComTrajectoryParams = field(default_factory=ComTrajectoryParams)
    whole_body_ik: WholeBodyIkParams = field(default_factory=WholeBodyIkParams)
    state_estimator: StateEstimatorParams = field(default_factory=StateEstimatorParams)
    lipm_height: float | None = None  # c_z [m] above the sole; None = walking-ready CoM height
    run_to_walk_end: bool = True  # run until the planned walk ends + stand_after_walk [-]
    stand_after_walk: float = 1.0  # [s] standing time after the walk (run_to_walk_end)
    # [s] period of the control chain that runs every tick (swing feet, ZMP controller,
    # desired-CoM integrator, whole-body IK): a whole number of plant steps; None = the plant
    # step (plant_config.time_step). The slower blocks' periods are multiples of it.
    control_period: float | None = None
    # [s] period of the signal log (npz): a whole number of the 0.5, 1 and 2 ms control periods
    log_period: float = 0.004
    # a run that did not fall still counts as a fall if at its end the measured CP is farther
    # than this outside the support region (the robot is about to fall) [m]
    final_cp_tolerance: float = 0.02
    # which joints get the IK's finite-difference v_des (systems/velocity_feedforward.py)
    velocity_feedforward: str = "legs_swing_ankle"

    def validate(self, prefix: str = "scenario", joint_names=None) -> None:
        super().validate(prefix, joint_names=joint_names)
        self.method.validate(f"{prefix}.method")
        if self.lipm_height is not None:
            require_in_range(f"{prefix}.lipm_height", self.lipm_height, 0.5, 1.2, unit="m")
        require_nonnegative(f"{prefix}.stand_after_walk", self.stand_after_walk, unit="s")
        require_pushes_during_walk(
            self.pushes, plan_footsteps(self.gait), self.gait.t_ssp, prefix=f"{prefix}.pushes"
        )
        require_choice(
            f"{prefix}.velocity_feedforward", self.velocity_feedforward, FEEDFORWARD_MODES
        )
        require_in_range(
            f"{prefix}.final_cp_tolerance", self.final_cp_tolerance, 0.0, 1.0, unit="m"
        )
        require_in_range(f"{prefix}.log_period", self.log_period, 0.0, 0.1, unit="s", low_open=True)
        step = self.plant_config.time_step
        if self.control_period is not None:
            require_in_range(
                f"{prefix}.control_period", self.control_period, 0.0, 0.01, unit="s", low_open=True
            )
            require_whole_multiple(
                f"{prefix}.control_period", self.control_period, step, "plant_config.time_step"
            )
        tick = self.tick()
        for name, period in (
            ("pattern.update_period", self.pattern.update_period),
            ("stepping.update_period", self.stepping.update_period),
            ("dsp_scaler.update_period", self.dsp_scaler.update_period),
            ("mpc.sample_time", self.mpc.sample_time),
            ("log_period", self.log_period),
        ):
            require_whole_multiple(f"{prefix}.{name}", period, tick, "the control period")

    def tick(self) -> float:
        """The control period [s]: ``control_period``, or the plant step if that is None."""
        if self.control_period is None:
            return float(self.plant_config.time_step)
        return float(self.control_period)

    def resolved_pushes(self) -> list[Push]:
        """Pushes with absolute start times (the SSP form resolved on the nominal schedule)."""
        sched = plan_footsteps(self.gait)
        return [p.resolved(sched.ssp_start_time, self.gait.t_ssp) for p in self.pushes]

    def end_time(self) -> float:
        """Simulated time [s] of the run."""
        if self.run_to_walk_end:
            return plan_footsteps(self.gait).end_time() + self.stand_after_walk
        return self.duration

    def station_scenario(self) -> Scenario:
        """A plain Scenario for make_tocabi_station (pushes resolved, walking fields dropped)."""
        base = Scenario(
            name=self.name,
            plant_config=copy.deepcopy(self.plant_config),
            simulator_config=copy.deepcopy(self.simulator_config),
            ground=copy.deepcopy(self.ground),
            initial_pose=copy.deepcopy(self.initial_pose),
            joint_pd=copy.deepcopy(self.joint_pd),
            pushes=self.resolved_pushes(),
            fall_detection=copy.deepcopy(self.fall_detection),
            visualization=copy.deepcopy(self.visualization),
            recording=copy.deepcopy(self.recording),
            output_dir=self.output_dir,
        )
        base.duration = self.end_time()
        return base

    def npz_path(self) -> Path:
        return Path(self.output_dir) / f"{self.name}.npz"


def resolve_annotations(schema) -> None:
    """Replace string annotations (``from __future__ import annotations`` in a block's module)
    by the real types in the dataclass fields of ``schema``'s tree: yaml_load_typed reads
    ``Field.type`` and mistakes a string for a nested dataclass (e.g. stepping.enabled)."""
    schema = _unwrap_optional(schema)
    origin = typing.get_origin(schema)
    if origin in (list, dict):
        for arg in typing.get_args(schema):
            resolve_annotations(arg)
        return
    if not dataclasses.is_dataclass(schema):
        return
    hints = typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        if isinstance(f.type, str):
            f.type = hints[f.name]
        resolve_annotations(hints[f.name])


def load_walking_scenario(
    path_or_text: "str | Path", *, overrides: str | None = None
) -> "WalkingScenario":
    """Load and validate a WalkingScenario from a YAML file path or YAML text; ``overrides``
    (YAML text) changes fields on top of it."""
    resolve_annotations(WalkingScenario)
    scenario = load_typed_yaml(path_or_text, WalkingScenario, overrides=overrides)
    scenario.validate(joint_names=models.ACTUATED_JOINT_NAMES)
    return scenario
