"""The walk advanced in pieces (`diagrams.walking.start_walking`, then `simulate_until_fall` to
successive times, as `benchmarks/bench_walking.py` alternates it with its reference plant) is
the walk advanced at once: the same plant state and the same log (but the solvers' timings),
bit for bit, through the lift-off of the first step."""

import numpy as np
import pytest

from diagrams.walking import build_walking_simulation, start_walking
from diagrams.walking_scenario import WalkingScenario
from systems.fall_detector import simulate_until_fall

END = 1.9  # s: the standing start (1.2 s shortened), the first DSP and the first lift-off


def _scenario() -> WalkingScenario:
    s = WalkingScenario(name="pieces")
    s.gait.n_steps = 1
    s.gait.t_init = 1.2
    s.gait.t_init_shift = 0.9
    s.recording.enabled = False
    s.validate()
    return s


def _run(pieces: list[float]):
    sim = build_walking_simulation(scenario=_scenario())
    simulator = start_walking(sim)
    for t in pieces:
        outcome = simulate_until_fall(
            simulator, fall_detector=sim.station.fall_detector, duration=t
        )
        assert outcome.survived, str(outcome)
    root = simulator.get_context()
    plant = sim.station.plant
    state = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(root))
    return state, sim.log(root)


@pytest.mark.slow
def test_walk_in_pieces_is_the_walk_at_once():
    whole_state, whole_log = _run([END])
    pieces = [round(0.1 * k, 10) for k in range(1, int(END / 0.1))] + [END]
    piece_state, piece_log = _run(pieces)
    assert np.array_equal(whole_state, piece_state)
    assert whole_log.keys() == piece_log.keys()
    for key, values in whole_log.items():
        if key != "solver_stats":  # the QP solvers' wall and CPU times
            assert np.array_equal(values, piece_log[key], equal_nan=True), key
    # the pieces cover a lift-off: at the end the left foot is loaded, the right one is not
    assert whole_log["contact"][-1].tolist() == [1.0, 0.0]
