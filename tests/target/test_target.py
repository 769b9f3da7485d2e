"""The core on an emulated STM32F405 (QEMU netduinoplus2) against the cffi build, bit for bit.

Skips, naming the tool, when arm-none-eabi-gcc, newlib's rdimon specs or qemu-system-arm is
missing (`.ci/run` installs them). The host-only checks of the golden vectors always run.
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from core_support import require_core
from qemu_target import ROOT, build_image, missing_tool, run_image, traced_step_insns

require_core()
from sim_harness.target import golden  # noqa: E402

MISSING = missing_tool()
needs_target = pytest.mark.skipif(MISSING is not None, reason=f"{MISSING} not found (see .ci/run)")

HEADER = ROOT / "firmware_app" / "target" / "ff_target_golden.h"


@pytest.fixture(scope="module")
def vectors() -> list[golden.Vector]:
    return golden.all_vectors()


@pytest.fixture(scope="module")
def image(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_image(tmp_path_factory.mktemp("target"))


@pytest.fixture(scope="module")
def golden_file(tmp_path_factory: pytest.TempPathFactory, vectors: list[golden.Vector]) -> tuple[Path, dict[str, int]]:
    path = tmp_path_factory.mktemp("golden") / "golden.bin"
    return path, golden.write_golden(path, vectors)


def _small(tmp_path: Path) -> tuple[Path, list[golden.Vector]]:
    """Two vectors: a perching run through the adapter and a raw random one."""
    vs = [v for v in golden.scripted_vectors() if v.name == "script-ff-perch"]
    vs.append(golden.random_raw_vector(11, 200, "random-small", 0.05))
    path = tmp_path / "golden.bin"
    golden.write_golden(path, vs)
    return path, vs


def _offsets(v: golden.Vector) -> tuple[int, int]:
    """(words before the first vector, words of v's header)."""
    fields = len(golden._lib()[0].typeof("ffConfig_t").fields)
    file_words = 5 + fields * (golden.FIELD_NAME_LEN // 4 + 2)
    head, _ = golden.expected_words(v)
    return file_words, len(head)


def _patch_word(path: Path, index: int, delta: int) -> None:
    words = np.fromfile(path, dtype="<u4")
    words[index] = (int(words[index]) + delta) & 0xFFFFFFFF
    words.tofile(path)


# ---- on the target -------------------------------------------------------------------------


@needs_target
def test_that_every_field_of_every_tick_matches_the_cffi_build(image: Path, golden_file: tuple[Path, dict[str, int]]) -> None:
    path, counts = golden_file
    run = run_image(image, path)
    assert run.returncode == 0, run.output
    assert run.mismatches() == []
    assert run.ticks_matched == run.ticks_total == counts["ticks"]
    assert run.vectors == counts["vectors"]
    assert f"{counts['vectors']}/{counts['vectors']} configs matched" in run.output
    # the budget: at most 1,200 instructions per ffCoreStep over every golden tick
    assert run.core_worst is not None and run.core_worst <= 1200, run.core_worst


@needs_target
def test_that_a_changed_output_field_is_named_by_vector_tick_and_field(image: Path, tmp_path: Path) -> None:
    path, vs = _small(tmp_path)
    file_words, head_words = _offsets(vs[0])
    tick = 123
    theta_word = 4 + golden.SI_WORDS + golden.INPUT_WORDS + golden.OUTPUT_FIELDS.index("thetaQ16")
    _patch_word(path, file_words + head_words + tick * golden.TICK_WORDS + theta_word, 1)
    run = run_image(image, path)
    assert run.returncode == 1
    assert run.mismatches() == [
        line for line in run.output.splitlines() if f"vector 'script-ff-perch' tick {tick} field thetaQ16:" in line
    ]
    assert len(run.mismatches()) == 1
    total = sum(v.ticks for v in vs)
    assert (run.ticks_matched, run.ticks_total) == (total - 1, total)


def _corrupt_each_word(path: Path, v: golden.Vector, first_word: int, names: tuple[str, ...]) -> dict[int, str]:
    """Add one to word first_word + k of tick 10 + 7k of v (the file's first vector), for each k:
    {tick: the field name the target must report there}."""
    file_words, head_words = _offsets(v)
    where = {}
    for k, name in enumerate(names):
        tick = 10 + 7 * k
        assert tick < v.ticks
        _patch_word(path, file_words + head_words + tick * golden.TICK_WORDS + first_word + k, 1)
        where[tick] = name
    return where


@needs_target
@pytest.mark.parametrize("words", ["output", "input"])
def test_that_the_target_compares_every_word_of_a_tick(image: Path, tmp_path: Path, words: str) -> None:
    # One corrupted field per tick, each field in turn: a comparison loop that skipped any word
    # (the last one, dTermQ16, was once skipped unnoticed) leaves its tick matched and unnamed.
    path, vs = _small(tmp_path)
    if words == "output":
        names, first, prefix = golden.OUTPUT_FIELDS, 4 + golden.SI_WORDS + golden.INPUT_WORDS, ""
    else:
        names, first, prefix = golden.INPUT_FIELDS, 4 + golden.SI_WORDS, "in."
    where = _corrupt_each_word(path, vs[0], first, names)
    run = run_image(image, path)
    assert run.returncode == 1
    reported = [re.search(r"tick (\d+) field (\S+):", line) for line in run.mismatches()]
    assert sorted((int(m.group(1)), m.group(2)) for m in reported if m) == sorted(
        (tick, prefix + name) for tick, name in where.items())
    assert len(reported) == len(names) and "more mismatches not shown" not in run.output
    total = sum(v.ticks for v in vs)
    assert (run.ticks_matched, run.ticks_total) == (total - len(names), total)


@needs_target
def test_that_a_changed_adapter_conversion_is_named_by_its_input_field(image: Path, tmp_path: Path) -> None:
    path, vs = _small(tmp_path)
    file_words, head_words = _offsets(vs[0])
    gyro_y = 4 + golden.SI_WORDS + golden.INPUT_FIELDS.index("gyroQ16[1]")
    _patch_word(path, file_words + head_words + 40 * golden.TICK_WORDS + gyro_y, -1)
    run = run_image(image, path)
    assert run.returncode == 1
    assert any("tick 40 field in.gyroQ16[1]:" in line for line in run.mismatches()), run.output


@needs_target
def test_that_a_changed_config_field_is_named(image: Path, tmp_path: Path) -> None:
    path, vs = _small(tmp_path)
    file_words, _ = _offsets(vs[0])
    ffi, _lib = golden._lib()
    kp = dict(ffi.typeof("ffConfig_t").fields)["kpQ16"].offset
    config_word = 1 + golden.NAME_LEN // 4 + 1 + golden.PARAM_WORDS + 1 + kp // 4
    _patch_word(path, file_words + config_word, 1)
    run = run_image(image, path)
    assert run.returncode == 1
    assert any("setup field config.kpQ16:" in line for line in run.mismatches()), run.output


@needs_target
def test_that_a_truncated_golden_file_is_refused_with_one_line(image: Path, tmp_path: Path) -> None:
    path, _ = _small(tmp_path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) - 100])
    run = run_image(image, path)
    assert run.returncode == 2
    assert "vector 'random-small' is truncated at tick" in run.output


@needs_target
def test_that_a_missing_golden_file_is_named(image: Path, tmp_path: Path) -> None:
    run = run_image(image, tmp_path / "absent.bin")
    assert run.returncode == 2
    assert f"cannot open golden file {tmp_path / 'absent.bin'}" in run.output


@needs_target
def test_that_instruction_counts_are_deterministic_and_calibrated(image: Path, tmp_path: Path) -> None:
    path, _ = _small(tmp_path)
    first = run_image(image, path)
    second = run_image(image, path)
    assert first.returncode == second.returncode == 0
    figures = [l for l in first.output.splitlines() if l.startswith(("target-insns", "target-calibration"))]
    assert figures == [l for l in second.output.splitlines() if l.startswith(("target-insns", "target-calibration"))]
    # -icount shift=7: 128 ns of virtual time per instruction on a 168 MHz SysTick
    assert first.counts_per_kilo_insn == 21504
    assert first.core_worst is not None and first.core_median is not None
    assert 0 < first.core_median <= first.core_worst


@needs_target
def test_that_the_firmware_gnu11_flags_give_the_same_bits(tmp_path: Path, golden_file: tuple[Path, dict[str, int]]) -> None:
    # The firmware compiles with -std=gnu11, which lets gcc fuse float multiply-adds (vfma) in
    # the adapter; the host build does not. Same vectors, same bits.
    elf = build_image(tmp_path / "gnu11", std="gnu11")
    path, counts = golden_file
    run = run_image(elf, path)
    assert run.returncode == 0, "\n".join(run.mismatches()) or run.output
    assert run.ticks_matched == counts["ticks"]


# ---- on the host: the file layout and what the vectors cover -------------------------------


def _c_defines() -> dict[str, str]:
    text = HEADER.read_text()
    return dict(re.findall(r"#define (FF_GOLDEN_\w+) (\S+)", text))


def test_that_the_golden_layout_matches_the_c_header() -> None:
    d = _c_defines()
    assert int(d["FF_GOLDEN_MAGIC"].rstrip("u"), 16) == golden.MAGIC
    assert int(d["FF_GOLDEN_VECTOR_MAGIC"].rstrip("u"), 16) == golden.VECTOR_MAGIC
    pairs = {
        "FF_GOLDEN_VERSION": golden.VERSION,
        "FF_GOLDEN_NAME_LEN": golden.NAME_LEN,
        "FF_GOLDEN_FIELD_NAME_LEN": golden.FIELD_NAME_LEN,
        "FF_GOLDEN_CONFIG_FROM_PARAMS": golden.CONFIG_FROM_PARAMS,
        "FF_GOLDEN_CONFIG_RAW": golden.CONFIG_RAW,
        "FF_GOLDEN_TICK_SI": golden.TICK_SI,
        "FF_GOLDEN_TICK_RESET": golden.TICK_RESET,
        "FF_GOLDEN_TICK_WATCH": golden.TICK_WATCH,
        "FF_GOLDEN_PARAM_WORDS": golden.PARAM_WORDS,
        "FF_GOLDEN_SI_WORDS": golden.SI_WORDS,
        "FF_GOLDEN_INPUT_WORDS": golden.INPUT_WORDS,
        "FF_GOLDEN_OUTPUT_WORDS": golden.OUTPUT_WORDS,
    }
    for name, value in pairs.items():
        assert int(d[name].rstrip("u"), 0) == value, name


def test_that_param_fields_follow_the_ffParams_t_declaration() -> None:
    ffi, _ = golden._lib()
    assert tuple(name for name, _ in ffi.typeof("ffParams_t").fields) == golden.PARAM_FIELDS


def test_that_the_input_and_output_words_name_every_struct_field() -> None:
    ffi, _ = golden._lib()

    def flat(ctype: str) -> list[str]:
        names = []
        for name, f in ffi.typeof(ctype).fields:
            if f.type.kind == "array":
                names += [f"{name}[{i}]" for i in range(f.type.length)]
            else:
                names.append(name)
        return names

    assert sorted(flat("ffInput_t")) == sorted(golden.INPUT_FIELDS)
    assert sorted(flat("ffOutput_t")) == sorted(golden.OUTPUT_FIELDS)


def test_that_the_vectors_reach_every_phase_abort_reason_and_config_error(vectors: list[golden.Vector]) -> None:
    ffi, lib = golden._lib()
    phases: Counter[int] = Counter()
    aborts: Counter[int] = Counter()
    adapter_rc: set[int] = set()
    out0 = 4 + golden.SI_WORDS + golden.INPUT_WORDS
    rc_word = 1 + golden.NAME_LEN // 4 + 1 + golden.PARAM_WORDS
    for v in vectors:
        head, words = golden.expected_words(v)
        if v.config is None:
            adapter_rc.add(int(head[rc_word]))
        phases.update(words[:, out0].tolist())
        aborts.update(words[:, out0 + 2].tolist())
    assert set(phases) == set(range(lib.FF_PHASE_COUNT))
    assert set(aborts) == set(range(lib.FF_ABORT_COUNT))
    # every params error except FF_ERR_NULL (a NULL pointer, not a value)
    assert adapter_rc == {lib.FF_OK} | set(range(lib.FF_ERR_STRATEGY, lib.FF_ERR_COUNT))


def test_that_the_perching_scripts_perch_in_both_strategies(vectors: list[golden.Vector]) -> None:
    ffi, lib = golden._lib()
    out0 = 4 + golden.SI_WORDS + golden.INPUT_WORDS
    for name in ("script-ff-perch", "script-flip-perch"):
        v = next(v for v in vectors if v.name == name)
        _, words = golden.expected_words(v)
        seen = set(words[:, out0].tolist())
        assert words[-1, out0] == lib.FF_PHASE_PERCHED, name
        assert (lib.FF_PHASE_FLAP in seen) == name.startswith("script-ff"), name


def test_that_a_replayed_trial_gives_the_closed_loops_own_phases_and_theta() -> None:
    # The trial vectors are the core inputs the simulated flight produced: replayed through the
    # adapter and the core they reproduce the loop's logged phases and theta exactly.
    from sim_harness.trial import run as trial
    cfg = trial.TrialConfig(strategy="flip-and-flap", v0_mps=2.0, seed=1)
    log = trial.run_trial(cfg, record=True).log
    v = golden._vector_from_log("trial", log, cfg)
    _, words = golden.expected_words(v)
    out0 = 4 + golden.SI_WORDS + golden.INPUT_WORDS
    _, phase = log.signal("flipflap.phase")
    _, theta_deg = log.signal("flipflap.theta")
    np.testing.assert_array_equal(words[:, out0], phase)
    theta_q16 = words[:, out0 + golden.OUTPUT_FIELDS.index("thetaQ16")].view(np.int32)
    np.testing.assert_allclose(np.degrees(theta_q16 / golden.Q16), theta_deg, atol=1e-9)


@needs_target
def test_that_systick_counts_agree_with_qemus_instruction_trace(image: Path, tmp_path: Path) -> None:
    # -singlestep makes every translation block one instruction, so the exec trace counts
    # instructions independently of the SysTick/-icount method the image uses.
    short = golden.Maneuver(hover_s=0.05, approach_s=0.55, after_s=0.3, seed=7)
    vs = [golden.scripted(short, golden.default_params(1), "traced"),
          golden.random_raw_vector(12, 30, "traced-random", 0.05)]
    path = tmp_path / "golden.bin"
    golden.write_golden(path, vs)
    run, traced = traced_step_insns(image, path, tmp_path / "exec.log")
    assert run.returncode == 0, run.output
    assert len(traced) == sum(v.ticks for v in vs)
    lower_median = sorted(traced)[(len(traced) - 1) // 2]
    # SysTick brackets the call: the few argument and call instructions are a constant offset
    offset = run.core_worst - max(traced)
    assert run.core_median - lower_median == offset
    assert 0 <= offset <= 6
    assert len(set(traced)) > 5  # the window holds idle, approach, impact, flip and flap ticks



def test_that_the_golden_file_carries_no_stack_garbage_in_the_config_padding() -> None:
    # The adapter fills ffConfig_t by assignment, which copies its padding from the stack; a file
    # carrying those bytes would differ from run to run. Every padding byte must be zero.
    ffi, _ = golden._lib()
    size = ffi.sizeof("ffConfig_t")
    used = np.zeros(size, dtype=bool)
    for _, f in ffi.typeof("ffConfig_t").fields:
        used[f.offset : f.offset + ffi.sizeof(f.type)] = True
    assert not used.all(), "ffConfig_t has no padding: nothing to check"
    start = 4 * (1 + golden.NAME_LEN // 4 + 2 + golden.PARAM_WORDS - 1 + 1)  # magic, name, source, params, rc
    for v in golden.config_vectors() + golden.scripted_vectors():
        config = golden.expected_words(v)[0].tobytes()[start : start + size]
        padding = np.frombuffer(config, dtype=np.uint8)[~used]
        assert not padding.any(), v.name


@needs_target
def test_that_the_cut_watch_runs_bit_exact_on_every_watched_sample_within_200_instructions(
        image: Path, golden_file: tuple[Path, dict[str, int]], vectors: list[golden.Vector]) -> None:
    path, _ = golden_file
    run = run_image(image, path)
    assert run.mismatches() == []
    watched = sum(int(np.count_nonzero(v.flags & golden.TICK_WATCH)) for v in vectors)
    assert watched > 0 and run.watch_samples == watched
    # 1,000 samples a second at 200 instructions: 0.12 % of the 168 MHz processor (138 measured)
    assert run.watch_worst is not None and run.watch_worst <= 200, run.watch_worst
