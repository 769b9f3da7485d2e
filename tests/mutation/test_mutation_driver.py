"""The mutation driver's own rules, on small files: an anchor that moved is an error, never a pass."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from catalog import C_MUTANTS, PY_AREAS, CMutant, PyArea  # noqa: E402  (found through the line above)
from run import AnchorError, Result, check_anchors, mutant_key, mutate, report  # noqa: E402

M = CMutant("flip", "src/a.c", "x > y", "x < y", ("tests",), "a comparison flipped")


def test_that_a_mutant_replaces_its_anchor_once():
    assert mutate("if (x > y) {\n", M) == "if (x < y) {\n"


@pytest.mark.parametrize("text, count", [("if (x >= y) {\n", 0), ("x > y; x > y;\n", 2)])
def test_that_an_anchor_missing_or_repeated_is_an_error_naming_the_file_and_mutant(text, count):
    with pytest.raises(AnchorError, match=rf"src/a.c: mutant flip: anchor 'x > y' found {count} times"):
        mutate(text, M)


def test_that_check_anchors_names_each_mutant_whose_code_moved(tmp_path: Path):
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "a.c").write_text("if (x >= y) {\n")
    gone = CMutant("gone", "src/b.c", "z", "w", ("tests",), "")
    errors = check_anchors(tmp_path, (M, gone))
    assert len(errors) == 2
    assert errors[0].startswith("src/a.c: mutant flip:") and errors[1] == "src/b.c: mutant gone: file not found"


def test_that_every_catalogued_anchor_names_a_file_of_the_project_and_differs_from_its_replacement():
    root = Path(__file__).resolve().parents[2]
    assert len({m.name for m in C_MUTANTS}) == len(C_MUTANTS)
    for m in C_MUTANTS:
        assert (root / m.path).is_file(), m.path
        assert m.anchor != m.replacement and m.tests, m.name
        assert all((root / t).exists() for t in m.tests), m.name
    for a in PY_AREAS:
        assert (root / a.path).is_file() and all((root / t).exists() for t in a.tests), a.name


def test_that_a_python_survivor_is_named_by_its_function_and_lines_not_by_mutmuts_number():
    area = PyArea("outcome", "sim_harness/trial/outcome.py", ("sim_harness.trial.outcome.*",), ("tests",))
    diff = ("--- sim_harness/trial/outcome.py\n+++ sim_harness/trial/outcome.py\n@@ -1,3 +1,3 @@\n"
            "     a = 1\n-    if  x > 0:\n+    if x >= 0:\n")
    key = mutant_key(area, "sim_harness.trial.outcome.x_classify__mutmut_17", diff)
    assert key == "sim_harness/trial/outcome.py:classify: if x > 0: -> if x >= 0:"
    method = mutant_key(area, "sim_harness.trial.outcome.xǁGuardǁrestore__mutmut_3", diff)
    assert method.startswith("sim_harness/trial/outcome.py:Guard.restore: ")


def test_that_the_report_fails_on_an_unexplained_survivor_and_on_errors_but_not_on_kills():
    killed = Result("C", "a", "killed", "")
    survived = Result("C", "b", "survived", "", key="C:not-a-reviewed-mutant")
    assert report([killed], [], 1.0)[1] == 0
    lines, code = report([killed, survived], [], 1.0)
    assert code == 1 and "  UNEXPLAINED C:not-a-reviewed-mutant" in lines
    assert report([killed], ["src/a.c: mutant flip: anchor 'x > y' found 0 times"], 1.0)[1] == 2
    assert report([Result("C", "t", "not run (qemu-system-arm missing)", "")], [], 1.0)[1] == 1
