//! The models' simulated output on a run: what the reports draw beside the measured speed, and
//! what the frequency response's model overlay is computed from. Maths, below every report.

use ident::{MotorModel, Segment, Series, sim};

/// The model's simulated output on a whole run (ripple phases fitted to the run).
pub fn predicted(m: &MotorModel, s: &Series) -> Vec<f64> {
    let r = sim::residual(m, s, Segment { start: 0, end: s.len() }, false, &mut Vec::new());
    s.speed_rad_s.iter().zip(&r).map(|(y, e)| y - e).collect()
}
