"""The motor-cut probe in the firmware layer (docs/vehicles.md), run by `flipflap sitl`: it cuts every
motor for flipflap.probeMs samples once per enable and comes back to the hover command; it is refused
on the floor, without a deck that measures the height, below 0.5 m, out of a still hover, and under
every start condition that refuses a go; and `flipflap calibrate` reads its cut in a probe log."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from host_tools.cbuild import CompilerMissingError

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = ROOT / "firmware_app" / "scenarios"


def sitl_obj(obj: dict[str, Any], name: str = "probe") -> dict[str, Any]:
    from host_tools.sitl import run, scenario

    try:
        return run.run(scenario.parse(obj, name))
    except CompilerMissingError as exc:
        pytest.skip(f"no C compiler to build the sitl extension: {exc}")


def scenario_file(name: str) -> dict[str, Any]:
    return json.loads((SCENARIOS / name).read_text())


def probe_lines(out: dict[str, Any]) -> list[str]:
    return [line for line in out["console"] if "probe" in line]


@pytest.mark.parametrize("probe_ms", [5, 30, 40])
def test_that_the_probe_cuts_every_motor_for_probe_ms_once_then_flies_the_hover_command_again(probe_ms: int) -> None:
    obj = scenario_file("probe.json")
    obj["params"]["flipflap.probeMs"] = probe_ms
    out = sitl_obj(obj)
    assert out["refused"] is None
    assert len(out["motors_off"]) == 1
    first, last = out["motors_off"][0]
    assert round((last - first) * 1000) + 1 == probe_ms
    assert 1.2 <= first <= 1.2 + 0.021  # the app's next 10 ms tick, then the controller's next tick
    hover = out["motors"][0][1:]
    assert min(hover) > 40000
    assert all(row[1:] == hover for row in out["motors"] if row[0] < first or row[0] > last)
    assert out["probe_events"] == 1
    assert probe_lines(out) == [f"FLIPFLAP: motor-cut probe: every motor off for {probe_ms} ms"]  # once per enable


@pytest.mark.parametrize("name, reason", [
    ("probe_on_the_floor.json", "not_flying"),
    ("probe_no_height.json", "no_height"),
    ("probe_too_low.json", "too_low"),
    ("probe_not_hover.json", "not_hover"),
])
def test_that_the_probe_is_refused_with_its_reason_and_never_cuts_in_the_air(name: str, reason: str) -> None:
    out = sitl_obj(scenario_file(name), name)
    assert out["refused"] == reason
    assert out["probe_events"] == 0
    flying = out["motors"][0][1] > 0
    assert out["motors_off"] == ([] if flying else [[0.0, out["motors"][-1][0]]])
    assert len(probe_lines(out)) == 1 and "probe refused" in probe_lines(out)[0]


@pytest.mark.parametrize("probe_ms", [0, 4, 41, 60])
def test_that_a_probe_length_outside_5_to_40_ms_is_refused(probe_ms: int) -> None:
    obj = scenario_file("probe.json")
    obj["params"]["flipflap.probeMs"] = probe_ms
    out = sitl_obj(obj)
    assert out["refused"] == "probe_ms" and out["motors_off"] == []


@pytest.mark.parametrize("name, reason", [
    ("other_controller.json", "controller"),
    ("client_streaming.json", "client_streaming"),
    ("motor_power_set.json", "motor_power_set"),
    ("brushless.json", "platform"),
    ("bench.json", "not_flying"),  # bench mode lets a go start on the ground, never a probe
])
def test_that_the_probe_is_refused_under_the_start_conditions_that_refuse_a_go(name: str, reason: str) -> None:
    obj = scenario_file(name)
    obj.setdefault("vehicle", {}).update({"deck": "flow2", "z_m": 1.0})
    obj["events"] = [{"t_s": 1.2, "param": {"flipflap.probeEnable": 1}}]
    obj["until_s"] = 1.5
    out = sitl_obj(obj, name)
    assert out["refused"] == reason
    assert out["probe_events"] == 0


def test_that_a_probe_asked_for_during_a_maneuver_is_refused_not_kept_for_its_end() -> None:
    obj = scenario_file("missed_wall.json")
    obj.setdefault("vehicle", {}).update({"deck": "flow2", "z_m": 1.0})
    obj["events"].append({"t_s": 0.5, "param": {"flipflap.probeEnable": 1}})
    out = sitl_obj(obj, "missed_wall.json")
    assert out["refused"] == "previous"
    assert out["probe_events"] == 0
    assert probe_lines(out) == ["FLIPFLAP: probe refused: the previous maneuver has not been handed back yet"]


@pytest.mark.parametrize("tau_down_s", [0.03, 0.05, 0.12])
def test_that_calibrate_finds_the_sitl_probes_cut_and_recovers_a_known_spin_down(tau_down_s: float) -> None:
    """The sitl has no airframe, so the specific force comes from the synthetic physics of the calibration
    tests (sim_harness/vehicles/synthetic.py): the sitl's own 1 kHz motor commands, held at 8 kHz, through
    the motor lag and the cf20 profile's thrust map, then the IMU and the firmware's filters."""
    from host_tools.cli.calibrate import estimates_of
    from host_tools.logs.flightlog import FlightLog
    from sim_harness.plants.airframe import G_MPS2
    from sim_harness.vehicles import synthetic
    from sim_harness.vehicles.profile import load_vehicle

    obj = scenario_file("probe.json")
    obj["params"]["flipflap.probeMs"] = 40
    out = sitl_obj(obj)
    rows = np.array(out["motors"], dtype=float)
    t_1k, cmd_1k = rows[:, 0], rows[:, 1:5].mean(axis=1)
    p = load_vehicle("cf20")
    hi = synthetic.HI_HZ
    t = np.arange(0.0, t_1k[-1], 1.0 / hi)
    cmd = cmd_1k[np.searchsorted(t_1k, t, side="right") - 1]  # the motors hold each 1 kHz command
    az = 4.0 * synthetic.motor_forces_N(p, cmd, p.motors.tau_up_s, tau_down_s) / (p.airframe.mass_kg * G_MPS2)
    az = az / az[0]  # the sitl's hover command holds 1 g by construction of the scenario, whatever the map
    acc = np.column_stack([np.zeros_like(az), np.zeros_like(az), az])
    a, g = synthetic.sense(p, acc, np.zeros_like(acc), np.random.default_rng(1))
    t_imu = t[:: int(round(hi / p.imu.read_hz))]
    block = {"t_s": t_imu, **{f"acc.{k}": a[:, i] for i, k in enumerate("xyz")},
             **{f"gyro.{k}": g[:, i] for i, k in enumerate("xyz")}}
    i = np.searchsorted(t_1k, t_imu, side="right") - 1
    block.update({f"motor.m{k}": rows[i, k] for k in range(1, 5)})
    log = FlightLog.from_blocks({"imu": block}, source="sitl probe")

    found = {e.name: e for e in estimates_of(log, "sitl probe", p, p.airframe.mass_kg)}
    est = found["motor_tau_down_s"]
    first, last = out["motors_off"][0]
    assert est.stretch_s[0] == pytest.approx(first, abs=1.5e-3)
    assert est.stretch_s[1] == pytest.approx(last + 1e-3, abs=1.5e-3)
    assert est.value == pytest.approx(tau_down_s, rel=0.10)
