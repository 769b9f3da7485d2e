/* Host stand-in: the supervisor query the app uses. */
#ifndef FAKE_SUPERVISOR_H
#define FAKE_SUPERVISOR_H

#include <stdbool.h>

/** True in the states that allow flight (ready, flying, level-out, landed). */
bool supervisorCanFly(void);

#endif
