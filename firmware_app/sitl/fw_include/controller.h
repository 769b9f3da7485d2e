/* Host stand-in: controller selection and the out-of-tree controller hooks
 * (modules/interface/controller/controller.h:31-58). As there, ControllerTypeOot exists only
 * under CONFIG_CONTROLLER_OOT, which a user includes autoconf.h for. */
#ifndef FAKE_CONTROLLER_H
#define FAKE_CONTROLLER_H

#include "stabilizer_types.h"

typedef enum {
  ControllerTypeAutoSelect,
  ControllerTypePID,
  ControllerTypeMellinger,
  ControllerTypeINDI,
  ControllerTypeBrescianini,
  ControllerTypeLee,
#ifdef CONFIG_CONTROLLER_OOT
  ControllerTypeOot,
#endif
  ControllerType_COUNT,
} ControllerType;

ControllerType controllerGetType(void);

void controllerOutOfTreeInit(void);
bool controllerOutOfTreeTest(void);
void controllerOutOfTree(control_t *control, const setpoint_t *setpoint,
                         const sensorData_t *sensors, const state_t *state,
                         const stabilizerStep_t stabilizerStep);

#endif
