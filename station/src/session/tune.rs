//! The Tune panel's side of the session: a gain design on its own thread, gains sent from
//! it, and the prediction of the next step once the robot confirmed them.

use super::{Awaited, Session};
use crate::analysis::session::{DesignJob, JobError};

/// Gains sent with a model, waiting for the next reference step of that motor.
#[derive(Debug, Clone)]
pub(super) struct PendingPrediction {
    since_t_s: f64,
    /// The gain write, awaited: a step is predicted only once the robot confirmed the gains.
    sent: Awaited,
    model: ident::MotorModel,
    terms: Vec<String>,
    kp: f64,
    ki: f64,
}

impl Session {
    /// Writes `gains` (per motor index: the design's name, kp, ki) as a C header into the
    /// recordings folder (`tuned_gains.h`), designed on the session's analysis; gives its path.
    /// `None` without an analysis of those motors.
    pub fn export_c_header(
        &self,
        gains: &[(usize, String, f64, f64)],
        target: &crate::analysis::tune::Target,
    ) -> Option<std::io::Result<std::path::PathBuf>> {
        let outcome = self.analysis.outcome()?;
        let motors = &outcome.report.motors;
        let header: Vec<crate::c_header::HeaderMotor> = gains
            .iter()
            .filter_map(|(m, design, kp, ki)| {
                let a = motors.iter().find(|a| a.motor == *m)?;
                Some(crate::c_header::header_motor(a, design, (*kp, *ki), target))
            })
            .collect();
        if header.is_empty() {
            return None;
        }
        let anti_windup = self.store.params.is_none_or(|p| p.anti_windup);
        let source = crate::c_header::HeaderSource {
            command: "the window's Tune panel".into(),
            files: outcome.report.runs.iter().map(|r| r.name.clone()).collect(),
            anti_windup,
        };
        let path = self.recordings_dir.join("tuned_gains.h");
        Some(
            std::fs::create_dir_all(&self.recordings_dir)
                .and_then(|()| std::fs::write(&path, crate::c_header::c_header(&header, &source)))
                .map(|()| path),
        )
    }

    /// Gains `kp`, `ki` went to `motor` (the write `sent`) from a design on `model`: once the
    /// robot confirms them, the next reference step of that motor gets a prediction (stored,
    /// recorded, drawn under the step).
    pub(super) fn expect_step(
        &mut self,
        motor: protocol::Wheel,
        sent: Awaited,
        model: ident::MotorModel,
        terms: Vec<String>,
        gains: (f64, f64),
    ) {
        let (kp, ki) = gains;
        if let Some(slot) = self.pending_predictions.get_mut(motor.index()) {
            *slot = Some(PendingPrediction { since_t_s: self.store.last_t_s(), sent, model, terms, kp, ki });
        }
    }

    /// Designs gains for `motor` on its fitted extended model, on a thread of its own;
    /// [`poll_design`](Self::poll_design) takes the result. `false` (nothing started) without
    /// an analysis of that motor, or while another design runs.
    pub fn propose_gains(&mut self, motor: protocol::Wheel, target: crate::analysis::tune::Target) -> bool {
        if self.design.is_some() {
            return false;
        }
        let analysed = self.analysis.outcome().and_then(|o| o.report.motors.iter().find(|a| a.motor == motor.index()));
        let Some(a) = analysed else {
            return false;
        };
        match DesignJob::start(motor, a.extended.clone(), target, self.waker.clone()) {
            Ok(job) => {
                self.design = Some(job);
                true
            }
            Err(e) => {
                self.analysis.note(JobError::CannotStart { reason: e.to_string() });
                false
            }
        }
    }

    /// The motor a design runs for now.
    pub fn designing(&self) -> Option<protocol::Wheel> {
        self.design.as_ref().map(DesignJob::motor)
    }

    /// The gains of a design that has just finished, with its motor; never waits.
    pub fn poll_design(&mut self) -> Option<(protocol::Wheel, crate::analysis::tune::Gains)> {
        let result = self.design.as_ref()?.poll()?;
        let job = self.design.take()?;
        match result {
            Ok(g) => Some((job.motor(), g)),
            Err(e) => {
                self.analysis.note(e);
                None
            }
        }
    }

    /// Sends gains from the Tune panel to `motor` through the gate, judged for the panel's
    /// step `target` (see [`send_gains`](Self::send_gains)), and, when they went and the session has a model of
    /// it, awaits its next reference step to predict it.
    pub fn send_tuned(
        &mut self,
        motor: protocol::Wheel,
        (kp, ki): (f64, f64),
        target: &crate::analysis::tune::Target,
        force: bool,
    ) -> super::Gated {
        let gated = self.send_gains(motor, kp, ki, force, Some(target));
        let model = self.analysis.outcome().and_then(|o| {
            o.report.motors.iter().find(|a| a.motor == motor.index()).map(|a| (a.extended.clone(), a.term_labels()))
        });
        if let (Some(sent), Some((model, terms))) = (gated.sent, model) {
            self.expect_step(motor, sent, model, terms, (kp, ki));
        }
        gated
    }

    /// Predicts each awaited step once it has begun (call after each drain).
    pub fn poll_predictions(&mut self) {
        for wheel in protocol::Wheel::ALL {
            let m = wheel.index();
            let Some(p) = &self.pending_predictions[m] else { continue };
            let answers = self.answers(&p.sent);
            if answers.failed > 0 {
                // Gains the robot did not take predict nothing it will do.
                self.pending_predictions[m] = None;
                let t = self.store.last_t_s();
                self.store.note(t, format!("{}: the gains were not confirmed, so no step is predicted", wheel.label()));
                continue;
            }
            if !answers.all_confirmed() {
                continue;
            }
            let step = self.store.markers.iter().find_map(|mk| match mk.kind {
                crate::store::MarkerKind::Reference { motor, from, to } if motor == wheel && mk.t_s > p.since_t_s => {
                    Some((mk.t_s, f64::from(from), f64::from(to)))
                }
                _ => None,
            });
            let Some((t_s, from, to)) = step else { continue };
            let pred =
                crate::analysis::tune::prediction(&p.model, p.terms.clone(), wheel, (t_s, from, to), (p.kp, p.ki));
            self.pending_predictions[m] = None;
            self.take_station(crate::recorded::StationRecord::Prediction(Box::new(pred)));
        }
    }
}
