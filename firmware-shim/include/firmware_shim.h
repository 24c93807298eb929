/*
 * firmware_shim.h — C API of the TurtleBot firmware logic (Rust crate `firmware-shim`).
 *
 * Link the staticlib built by
 *     cargo build -p firmware-shim --lib --release --target thumbv7em-none-eabihf --no-default-features
 * (target/thumbv7em-none-eabihf/release/libfirmware_shim.a) into the STM32CubeIDE project.
 *
 * The shim speaks protocol v4 (see protocol/README.md), and v1-v3 to older stations: COBS(postcard ‖ crc32) frames ended by 0x00.
 * Nothing is allocated: the caller owns one fs_shim_t. Every function ignores NULL pointers.
 * Index 0 of every pair is motor 1 (left).
 *
 * CONTEXTS. The shim has two, and each function belongs to one:
 *   receive context  fs_feed (and fs_rx_room) only, from ONE place (typically the UART receive interrupt). It
 *                    copies bytes into a lock-free single-producer/single-consumer ring and
 *                    returns; it may preempt the owner context at any instruction.
 *   owner context    every other function, from ONE context: the main loop, or the TIM6
 *                    interrupt, but not both (if the TIM6 ISR ticks, run fs_take_output etc.
 *                    from it too, or mask TIM6 around them). Owner calls must not preempt
 *                    each other. Each owner call first handles the bytes received so far, so
 *                    commands take effect between ticks, never inside one.
 *   fs_rx_overflow   may be read from anywhere.
 * fs_init runs before the receive interrupt is enabled.
 */
#ifndef FIRMWARE_SHIM_H
#define FIRMWARE_SHIM_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Storage for the shim; the Rust side checks at compile time that its state fits. */
#define FS_SHIM_SIZE 4096
/* Longest protocol v1 frame, delimiter included. */
#define FS_MAX_FRAME_LEN 130

typedef struct {
    uint64_t opaque[FS_SHIM_SIZE / 8];
} fs_shim_t;

/* fs_event_t.kind */
#define FS_EVENT_KEY 1         /* key: protocol key index (0-9, 10 '*', 11 '#', 12-15 'A'-'D') */
#define FS_EVENT_REFERENCE 2   /* motor, value_a = reference in rad/s */
#define FS_EVENT_GAINS 3       /* motor, value_a = kp, value_b = ki */
#define FS_EVENT_ANTI_WINDUP 4 /* on */
#define FS_EVENT_STREAM 5      /* on */
/* v2: motor runs open loop at value_a volts (on = true), its PI held, until a REFERENCE event
 * for it closes the loop. The watchdog's stop (500 ms without a valid frame) arrives as one of
 * these with 0 V per motor; the loop stays open at 0 V. */
#define FS_EVENT_VOLTAGE 6
/* v3: line following on (on), base speed value_a rad/s, gain K value_b: from the station's
 * SetLineFollow or the keypad's A / # while following. While on, fs_control_tick sets both
 * references from the byte given to fs_line_sensor. */
#define FS_EVENT_LINE 7
/* v4: the robot's own excitation generator started on motor: offset value_a V, amplitude
 * value_b V, waveform in key (0 chirp, 1 PRBS, 2 multisine). fs_control_tick returns its
 * voltage every tick; its end, or the watchdog, arrives as an FS_EVENT_VOLTAGE of 0 V. */
#define FS_EVENT_EXCITE 8

/* fs_event_t.motor */
#define FS_MOTOR_LEFT 0
#define FS_MOTOR_RIGHT 1
#define FS_MOTOR_BOTH 2

typedef struct {
    uint8_t kind;
    uint8_t motor;
    uint8_t key;
    bool on;
    float value_a;
    float value_b;
} fs_event_t;

typedef struct {
    uint32_t seq;
    uint64_t t_us;
    float speed_rad_s[2];
    float reference_rad_s[2];
    float voltage_v[2];
    float command_v[2];
} fs_sample_t;

typedef struct {
    float kp[2];
    float ki[2];
    float reference_rad_s[2];
    bool anti_windup;
    int32_t entry;
} fs_params_t;

/* Boot state: lab gains kp {3.98, 3.6}, ki {10, 6.9}, anti-windup on, references 0, streaming on.
 * Before the receive interrupt is enabled; nothing else may run on s meanwhile. */
void fs_init(fs_shim_t *s);

/* RECEIVE CONTEXT. Received bytes, any chunking: stored for the owner context, which decodes
 * and applies them (replies to fs_take_output, applied changes to fs_next_event). Returns how
 * many bytes were stored; the rest did not fit (fs_rx_overflow counts them) and their frame is
 * answered with a Log when it fails its CRC. Garbage is answered with a Log, never a fault. */
size_t fs_feed(fs_shim_t *s, const uint8_t *data, size_t len);

/* RECEIVE CONTEXT. How many bytes fs_feed would store now. An interrupt that reads no more
 * than this from its UART (and masks itself until the owner context has made room) loses
 * nothing however fast the bytes come: the UART holds the sender off. */
size_t fs_rx_room(fs_shim_t *s);

/* OWNER CONTEXT, as are all below except fs_rx_overflow and fs_encode_sample.
 * Handles the bytes received so far (every owner call does this first), while the output
 * queue has room for their answers and the next tick's frames: a burst of commands is
 * answered over a few ticks, none dropped. */
void fs_poll(fs_shim_t *s);

/* A press on the physical keypad, through the same state machine as remote keys. */
bool fs_press_key(fs_shim_t *s, uint8_t key);

/* v3: the line sensor's byte for the coming tick: bit n = photodiode n, bit 0 the rightmost,
 * 1 = line under it. Call it before fs_control_tick every tick; it matters while following. */
void fs_line_sensor(fs_shim_t *s, uint8_t line);

/* v2: which motors run open loop: bit 0 motor 1, bit 1 motor 2. */
uint8_t fs_open_loop(fs_shim_t *s);

/* Oldest applied change; false when none. A key that sets a reference gives KEY then REFERENCE. */
bool fs_next_event(fs_shim_t *s, fs_event_t *out);

/* One 10 ms tick of the shim's PI (back-calculation anti-windup, output clamped to +-6 V), or
 * of the open-loop voltage: reads speed_rad_s[2], writes voltage_out[2], queues the sample
 * frame while streaming. Runs the watchdog: 50 ticks without a valid frame set every open-loop
 * motor to 0 V (queued: a Log per motor and a Mode; events: VOLTAGE 0 per motor). While line
 * following (v3), the references come from the line sensor and a Line frame follows the
 * sample; while exciting (v4), the voltage is the generator's and an Excite frame follows.
 * Handles at most ONE received command first, so the tick stays within its time (about 7 000
 * instructions, a command about 10 000 more on a Cortex-M7); fs_poll, or the next ticks, take
 * the rest. */
void fs_control_tick(fs_shim_t *s, uint64_t t_us, const float *speed_rad_s, float *voltage_out);

/* Copies queued bytes to transmit (whole frames, in order); returns how many. */
size_t fs_take_output(fs_shim_t *s, uint8_t *buf, size_t cap);

/* Frames dropped because the output queue was full. */
uint32_t fs_dropped_frames(fs_shim_t *s);

/* ANY CONTEXT. Received bytes fs_feed could not store (the owner had not caught up). */
uint32_t fs_rx_overflow(fs_shim_t *s);

/* Current controller state, as Params reports it. */
void fs_params(fs_shim_t *s, fs_params_t *out);

/* ANY CONTEXT (touches no shim). Frames a sample built by C; returns its length or 0 when cap
 * is too small. */
size_t fs_encode_sample(const fs_sample_t *sample, uint8_t *buf, size_t cap);

#ifdef __cplusplus
}
#endif

#endif /* FIRMWARE_SHIM_H */
