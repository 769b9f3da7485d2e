"""ff_q.h: every helper against a Python integer reference on a table of edge values (and at random).

Each test states the helper's "scaling and overflow" paragraph as a property.
"""

from __future__ import annotations

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st

I32_MIN, I32_MAX = -(2**31), 2**31 - 1
EDGES = [I32_MIN, I32_MIN + 1, -(2**30), -65537, -65536, -65535, -32769, -32768, -2, -1, 0, 1, 2,
         32767, 32768, 65535, 65536, 65537, 2**30, I32_MAX - 1, I32_MAX]
i32 = st.integers(I32_MIN, I32_MAX)


def sat(x: int) -> int:
    return max(I32_MIN, min(I32_MAX, x))


def round_shift(x: int, n: int) -> int:
    """x / 2^n rounded to nearest, ties away from zero (exact rational arithmetic)."""
    if n == 0:
        return x
    m = (abs(x) + (1 << (n - 1))) >> n
    return -m if x < 0 else m


def test_that_add_and_sub_saturate_at_the_int32_limits_and_are_exact_inside(ff):
    _, lib = ff
    for a, b in itertools.product(EDGES, EDGES):
        assert lib.ffQ16AddSat(a, b) == sat(a + b), (a, b)
        assert lib.ffQ16SubSat(a, b) == sat(a - b), (a, b)


def test_that_abs_saturates_only_at_int32_min(ff):
    _, lib = ff
    for a in EDGES:
        assert lib.ffQ16AbsSat(a) == sat(abs(a))
    assert lib.ffQ16AbsSat(I32_MIN) == I32_MAX


def test_that_clamp_returns_the_nearer_bound(ff):
    _, lib = ff
    for x, lo, hi in itertools.product(EDGES, [-65536, 0, 5], [5, 65536, I32_MAX]):
        assert lib.ffQ16Clamp(x, lo, hi) == min(max(x, lo), hi)
    assert lib.ffQ16Clamp(0, 10, -10) == 10  # lo > hi: lo


def test_that_mul_rounds_to_nearest_ties_away_and_saturates(ff):
    _, lib = ff
    for a, b in itertools.product(EDGES, EDGES):
        assert lib.ffQ16MulSat(a, b) == sat(round_shift(a * b, 16)), (a, b)
    # ties: 1.5 LSB and -1.5 LSB round away from zero
    assert lib.ffQ16MulSat(3, 32768) == 2
    assert lib.ffQ16MulSat(-3, 32768) == -2
    assert lib.ffQ16MulSat(1, 32767) == 0
    # saturation: 256.0 * 256.0 = 65536.0 is beyond Q16.16
    assert lib.ffQ16MulSat(256 << 16, 256 << 16) == I32_MAX
    assert lib.ffQ16MulSat(-(256 << 16), 256 << 16) == I32_MIN


def test_that_mul_shift_is_odd_symmetric_for_every_shift(ff):
    _, lib = ff
    for shift in (0, 1, 15, 16, 31, 32, 33, 62):
        for a, b in itertools.product(EDGES[::3], EDGES[::2]):
            expect = sat(round_shift(a * b, shift))
            assert lib.ffQMulShiftRoundSat(a, b, shift) == expect, (a, b, shift)
    assert lib.ffQMulShiftRoundSat(I32_MIN, I32_MIN, 99) == lib.ffQMulShiftRoundSat(I32_MIN, I32_MIN, 62) == 1


def test_that_shift_right_rounds_symmetrically_and_never_overflows(ff):
    _, lib = ff
    for x in EDGES:
        for n in (0, 1, 5, 6, 16, 30, 31):
            assert lib.ffQ16ShiftRightRound(x, n) == round_shift(x, n), (x, n)
        assert lib.ffQ16ShiftRightRound(x, 40) == round_shift(x, 31)
    assert lib.ffQ16ShiftRightRound(-48, 5) == -2 and lib.ffQ16ShiftRightRound(48, 5) == 2  # ties away
    assert lib.ffQ16ShiftRightRound(-47, 5) == -1


def test_that_usqrt_is_the_exact_floor_root(ff):
    _, lib = ff
    import math

    for x in [0, 1, 2, 3, 4, 15, 16, 17, 2**20, 2**30, 2**31, 2**32 - 1, 65535**2, 65536**2 - 1]:
        assert lib.ffUSqrt32(x) == math.isqrt(x), x


@settings(max_examples=400, deadline=None)
@given(a=i32, b=i32, n=st.integers(0, 31))
def test_that_random_operands_obey_the_same_policies(ff, a, b, n):
    _, lib = ff
    import math

    assert lib.ffQ16AddSat(a, b) == sat(a + b)
    assert lib.ffQ16SubSat(a, b) == sat(a - b)
    assert lib.ffQ16MulSat(a, b) == sat(round_shift(a * b, 16))
    assert lib.ffQMulShiftRoundSat(a, b, 32) == sat(round_shift(a * b, 32))
    assert lib.ffQ16ShiftRightRound(a, n) == round_shift(a, n)
    assert lib.ffUSqrt32(a & 0xFFFFFFFF) == math.isqrt(a & 0xFFFFFFFF)
