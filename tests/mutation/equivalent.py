"""Survivors of `make mutants` that no test can tell from the original, each with the argument why.

Keyed as the driver names a survivor (tests/mutation/run.py, mutant_key): "C:<name>" for the C
set, "<module path>:<function>: <old line> -> <new line>" for mutmut's. A key that no longer
occurs is harmless; a survivor missing here fails the run.
"""

from __future__ import annotations

EQUIVALENT: dict[str, str] = {
    "C:add-sat-boundary": (
        "ffQ16AddSat with `a >= INT32_MAX - b` saturates also when a + b == INT32_MAX exactly, and "
        "then returns INT32_MAX, which is a + b: the same value for every input."),
}
