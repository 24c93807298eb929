//! Work too long for a frame (an analysis, a gain design, reading runs to compare): run on a
//! named thread, its result back through a one-slot channel, polled without ever waiting.

use std::sync::mpsc::{Receiver, TryRecvError, sync_channel};

use crate::link::Waker;

/// The thread stopped before it gave a result (it panicked).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the thread stopped before it gave a result")]
pub struct Stopped;

/// A result being computed on a thread of its own.
#[derive(Debug)]
pub struct Background<T> {
    rx: Receiver<T>,
}

impl<T: Send + 'static> Background<T> {
    /// Runs `work` on a thread named `name`; `waker` is called once its result is there.
    pub fn spawn(name: &str, waker: Waker, work: impl FnOnce() -> T + Send + 'static) -> std::io::Result<Self> {
        let (tx, rx) = sync_channel(1);
        std::thread::Builder::new().name(name.into()).spawn(move || {
            let _ = tx.send(work());
            waker();
        })?;
        Ok(Background { rx })
    }
}

impl<T> Background<T> {
    /// The result once it is there; [`Stopped`] when the thread died without one.
    pub fn poll(&self) -> Option<Result<T, Stopped>> {
        match self.rx.try_recv() {
            Ok(r) => Some(Ok(r)),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err(Stopped)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_result_comes_back_and_a_thread_that_dies_says_so() {
        let waker: Waker = std::sync::Arc::new(|| {});
        let job = Background::spawn("test", waker.clone(), || 6 * 7).unwrap();
        let got = loop {
            if let Some(r) = job.poll() {
                break r;
            }
            std::thread::yield_now();
        };
        assert_eq!(got, Ok(42));
        let died: Background<u8> = Background::spawn("test", waker, || panic!("on purpose")).unwrap();
        let got = loop {
            if let Some(r) = died.poll() {
                break r;
            }
            std::thread::yield_now();
        };
        assert_eq!(got, Err(Stopped));
    }
}
