"""`flipflap`: the one command line of the project.

Each subcommand lives in its own module exposing

    def add_arguments(parser: argparse.ArgumentParser) -> None
    def run(args: argparse.Namespace) -> int

This file only dispatches. It is also the one place where host_tools reaches
into sim_harness (the simulation commands), so the package direction stays
host_tools <- sim_harness everywhere else.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import sys
from typing import NoReturn, Sequence

from host_tools.errors import UsageError

# (command, module, one-line help). A module that does not exist yet is left
# out of the parser rather than failing at import.
COMMANDS: tuple[tuple[str, str, str], ...] = (
    ("demo", "host_tools.cli.demo", "run the core over a scripted impact and print its phases"),
    ("log", "host_tools.cli.log", "inspect or convert a flight log (info, convert)"),
    ("analyze", "host_tools.cli.analyze", "segment phases and compute per-trial metrics"),
    ("replay", "host_tools.cli.replay", "run a flight log's IMU through the core: detections and margin"),
    ("compare", "host_tools.cli.compare", "score a flight against the model: its conditions rerun, or a simulated trial"),
    ("plot", "host_tools.cli.plot", "plot flights (and a simulated trial) to PNG/SVG"),
    ("animate", "host_tools.cli.animate", "animate a recording or flight log (GIF/MP4), or draw its poses"),
    ("fly", "host_tools.cli.fly", "run a perching trial over the radio and record it"),
    ("flash", "host_tools.cli.flash", "flash a firmware image with cfloader"),
    ("vehicle", "host_tools.cli.vehicle", "serve a rehearsal Crazyflie on loopback for fly, with link faults"),
    ("sim", "host_tools.cli.sim", "simulate one perching trial"),
    ("paper", "host_tools.cli.paper", "reproduce the paper's modelling results"),
    ("model", "host_tools.cli.model", "evaluate the simplified model (zero-ke state)"),
    ("sweep", "host_tools.cli.sweep", "Monte Carlo sweep of the perching envelope"),
    ("tune", "host_tools.cli.tune", "search gains for the highest reliable perch speed"),
    ("sitl", "host_tools.cli.sitl", "run the app's firmware C at 1 kHz against firmware models on a scenario"),
    ("plan", "host_tools.cli.plan", "predict the approach a setting flies, or the setting for a wanted speed"),
    ("calibrate", "host_tools.cli.calibrate", "measure a vehicle profile from its own logs"),
)


class _OneLineParser(argparse.ArgumentParser):
    """argparse prints its usage block before an error; the project's rule is one line, exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} -h)\n")


class _Version(argparse.Action):
    """--version, looked up only when asked: importlib.metadata costs every other command 40 ms."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:  # noqa: ANN001
        print(f"flipflap {_version()}")  # stdout, as argparse's own version action does
        parser.exit(0)


def _version() -> str:
    """The installed distribution's version (pyproject.toml), or say it is not installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("flipflap")
    except PackageNotFoundError:
        return "(not installed: run from a source tree)"


def _available() -> list[tuple[str, str, str]]:
    return [c for c in COMMANDS if importlib.util.find_spec(c[1]) is not None]


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser; with `only`, import just that command's module.

    Importing one module per run keeps start-up quick and keeps one broken
    command from taking the others down; `only=None` wires every command
    (tests use it to check they all load).
    """
    parser = _OneLineParser(
        prog="flipflap", description="Flip-and-flap perching toolkit for the Crazyflie 2.0."
    )
    parser.add_argument("--version", action=_Version, nargs=0, help="print the installed version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name, module_name, help_text in _available():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if only is None or name == only:
            module = importlib.import_module(module_name)
            module.add_arguments(p)
            p.set_defaults(_run=module.run)
    return parser


def _selected_command(argv: Sequence[str]) -> str | None:
    return next((a for a in argv if not a.startswith("-")), None)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    selected = _selected_command(argv)
    try:
        # A command module may compile the core on import (sweep, tune): a missing compiler or
        # source is then the user's to fix, one line, not a traceback from the parser's building.
        parser = build_parser(only=selected or "")
    except UsageError as exc:
        print(f"flipflap {selected}: error: {exc}", file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except UsageError as exc:
        # One line, exit 2: bad input is the user's to fix, not a traceback.
        print(f"flipflap {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # `flipflap analyze ... | head`: the reader left; nothing to report.
        # Point stdout at /dev/null so the interpreter's final flush is quiet.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        print(f"flipflap {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
