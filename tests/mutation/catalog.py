"""What `make mutants` mutates: the Python hot spots (through mutmut) and a token-anchored C set.

A C mutant replaces one exact piece of source text (its anchor, which must occur exactly once in
its file) and runs its area's tests; the driver reports an anchor that no longer matches as an
error, so a mutant never passes silently because the code moved. A Python area names one module,
the mutmut name patterns to run there (its rule functions) and the tests that guard them; mutmut
itself picks, per mutant, the tests that reach the mutated function.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CMutant:
    """One C mutant: in path, anchor (exactly once) becomes replacement; tests must fail."""

    name: str
    path: str
    anchor: str
    replacement: str
    tests: tuple[str, ...]
    what: str
    needs: tuple[str, ...] = ()  # programs without which its tests skip (then: not run)


@dataclass(frozen=True)
class PyArea:
    """One mutmut run: the module, the mutant-name patterns run in it, the tests that guard it."""

    name: str
    path: str
    patterns: tuple[str, ...]
    tests: tuple[str, ...]


CORE = "firmware_app/src/core/ff_core.c"
Q = "firmware_app/src/core/ff_q.c"
ADAPTER = "firmware_app/src/core/ff_adapter.c"
CORE_TESTS = ("tests/core",)

C_MUTANTS: tuple[CMutant, ...] = (
    CMutant("flap-rounding-removed", CORE, "(fracQ16 * k->flapThrustMax + 32768u) >> 16",
            "(fracQ16 * k->flapThrustMax) >> 16", CORE_TESTS,
            "the rear pair's UQ0.16 command truncated instead of rounded"),
    CMutant("impact-comparison-flipped", CORE, "detectQ16 > k->impactAccQ16", "detectQ16 < k->impactAccQ16",
            CORE_TESTS, "the impact detector fires below its threshold"),
    CMutant("tick-check-off-by-one", CORE, "in->tick == s->lastTick + 1u", "in->tick == s->lastTick + 2u",
            CORE_TESTS, "a tick that advanced by one is taken for a skipped one"),
    CMutant("stuck-count-off-by-one", CORE, "s->stuckTicks >= k->stuckTicks", "s->stuckTicks > k->stuckTicks",
            CORE_TESTS, "a stuck sensor aborts one tick late"),
    CMutant("perch-hold-off-by-one", CORE, "s->settleUs >= k->perchHoldUs", "s->settleUs > k->perchHoldUs",
            CORE_TESTS, "perched declared one tick after the hold time"),
    CMutant("flap-turn-comparison-flipped", CORE, "s->flapArmed && rateQ16 > 0", "s->flapArmed && rateQ16 < 0",
            CORE_TESTS, "the flap starts while theta still falls"),
    CMutant("running-mean-frozen", CORE, "s->accMeanXQ16 += ffQ16ShiftRightRound(devXQ16, FF_MEAN_SHIFT);",
            "s->accMeanXQ16 += 0;", CORE_TESTS, "the detector's running mean of acc.x never follows the signal"),
    CMutant("running-mean-rate-halved", CORE, "ffQ16ShiftRightRound(devXQ16, FF_MEAN_SHIFT)",
            "ffQ16ShiftRightRound(devXQ16, FF_MEAN_SHIFT + 1u)", CORE_TESTS,
            "the running mean follows at half its stated rate"),
    CMutant("pd-p-term-dropped", CORE, "int32_t uQ16 = ffQ16AddSat(pTermQ16, dTermQ16);",
            "int32_t uQ16 = dTermQ16;", CORE_TESTS, "the PD law without its proportional term"),
    CMutant("mul-rounding-removed", Q, "uint64_t half = ((uint64_t)1 << shift) >> 1;", "uint64_t half = 0u;",
            CORE_TESTS, "Q products truncated instead of rounded"),
    CMutant("add-sat-boundary", Q, "if (b > 0 && a > INT32_MAX - b) {", "if (b > 0 && a >= INT32_MAX - b) {",
            CORE_TESTS, "a sum exactly at INT32_MAX saturated one early"),
    CMutant("adapter-rounding-removed", ADAPTER, "if (rest >= 0.5f) {\n    r++;", "if (rest >= 1.5f) {\n    r++;",
            CORE_TESTS, "the adapter truncates positive samples instead of rounding"),
    CMutant("adapter-flap-max-rounding-removed", ADAPTER, "(uint16_t)(p->flapThrustMax * 65535.0f + 0.5f)",
            "(uint16_t)(p->flapThrustMax * 65535.0f)", CORE_TESTS, "flapThrustMax truncated to UQ0.16"),
    CMutant("plant-coriolis-dropped", "sim_harness/csrc/multilink.c",
            "addJtF(jac, mass * pt->bias[0], mass * pt->bias[1], c);", "addJtF(jac, 0.0, 0.0, c);",
            ("tests/sim_harness/plants/test_multilink.py",), "the chain's velocity-product (Coriolis) terms dropped"),
    CMutant("plant-link-inertia-dropped", "sim_harness/csrc/multilink.c", "v += inertia;", "v += 0.0;",
            ("tests/sim_harness/plants/test_multilink.py",), "the links' rotational inertia dropped"),
    CMutant("imu-hardware-lowpass-removed", "sim_harness/csrc/imu.c",
            "imu->accHw_g[i] += ka * (acc_g[i] - imu->accHw_g[i]);", "imu->accHw_g[i] = acc_g[i];",
            ("tests/sim_harness/sensors/test_imu.py",), "the accelerometer's hardware low-pass removed"),
    CMutant("loop-substep-off-by-one", "sim_harness/csrc/loop.c", "for (int ms = 0; ms < 10; ms++) {",
            "for (int ms = 0; ms < 9; ms++) {", ("tests/sim_harness/trial/test_trial.py",),
            "one plant millisecond short in every 10 ms tick"),
    CMutant("target-last-output-word-skipped", "firmware_app/target/ff_target_main.c",
            "for (uint32_t k = 0u; k < FF_GOLDEN_OUTPUT_WORDS; k++) {",
            "for (uint32_t k = 0u; k < FF_GOLDEN_OUTPUT_WORDS - 1u; k++) {", ("tests/target",),
            "the target runner never compares dTermQ16", needs=("qemu-system-arm", "arm-none-eabi-gcc")),
)

PY_AREAS: tuple[PyArea, ...] = (
    PyArea("outcome", "sim_harness/trial/outcome.py", ("sim_harness.trial.outcome.*",),
           ("tests/sim_harness/trial", "tests/host_tools/analysis")),
    PyArea("segmentation", "host_tools/analysis/segment.py", ("host_tools.analysis.segment.*",),
           ("tests/host_tools/analysis",)),
    PyArea("usd-reader", "host_tools/logs/usdlog.py", ("host_tools.logs.usdlog.*",),
           ("tests/host_tools/logs",)),
    PyArea("radio-restore", "host_tools/radio/trial.py", ("host_tools.radio.trial.*restore*",),
           ("tests/host_tools/radio",)),
    PyArea("envelope", "sim_harness/studies/envelope.py", ("sim_harness.studies.envelope.*",),
           ("tests/sim_harness/studies/test_envelope.py",)),
    PyArea("tune", "sim_harness/studies/tune.py", ("sim_harness.studies.tune.*",),
           ("tests/sim_harness/studies/test_tune.py",)),
)
