//! "Analyse the experiment" analyses the experiment: after a step response and a chirp in one
//! session, its frequency response is the chirp's own recording's (what `frf` gives on that
//! file), not the whole session's, which mixes in the step.

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use station::analysis::bode::{self, MotorFrf};
use station::analysis::session::Scope;
use station::analysis::{analyse, load};
use station::experiment::plan::{Plan, PlanKind};
use station::link::{Clock, LinkConfig, Source};
use station::session::Session;

fn left(frfs: &[MotorFrf]) -> &MotorFrf {
    frfs.iter().find(|f| f.motor == protocol::Wheel::Left).expect("motor 1's response")
}

fn analysed(s: &mut Session, scope: Scope) -> Vec<MotorFrf> {
    s.run_analysis(scope);
    assert!(s.analysis().error().is_none(), "{:?}", s.analysis().error());
    let deadline = Instant::now() + Duration::from_secs(120);
    while !s.poll_analysis() {
        assert!(Instant::now() < deadline, "the analysis never finished");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(s.analysis().error().is_none(), "{:?}", s.analysis().error());
    s.analysis().outcome().unwrap().frfs.clone()
}

#[test]
fn analysing_the_experiment_gives_its_own_recordings_frequency_response() {
    let dir = std::env::temp_dir().join(format!("gs-scope-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let source =
        Source::Sim { effects: model::EffectsSpec::lab(), seed: 9, clock: Clock::Stepped, demo: false, track: None };
    let mut s = Session::new(std::sync::Arc::new(|| {}));
    let pace = s.connect_for_run(LinkConfig { source, legacy: None }, false).unwrap();
    s.wait_for_robot(pace, Duration::from_secs(5));
    let never = AtomicBool::new(false);

    // Before it, no experiment: the scope says so rather than analysing something else.
    s.run_analysis(Scope::Experiment);
    assert!(s.analysis().error().is_some(), "no experiment yet, yet the experiment was analysed");

    let step = dir.join("step.mcap");
    s.start_experiment(Plan::new(PlanKind::StepResponse, 6.0), protocol::Motor::Left, None, Some(&step)).unwrap();
    s.run_experiment_to_end(pace, &never, |_| {}).unwrap();
    let chirp = dir.join("chirp.mcap");
    s.start_experiment(Plan::new(PlanKind::Chirp, 6.0), protocol::Motor::Left, None, Some(&chirp)).unwrap();
    let outcome = s.run_experiment_to_end(pace, &never, |_| {}).unwrap();
    let span = outcome.span_t_s.expect("the chirp's span");
    assert!(span[1] - span[0] > 20.0, "a chirp of {span:?}");

    let experiment = analysed(&mut s, Scope::Experiment);
    let session = analysed(&mut s, Scope::Session);
    s.close();

    let report = analyse(vec![load(&chirp).unwrap()]);
    let recorded = bode::measure(&report, |m| m == 0, 512);
    let (e, r, whole) = (left(&experiment), left(&recorded), left(&session));
    assert!(e.too_short.is_none() && r.too_short.is_none(), "a chirp is long enough: {:?}", e.too_short);
    assert!(
        e.averages.abs_diff(r.averages) <= 1,
        "segments: experiment {} vs its recording {}",
        e.averages,
        r.averages
    );
    assert!(whole.averages > e.averages, "the session holds more: {} vs {}", whole.averages, e.averages);
    let (be, br) = (e.bandwidth_hz.unwrap(), r.bandwidth_hz.unwrap());
    assert!((be / br - 1.0).abs() < 0.03, "bandwidth: experiment {be} Hz vs its recording {br} Hz");
    let [lo, hi] = r.bandwidth_interval_hz.unwrap();
    let [elo, ehi] = e.bandwidth_interval_hz.unwrap();
    assert!(elo <= hi && lo <= ehi, "intervals overlap: {elo}–{ehi} vs {lo}–{hi}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// "Analyse" one segment of an experiment: the frf-pair's large swing alone, from the moment
/// the run entered it to the experiment's end; a segment it never entered is said so.
#[test]
fn one_segment_of_an_experiment_is_analysed_alone() {
    let source =
        Source::Sim { effects: model::EffectsSpec::lab(), seed: 4, clock: Clock::Stepped, demo: false, track: None };
    let dir = std::env::temp_dir().join(format!("gs-segment-{}", std::process::id()));
    let mut s = Session::new(std::sync::Arc::new(|| {}));
    s.set_recordings_dir(dir.clone());
    let pace = s.connect_for_run(LinkConfig { source, legacy: None }, false).unwrap();
    s.wait_for_robot(pace, Duration::from_secs(5));
    let never = AtomicBool::new(false);
    s.start_experiment(Plan::new(PlanKind::FrfPair, 6.0), protocol::Motor::Left, None, None).unwrap();
    let outcome = s.run_experiment_to_end(pace, &never, |_| {}).unwrap();
    let names: Vec<&str> = outcome.segments.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["frf-pair small", "frf-pair large"]);
    let (start, end) = (outcome.segments[1].1, outcome.span_t_s.unwrap()[1]);

    s.run_analysis(Scope::Segment { index: 1 });
    let deadline = Instant::now() + Duration::from_secs(120);
    while !s.poll_analysis() {
        assert!(Instant::now() < deadline, "the analysis never finished");
        std::thread::sleep(Duration::from_millis(20));
    }
    let report = &s.analysis().outcome().expect("analysed").report;
    let t = &report.runs[0].t_s;
    let (a, b) = (t[0], *t.last().unwrap());
    assert!(
        (a - start).abs() <= 0.011 && (b - end).abs() <= 0.011,
        "analysed {a}–{b} s, the segment is {start}–{end} s"
    );
    assert!(report.runs[0].name.starts_with("frf-pair large of the frf-pair experiment"), "{}", report.runs[0].name);

    s.run_analysis(Scope::Segment { index: 2 });
    let e = s.analysis().error().map(ToString::to_string).unwrap_or_default();
    assert_eq!(e, "the last experiment entered 2 segments: it has no segment 3");
    s.close();
    let _ = std::fs::remove_dir_all(dir);
}
