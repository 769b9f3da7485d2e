/* Host stand-in: the out-of-tree controller hooks (CONFIG_CONTROLLER_OOT). */
#ifndef FAKE_CONTROLLER_H
#define FAKE_CONTROLLER_H

#include "stabilizer_types.h"

void controllerOutOfTreeInit(void);
bool controllerOutOfTreeTest(void);
void controllerOutOfTree(control_t *control, const setpoint_t *setpoint,
                         const sensorData_t *sensors, const state_t *state,
                         const stabilizerStep_t stabilizerStep);

#endif
