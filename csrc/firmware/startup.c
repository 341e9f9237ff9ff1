/* Minimal Cortex-M4F startup for the QEMU MPS2-AN386 board: vector table, reset handler that
 * copies .data, clears .bss, enables the FPU (CPACR) and calls main.  Semihosting output
 * needs initialise_monitor_handles() from newlib's rdimon; exit() ends QEMU. */
#include <stdint.h>
#include <stdlib.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
extern int main(void);
extern void initialise_monitor_handles(void);

/* with -nostartfiles newlib's init/fini arrays still call these: nothing to run here */
void _init(void);
void _fini(void);
void _init(void) {}
void _fini(void) {}

void Reset_Handler(void);
void Default_Handler(void);
/* the timer interrupt of the example firmware (example_tick.c); an image without one takes
 * Default_Handler (CMSIS's weak-alias convention) */
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));

void Default_Handler(void) {
  for (;;) {
  }
}

/* initial stack pointer, then the 15 system exception handlers (a struct, so that the stack
 * address needs no cast to a function pointer, which ISO C forbids) */
struct mac_vector_table {
  uint32_t *stack;
  void (*handler[15])(void);
};
__attribute__((section(".isr_vector"), used)) static const struct mac_vector_table vectors = {
    &_estack,
    {Reset_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler, 0, 0, 0,
     0, Default_Handler, Default_Handler, 0, Default_Handler, SysTick_Handler}};

void Reset_Handler(void) {
  uint32_t *src = &_sidata, *dst = &_sdata;
  while (dst < &_edata) *dst++ = *src++;
  for (dst = &_sbss; dst < &_ebss;) *dst++ = 0;
  /* CP10 and CP11 full access: the hard-float ABI needs the FPU on before any float code */
  *(volatile uint32_t *)0xE000ED88u |= (0xFu << 20);
  __asm volatile("dsb\n isb");
  initialise_monitor_handles();
  exit(main()); /* semihosting SYS_EXIT ends the emulator */
}
