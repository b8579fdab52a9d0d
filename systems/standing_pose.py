"""The standing pose: the whole-body IK's targets and solution for TOCABI standing flat.

Both soles flat on the ground at y = +-foot_y, the CoM above their midpoint at a given height:
the start of every walking run (diagrams/walking.py) and the reference pose of the IK tests.
"""

import numpy as np

from systems.validation import require_positive
from systems.whole_body_ik import IkTargets, WholeBodyIk


def standing_targets(
    *, com_height: float, foot_y: float = 0.1225, com_xy=(0.0, 0.0), yaw: float = 0.0
) -> IkTargets:
    """Both soles flat on the ground at (0, +-foot_y, 0), CoM at (com_xy, com_height)."""
    require_positive("com_height", com_height, unit="m")
    require_positive("foot_y", foot_y, unit="m")
    return IkTargets(
        com=np.array([com_xy[0], com_xy[1], com_height], dtype=float),
        left_foot=np.array([0.0, foot_y, 0.0, 0.0, 0.0, yaw]),
        right_foot=np.array([0.0, -foot_y, 0.0, 0.0, 0.0, yaw]),
        pelvis_rpy=np.array([0.0, 0.0, yaw]),
    )


def ik_for_standing(
    *,
    com_height: float,
    foot_y: float = 0.1225,
    com_xy=(0.0, 0.0),
    ik: WholeBodyIk,
):
    """Solve the standing pose for a CoM height above the ground (soles flat at z = 0).

    Returns (q_joints (the IK's actuated joints), q_full (plant q, floating base included: a
    ready initial state for a plant built with the same plant factory), info).
    Raises RuntimeError if the target is unreachable (e.g. a CoM height the legs cannot reach).
    """
    targets = standing_targets(com_height=com_height, foot_y=foot_y, com_xy=com_xy)
    q_joints, info = ik.solve(targets, ik.initial_guess(targets), max_iterations=100)
    if not info["converged"]:
        raise RuntimeError(
            f"ik_for_standing(com_height={com_height:g}) did not converge: "
            f"position error {info['position_error']:.2e} m"
        )
    return q_joints, info["q"], info
