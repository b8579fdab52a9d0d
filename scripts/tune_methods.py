"""The comparison methods' free parameters, chosen by one rule (docs/decisions.md,
"Comparison methods", "One tuning rule").

    python scripts/tune_methods.py                      # LIPM stage, 2 processes
    python scripts/tune_methods.py --wholebody          # and the whole-body stage
    python scripts/tune_methods.py --methods cp_feedback_khadiv --workers 1

Rule, for every method alike: its free parameters (``GRID``; what the paper's text fixes stays:
the stepping weights 1:5:1000 of [24] and 500:1:1000 of eq. (7), the ZMP-MPC's published alpha
and gamma) keep their published value (where none is published, the project's value: the first
point of the grid) if the method passes the walk criterion (``sweeps.walk_criterion``) with it;
otherwise they take the next point of the grid, in the grid's order (away from the published
value), that passes. If none passes, the point whose whole-body walk without a push survived
with the smallest landing error. The criterion is screened in two stages:

- whole body (``--wholebody``; ``examples/scenarios/walk_in_place.yaml``), first: the 14-step
  walk without a push survived, every landing within 25 mm of F_des (the walk that
  ``examples/walk_in_place.py --method M`` runs). A grid of one point skips it (nothing to
  choose);
- LIPM (``examples/scenarios/dp_lipm.yaml``, the sweeps' scenario): the 14-step walk in place
  without a push, and 5 N s at 70 % left from the quick directions 0/90/180/270 deg.

The full criterion (12 directions, both models) is ``tests/test_walk_criterion.py``'s. The
chosen values are the defaults of the blocks that only the method uses
(``systems/cp_feedback.py``, ``systems/zmp_mpc.py``).

Every point's result goes to ``<out>/<stage>_<method>_<label>.json``, so a rerun prints the
table without simulating again. Prints one row per point (method, parameter, value, stage,
criterion result, published value) and the chosen value per method.
"""

import argparse
import concurrent.futures
import json
import logging
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LIPM_SCENARIO = ROOT / "examples" / "scenarios" / "dp_lipm.yaml"
WHOLEBODY_SCENARIO = ROOT / "examples" / "scenarios" / "walk_in_place.yaml"
QUICK_DIRECTIONS = (0.0, 90.0, 180.0, 270.0)


def _gain(k) -> str:
    kx, ky = (k, k) if isinstance(k, float) else k
    return f"cp_feedback: {{gain_x: {kx}, gain_y: {ky}}}"


# method -> (parameter, published value, [(label, YAML overrides of the scenario)]); the
# points in the rule's order: the published value (or the project's) first
GRID = {
    "cp_feedback_khadiv": (
        "cp_feedback.gain_x, gain_y (K) [-]",
        "1.4 / 1.3 (TOCABI zmp_ctrl)",
        [("1.4/1.3", _gain((1.4, 1.3))), ("2.2", _gain(2.2)), ("3.0", _gain(3.0))],
    ),
    "zmp_mpc_stepping": (
        "zmp_mpc.w_step (dF weight w_f) [1/m^2]",
        "none (project: w_f = gamma = 1)",
        [("1", "zmp_mpc: {w_step: 1.0}"), ("100", "zmp_mpc: {w_step: 100.0}")],
    ),
    "cpmpc_khadiv": ("none (F_nom, b_nom from the plan; 1:5:1000)", "-", [("-", "")]),
    "proposed": (
        "mpc.w_step (dF weight w_f) [1/m^2]",
        "none for the LIPM (project: 100; whole body 0.01)",
        [("project", "")],
    ),
}


def _criterion(stage: str):
    from sweeps.walk_criterion import WalkCriterion

    if stage == "lipm":
        return WalkCriterion(directions_deg=QUICK_DIRECTIONS)
    return WalkCriterion(directions_deg=())


def _backend(stage: str, overrides: str):
    if stage == "lipm":
        from diagrams.lipm_walking import load_lipm_scenario
        from sweeps.backends import LipmBackend

        return LipmBackend(scenario=load_lipm_scenario(str(LIPM_SCENARIO), overrides=overrides))
    from diagrams.walking_scenario import load_walking_scenario
    from sweeps.wholebody import WholeBodyBackend

    return WholeBodyBackend(
        scenario=load_walking_scenario(str(WHOLEBODY_SCENARIO), overrides=overrides)
    )


def evaluate(stage: str, method: str, label: str, overrides: str, out: str) -> dict:
    """One grid point at one stage: the walk criterion's result (cached as JSON)."""
    from sweeps.walk_criterion import check_walk

    logging.getLogger("systems").setLevel(logging.ERROR)
    stem = f"{stage}_{method}_{label.replace('/', '-')}"  # a label's dots stay
    cached = Path(out) / f"{stem}.json"
    if cached.is_file():
        return json.loads(cached.read_text())
    start = time.process_time()
    check = check_walk(_backend(stage, overrides or None), method, _criterion(stage))
    row = {
        "stage": stage,
        "method": method,
        "label": label,
        "overrides": overrides,
        "passed": check.passed,
        "walked": check.walked,
        "check": str(check),
        "max_landing_error": check.max_landing_error,
        "cpu_time": time.process_time() - start,
    }
    cached.write_text(json.dumps(row))
    return row


def run_stage(stage: str, points: list, out: Path, workers: int) -> list[dict]:
    """Evaluate (method, label, overrides) points in processes, in order."""
    with concurrent.futures.ProcessPoolExecutor(workers) as pool:
        futures = [pool.submit(evaluate, stage, *point, str(out)) for point in points]
        return [f.result() for f in futures]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--methods", help=f"comma list from {list(GRID)}")
    p.add_argument("--workers", type=int, default=2, help="processes (>= 1)")
    p.add_argument("--wholebody", action="store_true", help="run the whole-body stage too")
    p.add_argument("--out", type=Path, default=Path("out") / "tune_methods")
    args = p.parse_args(argv)
    methods = [m.strip() for m in args.methods.split(",")] if args.methods else list(GRID)
    unknown = [m for m in methods if m not in GRID]
    if unknown:
        p.error(f"--methods: unknown {unknown}; known: {list(GRID)}")
    if args.workers < 1:
        p.error(f"--workers = {args.workers}: must be >= 1")
    args.out.mkdir(parents=True, exist_ok=True)
    # the whole-body walk first: it is cheaper than the LIPM stage's five walks and it is
    # where the published values fail
    stages = ("wholebody", "lipm") if args.wholebody else ("lipm",)
    rows, chosen = [], {}
    # each method's points in the rule's order; a point is evaluated only while no earlier
    # point of its method has passed every stage (one round per grid column)
    width = max(len(GRID[m][2]) for m in methods)
    for column in range(width):
        todo = [m for m in methods if m not in chosen and column < len(GRID[m][2])]
        alive = {m: GRID[m][2][column] for m in todo}
        for stage in stages:
            # a grid of one point has nothing to choose: its whole-body check is the test's
            points = [(m, *alive[m]) for m in alive if stage == "lipm" or len(GRID[m][2]) > 1]
            if not points:
                break
            results = run_stage(stage, points, args.out, args.workers)
            rows += results
            failed = {r["method"] for r in results if not r["passed"]}
            alive = {m: point for m, point in alive.items() if m not in failed}
        chosen.update({m: alive[m][0] for m in alive})
    # none passes: the point whose whole-body walk came nearest (walked, smallest landing
    # error), then checked on the LIPM too
    fallback = {}
    for m in methods:
        walked = [r for r in rows if r["method"] == m and r["stage"] == "wholebody" and r["walked"]]
        if m not in chosen and walked:
            best = min(walked, key=lambda r: r["max_landing_error"])
            fallback[m] = best["label"]
    labels = {m: dict(GRID[m][2]) for m in methods}
    rows += (
        run_stage(
            "lipm",
            [(m, label, labels[m][label]) for m, label in fallback.items()],
            args.out,
            args.workers,
        )
        if fallback
        else []
    )
    cpu = sum(r["cpu_time"] for r in rows)
    print(f"{len(rows)} evaluations, {cpu / 60:.0f} min of CPU time")
    print(f"{'method':19s} {'parameter':43s} {'value':8s} {'stage':9s} {'criterion':9s} published")
    for m in methods:
        param, published, _ = GRID[m]
        for r in (r for r in rows if r["method"] == m):
            verdict = "pass" if r["passed"] else "FAIL"
            print(f"{m:19s} {param:43s} {r['label']:8s} {r['stage']:9s} {verdict:9s} {published}")
    for m in methods:
        if m in chosen:
            print(f"  {m}: chosen {chosen[m]}")
        elif m in fallback:
            print(f"  {m}: no point passes; chosen {fallback[m]} (walks, smallest landing error)")
        else:
            print(f"  {m}: no point passes or walks")
    for r in rows:
        print(f"  [{r['stage']}] {r['label']}: {r['check']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
