//! The textbook tuning rules on a first-order-plus-delay model `K e^{−Ls}/(Ts + 1)`: what a
//! lab designs with before it meets the robot's dead zone and ceiling.
//!
//! - Ziegler–Nichols open loop, the lab's Eqs 2–3;
//! - the phase-margin design MATLAB's `pidtune` makes (continuous, 60° by default);
//! - SIMC (Skogestad 2003).

use ident::MotorModel;

fn round3(x: f64) -> f64 {
    (x * 1000.0).round() / 1000.0
}

/// Ziegler–Nichols open loop, the lab's Eqs 2–3; `None` where τ is under a tick (the speed
/// moves at once: no finite gain).
pub fn ziegler_nichols(mu: f64, t_s: f64, tau_s: f64) -> Option<(f64, f64)> {
    if tau_s < 0.5 * model::PERIOD_S || mu <= 0.0 || t_s <= 0.0 {
        return None;
    }
    let kp = 0.9 / mu * t_s / tau_s;
    Some((kp, kp / (3.0 * tau_s)))
}

/// The phase-margin design on `K e^{−Ls}/(Ts + 1)`, continuous: the PI's zero at the
/// crossover (`ki = kp·ωc`), where the PI takes 45°, so the plant's phase there is
/// `−180° + pm + 45°`; `kp` puts the loop's gain at 1 there.
pub fn phase_margin_design(plant: (f64, f64, f64), pm_deg: f64) -> Option<(f64, f64)> {
    let (k, t, l) = plant;
    let want = (180.0 - pm_deg - 45.0).to_radians();
    let lag = |w: f64| (w * t).atan() + w * l;
    if k <= 0.0 || want <= 0.0 || (l == 0.0 && want >= core::f64::consts::FRAC_PI_2) {
        return None;
    }
    let (mut lo, mut hi) = (1e-4, 1e4);
    if lag(hi) < want {
        return None;
    }
    for _ in 0..200 {
        let m = (lo * hi).sqrt();
        if lag(m) < want {
            lo = m;
        } else {
            hi = m;
        }
    }
    let wc = (lo * hi).sqrt();
    let gain = k / (1.0 + (wc * t).powi(2)).sqrt();
    let kp = 1.0 / (gain * core::f64::consts::SQRT_2);
    Some((kp, kp * wc))
}

/// SIMC rules on a first-order-plus-delay model (Skogestad 2003, closed-loop time constant
/// equal to the delay, at least 50 ms): `kp = τ/(K(τc+θ))`, `ki = kp/min(τ, 4(τc+θ))`.
pub fn simc(baseline: &MotorModel) -> (f64, f64) {
    let (k, tau, theta) = (baseline.gain_rad_s_per_v, baseline.time_constant_s, baseline.delay_s);
    let tc = theta.max(0.05);
    let kp = tau / (k * (tc + theta));
    (round3(kp), round3(kp / tau.min(4.0 * (tc + theta))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::margins::{Loop, margins};

    #[test]
    fn the_margin_rule_gives_the_labs_pidtune_gains_on_table5() {
        // The lab's pidtune on its Table 5 model of motor 1 proposed kp ≈ 0.54, ki ≈ 2.07.
        let (kp, ki) = phase_margin_design(model::robot::TABLE5[0], 60.0).unwrap();
        assert!((kp - 0.54).abs() < 0.01 && (ki - 2.07).abs() < 0.03, "{kp} {ki}");
        // And it has the 60° it aimed for, continuous, as pidtune reports it.
        let m = margins(&Loop::continuous(model::robot::TABLE5[0], kp, ki));
        assert!((m.phase_margin_deg.unwrap() - 60.0).abs() < 0.5, "{m:?}");
        // No delay and a lag: 60° is reached at any crossover short of 90°'s.
        assert!(phase_margin_design((2.0, 0.4, 0.0), 60.0).is_some());
        assert!(phase_margin_design((2.0, 0.4, 0.0), 10.0).is_none(), "needs more than the lag's 90°");
    }

    #[test]
    fn ziegler_nichols_follows_the_labs_equations_and_has_no_answer_without_delay() {
        let (kp, ki) = ziegler_nichols(2.668, 0.47, 0.0636).unwrap();
        assert!((kp - 0.9 / 2.668 * 0.47 / 0.0636).abs() < 1e-9);
        assert!((ki - kp / (3.0 * 0.0636)).abs() < 1e-9);
        assert_eq!(ziegler_nichols(2.668, 0.47, 0.002), None);
    }
}
