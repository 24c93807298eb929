//! The simulated motors of the Cortex-M7 board image (`board/mps2-an500`, feature
//! `board-sim`): `model`'s plant with every effect the lab measured (dead zone, ceiling,
//! ripple, unequal motors, encoder counts), so the image is a whole robot on the real
//! instruction set. Header: `board/mps2-an500/plant.h`. Not for the real robot, whose motors
//! are real.
//!
//! C owns the storage (`fs_plant_t`, [`FS_PLANT_SIZE`] bytes, 16-aligned); one context (the
//! tick) calls both functions.
#![allow(unsafe_code)] // the C API: raw pointers from C, each checked for NULL

use model::{RobotConfig, SimRobot};

/// Bytes of `fs_plant_t`; checked against the plant's size at compile time.
pub const FS_PLANT_SIZE: usize = 12288;

/// Opaque storage as C declares it: `typedef struct { _Alignas(16) uint64_t opaque[FS_PLANT_SIZE/8]; } fs_plant_t;`
#[derive(Debug)]
#[repr(C, align(16))]
pub struct FsPlantStorage {
    opaque: [u64; FS_PLANT_SIZE / 8],
}

const _: () = assert!(size_of::<SimRobot>() <= FS_PLANT_SIZE, "FS_PLANT_SIZE too small: raise it here and in plant.h");
// 16: the host's ChaCha state is SIMD-aligned; on the Cortex-M7 it is 8.
const _: () = assert!(align_of::<SimRobot>() <= 16);

/// Writes a fresh lab robot, seeded with `seed`, into `p`.
///
/// # Safety
/// `p` NULL or valid for writes of [`FS_PLANT_SIZE`] bytes, 16-aligned, not in use elsewhere.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_plant_init(p: *mut FsPlantStorage, seed: u32) {
    if p.is_null() {
        return;
    }
    // SAFETY: the caller guarantees the storage; its size and alignment are asserted above.
    unsafe { p.cast::<SimRobot>().write(SimRobot::new(RobotConfig::lab(u64::from(seed)))) };
}

/// Applies `voltage_v[2]` for one 10 ms period and writes the encoder speeds at its end into
/// `speed_out[2]` (on the 0.1636 rad/s lattice, as the real encoders give).
///
/// # Safety
/// `p` NULL or initialised by [`fs_plant_init`]; `voltage_v` valid for 2 reads and
/// `speed_out` for 2 writes (or NULL); one context at a time.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_plant_step(p: *mut FsPlantStorage, voltage_v: *const f32, speed_out: *mut f32) {
    if p.is_null() || voltage_v.is_null() || speed_out.is_null() {
        return;
    }
    // SAFETY: initialised by fs_plant_init, and only this context touches it.
    let robot = unsafe { &mut *p.cast::<SimRobot>() };
    // SAFETY: the caller guarantees two readable and two writable floats.
    let v = unsafe { [voltage_v.read(), voltage_v.add(1).read()] };
    let speed = robot.step(v);
    unsafe {
        speed_out.write(speed[0]);
        speed_out.add(1).write(speed[1]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The plant as C drives it: the lab's dead zone (motor 1 still at 1.5 V) and its motion
    /// above it, on the encoder lattice.
    #[test]
    fn the_plant_runs_through_its_c_api() {
        let mut storage = FsPlantStorage { opaque: [0; FS_PLANT_SIZE / 8] };
        let mut speed = [0.0f32; 2];
        unsafe {
            fs_plant_init(&mut storage, 7);
            for _ in 0..200 {
                fs_plant_step(&mut storage, [1.5f32, 4.0].as_ptr(), speed.as_mut_ptr());
            }
            fs_plant_step(core::ptr::null_mut(), [1.0f32; 2].as_ptr(), speed.as_mut_ptr());
        }
        assert_eq!(speed[0], 0.0, "below motor 1's breakaway");
        assert!(speed[1] > 5.0, "{speed:?}");
        let steps = speed[1] / protocol::SPEED_STEP_RAD_S;
        assert!((steps - steps.round()).abs() < 1e-3, "on the encoder lattice: {steps}");
    }
}
