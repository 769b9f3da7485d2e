"""The radio link to a Crazyflie: connect with bounded waits, read and write params.

Built on stock cflib. The link is opened with our own timeout rather than
`SyncCrazyflie.open_link`, which waits without a bound (over udp:// nothing
ever reports a missing vehicle). Param writes and reads wait for the
vehicle's answer and compare what it holds with what was written.
"""

from __future__ import annotations

import logging
import math
import struct
import threading
import time
from typing import Any

from host_tools.errors import UsageError

DEFAULT_URI = "radio://0/80/2M/E7E7E7E7E7"
_PARAM_WRITE_CHANNEL = 2
_PARAM_PORT = 2
_FLOAT_CTYPES = ("float", "double", "FP16")
CONNECT_CAP_FACTOR = 20  # connect's longest wait in all, in units of its no-answer timeout


class LinkError(Exception):
    """The vehicle could not be reached, or stopped answering."""


class RadioLink:
    """One cflib Crazyflie connection with bounded waits."""

    def __init__(self, cf: Any, uri: str) -> None:
        self.cf = cf
        self.uri = uri
        self.lost = threading.Event()
        self.lost_reason = ""
        self._console_lock = threading.Lock()
        self._console_partial = ""
        self._console_lines: list[str] = []
        # The link's own signs of life: any packet from the vehicle (cflib pings it every 0.1 s and
        # the firmware echoes), and cflib's round-trip latency (p95 of those pings).
        self.last_packet_s = time.monotonic()
        self.latency_ms: float | None = None
        self.max_latency_ms: float | None = None
        cf.connection_lost.add_callback(self._on_lost)
        cf.console.receivedChar.add_callback(self._on_console)
        cf.packet_received.add_callback(self._on_packet)
        latency = getattr(getattr(cf, "link_statistics", None), "latency", None)
        if latency is not None:
            latency.latency_updated.add_callback(self._on_latency)

    @staticmethod
    def connect(uri: str, timeout_s: float, toc_cache: str | None = None) -> "RadioLink":
        # cflib is imported only when the radio is used: the tests drive a fake in its place.
        import cflib.crtp
        from cflib.crazyflie import Crazyflie

        # cflib reports through the root logger's last-resort handler, with
        # tracebacks (no dongle, TOC cache); our own one-line errors say it.
        logging.getLogger("cflib").setLevel(logging.CRITICAL)
        cflib.crtp.init_drivers()
        cf = Crazyflie(rw_cache=toc_cache)
        done = threading.Event()
        failure: list[str] = []
        cf.fully_connected.add_callback(lambda _uri: done.set())

        def failed(_uri: str, msg: str) -> None:
            failure.append(msg.strip().splitlines()[0] if msg.strip() else "connection failed")
            done.set()

        cf.connection_failed.add_callback(failed)
        cf.connection_lost.add_callback(failed)
        # cflib fetches each TOC entry and param value with a round trip of its own: the firmware's
        # hundreds of entries over a 200 ms link take minutes, a fixed bound cannot fit every link.
        # So the wait is one of progress: every packet from the vehicle restarts it, and only
        # `timeout_s` without any answer (or CONNECT_CAP_FACTOR times it in all) fails.
        heard = [time.monotonic()]
        on_packet = lambda _pk: heard.__setitem__(0, time.monotonic())  # noqa: E731
        cf.packet_received.add_callback(on_packet)
        start = time.monotonic()
        try:
            cf.open_link(uri)
            while not done.wait(0.05):
                now = time.monotonic()
                if now - heard[0] > timeout_s:
                    raise LinkError(f"{uri}: no answer for {timeout_s:g} s while connecting "
                                    f"(vehicle on, radio and URI right?)")
                if now - start > CONNECT_CAP_FACTOR * timeout_s:
                    raise LinkError(f"{uri}: the TOCs and param values did not arrive within "
                                    f"{CONNECT_CAP_FACTOR * timeout_s:g} s ({CONNECT_CAP_FACTOR} x --connect-timeout; "
                                    f"a --toc-cache folder makes later connects quick)")
            if failure:
                raise LinkError(f"{uri}: {failure[0]}")
        except BaseException:
            cf.close_link()
            raise
        finally:
            cf.packet_received.remove_callback(on_packet)
        cf.connection_failed.remove_callback(failed)
        cf.connection_lost.remove_callback(failed)
        return RadioLink(cf, uri)

    def _on_lost(self, _uri: str, msg: str) -> None:
        self.lost_reason = msg.strip().splitlines()[0] if msg.strip() else "link lost"
        self.lost.set()

    def _on_packet(self, _pk: Any) -> None:
        self.last_packet_s = time.monotonic()

    def _on_latency(self, ms: float) -> None:
        self.latency_ms = float(ms)
        self.max_latency_ms = max(self.max_latency_ms or 0.0, float(ms))

    def quiet_s(self) -> float:
        """Seconds since the vehicle last sent anything at all."""
        return time.monotonic() - self.last_packet_s

    def _on_console(self, text: str) -> None:
        with self._console_lock:
            parts = (self._console_partial + text).split("\n")
            self._console_partial = parts.pop()
            self._console_lines.extend(p.rstrip("\r") for p in parts if p.strip())

    def take_console_lines(self) -> list[str]:
        """Complete lines the firmware printed (DEBUG_PRINT) since the last call."""
        with self._console_lock:
            lines, self._console_lines = self._console_lines, []
            return lines

    def console_partial(self) -> str:
        """Text after the last newline: the console drops characters, a line can arrive cut, unended."""
        with self._console_lock:
            return self._console_partial

    def close(self) -> None:
        self.cf.close_link()

    # -- TOC ------------------------------------------------------------------------------------
    def param_groups(self) -> list[str]:
        return sorted(self.cf.param.toc.toc)

    def param_ctype(self, name: str) -> str | None:
        el = self.cf.param.toc.get_element_by_complete_name(name)
        return None if el is None else el.ctype

    def log_ctype(self, name: str) -> str | None:
        el = self.cf.log.toc.get_element_by_complete_name(name)
        return None if el is None else el.ctype

    def send_raw_param(self, name: str, value: float) -> None:
        """Write a param at once, around cflib's param queue (for stopping)."""
        from cflib.crtp.crtpstack import CRTPPacket  # only with the radio (see connect)

        el = self.cf.param.toc.get_element_by_complete_name(name)
        if el is None or self.cf.link is None:
            return
        pk = CRTPPacket()
        pk.set_header(_PARAM_PORT, _PARAM_WRITE_CHANNEL)
        number = float(value) if el.ctype in _FLOAT_CTYPES else int(value)
        ident = struct.pack("<H" if self.cf.platform.get_protocol_version() >= 4 else "<B", el.ident)
        pk.data = ident + struct.pack(el.pytype, number)
        self.cf.send_packet(pk)


class ParamAccess:
    """Param writes and reads that wait for the vehicle's answer, with a timeout."""

    def __init__(self, link: RadioLink, timeout_s: float) -> None:
        self._link = link
        self._timeout_s = timeout_s
        self._cond = threading.Condition()
        self._generation: dict[str, int] = {}
        self._value: dict[str, str] = {}
        link.cf.param.add_update_callback(cb=self._updated)

    def _updated(self, name: str, value: str) -> None:
        with self._cond:
            self._generation[name] = self._generation.get(name, 0) + 1
            self._value[name] = value
            self._cond.notify_all()

    def _wait_newer(self, name: str, gen: int, what: str, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while self._generation.get(name, 0) <= gen:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise LinkError(f"{self._link.uri}: no answer to the {what} of {name} within {timeout_s:g} s")
                self._cond.wait(left)
            return self._value[name]

    def read(self, name: str, timeout_s: float | None = None) -> str:
        with self._cond:
            gen = self._generation.get(name, 0)
        try:
            self._link.cf.param.request_param_update(name)
        except Exception as exc:  # cflib drops its param machinery when the link goes
            raise LinkError(f"{self._link.uri}: cannot read {name}: {exc}") from None
        return self._wait_newer(name, gen, "read", self._timeout_s if timeout_s is None else timeout_s)

    def write(self, name: str, value: float) -> None:
        with self._cond:
            gen = self._generation.get(name, 0)
        try:
            self._link.cf.param.set_value(name, value)
        except Exception as exc:
            raise LinkError(f"{self._link.uri}: cannot write {name}: {exc}") from None
        self._wait_newer(name, gen, "write", self._timeout_s)

    def verify(self, name: str, value: float) -> str:
        """Read back what the vehicle holds; UsageError when it is not `value`."""
        got = self.read(name)
        if not same_value(value, got, self._link.param_ctype(name) or "float"):
            raise UsageError(f"param {name}: wrote {value:g}, the vehicle holds {_shown(got)} (out of the app's range?)")
        return got

    def write_verified(self, name: str, value: float, settle_s: float = 0.0) -> str:
        """Write, give the app `settle_s` to put a refused value back, then verify."""
        self.write(name, value)
        if settle_s > 0:
            time.sleep(settle_s)
        return self.verify(name, value)


def _shown(got: str) -> str:
    """A read-back as a person reads it: a float32 param's 0.44699999690055847 is 0.447."""
    try:
        return f"{float(got):.6g}"
    except ValueError:
        return got


def same_value(wanted: float, got: str, ctype: str) -> bool:
    """A param's read-back (cflib gives strings) equals what was written, as the vehicle stores it."""
    try:
        g = float(got)
    except ValueError:
        return False
    if ctype in _FLOAT_CTYPES:
        w32 = struct.unpack("<f", struct.pack("<f", float(wanted)))[0]
        return math.isclose(g, w32, rel_tol=1e-6, abs_tol=1e-9)
    return float(wanted).is_integer() and int(wanted) == int(g)
