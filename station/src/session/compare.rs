//! The session's comparison of runs: started on its own thread, polled without waiting, and
//! what became of the last one. It is the same comparison `groundstation compare` prints.

use std::path::PathBuf;

use protocol::Wheel;

use super::Session;
use crate::analysis::LoadOptions;
use crate::compare::Align;
use crate::compare::job::{Job, Request};
use crate::compare::predict::PredictModel;

/// A comparison of runs: running, done, or failed.
pub type CompareRun = super::pending::Pending<Job>;

impl Session {
    /// The last comparison of runs: running, done or failed.
    pub fn comparison(&self) -> &CompareRun {
        &self.compare
    }

    /// Takes a finished comparison's result; true when one came in. Never waits.
    pub fn poll_compare(&mut self) -> bool {
        self.compare.poll()
    }

    /// Compares `files` aligned at `align` on `motor`, on its own thread (MATLAB files read
    /// with the session's layout). A request that cannot be compared says why in
    /// [`CompareRun::error`]; the previous comparison stays in view until a new one is done.
    pub fn compare_runs(&mut self, files: Vec<PathBuf>, align: Align, motor: Wheel) {
        let options = LoadOptions { mat_layout: self.mat_layout.clone(), ..LoadOptions::default() };
        let request = Request { files, align, motor, options, model: self.prediction_model(motor) };
        match Job::start(request, self.waker.clone()) {
            Ok(job) => self.compare.start(job),
            Err(e) => self.compare.fail(e),
        }
    }
}

impl Session {
    /// The model a comparison predicts each run with: the last analysis's extended model of
    /// `motor` (its main session's), named with what it was fitted on.
    fn prediction_model(&self, motor: Wheel) -> Option<PredictModel> {
        let report = &self.analysis.outcome()?.report;
        let a = report.motors.iter().find(|a| a.motor == motor.index())?;
        let names: Vec<&str> =
            report.analysed.iter().filter_map(|&i| report.runs.get(i)).map(|r| r.name.as_str()).collect();
        let shown = match names.as_slice() {
            [one] => (*one).to_owned(),
            [first, rest @ ..] => format!("{first} and {} more", rest.len()),
            [] => "no run".to_owned(),
        };
        Some(PredictModel {
            model: a.extended.clone(),
            terms: a.terms.iter().map(|t| t.name()).collect(),
            fitted_on: format!("the last analysis ({shown})"),
        })
    }
}

/// What trigger mode shows of one motor: the last events' sweeps, and where their predictions
/// come from, or why there are none.
#[derive(Debug, Clone, PartialEq)]
pub struct Triggered {
    pub sweeps: Vec<crate::compare::trigger::Sweep>,
    pub predicted: Predicted,
}

/// Where trigger mode's predictions come from.
#[derive(Debug, Clone, PartialEq)]
pub enum Predicted {
    /// The session's fitted extended model of the motor, with these terms.
    Model { terms: Vec<String> },
    /// No analysis of this motor yet: nothing to predict with.
    NoModel,
    /// The events are crossings, not steps: a prediction needs a step's from and to.
    NotSteps,
}

/// A prediction kept for trigger mode: the same step, gains and model are not simulated again.
#[derive(Debug, Clone)]
pub(super) struct KeptPrediction {
    key: (Wheel, u64, [u32; 4], u64),
    prediction: crate::analysis::tune::Prediction,
}

/// Predictions trigger mode keeps: a few more than the sweeps it shows.
const KEPT_PREDICTIONS: usize = 32;

impl Session {
    /// Trigger mode's view of `motor`: its last `last` events (see
    /// [`crate::compare::trigger::sweeps`]), each step with what the session's fitted model
    /// predicts for it with the gains it ran under. A prediction is simulated once per step,
    /// gains and analysis, then kept.
    pub fn trigger_sweeps(
        &mut self,
        motor: Wheel,
        event: &crate::compare::trigger::Event,
        last: usize,
        span: crate::compare::trigger::Span,
    ) -> Triggered {
        use crate::compare::trigger;
        let mut sweeps = trigger::sweeps(&self.store, motor, event, last, span);
        if *event != trigger::Event::Step {
            return Triggered { sweeps, predicted: Predicted::NotSteps };
        }
        let generation = self.analysis.generation();
        // Borrowed, not cloned: this runs on every new sample while trigger mode is on, and the
        // analysis (its held-out residuals among it) is large. The kept predictions are another
        // field of the session, so both borrows stand.
        let analysed = self.analysis.outcome().and_then(|o| o.report.motors.iter().find(|a| a.motor == motor.index()));
        let Some(a) = analysed else {
            return Triggered { sweeps, predicted: Predicted::NoModel };
        };
        let terms = a.term_labels();
        let kept = &mut self.kept_predictions;
        for s in &mut sweeps {
            let (Some((from, to)), Some((kp, ki, _))) = (s.step_rad_s, s.gains) else { continue };
            let bits = [(from as f32).to_bits(), (to as f32).to_bits(), kp.to_bits(), ki.to_bits()];
            let key = (motor, s.t0_s.to_bits(), bits, generation);
            if let Some(k) = kept.iter().find(|k| k.key == key) {
                s.prediction = Some(k.prediction.clone());
                continue;
            }
            s.prediction = trigger::predict(s, &a.extended, motor, &terms);
            if let Some(p) = &s.prediction {
                if kept.len() >= KEPT_PREDICTIONS {
                    kept.remove(0);
                }
                kept.push(KeptPrediction { key, prediction: p.clone() });
            }
        }
        Triggered { sweeps, predicted: Predicted::Model { terms } }
    }
}
