"""host_tools/cbuild.py's compiler check: a compiler that fails is one line naming it, its command and
the missing header (the CLI exits 2), never a traceback."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from host_tools import cbuild

ROOT = Path(__file__).resolve().parents[2]


def test_that_a_missing_python_h_is_named_with_the_package_that_brings_it(tmp_path):
    if cbuild._compiler() is None:
        pytest.skip("no C compiler on this machine")
    with pytest.raises(cbuild.CompilerFailedError) as got:
        cbuild.check_compiler(str(tmp_path))  # an include folder without Python.h
    msg = str(got.value)
    assert f"cannot find Python.h in {tmp_path}" in msg and "python3-dev" in msg and "-c probe.c" in msg


def test_that_the_working_compiler_passes_the_check():
    if cbuild._compiler() is None:
        pytest.skip("no C compiler on this machine")
    cbuild.check_compiler()


def test_that_a_failing_compiler_is_one_cli_line_naming_it_and_its_command_with_exit_2(tmp_path):
    env = dict(os.environ, CC="false", **{cbuild.CACHE_ENV: str(tmp_path / "cache")})
    code = "import sys; from host_tools.cli.commands import main; sys.exit(main(sys.argv[1:]))"
    r = subprocess.run([sys.executable, "-c", code, "demo"], capture_output=True, text=True, env=env,
                       cwd=str(ROOT), timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "the C compiler 'false' failed (exit 1" in lines[0] and "(command: false -I " in lines[0]
