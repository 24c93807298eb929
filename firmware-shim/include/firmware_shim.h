/*
 * firmware_shim.h — C API of the TurtleBot firmware logic (Rust crate `firmware-shim`).
 *
 * Link the staticlib built by
 *     cargo build -p firmware-shim --lib --release --target thumbv7em-none-eabihf --no-default-features
 * (target/thumbv7em-none-eabihf/release/libfirmware_shim.a) into the STM32CubeIDE project.
 *
 * The shim speaks protocol v1 (see protocol/README.md): COBS(postcard ‖ crc32) frames ended by 0x00.
 * Nothing is allocated: the caller owns one fs_shim_t. Every function ignores NULL pointers.
 * Index 0 of every pair is motor 1 (left).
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
#define FS_SHIM_SIZE 2048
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

/* Boot state: lab gains kp {3.98, 3.6}, ki {10, 6.9}, anti-windup on, references 0, streaming on. */
void fs_init(fs_shim_t *s);

/* Received bytes, any chunking. Commands are applied at once; replies go to fs_take_output,
 * applied changes to fs_next_event. Garbage is answered with a Log message, never a fault. */
void fs_feed(fs_shim_t *s, const uint8_t *data, size_t len);

/* A press on the physical keypad, through the same state machine as remote keys. */
bool fs_press_key(fs_shim_t *s, uint8_t key);

/* Oldest applied change; false when none. A key that sets a reference gives KEY then REFERENCE. */
bool fs_next_event(fs_shim_t *s, fs_event_t *out);

/* One 10 ms tick of the shim's PI (back-calculation anti-windup, output clamped to +-6 V):
 * reads speed_rad_s[2], writes voltage_out[2], queues the sample frame while streaming. */
void fs_control_tick(fs_shim_t *s, uint64_t t_us, const float *speed_rad_s, float *voltage_out);

/* Copies queued bytes to transmit (whole frames, in order); returns how many. */
size_t fs_take_output(fs_shim_t *s, uint8_t *buf, size_t cap);

/* Frames dropped because the output queue was full. */
uint32_t fs_dropped_frames(fs_shim_t *s);

/* Current controller state, as Params reports it. */
void fs_params(fs_shim_t *s, fs_params_t *out);

/* Frames a sample built by C; returns its length or 0 when cap is too small. */
size_t fs_encode_sample(const fs_sample_t *sample, uint8_t *buf, size_t cap);

#ifdef __cplusplus
}
#endif

#endif /* FIRMWARE_SHIM_H */
