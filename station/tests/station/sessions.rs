//! Sessions apart, on the independent generator (`ident/tests/ident/generator`): seven Lab 2
//! runs of one session (one step each, 2.5 to 5.5 V) and two of another whose battery gives
//! 80 % of the gain, at levels the first session also held. The runs are assigned to their
//! session every time, and the main session's analysis names what it names alone.

use crate::generator::{Drive, Motor, Rng, lab_steps};
use station::analysis::{RunData, analyse, sessions};

fn as_run(name: String, s: &ident::Series) -> RunData {
    let n = s.speed_rad_s.len();
    RunData::from_columns(
        name,
        (0..n).map(|k| k as f64 * s.dt_s).collect(),
        [s.speed_rad_s.clone(), vec![0.0; n]],
        [s.voltage_v.clone(), vec![0.0; n]],
        [vec![f64::NAN; n], vec![f64::NAN; n]],
    )
}

fn runs(seed: u64) -> Vec<RunData> {
    let main = Motor::lab_like(seed, 2.0, 12.0, 0.25);
    let mut tired = main;
    tired.gain_rad_s_per_v *= 0.8;
    let mut rng = Rng(seed ^ 0x5E55);
    let mut out = Vec::new();
    for (i, v) in [2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5].into_iter().enumerate() {
        let s = crate::generator::run(main, &Drive::Open(lab_steps(&mut rng, v)), 0.05, 0.4, &mut rng);
        out.push(as_run(format!("a{i}_{v}V"), &s));
    }
    for v in [3.5, 4.5] {
        let s = crate::generator::run(tired, &Drive::Open(lab_steps(&mut rng, v)), 0.05, 0.4, &mut rng);
        out.push(as_run(format!("b_{v}V"), &s));
    }
    out
}

#[test]
fn runs_are_assigned_to_their_session_every_time() {
    for seed in 0..20u64 {
        let g = sessions::group(&runs(seed));
        assert_eq!(g.sessions, vec![(0..7).collect::<Vec<usize>>(), vec![7, 8]], "seed {seed}: {:?}", g.conflicts);
        let d = sessions::differences(&g, 0, 1);
        assert!(!d.is_empty() && d.iter().all(|x| x.ratio < 0.9), "seed {seed}: {d:?}");
    }
}

#[test]
fn the_main_session_is_analysed_as_it_is_alone() {
    let all = runs(3);
    let alone = analyse(all[..7].to_vec());
    let mixed = analyse(all);
    assert!(alone.sessions.is_empty());
    assert_eq!(mixed.sessions.len(), 2);
    assert_eq!(mixed.analysed, (0..7).collect::<Vec<usize>>());
    let named = |r: &station::analysis::Report| -> Vec<&str> {
        r.motors.iter().flat_map(|a| a.findings.iter().map(|f| f.effect)).collect()
    };
    assert_eq!(named(&mixed), named(&alone));
    assert!(named(&alone).contains(&"dead_zone"), "{:?}", named(&alone));
    // The other session pins no breakaway of its own (two levels of a tired motor may): where
    // it does not, one is extrapolated from the main session's, with an interval.
    let other = &mixed.sessions[1];
    let own = other.motors.iter().any(|a| a.findings.iter().any(|f| f.effect == "dead_zone"));
    assert!(own || !other.breakaways.is_empty(), "{other:?}");
    for b in &other.breakaways {
        assert!(b.interval_v[0] <= b.breakaway_v && b.breakaway_v <= b.interval_v[1], "{b:?}");
    }
    let json = mixed.to_json();
    assert_eq!(json["sessions"].as_array().unwrap().len(), 2);
    assert!(json["findings"].as_array().unwrap().iter().all(|f| f["session"] == 0));
    assert_eq!(json["sessions"][1]["runs"][0], "b_3.5V");
}
