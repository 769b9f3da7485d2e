"""Running trial specs: inline or on a process pool, with a progress bar on stderr.

What this local pool and the Dask runner share (a chunk of trials, chunking, the progress bar, the
lost-workers error) is in sim_harness.studies.execution, so neither runner imports the other's module
but this one opens the Dask runner when asked."""

from __future__ import annotations

import concurrent.futures as cf
import itertools
import signal
import sys
from pathlib import Path
from typing import Iterable, Protocol

from host_tools.errors import UsageError
from sim_harness.studies.execution import (  # noqa: F401  (Progress, WorkersLost: the studies import them here)
    OnDone, Progress, WorkersLost, _run_chunk, chunk_size, chunked)
from sim_harness.studies.specs import TrialFn, TrialSpec


def _worker_init() -> None:
    # Ctrl-C is the parent's to handle: it keeps the table and stops the pool.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def say_interrupted(command: str, new_trials: int, table: Path) -> None:
    """After Ctrl-C: what was kept and how to resume (sweep and tune resume the same way)."""
    print(f"{command}: interrupted; {new_trials} new trials kept in {table}, rerun the same command to resume",
          file=sys.stderr)


class Runner(Protocol):
    """Where trials run: LocalPool (processes on this machine) or a Dask cluster (dask_runner)."""

    workers: int
    where: str  # for the progress line: "2 jobs", "2 workers at tcp://..."

    def execute(self, specs: Iterable[TrialSpec], total: int, trial_fn: TrialFn, on_done: OnDone,
                progress: Progress) -> None:
        """Run `total` specs, calling on_done here for each finished trial, as it finishes.

        KeyboardInterrupt and a lost worker pool propagate after the work in flight is
        stopped; everything reported through on_done stays."""

    def close(self) -> None: ...


class LocalPool:
    """A process pool on this machine, kept across execute calls (tune runs several stages)."""

    def __init__(self, jobs: int) -> None:
        self.workers = jobs
        self.where = f"{jobs} job{'s' if jobs != 1 else ''}"
        self._pool: cf.ProcessPoolExecutor | None = None

    def execute(self, specs: Iterable[TrialSpec], total: int, trial_fn: TrialFn, on_done: OnDone,
                progress: Progress) -> None:
        if self.workers <= 1 or total <= 1:
            for spec in specs:
                for s, out in _run_chunk(trial_fn, [spec]):
                    on_done(s, out)
                progress.update(1)
            return
        if self._pool is None:
            self._pool = cf.ProcessPoolExecutor(max_workers=self.workers, initializer=_worker_init)
        pool = self._pool
        chunks = chunked(specs, chunk_size(total, self.workers))
        in_flight: set[cf.Future] = set()
        try:
            while True:
                # A bounded window of tasks: memory stays flat however many trials are planned.
                for chunk in itertools.islice(chunks, max(0, 4 * self.workers - len(in_flight))):
                    in_flight.add(pool.submit(_run_chunk, trial_fn, chunk))
                if not in_flight:
                    return
                finished, in_flight = cf.wait(in_flight, return_when=cf.FIRST_COMPLETED)
                for fut in finished:
                    try:
                        done = fut.result()
                    except cf.process.BrokenProcessPool as exc:
                        raise WorkersLost(f"a worker process died ({exc})") from exc
                    for s, out in done:
                        on_done(s, out)
                    progress.update(len(done))
        except BaseException:
            # Running chunks are not finished trials: stop them rather than wait.
            procs = list((getattr(pool, "_processes", None) or {}).values())
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in procs:
                if proc.is_alive():
                    proc.terminate()
            self._pool = None
            raise

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None


def open_runner(jobs: int, scheduler: str | None = None, needs_core: bool = True) -> Runner:
    """The local pool, or with `scheduler` a Dask cluster ("tcp://host:8786" or "local:N").

    needs_core: the trials run the compiled core, so each Dask worker builds it once up front.
    """
    if scheduler is None:
        if jobs <= 0:
            raise UsageError(f"jobs: {jobs}, must be >= 1")
        return LocalPool(jobs)
    # Imported here: Dask is the optional extra flipflap[dask]; dask_runner says what to install.
    from sim_harness.studies.dask_runner import DaskRunner

    return DaskRunner(scheduler, needs_core=needs_core)

