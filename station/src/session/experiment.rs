//! The session's side of an experiment: starting one (refused before anything is sent),
//! moving it on, aborting it, and what is said when it ends. The plan and the run's
//! machinery are in [`crate::experiment`]; only the session writes its own fields.

use protocol::Motor;

use super::Session;
use crate::experiment::plan::Plan;
use crate::experiment::{Outcome, Refusal, Run, metadata, preflight};
use crate::link::Command;

impl Session {
    /// Starts `plan` on `motor`, after [`preflight`]: nothing is sent or recorded when it is
    /// refused. Records to `record_to`, or (if nothing is being recorded) into the recordings
    /// folder; the plan goes into the recording's metadata.
    pub fn start_experiment(
        &mut self,
        plan: Plan,
        motor: Motor,
        stop_after_s: Option<f64>,
        record_to: Option<&std::path::Path>,
    ) -> Result<(), Refusal> {
        let refused = |s: &mut Session, why: Refusal| {
            s.experiment_note = Some(format!("not started: {why}; nothing was sent"));
            Err(why)
        };
        if self.experiment.is_some() {
            return refused(self, Refusal::AlreadyRunning);
        }
        // A plan for the robot's own generator goes out as levels to a robot that has none.
        let plan = match self.link().and_then(|l| l.robot_protocol()) {
            Some(robot) => plan.adapted_to(robot),
            None => plan,
        };
        if let Err(why) = preflight(self, &plan) {
            return refused(self, why);
        }
        match record_to {
            Some(path) => {
                self.stop_recording();
                self.start_recording_to(path);
                self.experiment_recording = true;
            }
            None if self.recording().is_none() => {
                self.start_recording();
                self.experiment_recording = true;
            }
            None => self.experiment_recording = false,
        }
        if self.recording().is_none() {
            let reason = self.record_note.clone().unwrap_or_else(|| "no reason given".into());
            return refused(self, Refusal::NotRecording { reason });
        }
        self.add_metadata("experiment", metadata(&plan, motor));
        self.experiment_note = None;
        self.experiment = Some(Run::start(self, plan, motor, stop_after_s));
        Ok(())
    }

    /// Ends the running experiment at the next poll (0 V and references 0 follow).
    pub fn abort_experiment(&mut self) {
        if let Some(run) = &mut self.experiment {
            run.abort("aborted");
        }
    }

    /// Moves the running experiment on (call after each drain); when it has ended, stops the
    /// recording it started and says how it went.
    pub fn poll_experiment(&mut self) {
        let Some(mut run) = self.experiment.take() else { return };
        let Some(outcome) = run.poll(self).cloned() else {
            self.experiment = Some(run);
            return;
        };
        if std::mem::take(&mut self.experiment_recording) {
            self.stop_recording();
        }
        let plan = run.plan().kind;
        self.experiment_note = Some(match (&outcome.stopped_because, outcome.restored) {
            (None, true) => format!("{plan}: ran to its end; 0 V and the references before it were confirmed"),
            (Some(why), true) => format!(
                "{plan}: stopped ({why}); 0 V and references 0 were confirmed, so the wheels stay still{}",
                restorable(&outcome).map(|r| format!(" (not restored: {r}, as before it)")).unwrap_or_default()
            ),
            (why, false) => format!(
                "{plan}: {}the robot did not confirm the return to 0 V and its references: check it (its watchdog \
                 stops an open-loop motor 500 ms after the station goes quiet)",
                why.as_ref().map(|w| format!("stopped ({w}); ")).unwrap_or_default()
            ),
        });
        self.last_experiment = Some(outcome);
    }

    /// The references the last experiment found, if it ended with others (an early stop sets
    /// 0): what [`Session::restore_references`] would send.
    pub fn restorable_references(&self) -> Option<[f32; 2]> {
        self.last_experiment.as_ref().filter(|o| o.held_rad_s != o.references_rad_s).map(|o| o.held_rad_s)
    }

    /// Sends the references held before the last experiment, on the user's explicit request
    /// after an early stop; `false` (nothing sent) when there is nothing to restore or no
    /// robot to command.
    pub fn restore_references(&mut self) -> bool {
        let Some(held) = self.restorable_references() else { return false };
        if !self.can_command() {
            return false;
        }
        for (i, m) in [Motor::Left, Motor::Right].into_iter().enumerate() {
            self.send(Command::SetReference { motor: m, rad_s: held[i] });
        }
        if let Some(o) = &mut self.last_experiment {
            o.references_rad_s = held;
        }
        true
    }

    /// The link is going away under a running experiment: nothing more can be sent, so the
    /// robot's watchdog stops an open-loop motor within 500 ms.
    pub(crate) fn drop_experiment(&mut self) {
        if let Some(run) = self.experiment.take() {
            self.experiment_note = Some(format!(
                "{}: ended by closing the link; the robot's watchdog stops an open-loop motor within 500 ms",
                run.plan().kind
            ));
            self.experiment_recording = false;
        }
    }
}

/// "motor 1 12.0 rad/s, motor 2 8.0 rad/s" for the references an early stop set to 0.
fn restorable(o: &Outcome) -> Option<String> {
    let changed: Vec<String> = (0..2)
        .filter(|&i| o.held_rad_s[i] != o.references_rad_s[i])
        .map(|i| format!("motor {} {:.1} rad/s", i + 1, o.held_rad_s[i]))
        .collect();
    (!changed.is_empty()).then(|| changed.join(", "))
}
