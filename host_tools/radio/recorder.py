"""A recording written from its own thread, so that cflib's receive thread never waits on the disk.

RecordingWriter flushes every row and fsyncs flipflap.json at every event; a
slow disk must not delay the log callbacks (that would look like a silent
link). Calls are queued in order and a writer thread replays them; `close`
drains the queue. The first disk error is kept and raised by `check`.
"""

from __future__ import annotations

import queue
import threading
from pathlib import Path
from typing import Any, Mapping, Sequence

from host_tools.logs.logio import RecordingWriter

# Beside the block files, never read as a block: each row's host receive time (host monotonic
# clock, seconds since the stream opened) against its vehicle time, per block.
HOST_RX_FILE = "host_rx.tsv"


class QueuedRecording:
    """RecordingWriter's append/add_event/update_meta, queued; add_block and close wait."""

    def __init__(self, folder: Path, meta: Mapping[str, Any], source: str = "fly") -> None:
        self.folder = folder
        self._writer = RecordingWriter(folder, meta=meta, source=source)
        self._queue: queue.SimpleQueue[tuple[str, tuple, dict] | None] = queue.SimpleQueue()
        self.error: BaseException | None = None
        self._blocks: dict[str, list[str]] = {}
        self._rx_file: Any = None  # opened by the writer thread at the first row
        self._thread = threading.Thread(target=self._run, name="flipflap-recording", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            name, args, kw = item
            if self.error is not None:
                continue  # keep draining; the trial loop raises the first error
            try:
                if name == "_rx":
                    self._rx(*args)
                    continue
                if name == "close" and self._rx_file is not None:
                    self._rx_file.close()
                getattr(self._writer, name)(*args, **kw)
            except BaseException as exc:
                self.error = exc

    def add_block(self, name: str, variables: Sequence[str]) -> None:
        self._writer.add_block(name, variables)  # before logging starts: no callback is waiting
        self._blocks[name] = list(variables)

    def blocks(self) -> dict[str, list[str]]:
        """Every block added so far: name -> variables."""
        return dict(self._blocks)

    def append(self, block: str, timestamp_ms: float, values: Sequence[float]) -> None:
        self._queue.put(("append", (block, timestamp_ms, values), {}))

    def append_rx(self, block: str, timestamp_ms: float, host_s: float) -> None:
        """When a row arrived on the host, beside its vehicle time (HOST_RX_FILE, tab-separated)."""
        self._queue.put(("_rx", (block, timestamp_ms, host_s), {}))

    def _rx(self, block: str, timestamp_ms: float, host_s: float) -> None:
        if self._rx_file is None:
            self._rx_file = open(self.folder / HOST_RX_FILE, "w", encoding="utf-8", newline="\n")
            self._rx_file.write("block\tvehicle_ms\thost_s\n")
        self._rx_file.write(f"{block}\t{timestamp_ms:.0f}\t{host_s:.6f}\n")

    def add_event(self, t_s: float, name: str, fields: Mapping[str, Any] | None = None) -> None:
        self._queue.put(("add_event", (t_s, name, fields), {}))

    def update_meta(self, **kv: Any) -> None:
        self._queue.put(("update_meta", (), kv))

    def pending(self) -> int:
        return self._queue.qsize()

    def close(self) -> None:
        """Write everything queued, then close the files."""
        if self._thread.is_alive():
            self._queue.put(("close", (), {}))
            self._queue.put(None)
            self._thread.join()
