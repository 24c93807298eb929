use super::*;

/// `n` samples at 100 Hz: speeds `w(k)`, second pair `x(k)` on both motors.
fn run(n: usize, w: impl Fn(usize) -> f64, x: impl Fn(usize) -> f64) -> MatRun {
    let col = |f: &dyn Fn(usize) -> f64| (0..n).map(f).collect::<Vec<f64>>();
    MatRun {
        variable: "data".into(),
        t_s: (1..=n).map(|k| k as f64 * 0.01).collect(),
        seq: (1..=n as u32).collect(),
        speed_rad_s: [col(&w), col(&w)],
        second: [col(&x), col(&x)],
    }
}

/// A speed that follows held steps of `level(k)` with a 0.2 s lag.
fn follows(level: fn(usize) -> f64) -> impl Fn(usize) -> f64 {
    move |k| {
        let start = k - k % 200;
        level(k) * (1.0 - (-((k - start) as f64) * 0.01 / 0.2).exp())
    }
}

fn steps(k: usize) -> f64 {
    [0.0, 4.0, 8.0, 2.0, 10.0][(k / 200) % 5]
}

#[test]
fn held_steps_the_speeds_settle_on_are_references() {
    let (layout, why) = guess_layout(&run(1000, follows(steps), steps));
    assert_eq!(layout.to_string(), "w1,w2,r1,r2", "{why}");
}

#[test]
fn a_controllers_output_is_voltages_and_a_wound_up_command_says_so() {
    let pi_like = |k: usize| 3.0 + (k as f64 * 0.7).sin();
    let (layout, why) = guess_layout(&run(1000, |k| k as f64 * 0.01, pi_like));
    assert_eq!(layout.to_string(), "w1,w2,u1,u2", "{why}");
    let wound = |k: usize| 40.0 * (k as f64 * 0.01).sin();
    let (layout, why) = guess_layout(&run(1000, |_| 12.0, wound));
    assert_eq!(layout.to_string(), "w1,w2,c1,c2");
    assert!(why.contains("before the ±6 V clamp") && why.contains("clamped to ±6 V"), "{why}");
}

#[test]
fn held_voltage_steps_the_speeds_do_not_settle_on_are_voltages() {
    // Open loop: 2 rad/s per volt, so a 3 V step settles at 6 rad/s, not at 3.
    let volts = |k: usize| [1.0, 3.0, 5.0][(k / 200) % 3];
    let (layout, why) = guess_layout(&run(600, |k| 2.0 * volts(k), volts));
    assert_eq!(layout.to_string(), "w1,w2,u1,u2", "{why}");
    assert!(why.contains("open-loop"), "{why}");
}

#[test]
fn what_cannot_be_told_is_assumed_and_said() {
    let (layout, why) = guess_layout(&run(500, |_| 0.0, |_| 0.0));
    assert_eq!(layout.to_string(), "w1,w2,u1,u2");
    assert!(why.contains("cannot tell") && why.contains("--layout"), "{why}");
    let (_, why) = guess_layout(&run(5, |_| 1.0, |_| 1.0));
    assert!(why.contains("too few"), "{why}");
}

#[test]
fn scipys_header_wording_is_given_matlabs_comma() {
    let mut h = b"MATLAB 5.0 MAT-file Platform: posix, Created on: today".to_vec();
    h.resize(128, b' ');
    normalise_header_text(&mut h);
    assert!(h.starts_with(b"MATLAB 5.0 MAT-file, Platform: posix"));
    assert_eq!(h.len(), 128);
}

#[test]
fn adjacent_photodiodes_are_one_run_of_bits() {
    assert_eq!(bit_runs(0b0001_1000), 1);
    assert_eq!(bit_runs(0b1110_0000), 1);
    assert_eq!(bit_runs(0b0111_0001), 2);
    assert_eq!(bit_runs(0), 0);
    assert_eq!(as_byte(224.0), Some(224));
    assert_eq!(as_byte(2.4e-41), None, "a stray float is no byte");
    assert_eq!(as_byte(256.0), None);
}

/// References that part to steer but keep their sum are the yaw controller's; a PI's two
/// outputs, which move apart without keeping a sum, are not.
#[test]
fn a_pair_that_keeps_its_sum_while_it_steers_is_references() {
    let steer = |k: usize| [0.0, 2.1, -3.3, 4.1, -0.8][(k / 6) % 5];
    let mut lap = run(600, |_| 7.5, |_| 7.5);
    lap.second = [(0..600).map(|k| 7.5 + steer(k)).collect(), (0..600).map(|k| 7.5 - steer(k)).collect()];
    lap.speed_rad_s = [lap.second[0].clone(), lap.second[1].clone()];
    let (layout, why) = guess_layout(&lap);
    assert_eq!(layout, references(), "{why}");
    assert!(why.contains("add up to 15.00"), "{why}");
    let mut pi = lap.clone();
    pi.second[1] = (0..600).map(|k| 7.5 + 0.5 * steer(k + 3)).collect();
    assert_ne!(guess_layout(&pi).0, references());
}
