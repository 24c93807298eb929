//! Two motors, their encoders and the 10 ms sampling of the firmware: what the firmware's
//! control loop sees of the robot.

use rand_chacha::ChaCha8Rng;
use rand_core::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use crate::effects::{Effect, EffectsSpec};
use crate::plant::{MotorParams, Plant};

/// Encoder counts per wheel revolution (quadrature, after the gearbox).
pub const COUNTS_PER_REV: u32 = 3840;
/// The firmware's control period.
pub const PERIOD_S: f64 = 0.01;
/// The lab's wheel geometry (the protocol's contract holds the same numbers for odometry); here,
/// not in `track`, so the firmware's no_std build sees them too.
pub const WHEEL_RADIUS_M: f64 = 0.034;
pub const TRACK_WIDTH_M: f64 = 0.165;
/// Plant integration substeps per control period (1 ms).
const SUBSTEPS: usize = 10;

/// Motor 1 (left) as the lab's recordings show it: incremental gain above a 2.02 V breakaway,
/// soft ceiling at 12.6 rad/s, a 0.25 rad/s eccentric-wheel ripple, 63 % of a step in about
/// 0.3 s, and motion on the first sample after a step (5 ms, not Table 5's 64 ms, which the
/// tangent method read off the plots). Reproduces the lab's step table (2.5…5.5 V →
/// 2.2…12.3 rad/s) within 10 %, and with the lab's gains holds 10 rad/s as `piM1_10_M2_10`
/// does (voltage and speed spread, the ripple's 1.6 Hz): see the closed-loop test below.
pub const LAB_MOTOR_1: MotorParams = MotorParams {
    gain_rad_s_per_v: 4.6,
    time_constant_s: 0.33,
    delay_s: 0.005,
    breakaway_v: 2.02,
    max_speed_rad_s: 12.6,
    ceiling_sharpness: 6.0,
    ripple_amplitude_rad_s: 0.25,
    ripple_order: 1,
    ripple_phase_rad: 0.0,
    second_pole_s: 0.0,
    gain_drift_percent_per_min: 0.0,
    reverse_gain_ratio: 1.0,
    coast_time_constant_s: 0.0,
};

/// Motor 2 (right): the more efficient one (breakaway 0.98 V), ceiling 12.2 rad/s, a rounder
/// wheel (0.09 rad/s of ripple), a little slower (63 % in about 0.42 s).
pub const LAB_MOTOR_2: MotorParams = MotorParams {
    gain_rad_s_per_v: 6.0,
    time_constant_s: 0.42,
    delay_s: 0.005,
    breakaway_v: 0.98,
    max_speed_rad_s: 12.2,
    ceiling_sharpness: 8.0,
    ripple_amplitude_rad_s: 0.09,
    ripple_order: 1,
    ripple_phase_rad: 1.3,
    second_pole_s: 0.0,
    gain_drift_percent_per_min: 0.0,
    reverse_gain_ratio: 1.0,
    coast_time_constant_s: 0.0,
};

/// The lab's own first-order-plus-delay model (report, Table 5: gain rad/s/V, time constant
/// s, delay s), the simulation the students tuned against: what a motor without dead zone is.
pub const TABLE5: [(f64, f64, f64); 2] = [(2.668, 0.47, 0.0636), (3.9845, 0.58, 0.0747)];
const LAB_NOISE_RMS_RAD_S: f64 = 0.01;
const DEFAULT_SECOND_POLE_S: f64 = 0.12;
const DEFAULT_GAIN_DRIFT_PERCENT_PER_MIN: f64 = -3.0;
const DEFAULT_REVERSE_GAIN_RATIO: f64 = 0.85;
/// A coasting wheel's run-down on friction alone: about three times the motor's own time
/// constant (the shorted winding's back-EMF current is most of what slows a braked one).
const DEFAULT_COAST_TIME_CONSTANT_S: f64 = 1.0;

/// Everything that defines a simulated robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotConfig {
    /// Index 0 is motor 1 (left).
    pub motors: [MotorParams; 2],
    /// RMS of white noise on each measured speed.
    pub noise_rms_rad_s: f64,
    /// Encoder resolution, or `None` for exact (unquantised) speeds.
    pub counts_per_rev: Option<u32>,
    pub seed: u64,
}

impl RobotConfig {
    /// Every effect on, as the lab measured it.
    pub fn lab(seed: u64) -> Self {
        Self::from_effects(&EffectsSpec::lab(), seed)
    }

    /// The robot a chosen set of effects describes. With the dead zone off, each motor is the
    /// lab's first-order-plus-delay model of Table 5 (the student's simulation); with it on,
    /// it is the motor the recordings show: the incremental gain above breakaway, as the step
    /// table has it, and their time constant and delay.
    pub fn from_effects(spec: &EffectsSpec, seed: u64) -> Self {
        let lab = if spec.is_on(Effect::UnequalMotors) { [LAB_MOTOR_1, LAB_MOTOR_2] } else { [LAB_MOTOR_1; 2] };
        let table5 = if spec.is_on(Effect::UnequalMotors) { TABLE5 } else { [TABLE5[0]; 2] };
        let mut motors = [0, 1].map(|i| {
            let l = lab[i];
            let (gain, time_constant_s, delay_s) = table5[i];
            let mut m = MotorParams::foptd(gain, time_constant_s, delay_s);
            if let Some(v) = spec.get(Effect::DeadZone) {
                m.gain_rad_s_per_v = l.gain_rad_s_per_v;
                m.time_constant_s = l.time_constant_s;
                m.delay_s = l.delay_s;
                m.breakaway_v = v.unwrap_or(l.breakaway_v);
            }
            if let Some(v) = spec.get(Effect::Saturation) {
                m.max_speed_rad_s = v.unwrap_or(l.max_speed_rad_s);
                m.ceiling_sharpness = l.ceiling_sharpness;
            }
            if let Some(v) = spec.get(Effect::SpeedRipple) {
                m.ripple_amplitude_rad_s = v.unwrap_or(l.ripple_amplitude_rad_s);
                m.ripple_phase_rad = l.ripple_phase_rad;
            }
            if let Some(v) = spec.get(Effect::SecondPole) {
                m.second_pole_s = v.unwrap_or(DEFAULT_SECOND_POLE_S);
            }
            if let Some(v) = spec.get(Effect::GainDrift) {
                m.gain_drift_percent_per_min = v.unwrap_or(DEFAULT_GAIN_DRIFT_PERCENT_PER_MIN);
            }
            if let Some(v) = spec.get(Effect::DirectionAsymmetry) {
                m.reverse_gain_ratio = v.unwrap_or(DEFAULT_REVERSE_GAIN_RATIO);
            }
            if let Some(v) = spec.get(Effect::Coast) {
                m.coast_time_constant_s = v.unwrap_or(DEFAULT_COAST_TIME_CONSTANT_S);
            }
            m
        });
        // Two identical wheels still do not share an orientation.
        if !spec.is_on(Effect::UnequalMotors) {
            motors[1].ripple_phase_rad = LAB_MOTOR_2.ripple_phase_rad;
        }
        RobotConfig {
            motors,
            noise_rms_rad_s: spec.get(Effect::Noise).map_or(0.0, |v| v.unwrap_or(LAB_NOISE_RMS_RAD_S)),
            counts_per_rev: spec
                .get(Effect::Quantization)
                .map(|v| v.map_or(COUNTS_PER_REV, |c| libm::round(c).clamp(1.0, 1e9) as u32)),
            seed,
        }
    }
}

/// A simulated TurtleBot as its firmware sees it: voltages in, encoder speeds out, every 10 ms.
#[derive(Debug, Clone)]
pub struct SimRobot {
    config: RobotConfig,
    plants: [Plant; 2],
    rng: ChaCha8Rng,
    /// The angle the encoder has seen: true angle plus integrated measurement noise.
    encoder_angle_rad: [f64; 2],
    counts: [i64; 2],
    t_s: f64,
}

impl SimRobot {
    pub fn new(config: RobotConfig) -> Self {
        let dt_s = PERIOD_S / SUBSTEPS as f64;
        SimRobot {
            plants: config.motors.map(|m| Plant::new(m, dt_s)),
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            encoder_angle_rad: [0.0; 2],
            counts: [0; 2],
            t_s: 0.0,
            config,
        }
    }

    pub fn config(&self) -> &RobotConfig {
        &self.config
    }

    /// Time since the robot was switched on.
    pub fn t_s(&self) -> f64 {
        self.t_s
    }

    /// The true (unmeasured) wheel speeds now.
    /// True wheel angles since start (left, right): what the wheels rolled, for a body on a
    /// track.
    pub fn true_angle_rad(&self) -> [f64; 2] {
        [self.plants[0].angle_rad(), self.plants[1].angle_rad()]
    }

    pub fn true_speed_rad_s(&self) -> [f64; 2] {
        [self.plants[0].speed_rad_s(), self.plants[1].speed_rad_s()]
    }

    /// Applies `voltage_v` for one control period and returns the speeds the firmware's encoder
    /// reading at its end gives: `Δcounts·2π/(3840·0.01)` when quantised, so they sit on the
    /// 0.1636 rad/s lattice like the real robot's.
    pub fn step(&mut self, voltage_v: [f32; 2]) -> [f32; 2] {
        let before = [self.plants[0].angle_rad(), self.plants[1].angle_rad()];
        for _ in 0..SUBSTEPS {
            for (plant, &v) in self.plants.iter_mut().zip(&voltage_v) {
                plant.substep(f64::from(v));
            }
        }
        self.t_s += PERIOD_S;
        let mut out = [0.0f32; 2];
        for i in 0..2 {
            // The noise is vibration the encoder sees, so it fades out like the ripple does:
            // a wheel at rest reads exactly zero, as the real one does.
            let noise = if self.config.noise_rms_rad_s > 0.0 {
                let z: f64 = StandardNormal.sample(&mut self.rng);
                z * self.config.noise_rms_rad_s * libm::tanh(libm::fabs(self.plants[i].speed_rad_s()))
            } else {
                0.0
            };
            let delta = self.plants[i].angle_rad() - before[i] + noise * PERIOD_S;
            self.encoder_angle_rad[i] += delta;
            out[i] = match self.config.counts_per_rev {
                Some(cpr) => {
                    let per_rad = f64::from(cpr) / core::f64::consts::TAU;
                    let counts = libm::floor(self.encoder_angle_rad[i] * per_rad) as i64;
                    let diff = counts - self.counts[i];
                    self.counts[i] = counts;
                    (diff as f64 / (per_rad * PERIOD_S)) as f32
                }
                None => (delta / PERIOD_S) as f32,
            };
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mean measured speed over the last 4 s of an 8 s open-loop step.
    fn settle(robot_config: RobotConfig, motor: usize, voltage_v: f32) -> f64 {
        let mut robot = SimRobot::new(robot_config);
        let mut v = [0.0f32; 2];
        v[motor] = voltage_v;
        let mut sum = 0.0;
        for k in 0..800 {
            let w = robot.step(v);
            if k >= 400 {
                sum += f64::from(w[motor]);
            }
        }
        sum / 400.0
    }

    #[test]
    fn lab_preset_reproduces_the_step_table_within_10_percent() {
        let table: [(usize, &[(f32, f64)]); 2] = [
            (0, &[(2.5, 2.2), (3.0, 4.6), (3.5, 6.9), (4.0, 9.0), (4.5, 10.3), (5.0, 12.0), (5.5, 12.3)]),
            (1, &[(1.5, 3.1), (2.0, 6.0), (2.5, 9.2), (3.0, 11.8), (3.5, 11.9)]),
        ];
        for (motor, rows) in table {
            for &(v, expected) in rows {
                let got = settle(RobotConfig::lab(7), motor, v);
                let err = (got - expected).abs() / expected;
                assert!(
                    err < 0.10,
                    "motor {} at {v} V: {got:.2} rad/s vs lab {expected} ({:.1} %)",
                    motor + 1,
                    err * 100.0
                );
            }
        }
    }

    /// Mean and standard deviation.
    fn spread(x: &[f64]) -> (f64, f64) {
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        (mean, libm::sqrt(x.iter().map(|a| (a - mean) * (a - mean)).sum::<f64>() / n))
    }

    /// The strongest frequency of `x` (sampled every 10 ms) between 0.3 and 20 Hz, Hann window.
    fn dominant_hz(x: &[f64]) -> f64 {
        let (mean, _) = spread(x);
        let n = x.len() as f64;
        let mut best = (0.0, f64::MIN);
        for k in 15..1000 {
            let f_hz = f64::from(k) * 0.02;
            let (mut re, mut im) = (0.0, 0.0);
            for (i, a) in x.iter().enumerate() {
                let i = i as f64;
                let w = 0.5 - 0.5 * libm::cos(core::f64::consts::TAU * i / n);
                let ph = core::f64::consts::TAU * f_hz * i * PERIOD_S;
                re += (a - mean) * w * libm::cos(ph);
                im += (a - mean) * w * libm::sin(ph);
            }
            if re * re + im * im > best.1 {
                best = (f_hz, re * re + im * im);
            }
        }
        best.0
    }

    /// The lab's gains (Table 6's manual row) holding 10 rad/s, as in the lab's `piM1_10_M2_10`
    /// (second half of the run, measured by hand from the recording): motor 1's voltage varies
    /// by 0.376 V (sd) at 1.64 Hz, the wheel's own rate, and its speed by 0.092 rad/s; motor 2's
    /// by 0.207 V and 0.079 rad/s (its spectrum has no peak above the encoder's flicker). The
    /// built-in robot must come within 30 % of each, and not ring: with Table 5's 64 ms delay it
    /// oscillated at 3 Hz with 0.82 V and 1.76 V.
    #[test]
    fn lab_gains_hold_10_rad_s_as_the_real_robot_does() {
        let real = [(0.376, 0.092), (0.207, 0.079)];
        for seed in [7, 8, 9] {
            let mut robot = SimRobot::new(RobotConfig::lab(seed));
            let mut pi = [crate::Pi::new(3.98, 10.0), crate::Pi::new(3.6, 6.9)];
            let mut w = [0.0f32; 2];
            let mut speed = [[0.0f64; 750]; 2];
            let mut voltage = [[0.0f64; 750]; 2];
            for k in 0..1500 {
                let u = [0, 1].map(|m| pi[m].step(10.0, w[m], PERIOD_S as f32).voltage_v);
                w = robot.step(u);
                if k >= 750 {
                    for m in 0..2 {
                        speed[m][k - 750] = f64::from(w[m]);
                        voltage[m][k - 750] = f64::from(u[m]);
                    }
                }
            }
            for m in 0..2 {
                let (mean, speed_sd) = spread(&speed[m]);
                let (_, voltage_sd) = spread(&voltage[m]);
                let (real_v, real_w) = real[m];
                let close = |got: f64, want: f64| (got / want - 1.0).abs() <= 0.3;
                assert!((mean - 10.0).abs() < 0.05, "motor {} holds {mean}", m + 1);
                assert!(close(voltage_sd, real_v), "motor {} voltage sd {voltage_sd:.3} V vs {real_v}", m + 1);
                assert!(close(speed_sd, real_w), "motor {} speed sd {speed_sd:.3} rad/s vs {real_w}", m + 1);
            }
            let f_hz = dominant_hz(&voltage[0]);
            assert!((f_hz / 1.64 - 1.0).abs() <= 0.3, "motor 1's voltage swings at {f_hz} Hz, the real one at 1.64");
        }
    }

    /// The lab's Table 5 model (`none`) with the same gains is a different loop: its 64 ms
    /// delay leaves the sampled PI without phase margin, and the speed swings where the robot
    /// holds calmly. What the students' simulation showed them, kept so that it stays shown.
    #[test]
    fn the_table5_model_rings_with_the_lab_gains() {
        let mut robot = SimRobot::new(RobotConfig::from_effects(&EffectsSpec::none(), 1));
        let mut pi = crate::Pi::new(3.98, 10.0);
        let mut w = 0.0f32;
        let mut speed = [0.0f64; 500];
        let mut voltage = [0.0f64; 500];
        for k in 0..1500 {
            let u = pi.step(10.0, w, PERIOD_S as f32).voltage_v;
            w = robot.step([u, 0.0])[0];
            if k >= 1000 {
                speed[k - 1000] = f64::from(w);
                voltage[k - 1000] = f64::from(u);
            }
        }
        let (_, speed_sd) = spread(&speed);
        let (_, voltage_sd) = spread(&voltage);
        let f_hz = dominant_hz(&speed);
        assert!(speed_sd > 4.0 * 0.092 && voltage_sd > 3.0 * 0.376, "{speed_sd} rad/s, {voltage_sd} V");
        assert!((2.0..5.0).contains(&f_hz), "it rings at the loop's own frequency, not the wheel's: {f_hz} Hz");
    }

    #[test]
    fn no_motion_below_breakaway() {
        assert_eq!(settle(RobotConfig::lab(1), 0, 1.9), 0.0);
        assert_eq!(settle(RobotConfig::lab(1), 1, 0.9), 0.0);
    }

    #[test]
    fn lab_speeds_sit_on_the_encoder_lattice() {
        let step = core::f64::consts::TAU / (3840.0 * 0.01);
        assert!((step - 0.1636).abs() < 1e-4);
        let mut robot = SimRobot::new(RobotConfig::lab(3));
        for _ in 0..300 {
            for w in robot.step([4.0, 2.5]) {
                let n = f64::from(w) / step;
                assert!((n - n.round()).abs() < 1e-3, "{w} is not a multiple of {step}");
            }
        }
    }

    #[test]
    fn ripple_is_about_0_25_rad_s_and_locked_to_the_wheel_angle() {
        let mut spec = EffectsSpec::none();
        spec.set(Effect::SpeedRipple, None);
        let mut robot = SimRobot::new(RobotConfig::from_effects(&spec, 0));
        let (mut lo, mut hi) = (f32::MAX, f32::MIN);
        for k in 0..1000 {
            let w = robot.step([4.0, 4.0])[0];
            if k > 600 {
                lo = lo.min(w);
                hi = hi.max(w);
            }
        }
        let amplitude = f64::from(hi - lo) / 2.0;
        assert!((amplitude - 0.25).abs() < 0.03, "{amplitude}");
    }

    #[test]
    fn same_seed_same_run_other_seed_other_noise() {
        let run = |seed| {
            let mut r = SimRobot::new(RobotConfig::lab(seed));
            (0..200).map(|_| r.step([4.0, 2.0])).collect::<alloc_free::Vec200>()
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5), run(6));
    }

    #[test]
    fn effects_switch_one_at_a_time() {
        let none = RobotConfig::from_effects(&EffectsSpec::none(), 0);
        assert_eq!(none.motors[0], MotorParams::foptd(2.668, 0.47, 0.0636));
        let first_order = |m: MotorParams| (m.gain_rad_s_per_v, m.time_constant_s, m.delay_s);
        assert_eq!(first_order(none.motors[1]), TABLE5[0]);
        let table5: EffectsSpec = "table5".parse().unwrap();
        assert_eq!(table5, EffectsSpec::none());
        let unequal: EffectsSpec = "unequal_motors".parse().unwrap();
        assert_eq!(first_order(RobotConfig::from_effects(&unequal, 0).motors[1]), TABLE5[1]);
        let lab = RobotConfig::lab(0);
        assert_eq!(first_order(lab.motors[0]), (4.6, 0.33, 0.005));
        assert_eq!(none.counts_per_rev, None);
        assert_eq!(none.noise_rms_rad_s, 0.0);
        let spec: EffectsSpec = "saturation=10".parse().unwrap();
        let c = RobotConfig::from_effects(&spec, 0);
        assert_eq!(c.motors[0].max_speed_rad_s, 10.0);
        assert_eq!(c.motors[0].breakaway_v, 0.0);
        assert_eq!(c.motors[1].max_speed_rad_s, 10.0);
        let lab = RobotConfig::lab(0);
        assert_eq!(lab.counts_per_rev, Some(3840));
        assert!(lab.motors[0] != lab.motors[1]);
    }

    /// A tiny fixed-size collector so the test needs no allocator.
    mod alloc_free {
        #[derive(PartialEq, Debug)]
        pub struct Vec200([[f32; 2]; 200], usize);
        impl FromIterator<[f32; 2]> for Vec200 {
            fn from_iter<I: IntoIterator<Item = [f32; 2]>>(iter: I) -> Self {
                let mut v = Vec200([[0.0; 2]; 200], 0);
                for x in iter {
                    v.0[v.1] = x;
                    v.1 += 1;
                }
                v
            }
        }
    }
}
