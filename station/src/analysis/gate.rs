//! The gate before the robot: gains whose loop would ring or go unstable are not sent unless
//! the student insists. Two judges, each on the best model the session has of the motor:
//!
//! - the **margins** of the loop as the robot runs it ([`super::margins::Loop::sampled`]), on
//!   the model linearised where the wheel turns at the step's speed. They hold for the linear
//!   region only: the dead zone and the ceiling are outside it.
//! - the **nonlinear prediction** of the step, the arbiter of what the margins cannot see:
//!   whether the speed keeps oscillating after the step, whether the voltage keeps swinging
//!   (a loop the linear model calls unstable buzzes on the clamp, the motor's lag hiding most
//!   of it from the speed), and how long the voltage sits on the firmware's ±6 V clamp.
//!
//! The limits are settings ([`GateLimits`]); the outcome is a value ([`GateCheck`]), and the
//! faces make its sentence.

use ident::MotorModel;
use serde::{Deserialize, Serialize};

use super::margins::{Loop, SAFE_GAIN_MARGIN_DB, SAFE_PHASE_MARGIN_DEG, linearised, margins};
use super::tune::{Target, phase_metrics};
pub use crate::recorded::{Breach, GateCheck, GateDecision, GateModel, GateRecord};

/// What gains must keep to be sent unasked. The defaults: 30° of phase margin, 6 dB of gain
/// margin, no oscillation above 0.5 rad/s after the step, no voltage swinging by more than
/// 1.5 V there, at most 1.5 s on the clamp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default)]
pub struct GateLimits {
    pub min_phase_margin_deg: f64,
    pub min_gain_margin_db: f64,
    /// The speed's standard deviation over the last second of the predicted step above which
    /// the loop is said to oscillate (the lab's robot holds about 0.09 rad/s).
    pub max_oscillation_rad_s: f64,
    /// The longest the predicted step may hold the voltage on the ±6 V clamp (of its 3 s).
    pub max_clamped_s: f64,
    /// The applied voltage's standard deviation over the last second of the predicted step
    /// above which the loop is said to buzz (the lab's robot at its gains: about 0.4 V).
    pub max_voltage_swing_v: f64,
}

impl Default for GateLimits {
    fn default() -> Self {
        GateLimits {
            min_phase_margin_deg: SAFE_PHASE_MARGIN_DEG,
            min_gain_margin_db: SAFE_GAIN_MARGIN_DB,
            max_oscillation_rad_s: 0.5,
            max_clamped_s: 1.5,
            max_voltage_swing_v: 1.5,
        }
    }
}

/// Why a `--gate` does not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GateLimitsError {
    #[error("“{part}”: expected KEY=VALUE")]
    NotKeyValue { part: String },
    #[error("“{text}” is not a number of 0 or more")]
    NotANumber { text: String },
    #[error(
        "“{key}” is not a gate limit: use phase_margin_deg, gain_margin_db, oscillation_rad_s, voltage_swing_v or clamped_s"
    )]
    UnknownKey { key: String },
}

/// `phase_margin_deg=45,gain_margin_db=8` (any subset of the five), over the defaults.
pub fn parse_limits(s: &str) -> Result<GateLimits, GateLimitsError> {
    let mut l = GateLimits::default();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        let (k, v) = part.split_once('=').ok_or_else(|| GateLimitsError::NotKeyValue { part: part.to_owned() })?;
        let x = v
            .trim()
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && *x >= 0.0)
            .ok_or_else(|| GateLimitsError::NotANumber { text: v.trim().to_owned() })?;
        match k.trim() {
            "phase_margin_deg" => l.min_phase_margin_deg = x,
            "gain_margin_db" => l.min_gain_margin_db = x,
            "oscillation_rad_s" => l.max_oscillation_rad_s = x,
            "clamped_s" => l.max_clamped_s = x,
            "voltage_swing_v" => l.max_voltage_swing_v = x,
            other => return Err(GateLimitsError::UnknownKey { key: other.to_owned() }),
        }
    }
    Ok(l)
}

/// Judges `kp`, `ki` for `motor` on `model` against `limits`, for the step `target`.
pub fn check(
    motor: protocol::Wheel,
    model: &MotorModel,
    source: GateModel,
    (kp, ki): (f64, f64),
    target: &Target,
    limits: &GateLimits,
) -> GateCheck {
    // A step beyond what the motor reaches holds the clamp with any gains: it is judged up to
    // 90 % of the model's ceiling, so a refusal is about the gains, not the reference.
    let reach = 0.9 * model.max_speed_rad_s;
    let (from, to) = (target.from_rad_s.clamp(-reach, reach), target.to_rad_s.clamp(-reach, reach));
    let from = if (to - from).abs() < 1.0 { 0.0 } else { from };
    let target = &Target { from_rad_s: from, to_rad_s: to, ..*target };
    let plant = linearised(model, target.from_rad_s, target.to_rad_s);
    let m = margins(&Loop::sampled(plant, kp, ki));
    let mut breaches = Vec::new();
    match (m.phase_margin_deg, m.crossover_hz) {
        (Some(pm), _) if pm < limits.min_phase_margin_deg => {
            breaches.push(Breach::PhaseMargin { phase_margin_deg: pm, limit_deg: limits.min_phase_margin_deg });
        }
        (None, None) if m.gain_margin_db.is_some_and(|g| g < 0.0) || kp * plant.0 > 1.0 => {
            breaches.push(Breach::NoCrossover);
        }
        _ => {}
    }
    if let Some(gm) = m.gain_margin_db.filter(|&g| g < limits.min_gain_margin_db) {
        breaches.push(Breach::GainMargin { gain_margin_db: gm, limit_db: limits.min_gain_margin_db });
    }
    let phases = phase_metrics(model, kp, ki, target);
    let worst = |f: &dyn Fn(&crate::recorded::StepMetrics) -> Option<f64>| {
        phases.iter().filter_map(|p| p.0.as_ref()).filter_map(f).reduce(f64::max)
    };
    let oscillation_rad_s = worst(&|s| s.steady_sd_rad_s);
    let clamped_s = worst(&|s| s.clamped_s);
    let voltage_swing_v = phases.iter().map(|p| p.1).reduce(f64::max);
    if phases.iter().any(|p| p.0.is_none()) {
        breaches.push(Breach::NoStep);
    }
    if let Some(sd) = voltage_swing_v.filter(|&sd| sd > limits.max_voltage_swing_v) {
        breaches.push(Breach::Buzzes { sd_v: sd, limit_v: limits.max_voltage_swing_v });
    }
    if let Some(sd) = oscillation_rad_s.filter(|&sd| sd > limits.max_oscillation_rad_s) {
        breaches.push(Breach::Oscillates { sd_rad_s: sd, limit_rad_s: limits.max_oscillation_rad_s });
    }
    if let Some(c) = clamped_s.filter(|&c| c > limits.max_clamped_s) {
        breaches.push(Breach::Clamped { clamped_s: c, limit_s: limits.max_clamped_s });
    }
    GateCheck {
        motor,
        kp,
        ki,
        model: source,
        plant,
        step_rad_s: (target.from_rad_s, target.to_rad_s),
        margins: m,
        oscillation_rad_s,
        voltage_swing_v,
        clamped_s,
        breaches,
    }
}

/// The built-in model of the lab's robot for `motor`: what the gate judges by before any fit
/// of this robot.
pub fn built_in(motor: protocol::Wheel) -> MotorModel {
    MotorModel::of_params(&model::RobotConfig::lab(0).motors[motor.index()])
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::Wheel;

    fn judge(motor: Wheel, gains: (f64, f64)) -> GateCheck {
        check(motor, &built_in(motor), GateModel::BuiltIn, gains, &Target::default(), &GateLimits::default())
    }

    #[test]
    fn the_lab_gains_pass_on_the_lab_robot() {
        for (motor, gains) in [(Wheel::Left, (3.98, 10.0)), (Wheel::Right, (3.6, 6.9))] {
            let c = judge(motor, gains);
            assert!(c.passed(), "{c:?}");
            // About 45° and 6.5-7 dB on the model linearised halfway up the step: enough, and
            // not by much.
            assert!(c.margins.phase_margin_deg.unwrap() > 40.0, "{c:?}");
            assert!(c.margins.gain_margin_db.unwrap() > 6.0, "{c:?}");
            assert!(c.oscillation_rad_s.unwrap() < 0.15 && c.clamped_s.unwrap() < 0.5, "{c:?}");
            assert!(c.voltage_swing_v.unwrap() < 0.6, "about the real robot's 0.2-0.4 V: {c:?}");
        }
    }

    #[test]
    fn each_limit_refuses_gains_past_it() {
        // A large integral gain on a small proportional one: no phase margin, and the
        // predicted speed keeps swinging after the step.
        let c = judge(Wheel::Left, (0.3, 60.0));
        assert!(c.breaches.iter().any(|b| matches!(b, Breach::PhaseMargin { .. })), "{c:?}");
        assert!(c.breaches.iter().any(|b| matches!(b, Breach::Oscillates { .. })), "{c:?}");
        // Twice the lab's proportional gain: 4° and 0.4 dB left in the linear region. The clamp
        // and the encoder keep the nonlinear prediction calm; the margins refuse it anyway.
        let c = judge(Wheel::Left, (8.0, 10.0));
        assert!(
            c.breaches.iter().any(|b| matches!(b, Breach::GainMargin { gain_margin_db, .. } if *gain_margin_db < 1.0)),
            "{c:?}"
        );
        assert!(c.oscillation_rad_s.unwrap() < 0.5, "{c:?}");
        // Four times the lab's kp: unstable on the linear model; the nonlinear prediction's
        // speed swings little (the clamp bounds it, the motor's lag filters it), its voltage
        // buzzes.
        let c = judge(Wheel::Left, (16.0, 10.0));
        assert!(c.margins.unstable(), "{c:?}");
        assert!(c.breaches.iter().any(|b| matches!(b, Breach::Buzzes { .. })), "{c:?}");
        assert!(c.oscillation_rad_s.unwrap() < 0.5, "{c:?}");
        // Far past the sampling's reach.
        let c = judge(Wheel::Left, (40.0, 10.0));
        assert!(c.margins.unstable() && !c.passed(), "{c:?}");
        // So much integral for so little proportional gain holds the clamp most of the step.
        let c = judge(Wheel::Left, (0.3, 60.0));
        assert!(c.breaches.iter().any(|b| matches!(b, Breach::Clamped { .. })), "{c:?}");
        // A reference beyond the ceiling would hold it with any gains: the step is judged up
        // to 90 % of the ceiling (12.6 rad/s), where the lab's gains pass.
        let beyond = Target { to_rad_s: 14.0, ..Target::default() };
        let lab = (3.98, 10.0);
        let c = check(Wheel::Left, &built_in(Wheel::Left), GateModel::BuiltIn, lab, &beyond, &GateLimits::default());
        assert!(c.passed() && (c.step_rad_s.1 - 0.9 * 12.6).abs() < 1e-9, "{c:?}");
        // The limits are settings: a stricter phase margin refuses the lab's own gains.
        let strict = GateLimits { min_phase_margin_deg: 89.0, ..GateLimits::default() };
        let c =
            check(Wheel::Left, &built_in(Wheel::Left), GateModel::BuiltIn, (3.98, 10.0), &Target::default(), &strict);
        assert!(matches!(c.breaches[..], [Breach::PhaseMargin { limit_deg: 89.0, .. }]), "{c:?}");
    }

    #[test]
    fn limits_parse_over_the_defaults_and_bad_ones_are_named() {
        let l = parse_limits("phase_margin_deg=45, clamped_s=2").unwrap();
        assert_eq!(l, GateLimits { min_phase_margin_deg: 45.0, max_clamped_s: 2.0, ..GateLimits::default() });
        assert_eq!(parse_limits("").unwrap(), GateLimits::default());
        assert!(matches!(parse_limits("pm=3"), Err(GateLimitsError::UnknownKey { .. })));
        assert!(matches!(parse_limits("gain_margin_db=-1"), Err(GateLimitsError::NotANumber { .. })));
        assert!(matches!(parse_limits("gain_margin_db=NaN"), Err(GateLimitsError::NotANumber { .. })));
        assert!(matches!(parse_limits("gain_margin_db"), Err(GateLimitsError::NotKeyValue { .. })));
    }

    #[test]
    fn the_table5_model_refuses_the_gains_the_robot_runs_calmly() {
        // On the lab's own linear model (64 ms), the manual gains have no margin left: the gate
        // says so when that is the model it is given, which is why it judges by a fitted one.
        let (k, t, l) = model::robot::TABLE5[0];
        let c = check(
            Wheel::Left,
            &MotorModel::foptd(k, t, l),
            GateModel::Fitted,
            (4.0, 10.0),
            &Target::default(),
            &GateLimits::default(),
        );
        assert!(!c.passed(), "{c:?}");
        assert!(c.margins.phase_margin_deg.unwrap() < 0.0, "{c:?}");
    }
}
