"""OSQP's own messages about bad QP data go to the Python log, not to the terminal."""

import dataclasses
import logging

import numpy as np
from pydrake.solvers import MathematicalProgram, OsqpSolver, SolutionResult, SolverOptions

from diagrams.tocabi_station import tocabi_support_geometry
from systems.cp_mpc import CpMpc, CpMpcParams
from systems.footstep_planner import GaitParams
from systems.pattern_generator import WalkingPattern
from systems.qp_logging import crossed_bounds, solve_logged

LOG = logging.getLogger("test_qp_logging")


def _box_qp(lower, upper):
    prog = MathematicalProgram()
    x = prog.NewContinuousVariables(2, "x")
    prog.AddQuadraticCost(np.eye(2), np.array([-1.0, -2.0]), x, is_convex=True)
    prog.AddBoundingBoxConstraint(lower, upper, x)
    return prog, x


def test_crossed_bounds_are_solved_quietly_and_logged(capfd, caplog):
    lower, upper = np.array([0.5, -1.0]), np.array([0.2, 1.0])
    assert crossed_bounds({"box": (lower, upper)}) == ["box[0]: 0.5 > 0.2"]
    prog, _ = _box_qp(lower, upper)
    with caplog.at_level(logging.WARNING, logger=LOG.name):
        result = solve_logged(
            OsqpSolver(),
            prog,
            None,
            SolverOptions(),
            bounds={"box": (lower, upper)},
            log=LOG,
            label="test QP",
        )
    assert result.get_solution_result() == SolutionResult.kInvalidInput
    terminal = capfd.readouterr()
    assert "validate_data" not in terminal.out + terminal.err
    assert "test QP" in caplog.text and "box[0]: 0.5 > 0.2" in caplog.text
    assert "validate_data" in caplog.text  # OSQP's own words, in the log


def test_valid_bounds_solve_as_before_without_a_log(caplog):
    lower, upper = np.array([-1.0, -1.0]), np.array([0.5, 1.0])
    prog, x = _box_qp(lower, upper)
    with caplog.at_level(logging.WARNING, logger=LOG.name):
        result = solve_logged(
            OsqpSolver(),
            prog,
            None,
            SolverOptions(),
            bounds={"box": (lower, upper)},
            log=LOG,
            label="test QP",
        )
    assert result.is_success()
    np.testing.assert_allclose(result.GetSolution(x), [0.5, 1.0], atol=1e-4)  # the clipped
    assert caplog.text == ""


def test_cp_mpc_with_crossed_step_bounds_logs_and_keeps_the_previous_plan(capfd, caplog):
    core = WalkingPattern(gait=GaitParams(), com_height=0.89)
    geometry = tocabi_support_geometry()
    hz = core.horizon(core.initial_state(), 5.9, geometry, 75, 0.02)
    xi0 = core.evaluate(core.initial_state(), [5.9])[1][0]
    mpc = CpMpc(params=CpMpcParams(), com_height=0.89, max_footsteps=geometry.max_footsteps)
    good = mpc.solve(hz, xi0)
    crossed = dataclasses.replace(hz, df_lb=hz.df_ub + 0.01)  # lower bound above the upper
    capfd.readouterr()
    with caplog.at_level(logging.WARNING, logger="systems.cp_mpc"):
        plan = mpc.solve(crossed, xi0, previous=good)
    terminal = capfd.readouterr()
    assert "validate_data" not in terminal.out + terminal.err
    assert "validate_data" in caplog.text and "CP-MPC axis 0" in caplog.text
    assert plan.status == 1.0  # the failed solve's fallback: the previous plan, shifted
    np.testing.assert_allclose(plan.zmp[:-1], good.zmp[1:])
