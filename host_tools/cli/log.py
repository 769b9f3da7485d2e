"""`flipflap log info FILE [--json]` and `flipflap log convert FILE --to csv|npz -o OUT`.

info: format, CRC status, duration, every block (uSD event type or cfclient
block) with its sample count, rate and variables, and the events.
convert: npz is one file; csv is a recording folder (one cfclient-style CSV
per block plus flipflap.json), which every command reads back.
Warnings (a file cut off, a CRC mismatch ignored) go to stderr.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path
from typing import Any, Sequence, Tuple, Union

import numpy as np

from host_tools.cli.outdir import FORCE_HELP, new_file
from host_tools.errors import LogFormatError, UsageError
from host_tools.analysis.segment import PHASE_EVENT_NAMES, Sig
from host_tools.logs.flightlog import FlightLog, LazyColumns, jsonable
from host_tools.logs.cfcsv import looks_like_csv, session_of, split_starts
from host_tools.logs.logio import detect_format, read_log, write_csv, write_npz
from host_tools.logs.recording import is_recording
from host_tools.names import PHASES
from sim_harness.vehicles.evidence import evidence_line, imu_evidence

MAX_EVENTS_SHOWN = 20


def _field_text(event: str, key: str, value: Any) -> str:
    """A phase marker's number with its name (phase=4 (flap)): the number alone means nothing to a reader."""
    if event in PHASE_EVENT_NAMES and key == "phase" and isinstance(value, (int, float)) \
            and float(value).is_integer() and 0 <= int(value) < len(PHASES):
        return f"{int(value)} ({PHASES[int(value)]})"
    return str(value)


def _is_cfclient_csv(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            return looks_like_csv(f.read(64))
    except OSError:
        return True  # read_log names the problem


def _holds_cfclient_csv(folder: Path) -> bool:
    """A sweep's trials.csv beside `sim -o` recordings is not a log: only cfclient CSVs count."""
    return any(_is_cfclient_csv(p) for p in folder.glob("*.csv"))


#: One flight: a path, or the cfclient block files of one logging session.
Flight = Union[str, Tuple[str, ...]]


def flight_label(flight: Flight) -> str:
    """How output names a flight: its path, or its block files joined by ' + '."""
    if isinstance(flight, str):
        return flight
    return " + ".join(flight[:1] + tuple(Path(f).name for f in flight[1:]))


def trial_paths(paths: Sequence[str]) -> list[Flight]:
    """Each path, with a folder that is not itself a log (a `sim -o` or `sweep` output, cfclient's
    logdata/) replaced by the recordings or cfclient session folders inside it, sorted; a folder with neither stays, for read_log's one-line error.
    cfclient CSV files of one logging session (host_tools.logs.cfcsv.session_of) are one flight,
    in the place of the first of them."""
    out: list[Flight] = []
    sessions: dict[str, int] = {}
    for p in paths:
        folder = Path(p)
        if folder.is_dir() and not is_recording(folder) and not _holds_cfclient_csv(folder):
            inside = sorted(str(c) for c in folder.iterdir() if is_recording(c))
            if inside:
                out.extend(inside)
                continue
            # cfclient's logdata/ folder: one session folder per connect, each holding its flights
            sessions = sorted(str(c) for c in folder.iterdir() if c.is_dir() and _holds_cfclient_csv(c))
            if sessions:
                out.extend(trial_paths(sessions))
                continue
        if folder.is_dir() and not is_recording(folder) and _holds_cfclient_csv(folder):
            starts = split_starts([c for c in folder.glob("*.csv") if _is_cfclient_csv(c)])
            if len(starts) > 1:  # logging stopped and started again in one session: one flight per start
                out.extend(str(g[0]) if len(g) == 1 else tuple(str(c) for c in g) for g in starts)
                continue
        key = session_of(folder) if folder.is_file() and detect_format(folder) == "cfclient" else None
        if key is None:
            out.append(p)
        elif key in sessions:
            k = sessions[key]
            prev = out[k]
            out[k] = (prev,) + (p,) if isinstance(prev, str) else prev + (p,)
        else:
            sessions[key] = len(out)
            out.append(p)
    return out


#: The signals the analysis reads: checked for NaN and inf in a uSD log, whose columns are decoded
#: only when read (a CSV's are checked as it is parsed, every column).
ANALYSED = (*Sig.ACC, *Sig.GYRO, Sig.PITCH, *Sig.MOTORS, Sig.PHASE, Sig.THETA, Sig.APP_PITCH)


def non_finite_warnings(log: FlightLog, where: str) -> list[str]:
    """One line per analysed signal of a lazily decoded block that holds NaN or inf samples."""
    out = []
    for b in log.blocks:
        if not isinstance(b.values, LazyColumns):
            continue
        for name in ANALYSED:
            if name in b.values:
                bad = ~np.isfinite(b.values[name])
                if bad.any():
                    k = int(np.flatnonzero(bad)[0])
                    out.append(f"{where}: {name} has {int(bad.sum())} non-finite samples "
                               f"(first {b.values[name][k]} at t = {b.t_s[k]:.3f} s)")
    return out


def load_logs(paths: Sequence[Flight], ignore_crc: bool, prog: str, check_finite: bool = True) -> list[FlightLog]:
    """Read each flight, printing its reader's warnings to stderr once. check_finite: also warn of NaN
    or inf in the analysed signals of a uSD log (decoding them: `log info` does not), and mend them
    (FlightLog.with_finite) for the analysis; `log convert` keeps what was logged."""
    logs = []
    for p in paths:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            log = read_log(list(p) if isinstance(p, tuple) else p, ignore_crc=ignore_crc)
        found = log.warnings + (non_finite_warnings(log, flight_label(p)) if check_finite else [])
        if check_finite:
            log, mended = log.with_finite(ANALYSED)
            if mended:
                found.append(f"{flight_label(p)}: the non-finite samples of {', '.join(mended)} are read as the "
                             "line between their neighbours (one NaN would make every integral and maximum NaN)")
        for w in found:
            print(f"{prog}: warning: {w}", file=sys.stderr)
        logs.append(log)
    return logs


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="log_command", metavar="ACTION")
    sub.required = True
    info = sub.add_parser("info", help="what a log holds: blocks, variables, rates, duration, CRC")
    info.add_argument("file", metavar="FILE", help="uSD log, cfclient CSV (or folder), recording folder, npz")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.add_argument("--ignore-crc", action="store_true", help="read a uSD log whose CRC does not match")
    info.set_defaults(_action=_info)
    conv = sub.add_parser("convert", help="convert a log to csv (a recording folder) or npz")
    conv.add_argument("file", metavar="FILE")
    conv.add_argument("--to", required=True, choices=("csv", "npz"), help="output format")
    conv.add_argument("-o", "--out", required=True, metavar="OUT", help="npz file, or folder for csv")
    conv.add_argument("--force", action="store_true", help=FORCE_HELP)
    conv.add_argument("--ignore-crc", action="store_true", help="read a uSD log whose CRC does not match")
    conv.set_defaults(_action=_convert)


def run(args: argparse.Namespace) -> int:
    return int(args._action(args))


def summary(path: str, log: FlightLog) -> dict[str, Any]:
    t0, t1 = log.time_span_s()
    return {
        "file": path,
        "source": log.source,
        "format_version": log.meta.get("format_version"),
        "crc": log.meta.get("crc", "n/a"),
        "records": log.meta.get("records"),
        "t_start_s": t0,
        "duration_s": t1 - t0,
        "blocks": [
            {"name": b.name, "samples": b.n, "rate_hz": round(b.rate_hz(), 3), "variables": list(b.values)}
            for b in log.blocks
        ],
        "events": [e.to_json() for e in log.events],
        "warnings": log.warnings,
    }


def _info(args: argparse.Namespace) -> int:
    (log,) = load_logs([args.file], args.ignore_crc, "flipflap log info", check_finite=False)  # stays lazy
    s = summary(args.file, log)
    evidence = imu_evidence(log, Path(args.file).name)  # which vehicle flew it (docs/vehicles.md)
    if args.json:
        print(json.dumps(jsonable({**s, "imu_evidence": evidence}), indent=1))
        return 0
    head = f"{args.file}: {log.source}"
    if s["format_version"] is not None:
        head += f" format v{s['format_version']}, {s['records']} records"
    print(head)
    print(f"  CRC: {s['crc']}")
    print(f"  time: {s['t_start_s']:.3f} s .. {s['t_start_s'] + s['duration_s']:.3f} s ({s['duration_s']:.3f} s)")
    kind = "event types" if log.source == "usd" else "blocks"
    print(f"  {kind}: {len(log.blocks)}")
    width = max((len(b["name"]) for b in s["blocks"]), default=4)
    for b in s["blocks"]:
        vars_ = ", ".join(b["variables"]) or "(no variables)"
        print(f"    {b['name']:<{width}}  {b['samples']:>8} samples  {b['rate_hz']:>9.1f} Hz  {vars_}")
    print(f"  events: {len(log.events)}")
    for e in log.events[:MAX_EVENTS_SHOWN]:
        fields = " ".join(f"{k}={_field_text(e.name, k, v)}" for k, v in e.fields.items())
        print(f"    {e.t_s:10.4f} s  {e.name}  {fields}")
    if len(log.events) > MAX_EVENTS_SHOWN:
        print(f"    ... {len(log.events) - MAX_EVENTS_SHOWN} more (--json lists all)")
    if evidence is not None:
        print(f"  {evidence_line(evidence)}")
    return 0


def _convert(args: argparse.Namespace) -> int:
    out = new_file(args.out, "-o", args.force)
    if args.to == "npz" and out.suffix.lower() != ".npz":
        raise UsageError(f"-o {out}: an npz log's name must end in .npz (got {out.suffix or 'no extension'!r})")
    if not out.parent.exists():
        raise UsageError(f"{out}: folder {out.parent} does not exist")
    (log,) = load_logs([args.file], args.ignore_crc, "flipflap log convert", check_finite=False)
    if args.to == "npz" and out.is_dir():
        raise UsageError(f"{out} is a folder; npz needs a file name")
    if args.to == "csv" and out.exists() and not out.is_dir():
        raise UsageError(f"{out} is a file; csv output is a folder")
    try:
        write_npz(log, out) if args.to == "npz" else write_csv(log, out)
    except OSError as exc:  # a read-only folder, a full disk
        raise UsageError(f"-o {out}: cannot write {exc.filename or out} ({exc.strerror or exc})") from None
    n = sum(b.n for b in log.blocks)
    print(f"wrote {out} ({args.to}: {len(log.blocks)} blocks, {n} samples, {len(log.events)} events)")
    return 0
