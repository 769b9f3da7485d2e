"""Run by test_sanitizers.py in a process with libasan preloaded: a long random run of the
AddressSanitizer + UndefinedBehaviorSanitizer build of the core. Any finding aborts the process
(-fno-sanitize-recover=all), so exit status 0 and a clean stderr mean no findings."""

from __future__ import annotations

import sys

import numpy as np

from sim_harness.core.build import load

OVERFLOW = len(sys.argv) > 1 and sys.argv[1] == "overflow"  # positive control: must be caught
N_TICKS = 0 if OVERFLOW else (int(sys.argv[1]) if len(sys.argv) > 1 else 200_000)
SEED = int(sys.argv[2]) if len(sys.argv) > 2 else 0

mod = load("asan")
ffi, lib = mod.ffi, mod.lib
rng = np.random.default_rng(SEED)
I32 = np.iinfo(np.int32)
EXTREMES = np.array([I32.min, I32.min + 1, -1, 0, 1, I32.max - 1, I32.max,
                     16 << 16, -(16 << 16), 2000 << 16, -(2000 << 16), 180 << 16], dtype=np.int64)


def rand_i32(n: int) -> np.ndarray:
    """Half uniform over int32, a quarter extremes, a quarter flight-sized values."""
    out = rng.integers(I32.min, I32.max, n, endpoint=True)
    pick = rng.random(n)
    out[pick < 0.25] = rng.choice(EXTREMES, (pick < 0.25).sum())
    small = pick > 0.75
    out[small] = rng.integers(-(20 << 16), 20 << 16, small.sum())
    return out.astype(np.int32)


def inputs(n: int) -> np.ndarray:
    dt = np.dtype({"names": ["acc", "gyro", "roll", "pitch", "tick", "cmd", "valid"],
                   "formats": [("<i4", 3), ("<i4", 3), "<i4", "<i4", "<u4", "u1", "u1"],
                   "offsets": [ffi.offsetof("ffInput_t", f) for f in
                               ("accQ16", "gyroQ16", "rollQ16", "pitchQ16", "tick", "cmd", "valid")],
                   "itemsize": ffi.sizeof("ffInput_t")})
    x = np.zeros(n, dtype=dt)
    for k in ("acc", "gyro"):
        x[k] = rand_i32(3 * n).reshape(n, 3)
    x["roll"], x["pitch"] = rand_i32(n), rand_i32(n)
    steps = np.where(rng.random(n) < 0.99, 1, rng.integers(0, 2**32, n, dtype=np.uint64))
    x["tick"] = (np.cumsum(steps) + rng.integers(0, 2**32)).astype(np.uint64) % 2**32
    x["cmd"] = rng.choice([0, 0, 0, 0, 1, 1, 2, 3, 255], n)
    x["valid"] = rng.random(n) < 0.995
    return x


def random_params():
    p = ffi.new("ffParams_t *")
    lib.ffAdapterParamsDefault(p)
    for name, _ in ffi.typeof("ffParams_t").fields:
        if name in ("strategy", "sensor"):
            setattr(p, name, int(rng.integers(0, 3)))
        elif rng.random() < 0.3:
            setattr(p, name, float(rng.choice([np.nan, np.inf, -np.inf, -1e30, 1e30, 0.0, -1.0,
                                               rng.uniform(0, 100)])))
        elif rng.random() < 0.5:
            setattr(p, name, float(getattr(p, name) * rng.uniform(0.2, 2.0)))
    return p


core = ffi.new("ffCore_t *")
cfg = ffi.new("ffConfig_t *")
if OVERFLOW:
    lib.ffAdapterConfigFromParams(random_params(), cfg)
    lib.ffCoreInit(core, cfg)
    x = inputs(101)
    # one output short; large enough (> 512 B) to come from malloc, which ASan guards
    o = bytearray(ffi.sizeof("ffOutput_t") * 100)
    lib.ffHarnessRunFixed(core, ffi.cast("ffInput_t *", ffi.from_buffer(x)), ffi.from_buffer("ffOutput_t[]", o), 101)
    print("overflow not caught")
    sys.exit(0)
out = np.zeros(1, dtype=np.uint8)
done = 0
while done < N_TICKS:
    n = int(rng.integers(100, 5000))
    err = lib.ffAdapterConfigFromParams(random_params(), cfg)
    if rng.random() < 0.1:  # raw random config straight into the core's own check
        buf = rng.integers(0, 256, ffi.sizeof("ffConfig_t"), dtype=np.uint8).tobytes()
        ffi.memmove(cfg, buf, len(buf))
    lib.ffCoreInit(core, cfg)
    x = inputs(n)
    o = bytearray(ffi.sizeof("ffOutput_t") * n)
    lib.ffHarnessRunFixed(core, ffi.cast("ffInput_t *", ffi.from_buffer(x)), ffi.from_buffer("ffOutput_t[]", o), n)
    done += n

# The helpers and the adapter on random extremes.
a, b = rand_i32(20000), rand_i32(20000)
sh = rng.integers(0, 80, 20000)
for i in range(20000):
    ai, bi = int(a[i]), int(b[i])
    lib.ffQ16AddSat(ai, bi), lib.ffQ16SubSat(ai, bi), lib.ffQ16MulSat(ai, bi)
    lib.ffQ16AbsSat(ai), lib.ffQ16Clamp(ai, min(ai, bi), max(ai, bi))
    lib.ffQMulShiftRoundSat(ai, bi, int(sh[i])), lib.ffQ16ShiftRightRound(ai, int(sh[i]))
    lib.ffUSqrt32(ai & 0xFFFFFFFF)
inp = ffi.new("ffInput_t *")
fl = rng.choice([np.nan, np.inf, -np.inf, 1e38, -1e38, 0.0, 16.0, 2000.0, 180.0, 180.01], (5000, 8))
for row in fl:
    lib.ffAdapterSampleFromSi(list(row[:3]), list(row[3:6]), float(row[6]), float(row[7]), 1, 0, inp)
print(f"asan run: {done} ticks, clean")
