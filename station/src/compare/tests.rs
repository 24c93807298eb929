//! Comparisons on runs whose truth is known: the simulated lab robot (dead zone, ceiling,
//! ripple, noise, encoder counts) in closed loop through the firmware's PI, the wheel's true
//! motion kept beside what the encoder measured.

use super::*;
use model::{Pi, RobotConfig, SimRobot};

/// A closed-loop run: references 0 until `step_at_s`, then `to` for 4 s, then half of it for
/// 3 s; the measured run, and the same run with the wheel's true average speed over each tick
/// in place of the encoder's.
fn closed_loop(seed: u64, step_at_s: f64, to: f32, kp: f32, ki: f32, anti_windup: bool) -> (Input, Input) {
    closed_loop_on(RobotConfig::lab(seed), step_at_s, to, kp, ki, anti_windup)
}

/// The lab robot's motors as recorded (dead zone, ceiling, their lag) on the encoder's counts,
/// no ripple and no noise: a step can settle into the band of one count. (The lab's Table 5
/// model, `none`, rings with the lab's gains.)
fn smooth(seed: u64) -> RobotConfig {
    let mut spec = model::EffectsSpec::none();
    for e in [model::Effect::DeadZone, model::Effect::Saturation, model::Effect::Quantization] {
        spec.set(e, None);
    }
    RobotConfig::from_effects(&spec, seed)
}

fn closed_loop_on(config: RobotConfig, step_at_s: f64, to: f32, kp: f32, ki: f32, anti_windup: bool) -> (Input, Input) {
    let seed = config.seed;
    let mut robot = SimRobot::new(config);
    let mut pi = [Pi::new(kp, ki), Pi::new(kp, ki)];
    for p in &mut pi {
        p.anti_windup = anti_windup;
    }
    let n = ((step_at_s + 7.0) / 0.01) as usize;
    let mut measured = Input {
        command_v: [Some(Vec::new()), Some(Vec::new())],
        gains: Some(([kp; 2], [ki; 2], anti_windup)),
        ..blank(&format!("seed{seed}"))
    };
    let mut truth = measured.clone();
    let mut u = [0.0f32; 2];
    for k in 0..n {
        let before = robot.true_angle_rad();
        let w = robot.step(u);
        let after = robot.true_angle_rad();
        let t = (k + 1) as f64 * 0.01;
        let r = if t < step_at_s - 1e-9 {
            0.0
        } else if t < step_at_s + 4.0 - 1e-9 {
            to
        } else {
            to / 2.0
        };
        for m in 0..2 {
            let out = pi[m].step(r, w[m], 0.01);
            for (run, speed) in [(&mut measured, f64::from(w[m])), (&mut truth, (after[m] - before[m]) / 0.01)] {
                run.speed_rad_s[m].push(speed);
                run.reference_rad_s[m].push(f64::from(r));
                run.voltage_v[m].push(f64::from(out.voltage_v));
                if let Some(c) = &mut run.command_v[m] {
                    c.push(f64::from(out.command_v));
                }
            }
            u[m] = out.voltage_v;
        }
        measured.t_s.push(t);
        truth.t_s.push(t);
    }
    (measured, truth)
}

fn step1() -> Align {
    Align::Step { index: 1 }
}

/// Two runs whose first steps lie 1.37 s apart align within a tick, and each run's metrics
/// are what `steps` measures on it.
#[test]
fn runs_align_at_their_first_step_and_the_table_is_steps_own() {
    let (a, _) = closed_loop(1, 1.0, 8.0, 3.98, 10.0, true);
    let (b, _) = closed_loop(2, 2.37, 8.0, 2.0, 5.0, true);
    let c = compare(&[a.clone(), b.clone()], &step1(), Wheel::Left);
    let (t_a, t_b) = (c.runs[0].t0_s.unwrap(), c.runs[1].t0_s.unwrap());
    assert!(((t_b - t_a) - 1.37).abs() <= 0.01 + 1e-9, "{t_a} {t_b}");
    for (input, run) in [&a, &b].into_iter().zip(&c.runs) {
        let all = steps(&step_input(input, 0, &input.reference_rad_s[0]));
        assert_eq!(run.metrics.as_ref(), all.first(), "{}", run.label);
        assert_eq!(run.anchor, Some("reference step"));
    }
    // The second step (to half the speed) is `step:2`.
    let c2 = compare(std::slice::from_ref(&a), &Align::Step { index: 2 }, Wheel::Left);
    assert!((c2.runs[0].t0_s.unwrap() - 5.0).abs() < 0.011, "{:?}", c2.runs[0].t0_s);
    assert_eq!(c2.runs[0].metrics.as_ref().unwrap().to_rad_s, 4.0);
    // Kinds of difference: B against A for every metric both runs have.
    assert!(c.differences.iter().all(|d| d.run == "B" && d.against == "A"));
    assert!(c.differences.iter().any(|d| d.metric == "rise_s"));
}

/// Each difference's interval holds the difference of the wheels' true motion: 20 seeds of
/// windup against anti-windup at a step into the clamp and of two gain sets on the lab robot,
/// and of two gain sets on a smooth robot (where steps settle).
#[test]
fn each_difference_holds_the_true_one() {
    let (mut held, mut total, mut bounded, mut settling) = (0, 0, 0, 0);
    for seed in 0..20u64 {
        for (kp_b, ki_b, aw_b, to, lab) in
            [(3.98, 10.0, false, 11.0, true), (2.0, 5.0, true, 8.0, true), (2.0, 5.0, true, 6.0, false)]
        {
            let config = |s: u64| if lab { RobotConfig::lab(s) } else { smooth(s) };
            let shift = 0.37 * (seed % 3) as f64;
            let (a, ta) = closed_loop_on(config(100 + seed), 1.0, to, 3.98, 10.0, true);
            let (b, tb) = closed_loop_on(config(200 + seed), 1.0 + shift, to, kp_b, ki_b, aw_b);
            for wheel in Wheel::ALL {
                let measured = compare(&[a.clone(), b.clone()], &step1(), wheel);
                let truth = compare(&[ta.clone(), tb.clone()], &step1(), wheel);
                for d in &measured.differences {
                    let Some(t) = truth.differences.iter().find(|x| x.metric == d.metric) else { continue };
                    total += 1;
                    settling += usize::from(d.metric == "settling_s");
                    let [lo, hi] = d.interval;
                    if lo.is_some() && hi.is_some() {
                        bounded += 1;
                    }
                    let inside = lo.is_none_or(|lo| t.value >= lo - 1e-9) && hi.is_none_or(|hi| t.value <= hi + 1e-9);
                    if inside {
                        held += 1;
                    } else {
                        println!(
                            "seed {seed} {wheel:?} {}: true {:.4} in {:?}? measured {:.4}",
                            d.metric, t.value, d.interval, d.value
                        );
                    }
                }
            }
        }
    }
    println!(
        "compare: {held}/{total} differences' intervals hold the true one ({bounded} bounded on both sides, \
         {settling} settling times)"
    );
    assert!(total >= 600 && settling >= 20, "{total} {settling}");
    assert!(held as f64 >= 0.95 * total as f64, "{held}/{total}");
    assert!(bounded as f64 >= 0.5 * total as f64, "{bounded}/{total}: intervals this loose say nothing");
}

/// A run without references aligns at its voltage step and is measured against the level it
/// reached; a run without the event asked for is named, and the others are still compared.
#[test]
fn an_open_loop_run_aligns_at_its_voltage_step_and_one_without_is_named() {
    let mut robot = SimRobot::new(RobotConfig::lab(5));
    let mut open = blank("open.mat");
    for k in 0..600 {
        let t = k as f64 * 0.01;
        let v = if t >= 0.5 { 4.5 } else { 0.0 };
        let w = robot.step([v, 0.0]);
        open.t_s.push(t);
        for (m, wm) in w.iter().enumerate() {
            open.speed_rad_s[m].push(f64::from(*wm));
            open.reference_rad_s[m].push(f64::NAN);
            open.voltage_v[m].push(if m == 0 { f64::from(v) } else { 0.0 });
        }
    }
    let (closed, _) = closed_loop(3, 1.0, 8.0, 3.98, 10.0, true);
    let c = compare(&[open.clone(), closed], &step1(), Wheel::Left);
    assert_eq!(c.runs[0].anchor, Some("voltage step (no references recorded)"));
    assert!((c.runs[0].t0_s.unwrap() - 0.5).abs() < 1e-9);
    let m = c.runs[0].metrics.as_ref().unwrap();
    assert!((m.to_rad_s - 10.3).abs() < 1.0, "the lab's 4.5 V level: {m:?}");
    assert!(m.rise_s.is_some());
    // Motor 2 of the open-loop run never moves: named, and the closed run still measured.
    let c = compare(&[open.clone(), closed_loop(4, 1.0, 8.0, 3.98, 10.0, true).0], &step1(), Wheel::Right);
    assert!(c.runs[0].missing.as_deref().unwrap().contains("never leaves rest"), "{:?}", c.runs[0].missing);
    assert!(c.runs[1].metrics.is_some());
    assert!(c.differences.is_empty(), "one run measured: nothing to differ from");
    // step:2 of a run without references says which alignments it takes.
    let c = compare(&[open], &Align::Step { index: 2 }, Wheel::Left);
    assert!(c.runs[0].missing.as_deref().unwrap().contains("only step:1"));
}

/// A trigger aligns at the crossing, an offset at the run's start plus it.
#[test]
fn triggers_and_offsets_align_where_they_say() {
    let (a, _) = closed_loop(7, 1.0, 8.0, 3.98, 10.0, true);
    let trig: Align = "trigger:speed>4".parse().unwrap();
    let c = compare(std::slice::from_ref(&a), &trig, Wheel::Left);
    let t0 = c.runs[0].t0_s.unwrap();
    let k = a.t_s.iter().position(|&t| t == t0).unwrap();
    assert!(a.speed_rad_s[0][k] > 4.0 && a.speed_rad_s[0][k - 1] <= 4.0);
    let off = compare(std::slice::from_ref(&a), &"offset:2.5".parse().unwrap(), Wheel::Left);
    assert!((off.runs[0].t0_s.unwrap() - (a.t_s[0] + 2.5)).abs() < 1e-12);
    let never = compare(&[a], &"trigger:speed>50".parse().unwrap(), Wheel::Left);
    assert_eq!(never.runs[0].missing.as_deref(), Some("its speed never goes above 50"));
}

/// The CSV has one column per trace, named with its run and unit, and t = 0 on a row.
#[test]
fn the_csv_lays_the_runs_on_one_axis() {
    let (a, _) = closed_loop(8, 1.0, 8.0, 3.98, 10.0, true);
    let (b, _) = closed_loop(9, 2.37, 8.0, 3.98, 10.0, true);
    let inputs = [a, b];
    let c = compare(&inputs, &step1(), Wheel::Left);
    let traces = export::aligned(&inputs, &c.runs, Wheel::Left);
    let mut out = Vec::new();
    export::write_csv(&mut out, &traces, Wheel::Left, 0.01).unwrap();
    let text = String::from_utf8(out).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_rel_s,A speed m1 [rad/s],A reference m1 [rad/s],A voltage m1 [V],B speed m1 [rad/s],B reference m1 \
         [rad/s],B voltage m1 [V]"
    );
    let zero = text.lines().find(|l| l.starts_with("0.0000,")).unwrap();
    let cells: Vec<&str> = zero.split(',').collect();
    assert_eq!((cells[2], cells[5]), ("8", "8"), "both references have just stepped at t = 0: {zero}");
    let before = text.lines().find(|l| l.starts_with("-0.0100,")).unwrap();
    let cells: Vec<&str> = before.split(',').collect();
    assert_eq!((cells[2], cells[5]), ("0", "0"), "{before}");
}

/// A difference that is there is told: windup (no anti-windup) against anti-windup overshoots
/// more on a step up to near the ceiling, and on a step past it (held on the clamp, as the lab's
/// 20 rad/s run) commands far more; the intervals say so, not merely that the two might be the
/// same. (On a step the wheel reaches quickly both peak at the first tick's `kp·e`.)
#[test]
fn windup_is_told_apart_from_anti_windup() {
    let mut told = [0usize; 2];
    for seed in 0..20u64 {
        for (i, (to, metric)) in [(12.0, "overshoot_percent"), (14.0, "peak_command_v")].into_iter().enumerate() {
            let (a, _) = closed_loop(300 + seed, 1.0, to, 3.98, 10.0, true);
            let (b, _) = closed_loop(400 + seed, 1.0, to, 3.98, 10.0, false);
            let c = compare(&[a, b], &step1(), Wheel::Left);
            let d = c.differences.iter().find(|d| d.metric == metric).unwrap();
            if d.interval[0].is_some_and(|lo| lo > 0.0) {
                told[i] += 1;
            }
        }
    }
    println!("compare: windup's larger overshoot told in {}/20 seeds, its larger command in {}/20", told[0], told[1]);
    assert!(told[0] >= 18 && told[1] >= 18, "{told:?}");
}

/// Aligned at a gain change, each run is measured on the step that follows it; a run that
/// records no gain change (a CSV, a MATLAB file) is named with why and left out.
#[test]
fn runs_align_at_a_gain_change_and_measure_the_step_after_it() {
    let (mut a, _) = closed_loop(1, 1.0, 8.0, 3.98, 10.0, true);
    let (mut b, _) = closed_loop(2, 2.37, 8.0, 2.0, 5.0, true);
    // New gains confirmed half a second before each run's first step.
    a.gain_changes_t_s[0] = vec![0.5];
    b.gain_changes_t_s[0] = vec![1.87];
    let (plain, _) = closed_loop(3, 1.0, 8.0, 3.98, 10.0, true);
    let c = compare(&[a.clone(), b.clone(), plain], &Align::Gain { index: 1 }, Wheel::Left);
    assert_eq!(c.align.kind, "gain");
    let (t_a, t_b) = (c.runs[0].t0_s.unwrap(), c.runs[1].t0_s.unwrap());
    assert!((t_a - 0.5).abs() <= 0.01 && (t_b - 1.87).abs() <= 0.01, "{t_a} {t_b}");
    for (input, run) in [&a, &b].into_iter().zip(&c.runs) {
        let first = steps(&step_input(input, 0, &input.reference_rad_s[0])).into_iter().next();
        assert_eq!(run.metrics, first, "the step after the change: {}", run.label);
    }
    assert!(c.runs[2].missing.as_deref().is_some_and(|m| m.contains("records no gain change")), "{:?}", c.runs[2]);
    assert!(c.differences.iter().all(|d| d.run == "B"), "the run without the event is left out");
    let too_far = compare(&[a], &Align::Gain { index: 2 }, Wheel::Left);
    assert_eq!(too_far.runs[0].missing.as_deref(), Some("it has 1 gain change(s) on this motor, not 2"));
}

/// A recording's confirmed gain changes come back from its MCAP as the run's gain changes,
/// per motor, on the run's clock.
#[test]
fn a_recordings_gain_changes_are_read_back_per_motor() {
    use crate::link::{Event, Inbound, LinkConfig, Source};
    use protocol::{Params, Sample, Uplink};
    let path = std::env::temp_dir().join(format!("gs-compare-gains-{}.mcap", std::process::id()));
    let config = LinkConfig { source: Source::demo(), legacy: None };
    let file = std::fs::File::create(&path).unwrap();
    let mut rec = crate::record::Recorder::new(std::io::BufWriter::new(file), &config).unwrap();
    let t0_ns = 1_700_000_000_000_000_000u64;
    let params =
        |kp: f32| Params { kp: [kp, 3.6], ki: [10.0, 6.9], reference_rad_s: [0.0; 2], entry: 0, anti_windup: true };
    for seq in 0..300u32 {
        let t = t0_ns + u64::from(seq) * 10_000_000;
        if seq == 0 || seq == 120 {
            let p = params(if seq == 0 { 3.98 } else { 2.5 });
            rec.record(&Inbound::at(t, Event::Uplink(Uplink::Params(p)))).unwrap();
        }
        let s = Sample {
            seq,
            t_us: u64::from(seq) * 10_000,
            speed_rad_s: [0.0; 2],
            reference_rad_s: [0.0; 2],
            voltage_v: [0.0; 2],
            command_v: [0.0; 2],
        };
        rec.record(&Inbound::at(t, Event::Uplink(Uplink::Sample(s)))).unwrap();
    }
    rec.finish().unwrap();
    let input = Input::load(&path).unwrap();
    assert_eq!(input.gain_changes_t_s[1], Vec::<f64>::new(), "motor 2's gains never changed");
    let at = &input.gain_changes_t_s[0];
    assert_eq!(at.len(), 1, "{at:?}");
    let t_change = input.t_s[120];
    assert!((at[0] - t_change).abs() < 0.011, "{at:?} against {t_change}");

    // The decoded columns were kept beside it: read back from there, the run is the same.
    let kept = cache::load(&path).expect("the columns kept beside the recording");
    assert_eq!(format!("{kept:?}"), format!("{input:?}"));
    assert_eq!(format!("{:?}", Input::load(&path).unwrap()), format!("{input:?}"));
    // A cache cut short is passed over (and written anew); one older than its recording too.
    let cols = cache::path_for(&path).unwrap();
    let bytes = std::fs::read(&cols).unwrap();
    std::fs::write(&cols, &bytes[..bytes.len() - 3]).unwrap();
    assert!(cache::load(&path).is_none(), "a cut cache is not read");
    assert_eq!(format!("{:?}", Input::load(&path).unwrap()), format!("{input:?}"));
    assert!(cache::load(&path).is_some(), "written anew");
    std::thread::sleep(std::time::Duration::from_millis(20));
    std::fs::write(&path, std::fs::read(&path).unwrap()).unwrap();
    assert!(cache::load(&path).is_none(), "the recording was written after its cache");
    let _ = std::fs::remove_file(&cols);
    let _ = std::fs::remove_file(path);
}

/// The generator's own motor as the identification names it.
fn generator_model(p: &model::MotorParams) -> ident::MotorModel {
    ident::MotorModel::of_params(p)
}

/// With the model that made the runs, each run's prediction (its own gains and anti-windup,
/// its own references) measures as the run does: windup's overshoot and wound-up command are
/// predicted, anti-windup's absence of both too; a run whose gains are not recorded is named.
#[test]
fn the_generators_own_model_predicts_each_runs_metrics() {
    let lab = RobotConfig::lab(0);
    let pm = predict::PredictModel {
        model: generator_model(&lab.motors[0]),
        terms: vec!["dead_zone", "saturation", "speed_ripple"],
        fitted_on: "the generator".into(),
    };
    let mut close = [0usize; 2];
    for seed in 0..10u64 {
        let (a, _) = closed_loop(500 + seed, 1.0, 11.0, 3.98, 10.0, true);
        let (b, _) = closed_loop(600 + seed, 1.0, 11.0, 3.98, 10.0, false);
        let c = compare_predicted(&[a, b], &[], &step1(), Wheel::Left, &[Some(pm.clone()), Some(pm.clone())]);
        for (i, run) in c.runs.iter().enumerate() {
            let (m, p) = (run.metrics.as_ref().unwrap(), run.prediction.as_ref().unwrap());
            let (mo, po) = (m.overshoot_percent.unwrap_or(0.0), p.overshoot_percent.unwrap_or(0.0));
            let (mc, pc) = (m.peak_command_v.unwrap(), p.peak_command_v.unwrap());
            println!("seed {seed} run {i}: overshoot {mo:.1} vs {po:.1} %, peak command {mc:.1} vs {pc:.1} V");
            let (mr, pr) = (m.rise_s.unwrap(), p.rise_s.unwrap());
            if (mo - po).abs() <= 5.0 && (mc - pc).abs() <= 0.15 * mc.abs().max(6.0) && (mr - pr).abs() <= 0.05 {
                close[i] += 1;
            }
        }
        assert_eq!(c.runs[1].prediction_model.as_ref().unwrap().model, "foptd + dead_zone + saturation + speed_ripple");
    }
    assert!(close[0] >= 9 && close[1] >= 9, "{close:?}");
    let (mut no_gains, _) = closed_loop(7, 1.0, 8.0, 3.98, 10.0, true);
    no_gains.gains = None;
    let c = compare_predicted(&[no_gains], &[], &step1(), Wheel::Left, &[Some(pm)]);
    assert!(c.runs[0].prediction.is_none());
    assert!(c.runs[0].prediction_missing.as_deref().unwrap().contains("not the gains"), "{:?}", c.runs[0]);
}

/// A run of steady turns at wheel speeds `w` (left, right) for `secs`, as a CSV import reads it.
fn turning(name: &str, w: [f64; 2], secs: f64) -> Input {
    let n = (secs / 0.01) as usize;
    Input {
        t_s: (0..n).map(|k| k as f64 * 0.01).collect(),
        speed_rad_s: [vec![w[0]; n], vec![w[1]; n]],
        reference_rad_s: [vec![f64::NAN; n], vec![f64::NAN; n]],
        voltage_v: [vec![3.0; n], vec![4.0; n]],
        ..blank(name)
    }
}

/// A run with no samples and nothing recorded beside them, as a file that says nothing else.
fn blank(name: &str) -> Input {
    Input {
        file: name.into(),
        t_s: Vec::new(),
        speed_rad_s: [Vec::new(), Vec::new()],
        reference_rad_s: [Vec::new(), Vec::new()],
        voltage_v: [Vec::new(), Vec::new()],
        command_v: [None, None],
        gains: None,
        gain_changes_t_s: [Vec::new(), Vec::new()],
        segments: Vec::new(),
        line: Default::default(),
        lap_marks: Vec::new(),
        note: None,
        drive_mode: None,
    }
}

/// Two runs of laps, the second 10 % faster: aligned at their first lap, on the distance
/// from its start, the lap times differ by the period's tenth and the interval holds it; a
/// straight run has no laps, and a fifth lap of three is named as such.
#[test]
fn laps_align_at_their_start_on_a_distance_axis_and_differ_in_time() {
    let omega = model::WHEEL_RADIUS_M * 2.0 / protocol::contract::TRACK_M;
    let period_s = std::f64::consts::TAU / omega;
    let slow = turning("slow.csv", [4.0, 6.0], 3.5 * period_s);
    let fast = turning("fast.csv", [4.4, 6.6], 3.5 * period_s);
    let straight = turning("straight.csv", [5.0, 5.0], 10.0);
    let c = compare(&[slow.clone(), fast.clone(), straight], &Align::Lap { index: 1 }, Wheel::Left);
    assert_eq!((c.align.kind, c.align.axis), ("lap", "distance_m"));
    let (a, b) = (c.runs[0].lap.as_ref().unwrap(), c.runs[1].lap.as_ref().unwrap());
    assert!((a.time_s - period_s).abs() < 0.03 && (b.time_s - period_s / 1.1).abs() < 0.03, "{a:?} {b:?}");
    let truth = period_s / 1.1 - period_s;
    let d = c.differences.iter().find(|d| d.metric == "lap_time_s").unwrap();
    let [lo, hi] = [d.interval[0].unwrap(), d.interval[1].unwrap()];
    assert!(lo <= truth && truth <= hi && hi - lo <= 0.081, "{truth} in {d:?}");
    let v = c.differences.iter().find(|d| d.metric == "mean_speed_m_s").unwrap();
    assert!((v.value - 0.1 * a.mean_speed_m_s).abs() < 0.01 * a.mean_speed_m_s, "{v:?}");
    assert!(c.runs[0].metrics.is_none(), "a lap, not a step");
    assert!(c.runs[2].missing.as_deref().unwrap().contains("no laps"), "{:?}", c.runs[2]);
    let fifth = compare(std::slice::from_ref(&slow), &Align::Lap { index: 5 }, Wheel::Left);
    assert_eq!(fifth.runs[0].missing.as_deref(), Some("it has 3 lap(s), not 5"));
    // On the distance axis, both runs are at 0 at their lap's start and one circle on at its end.
    let traces = export::aligned(&[slow, fast], &c.runs[..2], Wheel::Left);
    let circle = std::f64::consts::TAU * 0.4125;
    for (t, l) in traces.iter().zip([a, b]) {
        let d = t.distance_rel_m.as_ref().unwrap();
        let k0 = t.t_rel_s.partition_point(|&x| x < 0.0);
        let k1 = t.t_rel_s.partition_point(|&x| x < l.time_s - 1e-9);
        assert!(d[k0].abs() < 1e-9 && (d[k1] - circle).abs() < 0.02 * circle, "{} {}", d[k0], d[k1]);
    }
    let mut out = Vec::new();
    export::write_csv(&mut out, &traces, Wheel::Left, 0.01).unwrap();
    let text = String::from_utf8(out).unwrap();
    assert!(text.starts_with("d_rel_m,A speed m1 [rad/s]"), "{}", &text[..80]);
}
