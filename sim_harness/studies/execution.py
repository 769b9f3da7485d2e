"""What both trial runners share (runner.LocalPool and dask_runner.DaskRunner): one chunk of trial
specs run in a worker, the chunking, the progress bar on stderr and the lost-workers error."""

from __future__ import annotations

import itertools
import math
import sys
import time
from typing import Any, Callable, Iterable, Iterator, Sequence

from sim_harness.studies.specs import ERROR_OUTCOME, TrialFn, TrialOutcome, TrialSpec


def _run_chunk(trial_fn: TrialFn, specs: Sequence[TrialSpec]) -> list[tuple[TrialSpec, TrialOutcome]]:
    done = []
    for spec in specs:
        try:
            out = trial_fn(spec)
        except Exception as exc:  # noqa: BLE001 - recorded, counted and reported, never hidden
            out = TrialOutcome(ERROR_OUTCOME, f"{type(exc).__name__}: {exc}"[:300], {})
        done.append((spec, out))
    return done


class Progress:
    """A small stderr bar: redrawn in place on a terminal, a line per 10 % otherwise."""

    def __init__(self, total: int, enabled: bool = True, stream: Any = None, label: str = "sweep",
                 where: str = "") -> None:
        self.total, self.done, self.label, self.where = total, 0, label, where
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled and total > 0
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.monotonic()
        self._last_draw = 0.0
        self._last_decile = -1

    def update(self, n: int) -> None:
        self.done += n
        if not self.enabled:
            return
        now = time.monotonic()
        frac = self.done / self.total
        rate = self.done / max(now - self.t0, 1e-9)
        # Nothing done yet (a stage of reused trials, or none): no rate, so no ETA to show.
        eta = f"{(self.total - self.done) / rate:4.0f} s" if rate > 0 else "   ? s"
        text = (f"{self.label} [{'#' * int(30 * frac):<30}] {self.done}/{self.total} "
                f"{rate:5.1f} trials/s eta {eta}" + (f" on {self.where}" if self.where else ""))
        if self.tty:
            if now - self._last_draw > 0.1 or self.done == self.total:
                self.stream.write("\r" + text)
                self.stream.flush()
                self._last_draw = now
        elif int(10 * frac) > self._last_decile:
            self._last_decile = int(10 * frac)
            self.stream.write(text + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def chunk_size(total: int, workers: int, smallest: int = 1) -> int:
    """Trials per task: several tasks per worker for balance, at most 25 so that results stream
    back often, at least `smallest` so that the per-task cost stays a small part of a task."""
    return max(1, smallest, min(25, math.ceil(total / max(1, workers * 8))))


def chunked(specs: Iterable[TrialSpec], size: int) -> Iterator[list[TrialSpec]]:
    """specs in lists of `size`, drawn lazily (a huge plan is never held in memory at once)."""
    it = iter(specs)
    while True:
        chunk = list(itertools.islice(it, size))
        if not chunk:
            return
        yield chunk


class WorkersLost(RuntimeError):
    """The workers went away mid-run (a killed local process, a cluster that lost them all)."""


OnDone = Callable[[TrialSpec, TrialOutcome], None]
