"""Output folders of the commands that write one (sim -o, paper --out) and output files (plot -o,
animate -o, log convert -o): created or checked up front, one --force rule for all."""

from __future__ import annotations

from pathlib import Path

from host_tools.errors import UsageError
from host_tools.folders import ensure_folder


def writable_dir(text: str, flag: str) -> Path:
    """The folder `text`, created when missing; UsageError naming `flag` when it cannot be written.

    Checked before anything runs, so a trial or a report is never computed only to be lost."""
    return ensure_folder(Path(text), f"{flag} {text}")


#: The help of every command's --force that replaces an output file.
FORCE_HELP = "replace OUT if it exists"


def new_file(text: str, flag: str, force: bool) -> Path:
    """The output file `text`; UsageError naming `flag` when it exists and `force` is not given
    (every command refuses to overwrite the same way)."""
    p = Path(text)
    if p.exists() and not force:
        raise UsageError(f"{flag} {text}: exists; choose another or add --force")
    return p
