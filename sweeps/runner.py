"""Disturbance-polygon sweeps: trials in parallel, results in a CSV, resume after a stop.

A sweep is one :class:`~sweeps.disturbance_polygon.BisectionSearch` per (method, case,
direction). Each search is sequential (the next impulse depends on the last outcome); the
searches run side by side, one trial in flight per search, on

- ``executor="process"`` (default): a ``concurrent.futures.ProcessPoolExecutor`` of
  ``workers`` processes;
- ``executor="dask"``: a ``dask.distributed.Client`` on ``dask_address`` (a running
  scheduler), or on a ``LocalCluster`` of ``workers`` workers when no address is given;
- ``executor="serial"``: in this process (tests, debugging).

Every finished trial is appended to the CSV at once (and flushed). On start the CSV is read
and its rows are replayed into the searches, so an interrupted sweep resumes where it stopped
and runs only the missing trials. Only rows with the fingerprint of the current
configuration and code are replayed (:mod:`sweeps.csv_cache`); the stale rows stay in the
file and are counted in the outcome. A tqdm bar shows trials done, the upper bound on the
total (it shrinks as searches end early) and the ETA.

Trials come from a *simulator backend* (:class:`SimulatorBackend`): ``prepare_case(method,
case) -> snapshot`` simulates the walk up to the push once, ``run_trial_from(snapshot,
direction_deg, impulse) -> TrialResult`` branches one trial from it. Backends are picklable
(they carry a scenario, not Drake objects); each worker process keeps one instance per
``cache_key()`` and so prepares each case once.
"""

from __future__ import annotations

import concurrent.futures
import socket
import sys
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

from sweeps.csv_cache import (
    BASE_FIELDS,
    CsvSink,
    case_columns,
    read_results,
    row_key,
    sweep_fingerprint,
)
from sweeps.disturbance_polygon import (
    BisectionSearch,
    SweepCase,
    SweepOutcome,
    SweepSpec,
    direction_waves,
    neighbour_bracket,
)
from systems.validation import require_choice

EXECUTORS = ("process", "dask", "serial")
DASK_CONNECT_TIMEOUT = 3.0  # [s] a scheduler that does not answer by then is an error


@dataclass
class TrialResult:
    """Outcome of one trial: survived (no fall until the walk ends) and a signal summary."""

    survived: bool
    summary: dict = field(default_factory=dict)


class SimulatorBackend(ABC):
    """Where trials come from. Subclasses must be picklable and deterministic."""

    name: str = "backend"  # written to the CSV's ``backend`` column
    summary_fields: tuple[str, ...] = ()  # summary keys written as CSV columns
    push_duration: float = 0.2  # [s] push length; force = impulse / push_duration
    # the backend's recovered-trial criterion (sweeps.early_stop; None: no early stop) and
    # whether it was validated against full-length trials (then it is on by default)
    early_stop_criterion = None
    early_stop_validated: bool = False

    def __init__(self):
        self._snapshots: dict = {}

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_snapshots"] = {}  # snapshots hold Drake objects: rebuilt in each worker
        return state

    @abstractmethod
    def cache_key(self) -> str:
        """Identifies the configuration (two backends with equal keys give equal results)."""

    def result_fingerprint(self) -> str:
        """What decides the results (default: ``cache_key()``); with :func:`code_version` it
        makes the CSV rows' fingerprint. Override to leave out what does not change outcomes."""
        return self.cache_key()

    @abstractmethod
    def prepare_case(self, method: str, case: SweepCase):
        """Simulate the walk of (method, case) up to the push; return a snapshot."""

    @abstractmethod
    def run_trial_from(
        self, snapshot, direction_deg: float, impulse: float, *, early_stop=None
    ) -> TrialResult:
        """One trial branched from ``snapshot``: push of ``impulse`` [N s] at the direction;
        with ``early_stop`` (an :class:`~sweeps.early_stop.EarlyStopParams`) it may end early,
        survived, once the robot has recovered."""

    def early_stop_params(self, setting: bool | None):
        """The criterion a sweep uses: ``setting`` True (on), False (off) or None (on if
        validated for this backend). ValueError if on is asked of a backend without one."""
        if setting is None:
            return self.early_stop_criterion if self.early_stop_validated else None
        if not setting:
            return None
        if self.early_stop_criterion is None:
            raise ValueError(f"sweep.early_stop = True: the {self.name} backend has no criterion")
        return self.early_stop_criterion

    def run_full_trial(self, method: str, case: SweepCase, direction_deg, impulse) -> TrialResult:
        """The same trial simulated from t = 0 (no branching). Default: branch from a fresh
        snapshot."""
        return self.run_trial_from(self.prepare_case(method, case), direction_deg, impulse)

    def check_method(self, method: str) -> None:
        """Raise (NotImplementedError, ValueError) if this backend cannot run ``method``."""
        return None

    def snapshot(self, method: str, case: SweepCase):
        """``prepare_case`` once per (method, case) in this process."""
        key = (method, case)
        if key not in self._snapshots:
            self._snapshots[key] = self.prepare_case(method, case)
        return self._snapshots[key]

    def run_trial(
        self, method: str, case: SweepCase, direction_deg, impulse, *, early_stop=None
    ) -> TrialResult:
        """One trial, branched from the cached snapshot of (method, case)."""
        snap = self.snapshot(method, case)
        if early_stop is None:
            return self.run_trial_from(snap, direction_deg, impulse)
        return self.run_trial_from(snap, direction_deg, impulse, early_stop=early_stop)


_WORKER_BACKENDS: dict[str, SimulatorBackend] = {}


def _trial_task(backend: SimulatorBackend, method, case, direction_deg, impulse, early_stop):
    """Runs in a worker: the worker's cached backend instance runs the trial."""
    local = _WORKER_BACKENDS.setdefault(backend.cache_key(), backend)
    t0 = time.perf_counter()
    result = local.run_trial(method, case, direction_deg, impulse, early_stop=early_stop)
    return result, time.perf_counter() - t0


def require_positive_count(name: str, value) -> None:
    """Raise ValueError naming ``name`` unless ``value`` is an integer >= 1."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} = {value!r}: must be a positive integer (>= 1)")


def check_scheduler(address: str, timeout: float = DASK_CONNECT_TIMEOUT) -> None:
    """Raise ConnectionError if nothing accepts a TCP connection at a ``tcp://host:port``
    (or ``host:port``) Dask scheduler address within ``timeout`` [s]; other schemes are left
    to the Dask client."""
    scheme, sep, rest = address.rpartition("://")
    if (sep and scheme != "tcp") or ":" not in rest:
        return
    host, _, port = rest.rpartition(":")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            return
    except (OSError, ValueError) as error:
        raise ConnectionError(_unreachable(address, timeout, error)) from None


def _unreachable(address, timeout, error) -> str:
    return (
        f"dask_address = {address!r}: no Dask scheduler answered within {timeout:g} s "
        f"({type(error).__name__}: {error}); start one (`dask scheduler`) or give no "
        "address for a local cluster"
    )


def _make_executor(executor, workers, dask_address, dask_processes):
    """(submit(fn, *args), wait_first(pending) -> done set, close())."""
    if executor == "process":
        pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers)

        def wait_first(pending):
            done, _ = concurrent.futures.wait(
                pending, return_when=concurrent.futures.FIRST_COMPLETED
            )
            return done

        def close(cancel):
            pool.shutdown(wait=True, cancel_futures=cancel)

        return pool.submit, wait_first, close
    from dask.distributed import Client, LocalCluster
    from dask.distributed import wait as dask_wait

    cluster = None
    if dask_address:
        try:
            client = Client(dask_address, timeout=DASK_CONNECT_TIMEOUT)
        except OSError as error:  # dask's connect timeout is an OSError
            raise ConnectionError(_unreachable(dask_address, DASK_CONNECT_TIMEOUT, error)) from None
    else:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=dask_processes,
            dashboard_address=None,
        )
        client = Client(cluster)

    def submit(fn, *args):
        return client.submit(fn, *args, pure=False)

    def wait_first(pending):
        return dask_wait(list(pending), return_when="FIRST_COMPLETED").done

    def close(cancel):  # closing the client cancels what is still pending
        client.close()
        if cluster is not None:
            cluster.close()

    return submit, wait_first, close


class _BracketScheduler:
    """``ready(search key)``: whether a search may run. Without neighbour brackets every
    search is ready. With them, the wave-0 directions of a (method, case) are ready at once;
    a wave-1 search becomes ready when its wave-0 neighbours are done, and is then given its
    start bracket (:func:`~sweeps.disturbance_polygon.neighbour_bracket`). The order depends
    only on the outcomes, so a resumed sweep asks the same questions."""

    def __init__(self, spec: SweepSpec, searches: dict):
        self.spec = spec
        self.searches = searches
        self.waves = (
            direction_waves(spec.directions_deg)
            if spec.neighbour_brackets
            else dict.fromkeys((float(d) for d in spec.directions_deg), 0)
        )
        self._started: set = set()

    def __call__(self, skey) -> bool:
        method, case, d = skey
        wave = self.waves[float(d)]
        if wave == 0 or skey in self._started:
            return True
        earlier = [e for e, w in self.waves.items() if w < wave]
        if not all(self.searches[(method, case, e)].done for e in earlier):
            return False
        found = {e: self.searches[(method, case, e)].result for e in earlier}
        spec = self.spec
        start = neighbour_bracket(
            d,
            found,
            low=spec.impulse_low,
            high=spec.impulse_high,
            tolerance=spec.tolerance,
            margin=spec.bracket_margin,
        )
        if start is not None and start != (spec.impulse_low, spec.impulse_high):
            self.searches[skey].set_start(*start)
        self._started.add(skey)
        return True


def run_sweep(
    backend: SimulatorBackend,
    spec: SweepSpec,
    *,
    csv_path,
    executor: str = "process",
    workers: int = 2,
    dask_address: str | None = None,
    dask_processes: bool = True,
    max_trials: int | None = None,
    progress: bool = True,
) -> SweepOutcome:
    """Run (or resume) a sweep; every trial is appended to ``csv_path`` as it ends.

    ``max_trials`` (None or >= 1) stops submitting after that many new trials (the sweep is
    then incomplete and a later call resumes it). An exception in a trial stops the sweep after
    the rows of the finished trials are written, and is raised. Bad arguments raise ValueError
    and an unreachable ``dask_address`` ConnectionError, before any trial.
    """
    spec.validate()
    require_choice("executor", executor, EXECUTORS)
    require_positive_count("workers", workers)
    if max_trials is not None:
        require_positive_count("max_trials", max_trials)
    if executor == "dask" and dask_address:
        check_scheduler(dask_address)
    for method in spec.methods:  # fail here, not in a worker
        backend.check_method(method)

    early_stop = backend.early_stop_params(spec.early_stop)
    from tqdm import tqdm

    t_start = time.perf_counter()
    searches = {
        key: BisectionSearch(low=spec.impulse_low, high=spec.impulse_high, tolerance=spec.tolerance)
        for key in spec.search_keys()
    }
    ready = _BracketScheduler(spec, searches)
    fingerprint = sweep_fingerprint(backend, early_stop=early_stop)
    stale: list = []
    known = read_results(csv_path, fingerprint, stale)
    if stale:
        print(
            f"{csv_path}: {len(stale)} rows from other code or configuration are not replayed",
            file=sys.stderr,
        )
    outcome = SweepOutcome(spec=spec, searches=searches)
    outcome.rows_stale = len(stale)

    def key_of(search_key, impulse):
        method, case, d = search_key
        return row_key(backend.name, method, case_columns(case), d, impulse)

    replayed = True
    while replayed:  # replay stored outcomes, wave by wave (a wave-1 search starts from its
        replayed = False  # neighbours' vertices, known once their replays are done)
        for skey, s in searches.items():
            while ready(skey) and (q := s.next_query()) is not None and key_of(skey, q) in known:
                s.record(q, known[key_of(skey, q)])
                outcome.trials_replayed += 1
                replayed = True

    def remaining_bound():
        return sum(s.max_trials - len(s.history) for s in searches.values() if not s.done)

    fields = list(BASE_FIELDS) + [f for f in backend.summary_fields if f not in BASE_FIELDS]
    sink = CsvSink(csv_path, fields)
    bar = tqdm(
        total=remaining_bound(),
        desc="DP trials",
        unit="trial",
        disable=not progress,
        mininterval=0.1 if sys.stderr.isatty() else 10.0,  # a log file gets a line per 10 s
    )
    submitted = 0

    def can_submit():
        return max_trials is None or submitted < max_trials

    def record(skey, impulse, result: TrialResult, wall: float):
        method, case, d = skey
        force = impulse / backend.push_duration
        row = {"backend": backend.name, "fingerprint": fingerprint, "method": method}
        row.update(case_columns(case))
        row.update(
            direction_deg=repr(float(d)),
            impulse_Ns=repr(float(impulse)),
            force_N=f"{force:.6g}",
            survived=int(bool(result.survived)),
            wall_s=f"{wall:.4g}",
        )
        row.update({k: result.summary.get(k, "") for k in backend.summary_fields})
        sink.write(row)
        searches[skey].record(impulse, bool(result.survived))
        outcome.trials_run += 1
        bar.update(1)
        bar.total = bar.n + remaining_bound()
        bar.refresh()

    failed = True
    try:
        if executor == "serial":
            active = [k for k, s in searches.items() if not s.done]
            while active and can_submit():
                for skey in active:
                    if not ready(skey):
                        continue
                    q = searches[skey].next_query()
                    if q is None or not can_submit():
                        continue
                    submitted += 1
                    method, case, d = skey
                    t0 = time.perf_counter()
                    result = backend.run_trial(method, case, d, q, early_stop=early_stop)
                    record(skey, q, result, time.perf_counter() - t0)
                active = [k for k in active if not searches[k].done]
            failed = False
            return outcome
        submit, wait_first, close = _make_executor(
            executor, int(workers), dask_address, dask_processes
        )
        try:
            pending = {}
            in_flight = set()

            def submit_ready():
                """One trial in flight for every search that is ready and not done."""
                nonlocal submitted
                for skey, s in searches.items():
                    if skey in in_flight or s.done or not ready(skey) or not can_submit():
                        continue
                    q = s.next_query()
                    method, case, d = skey
                    fut = submit(_trial_task, backend, method, case, d, q, early_stop)
                    pending[fut] = (skey, q)
                    in_flight.add(skey)
                    submitted += 1

            submit_ready()
            while pending:
                for fut in wait_first(set(pending)):
                    skey, q = pending.pop(fut)
                    in_flight.discard(skey)
                    result, wall = fut.result()
                    record(skey, q, result, wall)
                submit_ready()
            failed = False
        finally:
            close(cancel=failed)
        return outcome
    finally:
        bar.close()
        sink.close()
        outcome.wall_time = time.perf_counter() - t_start
