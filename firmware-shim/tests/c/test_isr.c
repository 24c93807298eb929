/* The receive interrupt, played by a signal handler: while the main loop ticks the shim and
 * takes its output (the owner context), a helper thread signals the main thread thousands of
 * times, and each signal's handler feeds the next 1-7 bytes of a stream of commands
 * (fs_feed, the receive context). The handler can preempt the owner at any instruction, as the
 * UART interrupt preempts the main loop on the STM32.
 *
 * usage: test_isr COMMANDS.bin OUTPUT.bin
 * Writes every byte the shim sent to OUTPUT.bin (tests/c_api.rs decodes it) and prints
 * "signals=N fed=N overflow=N dropped=N reference_events=N out_bytes=N". */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "firmware_shim.h"

static fs_shim_t shim;
static uint8_t *stream;
static size_t stream_len;
static volatile size_t fed;          /* written by the handler only */
static volatile sig_atomic_t signals; /* handler runs */
static volatile int done;
static pthread_t main_thread;
static uint32_t rng = 12345;

static void on_signal(int sig) {
    (void)sig;
    signals++;
    size_t at = fed;
    if (at >= stream_len) return;
    rng = rng * 1103515245u + 12345u; /* the handler's own chunk sizes, 1-7 bytes */
    size_t n = 1 + (rng >> 16) % 7;
    if (n > stream_len - at) n = stream_len - at;
    size_t stored = fs_feed(&shim, stream + at, n);
    fed = at + stored; /* what did not fit is offered again next time: counted as overflow */
}

static uint64_t now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (uint64_t)t.tv_sec * 1000000000u + (uint64_t)t.tv_nsec;
}

/* An "interrupt" every 20 us: spun, not slept, since a sleep is ten times coarser. */
static void *interrupter(void *arg) {
    (void)arg;
    while (!done) {
        pthread_kill(main_thread, SIGUSR1);
        uint64_t until = now_ns() + 20000;
        while (now_ns() < until && !done) {
        }
    }
    return NULL;
}

int main(int argc, char **argv) {
    if (argc != 3) return 2;
    FILE *f = fopen(argv[1], "rb");
    if (!f) return 2;
    fseek(f, 0, SEEK_END);
    stream_len = (size_t)ftell(f);
    fseek(f, 0, SEEK_SET);
    stream = malloc(stream_len);
    if (!stream || fread(stream, 1, stream_len, f) != stream_len) return 2;
    fclose(f);

    size_t out_cap = 64u << 20, out_len = 0;
    uint8_t *out = malloc(out_cap);
    if (!out) return 2;

    fs_init(&shim);
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGUSR1, &sa, NULL);
    main_thread = pthread_self();
    pthread_t helper;
    pthread_create(&helper, NULL, interrupter, NULL);

    float speed[2] = {1.0f, -1.0f}, volts[2];
    uint64_t t_us = 0;
    long reference_events = 0;
    int idle_rounds = 0, timed_out = 0;
    uint64_t deadline = now_ns() + 30ull * 1000000000u; /* a corrupted shim may never finish */
    uint64_t next_tick_ns = 0;
    for (long round = 0; idle_rounds < 1000; round++) {
        if (round % 1024 == 0 && now_ns() > deadline) { /* checked now and then: clock reads cost */
            timed_out = 1;
            break;
        }
        /* A tick every 200 us of wall time (50 times the robot's rate, so the output stays
         * bounded however slow the machine); in between the owner polls and drains, as a main
         * loop does. */
        uint64_t now = now_ns();
        if (now >= next_tick_ns) {
            fs_control_tick(&shim, t_us, speed, volts);
            t_us += 10000;
            next_tick_ns = now + 200000;
        } else {
            fs_poll(&shim);
        }
        fs_event_t ev;
        while (fs_next_event(&shim, &ev)) reference_events += ev.kind == FS_EVENT_REFERENCE;
        size_t room = out_cap - out_len;
        if (room < 4096) break;
        out_len += fs_take_output(&shim, out + out_len, room);
        idle_rounds = fed >= stream_len ? idle_rounds + 1 : 0;
    }
    done = 1;
    pthread_join(helper, NULL);
    fs_poll(&shim);
    out_len += fs_take_output(&shim, out + out_len, out_cap - out_len);

    f = fopen(argv[2], "wb");
    if (!f || fwrite(out, 1, out_len, f) != out_len) return 2;
    fclose(f);
    printf("signals=%ld fed=%zu overflow=%u dropped=%u reference_events=%ld out_bytes=%zu timed_out=%d\n",
           (long)signals, (size_t)fed, fs_rx_overflow(&shim), fs_dropped_frames(&shim), reference_events, out_len,
           timed_out);
    return fed == stream_len && !timed_out ? 0 : 1;
}
