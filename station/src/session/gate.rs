//! The gate on the session's side: gains go to the robot only past it, or forced, and every
//! judgement is recorded (`/station/gate`) with what became of the gains.

use super::{Awaited, Session};
use crate::analysis::gate::{self, GateCheck, GateDecision, GateLimits, GateModel, GateRecord};
use crate::analysis::tune::Target;
use crate::link::Command;
use crate::recorded::StationRecord;

/// Below this the reference in force is no step to judge by: the gate takes the design's
/// default step (0 → 8 rad/s) instead.
const SMALLEST_STEP_RAD_S: f64 = 1.0;

/// What the gate did with gains: the judgement, the decision, and the write when they went.
#[derive(Debug, Clone)]
pub struct Gated {
    pub check: GateCheck,
    pub decision: GateDecision,
    /// The gain write, to await; `None` when refused.
    pub sent: Option<Awaited>,
}

impl Session {
    /// The limits the gate holds gains to.
    pub fn gate_limits(&self) -> GateLimits {
        self.gate_limits
    }

    /// Sets the gate's limits (a setting of the window, an option of the command line).
    pub fn set_gate_limits(&mut self, limits: GateLimits) {
        self.gate_limits = limits;
    }

    /// The model the gate judges `motor`'s gains by from now on: a fit of recordings made
    /// elsewhere (`tune --verify`), before the session's own analysis.
    pub fn set_gate_model(&mut self, motor: protocol::Wheel, model: ident::MotorModel) {
        self.gate_models[motor.index()] = Some(model);
    }

    /// Judges `kp`, `ki` for `motor` on the best model the session has of it: the extended
    /// model its analysis fitted, else the built-in model of the lab's robot. The step judged
    /// is from rest to the motor's reference in force (or 0 → 8 rad/s where it is about 0).
    pub fn judge_gains(&self, motor: protocol::Wheel, kp: f64, ki: f64) -> GateCheck {
        let reference = self.store.params.map_or(0.0, |p| f64::from(p.reference_rad_s[motor.index()]));
        let target = if reference.abs() >= SMALLEST_STEP_RAD_S {
            Target { from_rad_s: 0.0, to_rad_s: reference, ..Target::default() }
        } else {
            Target::default()
        };
        self.judge_gains_for(motor, kp, ki, &target)
    }

    /// [`judge_gains`](Self::judge_gains) for the step `target`.
    pub fn judge_gains_for(&self, motor: protocol::Wheel, kp: f64, ki: f64, target: &Target) -> GateCheck {
        let fitted = self.gate_models[motor.index()].clone().or_else(|| {
            self.analysis
                .outcome()
                .and_then(|o| o.report.motors.iter().find(|a| a.motor == motor.index()))
                .map(|a| a.extended.clone())
        });
        let (model, source) = match fitted {
            Some(m) => (m, GateModel::Fitted),
            None => (gate::built_in(motor), GateModel::BuiltIn),
        };
        gate::check(motor, &model, source, (kp, ki), target, &self.gate_limits)
    }

    /// Sends gains to `motor` through the gate: sent when they pass or when `force` says to
    /// send them anyway; refused (nothing sent) otherwise. The judgement is recorded either
    /// way, forced gains as forced.
    /// Judged for the step `target` where one is given (the Tune panel's), else as
    /// [`judge_gains`](Self::judge_gains) judges.
    pub fn send_gains(
        &mut self,
        motor: protocol::Wheel,
        kp: f64,
        ki: f64,
        force: bool,
        target: Option<&Target>,
    ) -> Gated {
        let check = match target {
            Some(t) => self.judge_gains_for(motor, kp, ki, t),
            None => self.judge_gains(motor, kp, ki),
        };
        let decision = match (check.passed(), force) {
            (true, _) => GateDecision::Sent,
            (false, true) => GateDecision::Forced,
            (false, false) => GateDecision::Refused,
        };
        self.record_gate(&check, decision);
        let sent = (decision != GateDecision::Refused)
            .then(|| self.send_all(&[Command::SetGains { motor: motor.into(), kp: kp as f32, ki: ki as f32 }]));
        Gated { check, decision, sent }
    }

    /// Records a judgement and what became of the gains (`/station/gate`).
    fn record_gate(&mut self, check: &GateCheck, decision: GateDecision) {
        self.take_station(StationRecord::Gate(Box::new(GateRecord { decision, check: check.clone() })));
    }

    /// The gate over a batch of writes (the command line's): every gain write judged, per
    /// wheel. `Ok` with each judgement and its decision when the batch may go (all pass, or
    /// `force`), recorded as sent or forced; the caller then sends the batch. `Err` with the
    /// refused judgements otherwise, recorded as refused: nothing of the batch is to be sent.
    /// Judged for the step `target`, or as [`judge_gains`](Self::judge_gains) judges.
    pub fn gate_batch(
        &mut self,
        cmds: &[Command],
        force: bool,
        target: Option<&Target>,
    ) -> Result<Vec<(GateCheck, GateDecision)>, Vec<GateCheck>> {
        let checks: Vec<GateCheck> = cmds
            .iter()
            .filter_map(|c| match *c {
                Command::SetGains { motor, kp, ki } => Some((motor, kp, ki)),
                _ => None,
            })
            .flat_map(|(motor, kp, ki)| {
                protocol::Wheel::ALL
                    .into_iter()
                    .filter(move |w| motor.includes(w.index()))
                    .map(move |w| (w, f64::from(kp), f64::from(ki)))
            })
            .map(|(w, kp, ki)| match target {
                Some(t) => self.judge_gains_for(w, kp, ki, t),
                None => self.judge_gains(w, kp, ki),
            })
            .collect();
        if !force && checks.iter().any(|c| !c.passed()) {
            let refused: Vec<GateCheck> = checks.into_iter().filter(|c| !c.passed()).collect();
            for c in &refused {
                self.record_gate(c, GateDecision::Refused);
            }
            return Err(refused);
        }
        let judged: Vec<(GateCheck, GateDecision)> = checks
            .into_iter()
            .map(|c| {
                let d = if c.passed() { GateDecision::Sent } else { GateDecision::Forced };
                (c, d)
            })
            .collect();
        for (c, d) in &judged {
            self.record_gate(c, *d);
        }
        Ok(judged)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::Event;
    use crate::session::Pace;
    use protocol::Wheel;

    fn stepped_session() -> Session {
        let mut s = Session::new(std::sync::Arc::new(|| {}));
        crate::session::attach_stepped(&mut s, model::EffectsSpec::lab());
        s.wait_for_robot(Pace::Stepped, std::time::Duration::from_secs(5));
        s
    }

    fn settle(s: &mut Session) {
        for _ in 0..30 {
            s.pump(Pace::Stepped);
        }
    }

    /// Gains past a limit are not sent; forced, they are, and the recording says which was
    /// which, as a replay reads it back.
    #[test]
    fn refused_gains_stay_off_the_robot_and_forced_ones_are_recorded_as_forced() {
        let dir = std::env::temp_dir().join(format!("gs-gate-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("gate.mcap");
        let mut s = stepped_session();
        s.start_recording_to(&path);
        let kp = |s: &Session| s.store().params.map(|p| p.kp[0]);
        let before = kp(&s);

        let refused = s.send_gains(Wheel::Left, 8.0, 10.0, false, None);
        settle(&mut s);
        assert_eq!(refused.decision, GateDecision::Refused);
        assert!(refused.sent.is_none() && !refused.check.passed(), "{:?}", refused.check);
        assert_eq!(refused.check.model, GateModel::BuiltIn, "no fit of this robot yet");
        assert!(!s.store().commands.iter().any(|c| matches!(c.cmd, Command::SetGains { .. })), "nothing sent");
        assert_eq!(kp(&s), before);

        let forced = s.send_gains(Wheel::Left, 8.0, 10.0, true, None);
        settle(&mut s);
        assert_eq!(forced.decision, GateDecision::Forced);
        assert_eq!(kp(&s), Some(8.0), "forced gains reach the robot");

        let lab = s.send_gains(Wheel::Left, 3.98, 10.0, false, None);
        settle(&mut s);
        assert_eq!(lab.decision, GateDecision::Sent);
        assert_eq!(kp(&s), Some(3.98));
        let decisions: Vec<GateDecision> = s.store().gate.iter().map(|(_, g)| g.decision).collect();
        assert_eq!(decisions, [GateDecision::Refused, GateDecision::Forced, GateDecision::Sent]);

        s.stop_recording();
        let read = crate::record::read::read_messages(&path).unwrap();
        let back: Vec<GateRecord> = read
            .messages
            .iter()
            .filter(|m| m.topic == protocol::contract::names::GATE)
            .filter_map(crate::record::read::to_inbound)
            .filter_map(|i| match i.event {
                Event::Recorded(StationRecord::Gate(g)) => Some(*g),
                _ => None,
            })
            .collect();
        let recorded: Vec<GateDecision> = back.iter().map(|g| g.decision).collect();
        assert_eq!(recorded, decisions, "the recording keeps every judgement");
        assert_eq!(back[1].check.kp, 8.0);
        assert!(back[1].check.breaches.iter().any(|b| matches!(b, crate::analysis::gate::Breach::PhaseMargin { .. })));
        let _ = std::fs::remove_dir_all(dir);
    }

    /// A batch with one refused write sends nothing; the limits are the session's settings.
    #[test]
    fn a_batch_goes_whole_or_not_at_all_and_the_limits_are_settings() {
        let mut s = stepped_session();
        let batch = [
            Command::SetGains { motor: protocol::Motor::Right, kp: 3.6, ki: 6.9 },
            Command::SetGains { motor: protocol::Motor::Left, kp: 0.3, ki: 60.0 },
        ];
        let refused = s.gate_batch(&batch, false, None).unwrap_err();
        assert_eq!(refused.len(), 1);
        assert_eq!(refused[0].motor, Wheel::Left);
        let judged = s.gate_batch(&batch, true, None).unwrap();
        let decisions: Vec<GateDecision> = judged.iter().map(|(_, d)| *d).collect();
        assert_eq!(decisions, [GateDecision::Sent, GateDecision::Forced]);
        // Both wheels judged for a write to both.
        let both = [Command::SetGains { motor: protocol::Motor::Both, kp: 3.0, ki: 8.0 }];
        assert_eq!(s.gate_batch(&both, false, None).unwrap().len(), 2);
        s.set_gate_limits(crate::analysis::gate::GateLimits { min_phase_margin_deg: 89.0, ..Default::default() });
        assert!(s.gate_batch(&both, false, None).is_err(), "a stricter limit refuses them");
    }
}
