//! A replay served to Foxglove at the pace of its cursor, not as fast as the file loads.
//!
//! The loader reads a whole recording in well under a second. Served as it arrives, a client
//! would get an hour of samples in one burst, lose all but its queue's last 2.5 s, and see
//! nothing move when the student presses Play. So the replay's events are kept with their
//! session time, and each frame serves those the cursor has passed since the last frame.

use super::CLIENT_QUEUE;
use crate::link::{Event, Inbound};
use protocol::Uplink;

/// After a jump, the samples of at most this many seconds before the cursor are served: fewer
/// than a client's queue holds (2.5 s at 100 Hz), so a jump loses nothing it sends.
pub const CATCH_UP_S: f64 = 2.0;
const _: () = assert!(CATCH_UP_S * 100.0 < CLIENT_QUEUE as f64);

/// A replay's servable events in session-time order, and how far the cursor has served them.
#[derive(Debug, Default)]
pub struct PacedReplay {
    events: Vec<(f64, Inbound)>,
    /// Index of the first event not yet served.
    next: usize,
}

/// Whether the event goes out on a topic (it makes a JSON message there): only these are kept
/// (about one per sample).
pub fn servable(event: &crate::link::Inbound) -> bool {
    crate::record::Topic::of_event(event).is_some()
}

/// A sample (the robot's, or the course firmware's bare floats): the one kind a jump may skip,
/// because the plots only need the last seconds of them. Settings, acks and logs passed on the
/// way are served whatever their age.
fn bulk(e: &Inbound) -> bool {
    matches!(e.event, Event::Uplink(Uplink::Sample(_)) | Event::Legacy { .. })
}

impl PacedReplay {
    /// Keeps `event`, which the store placed at session time `t_s` (never before the last).
    pub fn push(&mut self, t_s: f64, event: Inbound) {
        if servable(&event) {
            self.events.push((t_s, event));
        }
    }

    pub fn len(&self) -> usize {
        self.events.len()
    }

    pub fn is_empty(&self) -> bool {
        self.events.is_empty()
    }

    /// The events to serve now that the cursor is at `cursor_t_s`: those passed since the last
    /// call. A jump forward serves only the last [`CATCH_UP_S`] of samples (and every other
    /// event on the way); a seek back starts again [`CATCH_UP_S`] before the new cursor, so
    /// the client's log time goes back as the student's did.
    pub fn due(&mut self, cursor_t_s: f64) -> Vec<&Inbound> {
        let from_t_s = cursor_t_s - CATCH_UP_S;
        if self.next > 0 && self.events[self.next - 1].0 > cursor_t_s {
            self.next = self.events.partition_point(|(t, _)| *t < from_t_s);
        }
        let end = self.events.partition_point(|(t, _)| *t <= cursor_t_s).max(self.next);
        let due = self.events[self.next..end].iter().filter(|(t, e)| *t >= from_t_s || !bulk(e)).map(|(_, e)| e);
        self.next = end;
        due.collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::Sample;

    fn sample(seq: u32) -> Inbound {
        let s = Sample { seq, t_us: u64::from(seq) * 10_000, ..Sample::default() };
        Inbound::at(u64::from(seq) * 10_000_000, Event::Uplink(Uplink::Sample(s)))
    }

    fn seqs(due: &[&Inbound]) -> Vec<u32> {
        due.iter()
            .map(|e| match &e.event {
                Event::Uplink(Uplink::Sample(s)) => s.seq,
                _ => u32::MAX,
            })
            .collect()
    }

    /// 20 s at 100 Hz, a log line at 5 s, a raw frame (not served) with every sample.
    fn replay() -> PacedReplay {
        let mut r = PacedReplay::default();
        for seq in 0..2000 {
            let t = f64::from(seq) * 0.01;
            r.push(t, Inbound::at(0, Event::RawUplink(vec![0; 8])));
            r.push(t, sample(seq));
            if seq == 500 {
                let mut text = protocol::LogText::new();
                text.push_str("hi").unwrap();
                r.push(t, Inbound::at(0, Event::Uplink(Uplink::Log { text })));
            }
        }
        r
    }

    #[test]
    fn a_kept_sample_costs_what_the_readme_says() {
        let size = std::mem::size_of::<(f64, Inbound)>();
        println!("{size} bytes a kept event");
        assert!(size <= 112, "{size} bytes a kept event; the README says about 100");
    }

    #[test]
    fn playing_serves_what_the_cursor_passed_once_in_order() {
        let mut r = replay();
        assert_eq!(r.len(), 2001, "raw frames are not kept");
        assert_eq!(seqs(&r.due(0.1)), (0..=10).collect::<Vec<_>>());
        assert!(r.due(0.1).is_empty(), "a paused cursor serves nothing");
        assert_eq!(seqs(&r.due(0.25)), (11..=25).collect::<Vec<_>>());
    }

    #[test]
    fn a_jump_serves_the_last_seconds_of_samples_and_everything_else() {
        let mut r = replay();
        r.due(1.0);
        let due = r.due(12.0);
        let s = seqs(&due);
        // The log line at 5 s is served, then the samples from 10 s to 12 s.
        assert_eq!(s[0], u32::MAX);
        assert_eq!(&s[1..], (1000..=1200).collect::<Vec<_>>());
        assert!(due.len() < CLIENT_QUEUE, "{} fit a client's queue", due.len());
    }

    #[test]
    fn the_course_firmwares_samples_are_kept_and_skipped_like_the_robots() {
        let mut r = PacedReplay::default();
        for seq in 0..1000u32 {
            let sample = protocol::legacy::LegacySample::default();
            let e = Inbound::at(0, Event::Legacy { seq, t_us: u64::from(seq) * 10_000, sample: Box::new(sample) });
            r.push(f64::from(seq) * 0.01, e);
        }
        assert_eq!(r.len(), 1000, "a course-stream replay is served too");
        r.due(0.5);
        assert_eq!(r.due(8.005).len(), 200, "a jump serves its last 2 s: 6.01 s to 8.00 s");
    }

    #[test]
    fn a_seek_back_starts_again_before_the_new_cursor() {
        let mut r = replay();
        r.due(15.0);
        assert_eq!(seqs(&r.due(4.0)), (200..=400).collect::<Vec<_>>());
        // Playing on from there passes the log line again.
        let s = seqs(&r.due(5.025));
        assert_eq!(s.len(), 103);
        assert!(s.contains(&u32::MAX));
    }
}
