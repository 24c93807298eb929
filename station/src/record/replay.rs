//! Replay: a recording read on its own thread and sent, in file order, through the same
//! channel and the same `Store::ingest` as a live link — so plots, status and panels are the
//! live ones. The timeline (what moment is shown) is [`Timeline`], pure and egui-free.

use std::path::{Path, PathBuf};
use std::sync::mpsc::SyncSender;

use protocol::legacy::Layout;

use super::read::{MessageStream, to_inbound};
use super::schema;
use crate::link::{Event, Inbound, Lifecycle, LinkHandle, Waker};
use crate::store::{Marker, MarkerKind};

/// Wake the UI after this many events, so the first window shows before the file is in.
const WAKE_EVERY: usize = 2048;

/// Starts reading `path` on a thread named `replay`. A file that cannot be opened gives an
/// `OpenFailed` event (shown in the status bar), not an error here.
pub fn open(path: &Path, waker: Waker) -> std::io::Result<LinkHandle> {
    open_with(path, None, waker)
}

/// As [`open`], with the layout of a MATLAB file's rows given (guessed when `None`).
pub fn open_with(path: &Path, mat_layout: Option<Layout>, waker: Waker) -> std::io::Result<LinkHandle> {
    let path: PathBuf = path.to_owned();
    LinkHandle::produce("replay", move |tx, waker| load(&path, mat_layout.as_ref(), tx, waker), waker)
}

fn load(path: &Path, mat_layout: Option<&Layout>, tx: &SyncSender<Inbound>, waker: &Waker) {
    let file = path.display().to_string();
    let mut stream = match MessageStream::open_with(path, mat_layout) {
        Ok(s) => s,
        Err(e) => {
            let _ = tx.send(Inbound::now(Event::Link(Lifecycle::OpenFailed { reason: e.to_string() })));
            return;
        }
    };
    if tx.send(Inbound::now(Event::Link(Lifecycle::ReplayStarted { file }))).is_err() {
        return;
    }
    let mut messages = 0u64;
    let mut since_wake = 0;
    for m in stream.by_ref() {
        messages += 1;
        // The raw bytes are for other tools; the store takes the decoded messages.
        if m.topic == schema::RAW_UPLINK || m.topic == schema::RAW_DOWNLINK {
            continue;
        }
        let Some(event) = to_inbound(&m) else { continue };
        if tx.send(event).is_err() {
            return;
        }
        since_wake += 1;
        if since_wake == WAKE_EVERY {
            since_wake = 0;
            waker();
        }
    }
    let damage = match (&stream.damage, stream.complete()) {
        (_, true) => None,
        (Some(why), false) => {
            Some(format!("damaged file, read up to the damage ({why}): {messages} messages recovered"))
        }
        (None, false) => Some(format!("incomplete recording (no summary): {messages} messages recovered")),
    };
    // A MATLAB file says what was made of it: which run, which layout and why.
    let note = match (stream.import_note.take().map(|n| format!("imported {n}")), damage) {
        (Some(a), Some(b)) => Some(format!("{a}; {b}")),
        (a, b) => a.or(b),
    };
    let _ = tx.send(Inbound::now(Event::Link(Lifecycle::ReplayLoaded { note })));
}

/// Replay speeds the timeline offers.
pub const SPEEDS: [f64; 6] = [0.25, 0.5, 1.0, 2.0, 4.0, 8.0];

/// Which moment of a recording is shown, and how it moves.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    /// Session time shown: data after it is hidden, panels show this moment.
    pub cursor_t_s: f64,
    pub playing: bool,
    /// Playback speed, one of [`SPEEDS`].
    pub speed: f64,
    /// After a jump, how far past the cursor the plots show (half a window, so the change is
    /// in the middle with what followed it) while the panels show the robot at the change
    /// itself; 0 once the user plays or seeks.
    pub lookahead_s: f64,
}

impl Default for Timeline {
    fn default() -> Self {
        Timeline { cursor_t_s: 0.0, playing: false, speed: 1.0, lookahead_s: 0.0 }
    }
}

/// Markers worth jumping to: what the user changed (setpoints, gains, anti-windup).
pub fn is_jump_target(m: &Marker) -> bool {
    matches!(m.kind, MarkerKind::Reference { .. } | MarkerKind::Gains { .. } | MarkerKind::AntiWindup(_))
}

impl Timeline {
    /// Moves on by `dt_s` of wall time; stops at `end_t_s` (the last sample loaded).
    pub fn advance(&mut self, dt_s: f64, end_t_s: f64) {
        if !self.playing {
            return;
        }
        self.cursor_t_s = (self.cursor_t_s + dt_s.max(0.0) * self.speed).min(end_t_s);
        if self.cursor_t_s >= end_t_s {
            self.playing = false;
        }
    }

    pub fn seek(&mut self, t_s: f64, end_t_s: f64) {
        self.cursor_t_s = t_s.clamp(0.0, end_t_s.max(0.0));
        self.lookahead_s = 0.0;
    }

    /// Play from the start once the end is reached, like any player.
    pub fn toggle_play(&mut self, end_t_s: f64) {
        if !self.playing && self.cursor_t_s >= end_t_s {
            self.cursor_t_s = 0.0;
        }
        self.playing = !self.playing;
        self.lookahead_s = 0.0;
    }

    /// Puts the cursor on the change at `t_s` (the panels show the robot then), and the
    /// plots half a `window_s` past it, so the change sits in the middle with what followed.
    pub fn jump_to(&mut self, t_s: f64, window_s: f64, end_t_s: f64) {
        self.playing = false;
        self.seek(t_s, end_t_s);
        self.lookahead_s = 0.5 * window_s.max(0.0);
    }

    /// The newest moment the plots show: the cursor, or after a jump half a window past it.
    pub fn view_end_t_s(&self, last_t_s: f64) -> f64 {
        (self.cursor_t_s + self.lookahead_s).min(last_t_s)
    }

    /// The first jump target strictly after the cursor (or strictly before it).
    pub fn neighbour<'a>(&self, markers: &'a [Marker], forward: bool) -> Option<&'a Marker> {
        let eps = 1e-6;
        let c = self.cursor_t_s;
        let mut targets = markers.iter().filter(|m| is_jump_target(m));
        if forward { targets.find(|m| m.t_s > c + eps) } else { targets.rfind(|m| m.t_s < c - eps) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn marker(t_s: f64) -> Marker {
        Marker { t_s, kind: MarkerKind::Reference { motor: protocol::Wheel::Left, from: 0.0, to: 1.0 } }
    }

    #[test]
    fn playing_moves_at_the_chosen_speed_and_stops_at_the_end() {
        let mut tl = Timeline { speed: 4.0, playing: true, ..Timeline::default() };
        tl.advance(0.5, 10.0);
        assert!((tl.cursor_t_s - 2.0).abs() < 1e-12);
        tl.advance(10.0, 10.0);
        assert_eq!(tl.cursor_t_s, 10.0);
        assert!(!tl.playing);
        tl.toggle_play(10.0);
        assert!(tl.playing);
        assert_eq!(tl.cursor_t_s, 0.0);
    }

    #[test]
    fn paused_does_not_move_and_seek_clamps() {
        let mut tl = Timeline::default();
        tl.advance(3.0, 10.0);
        assert_eq!(tl.cursor_t_s, 0.0);
        tl.seek(12.0, 10.0);
        assert_eq!(tl.cursor_t_s, 10.0);
        tl.seek(-1.0, 10.0);
        assert_eq!(tl.cursor_t_s, 0.0);
    }

    #[test]
    fn next_and_previous_marker_walk_the_changes_in_order() {
        let markers = [marker(2.0), Marker { t_s: 3.0, kind: MarkerKind::LinkLost }, marker(5.0), marker(9.0)];
        let mut tl = Timeline::default();
        let window = 4.0;
        let next = tl.neighbour(&markers, true).map(|m| m.t_s);
        assert_eq!(next, Some(2.0));
        tl.jump_to(2.0, window, 100.0);
        // On the change; the plots run half a window past it.
        assert_eq!((tl.cursor_t_s, tl.view_end_t_s(100.0)), (2.0, 4.0));
        // The link gap is not a change the user made: skipped.
        assert_eq!(tl.neighbour(&markers, true).map(|m| m.t_s), Some(5.0));
        tl.jump_to(9.0, window, 100.0);
        assert_eq!(tl.neighbour(&markers, false).map(|m| m.t_s), Some(5.0));
        assert_eq!(tl.neighbour(&markers, true), None);
        // Strictly after and before the cursor, wherever it was put: from 5.5, back is 5.
        tl.seek(5.5, 100.0);
        assert_eq!(tl.view_end_t_s(100.0), 5.5, "a seek shows up to the cursor");
        assert_eq!(tl.neighbour(&markers, false).map(|m| m.t_s), Some(5.0));
        assert_eq!(tl.neighbour(&markers, true).map(|m| m.t_s), Some(9.0));
        // Near the end the plots stop at the data.
        tl.jump_to(9.0, window, 10.0);
        assert_eq!(tl.view_end_t_s(10.0), 10.0);
    }
}
