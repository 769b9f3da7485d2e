/**
 * @file ff_harness.c
 * @brief The batch loops of ff_harness.h.
 */
#include "ff_harness.h"

#include "ff_adapter.h"

void ffHarnessRunSi(ffCore_t *core, const ffHarnessSample_t *in, ffOutput_t *out, size_t n)
{
  for (size_t i = 0; i < n; i++) {
    ffInput_t x;
    (void)ffAdapterSampleFromSi(in[i].acc_g, in[i].gyro_dps, in[i].roll_deg, in[i].pitch_deg,
                                in[i].tick, in[i].cmd, &x);
    ffCoreStep(core, &x, &out[i]);
  }
}

void ffHarnessRunWatched(ffCore_t *core, const ffHarnessSample_t *in, ffOutput_t *out, uint8_t *cut,
                         size_t n, size_t perTick)
{
  for (size_t i = 0; i < n; i++) {
    ffInput_t x;
    (void)ffAdapterSampleFromSi(in[i].acc_g, in[i].gyro_dps, in[i].roll_deg, in[i].pitch_deg,
                                in[i].tick, in[i].cmd, &x);
    cut[i] = ffCoreWatch(core, &x) ? 1u : 0u;
    if (perTick > 0u && i % perTick == perTick - 1u) {
      ffCoreStep(core, &x, &out[i / perTick]);
    }
  }
}

void ffHarnessRunFixed(ffCore_t *core, const ffInput_t *in, ffOutput_t *out, size_t n)
{
  for (size_t i = 0; i < n; i++) {
    ffCoreStep(core, &in[i], &out[i]);
  }
}
