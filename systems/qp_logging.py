"""OSQP solves whose own messages go to the Python log, not to the terminal.

OSQP checks its data before it solves; a constraint row with a lower bound above its upper
bound fails that check, and OSQP (C code inside Drake) prints "ERROR in validate_data: ..."
straight to the process's stdout, past Python's logging. :func:`solve_logged` looks for such
rows first in the bounds the caller names (a vector comparison); only when it finds one does
it run the solve with the C-level stdout and stderr sent to a temporary file, and logs what OSQP
printed as a warning of the caller's logger. The result is the solver's own either way (for
crossed bounds ``kInvalidInput``), so the callers' fallbacks behave as before.
"""

import contextlib
import ctypes
import os
import sys
import tempfile

import numpy as np

_LIBC = ctypes.CDLL(None)


def crossed_bounds(bounds: dict) -> list[str]:
    """Rows with lower bound > upper bound in ``bounds`` = {name: (lower, upper)}, as
    "name[i]: lower > upper"."""
    out = []
    for name, (lower, upper) in bounds.items():
        lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        for i in np.flatnonzero(lower > upper):
            out.append(f"{name}[{i}]: {lower.flat[i]:.6g} > {upper.flat[i]:.6g}")
    return out


@contextlib.contextmanager
def c_output_to_file():
    """Within the block, file descriptors 1 and 2 (C printf, OSQP) write to a temporary file;
    yields a list that holds the captured text after the block."""
    captured: list[str] = []
    sys.stdout.flush()
    sys.stderr.flush()
    with tempfile.TemporaryFile(mode="w+b") as sink:
        saved = [os.dup(1), os.dup(2)]
        try:
            os.dup2(sink.fileno(), 1)
            os.dup2(sink.fileno(), 2)
            yield captured
        finally:
            _LIBC.fflush(None)  # C stdio buffers go to the file, not to the restored terminal
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            sink.seek(0)
            captured.append(sink.read().decode(errors="replace"))


def solve_logged(solver, prog, initial_guess, options, *, bounds: dict, log, label: str):
    """``solver.Solve(prog, initial_guess, options)``. ``bounds`` = {name: (lower, upper)}
    holds every two-sided constraint of ``prog`` that can cross (the caller knows them: a
    scan of the program costs more than the check); if a row crosses, OSQP's own messages
    are captured and logged as one warning of ``log`` (``label`` names the QP)."""
    if not any(np.any(np.asarray(lo) > np.asarray(hi)) for lo, hi in bounds.values()):
        return solver.Solve(prog, initial_guess, options)
    with c_output_to_file() as captured:
        result = solver.Solve(prog, initial_guess, options)
    said = " | ".join(line.strip() for line in captured[0].splitlines() if line.strip())
    log.warning(
        "%s: lower bound above upper bound (%s); OSQP: %s",
        label,
        "; ".join(crossed_bounds(bounds)),
        said or "(no message)",
    )
    return result
