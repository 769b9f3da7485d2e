"""`flipflap sitl`: the app's firmware C at 1 kHz against the firmware models, one scenario per defect of issue 20.

Each scenario file in firmware_app/scenarios is run as a user runs it. The old layer (before the
start checks, the hand-backs and the level hold), run once by hand on the same models, fails these:
it started on the floor and with motorPowerSet on; with the PID selected it cut the motors in the air
after 100 ms; it cut them on a streaming client, on a client setpoint in the approach and at a missed
wall's 4 s timeout; it ignored a high-level land in the approach; a controller switched to in the flip
drove the motors for 60 ms; a free fall in the flip never ended it; a long flip ended as an abort
(stop) 5 s after the motors went off, not as the supervisor's; the PID's mode change fell on the START.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from host_tools import names
from host_tools.cbuild import CompilerMissingError

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = ROOT / "firmware_app" / "scenarios"
# The level pre-feed before the approach (flipflap_app.h); the scenarios' events after go count from it.
PREFEED_S = int(re.search(r"#define FLIPFLAP_APP_PREFEED_MS (\d+)u",
                          (ROOT / "firmware_app" / "src" / "flipflap_app.h").read_text())[1]) / 1000


def sitl(name: str) -> dict[str, Any]:
    from host_tools.sitl import run, scenario

    try:
        return run.run(scenario.load(SCENARIOS / name))
    except CompilerMissingError as exc:
        pytest.skip(f"no C compiler to build the sitl extension: {exc}")


def motors_at(outcome: dict[str, Any], t_s: float) -> list[int]:
    return next(row[1:] for row in outcome["motors"] if row[0] >= t_s - 1e-9)


def test_that_the_output_has_exactly_the_issues_keys_and_a_motor_row_every_10_ms() -> None:
    out = sitl("perch.json")
    assert {"refused", "phases", "motors", "end"} <= set(out)
    assert all(set(p) == {"t_s", "phase"} and p["phase"] in names.PHASES for p in out["phases"])
    assert set(out["end"]) == {"t_s", "phase", "reason"}
    times = [row[0] for row in out["motors"]]
    assert len(times) == 471 and times[0] == 0.0 and times[-1] == pytest.approx(4.7)
    assert all(len(row) == 5 and all(0 <= m <= 65535 for m in row[1:]) for row in out["motors"])


def test_that_a_wall_hit_perches_through_flip_and_flap_with_motors_off_at_the_end() -> None:
    out = sitl("perch.json")
    assert [p["phase"] for p in out["phases"]] == ["idle", "approach", "impact", "flip", "flap", "perched"]
    assert out["end"]["reason"] == "perched"
    assert motors_at(out, 3.9) == [0, 0, 0, 0]


@pytest.mark.parametrize("name, reason", [
    ("on_the_floor.json", "not_flying"),
    ("other_controller.json", "controller"),
    ("client_streaming.json", "client_streaming"),
    ("motor_power_set.json", "motor_power_set"),
    ("brushless.json", "platform"),
])
def test_that_an_unsafe_start_is_refused_with_its_reason_and_never_flies_the_approach(name: str, reason: str) -> None:
    out = sitl(name)
    assert out["refused"] == reason
    assert [p["phase"] for p in out["phases"]] == ["idle"]
    assert out["end"] is None
    assert any("start refused" in line for line in out["console"])


def test_that_bench_mode_starts_on_the_floor_and_says_so() -> None:
    out = sitl("bench.json")
    assert out["refused"] is None
    assert "approach" in [p["phase"] for p in out["phases"]]
    assert any("BENCH MODE" in line for line in out["console"])


def test_that_a_missed_wall_ends_level_and_powered_for_a_second_then_the_planner_lands_it() -> None:
    out = sitl("missed_wall.json")
    assert out["end"]["reason"] == "missed_wall"
    t_end = out["end"]["t_s"]
    assert t_end <= PREFEED_S + 1.5 + 0.05  # the pre-feed, then at most the 1.5 s default approach
    held = [row for row in out["motors"] if t_end < row[0] <= t_end + 1.0]
    assert held and all(min(row[1:]) > 40000 for row in held)  # hover thrust, never motors off in the air
    assert any("landing with the high-level planner" in line for line in out["console"])


@pytest.mark.parametrize("name, reason", [("client_takes_over.json", "client"), ("land_in_approach.json", "highlevel")])
def test_that_a_command_in_the_approach_takes_effect_without_a_motor_drop(name: str, reason: str) -> None:
    out = sitl(name)
    assert out["end"]["reason"] == reason
    after = [row for row in out["motors"] if PREFEED_S + 0.25 <= row[0] <= PREFEED_S + 0.9]
    assert all(min(row[1:]) > 40000 for row in after)


def test_that_a_land_past_the_approach_stops_with_motors_off_and_is_dropped() -> None:
    out = sitl("land_in_flip.json")
    assert out["end"]["reason"] == "highlevel" and out["end"]["phase"] == "abort"
    assert all(row[1:] == [0, 0, 0, 0] for row in out["motors"] if row[0] >= PREFEED_S + 0.71)


def test_that_a_controller_switched_in_the_flip_flies_nothing() -> None:
    out = sitl("controller_switch_in_flip.json")
    assert all(row[1:] == [0, 0, 0, 0] for row in out["motors"] if row[0] >= PREFEED_S + 0.62)


def test_that_letting_go_of_the_wall_ends_as_free_fall() -> None:
    out = sitl("free_fall.json")
    assert out["end"]["reason"] == "free_fall"


def test_that_the_supervisors_own_landed_and_reset_end_a_long_flip_with_the_real_reason() -> None:
    out = sitl("long_flip.json")
    assert out["end"]["reason"] == "supervisor"
    # motors off from the impact: Flying -> Landed after 2 s, Landed -> Reset after 3 s more (supervisor.c)
    impact_s = PREFEED_S + 0.6
    assert impact_s + 2.0 + 3.0 <= out["end"]["t_s"] <= impact_s + 2.0 + 3.0 + 0.1


def test_that_the_pid_mode_change_happens_in_the_level_prefeed_not_at_the_start() -> None:
    out = sitl("perch.json")
    start = next(p["t_s"] for p in out["phases"] if p["phase"] == "approach")
    # position-mode hover -> level attitude at go: the one reset, the pre-feed before the approach
    assert out["pid_resets"] >= 1 and out["pid_reset_t_s"] <= start - PREFEED_S + 0.01


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "host_tools.cli.commands", "sitl", *args],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)


def test_that_the_cli_prints_the_outcome_as_json(tmp_path: Path) -> None:
    done = run_cli(str(SCENARIOS / "on_the_floor.json"), "--json")
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["refused"] == "not_flying"


@pytest.mark.parametrize("text, message", [
    ('{"vehicle": {"controler": "pid"}}', "unknown key 'controler'"),
    ('{"vehicle": {"controller": "px4"}}', "vehicle.controller: 'px4' is not one of"),
    ('{"events": [{"t_s": 1.0, "hl": "jump"}]}', "events[0].hl: 'jump' is not one of"),
    ('{"events": [{"t_s": 9.0, "hl": "land"}], "until_s": 2.0}', "events[0].t_s: 9.0 is outside [0, 2]"),
    ('{"events": [{"t_s": 0.0, "param": {"flipflap.nope": 1}}]}', "no param 'flipflap.nope'"),
    ('{"events": [', "invalid JSON"),
])
def test_that_a_bad_scenario_is_one_line_naming_the_field_and_exit_2(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.json"
    path.write_text(text)
    done = run_cli(str(path))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and str(path) in lines[0], done.stderr


def test_that_go_in_the_supervisors_2_s_flying_hysteresis_after_a_stop_is_refused() -> None:
    # hl stop at 0.1 s (motors off), go at 1.5 s: supervisorIsFlying() still says flying (supervisor.c:56)
    out = sitl("go_after_stop.json")
    assert out["refused"] == "not_flying"
    assert [p["phase"] for p in out["phases"]] == ["idle"]
    assert all(row[1:] == [0, 0, 0, 0] for row in out["motors"] if row[0] >= 0.2)


def test_that_a_vehicle_upside_down_in_the_approach_is_stopped_by_the_supervisors_tumble_check() -> None:
    # upside down 0.5 s into the approach: the check stays on until the impact (100 ms upside down, supervisor.c:345-348)
    out = sitl("tumble_in_approach.json")
    assert out["end"]["reason"] == "supervisor"
    assert all(row[1:] == [0, 0, 0, 0] for row in out["motors"] if row[0] >= PREFEED_S + 0.5 + 0.1 + 0.05)


def test_that_a_missed_wall_without_a_planner_holds_level_then_ages_out_like_a_lost_client() -> None:
    # a client flew it (no planner to land it): 1 s level hold, then the feed stops and the supervisor's
    # 2 s commander watchdog stops the motors (supervisor.c:58-59) instead of hovering open-loop forever
    out = sitl("missed_wall_no_planner.json")
    assert out["end"]["reason"] == "missed_wall"
    t_end = out["end"]["t_s"]
    held = [row for row in out["motors"] if t_end < row[0] <= t_end + 1.0]
    assert held and all(min(row[1:]) > 40000 for row in held)
    assert all(row[1:] == [0, 0, 0, 0] for row in out["motors"] if row[0] >= t_end + 1.0 + 2.0 + 0.05)
    assert any("motors off in 2 s unless a client sends setpoints" in line for line in out["console"])


@pytest.mark.parametrize("name, switch_s", [("controller_switch_in_approach.json", PREFEED_S + 0.6),
                                            ("controller_switch_in_prefeed.json", 0.6),
                                            ("controller_reinit_in_approach.json", PREFEED_S + 0.6)])
def test_that_a_controller_switched_before_the_impact_flies_a_level_hover_then_the_planner_lands(
        name: str, switch_s: float) -> None:
    out = sitl(name)
    assert out["end"]["reason"] == "controller"
    assert out["end"]["phase"] in ("approach", "idle", "abort")  # abort: the re-init wiped the core
    # the PID flies the app's level setpoint at the hover command: not motors off at speed
    hover = [row for row in out["motors"] if switch_s + 0.02 <= row[0] <= switch_s + 1.0]
    assert hover and all(min(row[1:]) > 40000 for row in hover)
    assert any("landing with the high-level planner" in line for line in out["console"])


def test_that_go_0_in_the_prefeed_cancels_a_plain_hover_into_the_level_hold_not_a_motor_cut() -> None:
    out = sitl("stop_in_prefeed.json")
    assert out["end"]["reason"] == "stop"
    assert "approach" not in [p["phase"] for p in out["phases"]]
    hover = [row for row in out["motors"] if 0.12 <= row[0] <= 1.1]
    assert hover and all(min(row[1:]) > 40000 for row in hover)
    assert any("landing with the high-level planner" in line for line in out["console"])


def test_that_the_text_output_shows_a_refused_param_write_and_the_value_kept() -> None:
    done = run_cli(str(SCENARIOS / "param_refused.json"))
    assert done.returncode == 0, done.stderr
    assert "flipflap.pitch = 400.000 refused" in done.stdout and "kept 30.000" in done.stdout


def test_that_a_hit_in_the_prefeed_cancels_the_start_and_keeps_the_hover() -> None:
    out = sitl("hit_in_prefeed.json")  # 8 g on body x at 0.1 s, 20 ms
    assert "approach" not in [p["phase"] for p in out["phases"]]
    assert any("a hit in the pre-feed: start cancelled" in line for line in out["console"])
    hover = [row for row in out["motors"] if 0.12 <= row[0] <= 1.1]
    assert hover and all(min(row[1:]) > 40000 for row in hover)


def test_that_a_hit_in_a_missed_walls_level_hold_stops_the_motors_within_a_tick() -> None:
    out = sitl("hit_in_level_hold.json")  # the hold from 2.52 s; 8 g on body x at 3.2 s
    assert out["end"]["reason"] == "missed_wall"
    assert any("a hit in the level hold: motors off" in line for line in out["console"])
    assert all(row[1:] == [0, 0, 0, 0] for row in out["motors"] if row[0] >= 3.2 + 0.02)
