#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! Compiles `tests/c/test_shim.c` with gcc against the header and the crate's staticlib, then
//! runs it: the C API as the STM32 firmware would use it.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn c_program_drives_the_shim_through_the_header() {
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
    let bin = out_dir.join("test_shim");
    let status = Command::new("gcc")
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O1"])
        .arg("-I")
        .arg(manifest.join("include"))
        .arg(manifest.join("tests/c/test_shim.c"))
        .arg(&lib)
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&bin)
        .status()
        .expect("gcc runs");
    assert!(status.success(), "gcc failed");
    let out = Command::new(&bin).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    eprintln!("{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "C test failed: {stdout}");
    assert!(stdout.contains(" passed, 0 failed"), "{stdout}");
}
