use super::*;

fn param(value: f64, interval: [f64; 2], neutral: f64) -> Param {
    Param { name: "x", value, interval, neutral: Some(neutral) }
}

#[test]
fn an_interval_holding_the_neutral_value_is_no_finding() {
    assert!(param(1.0025, [0.98, 1.03], 1.0).holds_neutral());
    assert!(!param(0.78, [0.74, 0.82], 1.0).holds_neutral());
    assert!(param(0.3, [f64::NEG_INFINITY, f64::INFINITY], 0.0).holds_neutral());
    assert!(param(23.0, [15.0, f64::INFINITY], f64::INFINITY).holds_neutral());
    assert!(!param(12.0, [11.5, 12.6], f64::INFINITY).holds_neutral());
}

#[test]
fn a_ceiling_above_every_measured_speed_is_unpinned() {
    let c = Coverage {
        max_speed_rad_s: 12.0,
        max_voltage_v: 4.0,
        forward_share: 0.5,
        reverse_share: 0.0,
        longest_run_s: 15.0,
        dt_s: 0.01,
        held_voltages_v: vec![vec![(0.0, true); 100]],
        levels: vec![],
        resolution_rad_s: 0.047,
    };
    let mut m = MotorModel::foptd(2.0, 0.5, 0.05);
    m.max_speed_rad_s = 23.1;
    let why = unpinned(Term::Saturation, &m, &c).unwrap();
    assert!(why.contains("no run reached a ceiling"), "{why}");
    assert!(suggestion(Term::Saturation, 1, &c).contains("above 4.0 V"));
    // 2 rad/s/V at 4 V would be 8 rad/s: a ceiling at 12 is never reached, however tight.
    m.max_speed_rad_s = 11.8;
    assert!(unpinned(Term::Saturation, &m, &c).is_some());
    // 4 rad/s/V would be 16 rad/s: the data ran into the knee.
    m.gain_rad_s_per_v = 4.0;
    assert_eq!(unpinned(Term::Saturation, &m, &c), None);
    // A soft knee whose asymptote sits far above every speed measured still bends the
    // speeds at the highest voltage held: that is a ceiling, as on the lab's motors.
    let mut soft = m.clone();
    soft.max_speed_rad_s = 14.0;
    soft.ceiling_sharpness = 2.0;
    assert_eq!(unpinned(Term::Saturation, &soft, &c), None, "a soft knee that bends the speeds");
    let mut drifting = m.clone();
    drifting.gain_drift_percent_per_min = 99.9;
    let why = unpinned(Term::GainDrift, &drifting, &c).unwrap();
    assert!(why.contains("edge of what the model allows"), "{why}");
    // A dead zone with no voltage held near it and no steady level above it is not pinned.
    let mut sticky = MotorModel::foptd(2.0, 0.5, 0.05);
    sticky.breakaway_v = 1.0;
    let why = unpinned(Term::DeadZone, &sticky, &c).unwrap();
    assert!(why.contains("no steady level above it"), "{why}");
    // One steady level pins no line; two at voltages apart pin its intercept, extrapolated
    // and trusted to half the distance down to it, never above the lowest level.
    let level = |voltage_v, speed_rad_s| Level { voltage_v, speed_rad_s, voltage_sd_v: 0.0, controlled: false };
    let one = Coverage { levels: vec![level(2.5, 3.0), level(2.55, 3.1)], ..c.clone() };
    let why = unpinned(Term::DeadZone, &sticky, &one).unwrap();
    assert!(why.contains("only one steady level above it"), "{why}");
    assert_eq!(extrapolated_breakaway(1.0, &one), None);
    let two = Coverage { levels: vec![level(2.5, 3.0), level(3.5, 6.0)], ..c.clone() };
    assert_eq!(unpinned(Term::DeadZone, &sticky, &two), None);
    assert_eq!(extrapolated_breakaway(1.0, &two), Some((0.75, 2.5)));
    // A PI's swing of σ = 1 V about the lowest level, 1.5 σ above the threshold, widens
    // the interval by σ·(φ(1.5) − 1.5·(1 − Φ(1.5))) = 0.0293 V; the cap by φ(0)·σ ≈ 0.4 V.
    let swinging =
        Coverage { levels: vec![Level { voltage_sd_v: 1.0, ..level(2.5, 3.0) }, level(3.5, 6.0)], ..c.clone() };
    let (half, cap) = extrapolated_breakaway(1.0, &swinging).unwrap();
    assert!((half - 0.7793).abs() < 1e-4 && (cap - 2.8989).abs() < 1e-4, "{half} {cap}");
    // Just above the threshold the swing costs φ(0)·σ.
    let at = Coverage { levels: vec![Level { voltage_sd_v: 1.0, ..level(1.001, 0.5) }, level(3.5, 6.0)], ..c.clone() };
    let (half, _) = extrapolated_breakaway(1.0, &at).unwrap();
    assert!((half - JITTER_SHARE).abs() < 1e-3, "{half}");
    // A level more never widens it: a PI chattering about a low reference (σ = 2.5 V
    // about 1.1 V) below two clean levels leaves the clean levels' bound, 0.75 V.
    let chatter = Coverage {
        levels: vec![Level { voltage_sd_v: 2.5, ..level(1.1, 2.0) }, level(2.5, 3.0), level(3.5, 6.0)],
        ..c.clone()
    };
    let (half, cap) = extrapolated_breakaway(1.0, &chatter).unwrap();
    assert!((half - 0.75).abs() < 1e-9, "{half}");
    assert!((cap - 2.0974).abs() < 1e-3, "the chattering level still caps it where the wheel turned: {cap}");
    let ramped =
        Coverage { held_voltages_v: vec![(0..200).map(|k| (f64::from(k) * 0.01, true)).collect()], ..c.clone() };
    assert_eq!(unpinned(Term::DeadZone, &sticky, &ramped), None);
    // The same voltages jumping about, as a PI's do, never dwell.
    let jittery =
        Coverage { held_voltages_v: vec![(0..200).map(|k| (f64::from(k) * 0.01, k % 10 != 0)).collect()], ..c.clone() };
    assert!(unpinned(Term::DeadZone, &sticky, &jittery).is_some());
    // Forward only: no asymmetry can be decided.
    assert!(unpinned(Term::DirectionAsymmetry, &m, &c).is_some());
}

#[test]
fn the_asymmetry_sentence_never_says_100_percent_for_a_real_one() {
    let mut m = MotorModel::foptd(2.0, 0.5, 0.05);
    m.reverse_gain_ratio = 0.78;
    let p = [param(0.78, [0.74, 0.82], 1.0)];
    let c = Coverage {
        max_speed_rad_s: 8.0,
        max_voltage_v: 6.0,
        forward_share: 0.4,
        reverse_share: 0.4,
        longest_run_s: 15.0,
        dt_s: 0.01,
        held_voltages_v: vec![],
        levels: vec![],
        resolution_rad_s: 0.047,
    };
    let s = evidence(Term::DirectionAsymmetry, 0, &m, &p, &c);
    assert!(s.contains("reaches 78 % (74–82 %) of the speed it reaches forward"), "{s}");
}

/// On a PRBS the levels a breakaway is extrapolated from are half-second means the plan never
/// held, and it did apply lower voltages: the sentence says so instead of naming held
/// voltages (the frf-pair's "holds at 3 voltages between 2.8 and 5.2 V … no run holds a
/// voltage below 2.8 V" where the PRBS held 0.3 and 5.7 V).
#[test]
fn a_breakaway_from_an_excitation_says_its_levels_are_means() {
    let mut m = MotorModel::foptd(2.0, 0.5, 0.05);
    m.breakaway_v = 2.02;
    let p = [param(2.02, [1.55, 2.49], 0.0)];
    let level =
        |voltage_v, speed_rad_s, voltage_sd_v| Level { voltage_v, speed_rad_s, voltage_sd_v, controlled: false };
    let prbs: Vec<(f64, bool)> = (0..400).map(|k| (if (k / 37) % 2 == 0 { 0.3 } else { 5.7 }, false)).collect();
    let c = Coverage {
        max_speed_rad_s: 8.0,
        max_voltage_v: 5.7,
        forward_share: 1.0,
        reverse_share: 0.0,
        longest_run_s: 36.0,
        dt_s: 0.01,
        held_voltages_v: vec![prbs],
        levels: vec![level(2.8, 2.0, 2.6), level(4.1, 5.0, 2.2), level(5.2, 7.2, 1.6)],
        resolution_rad_s: 0.047,
    };
    let s = evidence(Term::DeadZone, 0, &m, &p, &c);
    assert!(
        s.contains("mean speeds over 3 half-second windows of the excitation, at mean voltages between 2.8 and 5.2 V"),
        "{s}"
    );
    assert!(s.contains("the excitation dips to 0.3 V but dwells nowhere near the threshold"), "{s}");
    assert!(!s.contains("holds"), "{s}");
    // Held steps keep their words.
    let held = Coverage { levels: c.levels.iter().map(|l| Level { voltage_sd_v: 0.0, ..*l }).collect(), ..c };
    let s = evidence(Term::DeadZone, 0, &m, &p, &held);
    assert!(s.contains("the steady speeds it holds at 3 voltages between 2.8 and 5.2 V"), "{s}");
    assert!(s.contains("no run holds a voltage below 2.8 V"), "{s}");
}
