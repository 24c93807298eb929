//! Every effect's verdict (named, undecided, not seen), the runs that disagree with each other,
//! and the look-alike that one steady speed cannot tell apart: what the analysis says about
//! what it did *not* name, so that no effect is dropped in silence.

use alloc::format;
use alloc::string::String;
use alloc::vec::Vec;

use super::findings::{self, Coverage};
use super::fit::Term;
use super::select::Rejection;
use super::sim::Series;
use super::{Finding, Undecided};

/// What the analysis concluded about one effect of the catalogue on one motor: every effect
/// gets one, so none is dropped in silence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// A finding, with its interval (see [`crate::MotorAnalysis::findings`]).
    Named,
    /// The runs could neither confirm nor rule it out; the reason says what would decide it.
    Undecided,
    /// Tested and not there: the reason gives the statistic that rules it out.
    NotSeen,
}

impl Verdict {
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Named => "named",
            Verdict::Undecided => "undecided",
            Verdict::NotSeen => "not seen",
        }
    }
}

/// One effect's verdict on one motor, with the reason and the number behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct Considered {
    pub effect: &'static str,
    /// 0 = motor 1 (left).
    pub motor: usize,
    pub verdict: Verdict,
    /// For a named effect its evidence; otherwise why it is undecided, or the test that rules it out.
    pub reason: String,
    /// For an undecided effect, the experiment that would decide it.
    pub suggestion: Option<String>,
    /// What the effect explains, rad/s RMS (where it was measured), against the floor.
    pub explained_rms_rad_s: Option<f64>,
    pub floor_rad_s: f64,
}

/// Two runs at one voltage that settled at different speeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Disagreement {
    pub voltage_v: f64,
    /// Indices into the runs given to [`crate::analyse_motor`], and the speed each settled at.
    pub runs: [usize; 2],
    pub speeds_rad_s: [f64; 2],
}

impl Disagreement {
    /// What a student reads, with the runs' names.
    pub fn sentence(&self, motor: usize, names: [&str; 2]) -> String {
        format!(
            "these runs disagree: motor {} at {:.1} V reached {:.1} rad/s in {} and {:.1} rad/s in {} — the battery or \
             the load changed between them (another session?), so no one model fits both: analyse each session's runs \
             apart",
            motor + 1,
            self.voltage_v,
            self.speeds_rad_s[0],
            names[0],
            self.speeds_rad_s[1],
            names[1]
        )
    }
}

/// Voltages this close are the same level.
const SAME_LEVEL_V: f64 = 0.15;
/// Settled speeds differing by more than this share (and five floors) disagree.
const DISAGREE_SHARE: f64 = 0.1;

/// Each run's settled levels `(|v|, |ω|)`: its steady seconds, grouped by voltage.
fn settled_levels(s: &Series, floor_rad_s: f64) -> Vec<(f64, f64)> {
    let mut groups: Vec<(f64, f64, usize)> = Vec::new();
    for findings::Level { voltage_v: v, speed_rad_s: w, .. } in findings::steady_levels(s, floor_rad_s) {
        match groups.iter_mut().find(|g| (g.0 / g.2 as f64 - v).abs() <= SAME_LEVEL_V) {
            Some(g) => {
                g.0 += v;
                g.1 += w;
                g.2 += 1;
            }
            None => groups.push((v, w, 1)),
        }
    }
    groups.into_iter().filter(|g| g.2 >= 2).map(|(v, w, n)| (v / n as f64, w / n as f64)).collect()
}

/// Pairs of runs that held one voltage and settled at clearly different speeds.
pub fn disagreements(runs: &[Series], floor_rad_s: f64) -> Vec<Disagreement> {
    let levels: Vec<Vec<(f64, f64)>> = runs.iter().map(|s| settled_levels(s, floor_rad_s)).collect();
    let mut out: Vec<Disagreement> = Vec::new();
    for i in 0..runs.len() {
        for j in i + 1..runs.len() {
            for &(vi, wi) in &levels[i] {
                for &(vj, wj) in &levels[j] {
                    let gap = (wi - wj).abs();
                    let same = (vi - vj).abs() <= SAME_LEVEL_V;
                    if !same || gap <= DISAGREE_SHARE * wi.max(wj) || gap <= 5.0 * floor_rad_s {
                        continue;
                    }
                    let v = 0.5 * (vi + vj);
                    if out.iter().any(|d| (d.voltage_v - v).abs() <= SAME_LEVEL_V && d.runs[0] == i) {
                        continue;
                    }
                    out.push(Disagreement { voltage_v: v, runs: [i, j], speeds_rad_s: [wi, wj] });
                }
            }
        }
    }
    out
}

/// A vibration is told from the eccentric wheel only where the wheel turns at speeds whose
/// rotation frequencies differ from it by more than this share.
const LOOKALIKE_SHARE: f64 = 0.1;
/// Samples over which the wheel's rotation rate is read (half a second at 10 ms).
const HALF_SECOND: usize = 50;

/// At one steady speed a ripple locked to the wheel's angle and one locked to the clock are the
/// same signal. Where either was named at a frequency the wheel turns at for most of the runs
/// (its rotation frequency, or twice it, within [`LOOKALIKE_SHARE`]), neither cause is named:
/// the vibration and the eccentric wheel are both undecided, each saying that the ripple is
/// there and what it is, with the experiment that tells them apart. A student told "a
/// fixed-frequency vibration" would look for one that may not exist, and one told "an
/// eccentric wheel" might true a wheel that is round.
pub(crate) fn one_speed_lookalike(
    motor: usize,
    runs: &[Series],
    findings: &mut Vec<Finding>,
    undecided: &mut Vec<Undecided>,
) {
    // The wheel's rotation rate over each half second it turns: a PI's speed swings by ±10 %
    // from tick to tick about its reference, while the rate the angle advances at holds.
    let moving: Vec<f64> = runs
        .iter()
        .flat_map(|s| {
            s.speed_rad_s.chunks_exact(HALF_SECOND).map(|c| c.iter().map(|w| w.abs()).sum::<f64>() / c.len() as f64)
        })
        .map(|w| w / core::f64::consts::TAU)
        .filter(|rev_hz| *rev_hz > 0.05)
        .collect();
    if moving.is_empty() {
        return;
    }
    let param = |f: &Finding, name: &str| f.parameters.iter().find(|p| p.0 == name).map(|p| p.1);
    let is_ripple = |f: &Finding| f.effect == Term::TimeRipple.name() || f.effect == Term::SpeedRipple.name();
    let Some(f) = findings.iter().find(|f| is_ripple(f)) else { return };
    let near = |hz: f64, order: f64| {
        moving.iter().filter(|rev_hz| (order * **rev_hz - hz).abs() <= LOOKALIKE_SHARE * hz).count()
    };
    let hz = if f.effect == Term::TimeRipple.name() {
        let Some(hz) = param(f, "frequency_hz") else { return };
        hz
    } else {
        // The wheel's ripple at the mean rate it turns at: what a vibration would share.
        param(f, "order").unwrap_or(1.0) * moving.iter().sum::<f64>() / moving.len() as f64
    };
    let (order, count) =
        [(1.0, near(hz, 1.0)), (2.0, near(hz, 2.0))].into_iter().max_by_key(|c| c.1).unwrap_or((1.0, 0));
    if (count as f64) < 0.7 * moving.len() as f64 {
        return;
    }
    let speed_rad_s = hz / order * core::f64::consts::TAU;
    let n = motor + 1;
    let amplitude = param(f, "amplitude_rad_s").unwrap_or(0.0);
    let seen = format!(
        "the speed ripples by ±{amplitude:.2} rad/s at {hz:.2} Hz, {} the wheel's rotation frequency at the \
         {speed_rad_s:.1} rad/s these runs hold: at one speed a ripple locked to the wheel's angle (an eccentric \
         wheel) and one locked to the clock (a fixed-frequency vibration) are the same signal",
        if order == 1.0 { "exactly" } else { "twice" }
    );
    findings.retain(|f| !is_ripple(f));
    let suggestion = format!(
        "hold motor {n} at two different steady speeds for 10 s each (or analyse this run with the open-loop steps): \
         a ripple whose frequency follows the speed is the wheel, one that keeps its frequency is a vibration"
    );
    undecided.retain(|u| u.effect != Term::TimeRipple.name() && u.effect != Term::SpeedRipple.name());
    for (t, other) in [(Term::SpeedRipple, "a vibration"), (Term::TimeRipple, "the eccentric wheel")] {
        undecided.push(Undecided {
            effect: t.name(),
            motor,
            reason: format!("{seen}, so it may as well be {other}"),
            suggestion: suggestion.clone(),
        });
    }
}

/// `t` on `motor` undecided for `reason`, with the experiment that would decide it.
pub fn undecided_for(t: Term, motor: usize, reason: String, c: &Coverage) -> Undecided {
    Undecided { effect: t.name(), motor, reason, suggestion: findings::suggestion(t, motor + 1, c) }
}

/// Every term's verdict, in catalogue order, then quantization: named from the findings,
/// undecided from the undecided list, otherwise not seen with the test it failed.
/// At most this many steady levels leave too few, once one is held out, for a static curve.
const FEW_LEVELS: usize = 3;

pub(crate) fn considered(
    motor: usize,
    findings: &[Finding],
    undecided: &[Undecided],
    rejected: &[(Term, Rejection)],
    coverage: &Coverage,
    floor_rad_s: f64,
) -> Vec<Considered> {
    let entry = |effect: &'static str, verdict, reason: String, explained| Considered {
        effect,
        motor,
        verdict,
        reason,
        suggestion: None,
        explained_rms_rad_s: explained,
        floor_rad_s,
    };
    let mut out: Vec<Considered> = Term::ALL
        .iter()
        .map(|&t| {
            let name = t.name();
            if let Some(f) = findings.iter().find(|f| f.effect == name) {
                let explained = f.statistic.map(|s| s.explained_rms_rad_s);
                return entry(name, Verdict::Named, f.evidence.clone(), explained);
            }
            if let Some(u) = undecided.iter().find(|u| u.effect == name) {
                let suggestion = Some(u.suggestion.clone());
                return Considered { suggestion, ..entry(name, Verdict::Undecided, u.reason.clone(), None) };
            }
            match rejected.iter().find(|r| r.0 == t) {
                Some((_, r)) if r.borderline => Considered {
                    suggestion: Some(findings::suggestion(t, motor + 1, coverage)),
                    ..entry(
                        name,
                        Verdict::Undecided,
                        if r.explained_rms_rad_s < r.floor_rad_s {
                            format!("near the measurement's resolution: {}", r.reason)
                        } else {
                            r.reason.clone()
                        },
                        Some(r.explained_rms_rad_s),
                    )
                },
                // One level can neither show a breakaway or a ceiling nor rule it out: "not
                // seen" there would be a finding that is not true.
                Some((_, r)) if matches!(t, Term::DeadZone | Term::Saturation) && coverage.one_level().is_some() => {
                    Considered {
                        suggestion: Some(findings::suggestion(t, motor + 1, coverage)),
                        ..entry(
                            name,
                            Verdict::Undecided,
                            coverage.one_level().unwrap_or_default(),
                            Some(r.explained_rms_rad_s),
                        )
                    }
                }
                // Three steady levels or fewer: each held-out part takes one away, and the rest
                // cannot pin the static curve's intercept or bend, so a failure on held-out
                // data rules nothing out ("not seen" there would be a finding that is not true).
                Some((_, r))
                    if matches!(t, Term::DeadZone | Term::Saturation)
                        && coverage.levels_above(0.0).len() <= FEW_LEVELS
                        && r.held_out =>
                {
                    Considered {
                        suggestion: Some(findings::suggestion(t, motor + 1, coverage)),
                        ..entry(
                            name,
                            Verdict::Undecided,
                            format!(
                                "these runs hold only {} steady level(s): each held-out part takes one away, and \
                                 the rest cannot pin the static curve ({})",
                                coverage.levels_above(0.0).len(),
                                r.reason
                            ),
                            Some(r.explained_rms_rad_s),
                        )
                    }
                }
                // Speeds a PI held below the clamp cannot show where the speed would level
                // off: "not seen" there would read as "no ceiling".
                Some((_, r)) if t == Term::Saturation && coverage.only_references_held().is_some() => Considered {
                    suggestion: Some(findings::suggestion(t, motor + 1, coverage)),
                    ..entry(
                        name,
                        Verdict::Undecided,
                        coverage.only_references_held().unwrap_or_default(),
                        Some(r.explained_rms_rad_s),
                    )
                },
                Some((_, r)) => entry(name, Verdict::NotSeen, r.reason.clone(), Some(r.explained_rms_rad_s)),
                None => entry(name, Verdict::NotSeen, String::from("not tested on these runs"), None),
            }
        })
        .collect();
    out.push(match findings.iter().find(|f| f.effect == "quantization") {
        Some(f) => entry("quantization", Verdict::Named, f.evidence.clone(), None),
        None => entry(
            "quantization",
            Verdict::NotSeen,
            String::from("the speeds do not sit on one lattice (not an encoder's count differences, or resampled)"),
            None,
        ),
    });
    out
}

/// Where even the extended model does worse than a constant on held-out data, it does not
/// follow this motor (a voltage column that is not what the motor got, a run the model cannot
/// describe), and no term fitted on top of it can be trusted: each named effect but the
/// encoder's lattice (read off the speeds alone) becomes undecided, saying so.
pub(crate) fn not_followed(
    motor: usize,
    extended_fit: Option<f64>,
    findings: &mut Vec<Finding>,
    undecided: &mut Vec<Undecided>,
    c: &Coverage,
) {
    // Held out only: an unscored fit is no evidence against the terms.
    let Some(fit) = crate::data::worse_than_constant(extended_fit, None) else { return };
    let (gone, kept): (Vec<Finding>, Vec<Finding>) =
        findings.drain(..).partition(|f| Term::ALL.iter().any(|t| t.name() == f.effect));
    *findings = kept;
    for f in gone {
        let Some(t) = Term::ALL.into_iter().find(|t| t.name() == f.effect) else { continue };
        undecided.retain(|u| u.effect != f.effect);
        undecided.push(undecided_for(
            t,
            motor,
            format!(
                "the model does not follow motor {} even with it (held out it fits {fit:.1} %, worse than a \
                 constant): a term fitted on top of a model that far off cannot be trusted; check that the voltage \
                 column is what the motor got",
                motor + 1
            ),
            c,
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A step to `v` held 8 s whose speed settles at `w` (with the encoder's lattice on it).
    fn step(v: f64, w: f64) -> Series {
        let q = 0.1636;
        let speed: Vec<f64> =
            (0..800).map(|k| if k < 50 { 0.0 } else { q * libm::round(w / q + 0.4 * libm::sin(k as f64)) }).collect();
        let volts: Vec<f64> = (0..800).map(|k| if k < 50 { 0.0 } else { v }).collect();
        Series::new(0.01, volts, speed)
    }

    #[test]
    fn runs_at_one_voltage_that_settle_apart_disagree_and_others_do_not() {
        let floor = 0.047;
        // Motor 2 at 3.5 V in two sessions: 11.9 and 8.7 rad/s.
        let d = disagreements(&[step(3.5, 11.9), step(2.5, 9.2), step(3.5, 8.7)], floor);
        assert_eq!(d.len(), 1, "{d:?}");
        assert_eq!(d[0].runs, [0, 2]);
        assert!((d[0].voltage_v - 3.5).abs() < 0.05 && (d[0].speeds_rad_s[0] - 11.9).abs() < 0.2, "{d:?}");
        let s = d[0].sentence(1, ["a.mat", "b.mat"]);
        assert!(s.contains("motor 2 at 3.5 V reached 11.9 rad/s in a.mat and 8.7 rad/s in b.mat"), "{s}");
        // The same voltage, the same speed to within the ripple: no disagreement.
        assert!(disagreements(&[step(3.5, 11.9), step(3.5, 11.7)], floor).is_empty());
    }

    /// A model worse than a constant keeps only the lattice; a model that follows keeps all.
    #[test]
    fn effects_on_a_model_that_does_not_follow_are_undecided() {
        let finding = |effect| Finding {
            effect,
            parameters: alloc::vec![],
            intervals: alloc::vec![],
            evidence: String::new(),
            fit_before_percent: None,
            fit_after_percent: None,
            statistic: None,
        };
        let s = Series::new(0.01, alloc::vec![3.0; 200], alloc::vec![6.0; 200]);
        let c = Coverage::of(&[s], 0.05);
        let named = || alloc::vec![finding("saturation"), finding("quantization")];
        let (mut f, mut u) = (named(), alloc::vec![]);
        not_followed(1, Some(12.0), &mut f, &mut u, &c);
        assert_eq!((f.len(), u.len()), (2, 0), "a model that follows keeps its findings");
        not_followed(1, None, &mut f, &mut u, &c);
        assert_eq!((f.len(), u.len()), (2, 0), "an unscored fit is no evidence against them");
        not_followed(1, Some(-65.8), &mut f, &mut u, &c);
        assert_eq!(f.iter().map(|f| f.effect).collect::<Vec<_>>(), ["quantization"]);
        assert_eq!(u.len(), 1);
        assert_eq!(u[0].effect, "saturation");
        assert!(u[0].reason.contains("does not follow motor 2") && u[0].reason.contains("-65.8 %"), "{}", u[0].reason);
        assert!(!u[0].suggestion.is_empty());
    }
}
