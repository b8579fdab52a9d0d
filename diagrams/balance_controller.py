"""The balance-controller block of each comparison method (issue 5, paper Sec. VI-B).

One table, ``METHOD_CONTROLLERS``, maps a method name (the keys of
``diagrams.sweep_backends.METHOD_SWITCHES``) to the block that turns the measured state and the
pattern generator's horizon into P_0, dF_1 and the end-of-step CP: the CP-MPC of eq. (6)
(``systems/cp_mpc.py``), the instantaneous CP feedback of [15] (``systems/cp_feedback.py``) or
the ZMP-tracking MPC of [21] (``systems/zmp_mpc.py``). The LIPM and the whole-body diagrams
both build it here, under the name ``cp_mpc``, with the same parameters.
"""

from systems.cp_feedback import CpFeedbackController, CpFeedbackParams
from systems.cp_mpc import CpMpcController, CpMpcParams
from systems.zmp_mpc import ZmpMpcController, ZmpMpcParams

# method -> balance-controller block (the method names of diagrams.sweep_backends)
METHOD_CONTROLLERS = {
    "proposed": "cp_mpc",  # CP-MPC with dF + stepping 500:1:1000 (DSP scaler off)
    "proposed_dsp": "cp_mpc",  # the same with the DSP scaler
    "cpmpc_khadiv": "cp_mpc",  # method 2: CP-MPC [11] without dF + stepping [24]
    "cp_feedback_khadiv": "cp_feedback",  # method 3: CP feedback [15] + stepping [24]
    "zmp_mpc_stepping": "zmp_mpc",  # method 4: ZMP-MPC with dF [21] + our stepping
    "no_stepping": "cp_mpc",  # fixed footsteps, CP-MPC ZMP only
}


def balance_horizon_samples(*, method: str, mpc: CpMpcParams, zmp_mpc: ZmpMpcParams) -> int:
    """N of the pattern generator's horizon: the ZMP-MPC's own N (2.5 s) or the CP-MPC's."""
    return (
        zmp_mpc.horizon_samples if METHOD_CONTROLLERS[method] == "zmp_mpc" else mpc.horizon_samples
    )


def make_balance_controller(
    *,
    method: str,
    mpc: CpMpcParams,
    cp_feedback: CpFeedbackParams,
    zmp_mpc: ZmpMpcParams,
    com_height: float,
    max_footsteps: int,
):
    """The block of ``method`` (ports as ``CpMpcController``: input ``horizon`` and
    ``capture_point``, except the ZMP-MPC, which takes ``com`` and ``com_velocity`` (2 each);
    outputs ``desired_zmp``, ``footstep_displacement``, ``cp_end_of_ssp``, ``mpc_status``)."""
    kind = METHOD_CONTROLLERS[method]
    if kind == "cp_feedback":
        return CpFeedbackController(params=cp_feedback, com_height=com_height)
    if kind == "zmp_mpc":
        return ZmpMpcController(
            params=zmp_mpc,
            horizon_samples=zmp_mpc.horizon_samples,
            sample_time=mpc.sample_time,
            com_height=com_height,
            max_footsteps=max_footsteps,
        )
    return CpMpcController(params=mpc, com_height=com_height, max_footsteps=max_footsteps)
