"""`make mutants`: mutate the code, run each mutant's area tests, report every survivor.

    python tests/mutation/run.py [--c-only | --py-only] [--only NAME ...] [--out DIR]

Works on a copy of the checkout (tracked and new files) under DIR (default build/mutants), so the
checkout itself is never touched and an interrupted run leaves nothing mutated. The C set
(catalog.C_MUTANTS) is applied one mutant at a time, each rebuilding the cffi extension from the
copy's sources; the Python areas (catalog.PY_AREAS) run through mutmut. A survivor is either
listed in equivalent.py with the argument why no test can tell it from the original, or
unexplained; the run exits 1 on any unexplained survivor, 2 on an anchor that no longer matches
or an area whose tests fail unmutated. The report goes to DIR/report.txt and stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path[:0] = [str(HERE), str(HERE.parent / "support")]

from catalog import C_MUTANTS, PY_AREAS, CMutant, PyArea  # noqa: E402  (found through the line above)
from equivalent import EQUIVALENT  # noqa: E402
from logs_fixtures import FIXTURES, FIXTURES_ENV  # noqa: E402

ROOT = HERE.parents[1]


class AnchorError(Exception):
    """A mutant's anchor is missing from its file or occurs more than once."""


@dataclass(frozen=True)
class Result:
    """One mutant's fate: killed, survived, timeout, not run; key names a Python survivor for equivalent.py."""

    area: str
    name: str
    status: str
    what: str
    key: str = ""


def mutate(text: str, m: CMutant) -> str:
    """text with m's anchor replaced; AnchorError unless the anchor occurs exactly once."""
    count = text.count(m.anchor)
    if count != 1:
        raise AnchorError(f"{m.path}: mutant {m.name}: anchor {m.anchor!r} found {count} times (want exactly once); "
                          "update tests/mutation/catalog.py to the current code")
    return text.replace(m.anchor, m.replacement)


def check_anchors(root: Path, mutants: tuple[CMutant, ...]) -> list[str]:
    """One line per mutant whose anchor does not occur exactly once in root's copy of its file."""
    errors = []
    for m in mutants:
        path = root / m.path
        if not path.is_file():
            errors.append(f"{m.path}: mutant {m.name}: file not found")
            continue
        try:
            mutate(path.read_text(), m)
        except AnchorError as exc:
            errors.append(str(exc))
    return errors


def checkout_files(root: Path) -> list[str]:
    """Tracked and new (not ignored) files of the checkout, as relative paths."""
    out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=root,
                         capture_output=True, check=True).stdout
    return [p for p in out.decode().split("\0") if p and (root / p).is_file()]


def copy_checkout(root: Path, dest: Path) -> Path:
    """A fresh copy of the checkout's files at dest."""
    if dest.exists():
        shutil.rmtree(dest)
    for rel in checkout_files(root):
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(root / rel, target)
    return dest


def fixtures_env() -> dict[str, str]:
    env = dict(os.environ)
    env[FIXTURES_ENV] = str(FIXTURES.resolve())  # the copy is not where the checkout is: name the real logs
    return env


def pytest_env(copy: Path) -> dict[str, str]:
    """The copy's packages first, so its mutated sources are the ones built and imported."""
    env = fixtures_env()
    env["PYTHONPATH"] = str(copy) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def run_pytest(copy: Path, tests: tuple[str, ...], timeout_s: float) -> str:
    """'passed', 'failed' or 'timeout' for the tests in the copy (first failure stops them)."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests]
    try:
        proc = subprocess.run(cmd, cwd=copy, env=pytest_env(copy), capture_output=True, text=True,
                              timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired:
        return "timeout"
    return "passed" if proc.returncode == 0 else "failed"


def run_c(copy: Path, mutants: tuple[CMutant, ...]) -> tuple[list[Result], list[str]]:
    """Each C mutant applied to the copy in turn (restored after), with its tests run."""
    results: list[Result] = []
    errors: list[str] = []
    baseline_s: dict[tuple[str, ...], float] = {}
    for m in mutants:
        missing = [tool for tool in m.needs if shutil.which(tool) is None]
        if missing:
            results.append(Result("C", m.name, f"not run ({', '.join(missing)} missing)", m.what))
            continue
        if m.tests not in baseline_s:
            t0 = time.monotonic()
            if run_pytest(copy, m.tests, 3600.0) != "passed":
                errors.append(f"{' '.join(m.tests)}: the tests fail on the unmutated code: nothing to measure")
                baseline_s[m.tests] = -1.0
                continue
            baseline_s[m.tests] = time.monotonic() - t0
        if baseline_s[m.tests] < 0:
            continue
        path = copy / m.path
        original = path.read_text()
        path.write_text(mutate(original, m))
        try:
            # a mutant that loops for ever is killed by its time-out; rebuilding the extension adds a little
            status = run_pytest(copy, m.tests, max(120.0, 5 * baseline_s[m.tests]))
        finally:
            path.write_text(original)
        results.append(Result("C", m.name, {"failed": "killed", "timeout": "killed (timeout)",
                                            "passed": "survived"}[status], m.what, key=f"C:{m.name}"))
    return results, errors


MUTMUT_SECTION = "\n[tool.mutmut]\n"


def mutmut_config(area: PyArea) -> str:
    paths = ", ".join(json.dumps(t) for t in area.tests)
    return (f"{MUTMUT_SECTION}source_paths = [{json.dumps(area.path)}]\n"
            'also_copy = ["host_tools", "sim_harness", "firmware_app"]\n'
            f"pytest_add_cli_args_test_selection = [{paths}]\n"
            # messages are not behaviour: their wording is checked where it matters by exact tests
            'disable_mutation_types = ["string"]\n'
            # each mutant in a process no test has touched: the tests start Dask clusters, process
            # pools and cffi builds, which a fork of the statistics run would inherit
            'process_isolation = "forkserver"\n')


def mutant_key(area: PyArea, name: str, diff: str) -> str:
    """A survivor's stable name: its function and the changed lines (mutmut's numbers move with the code)."""
    function = re.sub(r"__mutmut_\d+$", "", name.rsplit(".", 1)[-1])
    function = re.sub(r"^x[_ǁ]", "", function).replace("ǁ", ".")
    removed = [" ".join(line[1:].split()) for line in diff.splitlines() if line.startswith("-") and not line.startswith("---")]
    added = [" ".join(line[1:].split()) for line in diff.splitlines() if line.startswith("+") and not line.startswith("+++")]
    return f"{area.path}:{function}: {' / '.join(removed)} -> {' / '.join(added)}"


# One process for all of an area's diffs: `mutmut show` per survivor costs a second and a half each.
_DIFFS = """
import json, sys
from mutmut.mutation.diff_apply import get_diff_for_mutant
out = {}
for name in json.load(sys.stdin):
    try:
        out[name] = get_diff_for_mutant(name)
    except Exception:  # noqa: BLE001 - the caller falls back to `mutmut show` for this one
        pass
print(json.dumps(out))
"""


def survivor_diffs(copy: Path, env: dict[str, str], names: list[str]) -> dict[str, str]:
    """{mutant name: unified diff} through mutmut's own diff (an internal of mutmut 3); {} if it fails."""
    proc = subprocess.run([sys.executable, "-c", _DIFFS], cwd=copy, env=env, input=json.dumps(names),
                          capture_output=True, text=True, check=False)
    try:
        return json.loads(proc.stdout.strip().splitlines()[-1]) if proc.returncode == 0 else {}
    except (IndexError, ValueError):
        return {}


def run_py(out: Path, areas: tuple[PyArea, ...]) -> tuple[list[Result], list[str]]:
    from mutmut.stats import status_by_exit_code

    results: list[Result] = []
    errors: list[str] = []
    mutmut = [sys.executable, "-m", "mutmut"]
    for area in areas:
        copy = copy_checkout(ROOT, out / f"py-{area.name}")
        pyproject = copy / "pyproject.toml"
        pyproject.write_text(pyproject.read_text() + mutmut_config(area))
        # No PYTHONPATH: mutmut runs the tests in its mutants/ folder, first on sys.path; the copy's
        # own (unmutated) packages ahead of it would make every mutant "survive".
        env = fixtures_env()
        proc = subprocess.run([*mutmut, "run", *area.patterns], cwd=copy, env=env, capture_output=True, text=True,
                              check=False)
        meta = copy / "mutants" / (area.path + ".meta")
        if proc.returncode != 0 or not meta.is_file():
            tail = (proc.stdout + proc.stderr).strip().splitlines()[-3:]
            errors.append(f"{area.name}: mutmut failed (exit {proc.returncode}): {' | '.join(tail)}")
            continue
        codes = json.loads(meta.read_text())["exit_code_by_key"]
        codes = {name: code for name, code in codes.items()
                 if any(re.fullmatch(p.replace(".", r"\.").replace("*", ".*"), name) for p in area.patterns)}
        diffs = survivor_diffs(copy, env, [n for n, c in codes.items() if status_by_exit_code[c] in ("survived", "no tests")])
        for name, code in sorted(codes.items()):
            status = status_by_exit_code[code]
            if status in ("survived", "no tests"):
                diff = diffs.get(name)
                if diff is None:
                    diff = subprocess.run([*mutmut, "show", name], cwd=copy, env=env, capture_output=True, text=True,
                                          check=False).stdout
                results.append(Result(area.name, name, "survived" if status == "survived" else "survived (no tests)",
                                      "", key=mutant_key(area, name, diff)))
            elif status in ("killed", "timeout", "segfault", "caught by type check"):
                results.append(Result(area.name, name, "killed" if status == "killed" else f"killed ({status})", ""))
            else:
                errors.append(f"{area.name}: {name}: {status}")
    return results, errors


def report(results: list[Result], errors: list[str], elapsed_s: float) -> tuple[list[str], int]:
    lines = []
    by_area: dict[str, list[Result]] = {}
    for r in results:
        by_area.setdefault(r.area, []).append(r)
    unexplained = 0
    not_run = 0
    for area, rs in by_area.items():
        killed = sum(r.status.startswith("killed") for r in rs)
        survivors = [r for r in rs if r.status.startswith("survived")]
        lines.append(f"{area}: {len(rs)} mutants, {killed} killed, {len(survivors)} survived")
        for r in rs:
            if r.status.startswith("not run"):
                not_run += 1
                lines.append(f"  NOT RUN {r.name}: {r.status}")
        for r in survivors:
            why = EQUIVALENT.get(r.key)
            if why is None:
                unexplained += 1
                lines.append(f"  UNEXPLAINED {r.key}")
            else:
                lines.append(f"  equivalent {r.key}\n      because {why}")
    for e in errors:
        lines.append(f"ERROR {e}")
    lines.append(f"mutants: {unexplained} unexplained survivors, {len(errors)} errors, {not_run} not run, "
                 f"{elapsed_s:.0f} s")
    code = 2 if errors else (1 if unexplained or not_run else 0)
    return lines, code


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--c-only", action="store_true", help="only the C set")
    ap.add_argument("--py-only", action="store_true", help="only the Python areas")
    ap.add_argument("--only", nargs="+", default=None, help="C mutant or Python area names")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "mutants", help="scratch folder")
    args = ap.parse_args(argv)
    c_set = tuple(m for m in C_MUTANTS if args.only is None or m.name in args.only)
    py_set = tuple(a for a in PY_AREAS if args.only is None or a.name in args.only)
    unknown = set(args.only or ()) - {m.name for m in C_MUTANTS} - {a.name for a in PY_AREAS}
    if unknown:
        print(f"mutants: unknown name(s) {', '.join(sorted(unknown))}", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    errors = [] if args.py_only else check_anchors(ROOT, c_set)
    results: list[Result] = []
    if not errors:
        if not args.py_only and c_set:
            c_results, c_errors = run_c(copy_checkout(ROOT, args.out / "c"), c_set)
            results += c_results
            errors += c_errors
        if not args.c_only and py_set:
            py_results, py_errors = run_py(args.out, py_set)
            results += py_results
            errors += py_errors
    lines, code = report(results, errors, time.monotonic() - t0)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "report.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return code


if __name__ == "__main__":
    sys.exit(main())
