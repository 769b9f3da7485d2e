/**
 * @file ff_harness.h
 * @brief Harness-only batch loops around the core: one C call steps a whole run (the simulation and
 * the tests), instead of one Python call per tick. Not part of the firmware.
 */
#ifndef FF_HARNESS_H
#define FF_HARNESS_H

#include <stddef.h>
#include <stdint.h>

#include "ff_core.h"

/** One 100 Hz sample in SI units, as the firmware hands it to ffAdapterSampleFromSi. */
typedef struct {
  float acc_g[3];    /* specific force [g] */
  float gyro_dps[3]; /* body rates [deg/s] */
  float roll_deg;    /* estimator roll [deg] */
  float pitch_deg;   /* estimator pitch [deg], nose up positive */
  uint32_t tick;     /* 100 Hz tick counter */
  uint8_t cmd;       /* ffCmd_t */
} ffHarnessSample_t;

/** Steps the core on n SI samples through the adapter; out[i] is the output of in[i]. */
void ffHarnessRunSi(ffCore_t *core, const ffHarnessSample_t *in, ffOutput_t *out, size_t n);

/**
 * The firmware's 1 kHz path on n SI samples: ffCoreWatch on every sample
 * (cut[i] its answer, 0 or 1), then ffCoreStep on every perTick-th one (in[i]
 * with i % perTick == perTick - 1, with its tick and cmd) into out[i / perTick].
 */
void ffHarnessRunWatched(ffCore_t *core, const ffHarnessSample_t *in, ffOutput_t *out, uint8_t *cut,
                         size_t n, size_t perTick);

/** Steps the core on n fixed-point inputs (no adapter); out[i] is the output of in[i]. */
void ffHarnessRunFixed(ffCore_t *core, const ffInput_t *in, ffOutput_t *out, size_t n);

#endif /* FF_HARNESS_H */
