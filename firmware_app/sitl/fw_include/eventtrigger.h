/*
 * Host stand-in for the event trigger API: the descriptor types and an
 * EVENTTRIGGER macro for the two-field events the app declares (it defines
 * eventTrigger_NAME and eventTrigger_NAME_payload as the firmware's does).
 */
#ifndef FAKE_EVENTTRIGGER_H
#define FAKE_EVENTTRIGGER_H

#include <stdint.h>

enum eventtriggerType_e {
  eventtriggerType_uint8 = 1,
  eventtriggerType_uint16 = 2,
  eventtriggerType_uint32 = 3,
  eventtriggerType_int8 = 4,
  eventtriggerType_int16 = 5,
  eventtriggerType_int32 = 6,
  eventtriggerType_float = 7,
};

typedef struct eventtriggerPayloadDesc_s {
  enum eventtriggerType_e type;
  const char *name;
} eventtriggerPayloadDesc;

typedef struct eventtrigger_s {
  const char *name;
  const struct eventtriggerPayloadDesc_s *payloadDesc;
  uint8_t numPayloadVariables;
  void *payload;
  uint8_t payloadSize;
} eventtrigger;

void eventTrigger(const eventtrigger *event);

#define EVENTTRIGGER(NAME, T1, N1, T2, N2) \
  static struct { \
    T1##_t N1; \
    T2##_t N2; \
  } __attribute__((packed)) eventTrigger_##NAME##_payload; \
  static const eventtriggerPayloadDesc fakeEventDesc_##NAME[] = { \
    { .type = eventtriggerType_##T1, .name = #N1 }, \
    { .type = eventtriggerType_##T2, .name = #N2 }, \
  }; \
  static const eventtrigger eventTrigger_##NAME = { \
    .name = #NAME, \
    .payloadDesc = fakeEventDesc_##NAME, \
    .numPayloadVariables = 2, \
    .payload = &eventTrigger_##NAME##_payload, \
    .payloadSize = sizeof(eventTrigger_##NAME##_payload), \
  };

#endif
