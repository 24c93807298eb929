//! The lab's windup experiment (report §3.2) on the simulated lab robot: an unreachable 20 rad/s
//! reference on motor 2, then a drop to 5 rad/s, with and without back-calculation.

use firmware_shim::Firmware;
use model::{RobotConfig, SimRobot};
use protocol::{Downlink, Motor, Sample};

struct Run {
    samples: Vec<Sample>,
}

/// 3 s at 20 rad/s, then 4 s at 5 rad/s, on both motors; motor 2 is examined as in the lab.
fn run(anti_windup: bool) -> Run {
    let mut fw = Firmware::new();
    let mut robot = SimRobot::new(RobotConfig::lab(11));
    let cmd = |fw: &mut Firmware, c: Downlink| {
        fw.handle(c, &mut |_| {});
    };
    cmd(&mut fw, Downlink::SetAntiWindup { seq: 1, on: anti_windup });
    cmd(&mut fw, Downlink::SetReference { seq: 2, motor: Motor::Both, rad_s: 20.0 });
    let mut voltage = [0.0f32; 2];
    let mut samples = Vec::new();
    for k in 0..700u64 {
        if k == 300 {
            cmd(&mut fw, Downlink::SetReference { seq: 3, motor: Motor::Both, rad_s: 5.0 });
        }
        let speed = robot.step(voltage);
        let out = fw.tick(k * 10_000, speed);
        voltage = out.voltage_v;
        samples.push(out.sample.unwrap());
    }
    Run { samples }
}

const M2: usize = 1;
const DROP: usize = 300;

#[test]
fn with_anti_windup_voltage_holds_6v_and_speed_follows_the_drop_within_0_3_s() {
    let r = run(true);
    // Saturated phase: the applied voltage sits at the 6 V clamp, and back-calculation holds
    // the command where e = kaw·(v − u) (about 6 + 8/0.72 ≈ 17 V) instead of letting it grow.
    for s in &r.samples[150..DROP] {
        assert_eq!(s.voltage_v[M2], 6.0);
        assert!(s.command_v[M2] < 25.0, "command {} should stay bounded", s.command_v[M2]);
    }
    let growth = r.samples[DROP - 1].command_v[M2] - r.samples[200].command_v[M2];
    assert!(growth.abs() < 2.0, "the command must not wind up, it moved {growth} V in 1 s");
    let top = r.samples[DROP - 50..DROP].iter().map(|s| s.speed_rad_s[M2]).sum::<f32>() / 50.0;
    assert!(top > 11.0 && top < 13.0, "speed ceiling near 12 rad/s, got {top}");
    // Within 0.3 s of the drop the voltage has come off the clamp and the speed is falling.
    assert!(r.samples[DROP + 5].voltage_v[M2] < 6.0);
    let after = r.samples[DROP + 30].speed_rad_s[M2];
    assert!(after < top - 2.0, "0.3 s after the drop the speed {after} should have fallen from {top}");
    // And it settles at the new reference.
    let end = r.samples[650..].iter().map(|s| s.speed_rad_s[M2]).sum::<f32>() / 50.0;
    assert!((end - 5.0).abs() < 0.5, "settles at 5 rad/s, got {end}");
}

#[test]
fn without_anti_windup_command_passes_80v_and_recovery_takes_seconds() {
    let r = run(false);
    let peak = r.samples[..=DROP].iter().map(|s| s.command_v[M2]).fold(f32::MIN, f32::max);
    assert!(peak > 80.0, "the integrator winds up past 80 V as in the lab, got {peak}");
    assert!(r.samples.iter().all(|s| s.voltage_v[M2].abs() <= 6.0), "the clamp still protects the motor");
    // After the drop the wound-up integrator keeps the motor at 6 V for a long time.
    let still_clamped = r.samples[DROP..].iter().take_while(|s| s.voltage_v[M2] >= 6.0).count();
    assert!(still_clamped > 100, "voltage stayed at 6 V for only {} ms after the drop", still_clamped * 10);
    let at_0_3 = r.samples[DROP + 30].speed_rad_s[M2];
    assert!(at_0_3 > 10.0, "0.3 s after the drop the speed is still high: {at_0_3}");
    // Recovery — first time within 1 rad/s of the new reference — takes seconds.
    let recovered = r.samples[DROP..].iter().position(|s| (s.speed_rad_s[M2] - 5.0).abs() < 1.0);
    assert!(recovered.is_none_or(|k| k > 150), "recovered after {recovered:?} ticks");
}
