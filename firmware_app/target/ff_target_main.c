/**
 * target-test: replay golden vectors through the core on the emulated
 * STM32F405 and compare every field of every tick, bit for bit, with the
 * outputs the host's cffi build produced for the same inputs.
 *
 * The vectors come from a host file read over semihosting (see
 * ff_target_golden.h), streamed tick by tick, so their number is not bounded
 * by the 128 KiB of RAM. The first host argument names the file.
 * Each ffCoreStep (and each ffAdapterSampleFromSi) is bracketed by SysTick
 * readings; under `qemu -icount` those give exact instruction counts.
 *
 * Exit status: 0 when every tick matched, 1 on a mismatch, 2 on a bad file.
 */
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "ff_adapter.h"
#include "ff_core.h"
#include "ff_target_clock.h"
#include "ff_target_golden.h"

#define TARGET_DEFAULT_GOLDEN "build/target/golden.bin"
#define TARGET_MAX_REPORTS 20u
#define TARGET_HIST_BINS 4096u
#define TARGET_MAX_CONFIG_FIELDS 64u
#define TARGET_MAX_CONFIG_BYTES 1024u

/* Unsized, then checked: a word added to the file without a name fails the build. */
static const char *const inputNames[] = {
  "in.accQ16[0]", "in.accQ16[1]", "in.accQ16[2]", "in.gyroQ16[0]", "in.gyroQ16[1]",
  "in.gyroQ16[2]", "in.rollQ16", "in.pitchQ16", "in.tick", "in.cmd", "in.valid", "in.dtUs",
};

static const char *const outputNames[] = {
  "phase", "mode", "abortReason", "setpointPitchQ16", "setpointThrust",
  "motorRatio[0]", "motorRatio[1]", "motorRatio[2]", "motorRatio[3]", "flapThrust",
  "impactTick", "detectQ16", "thetaQ16", "thetaRateQ16", "pitchQ16", "pTermQ16", "dTermQ16",
};
_Static_assert(sizeof inputNames / sizeof inputNames[0] == FF_GOLDEN_INPUT_WORDS,
               "one name per input word");
_Static_assert(sizeof outputNames / sizeof outputNames[0] == FF_GOLDEN_OUTPUT_WORDS,
               "one name per output word");

typedef struct {
  char name[FF_GOLDEN_FIELD_NAME_LEN + 1];
  uint32_t offset;
  uint32_t size;
} configField_t;

typedef struct {
  FILE *file;
  uint32_t configSize;
  uint32_t configFieldCount;
  configField_t configFields[TARGET_MAX_CONFIG_FIELDS];
  char vectorName[FF_GOLDEN_NAME_LEN + 1];
  uint32_t mismatches;
  uint32_t reports;
  bool tickOk;
  uint32_t setupsMatched;  /* vectors whose config conversion and init matched */
  /* instruction counts: ffCoreStep alone, and adapter + core on SI ticks */
  uint32_t histCore[TARGET_HIST_BINS];
  uint32_t histBoth[TARGET_HIST_BINS];
  uint32_t nCore;
  uint32_t nBoth;
  uint32_t worstCore;
  uint32_t worstBoth;
  uint32_t worstByPhase[FF_PHASE_COUNT];  /* ffCoreStep, by the phase it returned */
  char worstCoreVector[FF_GOLDEN_NAME_LEN + 1];
  uint32_t worstCoreTick;
  uint32_t worstWatch;  /* ffCoreWatch, on the watch ticks */
  uint32_t nWatch;
  ffTargetCalibration_t cal;
} target_t;

/* static: the context holds two histograms, too big for a comfortable stack */
static target_t target;
static uint8_t fileBuffer[8192];

static bool targetReadWords(target_t *t, uint32_t *words, size_t count)
{
  return fread(words, sizeof(uint32_t), count, t->file) == count;
}

static bool targetReadName(target_t *t, char *name, size_t len)
{
  if (fread(name, 1, len, t->file) != len) {
    return false;
  }
  name[len] = '\0';
  return true;
}

/* tick < 0: the vector's setup (params conversion, ffCoreInit) */
static void targetMismatch(target_t *t, long tick, const char *field, uint32_t got,
                           uint32_t expected)
{
  t->mismatches++;
  t->tickOk = false;
  if (t->reports < TARGET_MAX_REPORTS) {
    t->reports++;
    char where[24];
    if (tick < 0) {
      snprintf(where, sizeof where, "setup");
    } else {
      snprintf(where, sizeof where, "tick %ld", tick);
    }
    printf("target-test: MISMATCH vector '%s' %s field %s: target %ld (0x%08lx), "
           "host %ld (0x%08lx)\n",
           t->vectorName, where, field, (long)(int32_t)got, (unsigned long)got,
           (long)(int32_t)expected, (unsigned long)expected);
  }
}

static void targetCompare(target_t *t, long tick, const char *field, uint32_t got,
                          uint32_t expected)
{
  if (got != expected) {
    targetMismatch(t, tick, field, got, expected);
  }
}

static float targetFloat(uint32_t bits)
{
  float f;
  memcpy(&f, &bits, sizeof f);
  return f;
}

static void targetParamsFromWords(const uint32_t *w, ffParams_t *p)
{
  p->strategy = (uint8_t)w[0];
  p->approachPitch_deg = targetFloat(w[1]);
  p->approachThrust_N = targetFloat(w[2]);
  p->approachDuration_s = targetFloat(w[3]);
  p->impactAcc_g = targetFloat(w[4]);
  p->armDelay_s = targetFloat(w[5]);
  p->kp = targetFloat(w[6]);
  p->kd = targetFloat(w[7]);
  p->pdFullScale_N = targetFloat(w[8]);
  p->flapThrustMax = targetFloat(w[9]);
  p->thetaRef_deg = targetFloat(w[10]);
  p->legAngle_deg = targetFloat(w[11]);
  p->perchRate_dps = targetFloat(w[12]);
  p->perchBand_deg = targetFloat(w[13]);
  p->perchHold_s = targetFloat(w[14]);
  p->flipTimeout_s = targetFloat(w[15]);
  p->flapTimeout_s = targetFloat(w[16]);
  p->stuckTime_s = targetFloat(w[17]);
  p->clipTime_s = targetFloat(w[18]);
  p->flapArmRate_dps = targetFloat(w[19]);
  p->sensor = (uint8_t)w[20];
}

static void targetInputToWords(const ffInput_t *in, uint32_t *w)
{
  for (int i = 0; i < 3; i++) {
    w[i] = (uint32_t)in->accQ16[i];
    w[3 + i] = (uint32_t)in->gyroQ16[i];
  }
  w[6] = (uint32_t)in->rollQ16;
  w[7] = (uint32_t)in->pitchQ16;
  w[8] = in->tick;
  w[9] = in->cmd;
  w[10] = in->valid ? 1u : 0u;
  w[11] = in->dtUs;
}

static void targetInputFromWords(const uint32_t *w, ffInput_t *in)
{
  for (int i = 0; i < 3; i++) {
    in->accQ16[i] = (int32_t)w[i];
    in->gyroQ16[i] = (int32_t)w[3 + i];
  }
  in->rollQ16 = (int32_t)w[6];
  in->pitchQ16 = (int32_t)w[7];
  in->tick = w[8];
  in->cmd = (uint8_t)w[9];
  in->valid = w[10] != 0u;
  in->dtUs = w[11];
}

static void targetOutputToWords(const ffOutput_t *out, uint32_t *w)
{
  w[0] = out->phase;
  w[1] = out->mode;
  w[2] = out->abortReason;
  w[3] = (uint32_t)out->setpointPitchQ16;
  w[4] = out->setpointThrust;
  for (int i = 0; i < 4; i++) {
    w[5 + i] = out->motorRatio[i];
  }
  w[9] = out->flapThrust;
  w[10] = out->impactTick;
  w[11] = (uint32_t)out->detectQ16;
  w[12] = (uint32_t)out->thetaQ16;
  w[13] = (uint32_t)out->thetaRateQ16;
  w[14] = (uint32_t)out->pitchQ16;
  w[15] = (uint32_t)out->pTermQ16;
  w[16] = (uint32_t)out->dTermQ16;
}

static void targetHistAdd(uint32_t *hist, uint32_t *n, uint32_t insns)
{
  hist[insns < TARGET_HIST_BINS ? insns : TARGET_HIST_BINS - 1u]++;
  (*n)++;
}

static uint32_t targetHistMedian(const uint32_t *hist, uint32_t n)
{
  uint32_t seen = 0u;
  for (uint32_t bin = 0u; bin < TARGET_HIST_BINS; bin++) {
    seen += hist[bin];
    if (2u * seen >= n && n > 0u) {
      return bin;
    }
  }
  return 0u;
}

static void targetCompareConfig(target_t *t, const uint8_t *got, const uint8_t *expected)
{
  for (uint32_t f = 0u; f < t->configFieldCount; f++) {
    const configField_t *field = &t->configFields[f];
    if (memcmp(got + field->offset, expected + field->offset, field->size) != 0) {
      uint32_t g = 0u;
      uint32_t e = 0u;
      memcpy(&g, got + field->offset, field->size < 4u ? field->size : 4u);
      memcpy(&e, expected + field->offset, field->size < 4u ? field->size : 4u);
      char name[FF_GOLDEN_FIELD_NAME_LEN + 8];
      snprintf(name, sizeof name, "config.%s", field->name);
      targetMismatch(t, -1, name, g, e);
    }
  }
}

/** Returns the number of ticks that matched, or -1 on a malformed file. */
/* A 1 kHz watch sample: its answer in the first output word, the rest stay zero. */
static void targetWatch(target_t *t, ffCore_t *core, const ffInput_t *in, ffOutput_t *out)
{
  uint32_t before = ffTargetClockNow();
  out->phase = ffCoreWatch(core, in) ? 1u : 0u;
  uint32_t after = ffTargetClockNow();
  uint32_t insns = ffTargetClockToInsns(&t->cal, ffTargetClockElapsed(before, after));
  t->worstWatch = (insns > t->worstWatch) ? insns : t->worstWatch;
  t->nWatch++;
}

/* A 100 Hz step, timed alone and with its adapter conversion. */
static void targetStep(target_t *t, ffCore_t *core, const ffInput_t *in, ffOutput_t *out, uint32_t flags,
                       uint32_t adapterInsns, uint32_t i)
{
  uint32_t before = ffTargetClockNow();
  ffCoreStep(core, in, out);
  uint32_t after = ffTargetClockNow();
  uint32_t coreInsns = ffTargetClockToInsns(&t->cal, ffTargetClockElapsed(before, after));
  targetHistAdd(t->histCore, &t->nCore, coreInsns);
  if (coreInsns > t->worstCore) {
    t->worstCore = coreInsns;
    memcpy(t->worstCoreVector, t->vectorName, sizeof t->worstCoreVector);
    t->worstCoreTick = i;
  }
  if (out->phase < FF_PHASE_COUNT && coreInsns > t->worstByPhase[out->phase]) {
    t->worstByPhase[out->phase] = coreInsns;
  }
  if (flags & FF_GOLDEN_TICK_SI) {
    uint32_t both = adapterInsns + coreInsns;
    targetHistAdd(t->histBoth, &t->nBoth, both);
    if (both > t->worstBoth) {
      t->worstBoth = both;
    }
  }
}

static long targetRunVector(target_t *t, uint32_t index, uint32_t *tickCountOut)
{
  uint32_t magic = 0u;
  uint32_t params[FF_GOLDEN_PARAM_WORDS];
  uint32_t source = 0u;
  uint32_t adapterRc = 0u;
  uint32_t initRc = 0u;
  uint32_t tickCount = 0u;
  static uint8_t configBytes[TARGET_MAX_CONFIG_BYTES];
  const uint32_t configWords = (t->configSize + 3u) / 4u;

  if (!targetReadWords(t, &magic, 1) || magic != FF_GOLDEN_VECTOR_MAGIC ||
      !targetReadName(t, t->vectorName, FF_GOLDEN_NAME_LEN) || !targetReadWords(t, &source, 1) ||
      !targetReadWords(t, params, FF_GOLDEN_PARAM_WORDS) || !targetReadWords(t, &adapterRc, 1) ||
      fread(configBytes, 4, configWords, t->file) != configWords ||
      !targetReadWords(t, &initRc, 1) || !targetReadWords(t, &tickCount, 1)) {
    printf("target-test: golden file: vector %lu header is truncated or corrupt\n",
           (unsigned long)index);
    return -1;
  }

  /* Both sides start from zeroed storage (cffi's ffi.new zeroes too), so even
   * a refused init steps from identical bytes. */
  static ffConfig_t config;
  static ffCore_t core;
  memset(&config, 0, sizeof config);
  memset(&core, 0, sizeof core);
  t->tickOk = true;
  if (source == FF_GOLDEN_CONFIG_FROM_PARAMS) {
    ffParams_t p;
    memset(&p, 0, sizeof p);
    targetParamsFromWords(params, &p);
    int rc = ffAdapterConfigFromParams(&p, &config);
    targetCompare(t, -1, "ffAdapterConfigFromParams", (uint32_t)rc, adapterRc);
    targetCompareConfig(t, (const uint8_t *)&config, configBytes);
  } else {
    memcpy(&config, configBytes, sizeof config);
  }
  int rc = ffCoreInit(&core, &config);
  targetCompare(t, -1, "ffCoreInit", (uint32_t)rc, initRc);
  if (t->tickOk) {
    t->setupsMatched++;
  }

  long matched = 0;
  for (uint32_t i = 0u; i < tickCount; i++) {
    uint32_t w[FF_GOLDEN_TICK_WORDS];
    if (!targetReadWords(t, w, FF_GOLDEN_TICK_WORDS)) {
      printf("target-test: golden file: vector '%s' is truncated at tick %lu\n", t->vectorName,
             (unsigned long)i);
      return -1;
    }
    const uint32_t flags = w[0];
    const uint32_t *si = &w[1];
    const uint32_t *expIn = &w[1 + FF_GOLDEN_SI_WORDS + 3];
    const uint32_t *expOut = expIn + FF_GOLDEN_INPUT_WORDS;
    t->tickOk = true;
    if (flags & FF_GOLDEN_TICK_RESET) {
      ffCoreReset(&core);
    }

    ffInput_t in;
    memset(&in, 0, sizeof in);
    uint32_t adapterInsns = 0u;
    if (flags & FF_GOLDEN_TICK_SI) {
      float acc[3] = {targetFloat(si[0]), targetFloat(si[1]), targetFloat(si[2])};
      float gyro[3] = {targetFloat(si[3]), targetFloat(si[4]), targetFloat(si[5])};
      uint32_t before = ffTargetClockNow();
      bool ok = ffAdapterSampleFromSi(acc, gyro, targetFloat(si[6]), targetFloat(si[7]),
                                      w[1 + FF_GOLDEN_SI_WORDS], (uint8_t)w[2 + FF_GOLDEN_SI_WORDS],
                                      &in);
      uint32_t after = ffTargetClockNow();
      adapterInsns = ffTargetClockToInsns(&t->cal, ffTargetClockElapsed(before, after));
      targetCompare(t, (long)i, "ffAdapterSampleFromSi", ok ? 1u : 0u, w[3 + FF_GOLDEN_SI_WORDS]);
      uint32_t gotIn[FF_GOLDEN_INPUT_WORDS];
      targetInputToWords(&in, gotIn);
      for (uint32_t k = 0u; k < FF_GOLDEN_INPUT_WORDS; k++) {
        targetCompare(t, (long)i, inputNames[k], gotIn[k], expIn[k]);
      }
    } else {
      targetInputFromWords(expIn, &in);
    }

    ffOutput_t out;
    memset(&out, 0, sizeof out);
    if (flags & FF_GOLDEN_TICK_WATCH) {
      targetWatch(t, &core, &in, &out);
    } else {
      targetStep(t, &core, &in, &out, flags, adapterInsns, i);
    }

    uint32_t gotOut[FF_GOLDEN_OUTPUT_WORDS];
    targetOutputToWords(&out, gotOut);
    for (uint32_t k = 0u; k < FF_GOLDEN_OUTPUT_WORDS; k++) {
      targetCompare(t, (long)i, outputNames[k], gotOut[k], expOut[k]);
    }
    if (t->tickOk) {
      matched++;
    }
  }
  *tickCountOut = tickCount;
  return matched;
}

static bool targetReadHeader(target_t *t, uint32_t *vectorCount)
{
  uint32_t head[5];
  if (!targetReadWords(t, head, 5) || head[0] != FF_GOLDEN_MAGIC) {
    printf("target-test: golden file: not a golden-vector file (bad magic)\n");
    return false;
  }
  if (head[1] != FF_GOLDEN_VERSION) {
    printf("target-test: golden file: version %lu, this image reads %lu\n", (unsigned long)head[1],
           (unsigned long)FF_GOLDEN_VERSION);
    return false;
  }
  *vectorCount = head[2];
  t->configSize = head[3];
  t->configFieldCount = head[4];
  if (t->configSize != sizeof(ffConfig_t)) {
    printf("target-test: sizeof(ffConfig_t) is %lu on the host, %lu here: layouts differ\n",
           (unsigned long)t->configSize, (unsigned long)sizeof(ffConfig_t));
    return false;
  }
  if (t->configFieldCount > TARGET_MAX_CONFIG_FIELDS || t->configSize > TARGET_MAX_CONFIG_BYTES) {
    printf("target-test: golden file: %lu config fields, at most %u allowed\n",
           (unsigned long)t->configFieldCount, (unsigned)TARGET_MAX_CONFIG_FIELDS);
    return false;
  }
  for (uint32_t f = 0u; f < t->configFieldCount; f++) {
    configField_t *field = &t->configFields[f];
    uint32_t pos[2];
    if (!targetReadName(t, field->name, FF_GOLDEN_FIELD_NAME_LEN) || !targetReadWords(t, pos, 2) ||
        pos[0] + pos[1] > t->configSize) {
      printf("target-test: golden file: config field %lu is corrupt\n", (unsigned long)f);
      return false;
    }
    field->offset = pos[0];
    field->size = pos[1];
  }
  return true;
}

/* SYS_GET_CMDLINE: QEMU passes the -semihosting-config arg=... words, space
 * separated (the image's name first). False when it fails or does not fit. */
static bool targetCommandLine(char *buf, uint32_t len)
{
  uint32_t block[2] = {(uint32_t)(uintptr_t)buf, len};
  register uint32_t op __asm("r0") = 0x15u;
  register uint32_t arg __asm("r1") = (uint32_t)(uintptr_t)block;
  __asm volatile("bkpt 0xab" : "+r"(op) : "r"(arg) : "memory");
  return op == 0u;
}

/* The golden file: the first argument after the image's name, else the default. */
static const char *targetGoldenPath(char *cmdline, uint32_t len)
{
  if (!targetCommandLine(cmdline, len)) {
    return NULL;
  }
  char *space = strchr(cmdline, ' ');
  if (space == NULL || space[1] == '\0') {
    return TARGET_DEFAULT_GOLDEN;
  }
  char *path = space + 1;
  char *end = strchr(path, ' ');
  if (end != NULL) {
    *end = '\0';
  }
  return path;
}

int main(void)
{
  target_t *t = &target;
  static char cmdline[1024];
  const char *path = targetGoldenPath(cmdline, sizeof cmdline);
  if (path == NULL) {
    printf("target-test: no semihosting command line (longer than %u bytes?)\n",
           (unsigned)sizeof cmdline);
    return 2;
  }

  ffTargetClockStart();
  ffTargetClockCalibrate(&t->cal);
  printf("target-calibration: %lu SysTick counts per 1000 instructions (subs/bne loops of 11000 "
         "vs 1000 iterations), bracket %lu counts\n",
         (unsigned long)t->cal.countsPerKiloInsn, (unsigned long)t->cal.bracketCounts);

  t->file = fopen(path, "rb");
  if (t->file == NULL) {
    printf("target-test: cannot open golden file %s\n", path);
    return 2;
  }
  setvbuf(t->file, (char *)fileBuffer, _IOFBF, sizeof fileBuffer);

  uint32_t vectorCount = 0u;
  if (!targetReadHeader(t, &vectorCount)) {
    return 2;
  }
  unsigned long ticks = 0u;
  unsigned long matched = 0u;
  for (uint32_t v = 0u; v < vectorCount; v++) {
    uint32_t tickCount = 0u;
    long ok = targetRunVector(t, v, &tickCount);
    if (ok < 0) {
      return 2;
    }
    ticks += tickCount;
    matched += (unsigned long)ok;
  }
  fclose(t->file);

  printf("target-insns: ffCoreStep worst %lu median %lu over %lu ticks (worst: vector '%s' "
         "tick %lu)\n",
         (unsigned long)t->worstCore, (unsigned long)targetHistMedian(t->histCore, t->nCore),
         (unsigned long)t->nCore, t->worstCoreVector, (unsigned long)t->worstCoreTick);
  printf("target-insns: ffCoreStep worst by phase:");
  for (int phase = 0; phase < FF_PHASE_COUNT; phase++) {
    printf(" %s %lu", ffPhaseName(phase), (unsigned long)t->worstByPhase[phase]);
  }
  printf("\n");
  printf("target-insns: ffCoreWatch worst %lu over %lu samples\n", (unsigned long)t->worstWatch,
         (unsigned long)t->nWatch);
  printf("target-insns: ffAdapterSampleFromSi+ffCoreStep worst %lu median %lu over %lu ticks\n",
         (unsigned long)t->worstBoth, (unsigned long)targetHistMedian(t->histBoth, t->nBoth),
         (unsigned long)t->nBoth);
  if (t->mismatches > t->reports) {
    printf("target-test: %lu more mismatches not shown\n",
           (unsigned long)(t->mismatches - t->reports));
  }
  printf("target-test: %lu/%lu configs matched (adapter conversion and ffCoreInit)\n",
         (unsigned long)t->setupsMatched, (unsigned long)vectorCount);
  printf("target-test: %lu/%lu ticks matched in %lu vectors\n", matched, ticks,
         (unsigned long)vectorCount);
  return (t->mismatches == 0u && matched == ticks) ? 0 : 1;
}
