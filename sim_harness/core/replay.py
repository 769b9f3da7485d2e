"""Replay a flight log's IMU through the C core as the firmware would: would this flight have triggered?

The firmware steps the core on every 10th IMU sample (the stabilizer's 100 Hz tick is paced by
the IMU, so a tick is 10 samples, not 10 ms) with the filtered acc/gyro of that sample and the
real time since the previous tick. A replay does the same on the logged filtered samples
(`acc.*`, `gyro.*`; `stateEstimate.roll/pitch` when logged, else level), with the approach armed
over the whole log: START on the first tick, no arm delay, the longest approach (60 s), and a
new START on the tick after every ending (a detection, a fault, a time-out). Each detection is
the time of an impact tick; the peak statistic is the largest detector signal over the armed
ticks (the deceleration along body x, g), so threshold / peak is the margin the flight kept.
A second pass flies the cut watch as the firmware does (ffCoreWatch on every logged sample, the
core on every 10th): its peak is the largest statistic of any 1 kHz sample while armed, its
margin the 1 kHz false-cut margin, its detections the samples the watch would have cut on.

    from sim_harness.core.replay import replay_log
    r = replay_log(read_log("log30"), until_s=66.9)
    r.detections_s, r.peak_statistic_g, r.threshold_g, r.armed_s
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from host_tools.errors import LogFormatError
from host_tools.logs.flightlog import FlightLog
from host_tools.names import PHASES
from sim_harness.core.binding import Core, CoreParams

IMU_SAMPLES_PER_TICK = 10  # the stabilizer runs the 100 Hz tick on every 10th 1 kHz IMU sample
ACC = ("acc.x", "acc.y", "acc.z")
GYRO = ("gyro.x", "gyro.y", "gyro.z")
_APPROACH = PHASES.index("approach")
_IMPACT = PHASES.index("impact")
_TERMINAL = (PHASES.index("perched"), PHASES.index("abort"))


@dataclass(frozen=True)
class ReplayResult:
    detections_s: tuple[float, ...]  # impact ticks, log time [s]
    peak_statistic_g: float  # largest detector signal over the armed ticks
    peak_t_s: float  # when it came
    threshold_g: float
    armed_s: float  # time spent armed (in the approach)
    aborts: tuple[tuple[float, str], ...]  # (t_s, reason) of every other ending (faults)
    ticks: int
    watch_detections_s: tuple[float, ...] = ()  # the samples the cut watch cut on, log time [s]
    watch_peak_statistic_g: float = 0.0  # largest statistic of any armed 1 kHz sample
    watch_peak_t_s: float = float("nan")
    unlogged: tuple[str, ...] = ()  # gyro channels the log lacks: the stuck check is off for them

    @property
    def watch_margin(self) -> float:
        """threshold / the watch's peak: the 1 kHz false-cut margin."""
        p = self.watch_peak_statistic_g
        return self.threshold_g / p if p > 0 else float("inf")

    @property
    def margin(self) -> float:
        """threshold / peak: how many times the largest signal the threshold sat above it."""
        return self.threshold_g / self.peak_statistic_g if self.peak_statistic_g > 0 else float("inf")

    def to_json(self) -> dict:
        return {
            "detections": [{"t_s": t} for t in self.detections_s],
            "peak_statistic_g": self.peak_statistic_g, "peak_t_s": self.peak_t_s,
            "threshold_g": self.threshold_g, "margin": self.margin, "armed_s": self.armed_s,
            "aborts": [{"t_s": t, "reason": r} for t, r in self.aborts], "ticks": self.ticks,
            "watch": {"detections": [{"t_s": t} for t in self.watch_detections_s],
                      "peak_statistic_g": self.watch_peak_statistic_g, "peak_t_s": self.watch_peak_t_s,
                      "margin": self.watch_margin},
            "stuck_check_off_for": list(self.unlogged),
        }


def replay_params(impact_acc_g: float | None = None, sensor: str = "mpu9250") -> CoreParams:
    """That sensor's defaults (clip levels, threshold), armed for as long as the core allows."""
    p = CoreParams.for_sensor(sensor, armDelay_s=0.0, approachDuration_s=60.0)
    return p if impact_acc_g is None else dataclasses.replace(p, impactAcc_g=impact_acc_g)


#: What a replay cannot do without: the detector's acc and the flip's rate (the 26-byte block
#: limit makes acc.x/y/z + gyro.y a common cfclient block).
NEEDED = ACC + ("gyro.y",)
#: A channel that was not logged is fed this alternation [deg/s] (2 LSB of the core's Q16.16):
#: never "unchanged", so the core's stuck-sensor check is off for it, and far below any rate that
#: moves the detector or the phase machine.
_UNLOGGED_DITHER_DPS = 2.0 / 65536.0


def _ticks(t_acc: np.ndarray) -> np.ndarray:
    """Indices of the samples the firmware would step the core on: every 10th of a 1 kHz IMU log,
    every sample of a 100 Hz one (cfclient's fastest block), by the log's median sample period."""
    dt = float(np.median(np.diff(t_acc))) if len(t_acc) > 1 else 0.001
    step = max(1, int(round(0.01 / dt))) if dt > 0 else IMU_SAMPLES_PER_TICK
    return np.arange(step - 1, len(t_acc), step)


def _imu_ticks(log: FlightLog, source: str,
               every: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
    """(t_s, acc (n, 3), gyro (n, 3), unlogged gyro channels) on the core's 100 Hz ticks (on every
    sample with every=1, the cut watch's path)."""
    missing = [n for n in NEEDED if not log.has(n)]
    if missing:
        raise LogFormatError(source, None, f"no IMU signals to replay (missing {', '.join(missing)}): replay needs "
                                           f"{', '.join(NEEDED)} (gyro.x and gyro.z when logged)")
    t_acc, _ = log.signal(ACC[0])
    idx = _ticks(t_acc) if every is None else np.arange(every - 1, len(t_acc), every)
    if len(idx) < 1:
        raise LogFormatError(source, None, f"only {len(t_acc)} accelerometer samples, fewer than one 100 Hz tick")
    t = t_acc[idx]
    acc = np.column_stack([log.signal(n)[1][idx] for n in ACC])
    unlogged = tuple(n for n in GYRO if not log.has(n))
    dither = _UNLOGGED_DITHER_DPS * (np.arange(len(t)) % 2)
    cols = []
    for n in GYRO:
        if n in unlogged:
            cols.append(dither)
            continue
        t_gyro, v = log.signal(n)
        # the latest gyro sample at or before each tick (the firmware reads both from one IMU read)
        gi = np.clip(np.searchsorted(t_gyro, t, side="right") - 1, 0, len(t_gyro) - 1)
        cols.append(v[gi])
    return t, acc, np.column_stack(cols), unlogged


def _attitude(log: FlightLog, t: np.ndarray, name: str) -> np.ndarray:
    if not log.has(name):
        return np.zeros(len(t))
    ts, v = log.signal(name)
    return np.interp(t, ts, v)


def replay_log(log: FlightLog, impact_acc_g: float | None = None, until_s: float | None = None,
               source: str = "log", sensor: str = "mpu9250") -> ReplayResult:
    """Run the log through the core; until_s: stop that long after the log's first IMU tick; sensor:
    the IMU that flew it (host_tools.names.SENSORS), for its clip levels and default threshold."""
    params = replay_params(impact_acc_g, sensor)
    core = Core(params)
    t, acc, gyro, unlogged = _imu_ticks(log, source)
    if until_s is not None:
        keep = (t - t[0]) <= until_s
        t, acc, gyro = t[keep], acc[keep], gyro[keep]
    roll = _attitude(log, t, "stateEstimate.roll")
    pitch = _attitude(log, t, "stateEstimate.pitch")
    dt_us = np.diff(t, prepend=t[0] - 0.01) * 1e6
    detections: list[float] = []
    aborts: list[tuple[float, str]] = []
    peak, peak_t, armed_ticks_s = -np.inf, float("nan"), 0.0
    restart = True
    for i in range(len(t)):
        cmd = "start" if restart else "none"
        restart = False
        out = core.step(acc[i], gyro[i], roll[i], pitch[i], i + 1, cmd, dt_us=int(round(dt_us[i])))
        phase = PHASES.index(out.phase)
        if phase in (_APPROACH, _IMPACT):
            armed_ticks_s += dt_us[i] * 1e-6
            if out.detect_g > peak:
                peak, peak_t = out.detect_g, float(t[i])
        if phase == _IMPACT:
            detections.append(float(t[i]))
            core.reset()
            restart = True
        elif phase in _TERMINAL:
            aborts.append((float(t[i]), out.abort_reason))
            core.reset()
            restart = True
    w_det, w_peak, w_peak_t = _replay_watched(log, params, until_s, source)
    return ReplayResult(tuple(detections), float(max(peak, 0.0)), peak_t, params.impactAcc_g,
                        armed_ticks_s, tuple(aborts), len(t), w_det, w_peak, w_peak_t, unlogged)


def _replay_watched(log: FlightLog, params: CoreParams, until_s: float | None,
                    source: str) -> tuple[tuple[float, ...], float, float]:
    """The firmware's 1 kHz path over the log: (the watch's cuts [s], its peak statistic [g], when)."""
    core = Core(params)
    t, acc, gyro, _ = _imu_ticks(log, source, every=1)
    if until_s is not None:
        keep = (t - t[0]) <= until_s
        t, acc, gyro = t[keep], acc[keep], gyro[keep]
    roll = _attitude(log, t, "stateEstimate.roll")
    pitch = _attitude(log, t, "stateEstimate.pitch")
    cuts: list[float] = []
    peak, peak_t = 0.0, float("nan")
    restart, cut, tick, last_tick_t = True, False, 0, t[0] - 0.01
    for i in range(len(t)):
        if not restart and not cut:
            # The watch's statistic, as ffCoreWatch forms it (mean from the last step - acc.x).
            stat = core.c.state.accMeanXQ16 / 65536.0 - float(np.clip(acc[i, 0], -24.0, 24.0))
            if stat > peak:
                peak, peak_t = stat, float(t[i])
            if core.watch(acc[i], gyro[i], roll[i], pitch[i]):
                cut = True
                cuts.append(float(t[i]))
        if i % IMU_SAMPLES_PER_TICK != IMU_SAMPLES_PER_TICK - 1:
            continue
        tick += 1
        cmd = "start" if restart else "none"
        out = core.step(acc[i], gyro[i], roll[i], pitch[i], tick, cmd, dt_us=int(round((t[i] - last_tick_t) * 1e6)))
        last_tick_t = t[i]
        restart = False
        if PHASES.index(out.phase) == _IMPACT or PHASES.index(out.phase) in _TERMINAL:
            core.reset()
            restart, cut = True, False
    return tuple(cuts), float(peak), peak_t


__all__ = ["ReplayResult", "replay_log", "replay_params", "IMU_SAMPLES_PER_TICK"]
