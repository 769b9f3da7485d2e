"""`make fixtures`: the real uSD logs (and the 500 Hz flight CSV) the tests read, from their public source, checked by sha256.

    python tests/support/fetch_fixtures.py [--dest DIR] [--base-url URL]

The files are real Crazyflie uSD-card-deck logs kept in bitcraze/crazyflie-firmware (GPL-3.0), each
fetched at a fixed commit (so its bytes never change) into the folder the tests read
(tests/support/logs_fixtures.py: FLIPFLAP_FIXTURES, else the first existing of shared/usdlog-fixtures
beside the project root and fixtures/usdlog inside it; the download goes to FLIPFLAP_FIXTURES or
fixtures/usdlog, which git ignores). The repository never carries them. A file already there
with the right digest is kept; a download is written beside its place and moved there only once
its size and sha256 match, so a bad or cut download leaves nothing behind. Exit 0 when every file
is in place, 2 with one line naming the file and what was wrong.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import sys
import urllib.request
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from logs_fixtures import DOWNLOAD_DIR, FIXTURES_ENV  # noqa: E402  (found through the line above)

SOURCE = "https://raw.githubusercontent.com/bitcraze/crazyflie-firmware"


@dataclass(frozen=True)
class Fixture:
    """One file: its name in the fixtures folder, where it lives upstream, its size and digest."""

    name: str
    commit: str
    path: str
    size: int
    sha256: str


# Commits: log05 on master, log00 on rik/lh_data_tools_dump, log30 on rik/lighthouse-ekf-orientation
# (the commit that added blob 61b4f768), the config at the pinned firmware commit 2a18fc29, the 500 Hz
# flight CSV (tools/param_est) at the commit that added it ("INDI position controller").
FIXTURES: tuple[Fixture, ...] = (
    Fixture("log05", "d5709cdb62dd3309bc257a4a4c04e978d814980e", "test_python/fixtures/kalman_core/log05",
            579402, "465a92a058fd8cc3726e76cb0b558f6faa56d881fea06d13186053149b842341"),
    Fixture("log00", "48cdcb1808f05b1bfd85fb65f39377b82765ddff", "test_python/fixtures/kalman_core/log00",
            564348, "be6ded53aa80b703896a318ee0668f32c515ae9da5422259a817cd270bdcd877"),
    Fixture("log30", "9ec3d71f8f8d4b5b4e22bb1216b44afad9f4fcc0", "test_python/fixtures/kalman_core/log30",
            3371455, "00dd060895505295907ff71136a79aaa06eacf862d8fdadfd26ea15d2ccab295"),
    Fixture("config_example.txt", "2a18fc29", "tools/usdlog/config.txt",
            429, "faf41a7db6833adc870623d3b43c5690d49175e905cf57d9b5869bd196833e02"),
    Fixture("data_1901.csv", "c4beeafb6b57a24f410a5dfcbe256f8d9155e5f0", "tools/param_est/data_1901.csv",
            1901255, "a1b774f5845f51487e483702bb87b94c78a880f547b5dce167bb501b254b8f4c"),
)


class FixtureError(Exception):
    """A fixture could not be fetched or does not match its size and digest."""


def problem(data: bytes, f: Fixture) -> str | None:
    """What is wrong with data as f, or None when size and sha256 match."""
    if len(data) != f.size:
        return f"{len(data)} bytes, want {f.size}"
    digest = hashlib.sha256(data).hexdigest()
    if digest != f.sha256:
        return f"sha256 {digest}, want {f.sha256}"
    return None


def url(f: Fixture, base_url: str = SOURCE) -> str:
    return f"{base_url.rstrip('/')}/{f.commit}/{f.path}"


def place(data: bytes, f: Fixture, dest: Path) -> Path:
    """data written as dest/f.name once it matches f; FixtureError (and nothing written) otherwise."""
    why = problem(data, f)
    if why is not None:
        raise FixtureError(f"{f.name}: the download is not the expected file ({why})")
    dest.mkdir(parents=True, exist_ok=True)
    part = dest / (f.name + ".part")
    part.write_bytes(data)
    os.replace(part, dest / f.name)
    return dest / f.name


def fetch(f: Fixture, dest: Path, base_url: str = SOURCE, timeout_s: float = 60.0) -> str:
    """f in dest, downloaded unless already there and valid: 'kept' or 'fetched'."""
    target = dest / f.name
    if target.is_file() and problem(target.read_bytes(), f) is None:
        return "kept"
    source = url(f, base_url)
    try:
        with urllib.request.urlopen(source, timeout=timeout_s) as response:
            data = response.read(f.size + 1)
    except (OSError, ValueError) as exc:
        raise FixtureError(f"{f.name}: cannot download {source}: {exc}") from None
    place(data, f, dest)
    return "fetched"


def default_dest() -> Path:
    return Path(os.environ.get(FIXTURES_ENV) or DOWNLOAD_DIR)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--dest", type=Path, default=None, help=f"folder (default ${FIXTURES_ENV}, else {DOWNLOAD_DIR.name})")
    ap.add_argument("--base-url", default=SOURCE, help="where <commit>/<path> are served")
    args = ap.parse_args(argv)
    dest = args.dest if args.dest is not None else default_dest()
    for f in FIXTURES:
        try:
            how = fetch(f, dest, args.base_url)
        except FixtureError as exc:
            print(f"fixtures: {exc}", file=sys.stderr)
            return 2
        print(f"fixtures: {f.name} {how} ({f.size} bytes, sha256 ok)")
    print(f"fixtures: all {len(FIXTURES)} files in {dest}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
