//! C API for the STM32CubeIDE firmware (header: `include/firmware_shim.h`).
//!
//! The C side owns the storage (`fs_shim_t`, a static of `FS_SHIM_SIZE` bytes) so nothing is
//! allocated. Typical use in the firmware:
//!
//! * UART/UDP receive ISR or task → `fs_feed(&shim, bytes, n)`;
//! * `while (fs_next_event(&shim, &ev))` → apply references / gains if C keeps its own PI;
//! * TIM6 callback → `fs_control_tick(&shim, t_us, speeds, volts)` runs the PI and logs a sample,
//!   or `fs_encode_sample` to frame a sample the C code built itself;
//! * transmit whatever `fs_take_output(&shim, buf, cap)` returns.
//!
//! Every function tolerates a NULL pointer (does nothing, returns 0/false) so a wiring mistake
//! in C is a dead link, not a hard fault.
#![allow(unsafe_code)]

use core::mem::{align_of, size_of};

use protocol::{Decoder, Downlink, Key, MAX_FRAME_LEN, Motor, Sample, Uplink};

use crate::firmware::{Event, Firmware};

/// Bytes the C side reserves for the shim; checked against the real size at compile time.
pub const FS_SHIM_SIZE: usize = 2048;
const OUTPUT_CAPACITY: usize = 1024;
const EVENT_CAPACITY: usize = 16;

/// Opaque storage as C declares it: `typedef struct { uint64_t opaque[FS_SHIM_SIZE/8]; } fs_shim_t;`
#[repr(C, align(8))]
#[derive(Debug)]
pub struct FsShimStorage {
    opaque: [u64; FS_SHIM_SIZE / 8],
}

/// What lives inside the storage.
struct Shim {
    magic: u32,
    firmware: Firmware,
    decoder: Decoder<Downlink>,
    output: heapless::Deque<u8, OUTPUT_CAPACITY>,
    events: heapless::Deque<Event, EVENT_CAPACITY>,
    dropped_frames: u32,
}

const MAGIC: u32 = 0x7572_746c;

const _: () = assert!(size_of::<Shim>() <= FS_SHIM_SIZE, "FS_SHIM_SIZE too small: raise it in Rust and in the header");
const _: () = assert!(align_of::<Shim>() <= 8);

/// `fs_event_t.kind` values.
pub const FS_EVENT_KEY: u8 = 1;
pub const FS_EVENT_REFERENCE: u8 = 2;
pub const FS_EVENT_GAINS: u8 = 3;
pub const FS_EVENT_ANTI_WINDUP: u8 = 4;
pub const FS_EVENT_STREAM: u8 = 5;

/// A change the shim applied. `motor`: 0 left (motor 1), 1 right (motor 2), 2 both.
/// `key`: the protocol's key index (0–9 digits, 10 `*`, 11 `#`, 12–15 `A`–`D`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct FsEvent {
    pub kind: u8,
    pub motor: u8,
    pub key: u8,
    pub on: bool,
    /// Reference in rad/s, or kp.
    pub value_a: f32,
    /// ki.
    pub value_b: f32,
}

/// A sample as C holds it; index 0 is motor 1 (left).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct FsSample {
    pub seq: u32,
    pub t_us: u64,
    pub speed_rad_s: [f32; 2],
    pub reference_rad_s: [f32; 2],
    pub voltage_v: [f32; 2],
    pub command_v: [f32; 2],
}

/// Controller state, as `Params` reports it.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct FsParams {
    pub kp: [f32; 2],
    pub ki: [f32; 2],
    pub reference_rad_s: [f32; 2],
    pub anti_windup: bool,
    pub entry: i32,
}

fn motor_index(m: Motor) -> u8 {
    match m {
        Motor::Left => 0,
        Motor::Right => 1,
        Motor::Both => 2,
    }
}

fn key_index(k: Key) -> u8 {
    match k.as_digit() {
        Some(d) => d,
        None => match k {
            Key::Star => 10,
            Key::Hash => 11,
            Key::A => 12,
            Key::B => 13,
            Key::C => 14,
            _ => 15,
        },
    }
}

fn key_from_index(i: u8) -> Option<Key> {
    match i {
        0..=9 => Key::digit(i),
        10 => Some(Key::Star),
        11 => Some(Key::Hash),
        12 => Some(Key::A),
        13 => Some(Key::B),
        14 => Some(Key::C),
        15 => Some(Key::D),
        _ => None,
    }
}

impl From<Event> for FsEvent {
    fn from(e: Event) -> Self {
        let mut out = FsEvent::default();
        match e {
            Event::Key(k) => {
                out.kind = FS_EVENT_KEY;
                out.key = key_index(k);
            }
            Event::Reference { motor, rad_s } => {
                out.kind = FS_EVENT_REFERENCE;
                out.motor = motor_index(motor);
                out.value_a = rad_s;
            }
            Event::Gains { motor, kp, ki } => {
                out.kind = FS_EVENT_GAINS;
                out.motor = motor_index(motor);
                out.value_a = kp;
                out.value_b = ki;
            }
            Event::AntiWindup(on) => {
                out.kind = FS_EVENT_ANTI_WINDUP;
                out.on = on;
            }
            Event::Stream(on) => {
                out.kind = FS_EVENT_STREAM;
                out.on = on;
            }
        }
        out
    }
}

impl Shim {
    fn queue(&mut self, msg: &Uplink) {
        let mut frame = [0u8; MAX_FRAME_LEN];
        let Ok(n) = protocol::encode(msg, &mut frame) else {
            return;
        };
        // Whole frames or nothing: a half-queued frame would corrupt the next one on the wire.
        if self.output.capacity() - self.output.len() < n {
            self.dropped_frames = self.dropped_frames.wrapping_add(1);
            return;
        }
        for &b in &frame[..n] {
            let _ = self.output.push_back(b);
        }
    }

    fn feed(&mut self, bytes: &[u8]) {
        for &b in bytes {
            let Some(result) = self.decoder.push(b) else {
                continue;
            };
            let events = &mut self.events;
            let mut on_event = |e| {
                let _ = events.push_back(e);
            };
            let replies = match result {
                Ok(cmd) => self.firmware.handle(cmd, &mut on_event),
                Err(err) => self.firmware.frame_error(err),
            };
            for m in replies {
                self.queue(&m);
            }
        }
    }
}

/// # Safety
/// `s` must be NULL or point to storage initialised by `fs_init`.
unsafe fn shim<'a>(s: *mut FsShimStorage) -> Option<&'a mut Shim> {
    if s.is_null() {
        return None;
    }
    // SAFETY: the caller passes storage of FS_SHIM_SIZE bytes, 8-aligned (repr(align(8))),
    // which `fs_init` filled with a `Shim`; the magic check catches a missing `fs_init`.
    let shim = unsafe { &mut *s.cast::<Shim>() };
    (shim.magic == MAGIC).then_some(shim)
}

/// Initialises the shim in caller-provided storage: lab gains, anti-windup on, references 0,
/// streaming on — the firmware at boot.
///
/// # Safety
/// `s` must be NULL or valid for writes of `FS_SHIM_SIZE` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_init(s: *mut FsShimStorage) {
    if s.is_null() {
        return;
    }
    let shim = Shim {
        magic: MAGIC,
        firmware: Firmware::new(),
        decoder: Decoder::new(),
        output: heapless::Deque::new(),
        events: heapless::Deque::new(),
        dropped_frames: 0,
    };
    // SAFETY: size and alignment are asserted at compile time; the storage is writable.
    unsafe { s.cast::<Shim>().write(shim) };
}

/// Feeds received bytes (any chunking). Commands are applied at once; their `Ack`/`Params`
/// replies are queued for `fs_take_output`, the changes for `fs_next_event`.
///
/// # Safety
/// `s` as for `fs_init`; `data` NULL or valid for `len` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_feed(s: *mut FsShimStorage, data: *const u8, len: usize) {
    let Some(shim) = (unsafe { shim(s) }) else {
        return;
    };
    if data.is_null() {
        return;
    }
    // SAFETY: the caller guarantees `data` is valid for `len` bytes.
    let bytes = unsafe { core::slice::from_raw_parts(data, len) };
    shim.feed(bytes);
}

/// A press on the robot's physical keypad, through the same state machine as remote keys (so
/// `Params.entry` stays true). `key` is the protocol's key index. Returns false for a bad index.
///
/// # Safety
/// `s` as for `fs_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_press_key(s: *mut FsShimStorage, key: u8) -> bool {
    let Some(shim) = (unsafe { shim(s) }) else {
        return false;
    };
    let Some(key) = key_from_index(key) else {
        return false;
    };
    let events = &mut shim.events;
    shim.firmware.press_key(key, &mut |e| {
        let _ = events.push_back(e);
    });
    let params = Uplink::Params(shim.firmware.params());
    shim.queue(&params);
    true
}

/// Pops the oldest applied change into `out`; false when there is none. A `Key` that set a
/// reference yields a KEY event and then a REFERENCE event: a C firmware keeping its own PI
/// applies REFERENCE/GAINS/ANTI_WINDUP and may show KEY.
///
/// # Safety
/// `s` as for `fs_init`; `out` NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_next_event(s: *mut FsShimStorage, out: *mut FsEvent) -> bool {
    let Some(shim) = (unsafe { shim(s) }) else {
        return false;
    };
    if out.is_null() {
        return false;
    }
    let Some(e) = shim.events.pop_front() else {
        return false;
    };
    // SAFETY: checked non-null; the caller guarantees it is writable.
    unsafe { out.write(e.into()) };
    true
}

/// Runs one 10 ms control tick with the shim's PI: writes the voltages to apply into
/// `voltage_out[2]` and queues the sample frame while streaming is on.
///
/// # Safety
/// `s` as for `fs_init`; `speed_rad_s` valid for 2 reads, `voltage_out` for 2 writes (or NULL).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_control_tick(
    s: *mut FsShimStorage,
    t_us: u64,
    speed_rad_s: *const f32,
    voltage_out: *mut f32,
) {
    let Some(shim) = (unsafe { shim(s) }) else {
        return;
    };
    if speed_rad_s.is_null() || voltage_out.is_null() {
        return;
    }
    // SAFETY: the caller guarantees two readable floats.
    let speed = unsafe { [speed_rad_s.read(), speed_rad_s.add(1).read()] };
    let out = shim.firmware.tick(t_us, speed);
    // SAFETY: the caller guarantees two writable floats.
    unsafe {
        voltage_out.write(out.voltage_v[0]);
        voltage_out.add(1).write(out.voltage_v[1]);
    }
    if let Some(sample) = out.sample {
        shim.queue(&Uplink::Sample(sample));
    }
}

/// Copies up to `cap` queued bytes (whole frames, in order) into `buf`; returns how many.
///
/// # Safety
/// `s` as for `fs_init`; `buf` NULL or valid for `cap` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_take_output(s: *mut FsShimStorage, buf: *mut u8, cap: usize) -> usize {
    let Some(shim) = (unsafe { shim(s) }) else {
        return 0;
    };
    if buf.is_null() {
        return 0;
    }
    // SAFETY: the caller guarantees `cap` writable bytes.
    let out = unsafe { core::slice::from_raw_parts_mut(buf, cap) };
    let mut n = 0;
    while n < cap {
        let Some(b) = shim.output.pop_front() else {
            break;
        };
        out[n] = b;
        n += 1;
    }
    n
}

/// Frames dropped because the output queue was full (the link is slower than the logger).
///
/// # Safety
/// `s` as for `fs_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_dropped_frames(s: *mut FsShimStorage) -> u32 {
    unsafe { shim(s) }.map_or(0, |shim| shim.dropped_frames)
}

/// Reads the controller state into `out`.
///
/// # Safety
/// `s` as for `fs_init`; `out` NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_params(s: *mut FsShimStorage, out: *mut FsParams) {
    let Some(shim) = (unsafe { shim(s) }) else {
        return;
    };
    if out.is_null() {
        return;
    }
    let p = shim.firmware.params();
    let p =
        FsParams { kp: p.kp, ki: p.ki, reference_rad_s: p.reference_rad_s, anti_windup: p.anti_windup, entry: p.entry };
    // SAFETY: checked non-null; the caller guarantees it is writable.
    unsafe { out.write(p) };
}

/// Encodes `sample` as one protocol v1 frame (delimiter included) into `buf`; returns its
/// length, or 0 if `cap` is too small (`FS_MAX_FRAME_LEN` always suffices).
///
/// # Safety
/// `sample` valid for reads; `buf` valid for `cap` bytes (either may be NULL: returns 0).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_encode_sample(sample: *const FsSample, buf: *mut u8, cap: usize) -> usize {
    if sample.is_null() || buf.is_null() {
        return 0;
    }
    // SAFETY: checked non-null; the caller guarantees validity.
    let (s, out) = unsafe { (sample.read(), core::slice::from_raw_parts_mut(buf, cap)) };
    let msg = Uplink::Sample(Sample {
        seq: s.seq,
        t_us: s.t_us,
        speed_rad_s: s.speed_rad_s,
        reference_rad_s: s.reference_rad_s,
        voltage_v: s.voltage_v,
        command_v: s.command_v,
    });
    protocol::encode(&msg, out).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_constants_match() {
        let header = include_str!("../include/firmware_shim.h");
        let define = |name: &str| -> usize {
            let line = header.lines().find(|l| l.starts_with(&format!("#define {name} "))).unwrap();
            line.split_whitespace().nth(2).unwrap().parse().unwrap()
        };
        assert_eq!(define("FS_SHIM_SIZE"), FS_SHIM_SIZE);
        assert_eq!(define("FS_MAX_FRAME_LEN"), MAX_FRAME_LEN);
        assert_eq!(define("FS_EVENT_KEY"), usize::from(FS_EVENT_KEY));
        assert_eq!(define("FS_EVENT_STREAM"), usize::from(FS_EVENT_STREAM));
        assert_eq!(size_of::<FsSample>(), 48);
        assert_eq!(size_of::<FsEvent>(), 12);
    }
}
