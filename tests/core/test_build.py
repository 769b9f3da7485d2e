"""host_tools/cbuild.py through sim_harness/core/build.py: the extension holds the core and every csrc file,
rebuilds on change, builds once, fails on a warning, and tells a missing compiler from missing sources."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from host_tools import cbuild
from sim_harness.core import build as _build

ROOT = Path(__file__).resolve().parents[2]

PLANT_C = """#include "ff_core.h"
#include "probe.h"
int ffProbePhaseAfterStart(void)
{
  ffCore_t core;
  ffConfig_t cfg = {0};
  cfg.approachTicks = 10; cfg.impactAccQ16 = 65536; cfg.pdFullScaleQ16 = 65536;
  cfg.thetaRefQ16 = 180 * 65536; cfg.perchRateQ16 = 65536; cfg.perchBandQ16 = 65536; cfg.perchHoldTicks = 1;
  cfg.flapArmRateQ16 = 20 * 65536;
  cfg.flipTimeoutTicks = 1; cfg.flapTimeoutTicks = 1; cfg.stuckTicks = 1; cfg.clipTicks = 1;
  cfg.accRangeQ16 = cfg.accClipQ16 = FF_ACC_RANGE_MPU9250_Q16;
  cfg.gyroRangeQ16 = cfg.gyroClipQ16 = FF_GYRO_RANGE_Q16;
  if (ffCoreInit(&core, &cfg) != FF_OK) { return -1; }
  ffInput_t in = {{0, 0, 65536}, {0, 0, 0}, 0, 0, 1, FF_CMD_START, true, 10000};
  ffOutput_t out;
  ffCoreStep(&core, &in, &out);
  return out.phase;
}
"""


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    csrc = tmp_path / "csrc"
    csrc.mkdir()
    monkeypatch.setattr(_build, "CSRC_DIR", csrc)
    monkeypatch.setenv(cbuild.CACHE_ENV, str(tmp_path / "build"))
    return csrc


def test_that_plant_code_in_csrc_is_compiled_in_and_can_call_the_core(sandbox):
    before = _build.module_name()
    (sandbox / "probe.c").write_text(PLANT_C)
    (sandbox / "probe.h").write_text("int ffProbePhaseAfterStart(void);\n")
    (sandbox / "probe.cdef").write_text("int ffProbePhaseAfterStart(void);\n")
    assert _build.module_name() != before  # a new source is a new module
    mod = _build.load()
    assert mod.lib.ffProbePhaseAfterStart() == mod.lib.FF_PHASE_APPROACH
    assert hasattr(mod.lib, "ffCoreStep")


def test_that_an_edited_source_changes_the_module_name(sandbox):
    (sandbox / "probe.h").write_text("int a;\n")
    first = _build.module_name()
    (sandbox / "probe.h").write_text("int b;\n")
    assert _build.module_name() != first
    assert _build.module_name("asan") != _build.module_name("release")
    with pytest.raises(ValueError):
        _build.module_name("debug")


def test_that_two_processes_building_at_once_both_get_one_module(tmp_path):
    code = "from sim_harness.core import build as b; print(b.build('release'))\n"
    env = dict(os.environ, **{cbuild.CACHE_ENV: str(tmp_path / "build")})
    procs = [subprocess.Popen([sys.executable, "-c", code], cwd=str(ROOT), stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env) for _ in range(2)]
    results = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), results
    paths = {out.strip() for out, _ in results}
    assert len(paths) == 1
    left = [p.name for p in (tmp_path / "build").iterdir() if not p.name.endswith(".lock")]
    assert left == [Path(paths.pop()).name]  # no temporary folders left behind


def test_that_a_compiler_warning_fails_the_build(sandbox, capfd):
    (sandbox / "warn.c").write_text("int ffProbeWarn(int unused) { return 0; }\n")
    with pytest.raises(cbuild.CompileError, match="cannot compile the flipflap core"):
        _build.build()
    assert "unused-parameter" in capfd.readouterr().err  # the compiler's own message reaches the user


def test_that_the_cache_folder_is_per_user_and_overridable(monkeypatch, tmp_path):
    monkeypatch.delenv(cbuild.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cbuild.cache_dir() == tmp_path / "xdg" / "flipflap" / "cffi"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cbuild.cache_dir() == tmp_path / "home" / ".cache" / "flipflap" / "cffi"
    monkeypatch.setenv(cbuild.CACHE_ENV, str(tmp_path / "mine"))
    assert cbuild.cache_dir() == tmp_path / "mine"


def test_that_missing_sources_are_named_before_any_compiler_is_looked_for(sandbox, monkeypatch, tmp_path):
    monkeypatch.setattr(_build, "PACKAGED_CORE_DIR", tmp_path / "no-wheel-copy")
    monkeypatch.setattr(_build, "CHECKOUT_CORE_DIR", tmp_path / "no-checkout")
    with pytest.raises(cbuild.SourcesMissingError, match="C sources of the flipflap core are missing .*ff_q.c"):
        _build.build()


def _cli(tmp_path, env_extra, *args):
    env = {"PATH": str(tmp_path / "empty-bin"), "HOME": str(tmp_path), cbuild.CACHE_ENV: str(tmp_path / "cache"),
           "PYTHONPATH": str(ROOT), **env_extra}
    (tmp_path / "empty-bin").mkdir(exist_ok=True)
    code = "import sys; from host_tools.cli.commands import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env,
                          cwd=str(tmp_path), timeout=120)


def test_that_without_a_compiler_the_cli_says_so_in_one_line_and_exits_2(tmp_path):
    r = _cli(tmp_path, {"CC": "no-such-cc"}, "demo")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "no C compiler found" in lines[0], r.stderr


def test_that_missing_sources_are_a_different_one_line_cli_error_with_exit_2(tmp_path):
    code = ("import sys; from pathlib import Path; from sim_harness.core import build\n"
            f"build.CHECKOUT_CORE_DIR = build.PACKAGED_CORE_DIR = Path({str(tmp_path / 'gone')!r})\n"
            "from host_tools.cli.commands import main; sys.exit(main(['demo']))\n")
    env = dict(os.environ, **{cbuild.CACHE_ENV: str(tmp_path / "cache")})
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=str(ROOT),
                       timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "C sources of the flipflap core are missing" in lines[0], r.stderr
    assert "no C compiler" not in lines[0]


def test_that_two_checkouts_sharing_the_cache_keep_each_others_modules(sandbox, monkeypatch, tmp_path):
    first = _build.build()
    other = tmp_path / "other-checkout" / "csrc"
    other.mkdir(parents=True)
    (other / "probe.h").write_text("int ffOther;\n")
    monkeypatch.setattr(_build, "CSRC_DIR", other)
    second = _build.build()
    assert second != first and first.exists() and second.exists()
    (other / "probe.h").write_text("int ffOtherEdited;\n")
    third = _build.build()
    assert first.exists() and third.exists() and not second.exists()  # only its own older build goes


@pytest.mark.parametrize("args", [("sim", "--json"), ("sweep", "--speeds", "1", "--trials", "1"), ("tune",)])
def test_that_without_a_compiler_every_simulating_command_says_so_in_one_line(tmp_path, args):
    r = _cli(tmp_path, {"CC": "no-such-cc"}, *args)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "no C compiler found" in lines[0], r.stderr


@pytest.mark.parametrize("command, option", [("sim", "(default 1)"), ("sweep", "--speeds"), ("tune", "--budget")])
def test_that_help_needs_no_compiler(tmp_path, command, option):
    r = _cli(tmp_path, {"CC": "no-such-cc"}, command, "-h")
    assert r.returncode == 0, r.stderr
    assert option in r.stdout


@pytest.mark.parametrize("cache", ["/etc/passwd/x", "/proc/ffcache"])
def test_that_an_unusable_cache_folder_is_one_line_naming_it(tmp_path, cache):
    if not Path(cache).parent.exists():
        pytest.skip(f"{Path(cache).parent} absent on this system")
    r = _cli(tmp_path, {cbuild.CACHE_ENV: cache, "PATH": os.environ["PATH"]}, "sim", "--json")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and cache in lines[0] and cbuild.CACHE_ENV in lines[0], r.stderr
