//! The firmware's PI speed controller with back-calculation anti-windup, exactly as the lab wrote
//! it (Listing 13 of the report), in `f32` like the robot:
//!
//! ```text
//! e = r − y;  v = I + kp·e;  u = clamp(v, ±6 V);  I += ki·(e − kaw·(v − u))·Ts;  kaw = sqrt(kp/ki)
//! ```
//!
//! It lives here rather than in the firmware crate so that the station's closed-loop simulation
//! and the robot cannot disagree about what the controller does.

/// The motors' rated voltage; the firmware clamps its output to ±this.
pub const MAX_VOLTAGE_V: f32 = 6.0;

/// One wheel's PI controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pi {
    pub kp: f32,
    pub ki: f32,
    /// Back-calculation on (the lab's fix) or off (the lab's windup experiment).
    pub anti_windup: bool,
    integrator_v: f32,
}

/// What one controller step produced.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PiOutput {
    /// `v`: PI output before the clamp. Without anti-windup it runs far past 6 V.
    pub command_v: f32,
    /// `u`: what is applied to the motor.
    pub voltage_v: f32,
}

impl Pi {
    pub const fn new(kp: f32, ki: f32) -> Self {
        Pi { kp, ki, anti_windup: true, integrator_v: 0.0 }
    }

    /// The integrator state, in volts.
    pub fn integrator_v(&self) -> f32 {
        self.integrator_v
    }

    /// Clears the integrator (the firmware does this at boot only).
    pub fn reset(&mut self) {
        self.integrator_v = 0.0;
    }

    /// One control step of `ts_s` seconds.
    pub fn step(&mut self, reference_rad_s: f32, speed_rad_s: f32, ts_s: f32) -> PiOutput {
        let error = reference_rad_s - speed_rad_s;
        let v = self.integrator_v + self.kp * error;
        let u = v.clamp(-MAX_VOLTAGE_V, MAX_VOLTAGE_V);
        // With ki = 0 the lab's kaw = sqrt(kp/ki) is infinite; the integral term is off anyway.
        let kaw = if self.anti_windup && self.ki > 0.0 { libm::sqrtf(self.kp / self.ki) } else { 0.0 };
        self.integrator_v += self.ki * (error - kaw * (v - u)) * ts_s;
        PiOutput { command_v: v, voltage_v: u }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_lab_listing_by_hand() {
        let mut pi = Pi::new(4.0, 16.0); // kaw = 0.5
        let out = pi.step(10.0, 0.0, 0.01);
        // v = 0 + 4·10 = 40, u = 6, I = 16·(10 − 0.5·34)·0.01 = −1.12
        assert_eq!(out, PiOutput { command_v: 40.0, voltage_v: 6.0 });
        assert!((pi.integrator_v() - (-1.12)).abs() < 1e-6);
        pi.anti_windup = false;
        pi.reset();
        pi.step(10.0, 0.0, 0.01);
        assert!((pi.integrator_v() - 1.6).abs() < 1e-6);
    }

    #[test]
    fn zero_ki_does_not_produce_nan() {
        let mut pi = Pi::new(2.0, 0.0);
        for _ in 0..100 {
            let out = pi.step(20.0, 0.0, 0.01);
            assert!(out.command_v.is_finite());
        }
        assert_eq!(pi.integrator_v(), 0.0);
    }
}
