"""The sitl extension's build: from a wheel (no firmware_app/) the error says a checkout is needed."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from host_tools import cbuild
from host_tools.sitl import build


def test_that_missing_firmware_sources_say_a_checkout_is_needed_not_a_reinstall(tmp_path: Path) -> None:
    gone = tmp_path / "firmware_app" / "src" / "flipflap_app.c"
    wheel_like = dataclasses.replace(build.EXTENSION, sources=(gone, *build.EXTENSION.sources[1:]))
    with pytest.raises(cbuild.SourcesMissingError) as err:
        build.load(wheel_like)
    text = str(err.value)
    assert "\n" not in text
    assert "source checkout" in text and "a wheel does not carry" in text and "make setup" in text
    assert str(gone) in text
    assert "reinstall" not in text


def test_that_the_cli_turns_it_into_one_line_and_exit_2(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    from host_tools.cli import commands

    gone = tmp_path / "sitl.c"
    monkeypatch.setattr(build, "EXTENSION", dataclasses.replace(build.EXTENSION, sources=(gone,)))
    scenario = Path(__file__).resolve().parents[3] / "firmware_app" / "scenarios" / "perch.json"
    assert commands.main(["sitl", str(scenario)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "a wheel does not carry" in err[0]
