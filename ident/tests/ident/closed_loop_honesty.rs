//! What the lab's closed-loop recordings taught, as fixtures from the independent generator: a
//! PI holding references below the clamp is not a ceiling (`dataM1_10M2_10FB_WINDUP` at 10 rad/s
//! and 5.4 V was once named one), and a ripple at the wheel's rate on one held speed names
//! neither the eccentric wheel nor a fixed-frequency vibration (`piM1_10_M2_10` at 1.58 Hz was
//! once named a vibration). The extended model marks what the verdicts leave undecided.

use crate::generator::*;
use ident::{MotorAnalysis, Verdict, analyse_motor};

/// Motor 1 as the lab's (breakaway 2 V, speeds levelling off near 12.3 rad/s at 5.5 V) with an
/// eccentric wheel of `ripple_rad_s`, under the lab's PI (3.98, 10) holding `holds` in turn:
/// `(reference, seconds)`, after half a second at rest.
fn held(seed: u64, ripple_rad_s: f64, holds: &[(f64, f64)]) -> MotorAnalysis {
    let m = Motor::lab_like(seed, 2.0, 12.3, ripple_rad_s);
    let mut reference = vec![0.0; 50];
    for &(r, s) in holds {
        reference.extend(std::iter::repeat_n(r, (s / TICK_S) as usize));
    }
    let mut rng = Rng(seed ^ 0xC105_ED00);
    let drive = Drive::Closed { reference_rad_s: reference, kp: 3.98, ki: 10.0 };
    let s = run(m, &drive, MEASUREMENT_RMS, 0.5, &mut rng);
    analyse_motor(0, &[s]).expect("the voltage varies")
}

fn verdict(a: &MotorAnalysis, effect: &str) -> Verdict {
    a.considered.iter().find(|c| c.effect == effect).map(|c| c.verdict).expect("every effect has a verdict")
}

/// Each term of the extended model the verdicts leave undecided is marked so; the others are
/// named.
fn assert_terms_marked(a: &MotorAnalysis) {
    for (t, label) in a.terms.iter().zip(a.term_labels()) {
        match verdict(a, t.name()) {
            Verdict::Named => assert_eq!(label, t.name()),
            _ => assert_eq!(label, format!("{} (undecided)", t.name()), "{:?}", a.considered),
        }
    }
}

#[test]
fn a_pi_holding_references_below_the_clamp_is_no_ceiling() {
    // The 28-s session of 8, 4 and 10 rad/s, and the lab's 10 rad/s run; on eight robots each.
    for seed in 0..8 {
        for holds in [&[(8.0, 9.0), (4.0, 9.0), (10.0, 10.0)][..], &[(10.0, 20.0)][..]] {
            let a = held(seed, 0.25, holds);
            let v = verdict(&a, "saturation");
            assert_eq!(v, Verdict::Undecided, "seed {seed} {holds:?}: {:?}", a.considered);
            assert!(!a.findings.iter().any(|f| f.effect == "saturation"), "seed {seed}: {:?}", a.findings);
            assert_terms_marked(&a);
        }
    }
}

#[test]
fn a_ripple_at_the_wheels_rate_on_one_held_speed_names_neither_cause() {
    let mut both_undecided = 0;
    for seed in 0..8 {
        let a = held(seed, 0.3, &[(10.0, 20.0)]);
        // One held speed is one point of the static curve, however the PI's voltage wanders.
        for effect in ["speed_ripple", "periodic_disturbance", "dead_zone", "saturation"] {
            assert!(
                !a.findings.iter().any(|f| f.effect == effect),
                "seed {seed}: one held speed cannot name {effect}: {:?}",
                a.findings
            );
        }
        let says = |effect: &str| {
            a.undecided.iter().find(|u| u.effect == effect).is_some_and(|u| {
                u.reason.contains("same signal") && u.suggestion.contains("two different steady speeds")
            })
        };
        if says("speed_ripple") && says("periodic_disturbance") {
            both_undecided += 1;
        }
        assert_terms_marked(&a);
    }
    // The ripple is there to be seen (±0.3 rad/s against a 0.07 rad/s floor): said, not dropped.
    assert!(both_undecided >= 6, "{both_undecided}/8 said the ripple is there and why it is undecided");
}
