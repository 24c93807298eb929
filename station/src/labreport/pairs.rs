//! Lab 3's pairs: two closed-loop runs that differ in one thing (windup against anti-windup,
//! coast against brake, before against after tuning), found by name, metadata or recorded
//! gains, and compared at each step as `compare` does, with a figure.

use std::path::PathBuf;

use serde::Serialize;

use super::file_name;
use crate::analysis::{self, RunData};
use crate::compare::{self, Align, Difference};

/// Two closed-loop runs that differ in one thing, compared at their first step.
#[derive(Debug, Clone, Serialize)]
pub struct Pair {
    /// `windup`, `drive_mode` or `tuning` (before against after).
    pub kind: &'static str,
    pub a: String,
    pub b: String,
    pub motor: u8,
    /// Which reference step of the motor the pair is aligned at (1 = the first).
    pub step: usize,
    pub differences: Vec<Difference>,
    /// Why a pair found by name could not be compared.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub missing: Option<String>,
    /// The two runs laid over each other at the step, speed and voltage, as `compare` draws
    /// them; drawn into `pair_N.png` when the report is written.
    #[serde(skip)]
    pub figure: Option<crate::export::Figure>,
}

/// The name with the part that tells a windup pair apart taken out: `_WINDUP`.
fn windup_key(name: &str) -> Option<String> {
    let stem = name.rsplit_once('.').map_or(name, |s| s.0);
    let i = stem.to_ascii_uppercase().find("_WINDUP")?;
    Some(format!("{}{}", &stem[..i], &stem[i + 7..]))
}

/// The name with its drive-mode token taken out (`FC`/`FB`, or the words `coast`/`brake`):
/// two runs whose modes differ and whose names are the same without it are a drive-mode pair.
fn mode_key(name: &str) -> String {
    let stem = name.rsplit_once('.').map_or(name, |s| s.0);
    let lower = stem.to_ascii_lowercase();
    for (token, exact) in [("FB", true), ("FC", true), ("brake", false), ("coast", false)] {
        let hay = if exact { stem } else { lower.as_str() };
        if let Some(i) = hay.rfind(token) {
            return format!("{}{}", &stem[..i], &stem[i + token.len()..]);
        }
    }
    stem.to_owned()
}

/// Most steps of one pair compared: a lab run holds two or three references.
const MOST_STEPS: usize = 4;

/// Before against after tuning: closed-loop runs in one drive mode and anti-windup setting
/// whose recorded gains differ. A (before) is the run with the firmware's own gains where
/// there is one, else the first by name; each run with other gains is paired with it.
fn tuning_pairs(closed: &[(PathBuf, RunData)]) -> Vec<(usize, usize)> {
    let differ = |a: &[f32; 2], b: &[f32; 2]| a.iter().zip(b).any(|(x, y)| (x - y).abs() > 0.01 * y.abs().max(1e-6));
    let (lab_kp, lab_ki, _) = analysis::FIRMWARE_GAINS;
    let mut out = Vec::new();
    let mut grouped = vec![false; closed.len()];
    for i in 0..closed.len() {
        let Some((_, _, aw)) = closed[i].1.gains else { continue };
        if grouped[i] {
            continue;
        }
        let group: Vec<usize> = (0..closed.len())
            .filter(|&j| {
                closed[j].1.gains.is_some_and(|g| g.2 == aw) && closed[j].1.drive_mode == closed[i].1.drive_mode
            })
            .collect();
        for &j in &group {
            grouped[j] = true;
        }
        let gains = |k: usize| closed[k].1.gains.map(|(kp, ki, _)| (kp, ki));
        let lab = group
            .iter()
            .copied()
            .find(|&k| gains(k).is_some_and(|(kp, ki)| !differ(&kp, &lab_kp) && !differ(&ki, &lab_ki)));
        let a = lab.unwrap_or(group[0]);
        let Some((akp, aki)) = gains(a) else { continue };
        for &b in &group {
            if b != a && gains(b).is_some_and(|(kp, ki)| differ(&kp, &akp) || differ(&ki, &aki)) {
                out.push((a, b));
            }
        }
    }
    out
}

/// Closed-loop runs that differ by `_WINDUP` alone (against the run without it), by their
/// drive mode alone, or by their recorded gains ([`tuning_pairs`]), compared on each motor at
/// each reference step both runs have (windup shows at the step after the clamp, not the
/// first), up to [`MOST_STEPS`].
pub(super) fn pairs(closed: &[(PathBuf, RunData)]) -> Vec<Pair> {
    let names: Vec<String> = closed.iter().map(|(f, _)| file_name(f)).collect();
    let stems: Vec<String> = names.iter().map(|n| n.rsplit_once('.').map_or(n.clone(), |s| s.0.to_owned())).collect();
    let mut found: Vec<(&'static str, usize, usize)> = Vec::new();
    for (i, name) in names.iter().enumerate() {
        // A is the reference run (anti-windup, or coast), B the one that differs.
        if let Some(j) = windup_key(name).and_then(|rest| stems.iter().position(|s| *s == rest)) {
            found.push(("windup", j, i));
        }
        if closed[i].1.drive_mode == Some(crate::recorded::DriveMode::Brake) {
            let coast = (0..names.len()).find(|&j| {
                closed[j].1.drive_mode == Some(crate::recorded::DriveMode::Coast)
                    && mode_key(&names[j]) == mode_key(name)
            });
            found.extend(coast.map(|j| ("drive_mode", j, i)));
        }
    }
    found.extend(tuning_pairs(closed).into_iter().map(|(a, b)| ("tuning", a, b)));
    let mut out = Vec::new();
    for (kind, a, b) in found {
        let inputs = [
            compare::Input::from_run(closed[a].0.clone(), closed[a].1.clone()),
            compare::Input::from_run(closed[b].0.clone(), closed[b].1.clone()),
        ];
        for wheel in protocol::Wheel::ALL {
            let m = wheel.index();
            let shared = inputs
                .iter()
                .map(|i| compare::align::reference_changes(&i.reference_rad_s[m]).len())
                .min()
                .unwrap_or(0)
                .clamp(1, MOST_STEPS);
            for step in 1..=shared {
                let c = compare::compare(&inputs, &Align::Step { index: step }, wheel);
                let missing = c.runs.iter().find_map(|r| r.missing.clone());
                let aligned = compare::export::aligned(&inputs, &c.runs, wheel);
                let span =
                    compare::export::first_view(aligned.iter().filter_map(|a| Some((*a.x().first()?, *a.x().last()?))));
                let figure = (aligned.len() == 2).then(|| compare::export::figure(&c, &aligned, span, true).0);
                out.push(Pair {
                    kind,
                    a: names[a].clone(),
                    b: names[b].clone(),
                    motor: wheel.number(),
                    step,
                    differences: c.differences,
                    missing,
                    figure,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_whose_recorded_gains_differ_are_before_and_after_tuning() {
        let run = |kp: f32, aw: bool| {
            let mut r = RunData::from_columns(
                "r",
                vec![0.0; 3],
                [vec![0.0; 3], vec![0.0; 3]],
                [vec![0.0; 3], vec![0.0; 3]],
                [vec![0.0; 3], vec![0.0; 3]],
            );
            r.gains = Some(([kp, 3.6], [10.0, 6.9], aw));
            (PathBuf::from(format!("run_{kp}_{aw}.mcap")), r)
        };
        // The firmware's own gains are "before", whatever the order; windup is another group.
        let closed = [run(6.0, true), run(3.98, true), run(5.0, true), run(6.0, false)];
        assert_eq!(tuning_pairs(&closed), [(1, 0), (1, 2)]);
        let mut coast = run(6.0, true);
        coast.1.drive_mode = Some(crate::recorded::DriveMode::Coast);
        assert_eq!(tuning_pairs(&[run(3.98, true), coast]), [], "another drive mode is not a tuning pair");
    }

    #[test]
    fn pairs_are_found_by_the_part_of_the_name_that_differs() {
        assert_eq!(windup_key("dataM1_10M2_10FB_WINDUP.mat").as_deref(), Some("dataM1_10M2_10FB"));
        assert_eq!(windup_key("piM1_10_M2_10.mat"), None);
        assert_eq!(mode_key("track_acq_01_FC.mat"), "track_acq_01_");
        assert_eq!(mode_key("pi_10_brake.mcap"), mode_key("pi_10_coast.mcap"));
        assert_ne!(mode_key("dataM1_10M2_10FB.mat"), mode_key("dataM1_20M2_20FC.mat"));
    }
}
