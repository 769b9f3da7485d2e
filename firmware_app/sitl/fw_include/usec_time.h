/* Host stand-in: the firmware's microsecond clock (hal/interface/usec_time.h). */
#ifndef FAKE_USEC_TIME_H
#define FAKE_USEC_TIME_H

#include <stdint.h>

/** Microseconds since boot. */
uint64_t usecTimestamp(void);

#endif
