//! The lab's windup experiment, replayed. The firmware logic runs on the simulated lab robot
//! with anti-windup off and a reference the motors cannot reach (15 rad/s for 5 s, then
//! 5 rad/s): its logged command runs past 80 V. The station fits a model to that run and replays
//! the run's references through the firmware's PI in closed loop: without anti-windup the
//! replay winds up the same way and recovers slowly; with it, it does not.

use firmware_shim::sim::{SimOptions, SimulatedRobot};
use ident::closed_loop;
use model::{EffectsSpec, Pi};
use protocol::{Decoder, Downlink, Motor, Sample, Uplink};
use station::analysis::{RunData, analyse};

fn send(robot: &mut SimulatedRobot, msg: Downlink, out: &mut Vec<u8>) {
    let mut frame = [0u8; protocol::MAX_FRAME_LEN];
    let n = protocol::encode(&msg, &mut frame).unwrap();
    robot.receive(&frame[..n], out);
}

/// 10 s of the robot: reference 15 rad/s, then 5 rad/s at 5 s.
fn robot_run(anti_windup: bool) -> Vec<Sample> {
    let mut robot = SimulatedRobot::new(&SimOptions { effects: EffectsSpec::lab(), seed: 5, ..SimOptions::default() });
    let mut out = Vec::new();
    send(&mut robot, Downlink::SetAntiWindup { seq: 1, on: anti_windup }, &mut out);
    for k in 0..1000u64 {
        match k {
            10 => send(&mut robot, Downlink::SetReference { seq: 2, motor: Motor::Both, rad_s: 15.0 }, &mut out),
            510 => send(&mut robot, Downlink::SetReference { seq: 3, motor: Motor::Both, rad_s: 5.0 }, &mut out),
            _ => {}
        }
        robot.tick(k * 10_000, &mut out);
    }
    let mut samples = Vec::new();
    let mut decoder = Decoder::<Uplink>::new();
    decoder.feed_each(&out, |m, _| {
        if let Ok(Uplink::Sample(s)) = m {
            samples.push(s);
        }
    });
    samples
}

fn as_run(samples: &[Sample]) -> RunData {
    let col = |f: &dyn Fn(&Sample) -> f32| samples.iter().map(|s| f64::from(f(s))).collect::<Vec<f64>>();
    let run = RunData::from_columns(
        "windup",
        samples.iter().map(|s| s.t_us as f64 * 1e-6).collect(),
        [col(&|s| s.speed_rad_s[0]), col(&|s| s.speed_rad_s[1])],
        [col(&|s| s.voltage_v[0]), col(&|s| s.voltage_v[1])],
        [col(&|s| s.reference_rad_s[0]), col(&|s| s.reference_rad_s[1])],
    );
    RunData { gains: Some(([3.98, 3.6], [10.0, 6.9], false)), ..run }
}

/// Seconds after `from` until `speed` stays within 1 rad/s of 5.
fn recovery_s(speed: &[f64], from: usize) -> f64 {
    let last_off = (from..speed.len()).rev().find(|&k| (speed[k] - 5.0).abs() > 1.0).unwrap_or(from);
    (last_off + 1 - from) as f64 * 0.01
}

#[test]
fn replaying_a_run_without_anti_windup_reproduces_the_labs_windup() {
    let recorded = robot_run(false);
    assert!(recorded.len() >= 990, "{} samples", recorded.len());
    let peak_recorded = recorded.iter().map(|s| s.command_v[0]).fold(0.0f32, f32::max);
    assert!(peak_recorded > 80.0, "the robot itself winds up: {peak_recorded} V");

    let report = analyse(vec![as_run(&recorded)]);
    let motor1 = report.motors.iter().find(|a| a.motor == 0).unwrap();
    let run = &report.runs[0];
    let reference = &run.reference_rad_s[0];
    let replay = |aw: bool| {
        let mut pi = Pi::new(3.98, 10.0);
        pi.anti_windup = aw;
        closed_loop::simulate(&motor1.extended, pi, reference, 0.01)
    };
    let off = replay(false);
    let on = replay(true);
    let drop_at = reference.iter().position(|r| *r == 5.0).unwrap();
    let peak_off = off.command_v.iter().copied().fold(0.0, f64::max);
    assert!(peak_off > 80.0, "the replay winds up past 80 V: {peak_off}");
    assert!(
        (peak_off / f64::from(peak_recorded) - 1.0).abs() < 0.25,
        "and about as far as the robot did: {peak_off} vs {peak_recorded}"
    );
    assert!(on.command_v[drop_at - 1] < 15.0, "with anti-windup: {} V", on.command_v[drop_at - 1]);
    let (slow, fast) = (recovery_s(&off.speed_rad_s, drop_at), recovery_s(&on.speed_rad_s, drop_at));
    assert!(slow > 1.0 && slow > 3.0 * fast, "recovery without anti-windup {slow} s, with {fast} s");
    // And the robot's own recovery agrees with the replay's.
    let measured: Vec<f64> = recorded.iter().map(|s| f64::from(s.speed_rad_s[0])).collect();
    let robot_slow = recovery_s(&measured, drop_at);
    eprintln!(
        "robot: peak {peak_recorded:.0} V, recovery {robot_slow:.2} s; replay: peak {peak_off:.0} V, recovery {slow:.2} s; \
         with anti-windup {:.1} V, recovery {fast:.2} s",
        on.command_v[drop_at - 1]
    );
    assert!((robot_slow - slow).abs() < 0.5 * robot_slow.max(slow), "robot {robot_slow} s, replay {slow} s");
}
