/* Host stand-in: the commander calls the app uses (modules/interface/commander.h:35-53). */
#ifndef FAKE_COMMANDER_H
#define FAKE_COMMANDER_H

#include <stdint.h>

#include "stabilizer_types.h"

#define COMMANDER_PRIORITY_DISABLE 0
#define COMMANDER_PRIORITY_LOWEST 1
#define COMMANDER_PRIORITY_HIGHLEVEL 1
#define COMMANDER_PRIORITY_CRTP 2
#define COMMANDER_PRIORITY_EXTRX 3

/** The commander stamps setpoint->timestamp, hence not const. */
void commanderSetSetpoint(setpoint_t *setpoint, int priority);
void commanderRelaxPriority(void);
int commanderGetActivePriority(void);
/** Ticks (ms) since the setpoint the stabilizer last read was written. */
uint32_t commanderGetInactivityTime(void);

#endif
