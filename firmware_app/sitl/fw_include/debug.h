/* Host stand-in: DEBUG_PRINT goes to a recording console. */
#ifndef FAKE_DEBUG_H
#define FAKE_DEBUG_H

#ifndef DEBUG_MODULE
#define DEBUG_MODULE "NONE"
#endif

int modelConsolePrintf(const char *format, ...) __attribute__((format(printf, 1, 2)));

#define DEBUG_PRINT(fmt, ...) modelConsolePrintf(DEBUG_MODULE ": " fmt, ##__VA_ARGS__)

#endif
