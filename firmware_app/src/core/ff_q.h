/**
 * Saturating fixed-point helpers of the flipflap core.
 *
 * Every helper is free of undefined and implementation-defined behaviour: no
 * signed overflow (wider intermediates), no shift of a negative value (shifts
 * act on magnitudes held unsigned). The policy is in the name: Sat saturates
 * to [INT32_MIN, INT32_MAX]; Round rounds to nearest, ties away from zero
 * (symmetric, so a running mean of a zero-mean signal does not drift).
 * tests/core/test_q.py checks each paragraph against a Python reference on a
 * table of edge values.
 */
#ifndef FF_Q_H
#define FF_Q_H

#include <stdint.h>

/**
 * a + b.
 * Scaling and overflow: operands and result in the same Q format; a sum
 * beyond the int32 range saturates to INT32_MAX / INT32_MIN (checked against
 * the room left before adding, so nothing overflows). Exact otherwise.
 */
int32_t ffQ16AddSat(int32_t a, int32_t b);

/**
 * a - b.
 * Scaling and overflow: as ffQ16AddSat; INT32_MIN - 1 stays INT32_MIN and
 * 0 - INT32_MIN gives INT32_MAX.
 */
int32_t ffQ16SubSat(int32_t a, int32_t b);

/**
 * |a|.
 * Scaling and overflow: exact, except |INT32_MIN| saturates to INT32_MAX.
 */
int32_t ffQ16AbsSat(int32_t a);

/**
 * lo <= x <= hi ? x : the nearer bound. Requires lo <= hi (else returns lo).
 * Scaling and overflow: no arithmetic, cannot overflow.
 */
int32_t ffQ16Clamp(int32_t x, int32_t lo, int32_t hi);

/**
 * (a * b) / 2^shift, for Qm.n x Qp.q products (shift = the fraction bits to
 * drop, 0..62).
 * Scaling and overflow: the exact product is formed in 64 bits (it cannot
 * overflow: |a*b| <= 2^62); its magnitude is shifted right with rounding to
 * nearest, ties away from zero (so f(-a, b) = -f(a, b)); the result saturates
 * to the int32 range. shift > 62 is treated as 62.
 */
int32_t ffQMulShiftRoundSat(int32_t a, int32_t b, unsigned shift);

/**
 * Q16.16 x Q16.16 -> Q16.16: ffQMulShiftRoundSat(a, b, 16).
 * Scaling and overflow: as ffQMulShiftRoundSat: rounded to nearest (ties away
 * from zero), saturated to [INT32_MIN, INT32_MAX] (about +-32768.0).
 */
int32_t ffQ16MulSat(int32_t a, int32_t b);

/**
 * x / 2^n (n = 0..31), the signed right shift without its implementation-
 * defined part.
 * Scaling and overflow: the magnitude is shifted with rounding to nearest,
 * ties away from zero, then the sign restored; the result never exceeds |x|
 * so it cannot overflow, except n = 0 with x = INT32_MIN, which returns x
 * unchanged. n > 31 is treated as 31.
 */
int32_t ffQ16ShiftRightRound(int32_t x, unsigned n);

/**
 * floor(sqrt(x)) for unsigned 32-bit x.
 * Scaling and overflow: a Q2n input gives a Qn result (Q20 -> Q10); the
 * result is at most 65535 and exact (floor) for every input.
 */
uint32_t ffUSqrt32(uint32_t x);

#endif /* FF_Q_H */
