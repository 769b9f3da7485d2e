"""cfclient-style log CSV: `Timestamp,group.name,...`, Timestamp in ms since power-on.

One file holds one log block. cfclient writes one file per block per start, so
a flight may come as several files; `read_csv_files` merges them into one
`FlightLog` (files with the same columns are one block, concatenated in time).
"""

from __future__ import annotations

import io
import re
import warnings
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from host_tools.errors import LogFormatError
from host_tools.logs.flightlog import Block, FlightLog

TIMESTAMP_COLUMN = "Timestamp"
#: The same clock under the name Bitcraze's uSD-to-CSV tools give it (tools/param_est's data_*.csv).
TICK_COLUMN = "tick"
#: cfclient's radio log timestamp is a 24-bit millisecond tick.
TICK_WRAP_MS = 1 << 24

# cfclient names files `<block>-<time>.csv`; the block is the part before the time.
_CFCLIENT_TIME = r"\d{8}T\d{2}-\d{2}-\d{2}"
_CFCLIENT_STEM = re.compile(rf"^(?P<block>.+?)-(?P<time>{_CFCLIENT_TIME})$")
# ... in a folder named by the connect time: logdata/<connect time>/<block>-<time>.csv
_CFCLIENT_SESSION_DIR = re.compile(rf"^{_CFCLIENT_TIME}$")


def looks_like_csv(head: bytes) -> bool:
    head = head.lstrip(b"\xef\xbb\xbf")
    return any(head.startswith(c.encode() + b",") for c in (TIMESTAMP_COLUMN, TICK_COLUMN))


def block_name_for(path: Path) -> str:
    m = _CFCLIENT_STEM.match(path.stem)
    return m.group("block") if m else path.stem


def session_of(path: Path) -> str | None:
    """The cfclient logging session a block file belongs to, else None (a file of its own).

    One session is one flight: the files in one session folder (cfclient's connect time), or,
    outside such a folder, the files beside each other with the same start-time suffix."""
    parent = path.resolve().parent
    m = _CFCLIENT_STEM.match(path.stem)
    if m:
        # A session folder may hold several starts (logging stopped and started again): each is a flight.
        return f"{parent}/{m.group('time')}"
    return str(parent) if _CFCLIENT_SESSION_DIR.match(parent.name) else None


def start_of(path: Path) -> str | None:
    """The start-time suffix cfclient gave a block file (`imu-20261224T04-30-05.csv`), else None."""
    m = _CFCLIENT_STEM.match(path.stem)
    return m.group("time") if m else None


def split_starts(paths: Sequence[Path]) -> list[list[Path]]:
    """Block files grouped by their start-time suffix, in time order: one group per flight
    (files without a suffix go with the first group)."""
    groups: dict[str | None, list[Path]] = {}
    for p in sorted(paths):
        groups.setdefault(start_of(p), []).append(p)
    plain = groups.pop(None, [])
    starts = [groups[k] for k in sorted(groups)]
    if not starts:
        return [plain] if plain else []
    starts[0] = sorted(plain + starts[0])
    return starts


def unwrap_ticks_ms(ts_ms: np.ndarray) -> np.ndarray:
    """Undo the 24-bit tick wrap: a backwards jump of more than half the range is a wrap."""
    if ts_ms.size < 2:
        return ts_ms
    jumps = np.diff(ts_ms) < -(TICK_WRAP_MS / 2)
    if not jumps.any():
        return ts_ms
    return ts_ms + np.concatenate(([0], np.cumsum(jumps))) * float(TICK_WRAP_MS)


def parse_csv(path: Path, warn: list[str] | None = None) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(variable names, timestamps in ms, values rows x vars) of one block file.

    A last line without its newline that does not parse (a writer cut off
    mid-line) is dropped with a warning; any other bad line is an error.
    """
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise LogFormatError(str(path), None, f"cannot read: {exc.strerror}") from None
    text = raw.decode("utf-8-sig", errors="replace")
    header, _, body = text.partition("\n")
    cols = [c.strip() for c in header.strip().split(",")]
    if not cols or cols[0] not in (TIMESTAMP_COLUMN, TICK_COLUMN):
        raise LogFormatError(str(path), 0, f"not a cfclient log CSV: header must start with '{TIMESTAMP_COLUMN},'")
    names = cols[1:]
    if any(not n for n in names) or len(set(names)) != len(names):
        raise LogFormatError(str(path), 0, "header has an empty or repeated column name")
    lines = body.splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    if lines and not body.endswith("\n") and len(lines[-1].split(",")) != len(cols):
        msg = f"{path}: line {len(lines) + 1} is cut off (no newline, {len(lines[-1].split(','))} of {len(cols)} fields): dropped"
        _warn(msg, warn)
        lines.pop()
    if not lines:
        return names, np.zeros(0), np.zeros((0, len(names)))
    # Counted here because loadtxt's own message counts from the first data row, not the header.
    commas = len(cols) - 1
    bad = next((i for i, ln in enumerate(lines) if ln.strip() and ln.count(",") != commas), None)
    if bad is not None:
        raise LogFormatError(str(path), None, f"line {bad + 2} has {lines[bad].count(',') + 1} fields, "
                                              f"the header has {len(cols)}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            data = np.loadtxt(io.StringIO("\n".join(lines)), delimiter=",", dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise LogFormatError(str(path), None, f"bad data line: {_line_hint(exc)}") from None
    if data.shape[1] != len(cols):
        raise LogFormatError(str(path), None, f"rows have {data.shape[1]} fields, header has {len(cols)}")
    if not np.isfinite(data[:, 0]).all():
        k = int(np.flatnonzero(~np.isfinite(data[:, 0]))[0])
        raise LogFormatError(str(path), None, f"line {k + 2}: {TIMESTAMP_COLUMN} is {data[k, 0]}, not a time in ms")
    _warn_non_finite(path, names, data[:, 1:], warn)
    return names, unwrap_ticks_ms(data[:, 0]), data[:, 1:]


def _warn_non_finite(path: Path, names: Sequence[str], rows: np.ndarray, warn: list[str] | None) -> None:
    """NaN or inf samples are kept (they are what was logged) but never silently."""
    bad = ~np.isfinite(rows)
    for j in np.flatnonzero(bad.any(axis=0)):
        k = int(np.flatnonzero(bad[:, j])[0])
        _warn(f"{path}: {names[j]} has {int(bad[:, j].sum())} non-finite samples (first {rows[k, j]} at line {k + 2})",
              warn)


def _warn_reordered(path: Path, ts_ms: np.ndarray, warn: list[str] | None) -> None:
    back = np.flatnonzero(np.diff(ts_ms) < 0)
    if back.size:
        k = int(back[0]) + 1
        _warn(f"{path}: {back.size} timestamps go backwards (first at line {k + 2}: {ts_ms[k]:g} ms after "
              f"{ts_ms[k - 1]:g} ms); the samples are read in time order", warn)


#: A step this many times the block's median period is a gap (samples lost or logging paused):
#: cfclient's ticks jitter by a millisecond or two at 10 ms, well under 3 periods.
GAP_PERIODS = 3.0


def _warn_spacing(path: Path, ts_ms: np.ndarray, warn: list[str] | None) -> None:
    """Duplicate timestamps and gaps are kept as logged, never silently (sorted ts_ms)."""
    if ts_ms.size < 3:
        return
    step = np.diff(ts_ms)
    dup = np.flatnonzero(step == 0)
    if dup.size:
        _warn(f"{path}: {dup.size} duplicate timestamps (first {ts_ms[dup[0]]:g} ms)", warn)
    period = float(np.median(step[step > 0])) if (step > 0).any() else 0.0
    gaps = np.flatnonzero(step > GAP_PERIODS * period) if period > 0 else np.zeros(0, dtype=int)
    if gaps.size:
        k = int(gaps[np.argmax(step[gaps])])
        _warn(f"{path}: {gaps.size} gaps of more than {GAP_PERIODS:g} sample periods ({period:g} ms); the largest "
              f"{step[k]:g} ms after {ts_ms[k]:g} ms", warn)


def _line_hint(exc: ValueError) -> str:
    # loadtxt counts rows from 0 after the header; people count lines from 1 with it.
    msg = str(exc).splitlines()[0]
    m = re.search(r"at row (\d+)", msg)
    if m:
        msg = msg.replace(m.group(0), f"at line {int(m.group(1)) + 2}")
    return msg


def _warn(msg: str, warn: list[str] | None) -> None:
    if warn is not None:
        warn.append(msg)
    warnings.warn(msg, stacklevel=3)


def read_csv_files(
    paths: Sequence[Path], source: str = "cfclient", meta: dict | None = None
) -> FlightLog:
    """Merge block files of one flight into one log (time in s since power-on)."""
    warn: list[str] = []
    starts = sorted({t for t in (start_of(p) for p in paths) if t is not None})
    if len(starts) > 1:
        raise LogFormatError(str(sorted(paths)[0].parent), None,
                             f"the files hold {len(starts)} starts ({', '.join(starts)}), each its own flight: "
                             "give one start's files (analyze, plot and replay split a folder by start)")
    groups: dict[tuple[str, ...], list[tuple[Path, np.ndarray, np.ndarray]]] = {}
    for p in sorted(paths):
        names, ts_ms, rows = parse_csv(p, warn)
        _warn_reordered(p, ts_ms, warn)
        groups.setdefault(tuple(names), []).append((p, ts_ms, rows))
    if meta is None and all(rows.shape[0] == 0 for parts in groups.values() for _, _, rows in parts):
        # A recording may hold a block still empty; a bare cfclient log of headers only holds nothing.
        first = sorted(paths)[0]
        raise LogFormatError(str(first), None, "no samples: the file has its header line and no data"
                             + ("" if len(paths) == 1 else f" (nor do the other {len(paths) - 1} files)"))
    blocks: list[Block] = []
    seen: dict[str, Path] = {}
    used_names: set[str] = set()
    for names, parts in groups.items():
        for n in names:
            if n in seen:
                raise LogFormatError(
                    str(parts[0][0]), 0, f"signal {n!r} is also in {seen[n].name} with other columns"
                )
            seen[n] = parts[0][0]
        ts = np.concatenate([p[1] for p in parts])
        rows = np.concatenate([p[2] for p in parts])
        order = np.argsort(ts, kind="stable")
        if meta is None:  # a recording's blocks may be event-driven (a converted uSD log): no fixed period
            _warn_spacing(parts[0][0], ts[order], warn)
        bname = block_name_for(parts[0][0])
        while bname in used_names:
            bname += "_"
        used_names.add(bname)
        blocks.append(Block(bname, ts[order] / 1000.0, {n: rows[order, i] for i, n in enumerate(names)}))
    # A recording's meta is its own; a bare cfclient log gets the files it came from.
    m = dict(meta) if meta is not None else {"files": [p.name for p in sorted(paths)]}
    if warn:
        m["warnings"] = list(m.get("warnings", [])) + warn
    return FlightLog(tuple(blocks), m, (), source)


def format_number(x: float) -> str:
    return repr(int(x)) if float(x).is_integer() and abs(x) < 2**53 else repr(float(x))


def block_csv_text(names: Sequence[str], t_s: np.ndarray, columns: Iterable[np.ndarray]) -> str:
    """The whole file for one block; values keep full float64 precision."""
    cols = [np.asarray(c, dtype=np.float64) for c in columns]
    ts_ms = np.asarray(t_s, dtype=np.float64) * 1000.0
    out = [",".join([TIMESTAMP_COLUMN, *names])]
    if cols:
        rows = np.column_stack([ts_ms, *cols]).tolist()
    else:
        rows = [[t] for t in ts_ms.tolist()]
    out.extend(",".join(format_number(v) for v in row) for row in rows)
    return "\n".join(out) + "\n"


def csv_line(timestamp_ms: float, values: Sequence[float]) -> str:
    return ",".join(format_number(v) for v in (timestamp_ms, *values)) + "\n"
