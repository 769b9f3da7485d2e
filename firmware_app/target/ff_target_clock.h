/**
 * Deterministic instruction counting on QEMU's emulated Cortex-M4.
 *
 * The DWT cycle counter is not emulated, but SysTick on the processor clock is,
 * and under `-icount shift=N` QEMU advances virtual time by exactly 2^N ns per
 * executed instruction. SysTick therefore counts 168 MHz * 2^N ns per
 * instruction (21.504 at N = 7), identically on every run. The image measures
 * that ratio itself (two known instruction loops) instead of assuming it.
 */
#ifndef FF_TARGET_CLOCK_H
#define FF_TARGET_CLOCK_H

#include <stdint.h>

/** Free-running 24-bit SysTick down-counter on the processor clock. */
void ffTargetClockStart(void);

/** Current SysTick value (counts down, wraps at 2^24). */
static inline uint32_t ffTargetClockNow(void)
{
  uint32_t now = *(volatile uint32_t *)0xE000E018u;
  __asm volatile("" ::: "memory");
  return now;
}

/** Counts elapsed between two ffTargetClockNow() readings (< 2^24 apart). */
static inline uint32_t ffTargetClockElapsed(uint32_t before, uint32_t after)
{
  return (before - after) & 0x00FFFFFFu;
}

typedef struct {
  uint32_t countsPerKiloInsn;  /* SysTick counts per 1000 instructions */
  uint32_t bracketCounts;      /* counts read by an empty ffTargetClockNow() pair */
} ffTargetCalibration_t;

/**
 * Run a subs/bne loop of 1000 and of 11000 iterations; the difference is
 * exactly 20000 instructions, so countsPerKiloInsn = difference / 20.
 */
void ffTargetClockCalibrate(ffTargetCalibration_t *cal);

/** Instructions between two readings, bracket overhead removed, rounded. */
uint32_t ffTargetClockToInsns(const ffTargetCalibration_t *cal, uint32_t counts);

#endif /* FF_TARGET_CLOCK_H */
