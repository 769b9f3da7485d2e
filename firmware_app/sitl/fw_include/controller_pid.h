/* Host stand-in: the stock PID controller's entry points. */
#ifndef FAKE_CONTROLLER_PID_H
#define FAKE_CONTROLLER_PID_H

#include "stabilizer_types.h"

void controllerPidInit(void);
bool controllerPidTest(void);
void controllerPid(control_t *control, const setpoint_t *setpoint,
                   const sensorData_t *sensors, const state_t *state,
                   const stabilizerStep_t stabilizerStep);

#endif
