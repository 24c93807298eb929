//! The lab's line follower (report §4.2 and Listing 15): the 8-photodiode byte becomes a lateral
//! error, a P controller turns it into a yaw command, and the differential-drive kinematics turn
//! that into the two wheel references the PI loops follow.
//!
//! The numbers are the lab's. Two of its branches cannot run, and the code keeps them so that
//! what the robot does is what the lab's build did:
//! - the ×1.5 "aggressive" branch needs `|yaw_error| > 3.0/0.085`, i.e. `|esl| > 3 m`, while
//!   with an 8 mm pitch `|esl|` never exceeds 0.028 m;
//! - the line-loss turn (Listing 19) is off by default (the lab added it for one track only).
//!   Its listing counts ticks with `yaw_error == 0`, which a line centred under the two middle
//!   photodiodes also gives, so a robot running straight and centred for 0.4 s would turn;
//!   here the count is of ticks with no photodiode lit, the loss the report describes. Its
//!   `else if (counter > 65)` reset can never run either (`counter > 40` is tested first).

use protocol::{LineParams, LineSample};

/// Photodiodes on the sensor bar.
pub const SENSORS: u8 = 8;
/// Distance between neighbouring photodiodes.
pub const PITCH_M: f32 = 0.008;
/// The sensor bar's distance ahead of the wheel axle: the lab's `HDISTANCE`.
pub const SENSOR_AHEAD_M: f32 = 0.085;
/// The lab's `MAXSPEED` on its recorded laps: their references sum to 15 rad/s on every
/// sample (report §4.4.2 started from 12 rad/s, "lowered later if needed"; at 12 the simulated
/// lab robot leaves circuits A and B in their first tight corner, its outer wheel at the
/// ceiling).
pub const LAB_BASE_SPEED_RAD_S: f32 = 7.5;
/// The lab's `controller = MAXSPEED · 1.2` (its Lab 4 build: `12 · 1.2` at MAXSPEED 12; the
/// report's listing shows `· 1.3`). At the recorded laps' 7.5 rad/s that is 9; on the simulated
/// circuits A and B it gives laps of 17.8 and 22.5 s at mean wheel speeds of 6.3 and 6.2 rad/s,
/// where the lab timed 19.38 s at 5.87 rad/s and 22.07 s at 6.49 rad/s (its Table 7).
pub const LAB_K: f32 = LAB_BASE_SPEED_RAD_S * 1.2;
/// Where the lab's ×1.5 branch would start (Listing 15, lines 6–10).
pub const AGGRESSIVE_ABOVE: f32 = 3.0 / SENSOR_AHEAD_M;
/// Ticks without a line after which Listing 19 injects its turn.
pub const LOST_TURN_AFTER_TICKS: u32 = 40;
/// The yaw error Listing 19 injects while the line stays lost: 0.01/0.085, "to induce the
/// right turn" (report §5), which is positive here (positive turns right). The listing writes
/// it negative, in the sign its own build gave the sensor; the intent is the report's.
pub const LOST_TURN_YAW_ERROR: f32 = 0.01 / SENSOR_AHEAD_M;

/// The lateral error of the line under the sensor (the lab's `esl`): the mean of
/// `((8 − 1)/2 − n) · pitch` over the lit photodiodes `n`, 0 when none is lit. Positive when the
/// line is to the right of the sensor's centre (bit 0 is the rightmost photodiode).
pub fn esl_m(line: u8) -> f32 {
    let (mut sum, mut lit) = (0.0f32, 0u8);
    for n in 0..SENSORS {
        if (line >> n) & 1 == 1 {
            sum += ((f32::from(SENSORS - 1)) / 2.0 - f32::from(n)) * PITCH_M;
            lit += 1;
        }
    }
    if lit == 0 { 0.0 } else { sum / f32::from(lit) }
}

/// The yaw error as the lab computes it: `esl / 0.085`, ×1.5 beyond ±3/0.085 (never reached).
pub fn yaw_error(line: u8) -> f32 {
    let e = esl_m(line) / SENSOR_AHEAD_M;
    if e.abs() > AGGRESSIVE_ABOVE { e * 1.5 } else { e }
}

/// The two wheel references for a base speed and a yaw command (report eq. 7, as the lab's code
/// writes it): `v = base · r`, `ω_l = (v + yaw · D/2)/r`, `ω_r = (v − yaw · D/2)/r`.
pub fn wheel_references(base_speed_rad_s: f32, yaw_command: f32) -> [f32; 2] {
    let r = protocol::contract::WHEEL_RADIUS_M as f32;
    let half_track = protocol::contract::TRACK_M as f32 / 2.0;
    let v = base_speed_rad_s * r;
    [(v + yaw_command * half_track) / r, (v - yaw_command * half_track) / r]
}

/// What one tick of the follower decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineStep {
    pub yaw_error: f32,
    pub yaw_command: f32,
    /// Wheel references, index 0 = motor 1 (left), before the firmware's ±20 rad/s limit.
    pub reference_rad_s: [f32; 2],
}

/// The follower's state: on or off, its base speed and gain, and the line-loss counter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFollower {
    pub following: bool,
    pub base_speed_rad_s: f32,
    pub k: f32,
    /// Listing 19's turn after [`LOST_TURN_AFTER_TICKS`] without a line (off by default).
    pub lost_turn: bool,
    lost_ticks: u32,
}

impl Default for LineFollower {
    fn default() -> Self {
        LineFollower {
            following: false,
            base_speed_rad_s: LAB_BASE_SPEED_RAD_S,
            k: LAB_K,
            lost_turn: false,
            lost_ticks: 0,
        }
    }
}

impl LineFollower {
    pub fn params(&self) -> LineParams {
        LineParams { following: self.following, base_speed_rad_s: self.base_speed_rad_s, k: self.k }
    }

    /// Starts or stops following with new settings (the caller checked the limits).
    pub fn set(&mut self, following: bool, base_speed_rad_s: f32, k: f32) {
        self.following = following;
        self.base_speed_rad_s = base_speed_rad_s;
        self.k = k;
        self.lost_ticks = 0;
    }

    /// One tick on the sensor byte `line`.
    pub fn step(&mut self, line: u8) -> LineStep {
        let mut e = yaw_error(line);
        if line == 0 {
            self.lost_ticks = self.lost_ticks.saturating_add(1);
        } else {
            self.lost_ticks = 0;
        }
        if self.lost_turn && self.lost_ticks > LOST_TURN_AFTER_TICKS {
            e = LOST_TURN_YAW_ERROR;
        }
        let yaw_command = self.k * e;
        LineStep { yaw_error: e, yaw_command, reference_rad_s: wheel_references(self.base_speed_rad_s, yaw_command) }
    }

    /// The `Line` message of tick `seq`.
    pub fn sample(seq: u32, line: u8, step: &LineStep) -> LineSample {
        LineSample { seq, line, yaw_error: step.yaw_error, yaw_command: step.yaw_command }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn esl_is_the_labs_weighted_mean() {
        assert_eq!(esl_m(0), 0.0);
        // The two centre photodiodes: the line is centred.
        assert!(esl_m(0b0001_1000).abs() < 1e-9);
        // Photodiodes 2 and 3: (1.5 + 0.5)/2 · 8 mm to the right.
        assert!((esl_m(0b0000_1100) - 0.008).abs() < 1e-7);
        // The outermost alone: 3.5 · 8 mm = 28 mm, the most `esl` can ever be.
        assert!((esl_m(0b0000_0001) - 0.028).abs() < 1e-7);
        assert!((esl_m(0b1000_0000) + 0.028).abs() < 1e-7);
        // Every byte: |esl| ≤ 28 mm, so the ×1.5 branch never runs.
        for b in 0..=255u8 {
            assert!(esl_m(b).abs() <= 0.028 + 1e-7);
            assert!((yaw_error(b) - esl_m(b) / SENSOR_AHEAD_M).abs() < 1e-6, "byte {b}");
        }
    }

    #[test]
    fn a_line_to_the_right_turns_right() {
        let mut f = LineFollower { following: true, ..LineFollower::default() };
        let s = f.step(0b0000_0011);
        assert!(s.yaw_command > 0.0);
        let [wl, wr] = s.reference_rad_s;
        assert!(wl > wr, "left wheel faster turns clockwise: {wl} {wr}");
        // The mean of the two references is the base speed whatever the turn.
        assert!(((wl + wr) / 2.0 - LAB_BASE_SPEED_RAD_S).abs() < 1e-4);
        assert!((LAB_BASE_SPEED_RAD_S * 2.0 - 15.0).abs() < 1e-6, "the lab's laps: u1 + u2 = 15");
        // esl = 24 mm: yaw error 0.282, yaw K · 0.282, wheels ±yaw · 0.0825/0.034 apart.
        assert!((wl - wr - 2.0 * LAB_K * (0.024 / 0.085) * 0.0825 / 0.034).abs() < 1e-3);
    }

    #[test]
    fn the_lost_line_turn_only_when_asked_and_only_after_40_ticks() {
        let mut f = LineFollower { following: true, ..LineFollower::default() };
        for _ in 0..100 {
            assert_eq!(f.step(0).yaw_error, 0.0);
        }
        let mut f = LineFollower { following: true, lost_turn: true, ..LineFollower::default() };
        for tick in 1..=100 {
            let e = f.step(0).yaw_error;
            assert_eq!(e, if tick > LOST_TURN_AFTER_TICKS { LOST_TURN_YAW_ERROR } else { 0.0 }, "tick {tick}");
        }
        assert!(f.step(0b0001_1000).yaw_error.abs() < 1e-9, "the line found again resets the count");
    }
}
