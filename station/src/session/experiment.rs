//! The session's side of an experiment: starting one (refused before anything is sent),
//! moving it on, aborting it, and what is said when it ends. The plan and the run's
//! machinery are in [`crate::experiment`]; only the session writes its own fields.

use protocol::Motor;

use super::Session;
use crate::experiment::plan::Plan;
use crate::experiment::{ExperimentEnd, Refusal, Run, metadata};
use crate::link::Command;
use crate::store::LinkState;

impl Session {
    /// Checks that this session can run `plan` before anything is sent.
    pub fn preflight(&self, plan: &Plan) -> Result<(), Refusal> {
        let link = self.link().ok_or_else(|| Refusal::NotConnected("no link".into()))?;
        if link.is_read_only() {
            return Err(Refusal::Replay);
        }
        if link.is_legacy() {
            return Err(Refusal::Legacy);
        }
        match &self.store().link {
            LinkState::Failed(why) | LinkState::Lost(why) => return Err(Refusal::NotConnected(why.clone())),
            LinkState::Mismatch { robot } => return Err(Refusal::OldRobot { robot: *robot }),
            _ => {}
        }
        match link.robot_protocol() {
            None => Err(Refusal::NoHello),
            Some(v) if plan.open_loop() && v < 2 => Err(Refusal::OldRobot { robot: v }),
            Some(_) => Ok(()),
        }
    }

    /// Starts `plan` on `motor`, after [`preflight`](Self::preflight): nothing is sent or recorded when it is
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
            s.experiment_end = Some(ExperimentEnd::Refused(why.clone()));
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
        if let Err(why) = self.preflight(&plan) {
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
            let reason = match self.record_end() {
                Some(super::RecordEnd::NotStarted(why)) => why.to_string(),
                _ => "no reason given".into(),
            };
            return refused(self, Refusal::NotRecording { reason });
        }
        self.add_metadata("experiment", metadata(&plan, motor));
        self.experiment_end = None;
        let robot = self.link().and_then(|l| l.robot_protocol());
        self.experiment = Some(Run::start(self.store(), robot, plan, motor, stop_after_s));
        Ok(())
    }

    /// Ends the running experiment at the next poll (0 V and references 0 follow).
    pub fn abort_experiment(&mut self) {
        if let Some(run) = &mut self.experiment {
            run.abort("aborted");
        }
    }

    /// Moves the running experiment on (call after each drain): sends what it found due and
    /// records the responses it measured; when it has ended, stops the recording it started
    /// and says how it went.
    pub fn poll_experiment(&mut self) {
        let Some(mut run) = self.experiment.take() else { return };
        let due = run.poll(self.store());
        for c in due.commands {
            self.send(c);
        }
        for f in due.responses {
            self.record_frequency_response(f);
        }
        let Some(outcome) = run.outcome().cloned() else {
            self.experiment = Some(run);
            return;
        };
        // The segments as run, on the recording's clock, before it closes.
        self.add_metadata("experiment", crate::experiment::metadata_ended(run.plan(), run.motor(), &outcome));
        if std::mem::take(&mut self.experiment_recording) {
            self.stop_recording();
        }
        self.experiment_end = Some(ExperimentEnd::Ended { plan: run.plan().kind, outcome });
    }

    /// The references the last experiment found, if it ended with others (an early stop sets
    /// 0): what [`Session::restore_references`] would send.
    pub fn restorable_references(&self) -> Option<[f32; 2]> {
        self.last_experiment().filter(|o| o.held_rad_s != o.references_rad_s).map(|o| o.held_rad_s)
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
        if let Some(ExperimentEnd::Ended { outcome, .. }) = &mut self.experiment_end {
            outcome.references_rad_s = held;
        }
        true
    }

    /// The link is going away under a running experiment: nothing more can be sent, so the
    /// robot's watchdog stops an open-loop motor within 500 ms.
    pub(crate) fn drop_experiment(&mut self) {
        if let Some(run) = self.experiment.take() {
            self.experiment_end = Some(ExperimentEnd::LinkClosed { plan: run.plan().kind });
            self.experiment_recording = false;
        }
    }
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::AtomicBool;
    use std::time::Duration;

    use super::*;
    use crate::experiment::plan;
    use crate::link::{Clock, LinkConfig, LinkHandle, Source};
    use crate::session::Pace;
    use model::EffectsSpec;

    fn session() -> Session {
        let source =
            Source::Sim { effects: EffectsSpec::lab(), seed: 9, clock: Clock::Stepped, demo: false, track: None };
        let config = LinkConfig { source, legacy: None };
        let mut s = Session::new(std::sync::Arc::new(|| {}));
        s.attach(LinkHandle::stepped(config.clone()).unwrap(), config);
        // A folder per session: tests run side by side, and two experiments ending in the same
        // second would otherwise share a folder and a file name.
        static SESSIONS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = SESSIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        s.set_recordings_dir(std::env::temp_dir().join(format!("gs-exp-unit-{}-{n}", std::process::id())));
        s.wait_for_robot(Pace::Stepped, Duration::from_secs(5));
        s
    }

    /// Pumps the stepped robot until `done` holds (at most a few seconds of robot time).
    fn pump_until(s: &mut Session, done: impl Fn(&Session) -> bool) {
        for _ in 0..400 {
            if done(s) {
                return;
            }
            s.pump(Pace::Stepped);
        }
        panic!("the robot never got there: {:?}", s.store().params);
    }

    /// An abort leaves the robot still: 0 V, then references 0 on the run's motor (not the
    /// 8 rad/s held before, which would spin the wheel straight back up); the other motor
    /// keeps its reference; the old one goes back only when asked.
    #[test]
    fn an_abort_ends_with_references_zero_and_restoring_is_asked_for() {
        let mut s = session();
        s.send(Command::SetReference { motor: Motor::Both, rad_s: 8.0 });
        pump_until(&mut s, |s| s.store().params.is_some_and(|p| p.reference_rad_s == [8.0, 8.0]));
        s.start_experiment(Plan::new(plan::PlanKind::Ramp, 3.0), Motor::Left, None, None).unwrap();
        for _ in 0..20 {
            s.pump(Pace::Stepped);
            s.poll_experiment();
        }
        s.abort_experiment();
        let never = AtomicBool::new(false);
        let outcome = s.run_experiment_to_end(Pace::Stepped, &never, |_| {}).unwrap();
        assert!(!outcome.completed && outcome.restored, "{outcome:?}");
        assert_eq!(outcome.references_rad_s, [0.0, 8.0]);
        assert_eq!(outcome.held_rad_s, [8.0, 8.0]);
        pump_until(&mut s, |s| s.store().params.is_some_and(|p| p.reference_rad_s == [0.0, 8.0]));
        match s.experiment_end() {
            Some(ExperimentEnd::Ended { plan, outcome: o }) => {
                assert_eq!(*plan, plan::PlanKind::Ramp);
                assert_eq!((o.held_rad_s, o.references_rad_s), ([8.0, 8.0], [0.0, 8.0]));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(s.restorable_references(), Some([8.0, 8.0]));
        assert!(s.restore_references());
        pump_until(&mut s, |s| s.store().params.is_some_and(|p| p.reference_rad_s == [8.0, 8.0]));
        assert_eq!(s.restorable_references(), None, "restored once, nothing left to restore");
        assert!(!s.restore_references());
        let _ = std::fs::remove_dir_all(s.recordings_dir());
    }

    /// Typed outcomes (#22): a second start is refused as such, and the recording the run
    /// made ends as a typed `Saved` the command line checks, not a sentence it parses.
    #[test]
    fn a_second_start_is_refused_and_the_recording_ends_typed() {
        let mut s = session();
        s.start_experiment(Plan::new(plan::PlanKind::Ramp, 2.0), Motor::Left, None, None).unwrap();
        let again = s.start_experiment(Plan::new(plan::PlanKind::Ramp, 2.0), Motor::Left, None, None);
        assert!(matches!(again, Err(Refusal::AlreadyRunning)), "{again:?}");
        s.abort_experiment();
        let never = AtomicBool::new(false);
        s.run_experiment_to_end(Pace::Stepped, &never, |_| {}).unwrap();
        match s.last_recording() {
            Some(Ok(saved)) => {
                assert!(saved.messages > 0 && saved.path.exists(), "{saved:?}");
                assert_eq!(s.last_saved(), Some(saved.path.as_path()));
            }
            other => panic!("{other:?}"),
        }
        let _ = std::fs::remove_dir_all(s.recordings_dir());
    }

    /// The segments are recorded as the run entered them, on the recording's clock, and a
    /// comparison aligns the recording at each: the ramp's reverse half starts where the
    /// voltage turns negative.
    #[test]
    fn the_segments_as_run_are_recorded_and_align_a_comparison() {
        use crate::compare::{Align, Input, compare_each};
        let mut s = session();
        s.start_experiment(Plan::new(plan::PlanKind::Ramp, 2.0), Motor::Left, None, None).unwrap();
        let never = AtomicBool::new(false);
        let outcome = s.run_experiment_to_end(Pace::Stepped, &never, |_| {}).unwrap();
        let names: Vec<&str> = outcome.segments.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["ramp forward", "ramp reverse"]);
        let path = match s.last_recording() {
            Some(Ok(saved)) => saved.path.clone(),
            other => panic!("{other:?}"),
        };
        let input = Input::load(&path).unwrap();
        assert_eq!(input.segments.len(), 2, "{:?}", input.segments);
        for ((name, t), (read, t_read)) in outcome.segments.iter().zip(&input.segments) {
            assert_eq!(name, read);
            assert!((t - t_read).abs() < 0.002, "{name}: {t} recorded as {t_read}");
        }
        let forward: Align = "segment:ramp forward".parse().unwrap();
        let c = compare_each(
            &[input.clone(), input.clone()],
            &[None, Some("segment:reverse".parse().unwrap())],
            &forward,
            protocol::Wheel::Left,
        );
        let t0: Vec<f64> = c.runs.iter().map(|r| r.t0_s.unwrap()).collect();
        assert!((t0[0] - input.segments[0].1).abs() <= 0.011 && (t0[1] - input.segments[1].1).abs() <= 0.011, "{t0:?}");
        // The voltage turns negative within a few ticks of the reverse segment's start.
        let k = input.t_s.partition_point(|&t| t < t0[1]);
        let u = &input.voltage_v[0];
        assert!(u[k.saturating_sub(3)] >= 0.0, "still forward just before: {}", u[k.saturating_sub(3)]);
        let turned = (k..u.len()).find(|&j| u[j] < -0.01).unwrap();
        assert!(input.t_s[turned] - t0[1] <= 0.1, "turned {} s after", input.t_s[turned] - t0[1]);
        let _ = std::fs::remove_dir_all(s.recordings_dir());
    }

    /// The staircase moves on once a level is steady (after 1.5 s), so the run is shorter
    /// than its 3 s-per-level bound, every level still held its minimum, and the end is safe.
    #[test]
    fn staircase_levels_end_once_steady_but_not_before_their_minimum() {
        let mut s = session();
        let plan = Plan::new(plan::PlanKind::Staircase, 3.0);
        let bound_s = plan.duration_s;
        s.start_experiment(plan, Motor::Left, None, None).unwrap();
        let start = s.store().last_t_s();
        let never = AtomicBool::new(false);
        let outcome = s.run_experiment_to_end(Pace::Stepped, &never, |_| {}).unwrap();
        assert!(outcome.completed && outcome.restored, "{outcome:?}");
        let took_s = s.store().last_t_s() - start;
        assert!(took_s < 0.9 * bound_s, "{took_s} s of at most {bound_s}");
        // Level changes on the wire: every non-zero level lasted at least 1.5 s.
        let u = s.store().series.trace(crate::store::Signal::Voltage(0)).values();
        let t = &s.store().series.t_s;
        let mut runs: Vec<(f32, f64)> = Vec::new();
        for (k, v) in u.iter().enumerate() {
            match runs.last_mut() {
                Some((lv, len)) if lv == v => *len += t[k] - t[k.saturating_sub(1)],
                _ => runs.push((*v, 0.0)),
            }
        }
        // The plan's levels (multiples of 0.25 V), not the PI's output once the loop closed.
        let levels: Vec<&(f32, f64)> = runs.iter().filter(|(v, _)| *v != 0.0 && (v * 4.0).fract() == 0.0).collect();
        assert_eq!(levels.len(), 24, "12 levels each way: {runs:?}");
        assert!(levels.iter().all(|(_, len)| *len >= plan::STAIR_MIN_HOLD_S - 0.05), "{levels:?}");
        let _ = std::fs::remove_dir_all(s.recordings_dir());
    }
}
