/* The board layer of the Cortex-M7 robot image, as the course firmware would use the shim:
 * the UART's receive interrupt calls only fs_feed; the 100 Hz SysTick reads the (simulated)
 * encoders, calls fs_control_tick, applies the voltages and drains the output to the UART.
 * The receive interrupt has the higher priority, so it preempts the tick: the shim's two
 * contexts for real. After the control tick (which takes at most one command) the tick calls
 * fs_poll for the rest: the same owner context, measured apart.
 *
 * QEMU's mps2-an500: CMSDK APB UART0 at 0x40004000 (receive IRQ 0), SysTick on the 25 MHz
 * system clock. Figures go out by semihosting once a second: ticks, the instructions of the
 * longest fs_control_tick (SysTick counts under -icount shift=0, where one instruction is one
 * nanosecond: 40 a count; the receive interrupts that preempted it are measured and taken
 * out), the stack's high-water mark, the shim's overflow counters. */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "firmware_shim.h"
#ifndef FS_NO_PLANT
#include "plant.h"
#else
/* The shim-only image, linked to measure what the shim adds to a course firmware: no plant,
 * the wheels read 0 (it is measured, not run). */
typedef struct {
    uint64_t opaque[1];
} fs_plant_t;
static void fs_plant_init(fs_plant_t *p, uint32_t seed) {
    (void)p;
    (void)seed;
}
static void fs_plant_step(fs_plant_t *p, const float *v, float *speed) {
    (void)p;
    (void)v;
    speed[0] = speed[1] = 0.0f;
}
#endif

#define SYSCLK_HZ 25000000u
#define TICK_HZ 100u
#define REG(a) (*(volatile uint32_t *)(a))

#define UART0 0x40004000u
#define UART_DATA REG(UART0 + 0x00)
#define UART_STATE REG(UART0 + 0x04)
#define UART_CTRL REG(UART0 + 0x08)
#define UART_INTCLEAR REG(UART0 + 0x0C)
#define UART_BAUDDIV REG(UART0 + 0x10)
#define STATE_TX_FULL 1u
#define STATE_RX_FULL 2u

#define SYST_CSR REG(0xE000E010u)
#define SYST_RVR REG(0xE000E014u)
#define SYST_CVR REG(0xE000E018u)
#define SCB_SHPR3 REG(0xE000ED20u)
#define NVIC_ISER0 REG(0xE000E100u)
#define NVIC_IPR0 REG(0xE000E400u)
#define NVIC_ISPR0 REG(0xE000E200u)

extern uint32_t stack_high_water(void);
extern void stack_paint(void);

static fs_shim_t shim;
static fs_plant_t plant;
static float volts[2];
static uint64_t ticks;
static uint32_t tick_counts_max, poll_counts_max;
static volatile uint32_t rx_bytes;
/* SysTick counts spent in the receive interrupt, so a tick it preempted is measured without it. */
static volatile uint32_t isr_counts;

/* Bytes fs_take_output gave that the UART has not yet taken (a pty nobody reads blocks it). */
static uint8_t tx[4096];
static size_t tx_head, tx_len;

/* Semihosting SYS_WRITE0: a NUL-terminated string to QEMU's stdout. */
static void host_print(const char *s) {
    register uint32_t op __asm__("r0") = 0x04;
    register const char *arg __asm__("r1") = s;
    __asm__ volatile("bkpt 0xab" : "+r"(op) : "r"(arg) : "memory");
}

static char *put_u32(char *p, const char *name, uint32_t v) {
    while (*name) *p++ = *name++;
    char digits[10];
    int n = 0;
    do {
        digits[n++] = (char)('0' + v % 10);
        v /= 10;
    } while (v);
    while (n) *p++ = digits[--n];
    *p++ = ' ';
    return p;
}

static void report(void) {
    char line[160];
    char *p = put_u32(line, "m7: ticks=", (uint32_t)ticks);
    p = put_u32(p, "tick_insns_max=", tick_counts_max * (1000000000u / SYSCLK_HZ));
    p = put_u32(p, "poll_insns_max=", poll_counts_max * (1000000000u / SYSCLK_HZ));
    p = put_u32(p, "stack_bytes=", stack_high_water());
    p = put_u32(p, "rx_bytes=", rx_bytes);
    p = put_u32(p, "rx_overflow=", fs_rx_overflow(&shim));
    p = put_u32(p, "dropped_frames=", fs_dropped_frames(&shim));
    p[-1] = '\n';
    *p = 0;
    host_print(line);
}

/* Receive context: only fs_feed and fs_rx_room, as firmware_shim.h requires. A byte the
 * shim has no room for stays in the UART, which holds the sender off, and the interrupt masks
 * itself until the tick has handled what came before: nothing is lost however fast bytes come
 * (the pty has no baud rate; the real UART's 115200 would never get this far ahead). */
static void rx(void);

void UART0_RX_Handler(void) {
    uint32_t start = SYST_CVR;
    rx();
    uint32_t end = SYST_CVR;
    if (end <= start) isr_counts += start - end; /* (a reload in between is not counted) */
}

static void rx(void) {
    /* Clear first, then empty: a byte that lands after the last read raises it again. */
    UART_INTCLEAR = 2u;
    while (UART_STATE & STATE_RX_FULL) {
        if (fs_rx_room(&shim) == 0) {
            UART_CTRL &= ~8u;
            return;
        }
        uint8_t b = (uint8_t)UART_DATA;
        fs_feed(&shim, &b, 1);
        rx_bytes++;
    }
}

static void drain_to_uart(void) {
    if (tx_len < sizeof tx / 2) {
        /* Whole frames into the free part of the ring (it is contiguous after a reset to 0). */
        if (tx_len == 0) tx_head = 0;
        size_t tail = tx_head + tx_len;
        if (tail < sizeof tx) tx_len += fs_take_output(&shim, &tx[tail], sizeof tx - tail);
    }
    while (tx_len && !(UART_STATE & STATE_TX_FULL)) {
        UART_DATA = tx[tx_head++];
        tx_len--;
    }
}

/* SysTick counts one owner call took, less the receive interrupts that preempted it (0 if the
 * counter reloaded in between, which a 10 ms period makes rare). */
static uint32_t measure_owner_call(int tick, float *speed) {
    uint32_t isr_before = isr_counts;
    uint32_t before = SYST_CVR;
    if (tick) {
        fs_control_tick(&shim, ticks * 10000u, speed, volts);
    } else {
        fs_poll(&shim);
    }
    uint32_t after = SYST_CVR;
    if (after >= before) return 0;
    return before - after - (isr_counts - isr_before);
}

/* The owner context: the 10 ms control tick. */
void SysTick_Handler(void) {
    float speed[2];
    fs_plant_step(&plant, volts, speed);
    /* The control tick (with at most one command), then the rest of what came, apart: each
     * measured without the receive interrupts that preempted it. */
    uint32_t tick_counts = measure_owner_call(1, speed);
    uint32_t poll_counts = measure_owner_call(0, speed);
    if (poll_counts > poll_counts_max) poll_counts_max = poll_counts;
    if (tick_counts > tick_counts_max) tick_counts_max = tick_counts;
    fs_event_t ev;
    while (fs_next_event(&shim, &ev)) {
        /* A real firmware would drive its H-bridge here; fs_control_tick already returned the voltages. */
    }
    drain_to_uart();
    if (!(UART_CTRL & 8u)) {
        /* The shim has made room: unmask receiving, and take what waits in the UART now. */
        UART_CTRL |= 8u;
        NVIC_ISPR0 = 1u;
    }
    ticks++;
    if (ticks % TICK_HZ == 0) report();
}

int main(void) {
    fs_init(&shim);
    fs_plant_init(&plant, 1);
    stack_paint();
    UART_BAUDDIV = SYSCLK_HZ / 115200u;
    UART_CTRL = 1u | 2u | 8u; /* TX and RX on, RX interrupt */
    NVIC_IPR0 = 0x40u;        /* IRQ 0 (UART0 RX): above the tick */
    NVIC_ISER0 = 1u;
    SCB_SHPR3 = (SCB_SHPR3 & 0x00FFFFFFu) | (0xC0u << 24); /* SysTick: below the UART */
    SYST_RVR = SYSCLK_HZ / TICK_HZ - 1u;
    SYST_CVR = 0;
    SYST_CSR = 7u; /* processor clock, interrupt, on */
    host_print("m7: turtlebot image up\n");
    for (;;) __asm__ volatile("wfi");
}
