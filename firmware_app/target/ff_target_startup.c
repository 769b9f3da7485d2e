/**
 * Reset handler and the two-entry vector table of the bare-metal target image
 * (QEMU netduinoplus2, STM32F405). No CMSIS, no vendor startup: the image only
 * needs a stack, initialised .data/.bss, the FPU and newlib's semihosting
 * console before main().
 */
#include <stdint.h>
#include <stdlib.h>

extern uint32_t _estack;
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss;
extern void (*__preinit_array_start[])(void);
extern void (*__preinit_array_end[])(void);
extern void (*__init_array_start[])(void);
extern void (*__init_array_end[])(void);

extern void initialise_monitor_handles(void);
int main(void);

void ffTargetReset(void);

/* -nostartfiles drops crti/crtn; newlib's exit() still calls _fini. */
void _init(void);
void _fini(void);
void _init(void) {}
void _fini(void) {}

/* Only the initial stack pointer and the reset vector: every fault in this
 * image is a bug, and an unhandled exception locks QEMU up with the test's
 * timeout as the reported failure. */
__attribute__((section(".vectors"), used))
const void *const ffTargetVectors[2] = {&_estack, (const void *)ffTargetReset};

/* CPACR (Coprocessor Access Control): full access to CP10/CP11 = the FPU. */
#define FF_TARGET_CPACR (*(volatile uint32_t *)0xE000ED88u)

__attribute__((noreturn)) void ffTargetReset(void)
{
  FF_TARGET_CPACR |= (0xFu << 20);
  __asm volatile("dsb\n\tisb" ::: "memory");

  const uint32_t *src = &_sidata;
  for (uint32_t *dst = &_sdata; dst < &_edata; dst++) {
    *dst = *src++;
  }
  for (uint32_t *dst = &_sbss; dst < &_ebss; dst++) {
    *dst = 0u;
  }
  for (void (**f)(void) = __preinit_array_start; f < __preinit_array_end; f++) {
    (*f)();
  }
  for (void (**f)(void) = __init_array_start; f < __init_array_end; f++) {
    (*f)();
  }

  initialise_monitor_handles();
  exit(main());
}
