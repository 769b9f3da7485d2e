"""The Crazyflie binding (firmware_app/src/*.c) on the host, without the firmware.

The sources compile against this folder's own declarations of the firmware API
(fw_include/) and are unit tested through recording fakes (fakes.c) by a small C
runner (test_flipflap_app.c); these tests compile and run it, check the declared
params and logs against host_tools/names.py, and check the build files.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from host_tools import names

ROOT = Path(__file__).resolve().parents[2]
APP_DIR = ROOT / "firmware_app"
SRC_DIR = APP_DIR / "src"
CORE_DIR = SRC_DIR / "core"
HERE = Path(__file__).resolve().parent
SITL_DIR = APP_DIR / "sitl"
FW_INCLUDE = SITL_DIR / "fw_include"
RUNNER_SRC = HERE / "test_flipflap_app.c"

HOST_CFLAGS = ["-std=c11", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-O1"]
# The firmware's own flags (docs/firmware.md) plus -Wextra, in C11.
ARM_CFLAGS = [
    "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-std=c11", "-Os",
    "-Wall", "-Wextra", "-Wdouble-promotion", "-ffunction-sections", "-fdata-sections",
    "-fno-strict-aliasing", "-Werror",
]
CORE_SOURCES = ("ff_core.c", "ff_adapter.c", "ff_q.c", "ff_names.c")
# Split so that this file does not match itself.
BANNER_MARKS = ("Bitcraze" + " AB", "Copyright" + " (C)")


def app_sources() -> list[Path]:
    return sorted(SRC_DIR.glob("*.c"))


def core_sources() -> list[Path]:
    missing = [name for name in CORE_SOURCES if not (CORE_DIR / name).is_file()]
    assert not missing, f"portable core incomplete: {CORE_DIR / missing[0]} missing"
    return sorted(CORE_DIR.glob("*.c"))


def c_test_names() -> list[str]:
    text = RUNNER_SRC.read_text()
    return re.findall(r"^\s*TEST\((test_that_\w+)\),", text, flags=re.M)


def compile_runner(out: Path, extra: list[str]) -> subprocess.CompletedProcess[str]:
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not found")
    cmd = [gcc, *HOST_CFLAGS, *extra, f"-I{FW_INCLUDE}", f"-I{SITL_DIR}", f"-I{SRC_DIR}", f"-I{CORE_DIR}",
           *map(str, app_sources()), *map(str, core_sources()), str(SITL_DIR / "fw_models.c"), str(RUNNER_SRC),
           "-lm", "-o", str(out)]
    return subprocess.run(cmd, capture_output=True, text=True)


@pytest.fixture(scope="session")
def runner(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("fwlayer") / "test_flipflap_app"
    done = compile_runner(out, [])
    assert done.returncode == 0, done.stderr
    return out


def run_runner(runner: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(runner), *args], capture_output=True, text=True, timeout=60)


def test_that_every_c_test_defined_is_in_the_runner_table() -> None:
    defined = re.findall(r"^static void (test_that_\w+)\(void\)", RUNNER_SRC.read_text(), flags=re.M)
    assert sorted(defined) == sorted(c_test_names())
    assert len(defined) >= 20


@pytest.mark.parametrize("name", c_test_names())
def test_c(runner: Path, name: str) -> None:
    done = run_runner(runner, name)
    assert done.stdout.strip().splitlines()[-1] == "1 passed, 0 failed", done.stdout + done.stderr


def test_that_the_runner_closes_with_the_counts(runner: Path) -> None:
    done = run_runner(runner)
    last = done.stdout.strip().splitlines()[-1]
    match = re.fullmatch(r"(\d+) passed, (\d+) failed", last)
    assert match, last
    assert (int(match[1]), int(match[2])) == (len(c_test_names()), 0), done.stdout
    assert done.returncode == 0


def test_that_the_c_tests_pass_under_address_and_undefined_behaviour_sanitizers(tmp_path: Path) -> None:
    out = tmp_path / "test_flipflap_app_san"
    done = compile_runner(out, ["-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"])
    if done.returncode != 0 and ("asan" in done.stderr or "ubsan" in done.stderr):
        pytest.skip(f"no sanitizer runtime: {done.stderr.strip().splitlines()[-1]}")
    assert done.returncode == 0, done.stderr
    run = run_runner(out)
    assert run.stdout.strip().splitlines()[-1] == f"{len(c_test_names())} passed, 0 failed", run.stdout + run.stderr


def declared(runner: Path) -> tuple[dict[str, str], dict[str, str], list[str]]:
    """(params, logs, events) the compiled app registers: full name -> firmware type."""
    rows = [line.split() for line in run_runner(runner, "--list-names").stdout.splitlines()]
    params = {row[1]: row[2] for row in rows if row[0] == "param"}
    logs = {row[1]: row[2] for row in rows if row[0] == "log"}
    events = [row[1] for row in rows if row[0] == "event"]
    return params, logs, events


def test_that_the_app_declares_exactly_the_params_of_names_py(runner: Path) -> None:
    params, _, _ = declared(runner)
    ours = {name: ctype for name, ctype in params.items() if name.startswith(names.APP_GROUP + ".")}
    assert ours == {p.name: p.ctype for p in (*names.APP_PARAMS, names.APP_BENCH_PARAM, *names.APP_PROBE_PARAMS)}


def test_that_the_app_declares_exactly_the_logs_of_names_py(runner: Path) -> None:
    _, logs, _ = declared(runner)
    assert logs == {v.name: v.ctype for v in (*names.APP_LOGS, *names.APP_TASK_LOGS)}


def test_that_every_name_fits_the_firmwares_25_characters(runner: Path) -> None:
    params, logs, _ = declared(runner)
    assert all(len(n) <= 25 for n in [*params, *logs])


def test_that_the_tumble_check_toggled_is_names_py_one() -> None:
    group, name = names.TUMBLE_CHECK_PARAM.split(".")
    assert f'paramGetVarId("{group}", "{name}")' in (SRC_DIR / "flipflap_app.c").read_text()


def test_that_the_phase_event_is_names_py_one_with_phase_and_tick_fired_from_the_app_task() -> None:
    # The app task fires it: eventTrigger can block on the uSD deck's mutex (usddeck.c).
    assert "eventTrigger(" not in (SRC_DIR / "flipflap_controller.c").read_text()
    text = (SRC_DIR / "flipflap_app.c").read_text()
    # The host tools find the event by names.USD_PHASE_EVENT; the C spelling must be that one.
    assert f"EVENTTRIGGER({names.USD_PHASE_EVENT}, uint8, phase, uint32, tick)" in text


def brief_lines() -> list[tuple[str, str, str]]:
    """(group, entry name, brief comment) for every PARAM_ADD*/LOG_ADD in the app."""
    found = []
    for path in app_sources():
        lines = path.read_text().splitlines()
        group = ""
        for i, line in enumerate(lines):
            start = re.match(r"(?:PARAM|LOG)_GROUP_START\((\w+)\)", line)
            if start:
                group = start[1]
            entry = re.match(r"(?:PARAM_ADD\w*|LOG_ADD)\(\w+, (\w+),", line)
            if entry:
                found.append((group, entry[1], lines[i - 1].strip()))
    return found


def test_that_every_param_and_log_has_a_brief_with_its_unit_above_it() -> None:
    params = (*names.APP_PARAMS, names.APP_BENCH_PARAM, *names.APP_PROBE_PARAMS)
    units = {v.name: v.unit for v in (*params, *names.APP_LOGS, *names.APP_TASK_LOGS)}
    entries = brief_lines()
    assert len(entries) == len(params) + len(names.APP_LOGS) + len(names.APP_TASK_LOGS)
    for group, name, brief in entries:
        match = re.fullmatch(r"/\*\* @brief .+ \[([^\]]+)\] \*/", brief)
        assert match, f"{group}.{name}: no '/** @brief ... [unit] */' above it: {brief!r}"
        unit = units[f"{group}.{name}"]
        if unit:
            assert match[1] == unit, f"{group}.{name}: unit [{match[1]}], names.py says {unit!r}"


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="arm-none-eabi-gcc not installed")
def test_that_the_binding_cross_compiles_with_the_firmwares_flags(tmp_path: Path) -> None:
    for src in app_sources():
        cmd = ["arm-none-eabi-gcc", *ARM_CFLAGS, f"-I{FW_INCLUDE}", f"-I{SRC_DIR}", f"-I{CORE_DIR}",
               "-c", str(src), "-o", str(tmp_path / (src.stem + ".o"))]
        done = subprocess.run(cmd, capture_output=True, text=True)
        assert done.returncode == 0, f"{src.name}: {done.stderr}"


def test_that_no_file_of_ours_carries_the_firmwares_banner() -> None:
    ours = [*APP_DIR.glob("*"), *SRC_DIR.glob("*.[ch]"), *(APP_DIR / "mk").glob("firmware.mk"),
            *HERE.rglob("*.[ch]"), *HERE.glob("*.py")]
    for path in ours:
        if path.is_file():
            text = path.read_text(errors="replace")
            assert not any(mark in text for mark in BANNER_MARKS), path


def usd_config_lines(name: str = "config.txt") -> list[str]:
    """config.txt as the deck reads it: comments and whitespace dropped, empty lines skipped."""
    out = []
    for raw in (APP_DIR / name).read_text().splitlines():
        line = "".join(raw.split("#", 1)[0].split())
        if line:
            out.append(line)
    return out


def test_that_the_usd_config_logs_known_variables_at_1_khz_and_the_phase_event() -> None:
    lines = usd_config_lines()
    assert lines[0] == "1"  # the only version the deck accepts
    assert int(lines[1]) > 0
    assert all(len(line) < 31 for line in lines)  # the deck reads lines into 32 bytes
    blocks: dict[str, list[str]] = {}
    current = None
    header: list[str] = []
    for line in lines[4:]:
        if line.startswith("on:"):
            current = line[3:]
            blocks[current] = []
            header = []
        elif current == "fixedFrequency" and len(header) < 2:
            header.append(line)
        else:
            blocks[current or ""].append(line)
    assert set(blocks) == {"fixedFrequency", names.USD_PHASE_EVENT}
    known = {v.name for v in (*names.APP_LOGS, *names.FIRMWARE_LOGS)}
    for event, variables in blocks.items():
        assert len(variables) <= 20, event  # the deck's variables per event
        assert set(variables) <= known, set(variables) - known
    fixed = blocks["fixedFrequency"]
    assert {"acc.x", "acc.y", "acc.z", "gyro.x", "gyro.y", "gyro.z", "stateEstimate.pitch"} <= set(fixed)
    assert {v.name for v in names.APP_LOGS} <= set(fixed)
    text = (APP_DIR / "config.txt").read_text()
    assert re.search(r"^on:fixedFrequency\n1000\b", text, flags=re.M)


def test_that_the_probe_config_logs_what_calibrate_reads_every_stabilizer_sample_and_the_probe_event() -> None:
    lines = usd_config_lines("probe-config.txt")
    assert lines[0] == "1" and int(lines[1]) > 0 and lines[3] == "1"
    assert all(len(line) < 31 for line in lines)
    assert lines[4:7] == ["on:fixedFrequency", "1000", "1"]  # 1 kHz, synchronous with the stabilizer
    fixed = lines[7:lines.index("on:flipflapProbe")]
    known = {v.name for v in names.FIRMWARE_LOGS}
    assert set(fixed) <= known and len(fixed) <= 20
    # calibrate's probe path: the cut from motor.m1..m4 (names.COMMAND_SIGNALS), the decay from acc.z
    assert {"acc.z", "motor.m1", "motor.m2", "motor.m3", "motor.m4", "stateEstimate.z"} <= set(fixed)
    assert names.COMMAND_SIGNALS[0] in fixed and names.ACC_Z_SIGNALS[0] in fixed
    assert "EVENTTRIGGER(flipflapProbe, uint8, ms, uint32, cutUs)" in (SRC_DIR / "flipflap_app.c").read_text()


def kconfig(path: Path) -> dict[str, str]:
    values = {}
    for line in path.read_text().splitlines():
        set_ = re.fullmatch(r"(CONFIG_\w+)=(.*)", line.strip())
        unset = re.fullmatch(r"# (CONFIG_\w+) is not set", line.strip())
        if set_:
            values[set_[1]] = set_[2]
        elif unset:
            values[unset[1]] = "n"
    return values


def test_that_app_config_enables_the_app_and_the_out_of_tree_controller() -> None:
    values = kconfig(APP_DIR / "app-config")
    assert values["CONFIG_APP_ENABLE"] == "y"
    assert values["CONFIG_CONTROLLER_OOT"] == "y"
    assert 0 <= int(values["CONFIG_APP_PRIORITY"]) <= 5
    assert int(values["CONFIG_APP_STACKSIZE"]) >= 300
    # raw PWM, as the paper flew: the approach thrust in N is inverted through Foerster's map
    assert values["CONFIG_ENABLE_THRUST_BAT_COMPENSATED"] == "n"
    # the propeller choice exists only under compensation
    assert "CONFIG_CRAZYFLIE_LEGACY_PROPELLERS" not in values and "CONFIG_CRAZYFLIE_21_PLUS" not in values
    assert "2a18fc29" in (APP_DIR / "app-config").read_text()  # the firmware commit it was built against


def test_that_the_kbuild_compiles_every_binding_source() -> None:
    kbuild = (SRC_DIR / "Kbuild").read_text()
    listed = set(re.findall(r"^obj-y \+= ([\w/]+)\.o$", kbuild, flags=re.M))
    # every object named, no wildcard: a source added to the core must be added here too
    assert listed == {p.stem for p in app_sources()} | {f"core/{p.stem}" for p in core_sources()}
    assert "wildcard" not in kbuild
    assert (APP_DIR / "Kbuild").read_text().split() == ["obj-y", "+=", "src/"]
    makefile = (APP_DIR / "Makefile").read_text()
    assert "include $(CRAZYFLIE_BASE)/tools/make/oot.mk" in makefile
    assert "OOT_CONFIG := $(CURDIR)/app-config" in makefile


@pytest.mark.skipif(shutil.which("make") is None, reason="make not installed")
@pytest.mark.parametrize("goal", ["firmware", "flash"])
def test_that_make_without_a_checkout_says_in_one_line_how_to_get_one(goal: str, tmp_path: Path) -> None:
    done = subprocess.run(["make", "--no-print-directory", goal, f"CRAZYFLIE_BASE={tmp_path / 'none'}"],
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    out = (done.stdout + done.stderr).strip().splitlines()
    assert len(out) == 1, out
    # into the folder it looked at, not another one (issue 22)
    assert f"git clone --recursive https://github.com/bitcraze/crazyflie-firmware {tmp_path / 'none'}" in out[0]


# A stand-in for the firmware's tools/make/oot.mk: each build appends the app-config it
# merged to build/merged (as merge_config.sh does into build/.config).
FAKE_OOT_MK = """
all:
\tmkdir -p $(OOT)/build
\tcat $(OOT_CONFIG) >> $(OOT)/build/merged
\ttouch $(OOT)/build/.config
"""


@pytest.mark.skipif(shutil.which("make") is None, reason="make not installed")
def test_that_the_firmware_build_starts_afresh_when_app_config_changed(tmp_path: Path) -> None:
    project = tmp_path / "project"
    (project / "firmware_app" / "src").mkdir(parents=True)
    shutil.copy(ROOT / "Makefile", project / "Makefile")
    shutil.copytree(APP_DIR / "mk", project / "firmware_app" / "mk")
    for name in ("Makefile", "Kbuild", "app-config"):
        shutil.copy(APP_DIR / name, project / "firmware_app" / name)
    base = tmp_path / "fw"
    (base / "tools" / "make").mkdir(parents=True)
    (base / "tools" / "make" / "oot.mk").write_text(FAKE_OOT_MK)

    def build() -> str:
        done = subprocess.run(["make", "--no-print-directory", "firmware", f"CRAZYFLIE_BASE={base}"],
                              cwd=project, capture_output=True, text=True, timeout=60)
        assert done.returncode == 0, done.stdout + done.stderr
        return done.stdout

    merged = project / "firmware_app" / "build" / "merged"
    build()
    build()  # unchanged: the same build folder, merged twice
    assert merged.read_text().count("CONFIG_APP_ENABLE=y") == 2
    config = project / "firmware_app" / "app-config"
    config.write_text(config.read_text() + "CONFIG_DEBUG=y\n")
    out = build()
    assert "app-config changed since the last build" in out
    assert merged.read_text().count("CONFIG_APP_ENABLE=y") == 1  # started afresh


def test_that_the_end_reasons_and_refusals_are_names_py_ones_in_order(runner: Path) -> None:
    rows = [line.split() for line in run_runner(runner, "--list-names").stdout.splitlines()]
    assert tuple(row[1] for row in rows if row[0] == "end") == names.APP_END_REASONS
    assert tuple(row[1] for row in rows if row[0] == "refused") == names.APP_REFUSALS
