//! C API for the STM32CubeIDE firmware (header: `include/firmware_shim.h`).
//!
//! The C side owns the storage (`fs_shim_t`, a static of `FS_SHIM_SIZE` bytes) so nothing is
//! allocated. Two contexts, and what each may call:
//!
//! * the **receive context** (the UART/UDP receive interrupt) calls only `fs_feed`. It copies
//!   the bytes into a lock-free single-producer/single-consumer ring and returns: it never
//!   touches the firmware state, so it may preempt anything else;
//! * the **owner context** (the main loop, or the TIM6 interrupt — one of them, not both) calls
//!   everything else. Each owner call first handles the bytes received so far (decode → apply →
//!   queue replies), so commands are applied between control ticks, never inside one.
//!
//! Every function tolerates a NULL pointer (does nothing, returns 0/false) so a wiring mistake
//! in C is a dead link, not a hard fault; the magic is checked before any reference to the
//! state is formed, so storage `fs_init` never saw is refused too.
#![allow(unsafe_code)]

mod rx_ring;
mod types;

use core::cell::UnsafeCell;
use core::mem::{align_of, size_of};
use core::sync::atomic::Ordering;

use protocol::{Decoder, Downlink, Motor, Sample, Uplink};

use crate::firmware::{Event, Firmware, Port, encode_frame};
use rx_ring::RxRing;
use types::key_from_index;
pub use types::*;

/// Bytes the C side reserves for the shim; checked against the real size at compile time.
pub const FS_SHIM_SIZE: usize = 4096;
const OUTPUT_CAPACITY: usize = 1024;
const EVENT_CAPACITY: usize = 16;
/// Received bytes waiting for the owner context: 44 ms of a saturated 115200 baud line, so
/// a main loop that runs every 10 ms tick never lets it fill. A power of two (see [`RxRing`]).
const RX_CAPACITY: usize = 512;
/// Output bytes one command's replies take at most (`Ack`, `Params`, `Mode`, `LineParams`:
/// about 80; a test holds every command to it).
pub(crate) const REPLY_ROOM: usize = 128;
/// Output bytes one tick's frames take at most (`Sample`, `Line`, `Excite`, two watchdog or
/// generator `Log`s and a `Mode`).
pub(crate) const TICK_ROOM: usize = 320;

/// Opaque storage as C declares it: `typedef struct { uint64_t opaque[FS_SHIM_SIZE/8]; } fs_shim_t;`
#[repr(C, align(8))]
#[derive(Debug)]
pub struct FsShimStorage {
    opaque: [u64; FS_SHIM_SIZE / 8],
}

/// What lives inside the storage. `repr(C)` with `magic` first, so the magic can be read
/// through a raw pointer at a known place before anything else is trusted.
#[repr(C)]
struct Shim {
    magic: u32,
    /// Written by the receive context, read by the owner: atomics and cells only.
    rx: RxRing,
    /// Touched by the owner context only (the header's contract).
    owner: UnsafeCell<Owner>,
}

/// The firmware state, reached from the owner context only.
struct Owner {
    firmware: Firmware,
    decoder: Decoder<Downlink>,
    output: heapless::Deque<u8, OUTPUT_CAPACITY>,
    events: heapless::Deque<Event, EVENT_CAPACITY>,
    dropped_frames: u32,
}

const MAGIC: u32 = 0x7572_746c;

const _: () = assert!(size_of::<Shim>() <= FS_SHIM_SIZE, "FS_SHIM_SIZE too small: raise it in Rust and in the header");
const _: () = assert!(align_of::<Shim>() <= 8);

impl Owner {
    fn queue(&mut self, msg: &Uplink) {
        let Owner { output, events, dropped_frames, .. } = self;
        encode_frame(msg, |f| OwnerPort { output, events, dropped_frames }.frame(f));
    }

    /// Handles the bytes the receive context has stored so far, as long as the output queue
    /// has room for a command's replies and the next tick's frames (and the event queue for
    /// its events): the rest wait in the ring for the next owner call, so a burst of commands
    /// is answered a few ticks later rather than its answers dropped.
    ///
    /// At most `frames` frames (each ends at a `0x00`): the control tick takes one, so it
    /// stays within its time whatever arrived (a command costs about as much as the tick).
    fn poll(&mut self, rx: &RxRing, frames: usize) {
        let mut byte = [0u8; 1];
        let mut ended = 0;
        while ended < frames && self.has_room() && rx.pop(&mut byte) == 1 {
            let Owner { firmware, decoder, output, events, dropped_frames } = self;
            let mut port = OwnerPort { output, events, dropped_frames };
            firmware.receive(decoder, &byte, &mut port);
            ended += usize::from(byte[0] == 0);
        }
    }

    fn has_room(&self) -> bool {
        self.output.capacity() - self.output.len() >= REPLY_ROOM + TICK_ROOM
            && self.events.capacity() - self.events.len() >= 3
    }
}

/// The owner's queues, as [`Firmware::receive`] fills them.
struct OwnerPort<'a> {
    output: &'a mut heapless::Deque<u8, OUTPUT_CAPACITY>,
    events: &'a mut heapless::Deque<Event, EVENT_CAPACITY>,
    dropped_frames: &'a mut u32,
}

impl Port for OwnerPort<'_> {
    fn event(&mut self, e: Event) {
        let _ = self.events.push_back(e);
    }

    /// Queues a frame whole or not at all: a half-queued frame would corrupt the next one on
    /// the wire.
    fn frame(&mut self, frame: &[u8]) {
        if self.output.capacity() - self.output.len() < frame.len() {
            *self.dropped_frames = self.dropped_frames.wrapping_add(1);
            return;
        }
        for &b in frame {
            let _ = self.output.push_back(b);
        }
    }
}

/// The shim in `s`, shared: what the receive context may use.
///
/// # Safety
/// `s` must be NULL or point to `FS_SHIM_SIZE` readable bytes, 8-aligned.
unsafe fn shim<'a>(s: *mut FsShimStorage) -> Option<&'a Shim> {
    if s.is_null() {
        return None;
    }
    let p = s.cast::<Shim>();
    // SAFETY: `magic` is the first field of a repr(C) struct inside the caller's storage; it is
    // read in place through a raw pointer, so no reference to a possibly uninitialised `Shim`
    // exists before the check. Volatile: the storage is the C side's and may be reused.
    let magic = unsafe { (&raw const (*p).magic).read_volatile() };
    // SAFETY: `fs_init` wrote a `Shim` here (the magic says so); every part the two contexts
    // share is an atomic or a cell, so a shared reference is sound from either.
    (magic == MAGIC).then(|| unsafe { &*p })
}

/// The firmware state, after handling what has been received.
///
/// # Safety
/// As [`shim`], and the caller is in the owner context: no other owner call runs at the same
/// time (the header's contract), so this is the only reference to `Owner`.
unsafe fn owner<'a>(s: *mut FsShimStorage) -> Option<(&'a Shim, &'a mut Owner)> {
    unsafe { owner_handling(s, usize::MAX) }
}

/// As [`owner`], handling at most `frames` received frames first.
unsafe fn owner_handling<'a>(s: *mut FsShimStorage, frames: usize) -> Option<(&'a Shim, &'a mut Owner)> {
    let shim = unsafe { shim(s) }?;
    // SAFETY: only owner-context calls reach `owner`, and they do not overlap.
    let owner = unsafe { &mut *shim.owner.get() };
    owner.poll(&shim.rx, frames);
    Some((shim, owner))
}

/// Initialises the shim in caller-provided storage: lab gains, anti-windup on, references 0,
/// streaming on — the firmware at boot. Call it before enabling the receive interrupt.
///
/// # Safety
/// `s` must be NULL or valid for writes of `FS_SHIM_SIZE` bytes, and no other call on it may run.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_init(s: *mut FsShimStorage) {
    if s.is_null() {
        return;
    }
    let shim = Shim {
        magic: MAGIC,
        rx: RxRing::new(),
        owner: UnsafeCell::new(Owner {
            firmware: Firmware::new(),
            decoder: Decoder::new(),
            output: heapless::Deque::new(),
            events: heapless::Deque::new(),
            dropped_frames: 0,
        }),
    };
    // SAFETY: size and alignment are asserted at compile time; the storage is writable.
    unsafe { s.cast::<Shim>().write(shim) };
}

/// Receive context (the UART/UDP receive interrupt): stores received bytes, any chunking, for
/// the owner context to handle. Returns how many were stored; the rest did not fit (see
/// `fs_rx_overflow`) and the frame they belonged to will fail its CRC and be answered with a
/// `Log`, so the station resends.
///
/// # Safety
/// `s` as for `fs_init`; `data` NULL or valid for `len` bytes; one receive context only.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_feed(s: *mut FsShimStorage, data: *const u8, len: usize) -> usize {
    let Some(shim) = (unsafe { shim(s) }) else {
        return 0;
    };
    if data.is_null() {
        return 0;
    }
    // SAFETY: the caller guarantees `data` is valid for `len` bytes.
    let bytes = unsafe { core::slice::from_raw_parts(data, len) };
    shim.rx.push(bytes)
}

/// Receive context: how many bytes `fs_feed` would store now. A UART interrupt that reads no
/// more than this from the UART (and masks itself until the owner has made room) loses
/// nothing however fast bytes come: the UART holds the sender off.
///
/// # Safety
/// `s` as for `fs_init`; the receive context.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_rx_room(s: *mut FsShimStorage) -> usize {
    unsafe { shim(s) }.map_or(0, |shim| shim.rx.room())
}

/// Owner context: handles the bytes received so far. Every other owner call does this first;
/// call it on its own to apply commands without waiting for the next tick.
///
/// # Safety
/// `s` as for `fs_init`; owner context.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_poll(s: *mut FsShimStorage) {
    let _ = unsafe { owner(s) };
}

/// Owner context: a press on the robot's physical keypad, through the same state machine as
/// remote keys (so `Params.entry` stays true). `key` is the protocol's key index. Returns false
/// for a bad index.
///
/// # Safety
/// `s` as for `fs_init`; owner context.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_press_key(s: *mut FsShimStorage, key: u8) -> bool {
    let Some((_, owner)) = (unsafe { owner(s) }) else {
        return false;
    };
    let Some(key) = key_from_index(key) else {
        return false;
    };
    let events = &mut owner.events;
    owner.firmware.press_key(key, &mut |e| {
        let _ = events.push_back(e);
    });
    let params = Uplink::Params(owner.firmware.params());
    owner.queue(&params);
    if let Some(mode) = owner.firmware.mode() {
        owner.queue(&mode);
    }
    if let Some(line) = owner.firmware.line_params() {
        owner.queue(&line);
    }
    true
}

/// Owner context: the line sensor's byte for the coming tick (bit n = photodiode n, bit 0 the
/// rightmost; 1 = the line under it). Read by `fs_control_tick` while line following.
///
/// # Safety
/// `s` as for `fs_init`; owner context.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_line_sensor(s: *mut FsShimStorage, line: u8) {
    if let Some((_, owner)) = unsafe { owner(s) } {
        owner.firmware.sense_line(line);
    }
}

/// Owner context: which motors run open loop, as bits (bit 0 = motor 1, bit 1 = motor 2).
///
/// # Safety
/// `s` as for `fs_init`; owner context.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_open_loop(s: *mut FsShimStorage) -> u8 {
    let Some((_, owner)) = (unsafe { owner(s) }) else {
        return 0;
    };
    let [a, b] = owner.firmware.open_loop();
    u8::from(a) | (u8::from(b) << 1)
}

/// Owner context: pops the oldest applied change into `out`; false when there is none. A `Key`
/// that set a reference yields a KEY event and then a REFERENCE event: a C firmware keeping its
/// own PI applies REFERENCE/GAINS/ANTI_WINDUP and may show KEY.
///
/// # Safety
/// `s` as for `fs_init`; `out` NULL or valid for writes; owner context.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_next_event(s: *mut FsShimStorage, out: *mut FsEvent) -> bool {
    let Some((_, owner)) = (unsafe { owner(s) }) else {
        return false;
    };
    if out.is_null() {
        return false;
    }
    let Some(e) = owner.events.pop_front() else {
        return false;
    };
    // SAFETY: checked non-null; the caller guarantees it is writable.
    unsafe { out.write(e.into()) };
    true
}

/// Owner context: runs one 10 ms control tick with the shim's PI: writes the voltages to apply
/// into `voltage_out[2]` and queues the sample frame while streaming is on.
///
/// # Safety
/// `s` as for `fs_init`; `speed_rad_s` valid for 2 reads, `voltage_out` for 2 writes (or NULL);
/// owner context.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_control_tick(
    s: *mut FsShimStorage,
    t_us: u64,
    speed_rad_s: *const f32,
    voltage_out: *mut f32,
) {
    // One received frame at most before the control step: the tick's time stays bounded
    // (a command costs about as much as the tick); fs_poll and the other calls take the rest.
    let Some((_, owner)) = (unsafe { owner_handling(s, 1) }) else {
        return;
    };
    if speed_rad_s.is_null() || voltage_out.is_null() {
        return;
    }
    // SAFETY: the caller guarantees two readable floats.
    let speed = unsafe { [speed_rad_s.read(), speed_rad_s.add(1).read()] };
    let out = owner.firmware.tick(t_us, speed);
    // SAFETY: the caller guarantees two writable floats.
    unsafe {
        voltage_out.write(out.voltage_v[0]);
        voltage_out.add(1).write(out.voltage_v[1]);
    }
    for (i, motor) in [Motor::Left, Motor::Right].into_iter().enumerate() {
        if out.stopped[i] {
            let _ = owner.events.push_back(Event::SetVoltage { motor, voltage_v: 0.0 });
        }
    }
    for notice in out.notices.iter() {
        owner.queue(notice);
    }
    if let Some(sample) = out.sample {
        owner.queue(&Uplink::Sample(sample));
    }
    if let Some(line) = out.line {
        owner.queue(&Uplink::Line(line));
    }
    if let Some(excite) = out.excite {
        owner.queue(&Uplink::Excite(excite));
    }
}

/// Owner context: copies up to `cap` queued bytes (whole frames, in order) into `buf`; returns
/// how many.
///
/// # Safety
/// `s` as for `fs_init`; `buf` NULL or valid for `cap` bytes; owner context.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_take_output(s: *mut FsShimStorage, buf: *mut u8, cap: usize) -> usize {
    let Some((_, owner)) = (unsafe { owner(s) }) else {
        return 0;
    };
    if buf.is_null() {
        return 0;
    }
    // SAFETY: the caller guarantees `cap` writable bytes.
    let out = unsafe { core::slice::from_raw_parts_mut(buf, cap) };
    let mut n = 0;
    while n < cap {
        let Some(b) = owner.output.pop_front() else {
            break;
        };
        out[n] = b;
        n += 1;
    }
    n
}

/// Owner context: frames dropped because the output queue was full (the link is slower than
/// the logger).
///
/// # Safety
/// `s` as for `fs_init`; owner context.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_dropped_frames(s: *mut FsShimStorage) -> u32 {
    unsafe { owner(s) }.map_or(0, |(_, owner)| owner.dropped_frames)
}

/// Any context: received bytes `fs_feed` could not store because the owner context had not
/// handled the earlier ones yet.
///
/// # Safety
/// `s` as for `fs_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_rx_overflow(s: *mut FsShimStorage) -> u32 {
    unsafe { shim(s) }.map_or(0, |shim| shim.rx.overflow.load(Ordering::Relaxed))
}

/// Owner context: reads the controller state into `out`.
///
/// # Safety
/// `s` as for `fs_init`; `out` NULL or valid for writes; owner context.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fs_params(s: *mut FsShimStorage, out: *mut FsParams) {
    let Some((_, owner)) = (unsafe { owner(s) }) else {
        return;
    };
    if out.is_null() {
        return;
    }
    let p = owner.firmware.params();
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
#[path = "ffi_tests.rs"]
mod tests;
