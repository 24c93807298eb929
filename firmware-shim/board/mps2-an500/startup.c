/* Reset and the vector table for QEMU's mps2-an500 (Cortex-M7 with FPU): copy .data, zero
 * .bss, paint the stack, switch the FPU on, run main. What an STM32CubeIDE project's
 * startup_stm32f767xx.s does for the real chip. */
#include <stdint.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _stack_bottom, _stack_top;
extern int main(void);
void SysTick_Handler(void);
void UART0_RX_Handler(void);
void stack_paint(void);

/* What the stack is painted with: a word still holding it was never used. */
#define STACK_PAINT 0xDEADBEEFu

static void hang(void) {
    for (;;) {
    }
}

void Reset_Handler(void) {
    /* The FPU first: the Rust side and the plant compute in floats (CPACR: CP10, CP11 full). */
    volatile uint32_t *cpacr = (volatile uint32_t *)0xE000ED88u;
    *cpacr |= 0xFu << 20;
    __asm__ volatile("dsb\n isb" ::: "memory");
    for (uint32_t *s = &_sidata, *d = &_sdata; d < &_edata;) *d++ = *s++;
    for (uint32_t *d = &_sbss; d < &_ebss;) *d++ = 0;
    stack_paint();
    main();
    hang();
}

/* Paints the stack up to 64 bytes below the caller's frame (addresses as integers: the bounds
 * are two different linker symbols). main calls it again once set up, so the mark read later
 * is the running robot's: the ticks and the interrupts, not the start. */
void stack_paint(void) {
    uintptr_t sp;
    __asm__ volatile("mov %0, sp" : "=r"(sp));
    for (uintptr_t a = (uintptr_t)&_stack_bottom; a + 64 < sp; a += 4) *(volatile uint32_t *)a = STACK_PAINT;
}

/* Bytes of stack ever used: from the top down to the lowest word no longer painted. */
uint32_t stack_high_water(void) {
    uintptr_t a = (uintptr_t)&_stack_bottom, top = (uintptr_t)&_stack_top;
    while (a < top && *(volatile const uint32_t *)a == STACK_PAINT) a += 4;
    return (uint32_t)(top - a);
}

__attribute__((section(".vectors"), used)) static void (*const vectors[16 + 2])(void) = {
    (void (*)(void))(&_stack_top), /* initial MSP */
    Reset_Handler,
    hang, /* NMI */
    hang, /* HardFault */
    hang, /* MemManage */
    hang, /* BusFault */
    hang, /* UsageFault */
    0, 0, 0, 0,
    hang, /* SVCall */
    hang, /* DebugMonitor */
    0,
    hang, /* PendSV */
    SysTick_Handler,
    UART0_RX_Handler, /* IRQ 0: UART0 receive */
    hang,             /* IRQ 1: UART0 transmit (not enabled) */
};
