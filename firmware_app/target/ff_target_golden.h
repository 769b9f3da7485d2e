/**
 * Layout of the golden-vector file written by sim_harness/target/golden.py and
 * replayed by ff_target_main.c. Every item is a little-endian 32-bit word
 * (floats as their IEEE-754 bits) or a fixed-size NUL-padded name, so the file
 * does not depend on either compiler's struct layout.
 *
 * file:   FF_GOLDEN_MAGIC, FF_GOLDEN_VERSION, vectorCount, configSize,
 *         configFieldCount, then per ffConfig_t field: name[32], offset, size
 * vector: FF_GOLDEN_VECTOR_MAGIC, name[48], configSource, params[21]
 *         (strategy, the 19 floats, sensor: ffParams_t order), adapter rc,
 *         config bytes (configSize rounded up to 4), init rc, tickCount
 * tick:   flags, si[8] (acc xyz, gyro xyz, roll, pitch as float bits), tick,
 *         cmd, adapter ok, input[12], output[17] (see the field tables)
 */
#ifndef FF_TARGET_GOLDEN_H
#define FF_TARGET_GOLDEN_H

#define FF_GOLDEN_MAGIC 0x56474646u         /* "FFGV" */
#define FF_GOLDEN_VERSION 2u
#define FF_GOLDEN_VECTOR_MAGIC 0x54434556u  /* "VECT" */
#define FF_GOLDEN_NAME_LEN 48u
#define FF_GOLDEN_FIELD_NAME_LEN 32u

/* configSource: where the vector's ffConfig_t comes from */
#define FF_GOLDEN_CONFIG_FROM_PARAMS 0u  /* ffAdapterConfigFromParams on the target */
#define FF_GOLDEN_CONFIG_RAW 1u          /* the bytes as given (core-level checks) */

/* tick flags */
#define FF_GOLDEN_TICK_SI 0x1u     /* convert si[] with ffAdapterSampleFromSi */
#define FF_GOLDEN_TICK_RESET 0x2u  /* ffCoreReset before this tick */
#define FF_GOLDEN_TICK_WATCH 0x4u  /* a 1 kHz sample for ffCoreWatch, not ffCoreStep: its answer in output word 0 */

#define FF_GOLDEN_PARAM_WORDS 21u
#define FF_GOLDEN_SI_WORDS 8u
#define FF_GOLDEN_INPUT_WORDS 12u
#define FF_GOLDEN_OUTPUT_WORDS 17u
#define FF_GOLDEN_TICK_WORDS (1u + FF_GOLDEN_SI_WORDS + 3u + FF_GOLDEN_INPUT_WORDS + FF_GOLDEN_OUTPUT_WORDS)

#endif /* FF_TARGET_GOLDEN_H */
