"""The impact detector's figures (printed, never asserted): the evidence tables of docs/detector.md and
issue 20 item 6's envelope with the 100 Hz cut and with the 1 kHz cut watch, side by side; then the
cut watch's cost on the emulated-STM32 is in bench_target.py. Run by `make bench` or on its own.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from sim_harness.studies import cut_watch, detector_evidence  # noqa: E402


def main() -> int:
    t0 = time.process_time()
    print("== detector evidence: softest contact by the deadline vs aggressive flight (watch, 1 kHz) ==")
    print(detector_evidence.report())
    print("== envelope: 100 Hz cut vs 1 kHz cut watch ==")
    print(cut_watch.report())
    print(f"({time.process_time() - t0:.1f} s CPU)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
