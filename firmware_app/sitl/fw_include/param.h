/*
 * Host stand-in for the param API the app uses: the group/entry macros
 * (collected into a registry at start-up instead of a linker section), the
 * type codes, variable ids and the run-time get/set calls.
 */
#ifndef FAKE_PARAM_H
#define FAKE_PARAM_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define PARAM_1BYTE 0x00
#define PARAM_2BYTES 0x01
#define PARAM_4BYTES 0x02
#define PARAM_TYPE_INT (0x00 << 2)
#define PARAM_TYPE_FLOAT (0x01 << 2)
#define PARAM_SIGNED (0x00 << 3)
#define PARAM_UNSIGNED (0x01 << 3)
#define PARAM_GROUP (0x01 << 7)
#define PARAM_START 1
#define PARAM_STOP 0

#define PARAM_UINT8 (PARAM_1BYTE | PARAM_TYPE_INT | PARAM_UNSIGNED)
#define PARAM_UINT16 (PARAM_2BYTES | PARAM_TYPE_INT | PARAM_UNSIGNED)
#define PARAM_UINT32 (PARAM_4BYTES | PARAM_TYPE_INT | PARAM_UNSIGNED)
#define PARAM_FLOAT (PARAM_4BYTES | PARAM_TYPE_FLOAT | PARAM_SIGNED)

struct param_s {
  uint8_t type;
  const char *name;
  void *address;
  void (*callback)(void);
};

typedef struct paramVarId_s {
  uint16_t id;
  uint16_t index;
} __attribute__((packed)) paramVarId_t;

#define PARAM_VARID_IS_VALID(varId) ((varId).id != 0xffffu)

paramVarId_t paramGetVarId(const char *group, const char *name);
int paramGetInt(paramVarId_t varid);
unsigned int paramGetUint(paramVarId_t varid);
float paramGetFloat(paramVarId_t varid);
void paramSetInt(paramVarId_t varid, int valuei);
void paramSetFloat(paramVarId_t varid, float valuef);

void modelParamRegisterGroup(const struct param_s *entries, size_t count);

#define PARAM_ADD_WITH_CALLBACK(TYPE, NAME, ADDRESS, CALLBACK) \
  { .type = (TYPE), .name = #NAME, .address = (void *)(ADDRESS), .callback = (CALLBACK) },
#define PARAM_ADD(TYPE, NAME, ADDRESS) \
  { .type = (TYPE), .name = #NAME, .address = (void *)(ADDRESS), .callback = NULL },

#define PARAM_GROUP_START(NAME) \
  static const struct param_s fakeParams_##NAME[] = { \
    { .type = PARAM_GROUP | PARAM_START, .name = #NAME, .address = NULL, .callback = NULL },
#define PARAM_GROUP_STOP(NAME) \
    { .type = PARAM_GROUP | PARAM_STOP, .name = "stop_" #NAME, .address = NULL, .callback = NULL }, \
  }; \
  __attribute__((constructor)) static void fakeParamsRegister_##NAME(void) \
  { \
    modelParamRegisterGroup(fakeParams_##NAME, sizeof(fakeParams_##NAME) / sizeof(fakeParams_##NAME[0])); \
  }

#endif
