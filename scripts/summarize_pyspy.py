"""Where the closed loop's time goes, from a py-spy raw (collapsed-stack) profile.

    pip install py-spy   # a profiling tool, not a project dependency
    py-spy record --native -r 100 --format raw -o prof.txt -- \
        .venv/bin/python benchmarks/bench_walking.py --steps 1 --plant-seconds 0.5
    python scripts/summarize_pyspy.py prof.txt

Only the samples of the benchmark's walk count (inside its ``simulate_until_fall``, alternated
or alone). Each sample is put in
one class: inside a Python callback of a block (its pydrake calls included), in the plant's
SAP contact solve, in the rest of the MultibodyPlant, or in the rest of the C++ framework
(the Simulator's event dispatch, cache and port evaluation). Then the Python callbacks by
block entry point (inclusive; entry points nest, e.g. the velocity feed-forward's includes the
IK's). Then each sample by what its deepest frame is (below the deepest line of systems/ or
diagrams/: numpy, a pybind accessor of the framework, a plant query, that line itself; or no
such line: the Simulator's and the plant's C++), and by the phase of the tick it falls in
(the plant's step, the discrete updates after it, the log's and monitors' evaluations).
"""

import argparse
import collections
import re


def _short(frame: str) -> str:
    frame = re.sub(r" \((/\S*/(site-packages|main|wt-[^/]+)/)?", " (", frame)
    return re.sub(r":\d+\)$", ")", frame)


_PROJECT_LINE = re.compile(r"\((\S*/)?(systems|diagrams)/\S+\.py:")
_PHASES = (
    (
        "HandleUnrestrictedUpdate",
        "the plant's step (unrestricted updates), with the chain it pulls",
    ),
    ("HandleDiscreteUpdate", "the discrete updates after the plant's step"),
    ("HandlePublish", "publish events: the log's evaluations"),
)


def _deepest_kind(below: list[str]) -> str:
    """What the deepest frame below the deepest project line of ``below`` (the frames under
    the walk's simulate_until_fall) is."""
    lines = [i for i, f in enumerate(below) if _PROJECT_LINE.search(f)]
    if not lines:
        return "C++ below no block's line (SAP, the rest of the plant, the Simulator)"
    deeper = below[lines[-1] + 1 :]
    if not deeper:
        return "the blocks' own Python lines"
    first = deeper[0]
    if "_multiarray_umath" in first or "numpy" in first:
        return "numpy called from the blocks"
    if "framework.so" in first or "common/value" in first:
        return "pybind accessors of the framework (Eval, SetFromVector, state, HasValue)"
    if "plant.so" in first or "tree.so" in first:
        return "plant queries (kinematics, Jacobians, mass matrix, inverse dynamics)"
    return "other calls from the blocks (math, the solvers, pydrake.math, ...)"


def _print_shares(title: str | None, counts: collections.Counter, total: int, top=None) -> None:
    if title:
        print(title)
    for key, n in counts.most_common(top):
        print(f"  {100 * n / total:5.1f} %  {key}")


def summarize(path: str, top: int = 15) -> None:
    total = 0
    classes = collections.Counter()
    blocks = collections.Counter()
    kinds = collections.Counter()
    phases = collections.Counter()
    with open(path) as lines:
        for line in lines:
            stack, count = line.rstrip().rsplit(" ", 1)
            frames = stack.split(";")
            inside = [i for i, f in enumerate(frames) if "simulate_until_fall" in f]
            if not inside or not ("closed_loop" in stack or "interleaved" in stack):
                continue  # not the walk (the reference plant, set-up, the plant alone)
            n = int(count)
            total += n
            below = frames[inside[0] + 1 :]
            kinds[_deepest_kind(below)] += n
            phase = next((name for key, name in _PHASES if key in stack), "the rest")
            phases[phase] += n
            python = [f for f in below if ".py:" in f]
            if python:
                classes["Python callbacks of the blocks (their pydrake calls included)"] += n
                seen = set()
                for f in python:
                    key = _short(f)
                    if re.search(r"\((\S*/)?systems/", f) and key not in seen:
                        seen.add(key)
                        blocks[key] += n
                continue
            text = ";".join(below)
            if "SapSolver" in text or "SapDriver" in text:
                classes["plant: SAP contact solve"] += n
            elif "multibody::" in text:
                classes["plant: other MultibodyPlant"] += n
            else:
                classes["framework: Simulator, events, caches, ports"] += n
    if total == 0:
        raise SystemExit(f"{path}: no sample inside closed_loop (a bench_walking.py profile?)")
    print(f"{total} samples in the closed loop")
    _print_shares(None, classes, total)
    _print_shares("Python callbacks by function in systems/ (inclusive):", blocks, total, top)
    _print_shares("by the deepest frame:", kinds, total)
    _print_shares("by phase of the tick:", phases, total)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("profile", help="py-spy --format raw output")
    parser.add_argument("--top", type=int, default=15, help="functions listed")
    args = parser.parse_args()
    summarize(args.profile, args.top)


if __name__ == "__main__":
    main()
