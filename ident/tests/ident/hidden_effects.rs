//! Hide one effect in simulated data and ask the analysis to find it.
//!
//! Each dataset: 4 open-loop runs of 15 s (steps and ramps in both directions at several
//! voltages), the lab's noise and encoder quantisation, the effect on one motor only at values
//! big enough to matter (a dead zone of 0.3–1.5 V, a ripple of 0.12–0.4 rad/s, …: the
//! analysis must not name what is below the resolution floor of ≈ 0.047 rad/s, so effects the
//! baseline can absorb to within it are not hidden here). The analysis gets only the measured
//! series. Asserted: named in ≥ 95 % with parameters within ±20 % and 95 % intervals
//! holding the true value in ≥ 90 %; ≤ 5 % false alarms on the clean motor and on nulls;
//! look-alikes told apart ≥ 90 %; the extended model beats the baseline's validation fit in
//! ≥ 90 %; the lab's combination (dead zone, ceiling, ripple) named exactly in ≥ 90 %.
//!
//! This generator is `model`'s own plant, the one the analysis fits: it proves the analysis
//! finds what is there. `independent_generator.rs` proves it on data it did not make.

use ident::experiment::{Run, closed_loop, excitation, open_loop, reference_steps};
use ident::{MotorAnalysis, Series, analyse_motor};
use model::{MotorParams, RobotConfig};
use std::sync::OnceLock;

const DATASETS: u64 = 20;
const RUNS: u64 = 4;
const SAMPLES: usize = 1500;
const LATTICE_RAD_S: f64 = core::f64::consts::TAU / (3840.0 * 0.01);

fn clean() -> MotorParams {
    MotorParams::foptd(2.668, 0.6, 0.064)
}

#[derive(Debug, Clone, Copy)]
enum Inputs {
    /// Steps and ramps both ways (the identification experiment).
    Mixed,
    /// Each run climbs from ~1.5 V to 6 V in its own number of steps (ceiling vs drift).
    Rising,
}

fn voltages(inputs: Inputs, seed: u64) -> Vec<f64> {
    match inputs {
        Inputs::Mixed => excitation(seed, SAMPLES, 6.0),
        Inputs::Rising => {
            let steps = 3 + (seed % 6) as usize;
            let rest = 50;
            let dwell = (SAMPLES - 2 * rest) / steps;
            (0..SAMPLES)
                .map(|k| {
                    if k < rest || k >= rest + dwell * steps {
                        return 0.0;
                    }
                    let i = (k - rest) / dwell;
                    1.5 + 4.5 * (i + 1) as f64 / steps as f64
                })
                .collect()
        }
    }
}

/// A fixed-frequency vibration added to what the encoder reads (the look-alike of a ripple).
#[derive(Debug, Clone, Copy)]
struct Vibration {
    amplitude_rad_s: f64,
    frequency_hz: f64,
}

fn dataset(motors: [MotorParams; 2], inputs: Inputs, seed: u64, vibration: Option<(usize, Vibration)>) -> Vec<Run> {
    (0..RUNS)
        .map(|r| {
            let v = [voltages(inputs, seed * 100 + r), voltages(inputs, seed * 100 + r + 50)];
            let config =
                RobotConfig { motors, noise_rms_rad_s: 0.03, counts_per_rev: Some(3840), seed: seed * 1000 + r };
            let mut run = open_loop(config, &v);
            if let Some((m, vib)) = vibration {
                let s = &run.measured[m];
                let phase = r as f64;
                let speed: Vec<f64> = s
                    .speed_rad_s
                    .iter()
                    .enumerate()
                    .map(|(k, w)| {
                        let t = k as f64 * 0.01;
                        w + vib.amplitude_rad_s
                            * w.abs().tanh()
                            * (core::f64::consts::TAU * vib.frequency_hz * t + phase).sin()
                    })
                    .collect();
                run.measured[m] = Series::new(s.dt_s, s.voltage_v.clone(), speed);
            }
            run
        })
        .collect()
}

fn analyse(runs: &[Run], motor: usize) -> MotorAnalysis {
    let series: Vec<Series> = runs.iter().map(|r| r.measured[motor].clone()).collect();
    analyse_motor(motor, &series).unwrap()
}

/// The clean motor of hidden-effect dataset `seed`, analysed once for all six hidden-effect
/// tests: its voltages, noise and counts do not depend on the other motor, so each test would
/// analyse the very same data again (a hundred analyses of the suite's longest binary). The
/// data are checked equal to those first analysed, so a change that made them differ fails
/// here rather than passing on another test's data.
fn quiet(runs: &[Run], motor: usize, seed: u64) -> &'static MotorAnalysis {
    type Kept = (Vec<Series>, MotorAnalysis);
    static KEPT: [OnceLock<Kept>; DATASETS as usize] = [const { OnceLock::new() }; DATASETS as usize];
    let series: Vec<Series> = runs.iter().map(|r| r.measured[motor].clone()).collect();
    let (kept, a) = KEPT[seed as usize].get_or_init(|| (series.clone(), analyse_motor(motor, &series).unwrap()));
    assert!(kept == &series, "dataset {seed}: the clean motor's data differ between hidden-effect tests");
    assert_eq!(a.motor, motor);
    a
}

fn named(a: &MotorAnalysis) -> Vec<&'static str> {
    a.findings.iter().map(|f| f.effect).filter(|e| *e != "quantization").collect()
}

fn param(a: &MotorAnalysis, effect: &str, name: &str) -> Option<f64> {
    let f = a.findings.iter().find(|f| f.effect == effect)?;
    f.parameters.iter().find(|p| p.0 == name).map(|p| p.1)
}

fn interval(a: &MotorAnalysis, effect: &str, name: &str) -> Option<[f64; 2]> {
    let f = a.findings.iter().find(|f| f.effect == effect)?;
    f.intervals.iter().find(|p| p.0 == name).map(|p| p.1)
}

fn better(a: &MotorAnalysis) -> bool {
    matches!((a.extended_fit_percent, a.baseline_fit_percent), (Some(e), Some(b)) if e > b)
}

/// Every analysis must see the encoder lattice.
fn assert_quantization(a: &MotorAnalysis) {
    let q = param(a, "quantization", "step_rad_s").expect("quantization named");
    assert!((q / LATTICE_RAD_S - 1.0).abs() < 0.2, "step {q}");
}

struct Tally {
    what: String,
    total: usize,
    named: usize,
    params_ok: usize,
    covered: usize,
    /// Interval widths relative to the true value, per dataset named.
    widths: Vec<f64>,
    extended_better: usize,
    clean_quiet: usize,
    failures: Vec<String>,
}

impl Tally {
    fn new(what: &str) -> Self {
        Tally {
            what: what.into(),
            total: 0,
            named: 0,
            params_ok: 0,
            covered: 0,
            widths: vec![],
            extended_better: 0,
            clean_quiet: 0,
            failures: vec![],
        }
    }

    fn share(&self, n: usize) -> f64 {
        n as f64 / self.total.max(1) as f64
    }

    fn median_width(&self) -> f64 {
        let mut w = self.widths.clone();
        w.sort_by(f64::total_cmp);
        w.get(w.len() / 2).copied().unwrap_or(f64::NAN)
    }

    fn assert(&self, named: f64, params: f64, better: f64, quiet: f64) {
        let report = format!(
            "{}: named {}/{}, parameters {}/{}, interval holds the truth {}/{} (median width {:.1} %), extended better \
             {}/{}, clean motor quiet {}/{}\n{}",
            self.what,
            self.named,
            self.total,
            self.params_ok,
            self.total,
            self.covered,
            self.total,
            self.median_width() * 100.0,
            self.extended_better,
            self.total,
            self.clean_quiet,
            self.total,
            self.failures.join("\n")
        );
        eprintln!("{report}");
        assert!(self.share(self.named) >= named, "{report}");
        assert!(self.share(self.params_ok) >= params, "{report}");
        assert!(self.share(self.covered) >= 0.90, "{report}");
        assert!(self.share(self.extended_better) >= better, "{report}");
        assert!(self.share(self.clean_quiet) >= quiet, "{report}");
    }
}

type Check = (&'static str, fn(f64) -> f64);

/// One effect hidden on one motor (alternating), 20 datasets with values spread over `range`
/// (each big enough to matter beyond what the baseline absorbs of it).
fn hidden(effect: &'static str, set: fn(&mut MotorParams, f64), range: (f64, f64), checks: &[Check]) -> Tally {
    let mut t = Tally::new(effect);
    for seed in 0..DATASETS {
        let value = range.0 + (range.1 - range.0) * seed as f64 / (DATASETS - 1) as f64;
        let mut m = clean();
        set(&mut m, value);
        let motor = (seed % 2) as usize;
        let mut motors = [clean(); 2];
        motors[motor] = m;
        let runs = dataset(motors, Inputs::Mixed, seed, None);
        let a = analyse(&runs, motor);
        let quiet = quiet(&runs, 1 - motor, seed);
        assert_quantization(&a);
        t.total += 1;
        let names = named(&a);
        let ok_name = names.contains(&effect);
        t.named += usize::from(ok_name);
        let ok_params = checks
            .iter()
            .all(|(name, truth)| param(&a, effect, name).is_some_and(|got| (got / truth(value) - 1.0).abs() <= 0.2));
        t.params_ok += usize::from(ok_params);
        let ok_interval = checks.iter().all(|(name, truth)| {
            interval(&a, effect, name).is_some_and(|[lo, hi]| lo <= truth(value) && truth(value) <= hi)
        });
        t.covered += usize::from(ok_interval);
        if let (Some((name, truth)), Some([lo, hi])) =
            (checks.first(), checks.first().and_then(|c| interval(&a, effect, c.0)))
        {
            let _ = name;
            t.widths.push((hi - lo) / truth(value).abs());
        }
        t.extended_better += usize::from(better(&a));
        t.clean_quiet += usize::from(named(quiet).is_empty());
        if !ok_name || !ok_params || !ok_interval {
            t.failures.push(format!(
                "  seed {seed} value {value:.4} motor {}: {:?} undecided {:?}",
                motor + 1,
                a.findings,
                a.undecided
            ));
        }
    }
    t
}

#[test]
fn dead_zone_is_found() {
    hidden("dead_zone", |m, v| m.breakaway_v = v, (0.3, 1.5), &[("breakaway_v", |v| v)]).assert(0.95, 0.95, 0.90, 0.95);
}

#[test]
fn saturation_is_found() {
    // At 6 V the clean motor would reach 16 rad/s.
    hidden("saturation", |m, v| m.max_speed_rad_s = v, (13.0, 7.0), &[("max_speed_rad_s", |v| v)])
        .assert(0.95, 0.95, 0.90, 0.95);
}

#[test]
fn speed_ripple_is_found() {
    let checks: &[Check] = &[("amplitude_rad_s", |v| v), ("order", |_| 1.0)];
    hidden("speed_ripple", |m, v| m.ripple_amplitude_rad_s = v, (0.12, 0.4), checks).assert(0.95, 0.95, 0.90, 0.95);
}

/// A lag much shorter than the step response looks like more delay, which the baseline has:
/// only lags of a sizeable fraction of the time constant (0.6 s) leave an S-curve to see.
#[test]
fn second_pole_is_found() {
    hidden("second_pole", |m, v| m.second_pole_s = v, (0.11, 0.25), &[("time_constant_s", |v| v)])
        .assert(0.95, 0.95, 0.90, 0.95);
}

#[test]
fn gain_drift_is_found() {
    let checks: &[Check] = &[("percent_per_min", |v| v)];
    hidden("gain_drift", |m, v| m.gain_drift_percent_per_min = v, (-15.0, -45.0), checks)
        .assert(0.95, 0.95, 0.90, 0.95);
}

#[test]
fn direction_asymmetry_is_found() {
    let checks: &[Check] = &[("reverse_gain_ratio", |v| v)];
    hidden("direction_asymmetry", |m, v| m.reverse_gain_ratio = v, (0.9, 0.6), checks).assert(0.95, 0.95, 0.90, 0.95);
}

#[test]
fn nulls_report_nothing_but_quantization() {
    let mut alarms = Vec::new();
    let total = DATASETS as usize * 2;
    for seed in 0..DATASETS {
        let runs = dataset([clean(); 2], Inputs::Mixed, 500 + seed, None);
        for motor in 0..2 {
            let a = analyse(&runs, motor);
            assert_quantization(&a);
            if !named(&a).is_empty() {
                alarms.push(format!("seed {seed} motor {}: {:?}", motor + 1, a.findings));
            }
        }
    }
    eprintln!("nulls: {} false alarms in {total}\n{}", alarms.len(), alarms.join("\n"));
    assert!(alarms.len() as f64 <= 0.05 * total as f64, "{alarms:#?}");
}

/// Look-alikes: each dataset must name `expected` and not `wrong`.
fn confuser(what: &str, make: impl Fn(u64) -> (Vec<Run>, usize), expected: Option<&str>, wrong: &str) {
    let mut ok = 0;
    let mut failures = Vec::new();
    for seed in 0..DATASETS {
        let (runs, motor) = make(seed);
        let a = analyse(&runs, motor);
        let names = named(&a);
        let right = expected.is_none_or(|e| names.contains(&e)) && !names.contains(&wrong);
        ok += usize::from(right);
        if !right {
            failures.push(format!("seed {seed}: {:?}", a.findings));
        }
    }
    eprintln!("{what}: {ok}/{DATASETS} told apart\n{}", failures.join("\n"));
    assert!(ok as f64 >= 0.9 * DATASETS as f64, "{what}: {ok}/{DATASETS}\n{}", failures.join("\n"));
}

#[test]
fn a_ripple_at_a_fixed_frequency_is_not_called_an_eccentric_wheel() {
    confuser(
        "time-locked ripple vs angle-locked",
        |seed| {
            let vib = Vibration { amplitude_rad_s: 0.12 + 0.01 * seed as f64, frequency_hz: 1.3 + 0.17 * seed as f64 };
            (dataset([clean(); 2], Inputs::Mixed, 300 + seed, Some((0, vib))), 0)
        },
        Some("periodic_disturbance"),
        "speed_ripple",
    );
}

#[test]
fn a_longer_delay_is_not_a_second_pole() {
    confuser(
        "longer delay vs second pole",
        |seed| {
            let mut m = clean();
            m.delay_s = 0.1 + 0.005 * seed as f64;
            (dataset([m, clean()], Inputs::Mixed, 400 + seed, None), 0)
        },
        None,
        "second_pole",
    );
}

#[test]
fn with_rising_voltage_a_gain_drift_is_not_a_ceiling_and_back() {
    confuser(
        "gain drift under rising voltage",
        |seed| {
            let mut m = clean();
            m.gain_drift_percent_per_min = -20.0 - seed as f64;
            (dataset([m, clean()], Inputs::Rising, 600 + seed, None), 0)
        },
        Some("gain_drift"),
        "saturation",
    );
    confuser(
        "ceiling under rising voltage",
        |seed| {
            let mut m = clean();
            m.max_speed_rad_s = 10.0 + 0.1 * seed as f64;
            (dataset([m, clean()], Inputs::Rising, 700 + seed, None), 0)
        },
        Some("saturation"),
        "gain_drift",
    );
}

#[test]
fn a_dead_zone_is_not_a_ceiling_and_back() {
    type Case = (&'static str, fn(&mut MotorParams, f64), f64, &'static str, &'static str);
    let cases: [Case; 2] = [
        ("dead zone vs ceiling", |m, v| m.breakaway_v = v, 0.8, "dead_zone", "saturation"),
        ("ceiling vs dead zone", |m, v| m.max_speed_rad_s = v, 11.0, "saturation", "dead_zone"),
    ];
    for (what, set, value, expected, wrong) in cases {
        confuser(
            what,
            |seed| {
                let mut m = clean();
                set(&mut m, value);
                (dataset([m, clean()], Inputs::Mixed, 800 + seed, None), 0)
            },
            Some(expected),
            wrong,
        );
    }
}

/// The lab's own robot (every effect it measured, unequal motors): each motor shows the dead
/// zone, the ceiling and the eccentric wheel, and nothing the lab did not see.
#[test]
fn the_lab_robot_shows_what_the_lab_measured() {
    let runs: Vec<Run> = (0..4)
        .map(|r| {
            let v = [excitation(900 + r, SAMPLES, 6.0), excitation(950 + r, SAMPLES, 6.0)];
            open_loop(RobotConfig::lab(90 + r), &v)
        })
        .collect();
    let lab = [model::robot::LAB_MOTOR_1, model::robot::LAB_MOTOR_2];
    for (motor, truth) in lab.into_iter().enumerate() {
        let expected_ceiling = truth.max_speed_rad_s;
        let a = analyse(&runs, motor);
        let mut names = named(&a);
        names.sort_unstable();
        assert_eq!(names, ["dead_zone", "saturation", "speed_ripple"], "motor {}: {:?}", motor + 1, a.findings);
        assert_quantization(&a);
        let ceiling = param(&a, "saturation", "max_speed_rad_s").unwrap();
        assert!((ceiling / expected_ceiling - 1.0).abs() < 0.2, "motor {} ceiling {ceiling}", motor + 1);
        let ripple = param(&a, "speed_ripple", "amplitude_rad_s").unwrap();
        assert!((ripple / truth.ripple_amplitude_rad_s - 1.0).abs() < 0.2, "motor {} ripple {ripple}", motor + 1);
        let (ext, base) = (a.extended_fit_percent.unwrap(), a.baseline_fit_percent.unwrap());
        assert!(ext > base + 5.0, "{a:?}");
        for (effect, name, truth) in
            [("dead_zone", "breakaway_v", truth.breakaway_v), ("saturation", "max_speed_rad_s", expected_ceiling)]
        {
            let [lo, hi] = interval(&a, effect, name).unwrap();
            assert!(lo <= truth && truth <= hi, "motor {} {effect} {name}: {lo}..{hi} vs {truth}", motor + 1);
        }
    }
}

/// The real robot's combination on one motor (dead zone, ceiling and ripple at once, each at
/// its own value), the other motor clean: exactly those three named, on that motor only.
/// The lab robot's combination (dead zone 0.6–1.8 V, a ceiling from `ceiling_rad_s` down by
/// 2 rad/s, ripple 0.35–0.15 rad/s) on one motor, alternating, at dataset `seed`'s place in
/// those ranges; the other motor clean.
fn lab_combination(seed: u64, ceiling_rad_s: f64) -> ([MotorParams; 2], usize) {
    let f = seed as f64 / (DATASETS - 1) as f64;
    let mut m = clean();
    m.breakaway_v = 0.6 + 1.2 * f;
    m.max_speed_rad_s = ceiling_rad_s - 2.0 * f;
    m.ripple_amplitude_rad_s = 0.15 + 0.2 * (1.0 - f);
    let motor = (seed % 2) as usize;
    let mut motors = [clean(); 2];
    motors[motor] = m;
    (motors, motor)
}

#[test]
fn combined_effects_are_named_exactly() {
    let mut exact = 0;
    let mut quiet = 0;
    let mut failures = Vec::new();
    for seed in 0..DATASETS {
        let (motors, motor) = lab_combination(seed, 9.0);
        let runs = dataset(motors, Inputs::Mixed, 1100 + seed, None);
        let a = analyse(&runs, motor);
        let mut names = named(&a);
        names.sort_unstable();
        let ok = names == ["dead_zone", "saturation", "speed_ripple"];
        exact += usize::from(ok);
        let clean_motor = analyse(&runs, 1 - motor);
        quiet += usize::from(named(&clean_motor).is_empty());
        if !ok {
            failures.push(format!("seed {seed}: {:?} undecided {:?}", a.findings, a.undecided));
        }
    }
    eprintln!("combined: exact {exact}/{DATASETS}, clean motor quiet {quiet}/{DATASETS}\n{}", failures.join("\n"));
    assert!(exact as f64 >= 0.9 * DATASETS as f64, "{}", failures.join("\n"));
    assert!(quiet as f64 >= 0.95 * DATASETS as f64);
}

/// The lab robot's combination through the firmware's PI on reference steps (the lab's Lab 3
/// with the keypad's setpoints). The steady levels the PI holds pin the static curve, as
/// open-loop steps do: the real robot's combination is named exactly in ≥ 90 % (#21 item 4).
/// The PI's swing (σ of 1–3 V at a level) widens an extrapolated breakaway's interval, so a
/// low threshold far below the lowest clean level may stay undecided; what must hold besides
/// is that a breakaway named there is right (its interval holds the truth), that every hidden
/// effect is named or undecided rather than "not seen", and that nothing else is named.
#[test]
fn combined_effects_in_closed_loop_are_named_or_undecided_never_wrong() {
    let mut exact = 0;
    let (mut dz_named, mut dz_right) = (0, 0);
    let mut accounted = 0;
    let mut extra = 0;
    let mut quiet = 0;
    let mut failures = Vec::new();
    let hidden = ["dead_zone", "saturation", "speed_ripple"];
    for seed in 0..DATASETS {
        let (motors, motor) = lab_combination(seed, 11.0);
        let m = motors[motor];
        let config = RobotConfig { motors, noise_rms_rad_s: 0.03, counts_per_rev: Some(3840), seed: 1300 + seed };
        let runs: Vec<Run> = (0..RUNS)
            .map(|r| {
                let refs = [reference_steps(seed * 100 + r, SAMPLES), reference_steps(seed * 100 + r + 50, SAMPLES)];
                closed_loop(RobotConfig { seed: config.seed * 1000 + r, ..config }, &refs, [(3.98, 10.0), (3.6, 6.9)])
            })
            .collect();
        let a = analyse(&runs, motor);
        let mut names = named(&a);
        names.sort_unstable();
        exact += usize::from(names == hidden);
        extra += usize::from(names.iter().any(|n| !hidden.contains(n)));
        let said = |e: &&str| a.considered.iter().any(|c| c.effect == *e && c.verdict != ident::Verdict::NotSeen);
        let all_said = hidden.iter().all(said);
        accounted += usize::from(all_said);
        let dz = interval(&a, "dead_zone", "breakaway_v");
        let right = dz.is_none_or(|[lo, hi]| lo <= m.breakaway_v && m.breakaway_v <= hi);
        dz_named += usize::from(dz.is_some());
        dz_right += usize::from(dz.is_some() && right);
        let clean_motor = analyse(&runs, 1 - motor);
        quiet += usize::from(named(&clean_motor).is_empty());
        if !right || !all_said || names != hidden {
            let verdicts: Vec<String> = a
                .considered
                .iter()
                .filter(|c| hidden.contains(&c.effect) && c.verdict != ident::Verdict::Named)
                .map(|c| format!("{} {}: {}", c.effect, c.verdict.name(), c.reason))
                .collect();
            failures.push(format!(
                "seed {seed}: breakaway {:.2} got {:?} {dz:?}, named {names:?}\n    {}",
                m.breakaway_v,
                param(&a, "dead_zone", "breakaway_v"),
                verdicts.join("\n    ")
            ));
        }
    }
    eprintln!(
        "combined, closed loop: exactly the three {exact}/{DATASETS}; a breakaway named {dz_named}/{DATASETS}, its \
         interval holding the truth {dz_right}/{dz_named}; each named or undecided {accounted}/{DATASETS}; a term not \
         there named {extra}/{DATASETS}; clean motor quiet {quiet}/{DATASETS}\n{}",
        failures.join("\n")
    );
    let fail = failures.join("\n");
    assert!(exact as f64 >= 0.9 * DATASETS as f64, "{fail}");
    assert!(dz_right as f64 >= 0.95 * dz_named as f64, "{fail}");
    assert!(accounted as f64 >= 0.9 * DATASETS as f64, "{fail}");
    assert!(extra as f64 <= 0.05 * DATASETS as f64, "{fail}");
    assert!(quiet as f64 >= 0.95 * DATASETS as f64, "{fail}");
}
