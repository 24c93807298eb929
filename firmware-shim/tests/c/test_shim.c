/* Drives the shim through its C API the way the STM32 firmware does, and checks the bytes.
 * Built and run by tests/c_api.rs; prints "N passed, N failed" and exits non-zero on failure. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "firmware_shim.h"

static int passed, failed;

#define CHECK(cond)                                                     \
    do {                                                                \
        if (cond) {                                                     \
            passed++;                                                   \
        } else {                                                        \
            failed++;                                                   \
            fprintf(stderr, "%s:%d: CHECK(%s) failed\n", __FILE__, __LINE__, #cond); \
        }                                                               \
    } while (0)

static fs_shim_t shim;

/* Golden frames from protocol/tests/protocol/golden.rs. */
static const uint8_t HELLO[] = {0x01, 0x06, 0x01, 0x69, 0x22, 0xde, 0x36, 0x00};
static const uint8_t KEY_HASH_SEQ1[] = {0x08, 0x01, 0x01, 0x0b, 0xec, 0x5b, 0x4a, 0x70, 0x00};
static const uint8_t SET_REF_LEFT_10_SEQ2[] = {0x03, 0x02, 0x02, 0x01, 0x01, 0x07, 0x20, 0x41,
                                               0xf8, 0x3a, 0x64, 0xd3, 0x00};
static const uint8_t SET_GAINS_RIGHT_SEQ3[] = {0x10, 0x03, 0x03, 0x01, 0x66, 0x66, 0x66, 0x40, 0xcd,
                                               0xcc, 0xdc, 0x40, 0x3c, 0x8e, 0x56, 0x31, 0x00};

/* v2: Hello { protocol: 2 } and SetVoltage { seq: 6, motor: Both, voltage_v: -2.5 }. */
static const uint8_t HELLO_V2[] = {0x01, 0x06, 0x02, 0xd3, 0x73, 0xd7, 0xaf, 0x00};
static const uint8_t SET_VOLTAGE_BOTH_M2_5_SEQ6[] = {0x04, 0x06, 0x06, 0x02, 0x01, 0x07, 0x20,
                                                     0xc0, 0x2b, 0xbc, 0xc5, 0x5c, 0x00};

/* Counts 0x00 delimiters, i.e. frames, in the pending output. */
static const uint8_t HELLO_V4[] = {0x01, 0x06, 0x04, 0xe6, 0xd6, 0xb4, 0x46, 0x00};
/* v4: Excite { seq 8, Left, Chirp { 0.125 Hz, 10 Hz, 40 s }, offset 3.5 V, amplitude 1.5 V }, the
 * protocol README's golden frame. */
static const uint8_t EXCITE_LEFT_CHIRP_SEQ8[] = {0x03, 0x08, 0x08, 0x01, 0x01, 0x01, 0x01, 0x02, 0x3e,
                                                 0x01, 0x03, 0x20, 0x41, 0x01, 0x03, 0x20, 0x42, 0x01,
                                                 0x03, 0x60, 0x40, 0x01, 0x07, 0xc0, 0x3f, 0x6e, 0x53,
                                                 0x7e, 0x36, 0x00};

static int drain_frames(uint8_t *buf, size_t cap, size_t *len) {
    *len = fs_take_output(&shim, buf, cap);
    int frames = 0;
    for (size_t i = 0; i < *len; i++) frames += buf[i] == 0;
    return frames;
}

int main(void) {
    uint8_t out[4096];
    size_t n;
    fs_event_t ev;
    fs_params_t p;

    fs_init(&shim);
    fs_params(&shim, &p);
    CHECK(fabsf(p.kp[0] - 3.98f) < 1e-6f && fabsf(p.kp[1] - 3.6f) < 1e-6f);
    CHECK(fabsf(p.ki[0] - 10.0f) < 1e-6f && fabsf(p.ki[1] - 6.9f) < 1e-6f);
    CHECK(p.anti_windup && p.entry == 0);

    /* Hello -> Hello + Params; fed one byte at a time like a UART ISR. */
    for (size_t i = 0; i < sizeof HELLO; i++) fs_feed(&shim, &HELLO[i], 1);
    CHECK(drain_frames(out, sizeof out, &n) == 2);
    /* Hello first: tag 0 is COBS code 0x01, then protocol version 1. */
    CHECK(n > 3 && out[0] == 0x01 && out[2] == 0x01);
    CHECK(!fs_next_event(&shim, &ev));

    /* Keys 1, 0 via fs_press_key (physical keypad), then '#' remotely: both references 10. */
    CHECK(fs_press_key(&shim, 1));
    CHECK(fs_press_key(&shim, 0));
    CHECK(!fs_press_key(&shim, 16));
    fs_params(&shim, &p);
    CHECK(p.entry == 10);
    fs_feed(&shim, KEY_HASH_SEQ1, sizeof KEY_HASH_SEQ1);
    fs_params(&shim, &p);
    CHECK(p.reference_rad_s[0] == 10.0f && p.reference_rad_s[1] == 10.0f && p.entry == 0);
    CHECK(fs_next_event(&shim, &ev) && ev.kind == FS_EVENT_KEY && ev.key == 1);
    CHECK(fs_next_event(&shim, &ev) && ev.kind == FS_EVENT_KEY && ev.key == 0);
    CHECK(fs_next_event(&shim, &ev) && ev.kind == FS_EVENT_KEY && ev.key == 11);
    CHECK(fs_next_event(&shim, &ev) && ev.kind == FS_EVENT_REFERENCE && ev.motor == FS_MOTOR_BOTH &&
          ev.value_a == 10.0f);
    CHECK(!fs_next_event(&shim, &ev));
    /* Params after each local key (2) + Ack and Params for the remote key (2). */
    CHECK(drain_frames(out, sizeof out, &n) == 4);

    /* The same remote command again (a retry): acked, not applied twice, no new event. */
    fs_feed(&shim, KEY_HASH_SEQ1, sizeof KEY_HASH_SEQ1);
    CHECK(!fs_next_event(&shim, &ev));
    CHECK(drain_frames(out, sizeof out, &n) == 2);

    fs_feed(&shim, SET_REF_LEFT_10_SEQ2, sizeof SET_REF_LEFT_10_SEQ2);
    CHECK(fs_next_event(&shim, &ev) && ev.kind == FS_EVENT_REFERENCE && ev.motor == FS_MOTOR_LEFT);
    fs_feed(&shim, SET_GAINS_RIGHT_SEQ3, sizeof SET_GAINS_RIGHT_SEQ3);
    CHECK(fs_next_event(&shim, &ev) && ev.kind == FS_EVENT_GAINS && ev.motor == FS_MOTOR_RIGHT &&
          fabsf(ev.value_a - 3.6f) < 1e-6f && fabsf(ev.value_b - 6.9f) < 1e-6f);
    drain_frames(out, sizeof out, &n);

    /* Garbage: answered with a Log frame, no event, no crash. */
    static const uint8_t garbage[] = {0x13, 0x37, 0xff, 0x00, 0x05, 0x01, 0x00};
    fs_feed(&shim, garbage, sizeof garbage);
    CHECK(!fs_next_event(&shim, &ev));
    CHECK(drain_frames(out, sizeof out, &n) == 2);

    /* Control tick: PI output is clamped to 6 V at a large error; a sample frame is queued. */
    float speed[2] = {0.0f, 0.0f}, volts[2] = {0.0f, 0.0f};
    fs_control_tick(&shim, 10000, speed, volts);
    CHECK(volts[0] == 6.0f && volts[1] == 6.0f);
    CHECK(drain_frames(out, sizeof out, &n) == 1);

    /* fs_encode_sample gives exactly the golden Sample frame. */
    static const uint8_t GOLDEN_SAMPLE[] = {
        0x10, 0x01, 0xac, 0x02, 0xc0, 0x8d, 0xb7, 0x01, 0x63, 0x14, 0x1d, 0x41, 0x36, 0x8d, 0x27,
        0xbe, 0x01, 0x03, 0x20, 0x41, 0x01, 0x01, 0x01, 0x01, 0x01, 0x03, 0xc0, 0x40, 0x01, 0x01,
        0x02, 0xbf, 0x01, 0x03, 0xe8, 0x40, 0x01, 0x01, 0x06, 0xbf, 0xca, 0x84, 0xb3, 0x60, 0x00};
    fs_sample_t s = {.seq = 300,
                     .t_us = 3000000,
                     .speed_rad_s = {9.817477f, -0.16362461f},
                     .reference_rad_s = {10.0f, 0.0f},
                     .voltage_v = {6.0f, -0.5f},
                     .command_v = {7.25f, -0.5f}};
    uint8_t frame[FS_MAX_FRAME_LEN];
    n = fs_encode_sample(&s, frame, sizeof frame);
    CHECK(n == sizeof GOLDEN_SAMPLE && memcmp(frame, GOLDEN_SAMPLE, n) == 0);
    CHECK(fs_encode_sample(&s, frame, 8) == 0);

    /* A full output queue drops whole frames and counts them. */
    for (int i = 0; i < 100; i++) fs_control_tick(&shim, 20000 + i * 10000, speed, volts);
    CHECK(fs_dropped_frames(&shim) > 0);
    n = fs_take_output(&shim, out, sizeof out);
    CHECK(n > 0 && out[n - 1] == 0x00);

    /* v2: open loop, then the watchdog. Hello v2 is answered Hello (protocol 2), Params, Mode. */
    fs_feed(&shim, HELLO_V2, sizeof HELLO_V2);
    CHECK(drain_frames(out, sizeof out, &n) == 3);
    CHECK(out[0] == 0x01 && out[2] == 0x02);
    fs_feed(&shim, SET_VOLTAGE_BOTH_M2_5_SEQ6, sizeof SET_VOLTAGE_BOTH_M2_5_SEQ6);
    CHECK(fs_next_event(&shim, &ev) && ev.kind == FS_EVENT_VOLTAGE && ev.motor == FS_MOTOR_BOTH &&
          ev.value_a == -2.5f && ev.on);
    CHECK(fs_open_loop(&shim) == 3);
    CHECK(drain_frames(out, sizeof out, &n) == 3); /* Ack, Params, Mode */
    /* The station goes quiet: -2.5 V for 49 ticks (490 ms), then 0 V on both at the 50th. */
    int ticks_driven = 0;
    for (int i = 0; i < 60; i++) {
        fs_control_tick(&shim, 2000000 + i * 10000, speed, volts);
        if (volts[0] == -2.5f && volts[1] == -2.5f) ticks_driven++;
        else CHECK(volts[0] == 0.0f && volts[1] == 0.0f);
        /* The 50th tick queues a Log per motor, the Mode and its sample; the others a sample. */
        int frames = drain_frames(out, sizeof out, &n);
        CHECK(frames == (i == 49 ? 4 : 1));
    }
    CHECK(ticks_driven == 49);
    CHECK(fs_next_event(&shim, &ev) && ev.kind == FS_EVENT_VOLTAGE && ev.motor == FS_MOTOR_LEFT &&
          ev.value_a == 0.0f);
    CHECK(fs_next_event(&shim, &ev) && ev.kind == FS_EVENT_VOLTAGE && ev.motor == FS_MOTOR_RIGHT &&
          ev.value_a == 0.0f);
    CHECK(!fs_next_event(&shim, &ev));
    /* Still open loop (at 0 V: nothing starts moving); a reference closes the loop again. */
    CHECK(fs_open_loop(&shim) == 3);
    fs_feed(&shim, SET_REF_LEFT_10_SEQ2, sizeof SET_REF_LEFT_10_SEQ2);
    CHECK(fs_open_loop(&shim) == 2);
    drain_frames(out, sizeof out, &n);

    /* v4: the robot's own chirp on motor 1. Its event names it; each tick returns the
     * generator's voltage (3.5 V at the start, sin 0) and queues the sample and an Excite frame. */
    fs_feed(&shim, HELLO_V4, sizeof HELLO_V4);
    CHECK(drain_frames(out, sizeof out, &n) == 4); /* Hello, Params, Mode, LineParams */
    while (fs_next_event(&shim, &ev)) {
    }
    fs_feed(&shim, EXCITE_LEFT_CHIRP_SEQ8, sizeof EXCITE_LEFT_CHIRP_SEQ8);
    CHECK(fs_next_event(&shim, &ev) && ev.kind == FS_EVENT_EXCITE && ev.motor == FS_MOTOR_LEFT && ev.key == 0 &&
          ev.value_a == 3.5f && ev.value_b == 1.5f);
    CHECK(fs_open_loop(&shim) == 3); /* motor 2 still open at 0 V from the watchdog */
    CHECK(drain_frames(out, sizeof out, &n) == 4); /* Ack, Params, Mode, LineParams */
    int moved = 0;
    float last = 0.0f;
    for (int i = 0; i < 40; i++) {
        fs_control_tick(&shim, 3000000 + i * 10000, speed, volts);
        if (i == 0) CHECK(volts[0] == 3.5f);
        CHECK(volts[0] >= 2.0f && volts[0] <= 5.0f);
        if (i > 0 && volts[0] != last) moved++;
        last = volts[0];
        CHECK(drain_frames(out, sizeof out, &n) == 2); /* Sample, Excite */
        /* Keep the watchdog fed, as a station running it does. */
        if (i % 10 == 0) fs_feed(&shim, SET_GAINS_RIGHT_SEQ3, sizeof SET_GAINS_RIGHT_SEQ3);
        drain_frames(out, sizeof out, &n);
        while (fs_next_event(&shim, &ev)) {
        }
    }
    CHECK(moved == 39); /* a new value every tick */

    /* NULL everywhere is harmless. */
    fs_init(NULL);
    fs_feed(NULL, garbage, 3);
    fs_feed(&shim, NULL, 3);
    CHECK(fs_take_output(NULL, out, 1) == 0);
    CHECK(!fs_next_event(&shim, NULL));

    printf("%d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
