#![allow(clippy::unwrap_used)] // test code: a panic is the failure report
//! Compiles `tests/c/test_shim.c` with gcc against the header and the staticlib cargo built for
//! this test run, then runs it: the C API as the STM32 firmware would use it.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn c_program_drives_the_shim_through_the_header() {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    // target/<profile>/deps/c_api-… → target/<profile>/libfirmware_shim.a
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().and_then(|d| d.parent()).unwrap();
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
