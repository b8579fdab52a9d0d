"""The CSV cache of a sweep: one row per trial, replayed on a restart.

Each row carries a ``fingerprint``: a hash of the backend's configuration
(``result_fingerprint()``: its scenario), of the early-stop criterion when trials may end
early, and of the project's code (every ``.py`` of systems/,
diagrams/, sweeps/, models/ and the robot model files, :func:`code_version`). Only rows with
the current fingerprint are replayed (:func:`read_results`), so after a change of code or
scenario the trials are run again; the stale rows stay in the file. :class:`CsvSink` appends
and flushes one row per finished trial, so a killed sweep loses nothing but its trials in
flight.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import sys
import time
from pathlib import Path

from sweeps.disturbance_polygon import SweepCase, impulse_key

BASE_FIELDS = (
    "backend",
    "fingerprint",
    "method",
    "case",
    "ssp_index",
    "fraction_left",
    "t_dsp",
    "direction_deg",
    "impulse_Ns",
    "force_N",
    "survived",
    "wall_s",
)

# what code_version hashes: the code that decides a trial's outcome
_PROJECT_ROOT = Path(__file__).resolve().parents[1]
_CODE_DIRS = ("systems", "diagrams", "sweeps", "models")
_CODE_SUFFIXES = (".py", ".urdf", ".sdf", ".yaml")


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """sha1 of every code and model file under ``_CODE_DIRS`` (sorted by path)."""
    h = hashlib.sha1()
    for d in _CODE_DIRS:
        for path in sorted((_PROJECT_ROOT / d).rglob("*")):
            if path.suffix in _CODE_SUFFIXES and path.is_file():
                h.update(str(path.relative_to(_PROJECT_ROOT)).encode())
                h.update(path.read_bytes())
    return h.hexdigest()


def sweep_fingerprint(backend, *, early_stop=None) -> str:
    """The CSV rows' fingerprint of a ``SimulatorBackend``: configuration and code (16 hex
    digits); with ``early_stop`` (EarlyStopParams, trials that may end early) its criterion
    too, so rows with and without early stop are never mixed."""
    text = backend.result_fingerprint() + "|" + code_version()
    if early_stop is not None:
        text += "|" + early_stop.fingerprint()
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def case_columns(case: SweepCase) -> dict:
    t_dsp = "" if case.t_dsp is None else repr(float(case.t_dsp))
    return {
        "case": case.name,
        "ssp_index": str(int(case.ssp_index)),
        "fraction_left": repr(float(case.fraction_left)),
        "t_dsp": t_dsp,
    }


def row_key(backend_name, method, case_cols: dict, direction, impulse) -> tuple:
    t_dsp = case_cols["t_dsp"]
    return (
        backend_name,
        method,
        case_cols["case"],
        int(case_cols["ssp_index"]),
        round(float(case_cols["fraction_left"]), 9),
        None if t_dsp in ("", None) else round(float(t_dsp), 9),
        impulse_key(direction),
        impulse_key(impulse),
    )


def read_results(csv_path, fingerprint: str | None = None, stale: list | None = None):
    """Stored outcomes of a CSV: key (backend, method, case..., direction, impulse) -> survived.
    With ``fingerprint``, rows of another fingerprint are skipped (appended to ``stale``)."""
    path = Path(csv_path)
    known: dict[tuple, bool] = {}
    if not path.is_file() or path.stat().st_size == 0:
        return known
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            if None in row.values() or row["survived"] not in ("0", "1"):
                continue  # a row cut short by a kill: the trial is run again
            if fingerprint is not None and row.get("fingerprint") != fingerprint:
                if stale is not None:
                    stale.append(row)
                continue  # other code or configuration: run again
            try:
                key = row_key(
                    row["backend"],
                    row["method"],
                    row,
                    float(row["direction_deg"]),
                    float(row["impulse_Ns"]),
                )
                known[key] = row["survived"] == "1"
            except (KeyError, TypeError, ValueError):
                continue  # a row cut short by a kill: the trial is run again
    return known


class CsvSink:
    """Appends one row per trial and flushes; keeps an existing file's header."""

    def __init__(self, path, fields):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        exists = self.path.is_file() and self.path.stat().st_size > 0
        if exists:
            with self.path.open(newline="") as f:
                header = next(csv.reader(f), None)
            if header is None or not set(fields) <= set(header):  # an older layout
                old = self.path.with_suffix(f".old-{int(time.time())}.csv")
                self.path.rename(old)
                print(f"{self.path}: other columns, moved to {old}", file=sys.stderr)
                exists = False
            else:
                fields = header
        if exists:
            with self.path.open("rb") as f:  # a row cut short by a kill: end it
                f.seek(-1, 2)
                needs_newline = f.read(1) not in (b"\n", b"\r")
        self._file = self.path.open("a", newline="")
        if exists and needs_newline:
            self._file.write("\n")
        self._writer = csv.DictWriter(self._file, fieldnames=list(fields), extrasaction="ignore")
        if not exists:
            self._writer.writeheader()
            self._file.flush()

    def write(self, row: dict) -> None:
        self._writer.writerow(row)
        self._file.flush()

    def close(self) -> None:
        self._file.close()
