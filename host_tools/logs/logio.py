"""Read any flight log into a `FlightLog`; write one as a recording or npz.

`read_log` tells the formats apart by content, not by name: a uSD binary
starts with 0xBC, a cfclient CSV with `Timestamp,`, a recording is a folder
with `flipflap.json`, a folder of CSVs is a cfclient logdata folder, an npz is
a zip written by `write_npz` (`flipflap log convert --to npz`).

The recording format (write_recording, RecordingWriter) lives in
host_tools.logs.recording and is re-exported here, as the contract names it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from host_tools.logs.cfcsv import TIMESTAMP_COLUMN, looks_like_csv, read_csv_files
from host_tools.errors import LogFormatError, UsageError
from host_tools.logs.flightlog import Block, Event, FlightLog, jsonable
from host_tools.logs.recording import RecordingWriter, is_recording, read_recording, write_recording
from host_tools.logs.usdlog import looks_like_usd, read_usd

__all__ = ["read_log", "write_recording", "RecordingWriter", "write_npz", "write_csv", "detect_format"]

NPZ_META_KEY = "flipflap_json"
NPZ_FORMAT = 1
_ZIP_MAGIC = b"PK\x03\x04"


def detect_format(path: Path) -> str:
    """'recording', 'cfclient-folder', 'usd', 'cfclient' or 'npz'; UsageError otherwise."""
    if not path.exists():
        raise UsageError(f"{path}: no such file or folder")
    if path.is_dir():
        if is_recording(path):
            return "recording"
        if any(path.glob("*.csv")):
            return "cfclient-folder"
        raise UsageError(f"{path}: folder holds neither flipflap.json nor any *.csv log")
    try:
        with open(path, "rb") as f:
            head = f.read(64)
    except OSError as exc:
        raise UsageError(f"{path}: cannot read: {exc.strerror}") from None
    if head.startswith(_ZIP_MAGIC):
        return "npz"
    if looks_like_csv(head):
        return "cfclient"
    if looks_like_usd(head):
        return "usd"
    if not head:
        raise LogFormatError(str(path), 0, "empty file: not a uSD log, cfclient CSV, npz or recording")
    first_line = head.split(b"\n", 1)[0].strip()
    if b"," in first_line and all(32 <= c < 127 for c in first_line):
        raise LogFormatError(
            str(path), 0, f"a CSV whose header starts with {first_line.split(b',')[0].decode()!r}: a cfclient log "
            f"CSV's first column is '{TIMESTAMP_COLUMN}' (ms since power-on)")
    raise LogFormatError(
        str(path), 0,
        f"unknown log format (first byte 0x{head[0]:02X}): expected a uSD log (0xBC), a cfclient CSV "
        "('Timestamp,...'), an npz, or a recording folder",
    )


def read_log(path: str | os.PathLike | Sequence[str | os.PathLike], ignore_crc: bool = False) -> FlightLog:
    """One flight from a file, a folder, or several cfclient block CSVs of the same flight."""
    if isinstance(path, (list, tuple)):
        paths = [Path(p) for p in path]
        if len(paths) == 1:
            return read_log(paths[0], ignore_crc)
        for p in paths:
            if detect_format(p) != "cfclient":
                raise UsageError(f"{p}: only cfclient CSV block files can be merged into one flight")
        return read_csv_files(paths)
    p = Path(path)
    kind = detect_format(p)
    if kind == "recording":
        return read_recording(p)
    if kind == "cfclient-folder":
        return read_csv_files(sorted(p.glob("*.csv")))
    if kind == "cfclient":
        return read_csv_files([p])
    if kind == "usd":
        return read_usd(p, ignore_crc=ignore_crc)
    return read_npz(p)


# -- npz -----------------------------------------------------------------------
def write_npz(log: FlightLog, out: str | os.PathLike) -> Path:
    """Every block's time base and signals as arrays, the rest as one JSON string."""
    arrays: dict[str, np.ndarray] = {}
    layout = []
    for i, b in enumerate(log.blocks):
        arrays[f"t{i}"] = b.t_s
        names = list(b.values)
        for j, n in enumerate(names):
            arrays[f"v{i}_{j}"] = b.values[n]
        layout.append({"name": b.name, "signals": names})
    doc = {
        "format": NPZ_FORMAT,
        "source": log.source,
        "meta": log.meta,
        "blocks": layout,
        "events": [e.to_json() for e in log.events],
    }
    arrays[NPZ_META_KEY] = np.array(json.dumps(jsonable(doc)))
    p = Path(out)
    with open(p, "wb") as f:
        np.savez_compressed(f, **arrays)
    return p


def read_npz(path: Path) -> FlightLog:
    try:
        with np.load(path, allow_pickle=False) as z:
            if NPZ_META_KEY not in z.files:
                raise LogFormatError(str(path), None, f"npz without '{NPZ_META_KEY}': not written by flipflap")
            doc = json.loads(str(z[NPZ_META_KEY]))
            blocks = []
            for i, b in enumerate(doc["blocks"]):
                vals = {n: z[f"v{i}_{j}"] for j, n in enumerate(b["signals"])}
                blocks.append(Block(str(b["name"]), z[f"t{i}"], vals))
            events = tuple(Event.from_json(e) for e in doc.get("events", []))
            meta, source = dict(doc.get("meta", {})), str(doc.get("source", "npz"))
    except LogFormatError:
        raise
    except Exception as exc:  # noqa: BLE001 - zipfile raises a zoo (NotImplementedError, RuntimeError ...)
        # on a damaged archive; each means the same thing to the user
        raise LogFormatError(str(path), None, f"damaged npz log: {exc}") from None
    return FlightLog(tuple(blocks), meta, events, source)


def write_csv(log: FlightLog, out: str | os.PathLike) -> Path:
    """A recording folder: one cfclient-style CSV per block plus flipflap.json."""
    blocks = {}
    for b in log.blocks:
        cols = {"t_s": b.t_s}
        cols.update(b.values)
        blocks[_file_safe(b.name)] = cols
    return write_recording(out, blocks, log.meta, log.events, source=log.source)


def _file_safe(name: str) -> str:
    return "".join(c if (c.isalnum() or c in "_.+-") else "_" for c in name) or "block"
