"""A simulated trial written the way cfclient users log a flight: two CSV blocks at 100 Hz.

The 26-byte block limit takes four floats per block: acc.x/y/z + gyro.y in one; the other holds
stateEstimate.pitch and the four motor commands (uint16 in the firmware, 2 bytes each). cfclient
samples each block at its own 10 ms tick (the latest value, no averaging), stamps it in integer ms
since power-on, and writes one `<block>-<start time>.csv` per block into the session's folder.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from host_tools.logs.cfcsv import block_csv_text
from host_tools.logs.flightlog import FlightLog

IMU_BLOCK = ("acc.x", "acc.y", "acc.z", "gyro.y")
STATE_BLOCK = ("stateEstimate.pitch", "motor.m1", "motor.m2", "motor.m3", "motor.m4")
SESSION = "20261224T10-00-00"
#: The vehicle was powered on before the client connected: cfclient's timestamps start there.
POWER_ON_MS = 48_211
#: The second block's ticks fall between the first's (the firmware runs blocks on separate timers).
STATE_OFFSET_MS = 4


def _held(log: FlightLog, name: str, t_s: np.ndarray) -> np.ndarray:
    tt, x = log.signal(name)
    i = np.clip(np.searchsorted(tt, t_s, side="right") - 1, 0, tt.size - 1)
    return x[i]


def write_cfclient_session(log: FlightLog, folder: Path, period_ms: int = 10, position: bool = False,
                           start: str = SESSION, later_ms: int = 0) -> tuple[Path, ...]:
    """(imu file, state file[, position file]) written into `folder`/<session>/; times on cfclient's ms
    clock. position: a third block with stateEstimate.x, the simulated CoM's distance along the wall's
    normal (what a positioning deck's estimate would log, here without its noise). start, later_ms: the
    files' start-time suffix and how long after power-on plus the first start it began (a second start
    in the same session, as when logging is stopped and started again)."""
    session = folder / SESSION
    session.mkdir(parents=True, exist_ok=True)
    t0, t1 = log.time_span_s()
    out = []
    blocks = [("imu", IMU_BLOCK, 0), ("state", STATE_BLOCK, STATE_OFFSET_MS)]
    if position:
        blocks.append(("pos", ("stateEstimate.x",), 2 * STATE_OFFSET_MS))
    for block, names, offset_ms in blocks:
        ticks_ms = np.arange(int(t0 * 1000) + offset_ms, int(t1 * 1000), period_ms)
        t_s = ticks_ms / 1000.0
        cols = [_held(log, "sim.x" if n == "stateEstimate.x" else n, t_s) for n in names]
        path = session / f"{block}-{start}.csv"
        path.write_text(block_csv_text(names, t_s + (POWER_ON_MS + later_ms) / 1000.0, cols))
        out.append(path)
    return tuple(out)
