/* Host stand-in for the log declaration macros (collected into a registry). */
#ifndef FAKE_LOG_H
#define FAKE_LOG_H

#include <stddef.h>
#include <stdint.h>

#define LOG_UINT8 1
#define LOG_UINT16 2
#define LOG_UINT32 3
#define LOG_INT8 4
#define LOG_INT16 5
#define LOG_INT32 6
#define LOG_FLOAT 7
#define LOG_GROUP 0x80
#define LOG_START 1
#define LOG_STOP 0

struct log_s {
  uint8_t type;
  const char *name;
  const void *address;
};

void modelLogRegisterGroup(const struct log_s *entries, size_t count);

#define LOG_ADD(TYPE, NAME, ADDRESS) { .type = (TYPE), .name = #NAME, .address = (ADDRESS) },

#define LOG_GROUP_START(NAME) \
  static const struct log_s fakeLogs_##NAME[] = { \
    { .type = LOG_GROUP | LOG_START, .name = #NAME, .address = NULL },
#define LOG_GROUP_STOP(NAME) \
    { .type = LOG_GROUP | LOG_STOP, .name = "stop_" #NAME, .address = NULL }, \
  }; \
  __attribute__((constructor)) static void fakeLogsRegister_##NAME(void) \
  { \
    modelLogRegisterGroup(fakeLogs_##NAME, sizeof(fakeLogs_##NAME) / sizeof(fakeLogs_##NAME[0])); \
  }

#endif
