//! `groundstation tune` on the built-in lab robot's own recordings: a lab experiment (for the
//! model) and the step-response plan (the steps to try the gains on).

use std::process::Command;

use e2e_tests::binary;

fn station() -> Command {
    Command::new(binary("groundstation", "groundstation"))
}

#[test]
fn tune_proposes_gains_that_meet_the_target_and_tries_them_on_the_recording() {
    let dir = std::env::temp_dir().join(format!("gs-tune-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (steps, lab) = (dir.join("steps.mcap"), dir.join("lab.mcap"));
    for (plan, out) in [("step-response", &steps), ("lab", &lab)] {
        let run = station().args(["experiment", "--sim", "--plan", plan, "--out"]).arg(out).output().unwrap();
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    }
    let out = station().args(["tune", "--json"]).arg(&steps).arg(&lab).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let motors = v["motors"].as_array().unwrap();
    assert_eq!(motors.len(), 2);
    for m in motors {
        let p = &m["proposed"];
        let (kp, ki) = (p["kp"].as_f64().unwrap(), p["ki"].as_f64().unwrap());
        assert!((0.0..=50.0).contains(&kp) && (0.0..=200.0).contains(&ki), "{p}");
        // Motor 1's eccentric wheel wobbles ±0.25 rad/s, wider than one count: it never
        // settles into the band, and the prediction knows it. (Motor 2's is rounder.)
        if m["motor"] == 1 {
            assert_eq!(p["predicted"]["settled"], false, "{p}");
        }
        assert!(p["predicted"]["overshoot_percent"].as_f64().unwrap() <= 5.0, "{p}");
        let iae = |x: &serde_json::Value| x["predicted"]["iae"].as_f64().unwrap();
        assert!(iae(p) < iae(&m["current"]), "the proposal beats the gains in use: {m}");
        // Each design's margins on the fitted first-order model: the tick the robot samples
        // at costs phase, so the sampled loop's margin is below the continuous one's.
        let margins = m["margins"].as_array().unwrap();
        let designs: Vec<&str> = margins.iter().map(|d| d["design"].as_str().unwrap()).collect();
        // Beside them the lab's textbook designs on the same first-order fit: Ziegler–Nichols
        // where the fitted delay gives it a finite answer, pidtune's 60° design always.
        let mut want = vec!["proposed", "current", "linear"];
        if !m["zn"].is_null() {
            want.push("zn");
        }
        want.push("margin");
        assert_eq!(designs, want, "{m}");
        let margin = margins.iter().find(|d| d["design"] == "margin").unwrap();
        let pm = margin["continuous"]["phase_margin_deg"].as_f64().unwrap();
        assert!((pm - 60.0).abs() < 1.0, "pidtune's rule keeps 60° on its own model: {margin}");
        assert!(m["margin"]["predicted"].is_object(), "and its step is predicted on the extended model: {m}");
        for d in margins {
            let pm = |k: &str| d[k]["phase_margin_deg"].as_f64().unwrap();
            assert!(pm("sampled") < pm("continuous"), "{d}");
            if d["design"] == "proposed" {
                assert_eq!((&d["kp"], &d["ki"]), (&p["kp"], &p["ki"]), "the margins are the proposal's");
            }
        }
        // The gains in use are the recording's (the lab's), predicted too.
        let cur = &m["current"];
        assert!(cur["kp"] == 3.98 || cur["kp"] == 3.6, "{cur}");
        assert!(cur["predicted"]["iae"].as_f64().is_some());
        assert!(m["linear"]["predicted"].is_object() && m["linear_on_its_model"].is_object());
        assert!(m["terms"].as_array().unwrap().iter().any(|t| t == "dead_zone"), "{m}");
        // Try before send: every recorded step, and the model with the gains in use predicts
        // the recorded IAE within 20 % (the model is worth trusting for the proposal).
        let tried = m["try"].as_array().unwrap();
        assert_eq!(tried.len(), 5);
        for t in tried {
            let (rec, model) = (t["recorded"]["iae"].as_f64().unwrap(), t["current"]["iae"].as_f64().unwrap());
            assert!((model / rec - 1.0).abs() < 0.2, "{t}");
            assert!(t["proposed"]["iae"].as_f64().is_some());
        }
    }
    // A bad target says why.
    let out = station().args(["tune", "--target", "speed=3"]).arg(&steps).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a target key"));
    the_proposal_written_as_a_c_header_compiles_and_reads_back(&dir, &steps, &lab, motors);
    let _ = std::fs::remove_dir_all(dir);
}

/// `tune --export-c`: the header compiles beside the shim's own header with the host's gcc
/// (run: it prints the values) and with arm-none-eabi-gcc for the Cortex-M7 (its `.rodata`
/// read back), both giving exactly the proposal's f32 gains; one edited past the firmware's
/// limit does not compile.
fn the_proposal_written_as_a_c_header_compiles_and_reads_back(
    dir: &std::path::Path,
    steps: &std::path::Path,
    lab: &std::path::Path,
    motors: &[serde_json::Value],
) {
    let header = dir.join("tuned_gains.h");
    let out = station().args(["tune", "--export-c"]).arg(&header).arg(steps).arg(lab).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&header).unwrap();
    assert!(text.contains("(design: proposed)") && text.contains("margins: phase"), "{text}");
    let want: Vec<f32> = motors
        .iter()
        .flat_map(|m| [&m["proposed"]["kp"], &m["proposed"]["ki"]].map(|x| x.as_f64().unwrap() as f32))
        .collect();
    let shim = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../firmware-shim/include");
    let c = dir.join("gains.c");
    std::fs::write(
        &c,
        "#include <stdio.h>\n#include \"firmware_shim.h\"\n#include \"tuned_gains.h\"\nconst float tuned[4] = \
         {TUNED_KP_M1, TUNED_KI_M1, TUNED_KP_M2, TUNED_KI_M2};\nint main(void) {\n  for (int i = 0; i < 4; i++) \
         printf(\"%a\\n\", (double)tuned[i]);\n  return TUNED_ANTI_WINDUP == 1 ? 0 : 1;\n}\n",
    )
    .unwrap();
    let cc = |compiler: &str, extra: &[&str], out: &std::path::Path| {
        Command::new(compiler)
            .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-I"])
            .arg(dir)
            .arg("-I")
            .arg(&shim)
            .args(extra)
            .arg(&c)
            .arg("-o")
            .arg(out)
            .output()
            .unwrap_or_else(|e| panic!("{compiler}: {e}"))
    };
    let host = dir.join("gains");
    let built = cc("gcc", &[], &host);
    assert!(built.status.success(), "{}", String::from_utf8_lossy(&built.stderr));
    let ran = Command::new(&host).output().unwrap();
    assert!(ran.status.success());
    let read: Vec<f32> = String::from_utf8_lossy(&ran.stdout)
        .lines()
        .map(|l| hex_float(l).unwrap_or_else(|| panic!("{l}")) as f32)
        .collect();
    assert_eq!(read, want, "gcc");
    let object = dir.join("gains.o");
    let built = cc("arm-none-eabi-gcc", &["-mcpu=cortex-m7", "-mthumb", "-mfloat-abi=hard", "-c"], &object);
    assert!(built.status.success(), "{}", String::from_utf8_lossy(&built.stderr));
    let rodata = dir.join("rodata.bin");
    let copied = Command::new("arm-none-eabi-objcopy")
        .args(["-O", "binary", "--only-section=.rodata"])
        .arg(&object)
        .arg(&rodata)
        .status()
        .unwrap();
    assert!(copied.success());
    let bytes = std::fs::read(&rodata).unwrap();
    let floats: Vec<f32> =
        bytes.chunks_exact(4).take(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    assert_eq!(floats, want, "arm-none-eabi-gcc");
    // Edited past the firmware's kp limit, it does not compile, and says which gain.
    let edited = text.replacen("#define TUNED_KP_M1 ", "#define TUNED_KP_M1 60.0f //", 1);
    std::fs::write(&header, edited).unwrap();
    let refused = cc("gcc", &[], &host);
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("motor 1 (left) kp outside the firmware's 0-50"));
}

/// `0x1.8p+1` as printf's `%a` writes it.
fn hex_float(s: &str) -> Option<f64> {
    let s = s.trim();
    let (neg, s) = s.strip_prefix('-').map_or((false, s), |r| (true, r));
    let s = s.strip_prefix("0x")?;
    let (mantissa, exp) = s.split_once('p')?;
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let mut v = f64::from(u32::from_str_radix(int, 16).ok()?);
    for (i, c) in frac.chars().enumerate() {
        v += f64::from(c.to_digit(16)?) / 16f64.powi(i as i32 + 1);
    }
    let v = v * 2f64.powi(exp.parse().ok()?);
    Some(if neg { -v } else { v })
}

/// The `firmware-shim` on a pty with `effects` (seed 3), a scratch folder, and a `lab`
/// experiment of that robot recorded in it (on the built-in simulator: seconds, not minutes).
fn robot_and_its_recording(effects: &str) -> (e2e_tests::Running, String, std::path::PathBuf, std::path::PathBuf) {
    let (shim, path) = e2e_tests::shim_on_pty(&["--effects", effects, "--seed", "3"]);
    let dir = std::env::temp_dir().join(format!("gs-verify-{}-{}", std::process::id(), effects.len()));
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("lab.mcap");
    let run = station()
        .args(["experiment", "--sim", "--effects", effects, "--seed", "3", "--plan", "lab", "--out"])
        .arg(&rec)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    (shim, path, dir, rec)
}

/// The lab robot whole, its eccentric wheels included. Where a wheel stands when the step
/// starts is the robot's business, so the prediction spans the places it could stand; the
/// measured step must fall within that span (give or take 2 points of overshoot, 20 % of IAE),
/// for the proposal and for the gains in use, and the proposal still wins on the robot.
#[test]
fn on_the_whole_lab_robot_the_measurement_is_within_the_predicted_span() {
    let (_shim, path, dir, rec) = robot_and_its_recording("lab");
    let v = verify(&path, &rec, "proposed", &dir.join("verify.mcap"), None);
    let cur = verify(&path, &rec, "current", &dir.join("current.mcap"), None);
    for (m, c) in v["motors"].as_array().unwrap().iter().zip(cur["motors"].as_array().unwrap()) {
        for x in [m, c] {
            let ver = &x["verify"];
            assert!(ver["spread"]["phases"].as_u64().unwrap() > 1, "the ripple was in the model: {ver}");
            assert_eq!(ver["within_prediction"], true, "{ver}");
        }
        let iae = |x: &serde_json::Value, k: &str| x["verify"][k]["iae"].as_f64().unwrap();
        assert!(iae(m, "predicted") < iae(c, "predicted"), "{} vs {}", m["verify"], c["verify"]);
        assert!(iae(m, "measured") < iae(c, "measured"), "{} vs {}", m["verify"], c["verify"]);
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// `tune --verify` of one design on the robot at `port`, tuned on `rec` (for `target`, else
/// the default), recorded to `out`.
fn verify(
    port: &str,
    rec: &std::path::Path,
    design: &str,
    out: &std::path::Path,
    target: Option<&str>,
) -> serde_json::Value {
    let mut cmd = station();
    cmd.args(["tune", "--json", "--verify", "--verify-gains", design, "--restore", "--port", port]);
    if let Some(t) = target {
        cmd.args(["--target", t]);
    }
    let run = cmd.arg(rec).arg("--out").arg(out).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    serde_json::from_slice(&run.stdout).unwrap()
}

/// Over a pty against the real `firmware-shim` (dead zone, ceiling, encoder, unequal motors;
/// no ripple, which no gain removes and which keeps any step from settling into one count):
/// tune on a `lab` experiment of that robot (the same effects and seed on the built-in
/// simulator, which runs it in seconds rather than four minutes of real time), then
/// `--verify` on the shim over the pty. What the robot does with the proposed gains is what
/// the model predicted.
#[test]
fn verify_on_the_robot_measures_what_the_model_predicted() {
    let (_shim, path, dir, rec) = robot_and_its_recording("dead_zone,saturation,quantization,unequal_motors");
    // To 10 rad/s, whose 2 % band holds three encoder levels: at 8 rad/s it holds two, and
    // whether the count's flicker stays inside for half a second is a coin toss, not a model.
    let v = verify(&path, &rec, "proposed", &dir.join("verify.mcap"), Some("step=0:10"));
    for m in v["motors"].as_array().unwrap() {
        let (p, meas) = (&m["verify"]["predicted"], &m["verify"]["measured"]);
        assert!(meas.is_object(), "the target step was measured: {m}");
        assert_eq!((&p["motor"], &meas["motor"]), (&m["motor"], &m["motor"]));
        let f = |x: &serde_json::Value, k: &str| x[k].as_f64().unwrap();
        assert!((f(meas, "overshoot_percent") - f(p, "overshoot_percent")).abs() <= 2.0, "{p} vs {meas}");
        assert!((f(meas, "iae") / f(p, "iae") - 1.0).abs() <= 0.2, "{p} vs {meas}");
        assert_eq!(meas["settled"], p["settled"], "{p} vs {meas}");
        if p["settled"] == true {
            assert!((f(meas, "settling_s") / f(p, "settling_s") - 1.0).abs() <= 0.2, "{p} vs {meas}");
        }
        // The proposal beats the gains in use on the target, as predicted.
        assert!(f(p, "iae") < f(&m["current"]["predicted"], "iae"), "{m}");
    }
    assert!(dir.join("verify.mcap").exists());
    // The gains in use, measured the same way: the proposal beats them on the robot too.
    let cur = verify(&path, &rec, "current", &dir.join("current.mcap"), Some("step=0:10"));
    for (m, c) in v["motors"].as_array().unwrap().iter().zip(cur["motors"].as_array().unwrap()) {
        let measured = |x: &serde_json::Value| x["verify"]["measured"]["iae"].as_f64().unwrap();
        assert!(measured(m) < measured(c), "proposed {} vs in use {}", m["verify"], c["verify"]);
    }
    // The linear design on the same robot: its own model's promise misses what the robot does
    // by far more than the extended model's prediction of the same gains.
    let v = verify(&path, &rec, "linear", &dir.join("linear.mcap"), Some("step=0:10"));
    for m in v["motors"].as_array().unwrap() {
        let ver = &m["verify"];
        let iae = |k: &str| ver[k]["iae"].as_f64().unwrap();
        let (measured, extended, linear) = (iae("measured"), iae("predicted"), iae("promised_by_linear_model"));
        assert!((linear - measured).abs() > 3.0 * (extended - measured).abs(), "{ver}");
    }
    let _ = std::fs::remove_dir_all(dir);
}
