//! Comparisons on the independent generator (`ident/tests/ident/generator`: its own physics,
//! Coulomb friction, a cubic drag for a ceiling, an eccentric wheel whose ripple differs run to
//! run, a coloured load and encoder counts), closed through the firmware's PI: each
//! difference's interval holds the difference of what the wheels truly did.

use crate::generator::{COUNTS_PER_REV, LATTICE_RAD_S, Motor, Rng, SUBSTEPS, State, TICK_S};
use model::Pi;
use protocol::Wheel;
use station::compare::{Align, Input, compare};

/// A run of motor 1 under the PI: references 0 until `step_at_s`, then `to` for 4 s, then half
/// of it for 3 s. The measured run (counts differenced every tick), and the same run with the
/// wheel's true mean speed over each tick.
fn run(m: Motor, seed: u64, step_at_s: f64, to: f64, kp: f32, ki: f32, anti_windup: bool) -> (Input, Input) {
    let mut rng = Rng(seed);
    let mut st = State::new(m, 0.15, 0.4, &mut rng);
    let mut pi = Pi::new(kp, ki);
    pi.anti_windup = anti_windup;
    let empty = Input {
        file: format!("gen{seed}").into(),
        t_s: Vec::new(),
        speed_rad_s: [Vec::new(), Vec::new()],
        reference_rad_s: [Vec::new(), Vec::new()],
        voltage_v: [Vec::new(), Vec::new()],
        command_v: [Some(Vec::new()), None],
        gains: Some(([kp; 2], [ki; 2], anti_windup)),
        gain_changes_t_s: [Vec::new(), Vec::new()],
        segments: Vec::new(),
        line: Default::default(),
        lap_marks: Vec::new(),
        note: None,
        drive_mode: None,
    };
    let (mut measured, mut truth) = (empty.clone(), empty);
    let (mut last_counts, mut last_angle) = (st.counts(), st.angle_rad());
    let n = ((step_at_s + 7.0) / TICK_S) as usize;
    for k in 0..n {
        let t = k as f64 * TICK_S;
        let (c, a) = (st.counts(), st.angle_rad());
        let speed = (c - last_counts) * LATTICE_RAD_S;
        let true_speed = (a - last_angle) / TICK_S;
        (last_counts, last_angle) = (c, a);
        let r = if t < step_at_s - 1e-9 {
            0.0
        } else if t < step_at_s + 4.0 - 1e-9 {
            to
        } else {
            to / 2.0
        };
        let out = pi.step(r as f32, speed as f32, TICK_S as f32);
        for (input, w) in [(&mut measured, speed), (&mut truth, true_speed)] {
            input.t_s.push(t);
            input.speed_rad_s[0].push(w);
            input.reference_rad_s[0].push(r);
            input.voltage_v[0].push(f64::from(out.voltage_v));
            input.command_v[0].as_mut().unwrap().push(f64::from(out.command_v));
            // Motor 2 stands still.
            input.speed_rad_s[1].push(0.0);
            input.reference_rad_s[1].push(0.0);
            input.voltage_v[1].push(0.0);
        }
        for _ in 0..SUBSTEPS {
            st.substep(f64::from(out.voltage_v), &mut rng);
        }
    }
    (measured, truth)
}

#[test]
fn each_difference_holds_what_the_wheels_truly_did() {
    assert_eq!(COUNTS_PER_REV, 3840.0);
    let (mut held, mut total) = (0, 0);
    for seed in 0..20u64 {
        let motor = Motor::lab_like(seed, 2.0, 12.0, 0.3);
        for (kp_b, ki_b, aw_b, to) in [(3.98, 10.0, false, 11.0), (2.0, 5.0, true, 8.0)] {
            let shift = 0.37 * (seed % 3) as f64;
            let (a, ta) = run(motor, 1000 + seed, 1.0, to, 3.98, 10.0, true);
            let (b, tb) = run(motor, 2000 + seed, 1.0 + shift, to, kp_b, ki_b, aw_b);
            let align = Align::Step { index: 1 };
            let measured = compare(&[a, b], &align, Wheel::Left);
            let truth = compare(&[ta, tb], &align, Wheel::Left);
            let (t0a, t0b) = (measured.runs[0].t0_s.unwrap(), measured.runs[1].t0_s.unwrap());
            assert!((t0b - t0a - shift).abs() <= TICK_S + 1e-9, "aligned within a tick: {t0a} {t0b}");
            for d in &measured.differences {
                let Some(t) = truth.differences.iter().find(|x| x.metric == d.metric) else { continue };
                total += 1;
                let [lo, hi] = d.interval;
                if lo.is_none_or(|lo| t.value >= lo - 1e-9) && hi.is_none_or(|hi| t.value <= hi + 1e-9) {
                    held += 1;
                } else {
                    println!(
                        "seed {seed} {}: true {:.4} outside {:?} (measured {:.4})",
                        d.metric, t.value, d.interval, d.value
                    );
                }
            }
        }
    }
    println!("compare on the independent generator: {held}/{total} intervals hold the true difference");
    assert!(total >= 150, "{total}");
    assert!(held as f64 >= 0.95 * total as f64, "{held}/{total}");
}
