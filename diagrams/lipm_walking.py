"""Walking on a LIPM: pattern generator, CP-MPC, stepping controller, DSP scaler, LIPM, push.

``make_lipm_walking_diagram(scenario=...)`` wires the blocks of ``systems/`` (paper Fig. 1
with the whole body replaced by the LIPM plant); ``simulate_lipm(scenario)`` runs it and returns
a log of signals and a survived/fell flag.

Fall criterion (LIPM): the robot has fallen when the measured CP is farther than
``fall_cp_distance`` (default 0.25 m) outside the box of the support region in force (the
LIPM's ZMP is clipped to that box, so a CP that far out can only be caught by a step longer than
the dF bounds allow), checked at every simulator step, or when the walk ends with the CP
outside the final support box (by more than ``final_cp_tolerance``, 1 mm). A fall ends the
simulation early.

Controller variants (issue 5, paper Sec. VI-B): ``LipmScenario.method`` picks the balance
controller block, named ``cp_mpc`` in every variant (``diagrams.balance_controller``): the CP-MPC of
eq. (6) (``systems/cp_mpc.py``), the instantaneous CP feedback of [15]
(``systems/cp_feedback.py``) or the ZMP-tracking MPC of [21] (``systems/zmp_mpc.py``). The
switches of each method (dF on/off, stepping weights and nominal source, DSP scaler) live in
the sub-configs and are set together with ``method`` by ``diagrams.sweep_backends.apply_method``
(one table, one shared parameter set); the diagram does not override them, so a YAML or a
script can still flip a single switch.
"""

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.yaml import yaml_load_typed
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.primitives import LogVectorOutput

from diagrams.balance_controller import (
    CONTROL_LOGGED,
    METHOD_CONTROLLERS,
    balance_horizon_samples,
    make_balance_controller,
)
from systems.capture_point import cp_distance_outside
from systems.cp_feedback import CpFeedbackParams
from systems.cp_mpc import CpMpcParams
from systems.dsp_scaler import DspScaler, DspScalerParams
from systems.footstep_planner import GaitParams, plan_footsteps
from systems.lipm_plant import LipmParams, LipmPlant
from systems.pattern_generator import (
    PatternGeneratorParams,
    SupportGeometry,
    WalkingPatternGenerator,
)
from systems.push import Push, PushForce
from systems.step_adjustment import SteppingController, SteppingParams
from systems.validation import require_choice, require_in_range, require_positive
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

    method: str = "proposed"  # controller variant, a key of METHOD_CONTROLLERS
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
        require_choice(f"{prefix}.method", self.method, METHOD_CONTROLLERS)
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


def load_lipm_scenario(path: str) -> LipmScenario:
    """Read a LipmScenario from YAML (unknown fields are an error)."""
    scenario = yaml_load_typed(filename=path, schema=LipmScenario)
    scenario.validate()
    return scenario


# (subsystem, output ports) of every logged signal; the log key is the port name
LIPM_LOGGED = {
    **CONTROL_LOGGED,
    "lipm": ("com", "com_velocity", "capture_point", "zmp"),
    "push": ("force",),
}


def make_lipm_walking_diagram(*, scenario: LipmScenario) -> Diagram:
    """The closed loop. Named systems: pattern_generator, cp_mpc (the balance controller of
    ``scenario.method``), stepping, dsp_scaler, lipm, push; every signal of the contract is
    logged by a sink named ``log_<signal>``."""
    scenario.validate()
    b = DiagramBuilder()
    zc = scenario.lipm.com_height
    gen = b.AddNamedSystem(
        "pattern_generator",
        WalkingPatternGenerator(
            gait=scenario.gait,
            com_height=zc,
            geometry=scenario.geometry,
            horizon_samples=balance_horizon_samples(scenario),
            sample_time=scenario.mpc.sample_time,
            params=scenario.pattern,
        ),
    )
    mpc = b.AddNamedSystem("cp_mpc", make_balance_controller(scenario, com_height=zc))
    step = b.AddNamedSystem(
        "stepping",
        SteppingController(
            params=scenario.stepping, omega=gen.core.omega, nominal_ssp_time=scenario.gait.t_ssp
        ),
    )
    dsp = b.AddNamedSystem(
        "dsp_scaler", DspScaler(params=scenario.dsp_scaler, nominal_dsp_time=scenario.gait.t_dsp)
    )
    lipm = b.AddNamedSystem("lipm", LipmPlant(params=scenario.lipm))
    push = b.AddNamedSystem("push", PushForce(pushes=scenario.resolved_pushes()))
    c = b.Connect
    c(gen.GetOutputPort("gait_phase"), step.GetInputPort("gait_phase"))
    c(gen.GetOutputPort("gait_phase"), dsp.GetInputPort("gait_phase"))
    c(gen.GetOutputPort("horizon"), mpc.GetInputPort("horizon"))
    c(gen.GetOutputPort("support_polygon"), lipm.GetInputPort("support_polygon"))
    for port in ("capture_point", "com", "com_velocity"):
        if mpc.HasInputPort(port):
            c(lipm.GetOutputPort(port), mpc.GetInputPort(port))
    c(lipm.GetOutputPort("capture_point"), step.GetInputPort("capture_point"))
    c(mpc.GetOutputPort("desired_zmp"), lipm.GetInputPort("zmp_command"))
    c(mpc.GetOutputPort("footstep_displacement"), step.GetInputPort("footstep_displacement"))
    c(mpc.GetOutputPort("cp_end_of_ssp"), step.GetInputPort("cp_end_of_ssp"))
    c(step.GetOutputPort("step_update"), gen.GetInputPort("step_update"))
    c(step.GetOutputPort("step_update"), dsp.GetInputPort("step_update"))
    c(step.GetOutputPort("optimal_step"), dsp.GetInputPort("optimal_step"))
    c(dsp.GetOutputPort("dsp_time"), gen.GetInputPort("dsp_time"))
    c(push.GetOutputPort("force"), lipm.GetInputPort("external_force"))
    named = {"pattern_generator": gen, "cp_mpc": mpc, "stepping": step, "dsp_scaler": dsp}
    named.update(lipm=lipm, push=push)
    for name, ports in LIPM_LOGGED.items():
        for port in ports:
            sink = LogVectorOutput(named[name].GetOutputPort(port), b, scenario.log_period)
            sink.set_name(f"log_{port}")
    diagram = b.Build()
    diagram.set_name("lipm_walking")
    return diagram


@dataclass
class LipmResult:
    """Outcome of ``simulate_lipm``: log[name] -> (samples, size) arrays, log['time'] (samples,)."""

    survived: bool
    fall_time: float | None
    log: dict = field(default_factory=dict)
    mpc_solve_times: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # wall [s]
    mpc_solve_cpu_times: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # CPU [s]
    mpc_failures: int = 0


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
    mpc = diagram.GetSubsystemByName("cp_mpc")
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
    mpc.solve_log.clear()
    sim.Initialize()
    t_end = scenario.end_time()
    sim.AdvanceTo(t_end)
    log = {}
    for name in (port for ports in LIPM_LOGGED.values() for port in ports):
        sink = diagram.GetSubsystemByName(f"log_{name}")
        data = sink.FindLog(ctx)
        log[name] = data.data().T.copy()
        log["time"] = data.sample_times().copy()
    survived = fall["t"] is None
    if survived and t_end >= gen.core.nominal.end_time():  # standing at the end: CP inside
        survived = ends_inside(scenario, diagram, ctx)
    times = np.array([s[1] for s in mpc.solve_log]).reshape(-1, 2)
    cpu = np.array([s[3] for s in mpc.solve_log]).reshape(-1, 2)
    failures = int(sum(1 for s in mpc.solve_log if s[2] > 0.5))
    return LipmResult(
        survived=survived,
        fall_time=fall["t"],
        log=log,
        mpc_solve_times=times,
        mpc_solve_cpu_times=cpu,
        mpc_failures=failures,
    )


def with_changes(scenario: LipmScenario, **changes) -> LipmScenario:
    """Deep copy of ``scenario`` with top-level fields replaced."""
    import copy

    return dataclasses.replace(copy.deepcopy(scenario), **changes)
