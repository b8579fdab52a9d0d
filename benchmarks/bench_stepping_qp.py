"""Stepping-QP (eq. (7)) solve time over representative states of a pushed walk in place.

States: both support sides, elapsed times 0..0.55 s of a 0.6 s SSP, CP errors from the
nominal (consistent) CP of -0.15..+0.05 m in x and -0.05..+0.05 m in y, plus solves with the
time pinned (the frozen window). Reports median and p99 of
- the whole periodic update (``SteppingCore.update``: input checks, nominals, QP, freeze logic),
- the QP alone (``StepAdjustmentQp.solve``: coefficient/bound updates + OsqpSolver.Solve),
- OSQP's own setup / solve / polish times (from the solver details),
for the proposed weights (500:1:1000) and the [24] baseline (1:5:1000). Target: median <= 0.2 ms.

Run: .venv/bin/python benchmarks/bench_stepping_qp.py [--closed-loop]
(--closed-loop also times every update of the LIPM closed loop of diagrams/lipm_walking.py
with the paper's Fig. 3(a) push, about 20 s of wall time.)
"""

from __future__ import annotations

import itertools
import logging
import math
import sys
import time

import numpy as np

from systems.step_adjustment import KHADIV_WEIGHTS, PAPER_WEIGHTS, SteppingCore, SteppingParams

OMEGA = math.sqrt(9.81 / 0.9)
T_NOM = 0.6
WIDTH = 0.245


def states():
    """(gait_phase, capture_point, footstep_displacement, cp_end_of_ssp, pinned T or None)."""
    errs_x = np.linspace(-0.15, 0.05, 9)
    errs_y = np.linspace(-0.05, 0.05, 5)
    times = np.linspace(0.0, 0.55, 12)
    out = []
    for side, ex, ey, t in itertools.product((1.0, -1.0), errs_x, errs_y, times):
        f0 = np.array([0.0, side * WIDTH / 2])
        fref = np.array([0.0, -side * WIDTH / 2])
        b_nom = np.array([0.0, side * WIDTH / (1.0 + math.exp(OMEGA * T_NOM))])
        xi_t = fref + b_nom
        xi_nom = f0 + (xi_t - f0) * math.exp(-OMEGA * (T_NOM - t))
        err = np.array([ex, ey])
        xi = xi_nom + err
        d_f = np.clip(err * math.exp(OMEGA * (T_NOM - t)) * 0.5, -0.15, 0.15)
        gait = np.array([1.0, 5.0, t, T_NOM, *f0, *fref, side])  # systems/gait_phase.py
        pinned = T_NOM if t > T_NOM - 0.1 else None
        out.append((gait, xi, d_f, xi_t + err * math.exp(OMEGA * (T_NOM - t)), pinned))
    return out


def qp_arguments(core: SteppingCore, gait, xi, d_f, xi_t, pinned) -> dict:
    """The keyword arguments of ``StepAdjustmentQp.solve`` (eq. (7)) at a state of
    ``states()``, nominals included, as ``SteppingCore.update`` forms them."""
    f_nom, b_nom = core.nominals(
        support_foot=gait[4:6], step_reference=gait[6:8], step_displacement=d_f, cp_end_of_ssp=xi_t
    )
    return dict(
        capture_point=xi,
        support_foot=gait[4:6],
        elapsed_time=gait[2],
        step_nominal=f_nom,
        ssp_time_nominal=T_NOM,
        cp_offset_nominal=b_nom,
        step_reference=gait[6:8],
        fixed_ssp_time=pinned,
    )


def bench(weights, nominal_source: str, label: str, repeats: int = 3) -> None:
    core = SteppingCore(
        params=SteppingParams(),
        omega=OMEGA,
        nominal_ssp_time=T_NOM,
        weights=weights,
        nominal_source=nominal_source,
    )
    qp = core.qp
    data = states()
    update_times, qp_times, osqp = [], [], {"setup": [], "solve": [], "polish": []}
    fails = relaxed = 0
    for _ in range(repeats):
        for gait, xi, d_f, xi_t, pinned in data:
            arguments = qp_arguments(core, gait, xi, d_f, xi_t, pinned)
            t0 = time.perf_counter()
            sol = qp.solve(**arguments)
            qp_times.append(time.perf_counter() - t0)
            fails += not sol.success
            relaxed += sol.relaxed
            state = core.initial_state()
            t0 = time.perf_counter()
            core.update(
                state, capture_point=xi, gait_phase=gait, step_displacement=d_f, cp_end_of_ssp=xi_t
            )
            update_times.append(time.perf_counter() - t0)
    # OSQP's internal timings of one more pass (solver details of the last solve each time)
    for gait, xi, d_f, xi_t, pinned in data:
        qp.solve(**qp_arguments(core, gait, xi, d_f, xi_t, pinned))
        details = qp.solver.Solve(qp.prog, None, qp.options).get_solver_details()
        osqp["setup"].append(details.setup_time)
        osqp["solve"].append(details.solve_time)
        osqp["polish"].append(details.polish_time)

    def ms(values, q):
        return 1e3 * float(np.percentile(values, q))

    n = len(data)
    print(
        f"{label}: {n} states x {repeats} repeats; {fails} failed solves, {relaxed} with the "
        "b bounds dropped (push beyond them)"
    )
    print(
        f"  update (core.update): median {ms(update_times, 50):.3f} ms, "
        f"p99 {ms(update_times, 99):.3f} ms"
    )
    print(
        f"  QP (solve):           median {ms(qp_times, 50):.3f} ms, p99 {ms(qp_times, 99):.3f} ms"
    )
    print(
        "  OSQP internal median: setup {:.3f} ms, solve {:.3f} ms, polish {:.3f} ms".format(
            *(ms(osqp[k], 50) for k in ("setup", "solve", "polish"))
        )
    )


def bench_closed_loop() -> None:
    """Times of every SteppingCore.update in the LIPM closed loop with the Fig. 3(a) push."""
    from diagrams.lipm_walking import LipmScenario, simulate_lipm
    from systems.push import Push

    times, original = [], SteppingCore.update

    def timed(self, *args, **kwargs):
        t0 = time.perf_counter()
        out = original(self, *args, **kwargs)
        if kwargs["gait_phase"][0] > 0.5:  # SSP samples (a DSP solves nothing)
            times.append(time.perf_counter() - t0)
        return out

    SteppingCore.update = timed
    try:
        push = Push(
            magnitude=225.0, direction_deg=270.0, duration=0.2, ssp_index=5, fraction_left=0.7
        )
        result = simulate_lipm(LipmScenario(pushes=[push]))
    finally:
        SteppingCore.update = original
    print(
        f"closed loop (LIPM, 14 steps, Fig. 3(a) push, survived={result.survived}): "
        f"{len(times)} SSP updates, median {1e3 * np.median(times):.3f} ms, "
        f"p99 {1e3 * np.percentile(times, 99):.3f} ms"
    )


if __name__ == "__main__":
    logging.getLogger("systems.step_adjustment").setLevel(logging.ERROR)
    bench(PAPER_WEIGHTS, "mpc", "proposed 500:1:1000")
    bench(KHADIV_WEIGHTS, "plan", "baseline [24] 1:5:1000")
    if "--closed-loop" in sys.argv:
        bench_closed_loop()
