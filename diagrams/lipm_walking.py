"""Walking on a LIPM: the balance loop of Fig. 1 (pattern generator, balance block, stepping
controller, DSP scaler) closed around the LIPM plant, with a pelvis push.

``make_lipm_walking_diagram(scenario=...)`` wires the blocks of ``systems/`` (the balance loop
through ``diagrams/balance_loop.py``, the same builder as the whole body's);
``simulate_lipm(scenario)`` runs it and returns a log of signals and a survived/fell flag.

Fall criterion (LIPM): the robot has fallen when the measured CP is farther than
``fall_cp_distance`` (default 0.25 m) outside the box of the support region in force (the
LIPM's ZMP is clipped to that box, so a CP that far out can only be caught by a step longer than
the dF bounds allow), checked at every simulator step, or when the walk ends with the CP
outside the final support box (by more than ``final_cp_tolerance``, 1 mm). A fall ends the
simulation early.

``LipmScenario.method`` (``diagrams/methods.py``) picks the balance block and the stepping and
DSP-scaler settings of one of the compared methods; every other parameter is shared.
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus

from diagrams.balance_loop import CONTROL_LOGGED, add_balance_loop, add_log_sinks, read_logs
from diagrams.methods import Method, Proposed
from diagrams.scenario import load_typed_yaml
from systems.capture_point import cp_distance_outside
from systems.cp_feedback import CpFeedbackParams
from systems.cp_mpc import CpMpcParams
from systems.dsp_scaler import DspScalerParams
from systems.footstep_planner import GaitParams, plan_footsteps
from systems.lipm_plant import LipmParams, LipmPlant
from systems.pattern_generator import PatternGeneratorParams, SupportGeometry
from systems.push import Push, PushForce, require_pushes_during_walk
from systems.step_adjustment import SteppingParams
from systems.validation import require_in_range, require_positive
from systems.zmp_mpc import ZmpMpcParams

# The LIPM stands for TOCABI; its model is imported when a default scenario needs it.


def _default_lipm() -> LipmParams:
    from models import TOCABI

    # c_z: TOCABI's walking-ready CoM height (forward kinematics, 0.8863 m) to the millimetre
    return LipmParams(mass=95.6, com_height=round(TOCABI.walking_ready_com_height(), 3))


def _default_geometry() -> SupportGeometry:
    from diagrams.tocabi_station import tocabi_support_geometry

    return tocabi_support_geometry()


@dataclass
class LipmScenario:
    """Everything a LIPM walking run needs (YAML-loadable with yaml_load_typed)."""

    # the compared method: balance block, stepping and DSP-scaler settings (YAML: a tag,
    # e.g. !NoStepping {}; see diagrams/methods.py)
    method: Method = field(default_factory=Proposed)
    gait: GaitParams = field(default_factory=GaitParams)
    pattern: PatternGeneratorParams = field(default_factory=PatternGeneratorParams)
    geometry: SupportGeometry = field(default_factory=_default_geometry)
    mpc: CpMpcParams = field(default_factory=CpMpcParams)  # also Ts of every controller
    cp_feedback: CpFeedbackParams = field(default_factory=CpFeedbackParams)  # method 3
    zmp_mpc: ZmpMpcParams = field(default_factory=ZmpMpcParams)  # method 4
    stepping: SteppingParams = field(default_factory=SteppingParams)
    dsp_scaler: DspScalerParams = field(default_factory=DspScalerParams)
    lipm: LipmParams = field(default_factory=_default_lipm)
    pushes: list[Push] = field(default_factory=list)
    duration: float | None = None  # simulated time [s]; None: end of the walk + 1 s
    fall_cp_distance: float = 0.25  # CP this far outside the support box = fall [m]
    # survived also needs the CP within this distance of the support box when the walk has
    # ended (the LIPM stands on the final box; shared by simulate_lipm and the sweeps) [m]
    final_cp_tolerance: float = 0.001
    log_period: float = 0.004  # period of the signal log [s]

    def validate(self, prefix: str = "scenario") -> None:
        self.method.validate(f"{prefix}.method")
        self.gait.validate(f"{prefix}.gait")
        self.pattern.validate(f"{prefix}.pattern")
        self.geometry.validate(f"{prefix}.geometry")
        self.mpc.validate(f"{prefix}.mpc")
        self.cp_feedback.validate(f"{prefix}.cp_feedback")
        self.zmp_mpc.validate(f"{prefix}.zmp_mpc")
        self.stepping.validate(f"{prefix}.stepping")
        self.dsp_scaler.validate(f"{prefix}.dsp_scaler")
        self.lipm.validate(f"{prefix}.lipm")
        for i, push in enumerate(self.pushes):
            push.validate(f"{prefix}.pushes[{i}]")
        require_pushes_during_walk(
            self.pushes, plan_footsteps(self.gait), self.gait.t_ssp, prefix=f"{prefix}.pushes"
        )
        if self.duration is not None:
            require_positive(f"{prefix}.duration", self.duration, unit="s")
        require_in_range(
            f"{prefix}.fall_cp_distance", self.fall_cp_distance, 0.0, 2.0, unit="m", low_open=True
        )
        require_in_range(
            f"{prefix}.final_cp_tolerance", self.final_cp_tolerance, 0.0, 0.25, unit="m"
        )
        require_in_range(f"{prefix}.log_period", self.log_period, 0.0, 0.1, unit="s", low_open=True)

    def resolved_pushes(self) -> list[Push]:
        sched = plan_footsteps(self.gait)
        return [p.resolved(sched.ssp_start_time, self.gait.t_ssp) for p in self.pushes]

    def end_time(self) -> float:
        return (
            self.duration
            if self.duration is not None
            else plan_footsteps(self.gait).end_time() + 1.0
        )


def load_lipm_scenario(path_or_text, *, overrides: str | None = None) -> LipmScenario:
    """Load and validate a LipmScenario from a YAML file path or YAML text; ``overrides``
    (YAML text) changes fields on top of it. A bad field raises ValueError naming it."""
    scenario = load_typed_yaml(path_or_text, LipmScenario, overrides=overrides)
    scenario.validate()
    return scenario


# (subsystem, output ports) of every logged signal; the log key is the port name
LIPM_LOGGED = {
    **CONTROL_LOGGED,
    "lipm": ("com", "com_velocity", "capture_point", "zmp"),
    "push": ("force",),
}


# the balance block's solver signals once per MPC period; a sample at t holds the solve of
# t - Ts (publishes at t precede the update at t), so the first sample is the empty plan
PER_SOLVE_LOGGED = {"cp_mpc": ("mpc_status", "solver_stats")}


def _per_solve_key(system_name: str, port: str) -> str:
    return f"per_solve_{port}"


def make_lipm_walking_diagram(*, scenario: LipmScenario) -> Diagram:
    """The closed loop. Named systems: pattern_generator, cp_mpc (the balance controller of
    ``scenario.method``), stepping, dsp_scaler, lipm, push; every signal of the contract is
    logged by a sink named ``log_<signal>``."""
    scenario.validate()
    b = DiagramBuilder()
    loop = add_balance_loop(b, scenario=scenario, com_height=scenario.lipm.com_height)
    gen, mpc = loop.pattern_generator, loop.balance
    lipm = b.AddNamedSystem("lipm", LipmPlant(params=scenario.lipm))
    push = b.AddNamedSystem("push", PushForce(pushes=scenario.resolved_pushes()))
    c = b.Connect
    c(gen.GetOutputPort("support_polygon"), lipm.GetInputPort("support_polygon"))
    for port, dst in loop.com_inputs().items():
        c(lipm.GetOutputPort(port), dst)
    for dst in loop.capture_point_inputs():
        c(lipm.GetOutputPort("capture_point"), dst)
    c(mpc.GetOutputPort("desired_zmp"), lipm.GetInputPort("zmp_command"))
    c(push.GetOutputPort("force"), lipm.GetInputPort("external_force"))
    named = {**loop.systems(), "lipm": lipm, "push": push}
    add_log_sinks(b, named, LIPM_LOGGED, scenario.log_period)
    add_log_sinks(
        b, named, PER_SOLVE_LOGGED, scenario.mpc.sample_time, key=_per_solve_key, group="per_solve"
    )
    diagram = b.Build()
    diagram.set_name("lipm_walking")
    return diagram


@dataclass
class LipmResult:
    """Outcome of ``simulate_lipm``: log[name] -> (samples, size) arrays, log['time'] (samples,)."""

    survived: bool
    fall_time: float | None
    log: dict = field(default_factory=dict)
    # per MPC solve (all but the last), from the balance block's solver_stats port
    mpc_solve_times: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # wall [s]
    mpc_solve_cpu_times: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # CPU [s]
    mpc_failures: int = 0  # [-] solves that fell back


def ends_inside(scenario: LipmScenario, diagram: Diagram, root_context) -> bool:
    """True if the LIPM's CP is within ``scenario.final_cp_tolerance`` of the support box in
    force (the end-of-walk test of :func:`simulate_lipm` and of the LIPM sweep backend)."""
    gen = diagram.GetSubsystemByName("pattern_generator")
    lipm = diagram.GetSubsystemByName("lipm")
    cp = lipm.GetOutputPort("capture_point").Eval(lipm.GetMyContextFromRoot(root_context))
    poly = gen.GetOutputPort("support_polygon").Eval(gen.GetMyContextFromRoot(root_context))
    return cp_distance_outside(cp, poly) <= scenario.final_cp_tolerance


def simulate_lipm(scenario: LipmScenario) -> LipmResult:
    """Simulate the scenario; ends early on a fall (see the module docstring)."""
    diagram = make_lipm_walking_diagram(scenario=scenario)
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    lipm = diagram.GetSubsystemByName("lipm")
    gen = diagram.GetSubsystemByName("pattern_generator")
    mid = 0.5 * (gen.core.nominal.initial_left + gen.core.nominal.initial_right)
    lipm.set_initial_state(lipm.GetMyMutableContextFromRoot(ctx), com=mid)
    cp_port = lipm.GetOutputPort("capture_point")
    poly_port = gen.GetOutputPort("support_polygon")
    fall = {"t": None}

    def monitor(root):
        cp = cp_port.Eval(lipm.GetMyContextFromRoot(root))
        poly = poly_port.Eval(gen.GetMyContextFromRoot(root))
        if cp_distance_outside(cp, poly) > scenario.fall_cp_distance:
            fall["t"] = root.get_time()
            return EventStatus.ReachedTermination(diagram, "LIPM fell: CP outside reach")
        return EventStatus.Succeeded()

    sim.set_monitor(monitor)
    sim.Initialize()
    t_end = scenario.end_time()
    sim.AdvanceTo(t_end)
    log = read_logs(diagram, ctx, LIPM_LOGGED)
    solves = read_logs(diagram, ctx, PER_SOLVE_LOGGED, key=_per_solve_key, group="per_solve")
    stats = solves["per_solve_solver_stats"][1:]  # the first sample is the empty plan
    survived = fall["t"] is None
    if survived and t_end >= gen.core.nominal.end_time():  # standing at the end: CP inside
        survived = ends_inside(scenario, diagram, ctx)
    return LipmResult(
        survived=survived,
        fall_time=fall["t"],
        log=log,
        mpc_solve_times=stats[:, 0:2],
        mpc_solve_cpu_times=stats[:, 2:4],
        mpc_failures=int(np.count_nonzero(solves["per_solve_mpc_status"][1:, 0] > 0.5)),
    )
