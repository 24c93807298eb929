//! A value computed from the session's data, kept between frames: recomputed when the data it
//! covers change, but while they keep changing (a live session adds samples every frame, a
//! replay playing moves its cursor) at most every [`EVERY`] — at once when they jump (a
//! seek, a new lap mark). The lap table and the track width scan the whole session: per frame
//! they were most of the path view's CPU.

use std::time::{Duration, Instant};

/// Recompute at most this often while the samples only grow.
pub const EVERY: Duration = Duration::from_millis(500);
/// A change of this many samples (1 s at 100 Hz) is a jump, recomputed at once.
pub const JUMP: usize = 100;

#[derive(Debug, Clone, PartialEq)]
pub struct Memo<V> {
    /// Samples covered, and anything else the value depends on (line ticks, lap marks).
    key: Option<(usize, usize)>,
    at: Option<Instant>,
    value: Option<V>,
}

// Not derived: that would ask `V: Default`, and an empty memo holds no value.
impl<V> Default for Memo<V> {
    fn default() -> Self {
        Memo { key: None, at: None, value: None }
    }
}

impl<V> Memo<V> {
    /// The value for `samples` and `other`, from `compute` when it is due (see the module).
    pub fn get(&mut self, samples: usize, other: usize, compute: impl FnOnce() -> V) -> &V {
        self.get_at(Instant::now(), samples, other, compute)
    }

    fn get_at(&mut self, now: Instant, samples: usize, other: usize, compute: impl FnOnce() -> V) -> &V {
        let due = match (self.key, self.at) {
            (Some((n, o)), Some(at)) => {
                (n, o) != (samples, other)
                    && (o != other || samples < n || samples >= n + JUMP || now.duration_since(at) >= EVERY)
            }
            _ => true,
        };
        if due {
            self.value = None;
            self.key = Some((samples, other));
            self.at = Some(now);
        }
        self.value.get_or_insert_with(compute)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn growing_data_recomputes_twice_a_second_and_a_jump_at_once() {
        let t0 = Instant::now();
        let mut m = Memo::default();
        let mut runs = 0;
        let mut at = |m: &mut Memo<usize>, ms: u64, n: usize, o: usize| {
            *m.get_at(t0 + Duration::from_millis(ms), n, o, || {
                runs += 1;
                n
            })
        };
        assert_eq!(at(&mut m, 0, 10, 0), 10);
        assert_eq!(at(&mut m, 100, 11, 0), 10, "a frame later, one sample more: kept");
        assert_eq!(at(&mut m, 600, 12, 0), 12, "half a second on: recomputed");
        assert_eq!(at(&mut m, 650, 12, 0), 12);
        assert_eq!(at(&mut m, 700, 200, 0), 200, "a jump: at once");
        assert_eq!(at(&mut m, 710, 150, 0), 150, "back (a seek): at once");
        assert_eq!(at(&mut m, 720, 151, 1), 151, "a new mark: at once");
        assert_eq!(runs, 5);
    }
}
