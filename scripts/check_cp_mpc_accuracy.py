"""CP-MPC accuracy against an independent Clarabel solve, on every solve of a pushed LIPM walk.

    PYTHONPATH=. .venv/bin/python scripts/check_cp_mpc_accuracy.py [--scenario FILE]
                                  [--scenario-text YAML]

Runs the LIPM walk of ``--scenario`` (default the Fig. 3(a) push,
examples/scenarios/lipm_fig3a.yaml), records the inputs of every CP-MPC solve (the horizon, the
measured CP xi_0, the ZMP applied over the previous sample p_{-1}) and the controller's answer
(P, dF, solve times per axis, fallback, second attempts by Clarabel), re-solves each problem
with Clarabel and prints one markdown table row: the fallbacks and second attempts over all
solves, max and p99 |P_0 - Clarabel| and max |dF_1 - Clarabel| over the solves from the push
on, and the median and p99 solve time per axis (thread CPU and wall) over all solves; the line
above it gives the largest difference anywhere in P and dF.

The reference (:func:`reference_solve`) is written from eq. (4)-(6) directly and shares no
matrix with ``systems/cp_mpc.py``: the CPs xi_1..xi_N are variables, eq. (4)
xi_{k+1} = A xi_k + B p_k is a set of equalities, and the cost is eq. (5) summed plus
w_f ||dF||^2 with the controller's weights and rate convention (``CpMpcParams``). The
controller's second attempt is Clarabel too, but on its own program (the CPs' form, the ZMP
eliminated), so the two solves share the solver only.
"""

from __future__ import annotations

import argparse
import copy
import logging
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram

from diagrams.lipm_walking import load_lipm_scenario, simulate_lipm
from systems.cp_mpc import CpMpc, CpMpcParams
from systems.mpc_horizon import MpcHorizon

SCENARIO = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "lipm_fig3a.yaml"
GRAVITY = 9.81  # g [m/s^2], eq. (1)


@dataclass
class Problem:
    """One CP-MPC solve of the closed loop: its inputs and the controller's answer."""

    hz: MpcHorizon  # the horizon at hz.t0 (references, bounds, S_f)
    cp: np.ndarray  # (2,) measured CP xi_0 [m]
    p_last: np.ndarray  # (2,) ZMP applied over the previous sample p_{-1} [m]
    footstep_adjustment: bool  # dF free within its bounds (False: pinned to the plan) [-]
    zmp: np.ndarray  # (N, 2) the controller's P [m]
    df: np.ndarray  # (m, 2) the controller's dF [m]
    status: float  # 0 solved, 1 fallback [-]
    second_attempt: np.ndarray  # (2,) 1 where the second attempt (Clarabel) solved the axis [-]
    solve_time: np.ndarray  # (2,) wall time per axis [s]
    solve_cpu_time: np.ndarray  # (2,) thread CPU time per axis [s]


def record_problems(scenario) -> tuple[list[Problem], object]:
    """Runs ``scenario`` with every ``CpMpc.solve`` recorded; returns (problems, result)."""
    problems: list[Problem] = []
    solve = CpMpc.solve

    def recording(self, hz, cp, *, previous=None):
        p_last = previous.zmp[0] if previous is not None and previous.zmp is not None else None
        hz_in = copy.deepcopy(hz)
        plan = solve(self, hz, cp, previous=previous)
        problems.append(
            Problem(
                hz=hz_in,
                cp=np.array(cp, dtype=float),
                p_last=np.array(hz_in.p_ref_prev if p_last is None else p_last, dtype=float),
                footstep_adjustment=self.footstep_adjustment,
                zmp=plan.zmp.copy(),
                df=plan.df.copy(),
                status=plan.status,
                second_attempt=plan.second_attempt.copy(),
                solve_time=plan.solve_time.copy(),
                solve_cpu_time=plan.solve_cpu_time.copy(),
            )
        )
        return plan

    CpMpc.solve = recording
    try:
        result = simulate_lipm(scenario)
    finally:
        CpMpc.solve = solve
    return problems, result


def reference_solve(
    problem: Problem, params: CpMpcParams, com_height: float
) -> tuple[np.ndarray, np.ndarray]:
    """(P (N, 2), dF (m, 2)) of eq. (6) solved by Clarabel in the non-condensed form.

    Per axis: variables xi_1..xi_N, p_0..p_{N-1}, dF_1..dF_m; equalities eq. (4)
    xi_{k+1} = A xi_k + B p_k (A = e^{omega Ts}, B = 1 - A, xi_0 the measured CP); cost
    sum_k w_xi,k (xi_k - xi_ref,k)^2 (xi_1 w_cp_first, xi_2..xi_n_near w_cp_near, then w_cp_far,
    xi_N w_cp_terminal) + w_p sum_k r_k^2 + w_f ||dF||^2 with r_k = p_k - p_{k-1} (eq. 5) or,
    with ``rate_about_reference``, the rate of p - p_ref; constraints p_k - S_f,lower[k] dF >=
    b_p,lo,k, p_k - S_f,upper[k] dF <= b_p,hi,k and the dF box (pinned to the plan in force
    without footstep adjustment)."""
    hz = problem.hz
    n, m = hz.xi_ref.shape[0], hz.df_lb.shape[0]
    omega = math.sqrt(GRAVITY / com_height)
    a = math.exp(omega * hz.sample_time)
    b = 1.0 - a
    w_xi = np.array(
        [
            params.w_cp_terminal
            if k == n
            else params.w_cp_first
            if k == 1
            else params.w_cp_near
            if k <= params.n_near
            else params.w_cp_far
            for k in range(1, n + 1)
        ]
    )
    zmp, df = np.zeros((n, 2)), np.zeros((m, 2))
    for axis in range(2):
        prog = MathematicalProgram()
        xi = prog.NewContinuousVariables(n, "xi")
        p = prog.NewContinuousVariables(n, "p")
        f = prog.NewContinuousVariables(m, "dF")
        # eq. (4): xi_1 - B p_0 = A xi_0, xi_{k+1} - A xi_k - B p_k = 0
        dyn = np.zeros((n, 2 * n))
        rhs = np.zeros(n)
        for k in range(n):
            dyn[k, k] = 1.0
            if k > 0:
                dyn[k, k - 1] = -a
            dyn[k, n + k] = -b
        rhs[0] = a * problem.cp[axis]
        prog.AddLinearEqualityConstraint(dyn, rhs, np.concatenate([xi, p]))
        # eq. (5): CP tracking and ZMP rate; then the dF regulation of eq. (6)
        prog.AddQuadraticErrorCost(np.diag(w_xi), hz.xi_ref[:, axis], xi)
        rate = np.eye(n) - np.eye(n, k=-1)
        shift = np.zeros(n)
        shift[0] = problem.p_last[axis]
        if params.rate_about_reference:
            ref = np.concatenate([[hz.p_ref_prev[axis]], hz.p_ref[:, axis]])
            target = np.diff(ref)
            target[0] += problem.p_last[axis]
        else:
            target = shift
        root = math.sqrt(params.w_zmp_rate)
        prog.Add2NormSquaredCost(root * rate, root * target, p)
        prog.AddQuadraticCost(2.0 * params.w_step * np.eye(m), np.zeros(m), f, is_convex=True)
        # eq. (6): A_p [P; dF] within the ZMP bounds, one S_f per bound side
        prog.AddLinearConstraint(
            np.hstack([np.eye(n), -hz.s_lower[:, :, axis]]),
            hz.zmp_lb[:, axis],
            np.full(n, np.inf),
            np.concatenate([p, f]),
        )
        prog.AddLinearConstraint(
            np.hstack([np.eye(n), -hz.s_upper[:, :, axis]]),
            np.full(n, -np.inf),
            hz.zmp_ub[:, axis],
            np.concatenate([p, f]),
        )
        lo, hi = (
            (hz.df_lb[:, axis], hz.df_ub[:, axis])
            if problem.footstep_adjustment
            else (hz.df_planned[:, axis], hz.df_planned[:, axis])
        )
        prog.AddBoundingBoxConstraint(lo, hi, f)
        result = ClarabelSolver().Solve(prog)
        if not result.is_success():
            raise RuntimeError(
                f"Clarabel {result.get_solution_result()} at t = {hz.t0:.3f} s, axis {axis}"
            )
        zmp[:, axis], df[:, axis] = result.GetSolution(p), result.GetSolution(f)
    return zmp, df


@dataclass
class Accuracy:
    """Differences of the controller from the reference over the compared solves."""

    solves: int  # compared solves (each two axes) [-]
    p0_max: float  # max |P_0 - Clarabel| over solves and axes [m]
    p0_p99: float  # 99th percentile of |P_0 - Clarabel| over solves and axes [m]
    df1_max: float  # max |dF_1 - Clarabel| [m]
    p_max: float  # max |P - Clarabel| over the whole horizon [m]
    df_max: float  # max |dF - Clarabel| over all footsteps [m]
    over_1mm: int  # axis solves with P or dF more than 1 mm off [-]
    fallbacks: int  # solves that fell back [-]
    second_attempts: int  # axis solves by the Clarabel second attempt [-]


def accuracy(problems: list[Problem], params: CpMpcParams, com_height: float) -> Accuracy:
    """Compares every problem's answer with :func:`reference_solve`."""
    d_p0, d_df1, d_p, d_df, over = [], [], [], [], 0
    for pr in problems:
        zmp, df = reference_solve(pr, params, com_height)
        ep, ef = np.abs(pr.zmp - zmp), np.abs(pr.df - df)
        d_p0.extend(ep[0])
        d_df1.extend(ef[0])
        d_p.append(ep.max())
        d_df.append(ef.max())
        over += int(np.sum(np.maximum(ep.max(axis=0), ef.max(axis=0)) > 1e-3))
    return Accuracy(
        solves=len(problems),
        p0_max=float(np.max(d_p0)),
        p0_p99=float(np.percentile(d_p0, 99)),
        df1_max=float(np.max(d_df1)),
        p_max=float(np.max(d_p)),
        df_max=float(np.max(d_df)),
        over_1mm=over,
        fallbacks=sum(pr.status > 0.5 for pr in problems),
        second_attempts=int(sum(pr.second_attempt.sum() for pr in problems)),
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(SCENARIO), help="LIPM scenario YAML")
    ap.add_argument("--scenario-text", default=None, help="YAML overrides of the scenario")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.ERROR)
    scenario = load_lipm_scenario(args.scenario, overrides=args.scenario_text)
    problems, result = record_problems(scenario)
    t_push = min((p.start_time for p in scenario.resolved_pushes()), default=0.0)
    after = [pr for pr in problems if pr.hz.t0 >= t_push - 1e-9]
    acc = accuracy(after, scenario.mpc, scenario.lipm.com_height)
    cpu = np.array([pr.solve_cpu_time for pr in problems]) * 1e3
    wall = np.array([pr.solve_time for pr in problems]) * 1e3
    fallbacks = sum(pr.status > 0.5 for pr in problems)
    seconds = int(sum(pr.second_attempt.sum() for pr in problems))
    print(
        f"{len(problems)} solves, {acc.solves} from the push at {t_push:.2f} s; "
        f"survived={result.survived}, {fallbacks} fallbacks ({acc.fallbacks} from the push), "
        f"{seconds} axis solves by the Clarabel second attempt; {acc.over_1mm} axis solves "
        f"more than 1 mm off; max |P - Clarabel| {acc.p_max * 1e3:.3f} mm, "
        f"max |dF - Clarabel| {acc.df_max * 1e3:.3f} mm"
    )
    print(
        "| fallbacks | second attempts | max / p99 abs(P_0 - Clarabel) [mm] "
        "| max abs(dF_1 - Clarabel) [mm] | CPU median / p99 x, y [ms] "
        "| wall median / p99 x, y [ms] |"
    )
    print("|---|---|---|---|---|---|")

    def ms(t):
        med, p99 = np.median(t, axis=0), np.percentile(t, 99, axis=0)
        return f"{med[0]:.2f} / {p99[0]:.2f}, {med[1]:.2f} / {p99[1]:.2f}"

    print(
        f"| {fallbacks} | {seconds} "
        f"| {acc.p0_max * 1e3:.3f} / {acc.p0_p99 * 1e3:.3f} | {acc.df1_max * 1e3:.3f} "
        f"| {ms(cpu)} | {ms(wall)} |"
    )


if __name__ == "__main__":
    main()
