"""The docs as a new user meets them: every ```sh block of README.md and docs/*.md runs as written, in
order per page, from the repository root (a temporary folder holding the repository's entries, so
every output lands under it); a ```text block marked as printed by the block above matches what it
printed; and every relative link points at a file that exists.

Commands that need hardware, a radio or a firmware checkout, and long studies, are ```text blocks:
shown, not run (docs/cli.md says so per page)."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = ["README.md", *(str(p.relative_to(ROOT)) for p in sorted((ROOT / "docs").glob("*.md")))]
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.M | re.S)
PRINTED = "<!-- printed by the sh block above"
#: Pages other developers write in parallel: a link to one of them may point nowhere yet.
PARALLEL_PAGES = {"safety.md", "detector.md", "model.md", "vehicles.md", "rehearsal.md", "statistics.md", "testing.md"}
#: Never run from inside the suite: the suite itself.
NOT_HERE = ("make test",)


def blocks(rel: str) -> list[tuple[str, str, int]]:
    """(language, body, offset) of every fenced block, in order."""
    text = (ROOT / rel).read_text()
    return [(m.group(1), m.group(2), m.start()) for m in FENCE.finditer(text)]


def sh_blocks(rel: str) -> list[str]:
    return [body for lang, body, _ in blocks(rel) if lang == "sh"]


def _sandbox(tmp: Path) -> Path:
    """The repository's entries linked into tmp: commands read it in place and write under tmp."""
    for entry in ROOT.iterdir():
        if entry.name not in ("out", ".git", ".pytest_cache") and not entry.name.startswith(".flipflap"):
            (tmp / entry.name).symlink_to(entry)
    return tmp


def test_that_the_pages_with_commands_are_found():
    assert "README.md" in PAGES and any(sh_blocks(p) for p in PAGES)


def test_that_no_sh_block_runs_the_test_suite_from_inside_it():
    for rel in PAGES:
        for body in sh_blocks(rel):
            assert not any(line.strip().startswith(NOT_HERE) for line in body.splitlines()), rel


@pytest.mark.parametrize("rel", [p for p in PAGES if sh_blocks(p)])
def test_that_every_sh_block_of_the_page_runs_as_written_in_order(rel, tmp_path):
    if not (ROOT / ".venv" / "bin" / "flipflap").exists():
        pytest.skip("no .venv: run `make setup` first (the docs' commands are written for it)")
    script = "\n".join(["set -euo pipefail", *sh_blocks(rel)])
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    r = subprocess.run(["bash", "-c", script], cwd=_sandbox(tmp_path), capture_output=True, text=True,
                       env=env, timeout=600)
    assert r.returncode == 0, f"{rel}: exit {r.returncode}\n{r.stderr[-2000:]}"
    text = (ROOT / rel).read_text()
    for lang, body, at in blocks(rel):
        marker = text.rfind("\n", 0, at - 1)
        if lang == "text" and text[marker + 1:at].startswith(PRINTED):
            for line in body.splitlines():
                for piece in (p.strip() for p in line.split("...")):
                    assert piece in r.stdout, f"{rel}: {piece!r} is not what the command printed"


LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("rel", PAGES)
def test_that_every_relative_link_points_at_a_file(rel):
    base = (ROOT / rel).parent
    for target in LINK.findall((ROOT / rel).read_text()):
        if "://" in target:
            continue
        path = (base / target).resolve()
        if not path.exists() and path.name in PARALLEL_PAGES:
            continue  # written in parallel; the coordinator lands it
        assert path.exists(), f"{rel}: link to {target}, no such file"


def test_that_the_readme_is_a_front_page():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 300
    for must in ("python3-dev", "make run", "make test", "Your first flight", "docs/simulate.md",
                 "docs/envelope.md", "docs/flying.md", "docs/cli.md", "docs/model.md", "docs/logs.md"):
        assert must in text, must
