"""Build the bare-metal target image, replay a golden file on it under QEMU, parse what it prints.

Shared by tests/target/test_target.py and tests/bench/bench_target.py. The build and the QEMU
command line live in firmware_app/mk/target.mk (`make target-image`, `make target-run`), so the
test, the benchmark and `make target-test` run the very same thing.
"""

from __future__ import annotations

import re
import shlex
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TOOLS = ("make", "arm-none-eabi-gcc", "qemu-system-arm")


def missing_tool() -> str | None:
    """The first tool (or the newlib semihosting specs) this machine lacks, or None."""
    for tool in TOOLS:
        if shutil.which(tool) is None:
            return tool
    specs = subprocess.run(
        ["arm-none-eabi-gcc", "-print-file-name=rdimon.specs"], capture_output=True, text=True, check=False
    ).stdout.strip()
    if not Path(specs).is_file():
        return "rdimon.specs (libnewlib-arm-none-eabi)"
    return None


@dataclass(frozen=True)
class TargetRun:
    """One QEMU run of the image: exit status, console text and the figures it printed."""

    returncode: int
    output: str
    ticks_matched: int | None
    ticks_total: int | None
    vectors: int | None
    counts_per_kilo_insn: int | None
    core_worst: int | None
    core_median: int | None
    both_worst: int | None
    both_median: int | None
    watch_worst: int | None = None  # ffCoreWatch's worst instructions per 1 kHz sample
    watch_samples: int | None = None

    def mismatches(self) -> list[str]:
        return [line for line in self.output.splitlines() if "MISMATCH" in line]


def _make(*args: str, timeout_s: float = 180.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["make", "--no-print-directory", "-s", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )


def build_image(build_dir: Path, std: str = "c11") -> Path:
    """Compile the image into build_dir; raises RuntimeError with the compiler's output."""
    proc = _make("target-image", f"TARGET_BUILD={build_dir}", f"TARGET_STD={std}")
    if proc.returncode != 0:
        raise RuntimeError(f"make target-image failed:\n{proc.stdout}\n{proc.stderr}")
    return build_dir / "ff_target.elf"


def run_image(elf: Path, golden: Path, qemu_extra: str = "") -> TargetRun:
    """Replay golden on the image under QEMU: the command of `make target-run`, run directly so
    the image's exit status (0 matched, 1 mismatch, 2 bad file) is not folded into make's 2."""
    cmd = _make("target-run-command", f"TARGET_ELF={elf}", f"TARGET_GOLDEN={golden}", f"TARGET_QEMU_EXTRA={qemu_extra}")
    if cmd.returncode != 0:
        raise RuntimeError(f"make target-run-command failed:\n{cmd.stderr}")
    proc = subprocess.run(shlex.split(cmd.stdout), cwd=ROOT, capture_output=True, text=True, check=False)
    return parse_run(proc.returncode, proc.stdout + proc.stderr)


def _int(pattern: str, text: str, group: int = 1) -> int | None:
    m = re.search(pattern, text)
    return int(m.group(group)) if m else None


def parse_run(returncode: int, output: str) -> TargetRun:
    ticks = re.search(r"target-test: (\d+)/(\d+) ticks matched in (\d+) vectors", output)
    return TargetRun(
        returncode=returncode,
        output=output,
        ticks_matched=int(ticks.group(1)) if ticks else None,
        ticks_total=int(ticks.group(2)) if ticks else None,
        vectors=int(ticks.group(3)) if ticks else None,
        counts_per_kilo_insn=_int(r"target-calibration: (\d+) SysTick counts per 1000", output),
        core_worst=_int(r"ffCoreStep worst (\d+) median", output),
        core_median=_int(r"ffCoreStep worst \d+ median (\d+)", output),
        both_worst=_int(r"ffAdapterSampleFromSi\+ffCoreStep worst (\d+) median", output),
        both_median=_int(r"ffAdapterSampleFromSi\+ffCoreStep worst \d+ median (\d+)", output),
        watch_worst=_int(r"ffCoreWatch worst (\d+) over", output),
        watch_samples=_int(r"ffCoreWatch worst \d+ over (\d+) samples", output),
    )


def traced_step_insns(elf: Path, golden: Path, log: Path) -> tuple[TargetRun, list[int]]:
    """Run with one instruction per translation block and QEMU's exec trace: every trace line is
    one executed instruction. Returns the run and, per ffCoreStep call, the instructions from its
    entry up to and including its return (an independent count of what SysTick measures)."""
    run = run_image(elf, golden, qemu_extra=f"-singlestep -d exec,nochain -D {log}")
    symbols = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True, check=True).stdout
    entry = next(int(line.split()[0], 16) for line in symbols.splitlines() if line.endswith(" ffCoreStep"))
    disasm = subprocess.run(["arm-none-eabi-objdump", "-d", str(elf)], capture_output=True, text=True, check=True).stdout
    returns = set()
    for line in disasm.splitlines():
        m = re.match(r"\s*([0-9a-f]+):\s+([0-9a-f]{4}) ([0-9a-f]{4})\s+bl\s+[0-9a-f]+ <ffCoreStep>", line)
        if m:
            returns.add(int(m.group(1), 16) + 4)
    pc_re = re.compile(r"^Trace \d+: 0x[0-9a-f]+ \[[0-9a-f]+/([0-9a-f]+)/")
    counts: list[int] = []
    inside = None
    with open(log) as fh:
        for line in fh:
            m = pc_re.match(line)
            if not m:
                continue
            pc = int(m.group(1), 16)
            if inside is None:
                if pc == entry:
                    inside = 0
            elif pc in returns:
                counts.append(inside)
                inside = None
                continue
            if inside is not None:
                inside += 1
    return run, counts
