//! The analysis on data it did not make: a second generator, written here apart from `model`'s
//! plant, with its own physics, integration, excitation, noise and measurement.
//!
//! - Physics: a DC motor's mechanical lag driven through a motor driver, in speed units:
//!   `τ·ω' = K·(v_drive − f·sgn ω) − ω − load`, with Coulomb friction `f` (a wheel at rest
//!   sticks while `|K·v_drive − load| ≤ K·f`), the driver's own RC lag (the second pole), its
//!   voltage limit (the ceiling), its unequal legs (reverse gain) and a sagging supply (drift);
//!   an eccentric wheel adds a ripple locked to the wheel angle, a vibration one at a fixed
//!   frequency. Integrated exactly per 0.5 ms substep, the command delayed by a ring buffer.
//! - Process noise: a random load (Ornstein–Uhlenbeck) with a correlation time of 0.2–1 s, at
//!   0.5–2× the measurement error: what makes real residuals correlated.
//! - Measurement: the encoder's counts (3840 per revolution), differenced every 10 ms.
//! - Excitation: random steps and ramps of both signs, rests between, runs of 8–40 s; and
//!   closed-loop runs through the firmware's PI (`model::Pi`, the one thing shared: the
//!   controller is the firmware's, not a model of the plant).
//!
//! The analysis sees only the logged series. Targets: the hidden effect named with its
//! parameter within ±20 % in ≥ 95 %, its interval holding the truth in ≥ 90 %; ≤ 5 % false
//! alarms per motor-dataset on nulls and on the clean motor of every dataset; look-alikes told
//! apart in ≥ 90 %; the real robot's combination (dead zone, ceiling, ripple) named exactly,
//! nothing else, in ≥ 90 %. Every tally is printed (`--nocapture`) for docs/analysis.md.

use crate::generator::*;
use ident::analyse_motor;

/// An effect to hide: its name, what it does to a motor at a value, and the parameter the
/// analysis should report with its true value.
struct Hidden {
    effect: &'static str,
    range: (f64, f64),
    set: fn(&mut Motor, f64),
    param: &'static str,
    truth: fn(&Motor, f64) -> f64,
}

#[derive(Default)]
struct Tally {
    total: usize,
    named: usize,
    params_ok: usize,
    covered: usize,
    widths: Vec<f64>,
    exact: usize,
    clean_quiet: usize,
    failures: Vec<String>,
}

impl Tally {
    fn line(&self, what: &str) -> String {
        let mut w = self.widths.clone();
        w.sort_by(f64::total_cmp);
        let median = w.get(w.len() / 2).copied().unwrap_or(f64::NAN);
        format!(
            "{what}: named {}/{}, parameter ±20 % {}/{}, interval holds truth {}/{} (median width {:.1} % of the \
             value), nothing else named {}/{}, clean motor quiet {}/{}",
            self.named,
            self.total,
            self.params_ok,
            self.total,
            self.covered,
            self.total,
            median * 100.0,
            self.exact,
            self.total,
            self.clean_quiet,
            self.total
        )
    }
}

/// Hides `h` on one motor (alternating) in `DATASETS` datasets and tallies what is found.
fn hide(h: &Hidden, lp: Loop, seed0: u64) -> Tally {
    let mut t = Tally::default();
    let only: Option<u64> = std::env::var("ONLY").ok().and_then(|v| v.parse().ok());
    for k in 0..DATASETS {
        if only.is_some_and(|o| o != k) {
            continue;
        }
        let value = h.range.0 + (h.range.1 - h.range.0) * k as f64 / (DATASETS - 1) as f64;
        let seed = seed0 + k;
        let motor = (k % 2) as usize;
        let mut motors = [Motor::plain(seed), Motor::plain(seed + 500)];
        (h.set)(&mut motors[motor], value);
        let truth = (h.truth)(&motors[motor], value);
        let data = dataset(motors, lp, seed);
        let a = analyse_motor(motor, &data[motor]).unwrap();
        let quiet = analyse_motor(1 - motor, &data[1 - motor]).unwrap();
        t.total += 1;
        let names = named(&a);
        let is_named = names.contains(&h.effect);
        t.named += usize::from(is_named);
        t.exact += usize::from(names == [h.effect]);
        t.clean_quiet += usize::from(named(&quiet).is_empty());
        let got = found(&a, h.effect, h.param);
        let ok = got.is_some_and(|(v, _)| (v / truth - 1.0).abs() <= 0.2);
        let covered = got.is_some_and(|(_, [lo, hi])| lo <= truth && truth <= hi);
        t.params_ok += usize::from(ok);
        t.covered += usize::from(covered);
        if let Some((_, [lo, hi])) = got {
            t.widths.push((hi - lo) / truth.abs());
        }
        if !ok || !covered || names != [h.effect] || !named(&quiet).is_empty() {
            t.failures.push(format!(
                "  dataset {k} value {value:.3} truth {truth:.3} motor {}: got {got:?}, named {names:?}, clean motor {:?}, \
                 undecided {:?}",
                motor + 1,
                named(&quiet),
                a.undecided.iter().map(|u| u.effect).collect::<Vec<_>>()
            ));
        }
    }
    t
}

fn assert_tally(what: &str, t: &Tally) {
    let line = t.line(what);
    eprintln!("{line}\n{}", t.failures.join("\n"));
    let fail = format!("{line}\n{}", t.failures.join("\n"));
    assert!(at_least(t.named, t.total, 0.95), "{fail}");
    assert!(at_least(t.params_ok, t.total, 0.95), "{fail}");
    assert!(at_least(t.covered, t.total, 0.90), "{fail}");
    assert!(at_least(t.exact, t.total, 0.90), "look-alikes: {fail}");
    assert!(at_least(t.clean_quiet, t.total, 0.95), "{fail}");
}

fn effect(which: &str) -> Hidden {
    match which {
        "dead_zone" => Hidden {
            effect: "dead_zone",
            range: (0.4, 1.8),
            set: |m, v| m.friction_v = v,
            param: "breakaway_v",
            truth: |_, v| v,
        },
        "saturation" => Hidden {
            effect: "saturation",
            range: (4.5, 2.8),
            set: |m, v| m.drive_limit_v = v,
            param: "max_speed_rad_s",
            truth: |m, _| m.ceiling_rad_s(),
        },
        "speed_ripple" => Hidden {
            effect: "speed_ripple",
            range: (0.12, 0.4),
            set: |m, v| m.eccentric_rad_s = v,
            param: "amplitude_rad_s",
            truth: |_, v| v,
        },
        "second_pole" => Hidden {
            effect: "second_pole",
            range: (0.08, 0.25),
            set: |m, v| m.driver_lag_s = v,
            param: "time_constant_s",
            truth: |_, v| v,
        },
        "gain_drift" => Hidden {
            effect: "gain_drift",
            range: (-20.0, -45.0),
            set: |m, v| m.supply_drift_percent_per_min = v,
            param: "percent_per_min",
            truth: |_, v| v,
        },
        "direction_asymmetry" => Hidden {
            effect: "direction_asymmetry",
            range: (0.88, 0.6),
            set: |m, v| m.reverse_scale = v,
            param: "reverse_gain_ratio",
            truth: |_, v| v,
        },
        _ => Hidden {
            effect: "periodic_disturbance",
            range: (0.12, 0.3),
            set: |m, v| m.vibration = Some((v, 1.3 + 4.0 * (v - 0.12))),
            param: "amplitude_rad_s",
            truth: |_, v| v,
        },
    }
}

#[test]
fn independent_dead_zone() {
    assert_tally("dead_zone", &hide(&effect("dead_zone"), Loop::Open, 10_000));
}

#[test]
fn independent_saturation() {
    assert_tally("saturation", &hide(&effect("saturation"), Loop::Open, 11_000));
}

#[test]
fn independent_speed_ripple_not_a_vibration() {
    assert_tally("speed_ripple", &hide(&effect("speed_ripple"), Loop::Open, 12_000));
}

/// The look-alike outside the catalogue, told apart from the eccentric wheel. Its fade at low
/// speed is not the model's `tanh`, and a four-fold jackknife has three degrees of freedom, so
/// the amplitude's interval is held to at least what the noise at the vibration's frequency
/// allows (`floors::amplitude_se`); without that floor 17/20 held the truth.
#[test]
fn independent_vibration_not_an_eccentric_wheel() {
    assert_tally("periodic_disturbance", &hide(&effect("periodic_disturbance"), Loop::Open, 13_000));
}

#[test]
fn independent_second_pole() {
    assert_tally("second_pole", &hide(&effect("second_pole"), Loop::Open, 14_000));
}

#[test]
fn independent_gain_drift() {
    assert_tally("gain_drift", &hide(&effect("gain_drift"), Loop::Open, 15_000));
}

#[test]
fn independent_direction_asymmetry() {
    assert_tally("direction_asymmetry", &hide(&effect("direction_asymmetry"), Loop::Open, 16_000));
}

/// Nulls, open and closed loop, and a longer delay (the second pole's look-alike): nothing but
/// the lattice may be named, on either motor.
#[test]
fn independent_nulls_and_a_longer_delay_name_nothing() {
    let mut alarms = Vec::new();
    let mut total = 0;
    for (lp, seed0, delay) in [(Loop::Open, 20_000, false), (Loop::Closed, 21_000, false), (Loop::Open, 22_000, true)] {
        for k in 0..DATASETS {
            let seed = seed0 + k;
            let mut motors = [Motor::plain(seed), Motor::plain(seed + 500)];
            if delay {
                motors[0].delay_s = 0.1 + 0.004 * k as f64;
            }
            let data = dataset(motors, lp, seed);
            for (motor, runs) in data.iter().enumerate() {
                let a = analyse_motor(motor, runs).unwrap();
                total += 1;
                let q = found(&a, "quantization", "step_rad_s").map(|x| x.0);
                assert!(q.is_some_and(|q| (q / LATTICE_RAD_S - 1.0).abs() < 0.01), "lattice: {q:?}");
                if !named(&a).is_empty() {
                    alarms.push(format!("  {lp:?} delay {delay} dataset {k} motor {}: {:?}", motor + 1, named(&a)));
                }
            }
        }
    }
    eprintln!("nulls (open, closed, longer delay): {} false alarms in {total}\n{}", alarms.len(), alarms.join("\n"));
    assert!(alarms.len() as f64 <= 0.05 * total as f64, "{}", alarms.join("\n"));
}

/// The real robot's combination — dead zone, ceiling and eccentric wheel on one motor at
/// once — open loop and closed loop through the firmware's PI: exactly those three.
#[test]
fn independent_combined_open_and_closed_loop() {
    let loops: Vec<(Loop, u64)> = match std::env::var("LOOP").as_deref() {
        Ok("closed") => vec![(Loop::Closed, 31_000)],
        _ => vec![(Loop::Open, 30_000), (Loop::Closed, 31_000)],
    };
    for (lp, seed0) in loops {
        let mut exact = 0;
        let mut quiet = 0;
        let mut extra = 0;
        let mut accounted = 0;
        let mut failures = Vec::new();
        let only: Option<u64> = std::env::var("ONLY").ok().and_then(|v| v.parse().ok());
        for k in 0..DATASETS {
            if only.is_some_and(|o| o != k) {
                continue;
            }
            let f = k as f64 / (DATASETS - 1) as f64;
            let seed = seed0 + k;
            let motor = (k % 2) as usize;
            let mut motors = [Motor::plain(seed), Motor::plain(seed + 500)];
            let m = &mut motors[motor];
            m.friction_v = 0.6 + 1.0 * f;
            // The ceiling at 55–75 % of what 6 V would give: the runs run into it.
            m.drive_limit_v = m.friction_v + (6.0 - m.friction_v) * (0.75 - 0.2 * f);
            m.eccentric_rad_s = 0.3 - 0.15 * f;
            let data = dataset(motors, lp, seed);
            let a = analyse_motor(motor, &data[motor]).unwrap();
            // Closed loop, a ceiling above every reference the PI held is not shown by a held
            // reference: then it is undecided for that reason, and the other two named.
            let references_only = lp == Loop::Closed
                && a.considered.iter().any(|c| {
                    c.effect == "saturation"
                        && c.verdict == ident::Verdict::Undecided
                        && c.reason.contains("controller holding its reference")
                });
            let ok = named(&a) == ["dead_zone", "saturation", "speed_ripple"]
                || references_only && named(&a) == ["dead_zone", "speed_ripple"];
            exact += usize::from(ok);
            let hidden = ["dead_zone", "saturation", "speed_ripple"];
            extra += usize::from(named(&a).iter().any(|n| !hidden.contains(n)));
            let said = |e: &&str| a.considered.iter().any(|c| c.effect == *e && c.verdict != ident::Verdict::NotSeen);
            accounted += usize::from(hidden.iter().all(said) && extra_free(&a, &hidden));
            let clean = analyse_motor(1 - motor, &data[1 - motor]).unwrap();
            quiet += usize::from(named(&clean).is_empty());
            if !ok || !named(&clean).is_empty() {
                let missed: Vec<String> = a
                    .considered
                    .iter()
                    .filter(|c| hidden.contains(&c.effect) && !named(&a).contains(&c.effect))
                    .map(|c| format!("{} {}: {}", c.effect, c.verdict.name(), c.reason))
                    .collect();
                failures.push(format!(
                    "  dataset {k} motor {}: {:?} clean {:?}\n    {}",
                    motor + 1,
                    named(&a),
                    named(&clean),
                    missed.join("\n    ")
                ));
            }
        }
        eprintln!(
            "combined {lp:?} loop: exactly the hidden three {exact}/{DATASETS}, each named or undecided and nothing \
             else {accounted}/{DATASETS}, a term not there named {extra}/{DATASETS}, clean motor quiet {quiet}/{DATASETS}\n{}",
            failures.join("\n")
        );
        // Exactly the three in ≥ 90 %, open loop and closed (#21 item 4): the steady levels
        // the PI holds pin the static curve as open-loop steps do (the dead zone by
        // extrapolation). The PI fights the ripple, so now and then it stays undecided near the
        // floor: closed loop every hidden effect must also be named or undecided.
        assert!(at_least(exact, DATASETS as usize, 0.9), "{lp:?}: {}", failures.join("\n"));
        if lp == Loop::Closed {
            assert!(at_least(accounted, DATASETS as usize, 0.95), "{lp:?}: {}", failures.join("\n"));
        }
        assert!(at_least(quiet, DATASETS as usize, 0.95), "{lp:?}: {}", failures.join("\n"));
        assert!(
            extra as f64 <= 0.15 * DATASETS as f64,
            "{lp:?}: terms named that are not there: {}",
            failures.join("\n")
        );
    }
}
