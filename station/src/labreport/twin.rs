//! The built-in robot beside each run: the station's simulated lab robot driven by a run's
//! own voltages, for the report's gap.

use serde::Serialize;

use crate::analysis::RunData;

/// The built-in robot's answer to a run's own voltages.
#[derive(Debug, Clone, Serialize)]
pub struct BuiltIn {
    pub omega_rad_s: f64,
    pub t_s: Option<f64>,
}

/// The built-in robot driven by `run`'s voltages, sampled as the firmware samples it; `None`
/// for a run not sampled every 10 ms.
pub(super) fn built_in_twin(run: &RunData) -> Option<RunData> {
    let dt = run.dt_s()?;
    if (dt - model::PERIOD_S).abs() > 1e-4 {
        return None;
    }
    let mut robot = model::SimRobot::new(model::RobotConfig::lab(0));
    let n = run.t_s.len();
    let mut speed = [vec![0.0; n], vec![0.0; n]];
    let u = |m: usize, k: usize| {
        let v = run.voltage_v[m][k];
        if v.is_finite() { v as f32 } else { 0.0 }
    };
    // The sample at k is the speed measured over the tick before it, under the voltage of k−1.
    let mut w = [0.0f32; 2];
    for k in 0..n {
        for (column, wm) in speed.iter_mut().zip(w) {
            column[k] = f64::from(wm);
        }
        w = robot.step([u(0, k), u(1, k)]);
    }
    let nan = || vec![f64::NAN; n];
    Some(RunData::from_columns(
        format!("{} (built-in robot)", run.name),
        run.t_s.clone(),
        speed,
        run.voltage_v.clone(),
        [nan(), nan()],
    ))
}
