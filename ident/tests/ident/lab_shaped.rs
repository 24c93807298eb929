//! What the lab's own recordings taught, as fixtures: runs shaped like the course's Lab 2 (one
//! voltage step from rest per run, held 10–15 s, at a few levels above the breakaway), from the
//! independent generator with the real motors' soft ceiling (a drag, not the analysis's knee)
//! and a ripple that differs from run to run. No voltage is ever held near the breakaway: the
//! lab found its dead zone by extrapolating the steady speeds, and so must the analysis — a
//! finding with an interval that says it is extrapolated, not "undecided".
//!
//! Motor 1 as the lab's: breakaway 1.6–2.4 V, speeds levelling off near 11.5–13 rad/s at
//! 5.5 V, steps at 2.5/3.5/4.5/5.5 V (±0.1 V). Asserted over 20 datasets: dead zone, ceiling
//! and ripple named and nothing else in ≥ 90 % (≥ 80 % on three of the four runs); the
//! breakaway within ±20 % in ≥ 95 % (≥ 90 % on three) with its extrapolated interval holding the truth in ≥ 90 %
//! and saying it is extrapolated; the ceiling's level within −5…+15 % of where the speeds
//! settle at the highest step in ≥ 90 %. Every effect gets a verdict, and the clean motor
//! (linear, the same runs) names nothing in ≥ 95 %.

use crate::generator::*;
use ident::{MotorAnalysis, Verdict, analyse_motor};

/// One run per level, each with its own load noise.
fn lab_runs(m: Motor, levels_v: &[f64], seed: u64) -> Vec<ident::Series> {
    let mut rng = Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0x1ab2);
    levels_v
        .iter()
        .map(|&v| {
            let load_rms = MEASUREMENT_RMS * rng.uniform(0.5, 2.0);
            let load_corr_s = rng.uniform(0.2, 1.0);
            let drive = Drive::Open(lab_steps(&mut rng, v));
            run(m, &drive, load_rms, load_corr_s, &mut rng)
        })
        .collect()
}

/// Every effect of the catalogue and the look-alike, and quantization: each with a verdict
/// and a reason, a "not seen" with the number that rules it out.
fn every_effect_has_a_verdict(a: &MotorAnalysis) {
    let effects: Vec<&str> = a.considered.iter().map(|c| c.effect).collect();
    for e in [
        "dead_zone",
        "saturation",
        "speed_ripple",
        "second_pole",
        "gain_drift",
        "direction_asymmetry",
        "periodic_disturbance",
        "quantization",
    ] {
        assert!(effects.contains(&e), "{e} has no verdict: {effects:?}");
    }
    for c in &a.considered {
        assert!(!c.reason.is_empty(), "{c:?}");
        let named = a.findings.iter().any(|f| f.effect == c.effect);
        assert_eq!(c.verdict == Verdict::Named, named, "{c:?}");
        if c.verdict == Verdict::Undecided {
            assert!(c.suggestion.as_ref().is_some_and(|s| !s.is_empty()), "{c:?}");
        }
        if c.verdict == Verdict::NotSeen && c.effect != "quantization" {
            assert!(c.explained_rms_rad_s.is_some() && c.reason.contains("floor"), "{c:?}");
        }
    }
}

struct Tally {
    total: usize,
    exact: usize,
    breakaway_ok: usize,
    covered: usize,
    said_extrapolated: usize,
    ceiling_ok: usize,
    quiet: usize,
    failures: Vec<String>,
}

fn tally(datasets: u64, subset: bool) -> Tally {
    let mut t = Tally {
        total: 0,
        exact: 0,
        breakaway_ok: 0,
        covered: 0,
        said_extrapolated: 0,
        ceiling_ok: 0,
        quiet: 0,
        failures: Vec::new(),
    };
    let only: Option<u64> = std::env::var("ONLY").ok().and_then(|v| v.parse().ok());
    for k in 0..datasets {
        if only.is_some_and(|o| o != k) {
            continue;
        }
        let f = k as f64 / (datasets - 1).max(1) as f64;
        let seed = 40_000 + k + if subset { 1000 } else { 0 };
        let friction_v = 1.6 + 0.8 * f;
        let ceiling = 11.5 + 1.5 * ((k * 7) % 11) as f64 / 10.0;
        let m = Motor::lab_like(seed, friction_v, ceiling, 0.15 + 0.15 * ((k * 3) % 5) as f64 / 4.0);
        let mut rng = Rng(seed);
        let mut levels: Vec<f64> = [2.5, 3.5, 4.5, 5.5].iter().map(|v| v + rng.uniform(-0.1, 0.1)).collect();
        if subset {
            // Three of the four, still spanning the levels: drop one of the middle two.
            levels.remove(1 + (k % 2) as usize);
        }
        let runs = lab_runs(m, &levels, seed);
        let a = analyse_motor(0, &runs).unwrap();
        every_effect_has_a_verdict(&a);
        t.total += 1;
        let names: Vec<&str> = {
            let mut v: Vec<&str> = a.findings.iter().map(|f| f.effect).filter(|e| *e != "quantization").collect();
            v.sort_unstable();
            v
        };
        let exact = names == ["dead_zone", "saturation", "speed_ripple"];
        t.exact += usize::from(exact);
        let dz = a.findings.iter().find(|f| f.effect == "dead_zone");
        let (v, [lo, hi]) = dz.map_or((f64::NAN, [f64::NAN; 2]), |f| (f.parameters[0].1, f.intervals[0].1));
        let ok = (v / friction_v - 1.0).abs() <= 0.2;
        let covered = lo <= friction_v && friction_v <= hi;
        t.breakaway_ok += usize::from(ok);
        t.covered += usize::from(covered);
        t.said_extrapolated += usize::from(dz.is_some_and(|f| f.evidence.contains("extrapolated")));
        // Where the speeds level off: the steady speed at the highest level. The fitted ceiling
        // the speeds approach sits at or a little above it (as the lab's 12.3 rad/s at 5.5 V
        // against 11–13.5 rad/s).
        let top = m.steady_rad_s(*levels.last().unwrap());
        let sat = a
            .findings
            .iter()
            .find(|f| f.effect == "saturation")
            .and_then(|f| f.parameters.iter().find(|p| p.0 == "level_off_rad_s"))
            .map_or(f64::NAN, |p| p.1);
        let ceiling_ok = sat >= 0.95 * top && sat <= 1.15 * top;
        t.ceiling_ok += usize::from(ceiling_ok);
        // The same runs from a motor with none of it: a line through the origin.
        let clean = analyse_motor(0, &lab_runs(Motor::plain(seed), &levels, seed + 7)).unwrap();
        every_effect_has_a_verdict(&clean);
        let clean_names: Vec<&str> = clean.findings.iter().map(|f| f.effect).filter(|e| *e != "quantization").collect();
        t.quiet += usize::from(clean_names.is_empty());
        if !exact || !ok || !covered || !ceiling_ok || !clean_names.is_empty() {
            let verdicts: Vec<String> = a
                .considered
                .iter()
                .filter(|c| c.verdict != Verdict::Named && c.effect != "direction_asymmetry")
                .map(|c| format!("{} {}: {}", c.effect, c.verdict.name(), c.reason))
                .collect();
            t.failures.push(format!(
                "  dataset {k}: breakaway {friction_v:.2} got {v:.2} ({lo:.2}–{hi:.2}), ceiling at top {top:.1} got \
                 {sat:.1}, named {names:?}, clean {clean_names:?}\n    {}",
                verdicts.join("\n    ")
            ));
        }
    }
    t
}

fn at_least(n: usize, total: usize, share: f64) -> bool {
    n as f64 >= share * total as f64 - 1e-9
}

/// `exact` and `breakaway` are the shares that must name exactly the three and put the
/// breakaway within ±20 %: with three runs one fewer fold shows the ripple, whose amplitude
/// differs from run to run, and a lowest step far above the breakaway is extrapolated further.
fn assert_lab_tally(what: &str, t: &Tally, exact: f64, breakaway: f64) {
    let line = format!(
        "{what}: exactly dead zone + ceiling + ripple {}/{}, breakaway ±20 % {}/{}, its extrapolated interval holds \
         the truth {}/{} (said extrapolated {}/{}), ceiling where the speeds level off {}/{}, clean motor quiet {}/{}",
        t.exact,
        t.total,
        t.breakaway_ok,
        t.total,
        t.covered,
        t.total,
        t.said_extrapolated,
        t.total,
        t.ceiling_ok,
        t.total,
        t.quiet,
        t.total
    );
    eprintln!("{line}\n{}", t.failures.join("\n"));
    let fail = format!("{line}\n{}", t.failures.join("\n"));
    assert!(at_least(t.exact, t.total, exact), "{fail}");
    assert!(at_least(t.breakaway_ok, t.total, breakaway), "{fail}");
    assert!(at_least(t.covered, t.total, 0.9), "{fail}");
    assert!(at_least(t.said_extrapolated, t.total, 0.9), "{fail}");
    assert!(at_least(t.ceiling_ok, t.total, 0.9), "{fail}");
    assert!(at_least(t.quiet, t.total, 0.95), "{fail}");
}

#[test]
fn lab_shaped_steps_pin_the_breakaway_by_extrapolation() {
    assert_lab_tally("lab-shaped steps, four levels", &tally(20, false), 0.9, 0.95);
}

#[test]
fn three_of_the_four_lab_shaped_steps_say_the_same() {
    assert_lab_tally("lab-shaped steps, three levels", &tally(10, true), 0.8, 0.9);
}
