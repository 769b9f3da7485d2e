/* Host stand-in: the FreeRTOS types and tick macros the app uses (1 tick = 1 ms). */
#ifndef FAKE_FREERTOS_H
#define FAKE_FREERTOS_H

#include <stdint.h>

typedef uint32_t TickType_t;

#define M2T(X) ((unsigned int)(X))
#define T2M(X) ((unsigned int)(X))

#endif
