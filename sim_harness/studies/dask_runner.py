"""Running trial specs on a Dask cluster (`--scheduler`): the optional extra flipflap[dask].

The trials are the local pool's: the same chunks of specs through the same
`_run_chunk`, so a trial's result depends only on its spec (seeds come from
SeedSequence(seed, spawn_key=(point, trial))), never on where it ran. Work goes
out in a bounded window of chunks and comes back as each chunk finishes, so the
caller appends and flushes rows as today. A worker that dies has its chunk
rerun elsewhere by the scheduler (Dask's `allowed-failures`); a chunk's trials
are reported only when the whole chunk returns, so each trial is reported once.
"""

from __future__ import annotations

import importlib.metadata
import itertools
import logging
import signal
import socket
from typing import Any, Iterable, Mapping

from host_tools.errors import UsageError
from sim_harness.studies.execution import OnDone, Progress, WorkersLost, _run_chunk, chunk_size, chunked
from sim_harness.studies.specs import TrialFn, TrialSpec

try:
    import distributed
    from distributed import Client, LocalCluster, WorkerPlugin, as_completed
except ImportError as exc:
    raise UsageError("--scheduler needs Dask: pip install 'flipflap[dask]' (in a checkout: "
                     "pip install -e '.[dask]' or make setup) on this machine and on every worker "
                     f"({exc})") from None

# A scheduler that does not answer within this is reported unreachable (issue: fail within 10 s).
CONNECT_TIMEOUT_S = 5.0
# Trials per task at least: a task's round trip through the scheduler measured 7-14 ms on the
# loaded 2-core machine (400 no-op tasks, 2 workers), and a multilink trial takes 20-30 ms on a
# quiet core, so 10 trials keep the overhead under 10 % of trial time.
SMALLEST_CHUNK = 10
# Tasks in flight per worker: enough that a worker never waits for the scheduler's next task,
# few enough that the client holds only a window of a huge plan.
WINDOW_PER_WORKER = 4


def flipflap_version() -> str:
    try:
        return importlib.metadata.version("flipflap")
    except importlib.metadata.PackageNotFoundError:
        return "unknown (flipflap is not installed)"


def worker_report(needs_core: bool) -> dict[str, str]:
    """Run on each worker: its flipflap version, and whether the compiled core loads there.

    Importing the core builds it once per worker process (cached on disk after that), so the
    build is paid up front, not inside the first trials.
    """
    report = {"version": flipflap_version(), "error": ""}
    if needs_core:
        try:
            import sim_harness.core._ffcore  # noqa: F401  (the import is the build)
        except Exception as exc:  # noqa: BLE001 - reported to the client, naming the worker
            first = (str(exc).strip().splitlines() or [""])[0]
            report["error"] = f"{type(exc).__name__}: {first}"[:300]
    return report


def check_workers(reports: Mapping[str, Any], local_version: str) -> None:
    """UsageError naming the first worker that runs another flipflap version or cannot build the core."""
    for address in sorted(reports):
        rep = reports[address]
        if isinstance(rep, BaseException):
            raise UsageError(f"worker {address}: cannot be prepared ({type(rep).__name__}: {rep})")
        if rep["version"] != local_version:
            raise UsageError(f"worker {address} runs flipflap {rep['version']}, this client {local_version}; "
                             f"install the same version on every worker")
        if rep["error"]:
            raise UsageError(f"worker {address}: cannot build the compiled core ({rep['error']}); "
                             f"it needs a C compiler and the flipflap sources, or a prebuilt wheel")


class IgnoreCtrlC(WorkerPlugin):
    """A LocalCluster's workers share the terminal's process group: Ctrl-C is the client's to handle
    (it keeps the table and stops the work), not a reason for each worker to print a traceback.
    Registered as a plugin so that a worker the nanny restarts ignores it too."""

    def setup(self, worker: Any) -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def parse_local(scheduler: str) -> int | None:
    """N of 'local:N' (a LocalCluster of N worker processes), None for a scheduler address."""
    if not scheduler.startswith("local:"):
        return None
    text = scheduler[len("local:"):]
    try:
        n = int(text)
    except ValueError:
        n = 0
    if not 1 <= n <= 256:
        raise UsageError(f"scheduler: {scheduler!r}, local:N needs N worker processes in 1..256")
    return n


def _host_port(scheduler: str) -> tuple[str, int] | None:
    """(host, port) of a tcp:// (or scheme-less) address, None for what the probe cannot read."""
    rest = scheduler[len("tcp://"):] if scheduler.startswith("tcp://") else scheduler
    if "://" in rest:
        return None  # tls://, inproc://, ...: Dask's own connect decides
    host, sep, port = rest.rpartition(":")
    host = host.strip("[]")
    if not sep or not host or not port.isdigit():
        return None
    return host, int(port)


#: A Dask scheduler greets a new connection first (its handshake, one message of its TCP comm:
#: a uint64 little-endian length, then the frames); a message longer than this is not one.
_GREETING_MAX_BYTES = 1 << 20


def probe(scheduler: str) -> bool:
    """Fail at once on a refused port, an unknown host, or a server that is not Dask; True when a
    Dask-like greeting came back. Dask's own connect waits its whole timeout on the first two (6.5-9.2
    s as a process) and forever on a server that accepts and says nothing (an HTTP server, a silent
    port): its handshake read has no timeout of its own."""
    hp = _host_port(scheduler)
    if hp is None:
        return False
    try:
        with socket.create_connection(hp, timeout=CONNECT_TIMEOUT_S) as sock:
            sock.settimeout(CONNECT_TIMEOUT_S)
            try:
                head = sock.recv(8)
            except socket.timeout:
                raise UsageError(f"scheduler {scheduler}: something accepted the connection but sent nothing "
                                 f"within {CONNECT_TIMEOUT_S:g} s; a Dask scheduler greets at once "
                                 f"(is this the scheduler's port, 8786 by default?)") from None
    except socket.gaierror as exc:
        raise UsageError(f"scheduler {scheduler}: unknown host {hp[0]!r} ({exc.strerror})") from None
    except ConnectionRefusedError:
        raise UsageError(f"scheduler {scheduler}: connection refused, nothing listens on port {hp[1]} "
                         f"(is `dask scheduler` running there?)") from None
    except OSError as exc:
        raise UsageError(f"scheduler {scheduler}: unreachable ({exc.strerror or type(exc).__name__})") from None
    if len(head) < 8 or not 0 < int.from_bytes(head, "little") <= _GREETING_MAX_BYTES:
        raise UsageError(f"scheduler {scheduler}: something at this address answered but is not a Dask "
                         f"scheduler (its first bytes {head[:8]!r}); give the scheduler's tcp://host:8786")
    return True


class DaskRunner:
    """Trials on an existing Dask scheduler ('tcp://host:8786') or on a LocalCluster ('local:N')."""

    def __init__(self, scheduler: str, needs_core: bool = True) -> None:
        self._cluster: Any = None
        n_local = parse_local(scheduler)
        answered = False
        try:
            if n_local is not None:
                # Loopback only (its HTTP server on a free loopback port): a try-out cluster opens no port to the network.
                self._cluster = LocalCluster(n_workers=n_local, threads_per_worker=1, processes=True,
                                             host="127.0.0.1", dashboard_address="127.0.0.1:0",
                                             silence_logs=logging.ERROR)
                self.client = Client(self._cluster, timeout=CONNECT_TIMEOUT_S)
                self.client.register_plugin(IgnoreCtrlC(), name="flipflap-ignore-ctrl-c")
            else:
                answered = probe(scheduler)
                self.client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except UsageError:
            raise
        except (OSError, TimeoutError):
            self.close()
            raise UsageError(f"scheduler {scheduler}: unreachable, no answer within {CONNECT_TIMEOUT_S:g} s "
                             f"(is `dask scheduler` running there?)") from None
        except Exception as exc:  # noqa: BLE001 - a malformed address (ValueError, TypeError, ...)
            self.close()
            if n_local is None and answered:
                # A reply Dask cannot parse (an HTTP server reads as a 3.07 EiB frame).
                raise UsageError(f"scheduler {scheduler}: something at this address answered but is "
                                 f"not a Dask scheduler ({type(exc).__name__}); give the scheduler's "
                                 f"tcp://host:8786") from None
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise UsageError(f"scheduler {scheduler}: not a scheduler address ({first[:200]}); "
                             f"give tcp://host:8786 or local:N") from None
        try:
            self.client.wait_for_workers(1, timeout=CONNECT_TIMEOUT_S)
        except Exception:  # noqa: BLE001 - distributed raises TimeoutError (its own or asyncio's)
            self.close()
            raise UsageError(f"scheduler {scheduler}: no workers joined within {CONNECT_TIMEOUT_S:g} s; "
                             f"start some with `dask worker {scheduler}`") from None
        try:
            check_workers(self.client.run(worker_report, needs_core, on_error="return"), flipflap_version())
        except BaseException:
            self.close()
            raise
        self.workers = len(self.client.scheduler_info()["workers"])
        self.where = f"{self.workers} worker{'s' if self.workers != 1 else ''} at {scheduler}"

    def execute(self, specs: Iterable[TrialSpec], total: int, trial_fn: TrialFn, on_done: OnDone,
                progress: Progress) -> None:
        chunks = chunked(specs, chunk_size(total, self.workers, SMALLEST_CHUNK))
        window = WINDOW_PER_WORKER * max(1, self.workers)
        running = as_completed()

        def submit(n: int) -> None:
            for chunk in itertools.islice(chunks, n):
                running.add(self.client.submit(_run_chunk, trial_fn, chunk, pure=False))

        submit(window)
        try:
            for fut in running:
                try:
                    done = fut.result()
                except distributed.KilledWorker as exc:
                    raise WorkersLost(f"the cluster lost the workers running a chunk of trials ({exc})") from exc
                for s, out in done:
                    on_done(s, out)
                progress.update(len(done))
                fut.release()
                submit(1)
        except BaseException:
            # Whatever is still out there is not a finished trial: take it back.
            self.client.cancel(list(running.futures), force=True)
            raise

    def close(self) -> None:
        client = getattr(self, "client", None)
        if client is not None:
            client.close()
            self.client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None
