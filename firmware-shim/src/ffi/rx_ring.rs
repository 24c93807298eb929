//! The receive context's only state: a lock-free ring the UART interrupt fills and the
//! owner context empties.

use core::cell::UnsafeCell;
use core::sync::atomic::{AtomicU32, AtomicUsize, Ordering};

use super::RX_CAPACITY;

/// A single-producer/single-consumer byte ring. `tail` is written only by the producer
/// (`fs_feed`), `head` only by the consumer (the owner); both count bytes ever pushed/popped and
/// wrap, which a power-of-two capacity keeps consistent. Hand-written rather than
/// `heapless::spsc` because that queue hands out its producer and consumer only through a
/// `&mut` split, which two contexts sharing storage that C owns cannot both hold.
pub(super) struct RxRing {
    buf: [UnsafeCell<u8>; RX_CAPACITY],
    head: AtomicUsize,
    tail: AtomicUsize,
    /// Bytes `fs_feed` could not store because the ring was full.
    pub(super) overflow: AtomicU32,
}

const _: () = assert!(RX_CAPACITY.is_power_of_two());

impl RxRing {
    pub(super) const fn new() -> Self {
        RxRing {
            buf: [const { UnsafeCell::new(0) }; RX_CAPACITY],
            head: AtomicUsize::new(0),
            tail: AtomicUsize::new(0),
            overflow: AtomicU32::new(0),
        }
    }

    /// Producer side: stores as many bytes as fit, returns how many.
    pub(super) fn push(&self, bytes: &[u8]) -> usize {
        let head = self.head.load(Ordering::Acquire);
        let mut tail = self.tail.load(Ordering::Relaxed);
        let mut n = 0;
        for &b in bytes {
            if tail.wrapping_sub(head) >= RX_CAPACITY {
                break;
            }
            // SAFETY: slot `tail` is outside [head, tail), which only the consumer reads; the
            // consumer cannot reach it before the Release store below publishes it.
            unsafe { *self.buf[tail % RX_CAPACITY].get() = b };
            tail = tail.wrapping_add(1);
            n += 1;
        }
        self.tail.store(tail, Ordering::Release);
        if n < bytes.len() {
            let lost = u32::try_from(bytes.len() - n).unwrap_or(u32::MAX);
            self.overflow.fetch_add(lost, Ordering::Relaxed);
        }
        n
    }

    /// Producer side: bytes that fit now (a UART interrupt that reads only this many leaves
    /// the rest in the UART, which holds the sender off, rather than losing them).
    pub(super) fn room(&self) -> usize {
        let head = self.head.load(Ordering::Acquire);
        let tail = self.tail.load(Ordering::Relaxed);
        RX_CAPACITY - tail.wrapping_sub(head).min(RX_CAPACITY)
    }

    /// Consumer side: moves up to `out.len()` bytes out, returns how many.
    pub(super) fn pop(&self, out: &mut [u8]) -> usize {
        let tail = self.tail.load(Ordering::Acquire);
        let mut head = self.head.load(Ordering::Relaxed);
        let mut n = 0;
        while head != tail && n < out.len() {
            // SAFETY: slot `head` is in [head, tail), published by the producer's Release store
            // and not written again until the Release store below hands it back.
            out[n] = unsafe { *self.buf[head % RX_CAPACITY].get() };
            head = head.wrapping_add(1);
            n += 1;
        }
        self.head.store(head, Ordering::Release);
        n
    }
}
