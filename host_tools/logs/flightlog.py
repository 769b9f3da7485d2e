"""One in-memory flight log, whatever file it came from.

Every reader (uSD binary, cfclient CSV, recording folder, npz) and the
simulation return a `FlightLog`, so segmentation, metrics and plots take one
path for a real flight and a simulated one.

Signals are grouped in blocks: one block per cfclient log block or per uSD
event type, each with its own time base (seconds since the vehicle powered on,
or since the start of a simulation). Values are float64 whatever the firmware
type was.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

from host_tools.errors import UsageError
from host_tools.names import USD_PHASE_EVENT  # noqa: F401  (re-exported for the readers and the sim)


#: Key of the time base inside a block mapping (see `FlightLog.from_blocks`).
TIME_KEY = "t_s"


@dataclass(frozen=True)
class Event:
    """A timestamped marker: a phase change, a command sent, a note."""

    t_s: float
    name: str
    fields: dict = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"t_s": float(self.t_s), "name": self.name, "fields": _jsonable(self.fields)}

    @staticmethod
    def from_json(obj: Mapping[str, Any]) -> "Event":
        return Event(float(obj["t_s"]), str(obj["name"]), dict(obj.get("fields", {})))


class LazyColumns(Mapping[str, np.ndarray]):
    """Signals of one block, each decoded (float64, n samples) the first time it is read.

    A reader hands this to Block instead of a dict when decoding every variable up front
    would cost more than the callers need (`log info` reads none of them).
    """

    def __init__(self, loaders: Mapping[str, Callable[[], np.ndarray]], n: int) -> None:
        self._loaders = dict(loaders)
        self._done: dict[str, np.ndarray] = {}
        self.n = n

    def __getitem__(self, name: str) -> np.ndarray:
        got = self._done.get(name)
        if got is None:
            got = np.ascontiguousarray(self._loaders[name](), dtype=np.float64)
            if got.shape != (self.n,):
                raise ValueError(f"signal {name!r} decoded to shape {got.shape}, expected ({self.n},)")
            self._done[name] = got
        return got

    def __iter__(self) -> Iterator[str]:
        return iter(self._loaders)

    def __len__(self) -> int:
        return len(self._loaders)


@dataclass(frozen=True, eq=False)  # arrays inside: equality by identity, never an ambiguous-truth error
class Block:
    """Signals sampled together: one time base, several values of equal length."""

    name: str
    t_s: np.ndarray
    values: Mapping[str, np.ndarray]

    def __post_init__(self) -> None:
        t = np.ascontiguousarray(self.t_s, dtype=np.float64)
        if t.ndim != 1:
            raise UsageError(f"block {self.name!r}: time base must be one-dimensional, got shape {t.shape}")
        if isinstance(self.values, LazyColumns):
            if self.values.n != t.shape[0]:
                raise UsageError(f"block {self.name!r}: {self.values.n} samples per signal, time base has {t.shape[0]}")
            object.__setattr__(self, "t_s", t)
            return
        vals: dict[str, np.ndarray] = {}
        for name, v in self.values.items():
            a = np.ascontiguousarray(v, dtype=np.float64)
            if a.shape != t.shape:
                raise UsageError(
                    f"block {self.name!r}: signal {name!r} has {a.shape[0] if a.ndim else 0} samples,"
                    f" time base has {t.shape[0]}"
                )
            vals[name] = a
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "values", vals)

    @property
    def n(self) -> int:
        return int(self.t_s.shape[0])

    def rate_hz(self) -> float:
        """Mean sample rate over the block's span (bursty event types average out); 0 if undefined."""
        if self.n < 2:
            return 0.0
        span = float(self.t_s[-1] - self.t_s[0])
        return (self.n - 1) / span if span > 0 else 0.0


@dataclass(frozen=True, eq=False)
class FlightLog:
    """Signals by firmware variable name, their time bases in seconds, events and metadata."""

    blocks: tuple[Block, ...]
    meta: dict = field(default_factory=dict)
    events: tuple[Event, ...] = ()
    source: str = "unknown"

    def __post_init__(self) -> None:
        index: dict[str, Block] = {}
        for b in self.blocks:
            for name in b.values:
                if name in index:
                    raise UsageError(
                        f"signal {name!r} appears in blocks {index[name].name!r} and {b.name!r}"
                    )
                index[name] = b
        object.__setattr__(self, "blocks", tuple(self.blocks))
        object.__setattr__(self, "events", tuple(sorted(self.events, key=lambda e: e.t_s)))
        object.__setattr__(self, "_index", index)

    # -- construction -------------------------------------------------------
    @staticmethod
    def from_blocks(
        blocks: Mapping[str, Mapping[str, Any]],
        meta: Mapping[str, Any] | None = None,
        events: Iterable[Event] = (),
        source: str = "sim",
    ) -> "FlightLog":
        """Build from {block: {"t_s": times, signal: values, ...}} (write_recording's shape)."""
        out = []
        for bname, cols in blocks.items():
            if TIME_KEY not in cols:
                raise UsageError(f"block {bname!r} has no {TIME_KEY!r} time base")
            out.append(Block(bname, cols[TIME_KEY], {k: v for k, v in cols.items() if k != TIME_KEY}))
        return FlightLog(tuple(out), dict(meta or {}), tuple(events), source)

    # -- the contract -------------------------------------------------------
    @property
    def names(self) -> list[str]:
        return sorted(self._index)  # type: ignore[attr-defined]

    def has(self, name: str) -> bool:
        return name in self._index  # type: ignore[attr-defined]

    def signal(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(t_s, values) of one signal, both float64."""
        block = self._index.get(name)  # type: ignore[attr-defined]
        if block is None:
            have = ", ".join(self.names[:12]) + (" ..." if len(self.names) > 12 else "")
            raise UsageError(f"log ({self.source}) has no signal {name!r}; it has: {have or 'none'}")
        return block.t_s, block.values[name]

    # -- conveniences -------------------------------------------------------
    def block_of(self, name: str) -> Block:
        self.signal(name)
        return self._index[name]  # type: ignore[attr-defined]

    def time_span_s(self) -> tuple[float, float]:
        """(first, last) sample time over every block; (0, 0) for an empty log."""
        starts = [b.t_s[0] for b in self.blocks if b.n]
        ends = [b.t_s[-1] for b in self.blocks if b.n]
        if not starts:
            return 0.0, 0.0
        return float(min(starts)), float(max(ends))

    def duration_s(self) -> float:
        a, b = self.time_span_s()
        return b - a

    def with_finite(self, names: Sequence[str]) -> tuple["FlightLog", tuple[str, ...]]:
        """This log with each NaN or inf sample of `names` replaced by the straight line between its
        finite neighbours (the nearest one at an end), and the names so mended. Integrating a rate
        or taking a maximum over one NaN gives NaN for the whole trial; a sample's neighbours are 10 ms
        apart at the slowest rate logged. A signal with no finite sample is left as it is."""
        mended: list[str] = []
        blocks = []
        for b in self.blocks:
            fixed: dict[str, np.ndarray] = {}
            for n in names:
                if n not in b.values:
                    continue
                x = b.values[n]
                bad = ~np.isfinite(x)
                if bad.any() and not bad.all():
                    x = x.copy()
                    x[bad] = np.interp(b.t_s[bad], b.t_s[~bad], x[~bad])
                    fixed[n] = x
            if not fixed:
                blocks.append(b)
                continue
            mended.extend(fixed)
            if isinstance(b.values, LazyColumns):
                old = b.values
                loaders = {n: (lambda a=fixed[n]: a) if n in fixed else (lambda n=n: old[n]) for n in old}
                values: Mapping[str, np.ndarray] = LazyColumns(loaders, old.n)
            else:
                values = {**b.values, **fixed}
            blocks.append(Block(b.name, b.t_s, values))
        if not mended:
            return self, ()
        return FlightLog(tuple(blocks), self.meta, self.events, self.source), tuple(mended)

    def events_named(self, name: str) -> tuple[Event, ...]:
        return tuple(e for e in self.events if e.name == name)

    @property
    def warnings(self) -> list[str]:
        """Problems the reader recovered from (a file cut mid-record, a bad CRC ignored)."""
        return list(self.meta.get("warnings", []))


def _jsonable(obj: Any) -> Any:
    """Plain JSON types: numpy scalars and arrays, tuples, dataclasses, paths; NaN/inf become None
    (strict JSON has no such numbers)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return _jsonable(dataclasses.asdict(obj))
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return obj


jsonable = _jsonable
