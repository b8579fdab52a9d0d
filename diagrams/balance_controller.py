"""The balance-controller block of each comparison method (issue 5, paper Sec. VI-B).

One table, ``METHOD_CONTROLLERS``, maps a method name (the keys of
``sweeps.backends.METHOD_SWITCHES``) to the block that turns the measured state and the
pattern generator's horizon into P_0, dF_1 and the end-of-step CP: the CP-MPC of eq. (6)
(``systems/cp_mpc.py``), the instantaneous CP feedback of [15] (``systems/cp_feedback.py``) or
the ZMP-tracking MPC of [21] (``systems/zmp_mpc.py``). The LIPM and the whole-body diagrams
both build it here, under the name ``cp_mpc``, with the same parameters.
"""

from systems.cp_feedback import CpFeedbackController
from systems.cp_mpc import CpMpcController
from systems.zmp_mpc import ZmpMpcController

# method -> balance-controller block (the method names of sweeps.backends)
METHOD_CONTROLLERS = {
    "proposed": "cp_mpc",  # CP-MPC with dF + stepping 500:1:1000 (DSP scaler off)
    "proposed_dsp": "cp_mpc",  # the same with the DSP scaler
    "cpmpc_khadiv": "cp_mpc",  # method 2: CP-MPC [11] without dF + stepping [24]
    "cp_feedback_khadiv": "cp_feedback",  # method 3: CP feedback [15] + stepping [24]
    "zmp_mpc_stepping": "zmp_mpc",  # method 4: ZMP-MPC with dF [21] + our stepping
    "no_stepping": "cp_mpc",  # fixed footsteps, CP-MPC ZMP only
}


# (subsystem, output ports) of the balance-control signals both walking diagrams log; the log
# key is the port name
CONTROL_LOGGED = {
    "pattern_generator": (
        "gait_phase",
        "cp_reference",
        "zmp_reference",
        "com_reference",
        "support_polygon",
        "foot_positions",
    ),
    "cp_mpc": ("desired_zmp", "footstep_displacement", "cp_end_of_ssp", "mpc_status"),
    "stepping": ("step_update", "optimal_step", "stepping_status"),
    "dsp_scaler": ("dsp_time", "dsp_scale"),
}


def balance_horizon_samples(scenario) -> int:
    """N of the pattern generator's horizon for ``scenario.method``: the ZMP-MPC's own N
    (2.5 s) or the CP-MPC's. ``scenario``: a LipmScenario or a WalkingScenario."""
    if METHOD_CONTROLLERS[scenario.method] == "zmp_mpc":
        return scenario.zmp_mpc.horizon_samples
    return scenario.mpc.horizon_samples


def make_balance_controller(scenario, *, com_height: float):
    """The block of ``scenario.method`` (its ``mpc``, ``cp_feedback``, ``zmp_mpc`` and
    ``geometry.max_footsteps``). Ports as ``CpMpcController``: inputs ``horizon`` and
    ``capture_point``, except the ZMP-MPC, which takes ``com`` and ``com_velocity`` (2 each);
    outputs ``desired_zmp``, ``footstep_displacement``, ``cp_end_of_ssp``, ``mpc_status``."""
    kind = METHOD_CONTROLLERS[scenario.method]
    m = scenario.geometry.max_footsteps
    if kind == "cp_feedback":
        return CpFeedbackController(params=scenario.cp_feedback, com_height=com_height)
    if kind == "zmp_mpc":
        return ZmpMpcController(
            params=scenario.zmp_mpc,
            horizon_samples=scenario.zmp_mpc.horizon_samples,
            sample_time=scenario.mpc.sample_time,
            com_height=com_height,
            max_footsteps=m,
        )
    return CpMpcController(params=scenario.mpc, com_height=com_height, max_footsteps=m)
