//! The model's prediction of a compared run: one more run, the model driven as the robot was.
//! A closed-loop run (it records references) runs the firmware's PI with the run's own gains and
//! anti-windup on the model, against the run's references, the speed measured as the encoder
//! counts it; an open-loop run drives the model with the run's voltages. The prediction is then
//! measured exactly as the run is, at the same alignment point.

use ident::MotorModel;
use model::pi::Pi;

use super::Input;
use super::align::has_reference;

/// Why a run has no prediction.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NoPrediction {
    #[error("it records references but not the gains it ran under, so its PI cannot be simulated")]
    NoGains,
    #[error("it has no samples")]
    Empty,
}

/// The model a comparison predicts with, and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictModel {
    pub model: MotorModel,
    /// Its terms beyond first order plus delay, as the analysis names them.
    pub terms: Vec<&'static str>,
    /// What it was fitted on, in a few words ("these runs", "the last analysis: …").
    pub fitted_on: String,
}

impl PredictModel {
    /// `foptd + dead_zone + …`.
    pub fn name(&self) -> String {
        std::iter::once("foptd").chain(self.terms.iter().copied()).collect::<Vec<_>>().join(" + ")
    }
}

/// `input` with motor `m`'s speed, voltage and command replaced by what `model` predicts for
/// it (the other motor's traces as recorded).
pub fn predicted_input(input: &Input, m: usize, model: &MotorModel) -> Result<Input, NoPrediction> {
    let n = input.t_s.len().min(input.speed_rad_s[m].len()).min(input.voltage_v[m].len());
    if n == 0 {
        return Err(NoPrediction::Empty);
    }
    let dt_s = model::PERIOD_S;
    let mut out = input.clone();
    let r = &input.reference_rad_s[m];
    if has_reference(r) {
        let (kp, ki, anti_windup) = input.gains.map(|(kp, ki, aw)| (kp[m], ki[m], aw)).ok_or(NoPrediction::NoGains)?;
        // A missing reference holds the last one (none yet: at rest).
        let mut last = 0.0;
        let held: Vec<f64> = r[..n]
            .iter()
            .map(|x| {
                if x.is_finite() {
                    last = *x;
                }
                last
            })
            .collect();
        let mut pi = Pi::new(kp, ki);
        pi.anti_windup = anti_windup;
        let step = f64::from(protocol::SPEED_STEP_RAD_S);
        let sim = ident::closed_loop::simulate_measured(model, pi, &held, dt_s, step, 0.0);
        out.speed_rad_s[m] = sim.speed_rad_s;
        out.voltage_v[m] = sim.voltage_v;
        out.command_v[m] = Some(sim.command_v);
    } else {
        let u: Vec<f64> = input.voltage_v[m][..n].iter().map(|v| if v.is_finite() { *v } else { 0.0 }).collect();
        let w: Vec<f64> = input.speed_rad_s[m][..n].iter().map(|v| if v.is_finite() { *v } else { 0.0 }).collect();
        let series = ident::Series::new(dt_s, u, w);
        out.speed_rad_s[m] = crate::analysis::simulate::predicted(model, &series);
    }
    out.t_s.truncate(n);
    Ok(out)
}

/// Each run's model of motor `motor`, fitted on `inputs` together as `analyze` fits them: the
/// model of the session a run belongs to where the runs come from more than one (see
/// [`crate::analysis::sessions`]), the main session's otherwise. `Err` says why there is none.
pub fn fitted_on_runs(inputs: &[Input], motor: protocol::Wheel) -> Result<Vec<Option<PredictModel>>, String> {
    let runs: Vec<crate::analysis::RunData> = inputs
        .iter()
        .map(|i| {
            let name = i.file.display().to_string();
            let mut r = crate::analysis::RunData::from_columns(
                name,
                i.t_s.clone(),
                i.speed_rad_s.clone(),
                i.voltage_v.clone(),
                i.reference_rad_s.clone(),
            );
            r.gains = i.gains;
            r
        })
        .collect();
    let n = runs.len();
    let report = crate::analysis::analyse(runs);
    let m = motor.index();
    let of = |motors: &[ident::MotorAnalysis], fitted_on: String| {
        motors.iter().find(|a| a.motor == m).map(|a| PredictModel {
            model: a.extended.clone(),
            terms: a.terms.iter().map(|t| t.name()).collect(),
            fitted_on,
        })
    };
    let main = of(&report.motors, in_sample(report.analysed.len(), n));
    if main.is_none() {
        return Err(format!("the analysis of these runs gives no model of motor {}", motor.number()));
    }
    let mut out = vec![main.clone(); n];
    for (s, session) in report.sessions.iter().enumerate().skip(1) {
        let own =
            of(&session.motors, format!("session {} of these runs ({} runs, in-sample)", s + 1, session.runs.len()));
        for &i in &session.runs {
            out[i] = own.clone().or_else(|| {
                main.clone().map(|p| PredictModel {
                    fitted_on: format!(
                        "{}; this run's own session (session {}) gives no model of motor {}",
                        p.fitted_on,
                        s + 1,
                        motor.number()
                    ),
                    ..p
                })
            });
        }
    }
    Ok(out)
}

fn in_sample(analysed: usize, all: usize) -> String {
    if analysed == all {
        format!("these {all} runs (in-sample: the model saw the runs it predicts)")
    } else {
        format!("the main session's {analysed} of these {all} runs (in-sample)")
    }
}
