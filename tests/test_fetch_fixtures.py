"""`make fixtures` on local files: the digest check and the placement (the download itself needs the
network to the public source, which the suite does not use; a file:// base URL stands in for it)."""

from __future__ import annotations

import dataclasses
import hashlib
import subprocess
import sys
from pathlib import Path

import pytest

import fetch_fixtures as ff
from logs_fixtures import PROJECT_ROOT

SCRIPT = PROJECT_ROOT / "tests" / "support" / "fetch_fixtures.py"


def _served(tmp_path: Path, contents: dict[str, bytes]) -> tuple[str, tuple[ff.Fixture, ...]]:
    """A file:// mirror laid out as <commit>/<path>, and fixtures whose digests fit contents."""
    root = tmp_path / "mirror"
    fixtures = []
    for i, (name, data) in enumerate(contents.items()):
        f = ff.Fixture(name, f"c{i:039d}", f"test_python/fixtures/{name}", len(data), hashlib.sha256(data).hexdigest())
        path = root / f.commit / f.path
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        fixtures.append(f)
    return root.as_uri(), tuple(fixtures)


def test_that_the_published_fixtures_name_a_commit_path_size_and_sha256_each():
    assert [f.name for f in ff.FIXTURES] == ["log05", "log00", "log30", "config_example.txt", "data_1901.csv"]
    for f in ff.FIXTURES:
        assert len(f.sha256) == 64 and f.size > 0 and len(f.commit) >= 8
        assert ff.url(f) == f"https://raw.githubusercontent.com/bitcraze/crazyflie-firmware/{f.commit}/{f.path}"


def test_that_a_download_with_the_right_digest_is_placed_under_its_name(tmp_path):
    base, (f,) = _served(tmp_path, {"log05": b"\xbc\x02\x00real bytes"})
    dest = tmp_path / "fixtures"
    assert ff.fetch(f, dest, base) == "fetched"
    assert (dest / "log05").read_bytes() == b"\xbc\x02\x00real bytes"
    assert sorted(p.name for p in dest.iterdir()) == ["log05"]  # no .part left behind
    assert ff.fetch(f, dest, base) == "kept"


def test_that_a_download_with_another_digest_is_refused_and_nothing_is_written(tmp_path):
    base, (f,) = _served(tmp_path, {"log00": b"original"})
    dest = tmp_path / "fixtures"
    tampered = dataclasses.replace(f, sha256="0" * 64)
    with pytest.raises(ff.FixtureError, match=r"^log00: the download is not the expected file \(sha256 "):
        ff.fetch(tampered, dest, base)
    assert not dest.exists() or not any(dest.iterdir())


def test_that_a_cut_download_is_refused_by_its_size(tmp_path):
    base, (f,) = _served(tmp_path, {"log30": b"cut short"})
    longer = dataclasses.replace(f, size=f.size + 100)
    with pytest.raises(ff.FixtureError, match=r"log30: .*\(9 bytes, want 109\)"):
        ff.fetch(longer, tmp_path / "fixtures", base)


def test_that_a_wrong_file_already_in_place_is_replaced_and_a_right_one_kept(tmp_path):
    base, (f,) = _served(tmp_path, {"log05": b"good"})
    dest = tmp_path / "fixtures"
    dest.mkdir()
    (dest / "log05").write_bytes(b"stale")
    assert ff.fetch(f, dest, base) == "fetched" and (dest / "log05").read_bytes() == b"good"


def test_that_an_unreachable_source_is_one_line_naming_the_file_and_url(tmp_path):
    f = ff.Fixture("log05", "c" * 40, "missing/log05", 4, "0" * 64)
    with pytest.raises(ff.FixtureError, match=r"^log05: cannot download file://.*/missing/log05: "):
        ff.fetch(f, tmp_path / "fixtures", (tmp_path / "nowhere").as_uri())


def test_that_the_command_places_every_file_then_exits_0_and_a_bad_one_exits_2_in_one_line(tmp_path):
    # the real names, sizes and digests, served from the very files a checkout already reads when
    # they are there; otherwise the failure path alone (the real bytes are not invented here)
    dest = tmp_path / "dest"
    run = [sys.executable, str(SCRIPT), "--dest", str(dest), "--base-url", (tmp_path / "nowhere").as_uri()]
    bad = subprocess.run(run, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
    assert bad.stderr.startswith("fixtures: log05: cannot download ") and "Traceback" not in bad.stderr
    from logs_fixtures import FIXTURES, FLIGHT_CSV

    def local(f: ff.Fixture) -> Path:
        return FLIGHT_CSV if f.name == FLIGHT_CSV.name else FIXTURES / f.name

    if not all(local(f).is_file() for f in ff.FIXTURES):
        pytest.skip(f"the real logs are not in {FIXTURES} (make fixtures) to serve them locally")
    mirror = tmp_path / "mirror"
    for f in ff.FIXTURES:
        (mirror / f.commit / f.path).parent.mkdir(parents=True, exist_ok=True)
        (mirror / f.commit / f.path).write_bytes(local(f).read_bytes())
    good = subprocess.run([*run[:-1], mirror.as_uri()], capture_output=True, text=True, timeout=120)
    assert good.returncode == 0, good.stderr
    assert sorted(p.name for p in dest.iterdir()) == sorted(f.name for f in ff.FIXTURES)
    assert f"fixtures: all {len(ff.FIXTURES)} files in {dest}" in good.stdout
