//! Identification experiments as schedules: what to send, when. Pure functions of the plan's
//! settings, so the preview the user sees before Start is exactly what will run.
//!
//! Open-loop plans drive the motor with `SetVoltage` (protocol v2); `step-response` drives the
//! PI with references, as the lab's PI tests did. A signal that moves continuously (ramp,
//! chirp) is sent as a new level every [`UPDATE_S`]: each command waits for its `Ack`, so the
//! link cannot take one per 10 ms tick on a 115200-baud line.

use std::fmt;
use std::str::FromStr;

use protocol::MAX_VOLTAGE_V;

/// How often a moving signal gets a new level.
pub const UPDATE_S: f64 = 0.05;
/// Staircase: increment, how long each level is held at most (it moves on once the speed is
/// steady, but not before the minimum), and the rest at 0 V between levels.
pub const STAIR_STEP_V: f64 = 0.25;
pub const STAIR_HOLD_S: f64 = 3.0;
pub const STAIR_MIN_HOLD_S: f64 = 1.5;
pub const STAIR_REST_S: f64 = 1.0;
/// Ramp: 0 → 3 V → 0 in each direction, slowly enough that every voltage is held (≤ 0.25 V
/// a tick): the breakaway voltage shows where the wheel starts and stops.
pub const RAMP_TOP_V: f64 = 3.0;
pub const RAMP_RATE_V_S: f64 = 0.3;
/// PRBS: bit length, bits per direction.
pub const PRBS_BIT_S: f64 = 0.2;
pub const PRBS_BITS: usize = 80;
/// Chirp: sweep range and length per direction.
pub const CHIRP_HZ: (f64, f64) = (0.1, 5.0);
pub const CHIRP_S: f64 = 30.0;
/// Frequency response at two amplitudes: the working point and the two swings, as shares of
/// the maximum voltage (at 6 V: ±0.9 V and ±2.7 V about 3 V). The small swing stays on the
/// straight part of the lab motors' static curve; the large one dips into the dead zone and
/// reaches the ceiling, so the gain measured there is lower — the describing function's view.
pub const PAIR_CENTRE: f64 = 0.5;
pub const PAIR_AMPLITUDES: [f64; 2] = [0.15, 0.45];
/// Step response: each reference held this long.
pub const STEP_HOLD_S: f64 = 3.0;

/// The plans `groundstation experiment --plan` knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlanKind {
    Staircase,
    Ramp,
    Prbs,
    Chirp,
    StepResponse,
    Lab,
    /// The PRBS at a small and a large amplitude about one working point.
    FrfPair,
}

impl PlanKind {
    pub const ALL: [PlanKind; 7] = [
        PlanKind::Staircase,
        PlanKind::Ramp,
        PlanKind::Prbs,
        PlanKind::Chirp,
        PlanKind::StepResponse,
        PlanKind::Lab,
        PlanKind::FrfPair,
    ];

    pub fn name(self) -> &'static str {
        match self {
            PlanKind::Staircase => "staircase",
            PlanKind::Ramp => "ramp",
            PlanKind::Prbs => "prbs",
            PlanKind::Chirp => "chirp",
            PlanKind::StepResponse => "step-response",
            PlanKind::Lab => "lab",
            PlanKind::FrfPair => "frf-pair",
        }
    }

    /// What the plan is for, in a sentence.
    pub fn purpose(self) -> &'static str {
        match self {
            PlanKind::Staircase => "the lab's open-loop steps in one run: the speed each voltage settles at, both ways",
            PlanKind::Ramp => "a slow voltage ramp through 0-3 V both ways: where the wheel starts and stops",
            PlanKind::Prbs => "a pseudo-random binary sequence around a working point: the dynamics",
            PlanKind::Chirp => "a sine sweep from 0.1 to 5 Hz around a working point: the frequency response",
            PlanKind::StepResponse => "closed-loop reference steps, like the lab's PI tests",
            PlanKind::Lab => "staircase, ramp and prbs, one after another",
            PlanKind::FrfPair => {
                "a prbs at a small and at a large amplitude about one working point: how the gain depends on the \
                 amplitude (a dead zone, a ceiling)"
            }
        }
    }
}

impl fmt::Display for PlanKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The word typed is not a plan.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("“{0}” is not a plan: use staircase, ramp, prbs, chirp, step-response or lab")]
pub struct UnknownPlan(pub String);

impl FromStr for PlanKind {
    type Err = UnknownPlan;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim();
        PlanKind::ALL.into_iter().find(|p| p.name().eq_ignore_ascii_case(t)).ok_or_else(|| UnknownPlan(t.to_owned()))
    }
}

/// What one point of a schedule sets, on the experiment's motor(s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Action {
    /// Open loop at this voltage.
    Voltage(f32),
    /// Closed loop at this reference.
    Reference(f32),
}

/// One change: at `t_s` from the start, `action`, during phase `phase` (an index into
/// [`Plan::phases`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    pub t_s: f64,
    pub phase: usize,
    pub action: Action,
    /// Held until the speed is steady, but at least this long (and at most until the next
    /// setpoint): the runner then moves the rest of the plan earlier.
    pub until_steady_s: Option<f64>,
}

/// A plan laid out in time.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub kind: PlanKind,
    pub max_voltage_v: f64,
    /// Phase names and their start times, in order.
    pub phases: Vec<(String, f64)>,
    pub setpoints: Vec<Setpoint>,
    /// The plan ends here (the last level is held until then, then 0 V / the old references).
    pub duration_s: f64,
}

impl Plan {
    /// Lays out `kind` up to `max_voltage_v` (clamped to the driver's ±6 V; it must be > 0).
    pub fn new(kind: PlanKind, max_voltage_v: f64) -> Plan {
        let max = max_voltage_v.clamp(0.25, f64::from(MAX_VOLTAGE_V));
        let mut b =
            Builder { plan: Plan { kind, max_voltage_v: max, phases: vec![], setpoints: vec![], duration_s: 0.0 } };
        match kind {
            PlanKind::Staircase => b.staircase(max),
            PlanKind::Ramp => b.ramp(max),
            PlanKind::Prbs => b.prbs(max),
            PlanKind::Chirp => b.chirp(max),
            PlanKind::StepResponse => b.step_response(),
            PlanKind::Lab => {
                b.staircase(max);
                b.ramp(max);
                b.prbs(max);
            }
            PlanKind::FrfPair => b.frf_pair(max),
        }
        b.plan
    }

    /// One closed-loop reference step, as `tune --verify` runs it: `rest_s` at `from`, `hold_s`
    /// at `to`, then `rest_s` back at `from`.
    pub fn step(from_rad_s: f64, to_rad_s: f64, rest_s: f64, hold_s: f64) -> Plan {
        let mut b = Builder {
            plan: Plan {
                kind: PlanKind::StepResponse,
                max_voltage_v: f64::from(MAX_VOLTAGE_V),
                phases: vec![],
                setpoints: vec![],
                duration_s: 0.0,
            },
        };
        let p = b.phase(format!("step {from_rad_s} to {to_rad_s} rad/s"));
        b.hold(p, Action::Reference(from_rad_s as f32), rest_s);
        b.hold(p, Action::Reference(to_rad_s as f32), hold_s);
        b.hold(p, Action::Reference(from_rad_s as f32), rest_s);
        b.plan
    }

    /// Whether the plan drives the motor open loop (and so needs protocol v2 and the watchdog).
    pub fn open_loop(&self) -> bool {
        self.setpoints.iter().any(|s| matches!(s.action, Action::Voltage(_)))
    }

    /// The level in force at `t_s` (the last setpoint at or before it).
    pub fn at(&self, t_s: f64) -> Option<Setpoint> {
        let i = self.setpoints.partition_point(|s| s.t_s <= t_s);
        i.checked_sub(1).map(|i| self.setpoints[i])
    }

    /// The phase running at `t_s`.
    pub fn phase_at(&self, t_s: f64) -> &str {
        let i = self.phases.partition_point(|(_, t)| *t <= t_s);
        i.checked_sub(1).map_or("", |i| self.phases[i].0.as_str())
    }
}

struct Builder {
    plan: Plan,
}

impl Builder {
    fn phase(&mut self, name: String) -> usize {
        self.plan.phases.push((name, self.plan.duration_s));
        self.plan.phases.len() - 1
    }

    /// `action` from `at_s` after the current end; the end moves to `at_s + hold_s`.
    fn hold(&mut self, phase: usize, action: Action, hold_s: f64) {
        self.plan.setpoints.push(Setpoint { t_s: self.plan.duration_s, phase, action, until_steady_s: None });
        self.plan.duration_s += hold_s;
    }

    /// As [`Self::hold`], ending early once the speed is steady (after `min_s`).
    fn hold_until_steady(&mut self, phase: usize, action: Action, min_s: f64, max_s: f64) {
        self.hold(phase, action, max_s);
        if let Some(s) = self.plan.setpoints.last_mut() {
            s.until_steady_s = Some(min_s);
        }
    }

    fn volts(v: f64) -> Action {
        Action::Voltage(v as f32)
    }

    fn staircase(&mut self, max: f64) {
        let levels = (max / STAIR_STEP_V + 1e-9).floor() as usize;
        for sign in [1.0, -1.0] {
            let p = self.phase(format!("staircase {}", if sign > 0.0 { "forward" } else { "reverse" }));
            for k in 1..=levels {
                let v = Self::volts(sign * k as f64 * STAIR_STEP_V);
                self.hold_until_steady(p, v, STAIR_MIN_HOLD_S, STAIR_HOLD_S);
                self.hold(p, Self::volts(0.0), STAIR_REST_S);
            }
        }
    }

    fn ramp(&mut self, max: f64) {
        let top = RAMP_TOP_V.min(max);
        let n = (top / RAMP_RATE_V_S / UPDATE_S).round() as usize;
        for sign in [1.0, -1.0] {
            let p = self.phase(format!("ramp {}", if sign > 0.0 { "forward" } else { "reverse" }));
            for k in (0..=n).chain((0..n).rev()) {
                self.hold(p, Self::volts(sign * top * k as f64 / n as f64), UPDATE_S);
            }
            self.hold(p, Self::volts(0.0), STAIR_REST_S);
        }
    }

    /// Around the middle of the range (where the motor moves): ±a quarter of the maximum, bits
    /// from a 7-bit maximal-length LFSR (period 127, so 80 bits never repeat).
    fn prbs(&mut self, max: f64) {
        let (centre, amp) = (0.6 * max, 0.25 * max);
        for sign in [1.0, -1.0] {
            let p = self.phase(format!("prbs {}", if sign > 0.0 { "forward" } else { "reverse" }));
            let mut lfsr: u8 = 0x5a;
            self.hold(p, Self::volts(sign * centre), 1.0);
            for _ in 0..PRBS_BITS {
                let bit = (lfsr ^ (lfsr >> 1)) & 1;
                lfsr = (lfsr >> 1) | (bit << 6);
                let level = centre + if lfsr & 1 == 1 { amp } else { -amp };
                self.hold(p, Self::volts(sign * level), PRBS_BIT_S);
            }
            self.hold(p, Self::volts(0.0), STAIR_REST_S);
        }
    }

    /// The PRBS forward at each of [`PAIR_AMPLITUDES`] about [`PAIR_CENTRE`], the same bits,
    /// a phase each: `frf-pair small` and `frf-pair large`.
    fn frf_pair(&mut self, max: f64) {
        let centre = PAIR_CENTRE * max;
        for (name, share) in ["small", "large"].into_iter().zip(PAIR_AMPLITUDES) {
            let p = self.phase(format!("frf-pair {name}"));
            let amp = share * max;
            let mut lfsr: u8 = 0x5a;
            self.hold(p, Self::volts(centre), 1.0);
            for _ in 0..PRBS_BITS {
                let bit = (lfsr ^ (lfsr >> 1)) & 1;
                lfsr = (lfsr >> 1) | (bit << 6);
                self.hold(p, Self::volts(centre + if lfsr & 1 == 1 { amp } else { -amp }), PRBS_BIT_S);
            }
            self.hold(p, Self::volts(0.0), STAIR_REST_S);
        }
    }

    /// An exponential sweep `f(t) = f0·(f1/f0)^(t/T)` around the PRBS's working point.
    fn chirp(&mut self, max: f64) {
        let (centre, amp) = (0.6 * max, 0.25 * max);
        let (f0, f1) = CHIRP_HZ;
        let k = (f1 / f0).ln() / CHIRP_S;
        for sign in [1.0, -1.0] {
            let p = self.phase(format!("chirp {}", if sign > 0.0 { "forward" } else { "reverse" }));
            self.hold(p, Self::volts(sign * centre), 1.0);
            let n = (CHIRP_S / UPDATE_S).round() as usize;
            for i in 0..n {
                let t = i as f64 * UPDATE_S;
                // Phase of the exponential sweep: 2π·f0·(e^{kt} − 1)/k.
                let phase = std::f64::consts::TAU * f0 * ((k * t).exp() - 1.0) / k;
                self.hold(p, Self::volts(sign * (centre + amp * phase.sin())), UPDATE_S);
            }
            self.hold(p, Self::volts(0.0), STAIR_REST_S);
        }
    }

    /// 0 → 4 → 8 → 0 → −8 → 0 rad/s, each held [`STEP_HOLD_S`].
    fn step_response(&mut self) {
        let p = self.phase("step response".to_owned());
        for r in [0.0, 4.0, 8.0, 0.0, -8.0, 0.0] {
            self.hold(p, Action::Reference(r), STEP_HOLD_S);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn volts(p: &Plan) -> Vec<f64> {
        p.setpoints
            .iter()
            .filter_map(|s| match s.action {
                Action::Voltage(v) => Some(f64::from(v)),
                Action::Reference(_) => None,
            })
            .collect()
    }

    #[test]
    fn staircase_is_the_lab_steps_both_ways_with_rests() {
        let p = Plan::new(PlanKind::Staircase, 6.0);
        let v = volts(&p);
        let levels: Vec<f64> = v.iter().copied().filter(|v| *v != 0.0).collect();
        assert_eq!(levels.len(), 48, "24 levels of 0.25 V each way");
        assert_eq!(levels[0], 0.25);
        assert_eq!(levels[23], 6.0);
        assert_eq!(levels[24], -0.25);
        assert_eq!(levels[47], -6.0);
        // Every level is followed by a rest at 0 V.
        assert!(v.chunks(2).all(|c| c[0] != 0.0 && c[1] == 0.0));
        assert!((p.duration_s - 48.0 * (STAIR_HOLD_S + STAIR_REST_S)).abs() < 1e-9);
        assert!(p.open_loop());
        // Each level may end early once steady, never before 1.5 s; rests are fixed.
        assert!(
            p.setpoints
                .iter()
                .all(|s| s.until_steady_s.is_some() == matches!(s.action, Action::Voltage(v) if v != 0.0))
        );
        // The lab's motor-1 voltages are all on the staircase.
        for lab in [2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5] {
            assert!(levels.contains(&lab), "{lab}");
        }
    }

    #[test]
    fn a_lower_maximum_stops_the_staircase_there_and_never_exceeds_it() {
        let p = Plan::new(PlanKind::Staircase, 3.5);
        assert_eq!(volts(&p).iter().copied().fold(0.0, f64::max), 3.5);
        for kind in PlanKind::ALL {
            let p = Plan::new(kind, 4.0);
            assert!(volts(&p).iter().all(|v| v.abs() <= 4.0 + 1e-6), "{kind}");
            let p = Plan::new(kind, 60.0);
            assert!(volts(&p).iter().all(|v| v.abs() <= 6.0 + 1e-6), "{kind}: clamped to the driver");
        }
    }

    #[test]
    fn ramp_moves_slowly_enough_to_count_as_held_both_ways() {
        let p = Plan::new(PlanKind::Ramp, 6.0);
        let v = volts(&p);
        assert_eq!(v.iter().copied().fold(0.0, f64::max), 3.0);
        assert_eq!(v.iter().copied().fold(0.0, f64::min), -3.0);
        // Per 10 ms tick the voltage changes by rate·0.01 s, well under the 0.25 V "held" bound.
        assert!(v.windows(2).all(|w| (w[1] - w[0]).abs() <= RAMP_RATE_V_S * UPDATE_S + 1e-6));
        assert!((p.duration_s - 2.0 * (2.0 * 3.0 / RAMP_RATE_V_S + UPDATE_S + STAIR_REST_S)).abs() < 1e-6);
    }

    #[test]
    fn prbs_switches_between_two_levels_around_the_working_point_both_ways() {
        let p = Plan::new(PlanKind::Prbs, 6.0);
        let v = volts(&p);
        let fwd: Vec<f64> = v.iter().copied().filter(|v| *v > 0.0).collect();
        let mut levels: Vec<f64> = fwd.clone();
        levels.sort_by(f64::total_cmp);
        levels.dedup();
        assert_eq!(levels, [2.1_f64, 3.6, 5.1].map(|x| f64::from(x as f32)));
        assert!(v.iter().any(|x| *x < -5.0));
        let highs = fwd.iter().filter(|x| **x > 4.0).count();
        assert!((30..=50).contains(&highs), "balanced: {highs} of {PRBS_BITS}");
    }

    #[test]
    fn chirp_sweeps_to_5_hz_and_step_response_is_closed_loop() {
        let p = Plan::new(PlanKind::Chirp, 6.0);
        assert!((p.duration_s - 2.0 * (1.0 + CHIRP_S + STAIR_REST_S)).abs() < 1e-6);
        let v = volts(&p);
        assert!(v.iter().copied().fold(0.0, f64::max) > 5.0 && v.iter().copied().fold(0.0, f64::min) < -5.0);
        let s = Plan::new(PlanKind::StepResponse, 6.0);
        assert!(!s.open_loop());
        assert_eq!(s.setpoints.len(), 6);
        assert_eq!(s.at(4.0).map(|s| s.action), Some(Action::Reference(4.0)));
        assert_eq!(s.duration_s, 18.0);
    }

    #[test]
    fn frf_pair_runs_the_same_prbs_at_two_amplitudes_about_one_point() {
        let p = Plan::new(PlanKind::FrfPair, 6.0);
        let names: Vec<&str> = p.phases.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["frf-pair small", "frf-pair large"]);
        let levels = |phase: usize| {
            let mut v: Vec<f64> = p
                .setpoints
                .iter()
                .filter(|s| s.phase == phase)
                .filter_map(|s| match s.action {
                    Action::Voltage(v) => Some(f64::from(v)),
                    Action::Reference(_) => None,
                })
                .collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        assert_eq!(levels(0), [0.0, 2.1, 3.0, 3.9].map(|x: f64| f64::from(x as f32)));
        assert_eq!(levels(1), [0.0, 0.3, 3.0, 5.7].map(|x: f64| f64::from(x as f32)));
        assert!((p.duration_s - 2.0 * (1.0 + PRBS_BITS as f64 * PRBS_BIT_S + STAIR_REST_S)).abs() < 1e-6);
    }

    #[test]
    fn lab_runs_its_three_parts_within_five_minutes() {
        let p = Plan::new(PlanKind::Lab, 6.0);
        let names: Vec<&str> = p.phases.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            ["staircase forward", "staircase reverse", "ramp forward", "ramp reverse", "prbs forward", "prbs reverse"]
        );
        assert!(p.duration_s <= 300.0, "{}", p.duration_s);
        assert_eq!(p.phase_at(p.phases[2].1 + 0.1), "ramp forward");
        assert!(p.setpoints.windows(2).all(|w| w[0].t_s <= w[1].t_s));
        assert_eq!("Step-Response".parse::<PlanKind>(), Ok(PlanKind::StepResponse));
        assert!("walk".parse::<PlanKind>().unwrap_err().to_string().contains("not a plan"));
    }
}
