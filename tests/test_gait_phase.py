"""Gait phase vector: named layout, typed view, refusal of vectors that do not fit it."""

import numpy as np
import pytest

from systems.gait_phase import (
    GAIT_PHASE_SIZE,
    LANDING_YAW,
    LEFT,
    NO_SUPPORT,
    REFERENCE_LANDING,
    RIGHT,
    SSP_FLAG,
    SSP_INDEX,
    SSP_TIME,
    SUPPORT_FOOT,
    SUPPORT_SIDE,
    SUPPORT_YAW,
    TIME_IN_PHASE,
    GaitPhase,
)


def test_layout_covers_every_entry_once():
    used = [SSP_FLAG, SSP_INDEX, TIME_IN_PHASE, SSP_TIME, SUPPORT_SIDE, SUPPORT_YAW, LANDING_YAW]
    used += (
        list(range(GAIT_PHASE_SIZE))[SUPPORT_FOOT] + list(range(GAIT_PHASE_SIZE))[REFERENCE_LANDING]
    )
    assert sorted(used) == list(range(GAIT_PHASE_SIZE))


def test_view_round_trips_and_names_the_feet():
    v = np.array([1.0, 3.0, 0.25, 0.55, 0.01, -0.1225, 0.02, 0.1225, RIGHT, 0.0, 0.0])
    phase = GaitPhase.from_vector(v)
    assert phase.is_ssp and phase.ssp_index == 3
    assert phase.time_in_phase == 0.25 and phase.ssp_time == 0.55
    np.testing.assert_array_equal(phase.support_foot, [0.01, -0.1225])
    np.testing.assert_array_equal(phase.reference_landing, [0.02, 0.1225])
    assert phase.right_support and not phase.left_support and phase.swing_side == LEFT
    np.testing.assert_array_equal(phase.to_vector(), v)
    v[SUPPORT_SIDE] = LEFT
    assert GaitPhase.from_vector(v).left_support
    initial = GaitPhase.from_vector(
        [0.0, 0.0, 1.0, 0.6, 0, 0.1225, 0, -0.1225, NO_SUPPORT, 0.0, 0.0]
    )
    assert not (initial.left_support or initial.right_support)
    assert initial.swing_side == NO_SUPPORT


@pytest.mark.parametrize(
    "vector, message",
    [
        ([1.0, 3.0, 0.25, 0.6, 0, 0.1, 0, -0.1, 1.0], "gait_phase has 9 entries"),
        ([1.0, 3.0, np.nan, 0.6, 0, 0.1, 0, -0.1, 1.0, 0, 0], "finite"),
        ([1.0, 3.0, 0.25, 0.6, 0, 0.1, 0, -0.1, 1.0, 0, np.inf], "finite"),
        ([1.0, 3.0, 0.25, 0.6, 0, 0.1, 0, -0.1, 0.0, 0, 0], r"support side\) = 0 with ssp_index 3"),
        ([1.0, 3.0, 0.25, 0.6, 0, 0.1, 0, -0.1, 0.5, 0, 0], r"\+1 \(left\) or -1 \(right\)"),
        ([0.0, 0.0, 0.25, 0.6, 0, 0.1, 0, -0.1, 1.0, 0, 0], "0 before SSP 1"),
    ],
)
def test_vectors_that_do_not_fit_the_layout_are_refused(vector, message):
    with pytest.raises(ValueError, match=message):
        GaitPhase.from_vector(vector)
