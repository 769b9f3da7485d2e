"""Coverage of the maximum-perch-speed interval on data whose truth is known (sim_harness.studies.coverage).

Every shape at 10, 20 and 40 trials per speed, 1000 data sets each, v90 and v50 from the same
fits: coverage (median interval width, m/s). Fails (exit 1) when a row differs from the table in
docs/statistics.md, or when a cell at 20 trials or more covers under 0.93. `--quick`: the four
logistic shapes at 20 trials only (seconds; the sharp edge's unpooled fits take minutes).
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from sim_harness.studies.coverage import SHAPES, coverage, table_line  # noqa: E402

TRIAL_COUNTS = (10, 20, 40)
FLOOR = 0.93


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    doc = (ROOT / "docs" / "statistics.md").read_text()
    bad = 0
    for shape in SHAPES:
        if quick and shape.scatter:
            continue
        for n in ((20,) if quick else TRIAL_COUNTS):
            c = coverage(shape, n)
            line = table_line(c[0.9], c[0.5])
            note = ""
            if line not in doc:
                note, bad = "  <- not the figure docs/statistics.md quotes", bad + 1
            if n >= 20 and min(c[0.9].rate, c[0.5].rate) < FLOOR:
                note, bad = f"  <- under {FLOOR}", bad + 1
            print(line + note, flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
