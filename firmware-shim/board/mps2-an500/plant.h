/* The board image's simulated motors: `model`'s plant with the lab's effects, behind a C API
 * (firmware-shim, feature board-sim; src/ffi_plant.rs). Not part of the course firmware: on
 * the real robot the motors are real. */
#ifndef FS_PLANT_H
#define FS_PLANT_H

#include <stdint.h>

#define FS_PLANT_SIZE 12288

typedef struct {
    _Alignas(16) uint64_t opaque[FS_PLANT_SIZE / 8];
} fs_plant_t;

/* A fresh lab robot, seeded. */
void fs_plant_init(fs_plant_t *p, uint32_t seed);
/* voltage_v[2] for one 10 ms period; speed_out[2] gets the encoder speeds at its end. */
void fs_plant_step(fs_plant_t *p, const float *voltage_v, float *speed_out);

#endif
