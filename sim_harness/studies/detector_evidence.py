"""The impact detector's evidence: the softest wall contact it must catch against the hardest flight it
must not, through the IMU model and the C core with its cut watch (docs/detector.md).

Contacts (sim_harness.sensors.contact): 0.5-4 m/s, 3-20 ms, approach pitches 15-45 deg, starting at
every OFFSETS_MS into a millisecond-aligned 10 ms tick window. "Within one tick" is the existing
promise (tests/core/test_detector.py): by the 100 Hz step after the first one whose window holds
the contact's start (10.5-20 ms after it). The contact floor is the smallest statistic any of them
shows on the samples up to that step (the watch's max-held value, which is what the step decides
on): a threshold at or below it catches them all in time.

Flights (sim_harness.sensors.aggressive): every scenario at both ends of every bracket; the flight
peak is the largest statistic of any armed 1 kHz sample (the watch's false-cut figure, at least
the 100 Hz step's).

    python -m sim_harness.studies.detector_evidence [--quick]   # the tables of docs/detector.md
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import numpy as np

from sim_harness.core.binding import Core, CoreParams, make_samples, to_si
from sim_harness.sensors import aggressive
from sim_harness.sensors.contact import CONTACT_AT_MS, wall_contact
from sim_harness.sensors.imu import IMUS, ImuParams, firmware_samples

SPEEDS_MPS = (0.5, 1.0, 2.0, 4.0)
CONTACTS_S = (0.003, 0.008, 0.02)
PITCHES_DEG = (15.0, 30.0, 45.0)
OFFSETS_MS = tuple(np.arange(0.0, 10.0, 0.5))
ARM_MS = 200  # the flight's first samples settle the running mean


def _watched(acc: np.ndarray, gyro: np.ndarray, sensor: str) -> tuple[np.ndarray, np.ndarray]:
    """The core with its watch over 1 kHz samples, never detecting (threshold at its maximum): (the
    100 Hz steps' detect_g, the per-sample statistic max-held per step)."""
    n = len(acc) - len(acc) % 10
    cmd = np.zeros(n, dtype=np.uint8)
    cmd[9] = 1
    tick = np.repeat(np.arange(1, n // 10 + 1, dtype=np.uint32), 10)
    core = Core(CoreParams.for_sensor(sensor, approachDuration_s=60.0, impactAcc_g=16.0))
    out, _ = core.run_watched(make_samples(acc[:n], gyro[:n], np.zeros(n), np.zeros(n), tick=tick, cmd=cmd))
    return to_si(out)["detect_g"], out["phase"]


@dataclass(frozen=True)
class ContactFloor:
    sensor: str
    floor_g: float  # the smallest statistic by the deadline over every contact
    at: tuple[float, float, float, float]  # (v0 [m/s], duration [s], pitch [deg], offset [ms]) of it


def contact_floor(sensor: str, speeds=SPEEDS_MPS, durations=CONTACTS_S, pitches=PITCHES_DEG,
                  offsets=OFFSETS_MS, seed: int = 1) -> ContactFloor:
    imu = IMUS[sensor]
    rng = np.random.default_rng(seed)
    best = (np.inf, (0.0, 0.0, 0.0, 0.0))
    for v0 in speeds:
        for dur in durations:
            for pitch in pitches:
                for off in offsets:
                    acc_true, first_ms = wall_contact(v0, dur, float(off), pitch, n_ms=1100)
                    acc, gyro = firmware_samples(acc_true, np.zeros_like(acc_true), aggressive.FINE_HZ, imu, rng)
                    detect, _ = _watched(acc, gyro, sensor)
                    # step s decides on samples 10 s .. 10 s + 9 (max-held by the watch): the step
                    # of the window holding the start is first_ms // 10, the deadline one later
                    deadline = first_ms // 10 + 1
                    got = float(detect[first_ms // 10:deadline + 1].max())
                    if got < best[0]:
                        best = (got, (v0, dur, pitch, float(off)))
    return ContactFloor(sensor, best[0], best[1])


@dataclass(frozen=True)
class FlightPeak:
    sensor: str
    kind: str
    bracket: str
    end: str  # "worst" | "best"
    peak_g: float


def flight_peaks(sensor: str, seed: int = 1) -> list[FlightPeak]:
    imu: ImuParams = IMUS[sensor]
    out = []
    for kind in aggressive.KINDS:
        for b in aggressive.BRACKETS:
            for end, vehicle in (("worst", b.worst), ("best", b.best)):
                a, g = aggressive.flight(kind, vehicle)
                acc, gyro = firmware_samples(a, g, aggressive.FINE_HZ, imu, np.random.default_rng(seed))
                detect, _ = _watched(acc, gyro, sensor)
                out.append(FlightPeak(sensor, kind, b.name, end, float(detect[ARM_MS // 10:].max())))
    return out


def nominal_peaks(sensor: str, seed: int = 1) -> dict[str, float]:
    """Each scenario on the nominal vehicle (every bracketed value at its middle): kind -> peak [g]."""
    imu = IMUS[sensor]
    out = {}
    for kind in aggressive.KINDS:
        a, g = aggressive.flight(kind)
        acc, gyro = firmware_samples(a, g, aggressive.FINE_HZ, imu, np.random.default_rng(seed))
        out[kind] = float(_watched(acc, gyro, sensor)[0][ARM_MS // 10:].max())
    return out


HELD_BACK_FLIGHT_G = 0.45  # the aggressive real flight not in the repository (issue 20): its peak statistic
TRADE_THRESHOLDS_G = (0.6, 0.9, 1.15, 1.5)


@dataclass(frozen=True)
class Trade:
    threshold_g: float
    cut_ms: float  # the watch's latest cut after the softest contact's start [ms]
    ticks_late: int  # the 100 Hz step's latest confirmation, in steps after the first holding the start


def threshold_trade(sensor: str, thresholds=TRADE_THRESHOLDS_G, seed: int = 1) -> list[Trade]:
    """The softest contact (0.5 m/s, 20 ms, 45 deg) at every offset, through the core with the watch at
    each threshold: how late it is cut and confirmed (faster and shorter contacts come sooner)."""
    imu = IMUS[sensor]
    out = []
    for thr in thresholds:
        worst_ms, worst_ticks = 0.0, 0
        rng = np.random.default_rng(seed)
        for off in OFFSETS_MS:
            true, first_ms = wall_contact(0.5, 0.02, float(off), 45.0, n_ms=1200)
            acc, gyro = firmware_samples(true, np.zeros_like(true), aggressive.FINE_HZ, imu, rng)
            n = len(acc) - len(acc) % 10
            cmd = np.zeros(n, dtype=np.uint8)
            cmd[9] = 1
            tick = np.repeat(np.arange(1, n // 10 + 1, dtype=np.uint32), 10)
            core = Core(CoreParams.for_sensor(sensor, approachDuration_s=60.0, impactAcc_g=thr))
            res, cut = core.run_watched(make_samples(acc[:n], gyro[:n], np.zeros(n), np.zeros(n), tick=tick, cmd=cmd))
            c = np.flatnonzero(cut)
            step = np.flatnonzero(res["phase"] == 2)
            if not len(c) or not len(step) or c[0] < first_ms:
                raise RuntimeError(f"threshold {thr} g: the softest contact at +{off} ms was missed or cut early")
            # read c closes millisecond c; the contact starts off ms into read CONTACT_AT_MS's
            worst_ms = max(worst_ms, float(c[0] + 1 - (CONTACT_AT_MS + off)))
            worst_ticks = max(worst_ticks, int(step[0] - first_ms // 10))
        out.append(Trade(thr, worst_ms, worst_ticks))
    return out


def report(sensors=("mpu9250", "bmi088"), quick: bool = False) -> str:
    """The tables; quick: the contacts at their softest corner only (0.5 m/s, 20 ms, 45 deg, where
    the full grid's floor lies)."""
    lines = []
    for sensor in sensors:
        thr = CoreParams.for_sensor(sensor).impactAcc_g
        floor = contact_floor(sensor, speeds=(0.5,), durations=(0.02,), pitches=(45.0,)) if quick \
            else contact_floor(sensor)
        lines.append(f"{sensor}: threshold {thr:.2f} g; softest contact by the deadline {floor.floor_g:.3f} g "
                     f"({floor.at[0]:g} m/s, {floor.at[1] * 1e3:g} ms, {floor.at[2]:g} deg, +{floor.at[3]:g} ms): "
                     f"{floor.floor_g / thr:.2f}x above it")
        nominal = nominal_peaks(sensor)
        peaks = flight_peaks(sensor)
        lines.append(f"  {'scenario':<13} {'nominal':>8} {'margin':>7}   worst end of each bracket (margin)")
        for kind in aggressive.KINDS:
            worst = [p for p in peaks if p.kind == kind and p.end == "worst"]
            cells = "  ".join(f"{p.bracket} {p.peak_g:.3f} ({thr / p.peak_g:.2f}x)" for p in worst)
            lines.append(f"  {kind:<13} {nominal[kind]:8.3f} {thr / nominal[kind]:6.2f}x   {cells}")
        top = max(peaks, key=lambda p: p.peak_g)
        lines.append(f"  hardest flight: {top.kind} at the {top.end} {top.bracket} end, {top.peak_g:.3f} g: "
                     f"margin {thr / top.peak_g:.2f}x; a 2.5x margin over it needs {2.5 * top.peak_g:.2f} g, "
                     f"{2.5 * top.peak_g / floor.floor_g:.2f}x the softest contact")
        lines.append(f"  threshold trade (softest contact 0.5 m/s, 20 ms, 45 deg; margin over the held-back "
                     f"flight's {HELD_BACK_FLIGHT_G} g and the nominal propeller strike):")
        for t in threshold_trade(sensor):
            lines.append(f"    {t.threshold_g:.2f} g: watch cuts by {t.cut_ms:4.1f} ms after the touch, the step "
                         f"confirms {t.ticks_late} tick(s) after the first holding it; margins "
                         f"{t.threshold_g / HELD_BACK_FLIGHT_G:.2f}x, {t.threshold_g / nominal['prop_strike']:.2f}x")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sensor", choices=sorted(IMUS), action="append", help="one sensor (default both)")
    parser.add_argument("--quick", action="store_true", help="contacts at their softest corner only")
    args = parser.parse_args(argv)
    print(report(tuple(args.sensor) if args.sensor else ("mpu9250", "bmi088"), quick=args.quick))
    return 0


if __name__ == "__main__":
    sys.exit(main())
