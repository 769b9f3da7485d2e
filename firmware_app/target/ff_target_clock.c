#include "ff_target_clock.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_CSR_ENABLE 0x1u
#define SYST_CSR_CLKSOURCE_CPU 0x4u

void ffTargetClockStart(void)
{
  SYST_CSR = 0u;
  SYST_RVR = 0x00FFFFFFu;
  SYST_CVR = 0u;
  SYST_CSR = SYST_CSR_ENABLE | SYST_CSR_CLKSOURCE_CPU;  /* no interrupt */
}

/* 2 * iterations instructions between the readings, plus the loop setup that
 * is the same for every iteration count and cancels in the difference. */
__attribute__((noinline)) static uint32_t clockTimeLoop(uint32_t iterations)
{
  uint32_t before = ffTargetClockNow();
  __asm volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(iterations) : : "cc");
  uint32_t after = ffTargetClockNow();
  return ffTargetClockElapsed(before, after);
}

void ffTargetClockCalibrate(ffTargetCalibration_t *cal)
{
  uint32_t shortLoop = clockTimeLoop(1000u);
  uint32_t longLoop = clockTimeLoop(11000u);
  cal->countsPerKiloInsn = (longLoop - shortLoop + 10u) / 20u;
  uint32_t before = ffTargetClockNow();
  uint32_t after = ffTargetClockNow();
  cal->bracketCounts = ffTargetClockElapsed(before, after);
}

uint32_t ffTargetClockToInsns(const ffTargetCalibration_t *cal, uint32_t counts)
{
  if (cal->countsPerKiloInsn == 0u) {
    return 0u;
  }
  uint32_t net = counts > cal->bracketCounts ? counts - cal->bracketCounts : 0u;
  return (uint32_t)(((uint64_t)net * 1000u + cal->countsPerKiloInsn / 2u) / cal->countsPerKiloInsn);
}
