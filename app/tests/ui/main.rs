#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! The real station UI, rendered headless with egui_kittest, driven by clicks and keys against
//! the in-process simulated robot on a stepped clock (every pump step = one 10 ms tick), so
//! the data — and the snapshot — are the same on every run.

use std::sync::Arc;

use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use groundstation::ui::{Settings, StationApp};
use model::EffectsSpec;
use station::link::{Clock, LinkConfig, LinkHandle, Source};
use station::recorded::DriveMode;
use station::store::{LinkState, Signal};

mod analysis;
mod compare;
mod line;
mod live;
mod replay;
mod session;
mod xy;

fn app(seed: u64) -> StationApp {
    let mut app = StationApp::new(Arc::new(|| {}), Settings::default());
    let source = Source::Sim { effects: EffectsSpec::lab(), seed, clock: Clock::Stepped, demo: false, track: None };
    let config = LinkConfig { source, legacy: None };
    app.session.attach(LinkHandle::stepped(config.clone()).unwrap(), config);
    app
}

/// Holds the UI tests to one window at a time, from a test's first window to its end (the
/// lock is dropped with the test's thread). Side by side, with the renderer's threads and the
/// links' on two cores, a recording made in one could start a tick later than on a quiet
/// machine and move every trace of its snapshot; the other test binaries still run eight at
/// a time.
fn one_window_at_a_time() {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    thread_local! {
        static HELD: std::cell::RefCell<Option<std::sync::MutexGuard<'static, ()>>> =
            const { std::cell::RefCell::new(None) };
    }
    HELD.with(|held| {
        let mut held = held.borrow_mut();
        if held.is_none() {
            // A test that failed while holding it poisons it; the next one may still run.
            *held = Some(LOCK.lock().unwrap_or_else(std::sync::PoisonError::into_inner));
        }
    });
}

fn harness(app: StationApp) -> Harness<'static, StationApp> {
    tall_harness(app, 760.0)
}

/// A window `height` px tall, so a side-panel section is on screen without scrolling.
fn tall_harness(app: StationApp, height: f32) -> Harness<'static, StationApp> {
    sized_harness(app, [1280.0, height])
}

/// The window at `size` px (the small screen is 1024×700).
fn sized_harness(app: StationApp, size: [f32; 2]) -> Harness<'static, StationApp> {
    one_window_at_a_time();
    Harness::builder().with_size(size).build_ui_state(|ui, app: &mut StationApp| app.show(ui), app)
}

/// Steps both ways on both motors, as an identification run should have.
fn identification_steps(h: &mut Harness<'static, StationApp>) {
    for (keys, ticks) in
        [(&["1", "0", "#"][..], 300), (&["5", "#"][..], 300), (&["8", "A"][..], 300), (&["0", "#"][..], 200)]
    {
        for k in keys {
            press(h, k);
        }
        advance(h, ticks);
    }
}

/// Lets the robot run `ticks` × 10 ms, then draws a few frames so the UI takes it in.
fn advance(h: &mut Harness<'static, StationApp>, ticks: usize) {
    for _ in 0..ticks.div_ceil(100) {
        h.state_mut().session.link_mut().unwrap().pump(ticks.min(100));
        h.run_steps(1);
    }
    h.run_steps(2);
}

/// As [`advance`], drawing a frame every `step` ticks.
fn advance_by(h: &mut Harness<'static, StationApp>, ticks: usize, step: usize) {
    for _ in 0..ticks.div_ceil(step) {
        h.state_mut().session.link_mut().unwrap().pump(step);
        h.run_steps(1);
    }
}

/// Draws frames until the open dialog has read its folder (on its own thread).
fn wait_listed(h: &mut Harness<'static, StationApp>) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while h.state().open_dialog.reading() {
        assert!(std::time::Instant::now() < deadline, "the folder was never listed");
        std::thread::sleep(std::time::Duration::from_millis(5));
        h.run_steps(1);
    }
    h.run_steps(2);
}

fn press(h: &mut Harness<'static, StationApp>, key: &str) {
    h.get_by_role_and_label(Role::Button, key).click();
    h.run_steps(1);
    advance(h, 5);
}

/// Records a session with two setpoint changes through the UI: motor 1 to 5 rad/s at ~2 s,
/// both to 10 rad/s at ~11 s, 18 s in all. Returns the file.
fn record_two_changes(dir: &std::path::Path) -> std::path::PathBuf {
    let mut app = app(11);
    app.session.set_recordings_dir(dir.to_owned());
    let mut h = harness(app);
    h.get_by_role_and_label(Role::Button, "Record").click();
    h.run_steps(1);
    let path = h.state().session.recording().expect("recording").to_owned();
    advance(&mut h, 200);
    press(&mut h, "5");
    press(&mut h, "B");
    advance(&mut h, 890);
    for key in ["1", "0", "#"] {
        press(&mut h, key);
    }
    advance(&mut h, 690);
    h.get_by_role_and_label(Role::Button, "Stop recording").click();
    h.run_steps(2);
    path
}

/// Draws frames until the replay thread has delivered the whole file (at most 10 s).
fn wait_loaded(h: &mut Harness<'static, StationApp>) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while !matches!(h.state().session.store().link, LinkState::Replay { loading: false, .. }) {
        assert!(std::time::Instant::now() < deadline, "replay did not load: {:?}", h.state().session.store().link);
        std::thread::sleep(std::time::Duration::from_millis(5));
        h.run_steps(1);
    }
    h.run_steps(2);
}

fn cursor(h: &Harness<'static, StationApp>) -> f64 {
    h.state().session.shown_moment_t_s().expect("replaying")
}

/// The readout under the timeline names the plotted values at the cursor: check them against
/// the store, and the read-only panels against the moment.
fn assert_shows_moment(h: &Harness<'static, StationApp>, reference: [f32; 2]) {
    let t = cursor(h);
    let store = h.state().session.store();
    let speed_1 = store.series.value_at(Signal::Speed(0), t).unwrap();
    h.get_by_label_contains(&format!("t {t:.2} s  speed 1 [rad/s] {speed_1:.2}"));
    h.get_by_label_contains(&format!("motor 1: kp 3.980  ki 10.000  reference {:.2} rad/s", reference[0]));
    h.get_by_label_contains(&format!("motor 2: kp 3.600  ki 6.900  reference {:.2} rad/s", reference[1]));
    assert_eq!(store.series.value_at(Signal::Reference(0), t), Some(reference[0]), "at {t}");
    let field = h.get_by_role_and_label(Role::TextInput, "motor 2 (right) reference [rad/s]");
    assert_eq!(field.value().as_deref(), Some(reference[1].to_string().as_str()), "the form shows the moment");
}

#[derive(Debug)]
struct Dropped(std::path::PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &std::path::Path {
        &self.0
    }
    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}
