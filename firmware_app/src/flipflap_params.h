// SPDX-License-Identifier: MIT
/**
 * flipflap params: the `flipflap` param group (host_tools/names.py
 * APP_PARAMS). The param system writes a shadow ffParams_t; each write marks
 * it dirty and the app task validates it through the core's config check
 * (ffAdapterConfigFromParams). A refused value is put back to the last valid
 * one (and the client told so), and the console says which field and why.
 */
#ifndef FLIPFLAP_PARAMS_H
#define FLIPFLAP_PARAMS_H

#include <stdbool.h>
#include <stdint.h>

#include "ff_adapter.h"

/** The IMU the firmware picked at boot: FF_SENSOR_MPU9250 (CF2.0) or FF_SENSOR_BMI088 (CF2.1). */
uint8_t flipflapParamsSensor(void);

/** The app's defaults: the core's, with the sensor read at run time and a 1.5 s approach. */
void flipflapParamsDefault(ffParams_t *params);

/** Load the defaults (flipflapParamsDefault) once; safe to call again. */
void flipflapParamsInit(void);

/** Look up the param ids used for client notifications (once, from the app task). */
void flipflapParamsLookUp(void);

/** True once since the last call if a param of the group was written. */
bool flipflapParamsTakeDirty(void);

/**
 * Validate the shadow. FF_OK: it becomes the last valid set. Otherwise every
 * changed field is put back to its last valid value, the console names the
 * refused field (ffErrorName) and the ffError_t is returned.
 */
int flipflapParamsCheck(void);

/** The last valid params and their fixed-point config (app task only); NULL if none passed. */
const ffParams_t *flipflapParamsValid(void);
const ffConfig_t *flipflapParamsConfig(void);

/** flipflap.bench as last written [0/1]. */
uint8_t flipflapParamsBench(void);

/** True once since the last call if flipflap.bench was written. */
bool flipflapParamsTakeBenchChanged(void);

/*
 * The motor-cut probe (docs/vehicles.md): every motor off for flipflap.probeMs samples in hover, so
 * the uSD log shows the rotors' spin-down. 40 ms at most: in a cut of T the vehicle gains at most
 * g T of sink (0.39 m/s at 40 ms) whatever the spin-down, and loses as much again while the rotors
 * spin back up; 5 ms at least: shorter cuts leave too few 1 kHz samples of the decay to fit.
 */
#define FLIPFLAP_PROBE_MS_MIN 5u
#define FLIPFLAP_PROBE_MS_MAX 40u
#define FLIPFLAP_PROBE_MS_DEFAULT 30u

/** flipflap.probeEnable as last written [0/1] (0 at boot, never persisted). */
uint8_t flipflapParamsProbeEnable(void);

/** Set flipflap.probeEnable back to 0: one probe per enable (the client sees the change). */
void flipflapParamsProbeReset(void);

/** flipflap.probeMs as last written [ms]; the app refuses a probe outside FLIPFLAP_PROBE_MS_MIN..MAX. */
uint8_t flipflapParamsProbeMs(void);

/** flipflap.go as last written [0/1]. */
uint8_t flipflapParamsGo(void);

/** Set flipflap.go back to 0 (the client sees the change). */
void flipflapParamsGoReset(void);

#endif /* FLIPFLAP_PARAMS_H */
