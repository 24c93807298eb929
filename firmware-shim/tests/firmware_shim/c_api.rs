//! Compiles `tests/c/test_shim.c` with gcc against the header and the crate's staticlib, then
//! runs it: the C API as the STM32 firmware would use it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use protocol::{Decoder, Downlink, Motor, Status, Uplink};

/// Builds the staticlib and compiles `tests/c/<name>.c` against it; returns the program.
fn compile(name: &str) -> PathBuf {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    // target/<profile>/deps/c_api-… → target/<profile>/libfirmware_shim.a
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().and_then(|d| d.parent()).unwrap();
    // `cargo test` builds only the rlib for tests, so ask cargo for the staticlib (it releases
    // its build lock while tests run; this is a no-op when the library is up to date).
    let profile = match profile_dir.file_name().and_then(|n| n.to_str()) {
        Some("debug") | None => "dev".to_owned(),
        Some(other) => other.to_owned(),
    };
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let built = Command::new(cargo)
        .args(["build", "--quiet", "--profile", &profile, "-p", "firmware-shim", "--lib"])
        .env("CARGO_TARGET_DIR", profile_dir.parent().unwrap())
        .status()
        .expect("running cargo build");
    assert!(built.success(), "building the staticlib failed");
    let lib = profile_dir.join("libfirmware_shim.a");
    assert!(lib.exists(), "staticlib not found at {}", lib.display());
    let out_dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let bin = out_dir.join(name);
    let status = Command::new("gcc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O1"])
        .arg("-I")
        .arg(manifest.join("include"))
        .arg(manifest.join(format!("tests/c/{name}.c")))
        .arg(&lib)
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&bin)
        .status()
        .expect("gcc runs");
    assert!(status.success(), "gcc failed on {name}.c");
    bin
}

#[test]
fn c_program_drives_the_shim_through_the_header() {
    let bin = compile("test_shim");
    let out = Command::new(&bin).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    eprintln!("{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "C test failed: {stdout}");
    assert!(stdout.contains(" passed, 0 failed"), "{stdout}");
}

/// 3000 `SetReference` commands fed from a signal handler (the UART interrupt) while the main
/// loop ticks and drains the output: every frame out decodes, every command is acknowledged
/// exactly once with `Ok`, and each was applied once (one REFERENCE event each).
#[test]
fn commands_fed_from_an_interrupt_are_each_applied_once_and_every_frame_decodes() {
    const N: u16 = 3000;
    let bin = compile("test_isr");
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let commands = dir.join("isr_commands.bin");
    let output = dir.join("isr_output.bin");
    let mut stream = Vec::new();
    for seq in 1..=N {
        let motor = if seq % 2 == 0 { Motor::Left } else { Motor::Right };
        let msg = Downlink::SetReference { seq, motor, rad_s: f32::from(seq % 40) * 0.5 - 10.0 };
        let mut frame = [0u8; protocol::MAX_FRAME_LEN];
        let n = protocol::encode(&msg, &mut frame).unwrap();
        stream.extend_from_slice(&frame[..n]);
    }
    std::fs::write(&commands, &stream).unwrap();
    // A shim whose state two contexts corrupt can spin forever inside the handler: give it a
    // minute, then call that a failure rather than hang the suite.
    let mut child = Command::new(&bin)
        .arg(&commands)
        .arg(&output)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > std::time::Duration::from_secs(60) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the C program hung: fs_feed from the handler and the owner calls deadlocked or spun");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let summary = String::from_utf8_lossy(&out.stdout).trim().to_owned();
    assert!(out.status.success(), "C test failed: {summary} {}", String::from_utf8_lossy(&out.stderr));
    let field = |name: &str| -> u64 {
        let v = summary.split_whitespace().find_map(|kv| kv.strip_prefix(&format!("{name}=")));
        v.and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{name} in {summary}"))
    };
    assert!(field("signals") >= 3000, "the handler ran often enough to interleave: {summary}");
    assert_eq!(field("reference_events"), u64::from(N), "each command applied once: {summary}");
    assert_eq!(field("dropped"), 0, "{summary}");

    let (acks, frames, samples) = decode_all(&output);
    assert!(samples > 100, "{samples} samples in {frames} frames");
    let missing: Vec<u16> = (1..=N).filter(|s| !acks.contains_key(s)).collect();
    assert!(
        missing.is_empty(),
        "{} commands never acknowledged, e.g. {:?}",
        missing.len(),
        &missing[..missing.len().min(5)]
    );
    let twice: Vec<_> = acks.iter().filter(|(_, v)| v.len() != 1 || v[0] != Status::Ok).take(5).collect();
    assert!(twice.is_empty(), "acknowledged more than once or not Ok: {twice:?}");
}

/// Decodes every frame the shim sent, panicking on any that does not decode: the Acks by
/// seq, the number of frames and of samples.
fn decode_all(path: &Path) -> (BTreeMap<u16, Vec<Status>>, usize, usize) {
    let bytes = std::fs::read(path).unwrap();
    let mut decoder = Decoder::<Uplink>::new();
    let (mut acks, mut frames, mut samples) = (BTreeMap::<u16, Vec<Status>>::new(), 0, 0);
    for &b in &bytes {
        let Some(result) = decoder.push(b) else { continue };
        frames += 1;
        match result {
            Ok(Uplink::Ack { seq, status }) => acks.entry(seq).or_default().push(status),
            Ok(Uplink::Sample(_)) => samples += 1,
            Ok(Uplink::Log { text }) => panic!("the shim logged {text:?}: a frame it received was corrupt"),
            Ok(_) => {}
            Err(e) => panic!("output frame {frames} does not decode: {e}"),
        }
    }
    (acks, frames, samples)
}
