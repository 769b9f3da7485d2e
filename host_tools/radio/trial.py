"""A perching trial over the radio: set params, log, go, follow, restore.

Every log packet is queued for the recording as it arrives and written from a
thread of its own (recorder.QueuedRecording), so a crash or a lost link keeps
every row received and a slow disk never delays cflib's receive thread. Each
block's rows carry its own vehicle time base; gaps in it are counted as
dropped rows, rows delivered much later than the block's quickest are late.

The link counts as lost only on the link's own signals: cflib's
connection_lost, or nothing at all from the vehicle (cflib pings it every
0.1 s) for `silence_s`. Log rows missing while the vehicle still answers are a
stall, recorded, and the maneuver goes on: a slow host or a lossy link never
stops the motors. A stall past RELOG_AFTER_S creates the blocks again, since
the firmware drops them all after 1 s without a host packet. A stop is sent only for what this command started (a
maneuver after go, a hover it took off into) and repeated until the app's
phase shows the end: the app never overwrites a stop (it feeds below the
client's priority), but nothing answers the packet, so only the phase shows
it arrived.
Every param changed is written back, in an order that keeps each
intermediate set valid (paramorder), while the link still answers.

For the caller: `LinkError` when the vehicle cannot be reached or stops
answering, `UsageError` for anything the user has to fix (the app missing, a
param the app did not take, a refused start), KeyboardInterrupt re-raised
after the motors were stopped and the params restored. Each carries the
`trial_outcome` reached so far.
"""

from __future__ import annotations

import math
import re
import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from host_tools import names
from host_tools.errors import UsageError
from host_tools.radio.link import LinkError, ParamAccess, RadioLink
from host_tools.radio.logblocks import TICK_MODULUS_MS, TickUnwrapper, split_into_blocks
from host_tools.radio.paramorder import write_order
from host_tools.radio.recorder import HOST_RX_FILE, QueuedRecording

LOG_PERIOD_MS = 10  # 100 Hz, the fastest the radio logging runs
AFTER_REBOOT_DIR = "after_reboot"  # sub-recording of the rows a rebooted vehicle sent
TERMINAL_PHASES = ("perched", "abort")

# Logged beside the app's own variables (names.FIRMWARE_LOGS spelling).
FLIGHT_LOGS: tuple[str, ...] = (
    "acc.x", "acc.y", "acc.z", "gyro.x", "gyro.y", "gyro.z",
    "stateEstimate.pitch", "stateEstimate.roll",
    "motor.m1", "motor.m2", "motor.m3", "motor.m4", "pm.vbat",
)

# One block, one timestamp: the phase is only read together with its abort reason, and the
# analysis aligns the phase with the IMU (impact in acc.*, flip and flap in gyro.y): 18 bytes.
PHASE_VARIABLES = ("flipflap.phase", "flipflap.abort")
ALIGNED_VARIABLES = (*PHASE_VARIABLES, "gyro.y", "acc.x", "acc.y", "acc.z")

# flipflap_params.c:170: "flipflap.<name> = <value> refused (<error>: outside the core's range), kept <value>"
_REFUSED_PARAM = re.compile(r"flipflap\.(\w+) = \S+ refused")
# A row later than this past its block's quickest delivery waited behind 10 others (log periods).
LATE_AFTER_MS = 10 * LOG_PERIOD_MS
# log.c prints this for the 1st, 101st, ... packet of a block its transmit queue could not take.
_VEHICLE_DROPS = re.compile(r"LOG packets drop detected \((\d+) packets lost\)")
# log.c drops every block after 1 s without a host packet (a stalled host): rows missing this long
# while the vehicle answers may mean that, so the blocks are created again (EEXIST just restarts one).
RELOG_AFTER_S = 1.0
# system.c:127 prints "<platform> is up and running!" at every boot.
BOOT_BANNER = "is up and running!"
# A block's tick this far behind its last (and not a 24-bit wrap) is a restarted clock: the CRTP
# queue delivers each block in order, so only a reboot steps it back by more than a period or two.
REBOOT_STEP_BACK_MS = 1000
# After impact the app flies on its own (flipflap_app.c): an outage there is waited out, never
# answered by a stop once the link is back; only the maneuver's own timeouts end the wait.
AUTONOMOUS_PHASES = ("impact", "flip", "flap")
STOP_REPEAT_S = 0.05          # one stop setpoint per 50 ms until the app's phase shows the end
GO_RETRY_S = 3.0              # the app ignores go for 2.5 s after an end (FLIPFLAP_APP_END_HOLD_MS)
# Decks that give the estimator a position the high-level commander can hold (deck.* params of
# crazyflie-firmware's deck drivers: flowdeck v1/v2, loco, lighthouse).
POSITIONING_DECKS = ("deck.bcFlow", "deck.bcFlow2", "deck.bcLoco", "deck.bcLighthouse4")
TAKEOFF_RATE_MPS = 0.4        # climb speed asked of the high-level commander


class VehicleRebooted(LinkError):
    """The vehicle restarted mid-trial (its boot banner, or a log tick that started again)."""


class LogBlockError(LinkError):
    """The vehicle answered a log-block create with an error (cflib's error_cb): the link works."""


@dataclass(frozen=True)
class Timeouts:
    """How long to wait for the vehicle [s]. Tests shorten them."""

    connect_s: float = 15.0   # TOCs and param values (a fresh TOC over the radio takes seconds)
    reply_s: float = 2.0      # one param write or read
    restore_s: float = 10.0   # longest the end keeps retrying slow param replies while the link lives
    log_start_s: float = 3.0  # every block created and streaming
    silence_s: float = 0.5    # no log packet this long during the trial = link lost
    settle_s: float = 0.1     # the app checks a write in its 100 Hz task and puts a refused value back
    start_s: float = 0.3      # still idle this long after go: ask whether the app reset go (refused)
    stop_s: float = 2.0       # longest the stop is repeated while the app's phase has not ended
    hover_settle_s: float = 1.5  # hover this long after the climb before go (the estimate settles)


@dataclass(frozen=True)
class TrialRequest:
    uri: str
    params: Mapping[str, float]        # full param name -> value to set (app params)
    timeout_s: float | None = None     # host-side limit from go to the end; None: from the vehicle's params
    timeouts: Timeouts = field(default_factory=Timeouts)
    toc_cache: str | None = None
    takeoff_m: float | None = None     # take off and hover this high first (high-level commander)


@dataclass(frozen=True)
class BlockStats:
    """One log block's delivery: its own time base and what did not arrive, or arrived late."""

    rows: int
    dropped: int        # missing from gaps in the block's vehicle time base
    late: int           # arrived more than LATE_AFTER_MS after the block's quickest delivery
    first_ms: float
    last_ms: float

    def to_meta(self) -> dict[str, Any]:
        return {"rows": self.rows, "dropped": self.dropped, "late": self.late,
                "first_ms": self.first_ms, "last_ms": self.last_ms, "period_ms": LOG_PERIOD_MS}


@dataclass(frozen=True)
class TrialOutcome:
    result: str                 # perched | abort | timeout | link_lost | interrupted | refused
    phase: str                  # last phase the vehicle reported
    abort_reason: str
    phases: tuple[str, ...]     # phases seen, in order
    impact_t_s: float | None    # from the start of the approach to the first impact-or-later row [s]
    duration_s: float           # from the start of the approach to the end [s]
    rows: int                   # log rows recorded
    restored: tuple[str, ...]   # params written back
    not_restored: tuple[str, ...]
    dropped: int = 0            # rows missing, over all blocks
    late: int = 0               # rows delivered late, over all blocks
    stalls: int = 0             # times the rows stopped while the vehicle still answered
    latency_ms: float | None = None  # cflib's round-trip latency (p95), the largest seen
    vehicle_drops: int = 0      # log packets the vehicle said it dropped (its console warning, per block)
    # (param, value the vehicle was last heard to hold, value before the trial) of each not restored
    left_changed: tuple[tuple[str, str, str], ...] = ()
    outages: int = 0            # link outages waited out while the app flew on its own

    def to_meta(self) -> dict[str, Any]:
        return {
            "result": self.result, "phase": self.phase, "abort_reason": self.abort_reason,
            "phases": list(self.phases), "impact_t_s": self.impact_t_s,
            "duration_s": self.duration_s, "rows": self.rows, "dropped": self.dropped,
            "late": self.late, "stalls": self.stalls, "latency_ms": self.latency_ms,
            "vehicle_drops": self.vehicle_drops, "outages": self.outages,
            "restored": list(self.restored), "not_restored": list(self.not_restored),
            "left_changed": {n: {"holds": v, "was": w} for n, v, w in self.left_changed},
        }

    def summary(self) -> str:
        impact = "no impact" if self.impact_t_s is None else f"impact at {self.impact_t_s:.2f} s"
        abort = "" if self.abort_reason == "none" else f", abort reason {self.abort_reason}"
        line = (f"{self.result}: phase {self.phase}{abort}, {impact}, duration {self.duration_s:.2f} s, "
                f"{self.rows} rows")
        if self.dropped or self.late:
            line += f" ({self.dropped} dropped, {self.late} late)"
        if self.stalls:
            line += f", {self.stalls} log stall{'s' if self.stalls > 1 else ''}"
        if self.outages:
            line += f", {self.outages} link outage{'s' if self.outages > 1 else ''} waited out"
        if self.latency_ms is not None and self.latency_ms >= LATE_AFTER_MS:
            line += f", link latency up to {self.latency_ms:.0f} ms"
        if self.left_changed:
            line += "; NOT restored: " + ", ".join(f"{n} = {v} (was {w})" for n, v, w in self.left_changed)
        elif self.not_restored:
            line += f"; NOT restored: {', '.join(self.not_restored)}"
        return line


class _BlockCount:
    def __init__(self) -> None:
        self.rows = 0
        self.first_ms: float | None = None
        self.last_ms = 0.0
        self.delays_ms: list[float] = []  # arrival (host clock) - vehicle time, offset unknown

    def add(self, t_ms: float, arrival_ms: float) -> None:
        if self.first_ms is None:
            self.first_ms = t_ms
            self.last_ms = t_ms
        self.first_ms = min(self.first_ms, t_ms)
        self.last_ms = max(self.last_ms, t_ms)
        self.delays_ms.append(arrival_ms - t_ms)
        self.rows += 1

    @property
    def dropped(self) -> int:
        """Periods the block's span holds minus rows received. Counted over the span, not per gap:
        the vehicle stamps a row when its log task gets to it (log.c:568), up to a few ms late, and
        rounding each gap would count an 18 ms one as a lost row; a reordered row fills its slot."""
        if self.first_ms is None:
            return 0
        return max(0, round((self.last_ms - self.first_ms) / LOG_PERIOD_MS) + 1 - self.rows)

    @property
    def late(self) -> int:
        quickest = min(self.delays_ms, default=0.0)
        return sum(1 for d in self.delays_ms if d - quickest > LATE_AFTER_MS)

    def stats(self) -> BlockStats:
        return BlockStats(self.rows, self.dropped, self.late, self.first_ms or 0.0, self.last_ms)


class _Stream:
    """State the log callbacks share with the trial loop (callbacks run in cflib's thread).

    The callback only counts and queues: no disk, and the lock is never held across I/O.
    """

    def __init__(self, writer: Any) -> None:
        self.lock = threading.Lock()
        self.writer = writer
        self.unwrap: dict[str, TickUnwrapper] = {}
        self.counts: dict[str, _BlockCount] = {}
        self.rows = 0
        self.last_rx = time.monotonic()
        self.error: BaseException | None = None
        self.phase = "idle"
        self.abort_reason = "none"
        self.impact_tick = 0
        self.changes: list[tuple[float, str, str]] = []  # (t_s, phase, abort reason)
        self.first_ms: dict[str, float] = {}              # block -> first timestamp
        self.last_ms = 0.0
        self.opened_s = time.monotonic()                  # host receive times count from here
        self.last_raw: dict[str, int] = {}                # block -> last raw tick
        self.reboot: str | None = None                    # what showed a reboot, once one did
        self.reboot_phase = ""                            # the phase when it did
        # Rows after a reboot: another time base, kept apart (written to their own recording).
        self.after_reboot: list[tuple[str, float, list[Any]]] = []

    def on_data(self, block: str, variables: list[str], timestamp: int, data: Mapping[str, Any]) -> None:
        try:
            now = time.monotonic()
            with self.lock:
                raw = int(timestamp)
                last = self.last_raw.get(block)
                self.last_raw[block] = raw
                if (self.reboot is None and last is not None
                        and REBOOT_STEP_BACK_MS < last - raw < TICK_MODULUS_MS // 2):
                    self.note_reboot(f"log tick of {block} restarted ({last} ms, then {raw} ms)")
                if self.reboot is not None:
                    self.after_reboot.append((block, float(raw), [data[v] for v in variables]))
                    self.last_rx = now
                    return
                t_ms = float(self.unwrap.setdefault(block, TickUnwrapper())(raw))
                self.writer.append(block, t_ms, [data[v] for v in variables])
                self.writer.append_rx(block, t_ms, now - self.opened_s)
                self.counts.setdefault(block, _BlockCount()).add(t_ms, now * 1000.0)
                self.rows += 1
                self.last_rx = now
                self.first_ms.setdefault(block, t_ms)
                self.last_ms = max(self.last_ms, t_ms)
                if "flipflap.phase" in data:
                    self._follow(t_ms, data)
        except BaseException as exc:  # never raise into cflib's thread: the trial loop re-raises
            self.error = exc

    def _follow(self, t_ms: float, data: Mapping[str, Any]) -> None:
        idx = int(data["flipflap.phase"])
        phase = names.PHASES[idx] if 0 <= idx < len(names.PHASES) else f"unknown({idx})"
        reason = self.abort_reason
        if "flipflap.abort" in data:
            a = int(data["flipflap.abort"])
            reason = names.ABORT_REASONS[a] if 0 <= a < len(names.ABORT_REASONS) else f"unknown({a})"
        if "flipflap.impactTick" in data:
            self.impact_tick = int(data["flipflap.impactTick"])
        if phase != self.phase or reason != self.abort_reason:
            self.changes.append((t_ms / 1000.0, phase, reason))
            self.phase, self.abort_reason = phase, reason

    def note_reboot(self, why: str) -> None:
        """The first sign of a reboot (caller holds the lock)."""
        if self.reboot is None:
            self.reboot, self.reboot_phase = why, self.phase

    def totals(self) -> tuple[int, int]:
        with self.lock:
            return (sum(c.dropped for c in self.counts.values()), sum(c.late for c in self.counts.values()))

    def block_stats(self) -> dict[str, BlockStats]:
        with self.lock:
            return {b: c.stats() for b, c in self.counts.items()}


class Trial:
    def __init__(self, link: RadioLink, req: TrialRequest, out_dir: Path) -> None:
        self.link = link
        self.req = req
        self.out_dir = out_dir
        self.params = ParamAccess(link, req.timeouts.reply_s)
        self._give_up_s: float | None = None  # when the end stops retrying slow param replies (monotonic)
        self.original: dict[str, str] = {}  # param -> value before the trial, in write order
        self.written: dict[str, float] = {}  # param -> value this trial wrote
        self.writer: Any = None
        self.stream: _Stream | None = None
        self.configs: list[Any] = []
        self.phases_seen: list[tuple[float, str, str]] = []
        self.go_mark = 0  # phases_seen[go_mark:] happened after go
        self.console: list[str] = []
        self.go_sent = False
        self._go_unacknowledged: dict[str, str] | None = None  # go's fields until the vehicle shows it took it
        self.start_refused = False  # go was reset with nothing started: no maneuver of ours flies
        self.hovering = False  # this command took off and nothing has ended the hover
        self.stalls = 0
        self.outages = 0  # link outages waited out in an autonomous phase
        self.stops_sent = 0

    # -- checks -----------------------------------------------------------------------------
    def check_app(self) -> None:
        groups = self.link.param_groups()
        if names.APP_GROUP not in groups:
            raise UsageError(
                f"{self.link.uri}: the firmware has no '{names.APP_GROUP}' param group: the flipflap app is not"
                f" on this Crazyflie (flash it: flipflap flash cf2.bin)")
        for name in [*self.req.params, "flipflap.go"]:
            if self.link.param_ctype(name) is None:
                raise UsageError(f"{self.link.uri}: param {name} is not in the vehicle's param TOC (app version?)")
        if self.req.takeoff_m is not None:
            self.check_positioning_deck()

    def check_positioning_deck(self) -> None:
        """--takeoff needs a position estimate to hold; a deck param reads nonzero when the deck is attached."""
        values = self.link.cf.param.values.get("deck", {})
        if not any(str(values.get(d.split(".", 1)[1], "0")) not in ("0", "") for d in POSITIONING_DECKS):
            raise UsageError(
                f"--takeoff {self.req.takeoff_m:g}: no positioning deck on the vehicle ({', '.join(POSITIONING_DECKS)}"
                " all 0); the high-level commander cannot hold a hover without one")

    def log_types(self) -> dict[str, str]:
        wanted = [v.name for v in names.APP_LOGS] + list(FLIGHT_LOGS)
        types: dict[str, str] = {}
        for name in wanted:
            ctype = self.link.log_ctype(name)
            if ctype is None:
                raise UsageError(f"{self.link.uri}: log variable {name} is not in the vehicle's log TOC")
            types[name] = ctype
        return types

    # -- params -----------------------------------------------------------------------------
    def apply_params(self) -> None:
        """Write every requested param in an order valid at every step, then read them all back.

        The tumble check (names.TUMBLE_CHECK_PARAM) is the app's: it turns it off
        at start and back on at the end; a host write would race that restore.
        """
        for name in self.req.params:
            if name not in self.original:
                self.original[name] = self.params.read(name)
        current = {n: _as_float(v) for n, v in self.original.items()}
        for name in write_order(current, self.req.params):
            self.params.write(name, self.req.params[name])
            self.written[name] = self.req.params[name]
        time.sleep(self.req.timeouts.settle_s)
        self._verify_all(self.req.params)

    def _verify_all(self, wanted: Mapping[str, float]) -> None:
        """One UsageError naming every param the vehicle does not hold as written, led by the app's
        own reason: the app rolls the whole set back on a refusal (flipflap_params.c), so params
        valid by themselves come back too, and only its console line says which one it refused."""
        wrong: dict[str, str] = {}
        for name, value in wanted.items():
            try:
                self.params.verify(name, value)
            except UsageError as exc:
                wrong[name] = str(exc).removeprefix("param ")
        if not wrong:
            return
        why = self._refusal_reason()
        if why is None:
            raise UsageError("param " + "; ".join(wrong.values()) + " (no reason from the app arrived on the console)")
        named = _REFUSED_PARAM.match(why)
        blamed = f"{names.APP_GROUP}.{named.group(1)}" if named else None
        if blamed in wrong:
            others = [n for n in wrong if n != blamed]
            raise UsageError(f"the app refused the params: {why}; param {wrong[blamed]}"
                             + (f"; put back with it (the app rolls the whole set back): {', '.join(others)}"
                                if others else ""))
        raise UsageError(f"the app refused the params: {why}; put back (the whole set is rolled back): "
                         + ", ".join(wrong))

    def _refusal_reason(self) -> str | None:
        """The app's "... refused ..." console line, waited for up to one reply time: console text
        travels apart from the param notifications and can come after them."""
        deadline = time.monotonic() + self.req.timeouts.reply_s
        while True:
            self.console.extend(self.link.take_console_lines())
            why = self._console_reason(("refused",))
            if why is not None or time.monotonic() > deadline:
                return why
            time.sleep(0.02)

    def restore(self) -> tuple[list[str], list[str]]:
        """Write every changed param back in an order valid at every step, then verify each."""
        targets: dict[str, float] = {}
        failed: list[str] = []
        for name, value in self.original.items():
            try:
                targets[name] = float(value)
            except ValueError:
                failed.append(name)
        current = {n: self._held(n, self.written.get(n, v)) for n, v in targets.items()}
        written: list[str] = []
        for name in write_order(current, targets):
            try:
                self._patiently(lambda n=name: self.params.write(n, targets[n]))
                written.append(name)
            except LinkError:
                failed.append(name)
        if written:
            time.sleep(self.req.timeouts.settle_s)
        done: list[str] = []
        for name in written:
            try:
                self._patiently(lambda n=name: self.params.verify(n, targets[n]))
                done.append(name)
            except (LinkError, UsageError):
                failed.append(name)
        return done, failed

    def _patiently(self, op: Callable[[], Any]) -> Any:
        """`op` again after each unanswered param request while the link lives, until restore_s is spent.

        Param replies queue behind log packets and can take seconds on a
        degraded link; the link's own signals (cflib's pings answered) tell a
        slow link from a lost one.
        """
        if self._give_up_s is None:
            self._give_up_s = time.monotonic() + self.req.timeouts.restore_s
        while True:
            if not self._link_alive() or time.monotonic() > self._give_up_s:
                raise LinkError(f"{self.link.uri}: no param reply within {self.req.timeouts.restore_s:g} s"
                                if self._link_alive() else f"{self.link.uri}: the vehicle stopped answering")
            try:
                return op()
            except LinkError:
                continue

    def _link_alive(self) -> bool:
        """cflib has not closed the link, and something (a ping's echo at least) came during the last reply wait."""
        return not self.link.lost.is_set() and self.link.quiet_s() <= self.req.timeouts.reply_s

    def _held(self, name: str, default: float) -> float:
        """What cflib last heard the vehicle hold (a refused set was put back), else `default`."""
        group, _, var = name.partition(".")
        value = _as_float(self.link.cf.param.values.get(group, {}).get(var, default))
        return default if math.isnan(value) else value

    def vehicle_params(self) -> dict[str, str]:
        values = self.link.cf.param.values
        out = {f"{names.APP_GROUP}.{k}": v for k, v in sorted(values.get(names.APP_GROUP, {}).items())}
        group, _, var = names.TUMBLE_CHECK_PARAM.partition(".")
        if var in values.get(group, {}):
            out[names.TUMBLE_CHECK_PARAM] = values[group][var]
        return out

    # -- logging ----------------------------------------------------------------------------
    def start_logging(self, types: dict[str, str]) -> None:
        from cflib.crazyflie.log import LogConfig  # only with the radio (see RadioLink.connect)

        assert self.stream is not None
        stream = self.stream
        started = threading.Event()
        pending: set[str] = set()
        errors: list[str] = []
        guard = threading.Lock()
        together = [ALIGNED_VARIABLES] if all(v in types for v in ALIGNED_VARIABLES) else [PHASE_VARIABLES]
        for i, variables in enumerate(split_into_blocks(types, together=together)):
            bname = f"log{i}"
            self.writer.add_block(bname, variables)
            lc = LogConfig(name=bname, period_in_ms=LOG_PERIOD_MS)
            for v in variables:
                lc.add_variable(v)
            lc.data_received_cb.add_callback(
                lambda ts, data, _lc, b=bname, vs=list(variables): stream.on_data(b, vs, ts, data))

            def on_started(_lc: Any, ok: bool, b: str = bname) -> None:
                with guard:
                    if ok:
                        pending.discard(b)
                    if not pending:
                        started.set()

            def on_error(_lc: Any, msg: str, b: str = bname) -> None:
                errors.append(f"log block {b}: {msg}")
                started.set()

            lc.started_cb.add_callback(on_started)
            lc.error_cb.add_callback(on_error)
            try:
                self.link.cf.log.add_config(lc)
            except (KeyError, AttributeError) as exc:
                raise UsageError(f"log block {bname} ({', '.join(variables)}): {exc}") from None
            pending.add(bname)
            self.configs.append(lc)
        for lc in self.configs:
            lc.start()
        if not started.wait(self.req.timeouts.log_start_s) or errors:
            if errors:  # the vehicle answered, refusing: not a lost link
                raise LogBlockError(f"{self.link.uri}: the vehicle refused {errors[0]}")
            raise LinkError(f"{self.link.uri}: log blocks not started within {self.req.timeouts.log_start_s:g} s")
        # One row from every block before go, so the recording holds the state at the start.
        deadline = time.monotonic() + self.req.timeouts.log_start_s
        while len(stream.counts) < len(self.configs):
            self._check_stream()
            if time.monotonic() > deadline:
                raise LinkError(f"{self.link.uri}: log blocks started but no data within {self.req.timeouts.log_start_s:g} s")
            time.sleep(0.01)

    def restart_logging(self) -> None:
        """Create and start every block again; cflib keeps each block's id, so rows go on into its table."""
        for lc in self.configs:
            lc.added = False  # cflib's start() then sends create, and start once it is acknowledged
            lc.start()

    def stop_logging(self) -> None:
        for lc in self.configs:
            try:
                lc.stop()
                lc.delete()
            except Exception:  # the link may be gone; nothing else to undo on the vehicle
                pass

    # -- hover --------------------------------------------------------------------------------
    def take_off(self) -> None:
        """Climb to the requested height with the high-level commander and hold it, then return."""
        assert self.req.takeoff_m is not None
        height = self.req.takeoff_m
        climb_s = max(1.0, height / TAKEOFF_RATE_MPS)
        self._event("takeoff", {"height_m": height})
        # yaw=None: hold the heading the user aimed at the wall (cflib's 0.0 turns it to the world's yaw 0).
        self.link.cf.high_level_commander.takeoff(height, climb_s, yaw=None)
        self.hovering = True
        deadline = time.monotonic() + climb_s + self.req.timeouts.hover_settle_s
        while time.monotonic() < deadline:
            self._check_stream()
            self._quiet_check()
            self._drain_changes()
            time.sleep(0.02)

    def land(self) -> None:
        """End the hover this command started (the maneuver never took the vehicle over)."""
        if not self.hovering:
            return
        self.hovering = False
        try:
            self.link.cf.high_level_commander.land(0.0, max(1.0, (self.req.takeoff_m or 0.0) / TAKEOFF_RATE_MPS))
        except Exception:  # the link may be gone; the firmware's own timeouts land it then
            pass

    def end_hover(self) -> None:
        """After a maneuver's own end: the high-level planner to stopped (motors off), if we hovered.

        The app stops the planner itself at its hand-back; this makes the end
        the same on a firmware that left it hovering, which would fly the
        vehicle back to the hover point off the wall.
        """
        if not self.hovering:
            return
        self.hovering = False
        try:
            self.link.cf.high_level_commander.stop()
        except Exception:  # the link may be gone; the app's hand-back stops the planner then
            pass

    # -- stopping ---------------------------------------------------------------------------
    def _ended_after_go(self) -> str | None:
        ended = [p for _, p, _ in self.phases_seen[self.go_mark:] if p in TERMINAL_PHASES]
        return ended[-1] if ended else None

    def stop_motors_now(self) -> None:
        """go = 0 and a stop setpoint, at once (not behind queued param traffic), repeated until the end shows.

        Only for a maneuver this command started: before go nothing of ours flies
        (a stop setpoint would cut a hover someone else holds, and ends the
        high-level planner); a hover of our own is landed instead.
        """
        if not self.go_sent or self.start_refused:
            self.land()
            return
        # The app disabled the high-level planner when it took the start, and a
        # stop setpoint stops the planner too (commander.c): no hover is left.
        self.hovering = False
        try:
            self.link.send_raw_param("flipflap.go", 0)
        except Exception:
            return
        deadline = time.monotonic() + self.req.timeouts.stop_s
        while True:
            try:
                self.link.cf.commander.send_stop_setpoint()
                self.stops_sent += 1
            except Exception:
                return
            if self.stream is not None:
                try:
                    self._drain_changes()
                except Exception:
                    pass
            if self.stream is None or self._ended_after_go() is not None or self.link.lost.is_set():
                return
            if time.monotonic() > deadline:
                return
            if self.stops_sent >= 3 and self.link.quiet_s() > self.req.timeouts.silence_s:
                return  # nothing comes back: the end cannot show; the app's own timeouts end it
            time.sleep(STOP_REPEAT_S)

    def _event(self, name: str, fields: Mapping[str, Any]) -> None:
        if self.writer is not None and self.stream is not None:
            with self.stream.lock:
                t_s = self.stream.last_ms / 1000.0
            self.writer.add_event(t_s, name, dict(fields))

    def _check_stream(self) -> None:
        assert self.stream is not None
        err = self.stream.error or (self.writer.error if self.writer is not None else None)
        if err is not None:
            raise UsageError(f"recording {self.out_dir}: {err}") if isinstance(err, OSError) else err
        if self.link.lost.is_set():
            raise LinkError(f"{self.link.uri}: link lost ({self.link.lost_reason})")

    def _quiet_check(self) -> None:
        """Nothing at all from the vehicle (not even cflib's 0.1 s pings) for silence_s: the link is gone."""
        if self.link.quiet_s() <= self.req.timeouts.silence_s:
            return
        time.sleep(0.1)  # a host that was itself stalled: let cflib's thread take what queued meanwhile
        quiet_s = self.link.quiet_s()
        if quiet_s > self.req.timeouts.silence_s:
            assert self.stream is not None
            raise LinkError(f"{self.link.uri}: link lost: nothing from the vehicle for {quiet_s:.1f} s"
                            f" after {self.stream.rows} rows (last phase {self.stream.phase})")

    def _drain_changes(self) -> None:
        assert self.stream is not None
        console = self.link.take_console_lines()
        with self.stream.lock:
            changes, self.stream.changes = self.stream.changes, []
            t_s = self.stream.last_ms / 1000.0
        for t, phase, reason in changes:
            fields = {"phase": phase} if reason == "none" else {"phase": phase, "abort": reason}
            if self._go_unacknowledged is not None and phase != "idle":
                self.writer.add_event(t, "go", {**self._go_unacknowledged, "acknowledged_by": f"phase {phase}"})
                self._go_unacknowledged = None
            self.writer.add_event(t, "phase", fields)
        for line in console:  # stamped with the newest log row: the console carries no time
            self.writer.add_event(t_s, "console", {"text": line})
        self.phases_seen.extend(changes)
        self.console.extend(console)
        banner = next((line for line in console if BOOT_BANNER in line), None)
        if banner is not None:
            with self.stream.lock:
                self.stream.note_reboot(f"console: {banner.strip()!r}")

    def _console_reason(self, marks: tuple[str, ...]) -> str | None:
        """The newest console text holding one of `marks`, the unended tail included (it may arrive cut)."""
        for text in [self.link.console_partial(), *reversed(self.console)]:
            for mark in marks:
                if mark in text:
                    return text.strip()
        return None

    # -- run --------------------------------------------------------------------------------
    def host_timeout_s(self) -> float:
        """The request's, else the longest the app itself may take plus 2 s."""
        if self.req.timeout_s is not None:
            return self.req.timeout_s
        values = self.vehicle_params()
        total = 2.0
        for name in ("flipflap.duration", "flipflap.flipTimeout", "flipflap.flapTimeout", "flipflap.perchHold"):
            try:
                total += float(values.get(name, "2.0"))
            except ValueError:
                total += 2.0
        return total

    def follow(self) -> str:
        """Trigger the maneuver and follow its phase; the result word."""
        assert self.stream is not None
        stream = self.stream
        timeout_s = self.host_timeout_s()
        self._drain_changes()
        self.go_mark = len(self.phases_seen)
        strategy = int(self.req.params.get("flipflap.strategy", -1))
        fields = {"strategy": names.STRATEGIES[strategy]} if 0 <= strategy < len(names.STRATEGIES) else {}
        # "go_sent" carries the newest vehicle time heard, a link latency behind the vehicle; "go"
        # waits for the vehicle's own acknowledgement: the first row of its maneuver (_drain_changes).
        self._event("go_sent", fields)
        self._go_unacknowledged = fields
        self.go_sent = True
        self.params.write("flipflap.go", 1)
        t_go = time.monotonic()
        go_retry_until = t_go + GO_RETRY_S
        t_end = t_go + timeout_s
        next_start_check = t_go + self.req.timeouts.start_s
        stalled = False
        relogged_s = 0.0
        outage_since: float | None = None
        while True:
            self._check_stream()
            self._drain_changes()
            with stream.lock:
                silent_s = time.monotonic() - stream.last_rx
                reboot, reboot_phase = stream.reboot, stream.reboot_phase
            if reboot is not None:
                self._event("reboot", {"phase": reboot_phase, "why": reboot})
                raise VehicleRebooted(f"{self.link.uri}: the vehicle rebooted during the maneuver ({reboot}); "
                                      f"the last phase it reported: {reboot_phase}")
            # A terminal phase counts only when reached after go (a perch left from the last trial does not).
            ended = self._ended_after_go()
            if ended:
                return ended
            if not self.phases_seen[self.go_mark:] and time.monotonic() > next_start_check:
                if self._start_ignored(go_retry_until):
                    t_end = time.monotonic() + timeout_s
                next_start_check = time.monotonic() + self.req.timeouts.start_s
            try:
                self._quiet_check()
            except LinkError as exc:
                if stream.phase not in AUTONOMOUS_PHASES:
                    raise
                # The app flies this phase on its own: a stop when the link returns would cut a
                # maneuver that may perch. Wait for the link, or for the maneuver's timeouts.
                if outage_since is None:
                    outage_since = time.monotonic()
                    self.outages += 1
                    self._event("link_outage", {"phase": stream.phase, "why": str(exc)})
            else:
                if outage_since is not None:
                    self._event("link_back", {"after_s": round(time.monotonic() - outage_since, 3)})
                    outage_since = None
            if silent_s > self.req.timeouts.silence_s and not stalled:
                # Rows stopped but the vehicle answers: a slow or lossy link, or a slow host. Go on.
                stalled = True
                self.stalls += 1
                self._event("log_stall", {"silent_s": round(silent_s, 3), "rows": stream.rows})
            elif silent_s <= self.req.timeouts.silence_s:
                stalled = False
            if stalled and silent_s > RELOG_AFTER_S and time.monotonic() - relogged_s > RELOG_AFTER_S:
                relogged_s = time.monotonic()
                self._event("log_restart", {"silent_s": round(silent_s, 3), "rows": stream.rows})
                self.restart_logging()
            if time.monotonic() > t_end:
                if outage_since is not None:
                    raise LinkError(f"{self.link.uri}: link lost in {stream.phase} and not back within the "
                                    f"maneuver's {timeout_s:g} s")
                return "timeout"
            time.sleep(0.01)

    def _start_ignored(self, retry_until: float) -> bool:
        """The app resets go to 0 when it refuses a start. True when go was sent again.

        "go ignored: the previous maneuver is still ending" (or no reason that
        arrived whole: console text is dropped) is retried until GO_RETRY_S after
        the first go; "start refused: <why>" is a UsageError with the reason.
        """
        if _as_float(self.params.read("flipflap.go")) != 0:
            return False
        self._drain_changes()
        if self.phases_seen[self.go_mark:]:
            return False  # it started and already ended
        refused = self._console_reason(("start refused",))
        if refused is not None:
            why = refused.split("start refused", 1)[1].lstrip(":").strip() or "(the reason arrived cut)"
            self.start_refused = True
            raise UsageError(f"{self.link.uri}: the app refused to start: {why}")
        if time.monotonic() < retry_until:
            self._event("go_retry", {"why": self._console_reason(("go ignored",)) or "go reset to 0"})
            time.sleep(self.req.timeouts.start_s)
            self.params.write("flipflap.go", 1)
            return True
        why = self._console_reason(("go ignored",)) or "go was reset to 0 without a reason on the console"
        self.start_refused = True
        raise UsageError(f"{self.link.uri}: the app refused to start: {why}")

    def outcome(self, result: str, restored: list[str], not_restored: list[str]) -> TrialOutcome:
        stream = self.stream
        rows = 0 if stream is None else stream.rows
        dropped, late = (0, 0) if stream is None else stream.totals()
        seen = self.phases_seen[self.go_mark:] if self.go_sent else []
        start = next((t for t, p, _ in seen if p != "idle"), None)
        impact_phases = ("impact", "flip", "flap", "perched")
        impact = next((t for t, p, _ in seen if p in impact_phases), None)
        end = next((t for t, p, _ in seen if p in TERMINAL_PHASES and start is not None and t >= start), None)
        if end is None and stream is not None:
            end = stream.last_ms / 1000.0
        phase = "idle" if stream is None else stream.phase
        reason = "none" if stream is None else stream.abort_reason
        if result == "abort" and reason == "input":
            result = "refused"
        return TrialOutcome(
            result=result, phase=phase, abort_reason=reason,
            phases=tuple(dict.fromkeys(p for _, p, _ in seen)),
            impact_t_s=None if impact is None or start is None else round(impact - start, 3),
            duration_s=0.0 if start is None or end is None else round(end - start, 3),
            rows=rows, restored=tuple(restored), not_restored=tuple(not_restored),
            left_changed=tuple((n, f"{self._held(n, self.written.get(n, math.nan)):g}", self.original.get(n, "?"))
                               for n in not_restored),
            dropped=dropped, late=late, stalls=self.stalls, outages=self.outages,
            vehicle_drops=max((int(m.group(1)) for c in self.console if (m := _VEHICLE_DROPS.search(c))), default=0),
            latency_ms=None if self.link.max_latency_ms is None else round(self.link.max_latency_ms, 1),
        )

    def run(self) -> TrialOutcome:
        result = "interrupted"
        failure: BaseException | None = None
        try:
            self.check_app()
            types = self.log_types()
            self.writer = QueuedRecording(self.out_dir, meta={
                "uri": self.link.uri, "requested": dict(self.req.params),
                "log_period_ms": LOG_PERIOD_MS,
                "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            }, source="fly")
            self.stream = _Stream(self.writer)
            self.writer.update_meta(host_rx={"file": HOST_RX_FILE, "clock": "host monotonic s since the log stream opened",
                                             "opened_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
            self.apply_params()
            self.writer.update_meta(params=self.vehicle_params(), original=dict(self.original))
            self.start_logging(types)
            self.writer.update_meta(timeout_s=self.host_timeout_s())
            if self.req.takeoff_m is not None:
                self.take_off()
            result = self.follow()
        except KeyboardInterrupt as exc:
            failure = exc
        except LogBlockError as exc:
            result, failure = "log_error", exc
        except VehicleRebooted as exc:
            result, failure = "rebooted", exc
        except LinkError as exc:
            result, failure = "link_lost", exc
        except BaseException as exc:
            result, failure = "error", exc
        # A second Ctrl-C must cut neither the stop, nor the restore, nor the outcome's writing short.
        deferred = _sigint_deferred()
        with deferred:
            if failure is not None or result == "timeout":
                self.stop_motors_now()
            else:
                self.end_hover()
            restored, not_restored = self._finish()
            out = self.outcome(result, restored, not_restored)
            self._write_after_reboot()
            if self.writer is not None:
                blocks = {} if self.stream is None else {b: s.to_meta() for b, s in self.stream.block_stats().items()}
                self.writer.update_meta(outcome=out.to_meta(), block_delivery=blocks, stops_sent=self.stops_sent,
                                        interrupted_during_cleanup=deferred.hit)
                self.writer.close()
        if deferred.hit and failure is None:
            failure = KeyboardInterrupt()
        if failure is not None:
            # The caller reports the outcome beside the error (rows kept, params not restored).
            failure.trial_outcome = out  # type: ignore[attr-defined]
            raise failure
        return out

    def _write_after_reboot(self) -> None:
        """Rows the rebooted vehicle sent, in a recording of their own (AFTER_REBOOT_DIR): a new
        clock from its boot, which the trial's own time base must not mix with."""
        if self.stream is None or self.writer is None:
            return
        with self.stream.lock:
            rows, reboot = list(self.stream.after_reboot), self.stream.reboot
        if reboot is None:
            return
        self.writer.update_meta(reboot={"why": reboot, "phase": self.stream.reboot_phase,
                                        "rows_after": len(rows), "after_reboot": AFTER_REBOOT_DIR})
        after = QueuedRecording(self.out_dir / AFTER_REBOOT_DIR, meta={
            "uri": self.link.uri, "reboot": reboot, "time_base": "vehicle tick since the reboot"}, source="fly")
        try:
            for bname, variables in self.writer.blocks().items():
                after.add_block(bname, variables)
            for bname, t_ms, values in rows:
                after.append(bname, t_ms, values)
        finally:
            after.close()

    def _link_answers(self) -> bool:
        """Whether the vehicle still answers; a slow answer is not a lost link."""
        if self.link.lost.is_set():
            return False
        try:
            self._patiently(lambda: self.params.read("flipflap.go"))
            return True
        except LinkError:
            return False  # nothing at all came back (not even cflib's pings), or restore_s spent

    def _finish(self) -> tuple[list[str], list[str]]:
        """Maneuver stopped, logging off, params back; each step only while the link answers."""
        link_up = self._link_answers() if (self.go_sent or self.original) else not self.link.lost.is_set()
        if self.go_sent and not self.start_refused and self._ended_after_go() is None and link_up:
            try:
                if _as_float(self.params.read("flipflap.go")) != 0:
                    self.params.write("flipflap.go", 0)
            except LinkError:
                link_up = False
        self.stop_logging()
        if self.stream is not None:
            self._drain_changes()
        if not link_up:
            return [], list(self.original)
        return self.restore()


def _as_float(value: str | float) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


class _sigint_deferred:
    """A Ctrl-C during the cleanup must not leave params changed nor the outcome unwritten: it is
    noted (`hit`) and the caller raises it once both are done."""

    def __init__(self) -> None:
        self._old: Any = None
        self.hit = False

    def __enter__(self) -> None:
        if threading.current_thread() is threading.main_thread():
            self._old = signal.signal(signal.SIGINT, self._note)

    def _note(self, *_: object) -> None:
        self.hit = True

    def __exit__(self, *exc: object) -> None:
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)


def run_trial(req: TrialRequest, out_dir: Path) -> TrialOutcome:
    """Connect, run one trial into the recording `out_dir`, disconnect."""
    link = RadioLink.connect(req.uri, req.timeouts.connect_s, req.toc_cache)
    try:
        return Trial(link, req, out_dir).run()
    finally:
        link.close()
