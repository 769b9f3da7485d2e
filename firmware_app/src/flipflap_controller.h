// SPDX-License-Identifier: MIT
/**
 * flipflap controller: the out-of-tree controller hook (CONFIG_CONTROLLER_OOT).
 *
 * controllerOutOfTree() runs in the stabilizer task every 1 ms. Every 10 ms
 * (RATE_100_HZ) it feeds the stabilizer's own sensor sample to the core and
 * holds the core's command until the next tick. With no maneuver active it
 * passes the commander's setpoint to the stock PID, so the vehicle flies as
 * usual. The null setpoint, or the supervisor refusing flight, always gives
 * motors off (and stops an active maneuver).
 */
#ifndef FLIPFLAP_CONTROLLER_H
#define FLIPFLAP_CONTROLLER_H

#include "controller.h"
#include "ff_core.h"

/** The core's output of the latest 100 Hz tick (for tests and the app). */
const ffOutput_t *flipflapControllerOutput(void);

/** The paper's vehicle's weight [N]: 42 g (the paper, with legs) x 9.81 m/s^2. */
#define FLIPFLAP_HOVER_WEIGHT_N 0.412f

/**
 * The hover thrust command (0..65535) the level hold flies: the mean command
 * of ordinary flight before the START, or, with none seen, the paper's
 * vehicle's weight through Foerster's map (ffAdapterThrustCommandFromN).
 */
uint16_t flipflapControllerHoverThrust(void);

#endif /* FLIPFLAP_CONTROLLER_H */
