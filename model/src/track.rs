//! A line-following track and the robot's body on it: the 2-D ground truth the line sensor
//! reads, for the simulated robot of the lab's Lab 4 and 5.
//!
//! A track is a centreline of straights and arcs from the start line, heading +x; an arc's
//! angle is positive turning right (clockwise, as the lab's circuits run). The line is a stripe
//! of the track's width along it, with optional dashed and missing stretches, and a start line
//! across it at arc length 0 that lights every photodiode. The body integrates the two wheels'
//! true angles (no slip unless asked) and reads the 8-photodiode sensor 85 mm ahead of the axle.

use alloc::string::{String, ToString};
use alloc::vec::Vec;
use core::f64::consts::PI;

pub use crate::robot::{TRACK_WIDTH_M, WHEEL_RADIUS_M};
/// The sensor bar: 8 photodiodes 8 mm apart, 85 mm ahead of the axle (the lab's `HDISTANCE`).
pub const SENSORS: usize = 8;
pub const PITCH_M: f64 = 0.008;
pub const SENSOR_AHEAD_M: f64 = 0.085;
/// The line's width unless the track says otherwise.
pub const LINE_WIDTH_M: f64 = 0.02;
/// The start line: a stripe across the track, this long along it and this wide across.
pub const START_LINE_ALONG_M: f64 = 0.02;
pub const START_LINE_ACROSS_M: f64 = 0.12;
/// The firmware's control period: one body step.
const TICK_S: f64 = 0.01;
/// Centreline points are this far apart.
const STEP_M: f64 = 0.002;

/// How the line looks along one segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Marking {
    Solid,
    /// Dashes `on_m` long with gaps `off_m` long.
    Dashed {
        on_m: f64,
        off_m: f64,
    },
    /// No line at all.
    Missing,
}

/// One piece of the centreline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Piece {
    Straight {
        length_m: f64,
    },
    /// `angle_deg` > 0 turns right (clockwise).
    Arc {
        radius_m: f64,
        angle_deg: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub piece: Piece,
    pub marking: Marking,
}

/// A track file that does not parse: the line, and what is wrong with it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackError {
    pub line: usize,
    pub message: String,
}

impl core::fmt::Display for TrackError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.line == 0 { write!(f, "{}", self.message) } else { write!(f, "line {}: {}", self.line, self.message) }
    }
}

/// A track: its name, segments, line width, and the sampled centreline.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub name: String,
    pub segments: Vec<Segment>,
    pub line_width_m: f64,
    /// Centreline points `(x, y, s)`, `s` the arc length from the start line.
    points: Vec<(f64, f64, f64)>,
    /// Per point, whether the line is painted there.
    painted: Vec<bool>,
    /// Whether the end meets the start (laps are counted only then).
    pub closed: bool,
}

/// The built-in tracks, by name.
pub const BUILT_IN: [&str; 4] = ["oval", "circuit-a", "circuit-b", "oval-dashed"];

impl Track {
    /// A built-in track: `oval` (two 1 m straights, two 0.3 m half circles: 3.88 m),
    /// `circuit-a` (shaped like the lab's circuit A: a long straight, two 90° corners and a
    /// wide half circle, 3.87 m), `circuit-b` (like circuit B: many curves, 4.87 m) and
    /// `oval-dashed` (the oval with a dashed straight and a missing stretch of a curve).
    pub fn built_in(name: &str) -> Option<Track> {
        let text = match name {
            "oval" => OVAL,
            "circuit-a" => CIRCUIT_A,
            "circuit-b" => CIRCUIT_B,
            "oval-dashed" => OVAL_DASHED,
            _ => return None,
        };
        Track::parse(name, text).ok()
    }

    /// Parses the track format: one segment per line, `straight LENGTH_M` or
    /// `arc RADIUS_M ANGLE_DEG` (positive turns right), each optionally followed by
    /// `dashed ON_M OFF_M` or `missing`; `width METRES` sets the line's width; `#` starts a
    /// comment.
    pub fn parse(name: &str, text: &str) -> Result<Track, TrackError> {
        let mut segments = Vec::new();
        let mut width = LINE_WIDTH_M;
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let words: Vec<&str> = raw.split('#').next().unwrap_or("").split_whitespace().collect();
            let err = |message: String| TrackError { line, message };
            let num = |k: usize, what: &str| -> Result<f64, TrackError> {
                let w = words.get(k).ok_or_else(|| err(alloc::format!("{} needs {what}", words[0])))?;
                let v: f64 = w.parse().map_err(|_| err(alloc::format!("{what} `{w}` is not a number")))?;
                if v.is_finite() { Ok(v) } else { Err(err(alloc::format!("{what} `{w}` is not finite"))) }
            };
            let Some(&head) = words.first() else { continue };
            let (piece, rest) = match head {
                "width" => {
                    width = num(1, "a width in metres")?;
                    if !(0.001..=0.1).contains(&width) {
                        return Err(err(String::from("a line width between 0.001 and 0.1 m")));
                    }
                    continue;
                }
                "straight" => {
                    let length_m = num(1, "a length in metres")?;
                    if !(0.0..=100.0).contains(&length_m) || length_m == 0.0 {
                        return Err(err(String::from("a straight's length must be above 0 and at most 100 m")));
                    }
                    (Piece::Straight { length_m }, 2)
                }
                "arc" => {
                    let radius_m = num(1, "a radius in metres")?;
                    let angle_deg = num(2, "an angle in degrees")?;
                    if !(0.02..=100.0).contains(&radius_m) {
                        return Err(err(String::from("an arc's radius must be between 0.02 and 100 m")));
                    }
                    if angle_deg == 0.0 || angle_deg.abs() > 3600.0 {
                        return Err(err(String::from("an arc's angle must be non-zero and at most 3600°")));
                    }
                    (Piece::Arc { radius_m, angle_deg }, 3)
                }
                other => {
                    return Err(err(alloc::format!("`{other}` is not a segment: use straight, arc or width")));
                }
            };
            let marking = match words.get(rest).copied() {
                None => Marking::Solid,
                Some("missing") => Marking::Missing,
                Some("dashed") => {
                    let on_m = num(rest + 1, "a dash length in metres")?;
                    let off_m = num(rest + 2, "a gap length in metres")?;
                    if on_m <= 0.0 || off_m <= 0.0 {
                        return Err(err(String::from("dashes and gaps must be longer than 0")));
                    }
                    Marking::Dashed { on_m, off_m }
                }
                Some(other) => {
                    return Err(err(alloc::format!("`{other}` is not a marking: use dashed ON OFF or missing")));
                }
            };
            segments.push(Segment { piece, marking });
        }
        if segments.is_empty() {
            return Err(TrackError { line: 0, message: String::from("a track needs at least one segment") });
        }
        Ok(Track::from_segments(name, segments, width))
    }

    /// Samples the centreline of `segments`.
    pub fn from_segments(name: &str, segments: Vec<Segment>, line_width_m: f64) -> Track {
        let (mut x, mut y, mut heading, mut s) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut points = alloc::vec![(0.0, 0.0, 0.0)];
        let mut painted = alloc::vec![true];
        for seg in &segments {
            let length = match seg.piece {
                Piece::Straight { length_m } => length_m,
                Piece::Arc { radius_m, angle_deg } => radius_m * libm::fabs(angle_deg) * PI / 180.0,
            };
            let n = libm::ceil(length / STEP_M).max(1.0) as usize;
            let ds = length / n as f64;
            let turn = match seg.piece {
                Piece::Straight { .. } => 0.0,
                // Right turns are clockwise: the heading falls.
                Piece::Arc { radius_m, angle_deg } => -libm::copysign(1.0, angle_deg) / radius_m,
            };
            let start_s = s;
            for _ in 0..n {
                // Exact on arcs: advance along the chord of each small step.
                let dh = turn * ds;
                let mid = heading + dh / 2.0;
                let chord = if dh == 0.0 { ds } else { 2.0 * libm::sin(dh / 2.0) / turn };
                x += chord * libm::cos(mid);
                y += chord * libm::sin(mid);
                heading += dh;
                s += ds;
                points.push((x, y, s));
                painted.push(match seg.marking {
                    Marking::Solid => true,
                    Marking::Missing => false,
                    Marking::Dashed { on_m, off_m } => libm::fmod(s - start_s, on_m + off_m) < on_m,
                });
            }
        }
        let closed = libm::hypot(x, y) < 0.01 && libm::fabs(libm::remainder(heading, 2.0 * PI)) < 0.01;
        Track { name: name.to_string(), segments, line_width_m, points, painted, closed }
    }

    /// The track in the file format [`Track::parse`] reads: a recording keeps it so that a
    /// replay can draw it.
    pub fn to_text(&self) -> String {
        let mut out = alloc::format!("width {}\n", self.line_width_m);
        for seg in &self.segments {
            match seg.piece {
                Piece::Straight { length_m } => out.push_str(&alloc::format!("straight {length_m}")),
                Piece::Arc { radius_m, angle_deg } => out.push_str(&alloc::format!("arc {radius_m} {angle_deg}")),
            }
            match seg.marking {
                Marking::Solid => {}
                Marking::Missing => out.push_str(" missing"),
                Marking::Dashed { on_m, off_m } => out.push_str(&alloc::format!(" dashed {on_m} {off_m}")),
            }
            out.push('\n');
        }
        out
    }

    /// The centreline's length.
    pub fn length_m(&self) -> f64 {
        self.points.last().map_or(0.0, |p| p.2)
    }

    /// Centreline points `(x, y)`, for drawing.
    pub fn centreline(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.points.iter().map(|p| (p.0, p.1))
    }

    /// The pose `(x, y, heading)` at arc length `s` (wrapped on a closed track).
    pub fn pose_at(&self, s: f64) -> (f64, f64, f64) {
        let len = self.length_m();
        let s = if self.closed && len > 0.0 { libm::fmod(libm::fmod(s, len) + len, len) } else { s.clamp(0.0, len) };
        let i = self.points.partition_point(|p| p.2 < s).clamp(1, self.points.len() - 1);
        let (a, b) = (self.points[i - 1], self.points[i]);
        let heading = libm::atan2(b.1 - a.1, b.0 - a.0);
        let f = if b.2 > a.2 { (s - a.2) / (b.2 - a.2) } else { 0.0 };
        (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1), heading)
    }

    /// The nearest centreline point to `(x, y)`: its index and distance. `hint` (the last
    /// answer) keeps the search local; far from it the whole track is searched.
    fn nearest(&self, x: f64, y: f64, hint: Option<usize>) -> (usize, f64) {
        let d = |i: usize| libm::hypot(self.points[i].0 - x, self.points[i].1 - y);
        let best_in = |range: core::ops::Range<usize>| {
            range.fold((0usize, f64::INFINITY), |(bi, bd), i| {
                let di = d(i);
                if di < bd { (i, di) } else { (bi, bd) }
            })
        };
        if let Some(h) = hint {
            let n = self.points.len();
            let window = 200usize;
            let lo = h.saturating_sub(window);
            let hi = (h + window).min(n);
            let (i, dist) = best_in(lo..hi);
            // At the window's edge the nearest may lie beyond it (or across a closed track's seam).
            if dist < 0.05 && i > lo && i + 1 < hi {
                return (i, dist);
            }
        }
        best_in(0..self.points.len())
    }

    /// Whether a photodiode at `(x, y)` sees the line: on the painted stripe, or on the start line.
    pub fn sees_line(&self, x: f64, y: f64, hint: Option<usize>) -> (bool, usize) {
        let (i, dist) = self.nearest(x, y, hint);
        let on_stripe = dist <= self.line_width_m / 2.0 && self.painted[i];
        (on_stripe || self.on_start_line(x, y), i)
    }

    fn on_start_line(&self, x: f64, y: f64) -> bool {
        // The start line lies across the track at s = 0, which heads along +x from the origin.
        libm::fabs(x) <= START_LINE_ALONG_M / 2.0 && libm::fabs(y) <= START_LINE_ACROSS_M / 2.0
    }
}

/// The robot's body on a track: its pose from the wheels' true angles, the sensor it reads, and
/// the laps it completes (ground truth for tests).
#[derive(Debug, Clone, PartialEq)]
pub struct TrackRobot {
    pub track: Track,
    /// Axle centre and heading (radians, counter-clockwise from +x).
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
    /// Distance the axle centre travelled.
    pub distance_m: f64,
    /// Each wheel's contact slips by this share of its turn (0 = pure rolling).
    pub slip: f64,
    /// Where the wheels touch the ground, apart: the nominal track unless a test widens it
    /// (tyres scrubbing in turns act so), which odometry with the nominal one cannot know.
    pub track_width_m: f64,
    /// When the sensor bar's centre crossed the start line's centre, each after half a lap or
    /// more of driving: where a lap starts and the last one ends (the first starts lap 1). In
    /// the samples' time: the first step is the firmware's tick 0 at 0 s, and a crossing between
    /// two steps is interpolated between their times.
    pub crossings_s: Vec<f64>,
    last_angle_rad: Option<[f64; 2]>,
    tick: u64,
    hint: Option<usize>,
    axle_hint: Option<usize>,
    distance_at_crossing: f64,
    on_start: bool,
    last_sensor_x_m: Option<f64>,
}

impl TrackRobot {
    /// The robot `before_m` behind the start line, on the centreline, heading along it.
    pub fn new(track: Track, before_m: f64) -> TrackRobot {
        let (x, y, h) = track.pose_at(-before_m);
        TrackRobot {
            track,
            x_m: x,
            y_m: y,
            heading_rad: h,
            distance_m: 0.0,
            slip: 0.0,
            track_width_m: TRACK_WIDTH_M,
            crossings_s: Vec::new(),
            last_sensor_x_m: None,
            last_angle_rad: None,
            tick: 0,
            hint: None,
            axle_hint: None,
            distance_at_crossing: 0.0,
            on_start: false,
        }
    }

    /// Moves the body by the wheels' true angles since the last call (left, right), then reads
    /// the sensor: bit n is photodiode n, bit 0 the rightmost.
    pub fn step(&mut self, wheel_angle_rad: [f64; 2]) -> u8 {
        let last = self.last_angle_rad.replace(wheel_angle_rad).unwrap_or(wheel_angle_rad);
        let roll = 1.0 - self.slip;
        let dl = (wheel_angle_rad[0] - last[0]) * WHEEL_RADIUS_M * roll;
        let dr = (wheel_angle_rad[1] - last[1]) * WHEEL_RADIUS_M * roll;
        let ds = (dl + dr) / 2.0;
        let dh = (dr - dl) / self.track_width_m;
        let mid = self.heading_rad + dh / 2.0;
        self.x_m += ds * libm::cos(mid);
        self.y_m += ds * libm::sin(mid);
        self.heading_rad += dh;
        self.distance_m += libm::fabs(ds);
        self.tick += 1;
        self.count_lap();
        self.read_sensor()
    }

    /// The 8 photodiodes at the current pose.
    pub fn read_sensor(&mut self) -> u8 {
        let (sin_h, cos_h) = libm::sincos(self.heading_rad);
        let cx = self.x_m + SENSOR_AHEAD_M * cos_h;
        let cy = self.y_m + SENSOR_AHEAD_M * sin_h;
        // The robot's right, seen from above: heading turned clockwise by 90°.
        let (rx, ry) = (sin_h, -cos_h);
        let mut byte = 0u8;
        for n in 0..SENSORS {
            let offset = ((SENSORS - 1) as f64 / 2.0 - n as f64) * PITCH_M;
            let (lit, i) = self.track.sees_line(cx + offset * rx, cy + offset * ry, self.hint);
            self.hint = Some(i);
            if lit {
                byte |= 1 << n;
            }
        }
        byte
    }

    /// The arc length of the nearest centreline point to the axle.
    pub fn track_position_m(&mut self) -> f64 {
        let (i, _) = self.track.nearest(self.x_m, self.y_m, self.axle_hint);
        self.axle_hint = Some(i);
        self.track.points[i].2
    }

    /// Distance of the axle centre from the centreline.
    pub fn off_line_m(&self) -> f64 {
        self.track.nearest(self.x_m, self.y_m, self.axle_hint).1
    }

    fn count_lap(&mut self) {
        let len = self.track.length_m();
        if !self.track.closed {
            return;
        }
        let (sin_h, cos_h) = libm::sincos(self.heading_rad);
        let (cx, cy) = (self.x_m + SENSOR_AHEAD_M * cos_h, self.y_m + SENSOR_AHEAD_M * sin_h);
        // Past the start line's centre (x = 0) within its width across, coming from before it.
        let past = (0.0..START_LINE_ALONG_M).contains(&cx) && libm::fabs(cy) <= START_LINE_ACROSS_M / 2.0;
        let since = self.distance_m - self.distance_at_crossing;
        if past && !self.on_start && (self.crossings_s.is_empty() || since > 0.5 * len) {
            // Where between the last tick and this one the centre passed x = 0.
            let frac = match self.last_sensor_x_m {
                Some(x0) if cx > x0 && x0 < 0.0 => (-x0 / (cx - x0)).clamp(0.0, 1.0),
                _ => 1.0,
            };
            self.crossings_s.push((self.tick as f64 - 2.0 + frac) * TICK_S);
            self.distance_at_crossing = self.distance_m;
        }
        self.on_start = past;
        self.last_sensor_x_m = Some(cx);
    }
}

/// Every built-in track starts halfway along a straight, as a start line is laid: a robot
/// meets it running straight, not still turning out of a curve.
const OVAL: &str = "straight 0.5\narc 0.3 180\nstraight 1.0\narc 0.3 180\nstraight 0.5\n";

/// The lab's circuit A, clockwise: a long straight, a 90° corner, a short straight, a second
/// 90° corner, the straight back, and a wide half circle (2R = 0.2 + 2 · 0.2).
const CIRCUIT_A: &str = "\
# like the lab's circuit A (3.87 m): long straight, two 90° corners, wide half circle
straight 0.525
arc 0.2 90
straight 0.2
arc 0.2 90
straight 1.05
arc 0.30 180
straight 0.525
";

/// Like the lab's circuit B: four sides of a chicane and a corner each (4.87 m).
const CIRCUIT_B: &str = "\
# like the lab's circuit B (4.87 m): many curves, four sides alike
straight 0.17125
arc 0.22 30
arc 0.22 -60
arc 0.22 30
straight 0.1
arc 0.2 90
straight 0.3425
arc 0.22 30
arc 0.22 -60
arc 0.22 30
straight 0.1
arc 0.2 90
straight 0.3425
arc 0.22 30
arc 0.22 -60
arc 0.22 30
straight 0.1
arc 0.2 90
straight 0.3425
arc 0.22 30
arc 0.22 -60
arc 0.22 30
straight 0.1
arc 0.2 90
straight 0.17125
";

/// The oval with a dashed straight and a gap in the line at the start of a curve (the lab's
/// Lab 5 stretches).
const OVAL_DASHED: &str = "\
straight 0.2
straight 0.6 dashed 0.05 0.03
arc 0.3 20 missing
arc 0.3 160
straight 1.0
arc 0.3 180
straight 0.2
";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_tracks_close_with_their_lengths() {
        for (name, len) in [("oval", 3.885), ("circuit-a", 3.87), ("circuit-b", 4.87), ("oval-dashed", 3.885)] {
            let t = Track::built_in(name).unwrap();
            assert!(t.closed, "{name} does not close");
            assert!((t.length_m() - len).abs() < 0.01, "{name}: {}", t.length_m());
        }
        assert!(Track::built_in("nope").is_none());
    }

    #[test]
    fn a_track_reads_back_from_its_text() {
        for name in BUILT_IN {
            let t = Track::built_in(name).unwrap();
            assert_eq!(Track::parse(name, &t.to_text()).unwrap(), t, "{name}");
        }
    }

    #[test]
    fn a_bad_track_file_says_where() {
        let e = Track::parse("x", "straight 1\narc 0.3\n").unwrap_err();
        assert_eq!(e.to_string(), "line 2: arc needs an angle in degrees");
        let e = Track::parse("x", "straight 1 dotted\n").unwrap_err();
        assert!(e.to_string().contains("not a marking"), "{e}");
        assert!(Track::parse("x", "# nothing\n").is_err());
        assert!(Track::parse("x", "straight NaN\n").is_err());
        assert!(Track::parse("x", "arc 0.001 90\n").is_err());
        assert!(!Track::parse("x", "straight 1\n").unwrap().closed);
    }

    #[test]
    fn the_sensor_reads_the_line_under_it() {
        let t = Track::built_in("oval").unwrap();
        let mut r = TrackRobot::new(t, 0.5);
        (r.x_m, r.y_m, r.heading_rad) = r.track.pose_at(0.3);
        // Centred: the 2 cm line covers the two middle photodiodes (±4 mm) and the next ones
        // (±12 mm) not.
        assert_eq!(r.read_sensor(), 0b0001_1000);
        // 8 mm to the left of the line: the line lies to the robot's right, bits 2 and 3 lit.
        let (s, c) = libm::sincos(r.heading_rad);
        r.x_m -= 0.008 * s;
        r.y_m += 0.008 * c;
        assert_eq!(r.read_sensor(), 0b0000_1100);
        // On the start line every photodiode is lit.
        (r.x_m, r.y_m, r.heading_rad) = (-SENSOR_AHEAD_M, 0.0, 0.0);
        assert_eq!(r.read_sensor(), 0xff);
    }

    #[test]
    fn driving_the_centreline_counts_a_lap_per_length() {
        let t = Track::built_in("circuit-a").unwrap();
        let len = t.length_m();
        let mut r = TrackRobot::new(t, 0.1);
        // Drive along the centreline pose by pose: set the pose and count.
        let mut s = -0.1 - SENSOR_AHEAD_M;
        let mut ticks = 0;
        while s < 2.0 * len + 0.05 {
            s += 0.004;
            ticks += 1;
            let (x, y, h) = r.track.pose_at(s);
            r.x_m = x;
            r.y_m = y;
            r.heading_rad = h;
            r.tick = ticks;
            r.distance_m += 0.004;
            r.count_lap();
        }
        assert_eq!(r.crossings_s.len(), 3, "{:?}", r.crossings_s);
        // 0.004 m a tick of 10 ms: a lap of `len` takes len / 0.4 s.
        let lap_s = r.crossings_s[1] - r.crossings_s[0];
        assert!((lap_s - len / 0.4).abs() < 0.011, "{lap_s} s");
    }
}
