//! One motor + gearbox + wheel: first order plus delay at the core, with the effects the lab
//! measured on the real TurtleBot switchable one by one (a value of 0, 1 or infinity turns each
//! off; see the field docs). Integrated at a fine substep, so the 10 ms firmware sees a
//! continuous plant, not a discrete model that happens to match at its own rate.

/// Longest pure delay the plant can hold, in substeps.
const DELAY_CAPACITY: usize = 512;

/// Parameters of one motor. Gains are the core FOPTD's; effects act around it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorParams {
    /// Core static gain, rad/s per volt above breakaway.
    pub gain_rad_s_per_v: f64,
    /// Core time constant.
    pub time_constant_s: f64,
    /// Pure input delay (PWM update + driver + sensing latency).
    pub delay_s: f64,
    /// Dead zone from static friction: no motion below this voltage, and only `|v| − breakaway`
    /// drives the motor above it, so the apparent gain grows with voltage. 0 = off.
    pub breakaway_v: f64,
    /// Speed ceiling (back-EMF limit of the 6 V motor): steady speed approaches this softly.
    /// Infinity = off.
    pub max_speed_rad_s: f64,
    /// How sharp the ceiling's knee is: `w / (1 + |w/max|^n)^(1/n)`. Larger = harder.
    pub ceiling_sharpness: f64,
    /// Speed ripple locked to wheel angle (eccentric wheel), amplitude at speed. 0 = off.
    pub ripple_amplitude_rad_s: f64,
    /// Ripples per wheel revolution (1 = once per revolution).
    pub ripple_order: u32,
    pub ripple_phase_rad: f64,
    /// Time constant of a second, slower lag after the first (S-shaped start). 0 = off.
    pub second_pole_s: f64,
    /// Gain change over the run, percent per minute (battery sag). 0 = off.
    pub gain_drift_percent_per_min: f64,
    /// Gain in reverse relative to forward. 1 = symmetric.
    pub reverse_gain_ratio: f64,
    /// The driver coasts (Forward&Coast): where the wheel slows towards a smaller speed of the
    /// same sign (or to rest), the winding is open and only friction slows it, on this time
    /// constant. 0 = it brakes (Forward&Brake): the shorted winding's back-EMF current slows it
    /// on `time_constant_s`, as it speeds it up.
    pub coast_time_constant_s: f64,
}

impl MotorParams {
    /// A plain first-order-plus-delay motor: every effect off.
    pub const fn foptd(gain_rad_s_per_v: f64, time_constant_s: f64, delay_s: f64) -> Self {
        MotorParams {
            gain_rad_s_per_v,
            time_constant_s,
            delay_s,
            breakaway_v: 0.0,
            max_speed_rad_s: f64::INFINITY,
            ceiling_sharpness: 6.0,
            ripple_amplitude_rad_s: 0.0,
            ripple_order: 1,
            ripple_phase_rad: 0.0,
            second_pole_s: 0.0,
            gain_drift_percent_per_min: 0.0,
            reverse_gain_ratio: 1.0,
            coast_time_constant_s: 0.0,
        }
    }

    /// Steady-state speed at a constant voltage, ripple averaged out, at run time `t_s`.
    pub fn steady_speed_rad_s(&self, voltage_v: f64, t_s: f64) -> f64 {
        let drive = dead_zone(voltage_v, self.breakaway_v);
        let mut gain = self.gain_rad_s_per_v * (1.0 + self.gain_drift_percent_per_min / 100.0 * t_s / 60.0);
        if drive < 0.0 {
            gain *= self.reverse_gain_ratio;
        }
        soft_ceiling(gain * drive, self.max_speed_rad_s, self.ceiling_sharpness)
    }
}

/// `sign(v)·max(|v| − threshold, 0)`.
#[inline]
pub fn dead_zone(voltage_v: f64, breakaway_v: f64) -> f64 {
    let excess = f64::abs(voltage_v) - breakaway_v;
    if excess <= 0.0 { 0.0 } else { f64::copysign(excess, voltage_v) }
}

/// A smooth saturation of `speed` towards `±max`; the identity when `max` is infinite.
pub fn soft_ceiling(speed: f64, max: f64, sharpness: f64) -> f64 {
    if !max.is_finite() || speed == 0.0 {
        return speed;
    }
    let r = libm::pow(f64::abs(speed / max), sharpness);
    speed / libm::pow(1.0 + r, 1.0 / sharpness)
}

/// The state of one motor.
#[derive(Debug, Clone)]
pub struct Plant {
    params: MotorParams,
    dt_s: f64,
    delay: [f64; DELAY_CAPACITY],
    delay_steps: usize,
    head: usize,
    /// Output of the first lag: the ripple-free speed.
    lag1_rad_s: f64,
    lag2_rad_s: f64,
    speed_rad_s: f64,
    angle_rad: f64,
    t_s: f64,
}

impl Plant {
    /// A motor at rest, integrated in steps of `dt_s`.
    pub fn new(params: MotorParams, dt_s: f64) -> Self {
        let steps = libm::round(params.delay_s.max(0.0) / dt_s) as usize;
        Plant {
            params,
            dt_s,
            delay: [0.0; DELAY_CAPACITY],
            delay_steps: steps.min(DELAY_CAPACITY - 1),
            head: 0,
            lag1_rad_s: 0.0,
            lag2_rad_s: 0.0,
            speed_rad_s: 0.0,
            angle_rad: 0.0,
            t_s: 0.0,
        }
    }

    pub fn params(&self) -> &MotorParams {
        &self.params
    }

    /// True wheel speed now (ripple included).
    pub fn speed_rad_s(&self) -> f64 {
        self.speed_rad_s
    }

    /// True wheel angle since start.
    pub fn angle_rad(&self) -> f64 {
        self.angle_rad
    }

    /// Advances one substep with `voltage_v` at the motor terminals.
    pub fn substep(&mut self, voltage_v: f64) {
        let p = &self.params;
        // Delay line: the voltage applied now acts `delay_steps` substeps later.
        self.delay[self.head] = voltage_v;
        let delayed_index = (self.head + DELAY_CAPACITY - self.delay_steps) % DELAY_CAPACITY;
        let delayed_v = self.delay[delayed_index];
        self.head = (self.head + 1) % DELAY_CAPACITY;

        let target = p.steady_speed_rad_s(delayed_v, self.t_s);
        // Slowing towards a smaller speed the same way round: a coasting driver leaves the
        // winding open, so no current brakes the wheel.
        let slowing = target * self.lag1_rad_s >= 0.0 && f64::abs(target) < f64::abs(self.lag1_rad_s);
        let tau = if slowing && p.coast_time_constant_s > 0.0 { p.coast_time_constant_s } else { p.time_constant_s };
        self.lag1_rad_s += (target - self.lag1_rad_s) * alpha(self.dt_s, tau);
        let core = if p.second_pole_s > 0.0 {
            self.lag2_rad_s += (self.lag1_rad_s - self.lag2_rad_s) * alpha(self.dt_s, p.second_pole_s);
            self.lag2_rad_s
        } else {
            self.lag1_rad_s
        };
        // The unbalance's ripple is a fixed amplitude at speed but must vanish at standstill,
        // or a wheel at rest would creep; tanh fades it in over the first rad/s.
        let ripple = if p.ripple_amplitude_rad_s > 0.0 {
            let phase = f64::from(p.ripple_order) * self.angle_rad + p.ripple_phase_rad;
            p.ripple_amplitude_rad_s * libm::tanh(f64::abs(core)) * libm::sin(phase)
        } else {
            0.0
        };
        self.speed_rad_s = core + ripple;
        self.angle_rad += self.speed_rad_s * self.dt_s;
        self.t_s += self.dt_s;
    }
}

/// Exact discretisation of a first-order lag over one step.
fn alpha(dt_s: f64, time_constant_s: f64) -> f64 {
    if time_constant_s <= 0.0 { 1.0 } else { 1.0 - libm::exp(-dt_s / time_constant_s) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plain_foptd_reaches_63_percent_at_delay_plus_t() {
        let mut p = Plant::new(MotorParams::foptd(3.0, 0.5, 0.06), 0.001);
        for _ in 0..560 {
            p.substep(2.0);
        }
        let at_t = p.speed_rad_s() / 6.0;
        assert!((at_t - 0.632).abs() < 0.01, "{at_t}");
        for _ in 0..5000 {
            p.substep(2.0);
        }
        assert!((p.speed_rad_s() - 6.0).abs() < 1e-3);
    }

    #[test]
    fn delay_holds_the_wheel_still() {
        let mut p = Plant::new(MotorParams::foptd(3.0, 0.5, 0.07), 0.001);
        for _ in 0..70 {
            p.substep(5.0);
        }
        assert_eq!(p.speed_rad_s(), 0.0);
        p.substep(5.0);
        assert!(p.speed_rad_s() > 0.0);
    }

    #[test]
    fn dead_zone_and_ceiling_shape_the_static_curve() {
        assert_eq!(dead_zone(1.5, 2.0), 0.0);
        assert_eq!(dead_zone(-3.0, 2.0), -1.0);
        assert_eq!(soft_ceiling(5.0, f64::INFINITY, 6.0), 5.0);
        assert!(soft_ceiling(100.0, 12.0, 6.0) < 12.0);
        assert!(soft_ceiling(100.0, 12.0, 6.0) > 11.9);
        assert!((soft_ceiling(-100.0, 12.0, 6.0) + soft_ceiling(100.0, 12.0, 6.0)).abs() < 1e-12);
    }

    #[test]
    fn a_coasting_driver_lets_the_wheel_run_down_slower_than_a_braking_one() {
        let run_down = |coast_s: f64| {
            let mut m = MotorParams::foptd(2.0, 0.3, 0.0);
            m.coast_time_constant_s = coast_s;
            let mut p = Plant::new(m, 0.001);
            for _ in 0..3000 {
                p.substep(5.0);
            }
            let up = p.speed_rad_s();
            // Time to lose 63 % of the speed at 0 V.
            (0..10_000).find(|_| {
                p.substep(0.0);
                p.speed_rad_s() < up * (1.0 - 0.632)
            })
        };
        // Braking: the motor's own 0.3 s; coasting: the run-down's 1.2 s.
        assert!(run_down(0.0).is_some_and(|k| (k as f64 / 1000.0 - 0.3).abs() < 0.005));
        assert!(run_down(1.2).is_some_and(|k| (k as f64 / 1000.0 - 1.2).abs() < 0.005));
    }

    #[test]
    fn reverse_ratio_and_drift_change_the_gain() {
        let mut m = MotorParams::foptd(2.0, 0.5, 0.0);
        m.reverse_gain_ratio = 0.8;
        m.gain_drift_percent_per_min = -10.0;
        assert!((m.steady_speed_rad_s(-1.0, 0.0) + 1.6).abs() < 1e-12);
        assert!((m.steady_speed_rad_s(1.0, 60.0) - 1.8).abs() < 1e-12);
    }
}
