"""The balance loop of the paper's Fig. 1, wired once for the LIPM and the whole body.

    pattern generator --horizon--> balance block --P_0, dF_1, xi_T--> stepping controller
    stepping --step_update--> pattern generator, DSP scaler; --optimal_step--> DSP scaler
    DSP scaler --dsp_time--> pattern generator; pattern --gait_phase--> stepping, DSP scaler

:func:`add_balance_loop` adds the four blocks to a builder under the names
``pattern_generator``, ``cp_mpc`` (the balance block of the scenario's method, whichever it
is), ``stepping`` and ``dsp_scaler``, configured from the scenario and its method
(``diagrams/methods.py``), and connects them. The caller connects the measured state (the
returned :class:`BalanceLoop` lists the inputs) and the outputs to its plant.
"""

from dataclasses import dataclass

from systems.cp_feedback import CpFeedbackController
from systems.cp_mpc import CpMpcController
from systems.dsp_scaler import DspScaler
from systems.pattern_generator import WalkingPatternGenerator
from systems.step_adjustment import SteppingController
from systems.zmp_mpc import ZmpMpcController

# (subsystem, output ports) of the balance-loop signals both walking diagrams log; the log key
# is the port name
CONTROL_LOGGED = {
    "pattern_generator": (
        "gait_phase",
        "cp_reference",
        "zmp_reference",
        "com_reference",
        "support_polygon",
        "foot_positions",
    ),
    "cp_mpc": (
        "desired_zmp",
        "footstep_displacement",
        "cp_end_of_ssp",
        "mpc_status",
        "solver_stats",
    ),
    "stepping": ("step_update", "optimal_step", "stepping_status"),
    "dsp_scaler": ("dsp_time", "dsp_scale"),
}


def balance_horizon_samples(scenario) -> int:
    """N of the pattern generator's horizon: the ZMP-MPC's own N (2.5 s) or the CP-MPC's."""
    if scenario.method.balance == "zmp_mpc":
        return scenario.zmp_mpc.horizon_samples
    return scenario.mpc.horizon_samples


def make_balance_block(scenario, *, com_height: float):
    """The balance block of ``scenario.method``. Ports as ``CpMpcController``: inputs
    ``horizon`` and ``capture_point``, except the ZMP-MPC, which takes ``com`` and
    ``com_velocity`` (2 each); outputs ``desired_zmp``, ``footstep_displacement``,
    ``cp_end_of_ssp``, ``mpc_status``, ``solver_stats``."""
    method = scenario.method
    m = scenario.geometry.max_footsteps
    if method.balance == "cp_feedback":
        return CpFeedbackController(params=scenario.cp_feedback, com_height=com_height)
    if method.balance == "zmp_mpc":
        return ZmpMpcController(
            params=scenario.zmp_mpc,
            horizon_samples=scenario.zmp_mpc.horizon_samples,
            sample_time=scenario.mpc.sample_time,
            com_height=com_height,
            max_footsteps=m,
            footstep_adjustment=method.footstep_adjustment,
        )
    return CpMpcController(
        params=scenario.mpc,
        com_height=com_height,
        max_footsteps=m,
        footstep_adjustment=method.footstep_adjustment,
    )


@dataclass
class BalanceLoop:
    """The four blocks :func:`add_balance_loop` added, and the inputs left to connect."""

    pattern_generator: WalkingPatternGenerator
    balance: object  # the balance block (subsystem name "cp_mpc")
    stepping: SteppingController
    dsp_scaler: DspScaler

    def systems(self) -> dict:
        """subsystem name -> system."""
        return {
            "pattern_generator": self.pattern_generator,
            "cp_mpc": self.balance,
            "stepping": self.stepping,
            "dsp_scaler": self.dsp_scaler,
        }

    def capture_point_inputs(self) -> list:
        """Input ports that take the measured CP (2) [m]."""
        ports = [self.stepping.GetInputPort("capture_point")]
        if self.balance.HasInputPort("capture_point"):
            ports.insert(0, self.balance.GetInputPort("capture_point"))
        return ports

    def com_inputs(self) -> dict:
        """{"com", "com_velocity"} -> input port (2) [m], [m/s], for a block that takes them
        (the ZMP-MPC); empty otherwise."""
        return {
            port: self.balance.GetInputPort(port)
            for port in ("com", "com_velocity")
            if self.balance.HasInputPort(port)
        }


def add_balance_loop(builder, *, scenario, com_height: float) -> BalanceLoop:
    """Adds and connects the balance loop of ``scenario`` (a LipmScenario or a WalkingScenario:
    its method, gait, pattern, geometry, mpc, cp_feedback, zmp_mpc, stepping and dsp_scaler)
    with the LIPM height ``com_height`` [m]."""
    method = scenario.method
    gen = builder.AddNamedSystem(
        "pattern_generator",
        WalkingPatternGenerator(
            gait=scenario.gait,
            com_height=com_height,
            geometry=scenario.geometry,
            horizon_samples=balance_horizon_samples(scenario),
            sample_time=scenario.mpc.sample_time,
            params=scenario.pattern,
        ),
    )
    balance = builder.AddNamedSystem("cp_mpc", make_balance_block(scenario, com_height=com_height))
    step = builder.AddNamedSystem(
        "stepping",
        SteppingController(
            params=scenario.stepping,
            omega=gen.core.omega,
            nominal_ssp_time=scenario.gait.t_ssp,
            weights=method.stepping_weights,
            nominal_source=method.stepping_nominal,
            enabled=method.stepping,
        ),
    )
    dsp = builder.AddNamedSystem(
        "dsp_scaler",
        DspScaler(
            params=scenario.dsp_scaler,
            nominal_dsp_time=scenario.gait.t_dsp,
            enabled=method.dsp_scaler,
        ),
    )
    c = builder.Connect
    c(gen.GetOutputPort("horizon"), balance.GetInputPort("horizon"))
    for dst in (step, dsp):
        c(gen.GetOutputPort("gait_phase"), dst.GetInputPort("gait_phase"))
    c(balance.GetOutputPort("footstep_displacement"), step.GetInputPort("footstep_displacement"))
    c(balance.GetOutputPort("cp_end_of_ssp"), step.GetInputPort("cp_end_of_ssp"))
    c(gen.GetOutputPort("plan_cp_offset"), step.GetInputPort("plan_cp_offset"))
    for dst in (gen, dsp):
        c(step.GetOutputPort("step_update"), dst.GetInputPort("step_update"))
    c(step.GetOutputPort("optimal_step"), dsp.GetInputPort("optimal_step"))
    c(dsp.GetOutputPort("dsp_time"), gen.GetInputPort("dsp_time"))
    return BalanceLoop(pattern_generator=gen, balance=balance, stepping=step, dsp_scaler=dsp)


def add_log_sinks(
    builder, systems: dict, table: dict, period: float, *, key=None, group: str = "signals"
) -> None:
    """One VectorLogSink ``log_<group>`` sampling every (subsystem, port) of ``table``
    ({subsystem name: port names}) every ``period`` [s], fed by a Multiplexer
    ``log_mux_<group>`` that stacks the ports in table order (one publish event for all of
    them). ``key(subsystem, port)`` names each signal for :func:`read_logs` (default: the port
    name)."""
    from pydrake.systems.primitives import LogVectorOutput, Multiplexer

    ports = [systems[name].GetOutputPort(port) for name, names in table.items() for port in names]
    mux = builder.AddSystem(Multiplexer(input_sizes=[p.size() for p in ports]))
    mux.set_name(f"log_mux_{group}")
    for i, port in enumerate(ports):
        builder.Connect(port, mux.get_input_port(i))
    sink = LogVectorOutput(mux.get_output_port(0), builder, period)
    sink.set_name(f"log_{group}")


def read_logs(diagram, root_context, table: dict, *, key=None, group: str = "signals") -> dict:
    """The samples :func:`add_log_sinks` logged for ``table`` (the same ``key`` and
    ``group``): signal key -> (samples, size) array, and "time" -> (samples,) [s]."""
    mux = diagram.GetSubsystemByName(f"log_mux_{group}")
    data = diagram.GetSubsystemByName(f"log_{group}").FindLog(root_context)
    samples = data.data().T
    out, start, i = {}, 0, 0
    for name, ports in table.items():
        for port in ports:
            size = mux.get_input_port(i).size()
            out[port if key is None else key(name, port)] = samples[:, start : start + size].copy()
            start, i = start + size, i + 1
    out["time"] = data.sample_times().copy()
    return out


def clear_logs(diagram, root_context, *, group: str = "signals") -> None:
    """Empty the log of :func:`add_log_sinks` (it lives in the Context outside its state, so a
    branch restored from a saved Context keeps appending to it unless cleared)."""
    diagram.GetSubsystemByName(f"log_{group}").FindMutableLog(root_context).Clear()
