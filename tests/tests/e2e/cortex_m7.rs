//! The firmware side on the robot's own instruction set: the Cortex-M7 image
//! (`firmware-shim/board/mps2-an500`, built by `scripts/robot-image`) under QEMU's
//! `mps2-an500`, its UART on a pty, talked to by the station exactly as the robot is: `send`,
//! `record`, `experiment`, the watchdog when the station is killed, a burst of commands fed by
//! the real receive interrupt while the tick runs, and the chip's figures against their
//! budgets. Fails, never skips, without `qemu-system-arm` and `arm-none-eabi-gcc`
//! (`scripts/install-deps` installs them).

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use e2e_tests::{Running, binary, experiment_ok, frame, kill_after, open_port, watchdog_stop};
use protocol::{Downlink, Motor, Status, Uplink};

fn station() -> Command {
    Command::new(binary("groundstation", "groundstation"))
}

/// The target directory this test was built in (`target/<profile>/deps/<test>` → `target`).
fn target_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().and_then(Path::parent).and_then(Path::parent).unwrap().to_path_buf()
}

/// Builds the image once per test binary; its ELF path.
fn image() -> &'static Path {
    static IMAGE: OnceLock<PathBuf> = OnceLock::new();
    IMAGE.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
        let out = Command::new(root.join("scripts/robot-image"))
            .env("CARGO_TARGET_DIR", target_dir())
            .stderr(Stdio::inherit())
            .output()
            .expect("running scripts/robot-image");
        assert!(out.status.success(), "scripts/robot-image failed (run scripts/install-deps)");
        PathBuf::from(String::from_utf8(out.stdout).unwrap().trim())
    })
}

/// QEMU running the image, its UART on a pty, its semihosting lines (`m7: …`) collected.
struct Chip {
    _qemu: Running,
    pty: String,
    lines: Arc<Mutex<Vec<String>>>,
}

impl Chip {
    fn start() -> Chip {
        let mut child = Command::new("qemu-system-arm")
            .args(["-M", "mps2-an500", "-display", "none", "-serial", "pty", "-monitor", "none"])
            .args(["-semihosting-config", "enable=on,target=native", "-icount", "shift=0,sleep=on"])
            .arg("-kernel")
            .arg(image())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("starting qemu-system-arm (run scripts/install-deps)");
        let stdout = child.stdout.take().unwrap();
        let stderr = child.stderr.take().unwrap();
        let mut line = String::new();
        BufReader::new(stdout).read_line(&mut line).unwrap();
        let pty = line.split_whitespace().find(|w| w.starts_with("/dev/")).unwrap_or_else(|| panic!("{line:?}"));
        let lines = Arc::new(Mutex::new(Vec::new()));
        let sink = lines.clone();
        std::thread::spawn(move || {
            for l in BufReader::new(stderr).lines().map_while(Result::ok) {
                sink.lock().unwrap().push(l);
            }
        });
        let chip = Chip { _qemu: Running { child }, pty: pty.to_owned(), lines };
        chip.wait_for(|l| l.contains("turtlebot image up"), Duration::from_secs(10));
        chip
    }

    /// The first collected line after `skip` that `want` accepts, within `timeout`.
    fn wait_for(&self, want: impl Fn(&str) -> bool, timeout: Duration) -> String {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(l) = self.lines.lock().unwrap().iter().rev().find(|l| want(l)) {
                return l.clone();
            }
            assert!(Instant::now() < deadline, "no such line from the chip: {:?}", self.lines.lock().unwrap());
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The newest figures line, as `name → value`, once one comes after `after_ticks`.
    fn figures(&self, after_ticks: u64) -> std::collections::HashMap<String, u64> {
        let line = self.wait_for(
            |l| l.starts_with("m7: ticks=") && figure(l, "ticks").is_some_and(|t| t > after_ticks),
            Duration::from_secs(10),
        );
        line.split_whitespace()
            .filter_map(|w| w.split_once('='))
            .map(|(k, v)| (k.to_owned(), v.parse().unwrap()))
            .collect()
    }
}

fn figure(line: &str, name: &str) -> Option<u64> {
    line.split_whitespace().find_map(|w| w.strip_prefix(&format!("{name}=")).and_then(|v| v.parse().ok()))
}

/// `send`, `record` and `experiment` against the chip, as against the robot.
#[test]
fn the_station_talks_to_the_image_on_the_cortex_m7() {
    let chip = Chip::start();
    let sent = station()
        .args(["send", "--port", &chip.pty, "--gains", "left=3,9", "--reference", "right=6", "--key", "1"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&sent.stdout);
    assert!(sent.status.success(), "{text}{}", String::from_utf8_lossy(&sent.stderr));
    assert!(text.contains("robot: turtlebot-shim") && text.contains("protocol v4"), "{text}");
    assert!(text.contains("motor 1 kp 3 ki 9") && text.contains("pending 1"), "{text}");

    let dir = std::env::temp_dir().join(format!("gs-m7-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("rec.mcap");
    let run = station().args(["record", "--port", &chip.pty, "--duration", "2", "--out"]).arg(&rec).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let samples: Vec<protocol::Sample> = station::record::read::read_messages(&rec)
        .unwrap()
        .messages
        .iter()
        .filter_map(station::record::read::to_inbound)
        .filter_map(|i| match i.event {
            station::link::Event::Uplink(Uplink::Sample(s)) => Some(s),
            _ => None,
        })
        .collect();
    // QEMU's clock is the instructions it ran (-icount): on a busy host the chip runs slower
    // than the wall clock, never faster, and its own 10 ms ticks stay exact.
    assert!(samples.len() >= 50, "2 s at up to 100 Hz: {}", samples.len());
    assert!(samples.windows(2).all(|w| w[1].seq == w[0].seq + 1), "no sample lost");
    assert!(samples.windows(2).all(|w| w[1].t_us - w[0].t_us == 10_000), "the chip's clock: 10 ms a tick");
    // Motor 2 on its PI at 6 rad/s, the lab's plant on the chip: on the encoder lattice.
    let last = samples.last().unwrap();
    assert!((last.speed_rad_s[1] - 6.0).abs() < 1.5, "{last:?}");

    let out = dir.join("ramp.mcap");
    let stderr = experiment_ok(&chip.pty, "ramp", "left", "3", &out);
    assert!(stderr.contains("0 V and the references before it were confirmed"), "{stderr}");
    let _ = std::fs::remove_dir_all(dir);
}

/// SIGKILL the station in the middle of an open-loop step: the chip's own samples show 0 V
/// within 500 ms of the last frame it received.
#[test]
fn a_killed_station_leaves_the_chips_watchdog_to_stop_the_motor() {
    let chip = Chip::start();
    let out = std::env::temp_dir().join(format!("gs-m7-kill-{}.mcap", std::process::id()));
    kill_after(
        station()
            .args(["experiment", "--port", &chip.pty, "--plan", "staircase", "--motor", "right", "--out"])
            .arg(&out),
        Duration::from_millis(1500),
    );
    let (msgs, stop) = watchdog_stop(&chip.pty, 1);
    let driven = msgs[..stop].iter().filter(|m| matches!(m, Uplink::Sample(_))).count();
    assert!(driven <= 50, "{driven} samples before the stop: the last frame came at most 500 ms before it");
    let _ = std::fs::remove_file(out);
}

/// Interrupts for real: 300 commands written in bursts of six while the chip ticks, each byte
/// taken by the UART's receive interrupt (which preempts the tick) into `fs_feed`. Every frame
/// out decodes, every command is acknowledged exactly once, nothing overflows; then the chip's
/// figures against their budgets.
#[test]
fn a_burst_of_commands_through_the_receive_interrupt_loses_nothing_and_the_chip_keeps_its_budgets() {
    let chip = Chip::start();
    let mut port = open_port(&chip.pty);
    port.write_all(&frame(&Downlink::Hello { protocol: protocol::PROTOCOL_VERSION })).unwrap();
    std::thread::sleep(Duration::from_millis(100));
    let mut decoder = protocol::Decoder::<Uplink>::new();
    let mut got: Vec<Result<Uplink, protocol::FrameError>> = Vec::new();
    let mut read = |port: &mut serialport::TTYPort, got: &mut Vec<_>| {
        let mut buf = [0u8; 4096];
        let n = std::io::Read::read(port, &mut buf).unwrap_or(0);
        got.extend(decoder.feed(&buf[..n]));
    };
    const N: u16 = 300;
    for burst in (1..=N).collect::<Vec<u16>>().chunks(6) {
        let mut bytes = Vec::new();
        for &seq in burst {
            let motor = if seq % 2 == 0 { Motor::Left } else { Motor::Right };
            let kp = f32::from(seq % 40) / 4.0;
            bytes.extend(frame(&Downlink::SetGains { seq, motor, kp, ki: 5.0 }));
        }
        port.write_all(&bytes).unwrap();
        read(&mut port, &mut got);
        std::thread::sleep(Duration::from_millis(10));
    }
    // The chip answers about eight commands a tick, and runs slower than the wall clock on a
    // busy host: wait for the last answers (a lost one would never come).
    let deadline = Instant::now() + Duration::from_secs(20);
    while Instant::now() < deadline {
        read(&mut port, &mut got);
        let acks = got.iter().filter(|m| matches!(m, Ok(Uplink::Ack { .. }))).count();
        if acks >= usize::from(N) {
            break;
        }
    }
    // The read-back that follows the last Ack.
    std::thread::sleep(Duration::from_millis(300));
    read(&mut port, &mut got);
    let bad: Vec<_> = got.iter().filter(|m| m.is_err()).collect();
    assert!(bad.is_empty(), "every frame out decodes: {bad:?}");
    let mut acked = vec![0u32; usize::from(N) + 1];
    for m in got.iter().flatten() {
        if let Uplink::Ack { seq, status } = m {
            assert_eq!(*status, Status::Ok, "seq {seq}");
            acked[usize::from(*seq)] += 1;
        }
    }
    assert!(acked[1..].iter().all(|n| *n == 1), "each acknowledged once: {:?}", &acked[1..]);
    let last = got.iter().flatten().filter_map(|m| if let Uplink::Params(p) = m { Some(*p) } else { None }).next_back();
    assert_eq!(last.map(|p| p.kp), Some([f32::from(N % 40) / 4.0, f32::from((N - 1) % 40) / 4.0]));
    let logs: Vec<_> = got.iter().flatten().filter(|m| matches!(m, Uplink::Log { .. })).collect();
    assert!(logs.is_empty(), "no bad frame reported: {logs:?}");

    // The figures, once a report covers the burst.
    let ticks_now = chip.figures(0)["ticks"];
    let f = chip.figures(ticks_now);
    eprintln!("chip figures: {f:?}");
    assert_eq!(f["rx_overflow"], 0);
    assert_eq!(f["dropped_frames"], 0);
    assert!(f["stack_bytes"] <= 4096, "stack high-water {} bytes", f["stack_bytes"]);
    // What fits 100 µs of a 216 MHz core, for the control tick with the one command it takes;
    // the rest of a burst is handled after it (about 10 000 instructions a command).
    assert!(f["tick_insns_max"] <= 20_000, "{} instructions in the longest tick", f["tick_insns_max"]);
    assert!(f["poll_insns_max"] > 0, "the burst was handled after the ticks too");
}

/// What the shim adds to a course firmware, from the linker map of the image that links it
/// alone (`turtlebot-m7-shim-only`): flash ≤ 64 KB and RAM ≤ 16 KB with its 4 KB state, and no
/// float formatting pulled in by a panic's message. Integer formatting stays (the `Log`
/// texts), and so do the index checks' panics, which stop the core rather than unwind.
#[test]
fn the_shims_part_of_the_image_fits_the_chip() {
    let dir = image().parent().unwrap();
    let map = std::fs::read_to_string(dir.join("turtlebot-m7-shim-only.map")).unwrap();
    let (flash, ram) = shim_part(&map, "libfirmware_shim_only.a");
    let ram = ram + firmware_shim::ffi::FS_SHIM_SIZE;
    eprintln!("shim part: {flash} bytes of flash, {ram} bytes of RAM");
    assert!(flash > 10_000, "the map was read: {flash}");
    assert!(flash <= 64 * 1024, "{flash} bytes of flash");
    assert!(ram <= 16 * 1024, "{ram} bytes of RAM");
    let nm = Command::new("arm-none-eabi-nm").arg("-C").arg(dir.join("turtlebot-m7-shim-only.elf")).output().unwrap();
    let symbols = String::from_utf8_lossy(&nm.stdout);
    let float_fmt: Vec<&str> = symbols.lines().filter(|l| l.contains("flt2dec") || l.contains("float_to_")).collect();
    assert!(float_fmt.is_empty(), "float formatting pulled in: {float_fmt:?}");
}

/// Bytes of flash (`.text`, `.ARM.exidx`, `.data`'s image) and RAM (`.data`, `.bss`) that the
/// input sections from `lib` take in a GNU ld map.
fn shim_part(map: &str, lib: &str) -> (usize, usize) {
    let Some(start) = map.find("Linker script and memory map") else { return (0, 0) };
    let (mut flash, mut ram, mut out) = (0, 0, String::new());
    for line in map[start..].lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        if !line.starts_with(' ') && line.starts_with('.') {
            out = words[0].to_owned();
            continue;
        }
        let Some(&object) = words.last() else { continue };
        if !object.contains(lib) || words.len() < 3 {
            continue;
        }
        let Some(size) =
            words.iter().rev().nth(1).and_then(|w| usize::from_str_radix(w.trim_start_matches("0x"), 16).ok())
        else {
            continue;
        };
        match out.as_str() {
            ".text" | ".ARM.exidx" => flash += size,
            ".data" => {
                flash += size;
                ram += size;
            }
            ".bss" => ram += size,
            _ => {}
        }
    }
    (flash, ram)
}
