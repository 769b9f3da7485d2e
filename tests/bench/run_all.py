"""Run every benchmark script in this folder (bench_*.py) and print their figures.

Benchmarks print numbers; they never pass or fail on speed (tests do not time).
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path


def main() -> int:
    here = Path(__file__).resolve().parent
    sys.path.insert(0, str(here.parent.parent))
    failed = 0
    for script in sorted(here.glob("bench_*.py")):
        print(f"== {script.stem} ==", flush=True)
        try:
            runpy.run_path(str(script), run_name="__main__")
        except SystemExit as exc:
            if exc.code not in (0, None):
                failed += 1
        print(flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
