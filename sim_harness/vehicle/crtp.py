"""The rehearsal vehicle's CRTP side: a Crazyflie with the flipflap app, for stock cflib over its udp:// driver.

`flipflap vehicle` serves it for a user to rehearse `flipflap fly` against, and the radio
tests drive it (one vehicle for both). The app behind it is a scripted phase machine
(PHASE_PLAN_S), not yet the firmware layer flying a plant.

It speaks enough CRTP (one packet per datagram, byte 0 the header
`port << 4 | 3 << 2 | channel`) for cflib 0.1.x to connect, fetch both TOCs
(version 2), read and write params and stream log blocks, and it plays the
app's phase machine on `flipflap.go = 1`: approach -> impact -> flip -> flap ->
perched over about a second, or an abort where a test asks for one.

The firmware's rules the host depends on, each switchable in VehicleOptions
(crazyflie-firmware 2a18fc29 and firmware_app/src):
- the app checks its whole param set at its 10 ms tick through the core's own
  check (ffAdapterConfigFromParams, one rule spans armDelay and duration) and
  on refusal puts back every field that differs from the last valid set
  (flipflap_params.c), notifying each on the param misc channel;
- notifications and console text are sent without blocking (crtpSendPacket,
  console.c) and can be lost; console lines can arrive cut;
- log packets queue behind each other (added latency) and can be dropped;
  every block runs on its own timer, so blocks are a few ms apart;
- protocol version 12, `supervisor.tmblChckEn` persistent, hence extended, and
  its type asked for on the misc channel at connect (param_logic.c);
- for 2.5 s after a maneuver ends the app answers go = 1 with "go ignored:
  the previous maneuver is still ending" (flipflap_app.c, END_HOLD_MS) and
  restores the tumble check at the end of that hold;
- a stop setpoint can be lost on the link (nothing answers it; the app feeds
  below the client's priority and never overwrites one);
- a dropped log packet is told on the console every 100 (log.c), and all
  blocks are reset after 1 s without a host packet (log.c, crtpIsConnected).

Loopback only, a free port picked by the OS, and the serving thread stops by
itself after `lifetime_s`. Byte layouts follow cflib's crazyflie/toc.py,
log.py, param.py, mem/__init__.py, platformservice.py and link_statistics.py.
"""

from __future__ import annotations

import errno
import heapq
import math
import random
import select
import socket
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from host_tools import names

# CRTP ports
PORT_PARAM, PORT_COMMANDER, PORT_MEM, PORT_LOG = 2, 3, 4, 5
PORT_COMMANDER_GENERIC, PORT_SETPOINT_HL, PORT_PLATFORM, PORT_LINKCTRL = 7, 8, 13, 15

# TOC commands (both ports)
CMD_TOC_ITEM_V2, CMD_TOC_INFO_V2 = 2, 3
# log settings commands
LOG_CREATE, LOG_APPEND, LOG_DELETE, LOG_START, LOG_STOP, LOG_RESET = 0, 1, 2, 3, 4, 5
LOG_CREATE_V2, LOG_APPEND_V2 = 6, 7

PORT_CONSOLE = 0
PARAM_MISC_CHANNEL, MISC_VALUE_UPDATED = 3, 1
MISC_GET_EXTENDED_TYPE, MISC_GET_EXTENDED_TYPE_V2 = 2, 7   # param_logic.c; V2 from protocol 11
PARAM_EXTENDED_FLAG, EXTENDED_PERSISTENT = 0x10, 1          # TOC type byte bit; extended type value
HOST_SILENCE_RESET_S = 1.0  # radiolink: no host packet for 1 s is disconnected; log.c then resets
APP_TICK_S = 0.010        # the app task's period (FLIPFLAP_APP_PERIOD_MS)
END_HOLD_S = 2.5          # FLIPFLAP_APP_END_HOLD_MS: go ignored, tumble check restored at its end
QUICK_END_HOLD_S = 0.1    # the same hold, shortened for tests that do not exercise it
HL_TAKEOFF_2, HL_LAND_2, HL_STOP = 7, 8, 3                  # crtp_commander_high_level.c commands

PROTOCOL_VERSION = 12  # crazyflie-firmware 2a18fc29 (CRTP_PROTOCOL_VERSION)
POSITIONING_DECKS = ("bcFlow", "bcFlow2", "bcLoco", "bcLighthouse4", "bcZRanger2")

LOG_TYPE_ID = {"UINT8": 0x01, "UINT16": 0x02, "UINT32": 0x03, "INT8": 0x04, "INT16": 0x05,
               "INT32": 0x06, "FLOAT": 0x07}
LOG_TYPE_FMT = {0x01: "<B", 0x02: "<H", 0x03: "<I", 0x04: "<b", 0x05: "<h", 0x06: "<i",
                0x07: "<f", 0x08: "<e"}
PARAM_TYPE_ID = {"UINT8": 0x08, "UINT16": 0x09, "UINT32": 0x0A, "INT8": 0x00, "INT16": 0x01,
                 "INT32": 0x02, "FLOAT": 0x06}
PARAM_TYPE_FMT = {0x08: "<B", 0x09: "<H", 0x0A: "<I", 0x00: "<b", 0x01: "<h", 0x02: "<i",
                  0x06: "<f"}
MAX_LOG_DATA_BYTES = 26

# Values the fake's app params start at: the paper's gains and approach, every value inside the
# core's ranges; durations shorter than the app's defaults so that trials against the fake are quick.
APP_PARAM_DEFAULTS: dict[str, float] = {
    "flipflap.strategy": 1, "flipflap.pitch": 30.0, "flipflap.thrust": 0.447,
    "flipflap.duration": 1.0, "flipflap.impactAcc": 3.0, "flipflap.armDelay": 0.1,
    "flipflap.kp": 0.1, "flipflap.kd": 1.5, "flipflap.pdFullScale": 2.0,
    "flipflap.flapMax": 0.8, "flipflap.thetaRef": 180.0, "flipflap.legAngle": 0.0,
    "flipflap.perchRate": 20.0, "flipflap.perchBand": 10.0, "flipflap.perchHold": 0.2,
    "flipflap.flipTimeout": 0.5, "flipflap.flapTimeout": 1.5, "flipflap.stuckTime": 0.1,
    "flipflap.clipTime": 0.1, "flipflap.flapArmRate": 20.0, "flipflap.go": 0,
}

# Fake time the app spends in each phase before the next [s].
PHASE_PLAN_S: tuple[tuple[str, float], ...] = (
    ("approach", 0.30), ("impact", 0.05), ("flip", 0.25), ("flap", 0.40),
)


@dataclass
class VehicleOptions:
    app: bool = True                      # the app's param and log groups are declared
    abort_in: str | None = None           # phase in which the app aborts
    abort_reason: str = "flip_timeout"
    never_finish: bool = False            # stay in flap forever (host timeout)
    silent_after_go_s: float | None = None  # stop answering this long after go=1 (link lost)
    start_phase: str = "idle"             # phase the app is in at power-on (e.g. left from a trial)
    ignore_go: bool = False               # the app does not react to go = 1
    boot_ms: int = 120_000                # vehicle uptime at start, for the 24-bit tick
    # Valid ranges: like the app, a write outside is put back to the last valid value a moment
    # later (its 100 Hz task checks writes), and the client is told (MISC_VALUE_UPDATED).
    refuse: dict[str, tuple[float, float]] = field(default_factory=dict)
    refuse_start: str | None = None       # on go = 1: print "start refused: <this>", reset go, stay idle
    initial: dict[str, float] = field(default_factory=dict)  # app params at power-on, over the defaults
    whole_set_check: bool = True          # the app's check of the whole set, else no check at all
    # The check after every single write, as if the app's 10 ms tick fell between any two: the
    # strictest timing the host cannot rule out (paramorder's claim: every prefix is valid).
    check_every_write: bool = False
    refuse_after_end: tuple[str, ...] = ()  # writes to these after an end are put back (a restore refused)
    log_create_error: int | None = None   # errno the vehicle answers every log-block create with
    log_ops_pool: int = 128               # variables in all blocks: log.c:91 LOG_MAX_OPS
    tick_jitter_ms: int = 0               # each log packet's stamp 0..this late (unmeasured: a bracket)
    # (phase, length [s]): from entering that phase nothing goes either way for `length`, while
    # the app flies on (a radio outage: out of range, a shadowed antenna)
    outage_on_phase: tuple[str, float] | None = None
    # On entering this phase the vehicle reboots: tick from 0, power-on params, no log blocks,
    # idle, and the boot banner on the console (system.c:126-127).
    reboot_on_phase: str | None = None
    end_hold_s: float = QUICK_END_HOLD_S  # after an end: go ignored, then the tumble check restored
    request_delay_s: float = 0.0          # each host packet handled this long after the previous one
    latency_s: float = 0.0                # every packet to the host leaves this late (transmit queue)
    log_loss: float = 0.0                 # probability that a log packet is dropped
    notify_loss: float = 0.0              # probability that a param notification is dropped
    console_cut: int | None = None        # console text cut after this many characters, newline lost
    stops_overwritten: int = 0            # stop setpoints lost (never seen by the app) before one holds
    go_zero_lost: bool = False            # the host's raw go = 0 never reaches the app: only stops end it
    latency_spike: tuple[float, float, float] | None = None  # (from, length, extra) after go [s]: log packets late
    slow_after_end: tuple[float, float] | None = None  # (length, extra) [s]: param replies late after an end
    log_gap: tuple[float, float] | None = None  # (from, length) after go [s]: no log packets, pings answered
    host_unheard: tuple[float, float] | None = None  # (from, length) after go [s]: no host packet arrives
    phase_scale: float = 1.0              # every phase of PHASE_PLAN_S lasts this many times longer
    decks: tuple[str, ...] = ()           # deck.<name> params that read 1 (attached)
    impair_after_first_write: bool = True  # latency, delay and losses only once the host writes a param
    seed: int = 1                         # (cflib's connect reads ~60 TOC entries one by one: keep it quick)
    motor_ctype: str = "UINT16"           # motor.m1..m4 log type (firmware releases differ)
    lifetime_s: float = 20.0
    port: int = 0                         # UDP port on 127.0.0.1; 0: a free one picked by the OS
    on_phase: Callable[[str], None] | None = None  # called (in the fake's thread) at each phase change


@dataclass
class _Block:
    variables: list[tuple[int, int]]  # (fetch type id, log TOC id)
    period_ms: int = 0
    running: bool = False
    next_due_s: float = 0.0
    offset_s: float = 0.0  # its own firmware timer's phase against the other blocks
    dropped: int = 0


class RehearsalVehicle:
    """Serve one Crazyflie on udp://127.0.0.1:<port> until close() or lifetime_s."""

    def __init__(self, options: VehicleOptions | None = None) -> None:
        self.opt = options or VehicleOptions()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", self.opt.port))  # loopback only, whatever the caller asks
        self.port = self.sock.getsockname()[1]
        self.uri = f"udp://127.0.0.1:{self.port}"
        self._client: tuple[str, int] | None = None
        self._stop = threading.Event()
        self._t0 = time.monotonic()
        self.lock = threading.Lock()
        # What the host did, in order: ("param_write", name, value), ("stop_setpoint",),
        # ("setpoint", thrust), ("log_start", id), ("log_stop", id), ("log_delete", id), ("mark", text)
        self.actions: list[tuple] = []
        self.log_packets_sent = 0     # reached the socket
        self.log_packets_dropped = 0  # lost on the way (log_loss, log_gap)
        self.log_packets_skipped = 0  # periods the fake itself fell behind on (a loaded test machine)
        self._rng = random.Random(self.opt.seed)
        self._outbox: list[tuple[float, int, bytes, bool]] = []  # (due, seq, datagram, is log data)
        self._inbox: list[tuple[float, int, bytes]] = []
        self._seq = 0
        self._inbox_free_s = 0.0
        self._next_app_tick_s = 0.0
        self._dirty = False
        self._stops_left = self.opt.stops_overwritten
        self._hl_holding = False
        self.takeoffs: list[tuple[float, float, bool]] = []  # (height, yaw, useCurrentYaw) of each takeoff
        self._impaired = not self.opt.impair_after_first_write
        self._last_host_s = 0.0

        self._param_toc: list[tuple[str, int]] = []  # (name, type id)
        self.params: dict[str, float] = {}
        if self.opt.app:
            for p in names.APP_PARAMS:
                self._param_toc.append((p.name, PARAM_TYPE_ID[p.ctype]))
                self.params[p.name] = self.opt.initial.get(p.name, APP_PARAM_DEFAULTS[p.name])
        # supervisor.tmblChckEn is PARAM_PERSISTENT, which the TOC marks extended (param.h).
        self._param_toc.append((names.TUMBLE_CHECK_PARAM, PARAM_TYPE_ID["UINT8"] | PARAM_EXTENDED_FLAG))
        self.params[names.TUMBLE_CHECK_PARAM] = 1
        for name, ctype, value in (
            ("stabilizer.estimator", "UINT8", 1),
            ("pm.lowVoltage", "FLOAT", 3.2),
            *((f"deck.{d}", "UINT8", int(d in self.opt.decks)) for d in POSITIONING_DECKS),
        ):
            self._param_toc.append((name, PARAM_TYPE_ID[ctype]))
            self.params[name] = value
        self.initial_params = dict(self.params)
        self._valid = {k: v for k, v in self.params.items() if k.startswith(names.APP_GROUP + ".")}

        self._log_toc: list[tuple[str, int]] = []
        logs = list(names.APP_LOGS) if self.opt.app else []
        logs += list(names.FIRMWARE_LOGS)
        for v in logs:
            ctype = self.opt.motor_ctype if v.name.startswith("motor.") else v.ctype
            self._log_toc.append((v.name, LOG_TYPE_ID[ctype]))
        self._blocks: dict[int, _Block] = {}

        self.phase = self.opt.start_phase
        self.abort_reason = "none"
        self._go_t_s: float | None = None
        self._phase_t_s = 0.0
        self.impact_tick = 0
        self._silent = False
        self._outage_until_s: float | None = None
        self._reboot_shift_ms = 0
        self._tumble_saved: float | None = None
        self._end_t_s: float | None = None

        self._thread = threading.Thread(target=self._serve, name="RehearsalVehicle", daemon=True)
        self._thread.start()

    # -- lifecycle ------------------------------------------------------------
    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    def serving(self) -> bool:
        return self._thread.is_alive()

    def __enter__(self) -> "RehearsalVehicle":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def mark(self, text: str) -> None:
        with self.lock:
            self.actions.append(("mark", text))

    def actions_copy(self) -> list[tuple]:
        with self.lock:
            return list(self.actions)

    def now_s(self) -> float:
        return time.monotonic() - self._t0

    def tick_ms(self, at_s: float | None = None) -> int:
        return (self.opt.boot_ms - self._reboot_shift_ms
                + int((self.now_s() if at_s is None else at_s) * 1000)) % (1 << 24)

    def _reboot(self) -> None:
        """A watchdog or brown-out reset: everything the firmware holds in RAM starts again."""
        with self.lock:
            self.actions.append(("reboot", self.phase))
        self._reboot_shift_ms = self.opt.boot_ms + int(self.now_s() * 1000)
        self.params.update(self.initial_params)
        self._valid = {k: v for k, v in self.params.items() if k in self._valid}
        self._blocks.clear()
        self.phase, self.abort_reason, self.impact_tick = "idle", "none", 0
        self._go_t_s = self._end_t_s = self._tumble_saved = None
        self.console("----------------------------\n")
        self.console("Crazyflie 2.0 is up and running!\n")

    # -- serving --------------------------------------------------------------
    def _serve(self) -> None:
        try:
            while not self._stop.is_set() and self.now_s() < self.opt.lifetime_s:
                timeout = min(self._stream_due(), self._flush_outbox(), self._handle_inbox())
                ready, _, _ = select.select([self.sock], [], [], timeout)
                if ready:
                    data, addr = self.sock.recvfrom(64)
                    if self._silent or not data or self._host_unheard():
                        continue
                    self._client = addr
                    self._last_host_s = self.now_s()
                    if self.opt.request_delay_s > 0 and self._impaired:
                        self._inbox_free_s = max(self.now_s(), self._inbox_free_s) + self.opt.request_delay_s
                        self._seq += 1
                        heapq.heappush(self._inbox, (self._inbox_free_s, self._seq, data))
                    else:
                        self._handle(data[0], data[1:])
                self._step_app()
        finally:
            self.sock.close()

    def _host_unheard(self) -> bool:
        """A stalled host or a lost uplink: nothing from the host arrives (log.c resets after 1 s of it)."""
        gap = self.opt.host_unheard
        return (gap is not None and self._go_t_s is not None
                and gap[0] <= self.now_s() - self._go_t_s < gap[0] + gap[1])

    def _handle_inbox(self) -> float:
        now = self.now_s()
        while self._inbox and self._inbox[0][0] <= now:
            _, _, data = heapq.heappop(self._inbox)
            if not self._silent:
                self._handle(data[0], data[1:])
        return 0.005 if not self._inbox else max(0.0, self._inbox[0][0] - now)

    def _flush_outbox(self) -> float:
        now = self.now_s()
        while self._outbox and self._outbox[0][0] <= now:
            _, _, datagram, is_log = heapq.heappop(self._outbox)
            if self._client is not None and not self._silent:
                self.sock.sendto(datagram, self._client)
                self.log_packets_sent += is_log
        return 0.005 if not self._outbox else max(0.0, self._outbox[0][0] - now)

    def _send(self, port: int, channel: int, payload: bytes, is_log: bool = False) -> None:
        if self._client is None or self._silent:
            return
        header = (port & 0x0F) << 4 | 3 << 2 | (channel & 0x03)
        datagram = bytes([header]) + payload
        extra = 0.0
        slow = self.opt.slow_after_end
        if (slow is not None and port == PORT_PARAM and self._end_t_s is not None
                and self.now_s() - self._end_t_s < slow[0]):
            extra = slow[1]
        if (self.opt.latency_s <= 0 or not self._impaired) and not self._outbox and extra == 0:
            self.sock.sendto(datagram, self._client)
            self.log_packets_sent += is_log
            return
        self._seq += 1
        latency = (self.opt.latency_s if self._impaired else 0.0) + extra
        heapq.heappush(self._outbox, (self.now_s() + latency, self._seq, datagram, is_log))

    def _handle(self, header: int, data: bytes) -> None:
        port, channel = header >> 4, header & 0x03
        if port == PORT_LINKCTRL:
            self._handle_linkctrl(channel, data)
        elif port == PORT_PLATFORM:
            if channel == 1 and data[:1] == b"\x00":  # VERSION_COMMAND, get protocol
                self._send(PORT_PLATFORM, 1, bytes([0, PROTOCOL_VERSION]))
            elif channel == 2:  # app channel: echo
                self._send(PORT_PLATFORM, 2, data)
        elif port == PORT_MEM:
            if channel == 0 and data[:1] == b"\x01":  # CMD_INFO_NBR: no memories
                self._send(PORT_MEM, 0, bytes([1, 0]))
        elif port == PORT_LOG:
            self._handle_log(channel, data)
        elif port == PORT_PARAM:
            self._handle_param(channel, data)
        elif port == PORT_COMMANDER_GENERIC:
            if channel == 0 and data[:1] == b"\x00":
                with self.lock:
                    self.actions.append(("stop_setpoint",))
                self._hl_holding = False  # a low-level setpoint ends the high-level planner's hold
                if self.phase in ("approach", "impact", "flip", "flap") and self._stops_left > 0:
                    self._stops_left -= 1  # lost on the link: the app never saw it
                else:
                    if self.phase in ("approach", "impact", "flip", "flap"):
                        with self.lock:
                            self.actions.append(("stopped_by_setpoint",))
                    self._stop_app()
        elif port == PORT_COMMANDER:
            if len(data) >= 14:
                with self.lock:
                    self.actions.append(("setpoint", struct.unpack("<H", data[12:14])[0]))
                self._hl_holding = False
        elif port == PORT_SETPOINT_HL and data:
            self._handle_high_level(data)

    def _handle_high_level(self, data: bytes) -> None:
        cmd = data[0]
        if cmd in (HL_TAKEOFF_2, HL_LAND_2) and len(data) >= 15:
            _group, height, yaw, use_current_yaw, duration = struct.unpack("<BffBf", data[1:15])
            with self.lock:
                if cmd == HL_TAKEOFF_2:
                    self.takeoffs.append((round(height, 3), yaw, bool(use_current_yaw)))
                self.actions.append(("hl_takeoff" if cmd == HL_TAKEOFF_2 else "hl_land", round(height, 3),
                                     round(duration, 3)))
            self._hl_holding = cmd == HL_TAKEOFF_2
        elif cmd == HL_STOP:
            with self.lock:
                self.actions.append(("hl_stop",))
            self._hl_holding = False

    @property
    def hovering(self) -> bool:
        """The high-level planner holds a hover that no low-level setpoint has ended."""
        return self._hl_holding

    def _handle_linkctrl(self, channel: int, data: bytes) -> None:
        if channel == 3:  # null packet / link probe
            self._send(PORT_LINKCTRL, 3, b"")
        elif channel == 0:  # echo (cflib's latency ping)
            self._send(PORT_LINKCTRL, 0, data)
        elif channel == 1:  # link service source
            self._send(PORT_LINKCTRL, 1, b"Bitcraze Crazyflie")

    # -- TOCs -------------------------------------------------------------------
    @staticmethod
    def _toc_crc(toc: list[tuple[str, int]]) -> int:
        crc = 0
        for name, t in toc:
            for b in name.encode() + bytes([t]):
                crc = (crc * 31 + b) & 0xFFFFFFFF
        return crc

    def _toc_reply(self, port: int, toc: list[tuple[str, int]], data: bytes) -> None:
        cmd = data[0]
        if cmd == CMD_TOC_INFO_V2:
            self._send(port, 0, struct.pack("<BHIBB", CMD_TOC_INFO_V2, len(toc), self._toc_crc(toc), 16, 128))
        elif cmd == CMD_TOC_ITEM_V2 and len(data) >= 3:
            ident = struct.unpack("<H", data[1:3])[0]
            if ident < len(toc):
                name, t = toc[ident]
                group, var = name.split(".")
                self._send(port, 0, struct.pack("<BHB", CMD_TOC_ITEM_V2, ident, t)
                           + group.encode() + b"\0" + var.encode() + b"\0")

    # -- params -----------------------------------------------------------------
    def _param_value_bytes(self, ident: int) -> bytes:
        name, t = self._param_toc[ident]
        value = self.params[name]
        t &= 0x0F
        return struct.pack(PARAM_TYPE_FMT[t], value if t == 0x06 else int(value))

    def _handle_param(self, channel: int, data: bytes) -> None:
        if channel == 0:
            self._toc_reply(PORT_PARAM, self._param_toc, data)
        elif channel == 1 and len(data) >= 2:  # read: reply id, status 0, value
            ident = struct.unpack("<H", data[:2])[0]
            if ident < len(self._param_toc):
                self._send(PORT_PARAM, 1, data[:2] + b"\x00" + self._param_value_bytes(ident))
        elif channel == 2 and len(data) >= 3:  # write: store, echo what was sent (as the firmware does)
            ident = struct.unpack("<H", data[:2])[0]
            if ident >= len(self._param_toc):
                return
            name, t = self._param_toc[ident]
            fmt = PARAM_TYPE_FMT[t & 0x0F]
            (value,) = struct.unpack(fmt, data[2:2 + struct.calcsize(fmt)])
            with self.lock:
                self.actions.append(("param_write", name, value))
            self._impaired = True
            before = self.params[name]
            self.params[name] = value
            self._send(PORT_PARAM, 2, data)
            if name == "flipflap.go" and not (self.opt.go_zero_lost and int(value) == 0):
                self._go_changed(int(value))
            elif name in self.opt.refuse_after_end and self._end_t_s is not None:
                self.console(f"param {name} locked after the maneuver, kept {before:g}\n")
                self._set_param_by_app(name, before)
            elif name.startswith(names.APP_GROUP + "."):
                self._dirty = True  # checked at the app's next tick (flipflapParamsTakeDirty)
                if self.opt.check_every_write and self.opt.app:
                    self._dirty = False
                    self._check_whole_set()
        elif channel == PARAM_MISC_CHANNEL and len(data) >= 3 and data[0] in (MISC_GET_EXTENDED_TYPE,
                                                                               MISC_GET_EXTENDED_TYPE_V2):
            ident = struct.unpack("<H", data[1:3])[0]
            extended = ident < len(self._param_toc) and self._param_toc[ident][1] & PARAM_EXTENDED_FLAG
            if data[0] == MISC_GET_EXTENDED_TYPE_V2:  # [cmd, id, status, type] / [cmd, id, ENOENT]
                tail = bytes([0, EXTENDED_PERSISTENT]) if extended else bytes([errno.ENOENT])
            else:
                tail = bytes([EXTENDED_PERSISTENT if extended else errno.ENOENT])
            self._send(PORT_PARAM, PARAM_MISC_CHANNEL, data[:3] + tail)

    def _set_param_by_app(self, name: str, value: float) -> None:
        """A paramSet from the firmware itself: stored, and the client notified (non-blocking: may be lost)."""
        self.params[name] = value
        if self._impaired and self.opt.notify_loss > 0 and self._rng.random() < self.opt.notify_loss:
            with self.lock:
                self.actions.append(("notify_dropped", name))
            return
        ident = [n for n, _ in self._param_toc].index(name)
        self._send(PORT_PARAM, PARAM_MISC_CHANNEL,
                   struct.pack("<BH", MISC_VALUE_UPDATED, ident) + self._param_value_bytes(ident))

    def console(self, text: str) -> None:
        with self.lock:
            self.actions.append(("console", text))
        if self.opt.console_cut is not None:
            text = text[:self.opt.console_cut]  # consolePutchar drops while a send is pending
        raw = text.encode()
        for i in range(0, len(raw), 30):
            self._send(PORT_CONSOLE, 0, raw[i:i + 30])

    def _check_whole_set(self) -> None:
        """The app's flipflapParamsCheck: the core checks the whole set; refused, every changed field goes back."""
        from sim_harness.core.binding import CoreParams, config_from_params

        from host_tools.errors import UsageError

        current = {k: self.params[k] for k in self._valid}
        fields = {p.name: p.field for p in names.APP_PARAMS if p.field}
        kw = {fields[k]: v for k, v in current.items() if k in fields}
        kw["strategy"] = names.STRATEGIES[int(kw["strategy"])] if 0 <= int(kw["strategy"]) < 2 else "?"
        out = [n for n, (lo, hi) in self.opt.refuse.items() if not lo <= current[n] <= hi]
        ok = not out
        try:
            config_from_params(CoreParams(**kw))
        except (UsageError, ValueError, KeyError):
            ok = False
        if ok:
            self._valid = current
            return
        # flipflap_params.c:170 and :174, the two lines the app prints on a refusal
        if out:
            self.console(f"{out[0]} = {current[out[0]]:.3f} refused (range {self.opt.refuse[out[0]][0]:g}.."
                         f"{self.opt.refuse[out[0]][1]:g}: outside the core's range), kept {self._valid[out[0]]:.3f}\n")
        else:
            self.console("params refused (a rule across fields), kept the last valid set\n")
        for name, value in self._valid.items():
            if current[name] != value:
                self._set_param_by_app(name, value)

    # -- logging ----------------------------------------------------------------
    def _handle_log(self, channel: int, data: bytes) -> None:
        if channel == 0:
            self._toc_reply(PORT_LOG, self._log_toc, data)
            return
        if channel != 1 or not data:
            return
        cmd = data[0]
        if cmd == LOG_RESET:
            self._blocks.clear()
            self._send(PORT_LOG, 1, bytes([LOG_RESET, 0, 0]))
            return
        if len(data) < 2:
            return
        bid = data[1]
        if cmd in (LOG_CREATE_V2, LOG_APPEND_V2):
            err = self._block_add(bid, data[2:], create=cmd == LOG_CREATE_V2)
            self._send(PORT_LOG, 1, bytes([cmd, bid, err]))
        elif cmd == LOG_START and len(data) >= 3:
            block = self._blocks.get(bid)
            if block is None:
                self._send(PORT_LOG, 1, bytes([cmd, bid, errno.ENOENT]))
                return
            block.period_ms = data[2] * 10
            block.running = True
            # Each block is its own firmware timer, started when asked: a few ms apart from the others.
            block.offset_s = (bid * 0.0037) % (block.period_ms / 1000.0)
            block.next_due_s = self.now_s() + block.offset_s
            with self.lock:
                self.actions.append(("log_start", bid))
            self._send(PORT_LOG, 1, bytes([cmd, bid, 0]))
        elif cmd == LOG_STOP:
            block = self._blocks.get(bid)
            if block is not None:
                block.running = False
            with self.lock:
                self.actions.append(("log_stop", bid))
            self._send(PORT_LOG, 1, bytes([cmd, bid, 0 if block else errno.ENOENT]))
        elif cmd == LOG_DELETE:
            found = self._blocks.pop(bid, None)
            with self.lock:
                self.actions.append(("log_delete", bid))
            self._send(PORT_LOG, 1, bytes([cmd, bid, 0 if found else errno.ENOENT]))

    def _block_add(self, bid: int, items: bytes, create: bool) -> int:
        """log.c logCreateBlockV2 / logAppendBlockV2 (crazyflie-firmware 2a18fc29): a create claims
        the id first (log.c:376), then appends variable by variable (log.c:415-458); an error on
        the way (E2BIG :423, ENOMEM when the ops pool is spent :430, ENOENT :439) returns with the
        block kept half-filled, and a create of that id again answers EEXIST (:368), which cflib
        takes for success (cflib log.py: error_status == EEXIST starts the block)."""
        if create and bid in self._blocks:
            return errno.EEXIST
        if create and self.opt.log_create_error is not None:
            return self.opt.log_create_error  # before the id is claimed (:374, no free block)
        if not create and bid not in self._blocks:
            return errno.ENOENT
        block = self._blocks.setdefault(bid, _Block([]))
        for i in range(0, len(items) - 2, 3):
            type_byte = items[i]
            ident = struct.unpack("<H", items[i + 1:i + 3])[0]
            fetch = type_byte & 0x0F
            size = sum(struct.calcsize(LOG_TYPE_FMT[t]) for t, _ in block.variables)
            if size + struct.calcsize(LOG_TYPE_FMT[fetch]) > MAX_LOG_DATA_BYTES:
                return errno.E2BIG
            if self._ops_used() >= self.opt.log_ops_pool:
                return errno.ENOMEM
            if ident >= len(self._log_toc):
                return errno.ENOENT
            block.variables.append((fetch, ident))
        return 0

    def _ops_used(self) -> int:
        return sum(len(b.variables) for b in self._blocks.values())

    def _stream_due(self) -> float:
        """Send every block packet that is due; return the wait until the next one."""
        now = self.now_s()
        wait = 0.005
        if self._silent:
            return wait
        if self._blocks and now - self._last_host_s > HOST_SILENCE_RESET_S:
            self._blocks.clear()  # log.c: !crtpIsConnected() -> logReset()
        for bid, block in list(self._blocks.items()):
            if not block.running or block.period_ms <= 0:
                continue
            if now >= block.next_due_s:
                self._send_block(bid, block)
                block.next_due_s += block.period_ms / 1000.0
                if block.next_due_s < now:  # fell behind (a loaded host): skip whole periods rather than burst
                    period_s = block.period_ms / 1000.0
                    skip = math.ceil((now - block.next_due_s) / period_s)
                    self.log_packets_skipped += skip
                    block.next_due_s += skip * period_s
            wait = min(wait, max(0.0, block.next_due_s - now))
        return wait

    def _send_block(self, bid: int, block: _Block) -> None:
        values = self._log_values()
        tick = self.tick_ms(block.next_due_s)  # the block timer's tick, not when this thread got to it
        if self.opt.tick_jitter_ms:
            # log.c:568 stamps the packet when the log task runs the block, after its timer fired,
            # at a priority below the stabilizer's: up to tick_jitter_ms later.
            tick = (tick + self._rng.randint(0, self.opt.tick_jitter_ms)) % (1 << 24)
        payload = bytes([bid, tick & 0xFF, (tick >> 8) & 0xFF, (tick >> 16) & 0xFF])
        for t, ident in block.variables:
            name = self._log_toc[ident][0]
            v = values.get(name, 0.0)
            fmt = LOG_TYPE_FMT[t]
            payload += struct.pack(fmt, v if fmt in ("<f", "<e") else int(v))
        gap = self.opt.log_gap
        in_gap = (gap is not None and self._go_t_s is not None
                  and gap[0] <= self.now_s() - self._go_t_s < gap[0] + gap[1])
        if in_gap or (self._impaired and self.opt.log_loss > 0 and self._rng.random() < self.opt.log_loss):
            self.log_packets_dropped += 1
            # log.c: a packet crtpSendPacket could not queue; every 100th is told on the console
            block.dropped += 1
            if block.dropped % 100 == 1:
                self.console(f"LOG: WARNING: LOG packets drop detected ({block.dropped} packets lost)\n")
            return
        spike = self.opt.latency_spike
        if (spike is not None and self._go_t_s is not None
                and spike[0] <= self.now_s() - self._go_t_s < spike[0] + spike[1]):
            self._seq += 1
            datagram = bytes([(PORT_LOG << 4) | 3 << 2 | 2]) + payload
            heapq.heappush(self._outbox, (self.now_s() + self.opt.latency_s + spike[2], self._seq, datagram, True))
            return
        self._send(PORT_LOG, 2, payload, is_log=True)

    # -- the simulated app --------------------------------------------------------
    def _go_changed(self, go: int) -> None:
        if self.opt.ignore_go:
            return
        if go == 1 and self.opt.refuse_start is not None:
            self.console(f"start refused: {self.opt.refuse_start}\n")
            self._set_param_by_app("flipflap.go", 0)
            return
        if go == 1 and self._end_t_s is not None and self.now_s() - self._end_t_s < self.opt.end_hold_s:
            self.console("go ignored: the previous maneuver is still ending\n")
            self._set_param_by_app("flipflap.go", 0)
            return
        if go == 1 and self.phase in ("idle", "perched", "abort"):
            self._tumble_saved = self.params[names.TUMBLE_CHECK_PARAM]
            self._set_param_by_app(names.TUMBLE_CHECK_PARAM, 0)
            self._end_t_s = None
            self._go_t_s = self.now_s()
            self.abort_reason = "none"
            self.impact_tick = 0
            self._hl_holding = False  # the app disables the high-level planner at its start
            self._set_phase("approach")
        elif go == 0:
            self._stop_app()

    def _stop_app(self) -> None:
        if self.phase in ("approach", "impact", "flip", "flap"):
            self.abort_reason = "stop"
            self._set_phase("abort")

    def _set_phase(self, phase: str) -> None:
        self.phase = phase
        self._phase_t_s = self.now_s()
        if phase == self.opt.reboot_on_phase:
            self._reboot()
            return
        outage = self.opt.outage_on_phase
        if outage is not None and outage[0] == phase and not self._silent:
            with self.lock:
                self.actions.append(("outage", phase))
            self._outage_until_s = self.now_s() + outage[1]
            self._silent = True
        if phase in ("perched", "abort"):
            self._end_t_s = self.now_s()
            self._set_param_by_app("flipflap.go", 0)
        if phase == "impact":
            self.impact_tick = int((self.now_s() - (self._go_t_s or 0.0)) * 100)
        if self.opt.on_phase is not None:
            self.opt.on_phase(phase)

    def _step_app(self) -> None:
        now = self.now_s()
        if self._outage_until_s is not None and now >= self._outage_until_s:
            self._outage_until_s = None
            self._silent = False
            with self.lock:
                self.actions.append(("outage_end", self.phase))
        if now >= self._next_app_tick_s:
            self._next_app_tick_s = now + APP_TICK_S
            if self._dirty and self.opt.app:
                self._dirty = False
                if self.opt.whole_set_check:
                    self._check_whole_set()
        if self._end_t_s is not None and self._tumble_saved is not None and now - self._end_t_s >= self.opt.end_hold_s:
            self._set_param_by_app(names.TUMBLE_CHECK_PARAM, self._tumble_saved)
            self._tumble_saved = None
        if self._go_t_s is None:
            return
        if (self.opt.silent_after_go_s is not None and not self._silent
                and now - self._go_t_s >= self.opt.silent_after_go_s):
            self._silent = True
        plan = {p: s * self.opt.phase_scale for p, s in PHASE_PLAN_S}
        if self.phase not in plan:
            return
        if self.phase == self.opt.abort_in:
            self.abort_reason = self.opt.abort_reason
            self._set_phase("abort")
            return
        if now - self._phase_t_s < plan[self.phase]:
            return
        order = [p for p, _ in PHASE_PLAN_S] + ["perched"]
        nxt = order[order.index(self.phase) + 1]
        if self.phase == "flap" and self.opt.never_finish:
            return
        if nxt == "flap" and int(self.params["flipflap.strategy"]) == 0:
            nxt = "perched"  # "flip" strategy: no flap phase
        self._set_phase(nxt)

    def _log_values(self) -> dict[str, float]:
        """A plausible state for the current phase (deterministic in fake time)."""
        t = self.now_s() - self._phase_t_s
        p = self.params
        phase = self.phase
        pitch = 0.0
        acc = [0.0, 0.0, 1.0]
        gyro_y = 0.0
        motors = [0, 0, 0, 0]
        flap = 0.0
        if phase == "approach":
            pitch = -float(p.get("flipflap.pitch", 30.0))
            # thrust [N] -> a raw command, roughly (the app inverts Foerster's map; 0.6387 N is full)
            motors = [int(65535 * min(1.0, float(p.get("flipflap.thrust", 0.0)) / 0.6387))] * 4
        elif phase == "impact":
            acc = [-8.0, 0.0, 1.0]
        elif phase == "flip":
            pitch = -30.0 + 600.0 * t
            gyro_y = -600.0
        elif phase == "flap":
            pitch = 120.0 + 10.0 * math.exp(-5.0 * t) * math.cos(20.0 * t)
            gyro_y = 50.0 * math.exp(-5.0 * t)
            flap = float(p.get("flipflap.flapMax", 0.8)) * math.exp(-5.0 * t)
            motors = [0, int(flap * 65535), int(flap * 65535), 0]
        elif phase == "perched":
            pitch = 120.0
        theta = 90.0 + pitch - float(p.get("flipflap.legAngle", 0.0))
        values = {
            "flipflap.phase": names.PHASE_ID[phase],
            "flipflap.abort": names.ABORT_REASONS.index(self.abort_reason),
            "flipflap.theta": theta,
            "flipflap.thetaRate": -gyro_y,
            "flipflap.pitch": pitch,
            "flipflap.flapThrust": flap,
            "flipflap.detect": abs(acc[0]),
            "flipflap.pTerm": 0.0,
            "flipflap.dTerm": 0.0,
            "flipflap.impactTick": self.impact_tick,
            "acc.x": acc[0], "acc.y": acc[1], "acc.z": acc[2],
            "gyro.x": 0.0, "gyro.y": gyro_y, "gyro.z": 0.0,
            "stateEstimate.roll": 0.0,
            "stateEstimate.pitch": max(-90.0, min(90.0, pitch)),
            "stateEstimate.yaw": 0.0,
            "pm.vbat": 3.9,
        }
        for i, m in enumerate(motors):
            values[f"motor.m{i + 1}"] = m
        return values
