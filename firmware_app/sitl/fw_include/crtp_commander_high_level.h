/* Host stand-in: the high-level commander (planner) calls the app uses
 * (modules/interface/crtp_commander_high_level.h:126,147,159,305); include
 * planner.h first, as the firmware's own users do. */
#ifndef FAKE_CRTP_COMMANDER_HIGH_LEVEL_H
#define FAKE_CRTP_COMMANDER_HIGH_LEVEL_H

#include <stdbool.h>

/** Land to height_m [m] (relative to the current height if relative) at velocity_m_s [m/s] (0: the default). */
int crtpCommanderHighLevelLandWithVelocity(const float height_m, const float velocity_m_s, bool relative);
/** Planner to its stopped (idle) state, where it requests motors off; 0 on success. */
int crtpCommanderHighLevelStop(void);
/** Planner to disabled: it writes no setpoint at all; 0 on success. */
int crtpCommanderHighLevelDisable(void);
enum trajectory_state crtpCommanderHighLevelGetPlannerState(void);

#endif
