/* Host stand-in: the task calls the app uses. */
#ifndef FAKE_TASK_H
#define FAKE_TASK_H

#include "FreeRTOS.h"

TickType_t xTaskGetTickCount(void);
void vTaskDelayUntil(TickType_t *previousWakeTime, TickType_t timeIncrement);

#endif
