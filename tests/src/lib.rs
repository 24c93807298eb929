//! Helpers for end-to-end tests: the workspace's real binaries, started as a user would.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use protocol::{Decoder, Downlink, FrameError, MAX_FRAME_LEN, Uplink};

/// The path of a workspace binary of the same profile as this test.
///
/// Integration tests only get `CARGO_BIN_EXE_*` for their own package. `cargo test --workspace`
/// (what `./test` runs) builds every member's binaries with the test build's features, so they
/// are normally there; when one is missing (`cargo test -p e2e-tests` on a fresh tree) this asks
/// cargo for it, which releases its build lock while tests run. Run the whole workspace's tests
/// after changing a binary, or a stale one may be used.
pub fn binary(package: &str, bin: &str) -> PathBuf {
    static BUILT: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> → target/<profile>
    let profile_dir = exe.parent().and_then(Path::parent).expect("target/<profile>/deps").to_path_buf();
    let target_dir = profile_dir.parent().expect("target dir").to_path_buf();
    let path = profile_dir.join(bin);
    let mut built = BUILT.lock().unwrap_or_else(|e| e.into_inner());
    if !path.exists() && !built.iter().any(|b| b == bin) {
        let profile = match profile_dir.file_name().and_then(|n| n.to_str()) {
            Some("debug") | None => "dev".to_owned(),
            Some(other) => other.to_owned(),
        };
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let status = Command::new(cargo)
            .args(["build", "--quiet", "--profile", &profile, "-p", package, "--bin", bin])
            .env("CARGO_TARGET_DIR", &target_dir)
            .status()
            .expect("running cargo build");
        assert!(status.success(), "cargo build -p {package} --bin {bin} failed");
        built.push(bin.to_owned());
    }
    path
}

/// A child process killed when the test ends, however it ends.
#[derive(Debug)]
pub struct Running {
    pub child: Child,
}

impl Drop for Running {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Starts `firmware-shim --pty ARGS…` and returns it with the pty path it printed.
pub fn shim_on_pty(args: &[&str]) -> (Running, String) {
    let mut child = Command::new(binary("firmware-shim", "firmware-shim"))
        .arg("--pty")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("starting firmware-shim");
    let stdout = child.stdout.take().expect("piped stdout");
    let mut line = String::new();
    BufReader::new(stdout).read_line(&mut line).expect("reading the pty path");
    let path = line.trim().to_owned();
    assert!(path.starts_with("/dev/"), "first stdout line should be the pty path, got {line:?}");
    (Running { child }, path)
}

/// Opens a serial device the way the station does.
pub fn open_port(path: &str) -> serialport::TTYPort {
    serialport::new(path, 115_200).timeout(Duration::from_millis(20)).open_native().expect("opening the pty")
}

/// Encodes a command as a frame.
pub fn frame(cmd: &Downlink) -> Vec<u8> {
    let mut out = [0u8; MAX_FRAME_LEN];
    let n = protocol::encode(cmd, &mut out).expect("encodable");
    out[..n].to_vec()
}

/// Reads from `read` into a decoder until `done` says so or `timeout` passes; returns all results.
pub fn collect_until(
    mut read: impl FnMut(&mut [u8]) -> usize,
    timeout: Duration,
    mut done: impl FnMut(&[Result<Uplink, FrameError>]) -> bool,
) -> Vec<Result<Uplink, FrameError>> {
    let mut decoder = Decoder::<Uplink>::new();
    let mut got = Vec::new();
    let mut buf = [0u8; 4096];
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline && !done(&got) {
        let n = read(&mut buf);
        got.extend(decoder.feed(&buf[..n]));
    }
    got
}

/// After a station was killed in the middle of an open-loop run on motor index `motor`
/// (0 = motor 1): reads the robot's own frames from the serial device at `path` for up to 3 s
/// and finds the watchdog's stop. Asserts that it came and that every sample after it (more
/// than 50) has that motor at 0 V. Returns the frames read and the stop's index, for the
/// caller's own checks of what came before it.
pub fn watchdog_stop(path: &str, motor: usize) -> (Vec<Uplink>, usize) {
    let mut port = open_port(path);
    let got = collect_until(
        |buf| std::io::Read::read(&mut port, buf).unwrap_or(0),
        Duration::from_secs(3),
        |got| got.iter().filter(|m| matches!(m, Ok(Uplink::Sample(_)))).count() > 150,
    );
    let msgs: Vec<Uplink> = got.into_iter().filter_map(Result::ok).collect();
    let name = format!("motor {}", motor + 1);
    let stop = msgs
        .iter()
        .position(|m| matches!(m, Uplink::Log { text } if text.contains("watchdog") && text.contains(name.as_str())))
        .unwrap_or_else(|| panic!("no watchdog log for {name} in {msgs:?}"));
    let after: Vec<f32> = msgs[stop..]
        .iter()
        .filter_map(|m| if let Uplink::Sample(s) = m { Some(s.voltage_v[motor]) } else { None })
        .collect();
    assert!(after.len() > 50 && after.iter().all(|v| *v == 0.0), "{name} after the stop: {after:?}");
    (msgs, stop)
}

/// Starts `station` (its stderr silenced), lets it run for `after`, then SIGKILLs it: no
/// goodbye of any kind, as when a laptop dies in the middle of a run.
pub fn kill_after(station: &mut Command, after: Duration) {
    let child = station.stderr(Stdio::null()).spawn().expect("starting the station");
    let mut running = Running { child };
    std::thread::sleep(after);
    running.child.kill().expect("killing the station");
    running.child.wait().expect("reaping the station");
}

/// Runs `groundstation experiment --port PORT --plan PLAN --motor MOTOR --stop-after S --out
/// OUT` to its end, asserts it succeeded, and returns what it said on stderr.
pub fn experiment_ok(port: &str, plan: &str, motor: &str, stop_after_s: &str, out: &Path) -> String {
    let run = Command::new(binary("groundstation", "groundstation"))
        .args(["experiment", "--port", port, "--plan", plan, "--motor", motor, "--stop-after", stop_after_s, "--out"])
        .arg(out)
        .output()
        .expect("running groundstation experiment");
    let stderr = String::from_utf8_lossy(&run.stderr).into_owned();
    assert!(run.status.success(), "{stderr}");
    stderr
}
