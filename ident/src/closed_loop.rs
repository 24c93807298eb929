//! Closed loop: reference → the firmware's PI (anti-windup, ±6 V clamp) → a fitted model.
//! Says how a controller tuned on the model behaves, and replays the lab's windup.

use alloc::vec::Vec;

use super::sim::{Core, MotorModel};
use model::pi::Pi;

/// What a closed-loop simulation produced, per tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ClosedLoop {
    pub speed_rad_s: Vec<f64>,
    /// PI output before the clamp (what the lab saw run past 80 V without anti-windup).
    pub command_v: Vec<f64>,
    /// What the motor got.
    pub voltage_v: Vec<f64>,
}

/// Runs `pi` on `model` against `reference_rad_s` sampled every `dt_s`, from rest.
pub fn simulate(model: &MotorModel, pi: Pi, reference_rad_s: &[f64], dt_s: f64) -> ClosedLoop {
    run(model, pi, reference_rad_s, dt_s, |speed| speed)
}

/// As [`simulate`], but the PI sees (and the result reports) the speed as the encoder
/// measures it: whole counts per period, `step_rad_s` apart, the fraction carried over (as
/// counting edges does), with the model's wheel-locked ripple (an eccentric wheel) on top,
/// the wheel standing at `phase_rad` of the ripple at the start. This is what a gain design
/// must live with: a PI reacting to single counts and to a wobble no gain removes.
pub fn simulate_measured(
    model: &MotorModel,
    pi: Pi,
    reference_rad_s: &[f64],
    dt_s: f64,
    step_rad_s: f64,
    phase_rad: f64,
) -> ClosedLoop {
    // Angle in units of one count per period's worth of speed, and the counts seen so far.
    let mut counts_f = 0.0_f64;
    let mut counted = 0.0_f64;
    let mut angle_rad = 0.0_f64;
    run(model, pi, reference_rad_s, dt_s, |speed| {
        // The wheel's own speed: the core's, with the eccentric wheel's wobble (fading at rest).
        let speed = match &model.ripple {
            Some(r) => {
                angle_rad += speed * dt_s;
                speed + r.amplitude_rad_s * libm::tanh(libm::fabs(speed)) * libm::sin(r.order * angle_rad + phase_rad)
            }
            None => speed,
        };
        if step_rad_s > 0.0 {
            counts_f += speed / step_rad_s;
            let whole = libm::floor(counts_f);
            let m = (whole - counted) * step_rad_s;
            counted = whole;
            m
        } else {
            speed
        }
    })
}

/// The loop both share: the core's speed each tick, through `measure`, to the PI.
fn run(
    model: &MotorModel,
    mut pi: Pi,
    reference_rad_s: &[f64],
    dt_s: f64,
    mut measure: impl FnMut(f64) -> f64,
) -> ClosedLoop {
    let n = reference_rad_s.len();
    let mut out = ClosedLoop {
        speed_rad_s: Vec::with_capacity(n),
        command_v: Vec::with_capacity(n),
        voltage_v: Vec::with_capacity(n),
    };
    let mut core = Core::new(model, dt_s, 0.0);
    for (k, r) in reference_rad_s.iter().enumerate() {
        let speed = if k == 0 {
            0.0
        } else {
            let v = &out.voltage_v;
            core.period(k, |j| if j < 0 { 0.0 } else { v[(j as usize).min(v.len() - 1)] })
        };
        let measured = measure(speed);
        let o = pi.step(*r as f32, measured as f32, dt_s as f32);
        out.speed_rad_s.push(measured);
        out.command_v.push(f64::from(o.command_v));
        out.voltage_v.push(f64::from(o.voltage_v));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lab's windup experiment replayed: motor 1's model with its ceiling, a reference the
    /// motor cannot reach for 5 s, then back to 5 rad/s.
    fn windup(anti_windup: bool) -> ClosedLoop {
        let mut model = MotorModel::foptd(4.6, 0.6, 0.064);
        model.breakaway_v = 2.02;
        model.max_speed_rad_s = 12.6;
        let reference: Vec<f64> = (0..1000).map(|k| if k < 500 { 15.0 } else { 5.0 }).collect();
        let mut pi = Pi::new(3.98, 10.0);
        pi.anti_windup = anti_windup;
        simulate(&model, pi, &reference, 0.01)
    }

    /// Seconds after the reference drops until the speed is within 1 rad/s of 5 for good.
    fn recovery_s(c: &ClosedLoop) -> f64 {
        let last_off = (500..1000).rev().find(|&k| (c.speed_rad_s[k] - 5.0).abs() > 1.0).unwrap_or(500);
        (last_off + 1 - 500) as f64 * 0.01
    }

    #[test]
    fn the_measured_loop_sees_whole_counts_and_keeps_the_average() {
        let model = MotorModel::foptd(2.0, 0.3, 0.0);
        let reference = vec![5.0; 400];
        let q = 2.0 * core::f64::consts::PI / (3840.0 * 0.01);
        let c = simulate_measured(&model, Pi::new(1.0, 5.0), &reference, 0.01, q, 0.0);
        assert!(c.speed_rad_s.iter().all(|w| (w / q - libm::round(w / q)).abs() < 1e-9), "on the lattice");
        let tail = &c.speed_rad_s[200..];
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        assert!((mean - 5.0).abs() < 0.1, "the PI holds the average at the reference: {mean}");
    }

    #[test]
    fn without_anti_windup_the_command_runs_past_80_v_and_recovery_is_slow() {
        let off = windup(false);
        let peak = off.command_v.iter().copied().fold(0.0, f64::max);
        assert!(peak > 80.0, "peak command {peak} V");
        assert!(off.voltage_v.iter().all(|v| v.abs() <= 6.0), "the clamp holds");
        let on = windup(true);
        // The first tick's proportional kick (kp·15 ≈ 60 V) is there either way; what winds up
        // is the integral while the motor sits at its ceiling.
        let (held_off, held_on) = (off.command_v[499], on.command_v[499]);
        assert!(held_off > 80.0, "without anti-windup, after 5 s at the ceiling: {held_off} V");
        assert!(held_on < 15.0, "with anti-windup the command stays near the clamp: {held_on} V");
        let (slow, fast) = (recovery_s(&off), recovery_s(&on));
        assert!(slow > 3.0 * fast && slow > 1.0, "recovery without {slow} s, with {fast} s");
    }
}
