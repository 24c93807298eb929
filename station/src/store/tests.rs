use super::*;
use protocol::{Downlink, Key, Motor};

fn sample(seq: u32, t_us: u64) -> Uplink {
    Uplink::Sample(Sample {
        seq,
        t_us,
        speed_rad_s: [seq as f32, -(seq as f32)],
        reference_rad_s: [10.0, 10.0],
        voltage_v: [6.0, 5.0],
        command_v: [7.0, 5.0],
    })
}

fn up(store: &mut Store, msg: Uplink, host_time_ns: u64) {
    store.ingest(Inbound::at(host_time_ns, Event::Uplink(msg)));
}

const T0: u64 = 1_700_000_000_000_000_000;

#[test]
fn samples_are_stored_on_robot_time_and_gaps_counted_as_lost() {
    let mut s = Store::new();
    for seq in 0..10 {
        up(&mut s, sample(seq, 5_000_000 + u64::from(seq) * 10_000), T0 + u64::from(seq) * 10_000_000);
    }
    // seq 10..=14 lost on the wire.
    up(&mut s, sample(15, 5_150_000), T0 + 150_000_000);
    assert_eq!(s.series.len(), 11);
    assert_eq!(s.lost_samples, 5);
    assert!((s.series.t_s[0] - 0.0).abs() < 1e-9);
    assert!((s.last_t_s() - 0.15).abs() < 1e-9);
    assert_eq!(s.series.value_at(Signal::Speed(1), 0.05), Some(-5.0));
    assert_eq!(s.series.trace(Signal::Command(0)).values()[3], 7.0);
    let (rms, max) = s.jitter.rms_max_us().unwrap();
    assert!(rms < 1e-3 && max < 1e-3, "a perfect 10 ms loop has no jitter");
}

/// Samples the robot sent while the link was down were lost to nobody's link: after a
/// reconnect counting starts again, and only gaps after it count.
#[test]
fn a_reconnect_restarts_the_lost_count() {
    let mut s = Store::new();
    up(&mut s, sample(100, 1_000_000), T0);
    up(&mut s, sample(101, 1_010_000), T0 + 10_000_000);
    s.ingest(Inbound::at(T0, Event::Link(Lifecycle::Lost { reason: "unplugged".into() })));
    s.ingest(Inbound::at(T0, Event::Link(Lifecycle::Connected { description: "back".into() })));
    let said: Vec<&str> = s.log.iter().map(|(_, t)| t.as_str()).collect();
    assert!(said.contains(&"link lost: unplugged") && said.contains(&"reconnected: back"), "{said:?}");
    // 35 s later the robot is still streaming: seq jumped by 3500 while nobody listened.
    up(&mut s, sample(3601, 36_010_000), T0 + 35_010_000_000);
    up(&mut s, sample(3602, 36_020_000), T0 + 35_020_000_000);
    assert_eq!(s.lost_samples, 0, "the gap is marked, not counted");
    // A gap on the live link after that counts.
    up(&mut s, sample(3605, 36_050_000), T0 + 35_050_000_000);
    assert_eq!(s.lost_samples, 2);
}

/// Issue #23 item 10: a break in the traces that no lost sample explains is said, with what
/// it was; one that lost samples explain (or a reconnect) is not counted twice.
#[test]
fn a_gap_without_lost_samples_is_said() {
    let mut s = Store::new();
    for seq in 0..5 {
        up(&mut s, sample(seq, 1_000_000 + u64::from(seq) * 10_000), T0 + u64::from(seq) * 10_000_000);
    }
    // The robot's clock moves on 0.3 s with the next seq: it sent nothing in between.
    up(&mut s, sample(5, 1_340_000), T0 + 340_000_000);
    assert_eq!((s.lost_samples, s.quiet_gaps.count), (0, 1));
    assert!((s.quiet_gaps.longest_s - 0.3).abs() < 1e-9, "{:?}", s.quiet_gaps);
    let said = s.quiet_gaps.describe().unwrap();
    assert!(said.contains("1 gap in the traces (longest 0.30 s): no sample missing by seq"), "{said}");
    assert_eq!(s.quiet_gaps.short().as_deref(), Some("1 gap, longest 0.30 s (none missing by seq)"));
    assert!(s.log.iter().any(|(_, t)| t == "no sample for 0.30 s (none missing by seq)"), "{:?}", s.log);
    // Lost samples explain the next break: counted as lost, not as a quiet gap.
    up(&mut s, sample(40, 1_690_000), T0 + 690_000_000);
    assert_eq!((s.lost_samples, s.quiet_gaps.count), (34, 1));
    // The course stream has no seq: a break there is a quiet link, said so.
    let mut legacy = Store::new();
    let frame = LegacySample { speed_rad_s: [Some(1.0), Some(2.0)], ..Default::default() };
    for (k, t_us) in [0u64, 10_000, 20_000, 520_000].into_iter().enumerate() {
        legacy.ingest(Inbound::at(T0 + t_us * 1000, Event::Legacy { seq: k as u32, t_us, sample: Box::new(frame) }));
    }
    assert_eq!(legacy.quiet_gaps.count, 1);
    assert!(legacy.quiet_gaps.describe().unwrap().contains("the link was quiet"));
}

#[test]
fn jitter_measures_tick_spacing() {
    let mut s = Store::new();
    let mut t = 0;
    for seq in 0..100u32 {
        t += if seq % 2 == 0 { 9_000 } else { 11_000 };
        up(&mut s, sample(seq, t), T0 + t * 1000);
    }
    let (rms, max) = s.jitter.rms_max_us().unwrap();
    assert!((rms - 1000.0).abs() < 1.0, "{rms}");
    assert!((max - 1000.0).abs() < 1.0);
}

#[test]
fn a_reboot_continues_the_axis_and_is_marked() {
    let mut s = Store::new();
    up(&mut s, sample(500, 5_000_000), T0);
    up(&mut s, sample(501, 5_010_000), T0 + 10_000_000);
    s.ingest(Inbound::at(T0, Event::Link(Lifecycle::Lost { reason: "unplugged".into() })));
    s.ingest(Inbound::at(T0, Event::Link(Lifecycle::Connected { description: "back".into() })));
    // Reflashed: seq and t_us restart, 3 s of host time later.
    up(&mut s, sample(0, 20_000), T0 + 3_010_000_000);
    up(&mut s, sample(1, 30_000), T0 + 3_020_000_000);
    assert_eq!(s.lost_samples, 0, "a reboot is not a loss");
    assert!((s.series.t_s[2] - 3.01).abs() < 1e-6, "{}", s.series.t_s[2]);
    assert!((s.series.t_s[3] - 3.02).abs() < 1e-6);
    let kinds: Vec<_> = s.markers.iter().map(|m| m.kind.clone()).collect();
    assert_eq!(kinds, vec![MarkerKind::LinkLost, MarkerKind::LinkBack, MarkerKind::Reboot]);
    assert!(s.series.t_s.windows(2).all(|w| w[1] >= w[0]), "time is monotonic");
}

#[test]
fn params_changes_become_markers() {
    let mut s = Store::new();
    let mut p = Params { kp: [3.98, 3.6], ki: [10.0, 6.9], reference_rad_s: [0.0, 0.0], anti_windup: true, entry: 0 };
    up(&mut s, Uplink::Params(p), T0);
    assert!(s.markers.is_empty(), "the first Params is the starting state, not a change");
    p.reference_rad_s = [10.0, 0.0];
    p.kp[1] = 2.0;
    p.anti_windup = false;
    up(&mut s, Uplink::Params(p), T0 + 1_000_000_000);
    let kinds: Vec<_> = s.markers.iter().map(|m| m.kind.clone()).collect();
    assert_eq!(
        kinds,
        vec![
            MarkerKind::Reference { motor: protocol::Wheel::Left, from: 0.0, to: 10.0 },
            MarkerKind::Gains { motor: protocol::Wheel::Right, kp: 2.0, ki: 6.9 },
            MarkerKind::AntiWindup(false),
        ]
    );
    assert_eq!(s.params.unwrap().reference_rad_s, [10.0, 0.0]);
}

#[test]
fn legacy_frames_leave_absent_fields_nan() {
    let mut s = Store::new();
    let sample =
        LegacySample { speed_rad_s: [Some(1.0), Some(2.0)], voltage_v: [Some(3.0), Some(4.0)], ..Default::default() };
    s.ingest(Inbound::at(T0, Event::Legacy { seq: 0, t_us: 0, sample: Box::new(sample) }));
    s.ingest(Inbound::at(T0 + 10_000_000, Event::Legacy { seq: 1, t_us: 10_000, sample: Box::new(sample) }));
    assert_eq!(s.series.len(), 2);
    assert!(s.series.trace(Signal::Reference(0)).values()[0].is_nan());
    assert_eq!(s.series.trace(Signal::Voltage(1)).values()[1], 4.0);
}

#[test]
fn commands_are_tracked_by_seq() {
    let mut s = Store::new();
    let cmd = Command::Key(Key::Hash);
    s.ingest(Inbound::at(T0, Event::Command(CommandEvent::Sent { seq: 4, cmd, attempt: 1 })));
    s.ingest(Inbound::at(T0, Event::Command(CommandEvent::Sent { seq: 4, cmd, attempt: 2 })));
    s.ingest(Inbound::at(T0, Event::Command(CommandEvent::Confirmed { seq: 4, cmd, attempts: 2 })));
    s.refused_locally(
        Command::SetReference { motor: Motor::Left, rad_s: 30.0 },
        Failure::NotSent(crate::link::NotSent::NotConnected),
    );
    assert_eq!(s.commands.len(), 2);
    assert_eq!(s.commands[0].state, CommandState::Confirmed { attempts: 2 });
    assert!(matches!(s.commands[1].state, CommandState::Failed(Failure::NotSent(_))));
}

#[test]
fn an_hour_at_100_hz_fits_in_64_bytes_a_sample() {
    let mut s = Store::new();
    let n = 360_000u32;
    s.series.reserve(n as usize);
    for seq in 0..n {
        up(&mut s, sample(seq, u64::from(seq) * 10_000), T0 + u64::from(seq) * 10_000_000);
    }
    let per_sample = s.series.memory_bytes() as f64 / f64::from(n);
    assert!(per_sample <= 64.0, "{per_sample} B per sample");
}

#[test]
fn the_history_shows_the_panels_as_they_were_at_any_moment() {
    let mut s = Store::new();
    let params =
        |r: f32| Params { kp: [3.98, 3.6], ki: [10.0, 6.9], reference_rad_s: [r, 0.0], entry: 0, anti_windup: true };
    let down = |s: &mut Store, msg| s.ingest(Inbound::at(T0, Event::Downlink(msg)));
    up(&mut s, Uplink::Params(params(0.0)), T0);
    for seq in 0..100 {
        up(&mut s, sample(seq, u64::from(seq) * 10_000), T0);
        if seq == 30 {
            // Sent twice (the first ack was lost), then confirmed.
            let msg = Downlink::SetReference { seq: 7, motor: Motor::Left, rad_s: 4.0 };
            down(&mut s, msg);
            down(&mut s, msg);
        }
        if seq == 31 {
            up(&mut s, Uplink::Ack { seq: 7, status: Status::Ok }, T0);
            up(&mut s, Uplink::Params(params(4.0)), T0);
        }
        if seq == 60 {
            down(&mut s, Downlink::Key { seq: 8, key: Key::Hash });
        }
    }
    let before = s.history.at(0.2);
    assert_eq!(before.params.map(|p| p.reference_rad_s[0]), Some(0.0));
    assert!(before.commands.is_empty() && before.last_ack.is_none());

    let sending = s.history.at(0.305);
    assert_eq!(sending.commands.len(), 1);
    assert_eq!(sending.commands[0].state, CommandState::Sending { attempt: 2 });
    assert_eq!(sending.params.map(|p| p.reference_rad_s[0]), Some(0.0));

    let after = s.history.at(0.5);
    assert_eq!(after.commands[0].state, CommandState::Confirmed { attempts: 2 });
    assert_eq!(after.params.map(|p| p.reference_rad_s[0]), Some(4.0));
    assert_eq!(after.last_ack, Some((7, Status::Ok)));

    let end = s.history.at(1.0);
    assert_eq!(end.commands.len(), 2);
    assert_eq!(end.commands[1].cmd, Command::Key(Key::Hash));
    assert_eq!(end.commands[1].state, CommandState::Sending { attempt: 1 }, "never acked");
    // Live, the moment is the store's present.
    assert_eq!(s.moment(None).params, s.params);
}

/// Speeds 0, 1, …, 9 at 10 ms: between 0.02 s and 0.05 s (either order) lie 2, 3, 4, 5.
#[test]
fn stats_between_two_cursors_are_mean_rms_min_max_of_the_samples_between() {
    let mut s = Store::new();
    for seq in 0..10 {
        up(&mut s, sample(seq, u64::from(seq) * 10_000), T0 + u64::from(seq) * 10_000_000);
    }
    let t = |k: usize| s.series.t_s[k];
    let st = s.series.stats_between(Signal::Speed(0), t(5), t(2)).unwrap();
    assert_eq!(st.samples, 4);
    assert!((st.mean - 3.5).abs() < 1e-9);
    assert!((st.rms - (54.0f64 / 4.0).sqrt()).abs() < 1e-9, "sqrt((4+9+16+25)/4)");
    assert_eq!((st.min, st.max), (2.0, 5.0));
    assert_eq!(s.series.stats_between(Signal::Voltage(1), t(0), t(9)).unwrap().rms, 5.0);
    assert!(s.series.stats_between(Signal::Speed(0), 100.0, 200.0).is_none(), "nothing there");
}

/// An open-loop motor's reference is missing, not the one its PI held before: drawn, it read
/// as a reference in force while the plan drove the voltage. A reference that closes the
/// loop again is kept.
#[test]
fn an_open_loop_motor_has_no_reference_in_force() {
    let mut store = Store::default();
    // Every sample reports references of 10 rad/s, as the firmware's PI holds them.
    let with_reference = |seq: u32| sample(seq, u64::from(seq) * 10_000);
    up(&mut store, with_reference(0), 0);
    up(&mut store, Uplink::Mode { open_loop: [true, false] }, 1);
    up(&mut store, with_reference(1), 2);
    up(&mut store, Uplink::Mode { open_loop: [false, false] }, 3);
    up(&mut store, with_reference(2), 4);
    let r = |m: usize| store.series.trace(Signal::Reference(m)).values().to_vec();
    assert_eq!(r(0)[0], 10.0);
    assert!(r(0)[1].is_nan(), "motor 1 open loop: {:?}", r(0));
    assert_eq!(r(0)[2], 10.0, "closed again");
    assert_eq!(r(1), [10.0, 10.0, 10.0], "motor 2 stayed closed");
}
