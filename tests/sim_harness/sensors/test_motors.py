"""Rotor thrust maps, lag and power; the C twin in the loop agrees with motors.py."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from core_support import require_core

from sim_harness.sensors import motors
from sim_harness.plants.airframe import Rotors, foerster_thrust_N


def test_that_the_linear_map_gives_thrust_max_at_full_and_nothing_under_the_minimum():
    r = Rotors()
    assert motors.thrust_N(r, 1.0) == pytest.approx(0.12)
    assert motors.thrust_N(r, 0.5) == pytest.approx(0.06)
    assert motors.thrust_N(r, 0.1) == 0.0
    assert motors.thrust_N(r, 1.7) == pytest.approx(0.12)  # saturates
    assert motors.thrust_N(r, 0.5, thrust_scale=1.1) == pytest.approx(0.066)


def test_that_the_foerster_map_is_about_0_16_newton_at_full():
    r = replace(Rotors(), thrust_map="foerster")
    assert motors.thrust_N(r, 1.0) == pytest.approx(foerster_thrust_N(65535.0))
    assert 0.15 < motors.thrust_N(r, 1.0) < 0.17


def test_that_the_lag_step_is_exact_for_a_held_command():
    f = 0.0
    for _ in range(100):
        f = motors.lag_step(f, 0.1, 1e-3, 0.05, 0.05)
    assert f == pytest.approx(0.1 * (1 - math.exp(-0.1 / 0.05)), rel=1e-12)


def test_that_spin_up_and_spin_down_follow_their_own_time_constants():
    up, down = Rotors().tau_up_s, Rotors().tau_down_s
    assert down > up  # a brushed motor is driven up and coasts down (airframe.Rotors' sources)
    f = motors.lag_step(0.0, 0.1, 1e-3, up, down)
    assert f == pytest.approx(0.1 * (1 - math.exp(-1e-3 / up)), rel=1e-12)
    g = motors.lag_step(0.1, 0.0, 1e-3, up, down)
    assert g == pytest.approx(0.1 * math.exp(-1e-3 / down), rel=1e-12)


def test_that_the_c_motor_lag_is_motors_py():
    require_core()
    from sim_harness.core._ffcore import lib

    k_up, k_down = 1 - math.exp(-1e-3 / 0.0125), 1 - math.exp(-1e-3 / 0.025)
    for f, target in ((0.0, 0.1), (0.1, 0.0), (0.05, 0.05)):
        assert lib.ffsimMotorLag(f, target, k_up, k_down) == pytest.approx(
            motors.lag_step(f, target, 1e-3, 0.0125, 0.025), rel=1e-12, abs=1e-15)


def test_that_power_at_full_thrust_is_the_documented_figure():
    r = Rotors()
    assert motors.power_W(r, 0.12) == pytest.approx(r.power_full_W)
    assert 4 * motors.power_W(r, 0.8 * 0.12) == pytest.approx(12.0, rel=0.01)  # paper Sec. V: ~12 W


@pytest.mark.parametrize("thrust_map", ["linear", "foerster"])
def test_that_the_c_motor_model_equals_motors_py(thrust_map):
    require_core()
    from sim_harness.core._ffcore import ffi, lib

    r = replace(Rotors(), thrust_map=thrust_map)
    cfg = ffi.new("ffsimLoopConfig_t *")
    motors.fill_c_config(cfg, r, 0.95)
    for ratio in (0.0, 0.05, 0.2, 0.5, 0.99, 1.0, 1.3):
        assert lib.ffsimMotorThrust(cfg, ratio) == pytest.approx(motors.thrust_N(r, ratio, 0.95), rel=1e-12, abs=1e-15)
        f = motors.thrust_N(r, ratio, 0.95)
        assert lib.ffsimMotorPower(cfg, f) == pytest.approx(motors.power_W(r, f), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("CONFIG_APP_ENABLE=y\n", "linear"),  # the firmware's default: compensated
        ("CONFIG_ENABLE_THRUST_BAT_COMPENSATED=y\n", "linear"),
        ("# CONFIG_ENABLE_THRUST_BAT_COMPENSATED is not set\n", "foerster"),
        ("CONFIG_ENABLE_THRUST_BAT_COMPENSATED=n\n", "foerster"),
        ("# CONFIG_ENABLE_THRUST_BAT_COMPENSATED is not set\nCONFIG_ENABLE_THRUST_BAT_COMPENSATED=y\n", "linear"),
    ],
)
def test_that_the_app_config_chooses_the_thrust_map(tmp_path, text, expected):
    path = tmp_path / "app-config"
    path.write_text(text)
    assert motors.app_config_thrust_map(path) == expected


def test_that_the_simulation_flies_the_thrust_map_the_apps_build_selects():
    # The firmware and the simulation read one file: battery compensation off -> raw PWM, Foerster.
    text = motors.APP_CONFIG.read_text()
    off = f"# {motors.BAT_COMPENSATION} is not set" in text.splitlines() or f"{motors.BAT_COMPENSATION}=n" in text
    assert motors.resolve_thrust_map("app-config") == ("foerster" if off else "linear")
    from sim_harness.trial.config import TrialConfig
    from sim_harness.trial.loop import _cfg_airframe

    assert TrialConfig().thrust_map == "app-config"
    assert _cfg_airframe(TrialConfig()).rotors.thrust_map == motors.resolve_thrust_map("app-config")
