/* Host stand-in: the supervisor queries the app uses (modules/interface/supervisor.h:70,78). */
#ifndef FAKE_SUPERVISOR_H
#define FAKE_SUPERVISOR_H

#include <stdbool.h>

/** True in the states that allow flight (ready, flying, level-out, landed). */
bool supervisorCanFly(void);
/** True in flying and level-out: the airborne test. */
bool supervisorIsFlying(void);

#endif
