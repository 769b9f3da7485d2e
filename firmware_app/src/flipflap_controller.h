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

#endif /* FLIPFLAP_CONTROLLER_H */
