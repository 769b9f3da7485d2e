"""Instructions per 100 Hz tick of the core on the emulated STM32F405 (QEMU, -icount).

Counting method: QEMU runs with `-icount shift=7`, so every executed instruction advances virtual
time by exactly 128 ns; SysTick on the 168 MHz processor clock then counts 21.504 per instruction.
The image measures that ratio itself with two subs/bne loops 20000 instructions apart, reads
SysTick around each ffCoreStep (and each ffAdapterSampleFromSi) and removes the cost of the reading
pair. Counts are instructions (call and return included), not cycles, and identical on every run.
tests/target/test_target.py checks them against QEMU's own exec trace under -singlestep (one
instruction per line): they exceed the traced body of ffCoreStep by a constant 4 (argument setup
and the call).
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "target"))
sys.path.insert(0, str(ROOT))

from qemu_target import build_image, missing_tool, run_image  # noqa: E402

GOAL_INSNS = 1000
CPU_HZ = 168_000_000
TICK_HZ = 100


def main() -> int:
    missing = missing_tool()
    if missing is not None:
        print(f"skipped: {missing} not found (see .ci/run)")
        return 0
    from sim_harness.target import golden

    build = ROOT / "build" / "target-bench"
    elf = build_image(build)
    path = build / "golden.bin"
    counts = golden.write_golden(path, golden.all_vectors())
    run = run_image(elf, path)
    if run.returncode != 0 or run.core_worst is None:
        print(run.output)
        print("target run failed: figures withheld")
        return 1
    budget = CPU_HZ // TICK_HZ
    print(f"calibration: {run.counts_per_kilo_insn / 1000:.3f} SysTick counts per instruction (-icount shift=7)")
    print(f"ticks: {run.ticks_total} in {counts['vectors']} vectors, all matched the cffi build")
    print(f"ffCoreStep per tick: worst {run.core_worst} insns, median {run.core_median} insns "
          f"(goal: worst <= {GOAL_INSNS}; {'met' if run.core_worst <= GOAL_INSNS else 'NOT met'})")
    print(f"ffAdapterSampleFromSi + ffCoreStep per tick: worst {run.both_worst} insns, median {run.both_median} insns")
    print(f"worst tick as a share of the 168 MHz budget ({budget} cycles per 10 ms, ~1 insn/cycle): "
          f"{100.0 * run.core_worst / budget:.3f} % core, {100.0 * (run.both_worst or 0) / budget:.3f} % with adapter")
    for line in run.output.splitlines():
        if "worst by phase" in line or "worst:" in line or "ffCoreWatch" in line:
            print(line.replace("target-insns: ", ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
