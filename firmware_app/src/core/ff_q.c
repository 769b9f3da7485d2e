/* Saturating fixed-point helpers; the policy of each is documented in ff_q.h. */
#include "ff_q.h"

#include <stdbool.h>

int32_t ffQ16AddSat(int32_t a, int32_t b)
{
  /* Compare against the room left before forming the sum: no overflow. */
  if (b > 0 && a > INT32_MAX - b) {
    return INT32_MAX;
  }
  if (b < 0 && a < INT32_MIN - b) {
    return INT32_MIN;
  }
  return a + b;
}

int32_t ffQ16SubSat(int32_t a, int32_t b)
{
  if (b < 0 && a > INT32_MAX + b) {
    return INT32_MAX;
  }
  if (b > 0 && a < INT32_MIN + b) {
    return INT32_MIN;
  }
  return a - b;
}

int32_t ffQ16AbsSat(int32_t a)
{
  if (a >= 0) {
    return a;
  }
  return (a == INT32_MIN) ? INT32_MAX : -a;
}

int32_t ffQ16Clamp(int32_t x, int32_t lo, int32_t hi)
{
  if (x > hi) {
    x = hi;
  }
  if (x < lo) {
    x = lo;
  }
  return x;
}

int32_t ffQMulShiftRoundSat(int32_t a, int32_t b, unsigned shift)
{
  if (shift > 62u) {
    shift = 62u;
  }
  int64_t p = (int64_t)a * (int64_t)b;
  bool neg = p < 0;
  /* |p| <= 2^62, so the magnitude fits and adding half an LSB cannot wrap. */
  uint64_t m = (uint64_t)p;
  if (neg) {
    m = (uint64_t)0 - m;
  }
  uint64_t half = ((uint64_t)1 << shift) >> 1;
  m = (m + half) >> shift;
  /* Saturate the magnitude: 2^31 - 1 above zero, 2^31 below. */
  uint64_t limit = (uint64_t)INT32_MAX + (neg ? 1u : 0u);
  if (m > limit) {
    m = limit;
  }
  uint32_t r = (uint32_t)m;
  /* Two's complement negation in unsigned arithmetic, then the value in range. */
  if (neg) {
    return (r == (uint32_t)1 << 31) ? INT32_MIN : -(int32_t)r;
  }
  return (int32_t)r;
}

int32_t ffQ16MulSat(int32_t a, int32_t b)
{
  return ffQMulShiftRoundSat(a, b, 16u);
}

int32_t ffQ16ShiftRightRound(int32_t x, unsigned n)
{
  if (n == 0u) {
    return x;
  }
  if (n > 31u) {
    n = 31u;
  }
  bool neg = x < 0;
  uint32_t m = neg ? (uint32_t)0 - (uint32_t)x : (uint32_t)x;
  /* m <= 2^31 and the rounding half is <= 2^30: the sum fits in 32 bits. */
  m = (m + ((uint32_t)1 << (n - 1u))) >> n;
  /* n >= 1 keeps m <= 2^30, so the negation is in range. */
  return neg ? -(int32_t)m : (int32_t)m;
}

uint32_t ffUSqrt32(uint32_t x)
{
  uint32_t root = 0u;
  /* Digit by digit from the highest even bit at or below x (small x, few rounds). */
  uint32_t bit = (uint32_t)1 << 30;
  while (bit > x) {
    bit >>= 2;
  }
  for (; bit != 0u; bit >>= 2) {
    if (x >= root + bit) {
      x -= root + bit;
      root = (root >> 1) + bit;
    } else {
      root >>= 1;
    }
  }
  return root;
}
