#![allow(dead_code)] // each test file uses its own part of the generator
//! The second generator, written apart from `model`'s plant, with its own physics,
//! integration, excitation, noise and measurement.
//!
//! - Physics: a DC motor's mechanical lag driven through a motor driver, in speed units:
//!   `τ·ω' = K·(v_drive − f·sgn ω) − ω − load`, with Coulomb friction `f` (a wheel at rest
//!   sticks while `|K·v_drive − load| ≤ K·f`), the driver's own RC lag (the second pole), its
//!   voltage limit (the ceiling), its unequal legs (reverse gain) and a sagging supply (drift);
//!   an eccentric wheel adds a ripple locked to the wheel angle, a vibration one at a fixed
//!   frequency. Integrated exactly per 0.5 ms substep, the command delayed by a ring buffer.
//! - Process noise: a random load (Ornstein–Uhlenbeck) with a correlation time of 0.2–1 s, at
//!   0.5–2× the measurement error: what makes real residuals correlated.
//! - Measurement: the encoder's counts (3840 per revolution), differenced every 10 ms.
//! - Excitation: random steps and ramps of both signs, rests between, runs of 8–40 s; and
//!   closed-loop runs through the firmware's PI (`model::Pi`, the one thing shared: the
//!   controller is the firmware's, not a model of the plant).
//!
//! - The lab's shape ([`lab_steps`], [`Motor::lab_like`]): one step from rest per run, held
//!   10–15 s, at levels across the range; a soft ceiling from a drag that grows with the cube
//!   of the speed (not the analysis's knee); a ripple whose amplitude differs from run to run
//!   and fades at low speed, as on the lab's motor 1.

use ident::{MotorAnalysis, Series};
use model::Pi;

pub const DATASETS: u64 = 20;
pub const RUNS: usize = 4;
pub const TICK_S: f64 = 0.01;
pub const SUBSTEPS: usize = 20;
pub const COUNTS_PER_REV: f64 = 3840.0;
pub const LATTICE_RAD_S: f64 = core::f64::consts::TAU / (COUNTS_PER_REV * TICK_S);
/// RMS error of a speed read from count differences: two roundings of q/√12 each.
pub const MEASUREMENT_RMS: f64 = LATTICE_RAD_S / 2.449_489_742_783_178;

/// SplitMix64 and Box–Muller: this file's own randomness.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next() >> 11) as f64 / (1u64 << 53) as f64)
    }
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform(1e-12, 1.0);
        let u2 = self.uniform(0.0, 1.0);
        (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
    }
    pub fn sign(&mut self) -> f64 {
        if self.next() & 1 == 0 { 1.0 } else { -1.0 }
    }
}

/// One motor as this generator builds it; every effect off at its neutral value.
#[derive(Debug, Clone, Copy)]
pub struct Motor {
    pub gain_rad_s_per_v: f64,
    pub tau_s: f64,
    pub delay_s: f64,
    pub friction_v: f64,
    pub drive_limit_v: f64,
    pub driver_lag_s: f64,
    pub supply_drift_percent_per_min: f64,
    pub reverse_scale: f64,
    pub eccentric_rad_s: f64,
    pub vibration: Option<(f64, f64)>,
    /// `c` of a drag `c·ω³` (in speed units): a soft ceiling of another shape than the
    /// analysis's knee, as the lab's motors level off.
    pub drag_cubic: f64,
    /// The speed above which a ripple has its full amplitude (it fades linearly below).
    pub ripple_full_rad_s: f64,
    /// Each run's ripple amplitude is the motor's times a factor drawn in `1 ± this`.
    pub ripple_spread: f64,
    /// A coasting driver (Forward&Coast): while the wheel slows, the winding is open and the
    /// lag is this one, not `tau_s`. 0 = a braking driver.
    pub coast_tau_s: f64,
}

impl Motor {
    pub fn plain(seed: u64) -> Self {
        // Each dataset's motor is a little different: the analysis must not know the core.
        let mut r = Rng(seed ^ 0xA5A5);
        Motor {
            gain_rad_s_per_v: r.uniform(2.2, 3.2),
            tau_s: r.uniform(0.35, 0.8),
            delay_s: r.uniform(0.03, 0.08),
            friction_v: 0.0,
            drive_limit_v: f64::INFINITY,
            driver_lag_s: 0.0,
            supply_drift_percent_per_min: 0.0,
            reverse_scale: 1.0,
            eccentric_rad_s: 0.0,
            vibration: None,
            drag_cubic: 0.0,
            ripple_full_rad_s: 1.0,
            ripple_spread: 0.0,
            coast_tau_s: 0.0,
        }
    }

    /// A motor shaped like the lab's: a breakaway of `friction_v`, a gain of 4.4–5.2 rad/s/V
    /// above it, a drag that levels the speed off near `ceiling_rad_s` at 5.5 V, and an
    /// eccentric wheel whose ripple differs from run to run and fades below 4 rad/s.
    pub fn lab_like(seed: u64, friction_v: f64, ceiling_rad_s: f64, ripple_rad_s: f64) -> Self {
        let mut m = Motor::plain(seed);
        let mut r = Rng(seed ^ 0x5A5A);
        m.gain_rad_s_per_v = r.uniform(4.4, 5.2);
        m.friction_v = friction_v;
        // ω + c·ω³ = K·(5.5 − f) at ω = the ceiling.
        let push = m.gain_rad_s_per_v * (5.5 - friction_v);
        m.drag_cubic = ((push - ceiling_rad_s) / ceiling_rad_s.powi(3)).max(0.0);
        m.eccentric_rad_s = ripple_rad_s;
        m.ripple_full_rad_s = 4.0;
        m.ripple_spread = 0.4;
        m
    }

    /// Where this motor's speed settles under `voltage_v` (forward, no load): the root of
    /// `ω + c·ω³ = K·(min(v, limit) − f)`.
    pub fn steady_rad_s(&self, voltage_v: f64) -> f64 {
        let push = (self.gain_rad_s_per_v * (voltage_v.min(self.drive_limit_v) - self.friction_v)).max(0.0);
        let (mut lo, mut hi) = (0.0, push);
        for _ in 0..60 {
            let w = 0.5 * (lo + hi);
            if w + self.drag_cubic * w * w * w > push {
                hi = w;
            } else {
                lo = w;
            }
        }
        0.5 * (lo + hi)
    }

    /// The ceiling the analysis should find: the speed at the driver's limit.
    pub fn ceiling_rad_s(&self) -> f64 {
        self.gain_rad_s_per_v * (self.drive_limit_v - self.friction_v)
    }
}

/// The motor's state between substeps.
pub struct State {
    m: Motor,
    speed: f64,
    driver_v: f64,
    load: f64,
    angle: f64,
    t: f64,
    queue: Vec<f64>,
    head: usize,
    load_a: f64,
    load_b: f64,
    phase: f64,
    ripple_scale: f64,
}

impl State {
    pub fn new(m: Motor, load_rms: f64, load_corr_s: f64, rng: &mut Rng) -> Self {
        let h = TICK_S / SUBSTEPS as f64;
        let depth = ((m.delay_s / h).round() as usize).max(1);
        // An OU load of variance σ² seen through the lag τ moves the speed by σ²·c/(c + τ).
        let sigma = load_rms * ((load_corr_s + m.tau_s) / load_corr_s).sqrt();
        let a = (-h / load_corr_s).exp();
        State {
            m,
            speed: 0.0,
            driver_v: 0.0,
            load: 0.0,
            angle: rng.uniform(0.0, core::f64::consts::TAU),
            t: 0.0,
            queue: vec![0.0; depth],
            head: 0,
            load_a: a,
            load_b: sigma * (1.0 - a * a).sqrt(),
            phase: rng.uniform(0.0, core::f64::consts::TAU),
            // Drawn only where it varies, so that the other tests' runs stay as they were.
            ripple_scale: if m.ripple_spread > 0.0 { 1.0 + m.ripple_spread * rng.uniform(-1.0, 1.0) } else { 1.0 },
        }
    }

    pub fn substep(&mut self, command_v: f64, rng: &mut Rng) {
        let h = TICK_S / SUBSTEPS as f64;
        let m = self.m;
        let delayed = std::mem::replace(&mut self.queue[self.head], command_v);
        self.head = (self.head + 1) % self.queue.len();
        if m.driver_lag_s > 0.0 {
            self.driver_v = delayed + (self.driver_v - delayed) * (-h / m.driver_lag_s).exp();
        } else {
            self.driver_v = delayed;
        }
        let mut v = self.driver_v * (1.0 + m.supply_drift_percent_per_min / 100.0 * self.t / 60.0);
        if v < 0.0 {
            v *= m.reverse_scale;
        }
        v = v.clamp(-m.drive_limit_v, m.drive_limit_v);
        self.load = self.load * self.load_a + self.load_b * rng.normal();
        let push = m.gain_rad_s_per_v * v - self.load;
        let friction = m.gain_rad_s_per_v * m.friction_v;
        let decay = (-h / m.tau_s).exp();
        if self.speed == 0.0 && push.abs() <= friction {
            // Stuck.
        } else {
            let dir = if self.speed != 0.0 { self.speed.signum() } else { push.signum() };
            let target = push - friction * dir - m.drag_cubic * self.speed.powi(3);
            // Slowing with the winding open: no back-EMF current brakes the wheel.
            let slowing = (target - self.speed) * dir < 0.0;
            let decay = if slowing && m.coast_tau_s > 0.0 { (-h / m.coast_tau_s).exp() } else { decay };
            let next = target + (self.speed - target) * decay;
            // Friction stops the wheel rather than reversing it.
            self.speed = if friction > 0.0 && next * dir < 0.0 { 0.0 } else { next };
        }
        let fade = (self.speed.abs() / m.ripple_full_rad_s).min(1.0);
        let mut wheel = self.speed + m.eccentric_rad_s * self.ripple_scale * fade * (self.angle + self.phase).sin();
        if let Some((amp, hz)) = m.vibration {
            wheel += amp * fade * (core::f64::consts::TAU * hz * self.t + self.phase).sin();
        }
        self.angle += wheel * h;
        self.t += h;
    }

    /// The wheel's true angle: what it rolled, not what the encoder counted.
    pub fn angle_rad(&self) -> f64 {
        self.angle
    }

    /// The wheel's true speed, ripple aside.
    pub fn speed_rad_s(&self) -> f64 {
        self.speed
    }

    pub fn counts(&self) -> f64 {
        (self.angle * COUNTS_PER_REV / core::f64::consts::TAU).floor()
    }
}

/// What drives a run: voltages per tick, or references for the firmware's PI.
pub enum Drive {
    Open(Vec<f64>),
    Closed { reference_rad_s: Vec<f64>, kp: f32, ki: f32 },
}

/// Random steps and ramps of both signs with rests between, `seconds` long.
pub fn open_excitation(rng: &mut Rng, seconds: f64, max_v: f64) -> Vec<f64> {
    let n = (seconds / TICK_S) as usize;
    let mut out = Vec::with_capacity(n);
    let mut level = 0.0;
    while out.len() < n {
        let roll = rng.uniform(0.0, 1.0);
        let target = if roll < 0.2 { 0.0 } else { rng.sign() * rng.uniform(0.4, max_v) };
        let ramp = if rng.uniform(0.0, 1.0) < 0.35 { (rng.uniform(0.5, 2.5) / TICK_S) as usize } else { 0 };
        for i in 0..ramp {
            out.push(level + (target - level) * (i + 1) as f64 / ramp as f64);
        }
        level = target;
        let hold = (rng.uniform(0.8, 3.0) / TICK_S) as usize;
        out.extend(std::iter::repeat_n(level, hold));
    }
    out.truncate(n);
    // Start and end at rest.
    for v in out.iter_mut().take(30) {
        *v = 0.0;
    }
    let len = out.len();
    for v in out.iter_mut().skip(len.saturating_sub(50)) {
        *v = 0.0;
    }
    out
}

/// The lab's Lab 2 run: at rest for 0.3–1 s, then one step to `level_v`, held 10–15 s.
pub fn lab_steps(rng: &mut Rng, level_v: f64) -> Vec<f64> {
    let rest = (rng.uniform(0.3, 1.0) / TICK_S) as usize;
    let hold = (rng.uniform(10.0, 15.0) / TICK_S) as usize;
    let mut out = vec![0.0; rest];
    out.extend(std::iter::repeat_n(level_v, hold));
    out
}

/// Random reference steps of both signs (some unreachable), rests between.
pub fn closed_excitation(rng: &mut Rng, seconds: f64) -> Vec<f64> {
    let n = (seconds / TICK_S) as usize;
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let r = if rng.uniform(0.0, 1.0) < 0.25 { 0.0 } else { rng.sign() * rng.uniform(1.0, 14.0) };
        let hold = (rng.uniform(1.0, 3.0) / TICK_S) as usize;
        out.extend(std::iter::repeat_n(r, hold));
    }
    out.truncate(n);
    for v in out.iter_mut().take(30) {
        *v = 0.0;
    }
    out
}

/// One run, logged as the firmware logs: at tick k the speed read then (counts over the last
/// period) and the voltage applied from then on.
pub fn run(m: Motor, drive: &Drive, load_rms: f64, load_corr_s: f64, rng: &mut Rng) -> Series {
    let mut st = State::new(m, load_rms, load_corr_s, rng);
    let n = match drive {
        Drive::Open(v) => v.len(),
        Drive::Closed { reference_rad_s, .. } => reference_rad_s.len(),
    };
    let mut pi = match drive {
        Drive::Closed { kp, ki, .. } => Some(Pi::new(*kp, *ki)),
        Drive::Open(_) => None,
    };
    let (mut speeds, mut volts) = (Vec::with_capacity(n), Vec::with_capacity(n));
    let mut last = st.counts();
    for k in 0..n {
        let c = st.counts();
        let speed = (c - last) * LATTICE_RAD_S;
        last = c;
        let v = match (drive, pi.as_mut()) {
            (Drive::Open(v), _) => v[k],
            (Drive::Closed { reference_rad_s, .. }, Some(pi)) => {
                f64::from(pi.step(reference_rad_s[k] as f32, speed as f32, TICK_S as f32).voltage_v)
            }
            (Drive::Closed { .. }, None) => 0.0,
        };
        speeds.push(speed);
        volts.push(v);
        for _ in 0..SUBSTEPS {
            st.substep(v, rng);
        }
    }
    Series::new(TICK_S, volts, speeds)
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Loop {
    Open,
    Closed,
}

/// A dataset: `RUNS` runs of 8–40 s of both motors, each with its own load noise.
pub fn dataset(motors: [Motor; 2], lp: Loop, seed: u64) -> [Vec<Series>; 2] {
    let mut rng = Rng(seed.wrapping_mul(0x1234_5678_9ABC_DEF1) ^ 77);
    let mut out = [Vec::new(), Vec::new()];
    for _ in 0..RUNS {
        let seconds = rng.uniform(8.0, 40.0);
        for (i, m) in motors.iter().enumerate() {
            let load_rms = MEASUREMENT_RMS * rng.uniform(0.5, 2.0);
            let load_corr_s = rng.uniform(0.2, 1.0);
            let drive = match lp {
                Loop::Open => Drive::Open(open_excitation(&mut rng, seconds, 6.0)),
                Loop::Closed => Drive::Closed {
                    reference_rad_s: closed_excitation(&mut rng, seconds),
                    kp: [3.98, 3.6][i],
                    ki: [10.0, 6.9][i],
                },
            };
            out[i].push(run(*m, &drive, load_rms, load_corr_s, &mut rng));
        }
    }
    out
}

pub fn named(a: &MotorAnalysis) -> Vec<&'static str> {
    let mut v: Vec<&'static str> = a.findings.iter().map(|f| f.effect).filter(|e| *e != "quantization").collect();
    v.sort_unstable();
    v
}

pub fn found(a: &MotorAnalysis, effect: &str, name: &str) -> Option<(f64, [f64; 2])> {
    let f = a.findings.iter().find(|f| f.effect == effect)?;
    let v = f.parameters.iter().find(|p| p.0 == name)?.1;
    let i = f.intervals.iter().find(|p| p.0 == name)?.1;
    Some((v, i))
}

/// Nothing named beyond `hidden`.
pub fn extra_free(a: &MotorAnalysis, hidden: &[&str]) -> bool {
    named(a).iter().all(|n| hidden.contains(n))
}

pub fn at_least(n: usize, total: usize, share: f64) -> bool {
    n as f64 >= share * total as f64 - 1e-9
}
