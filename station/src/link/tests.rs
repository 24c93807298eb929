//! The link under a station that stops draining.

use super::*;
use protocol::Uplink;

/// A station that stops draining: the link goes on reading, drops samples (counted) and
/// keeps every command outcome, in order, for when the station catches up.
#[test]
fn a_stalled_station_costs_samples_never_a_blocked_port() {
    let source = Source::Sim { effects: EffectsSpec::none(), seed: 3, clock: Clock::Stepped, demo: false, track: None };
    let mut link = LinkHandle::stepped(LinkConfig { source, legacy: None }).expect("a stepped link");
    link.pump(50);
    for k in [protocol::Key::Digit1, protocol::Key::Digit2, protocol::Key::Hash] {
        link.send(Command::Key(k)).expect("queued");
    }
    // Four times the channel's capacity in ticks, with nobody draining.
    link.pump(EVENT_CAPACITY * 4);
    assert!(link.backlog().dropped() > 0, "samples were dropped, and counted");
    assert!(link.backlog().queued() as usize >= EVENT_CAPACITY - 1, "{}", link.backlog().queued());
    let mut acked = Vec::new();
    let mut samples = 0;
    loop {
        while let Some(e) = link.try_recv() {
            match e.event {
                Event::Command(CommandEvent::Confirmed { seq, .. }) => acked.push(seq),
                Event::Uplink(Uplink::Sample(_)) => samples += 1,
                _ => {}
            }
        }
        if acked.len() == 3 {
            break;
        }
        link.pump(10);
        assert!(samples < 10 * EVENT_CAPACITY, "the acks never came");
    }
    assert_eq!(acked, [1, 2, 3], "every command's outcome, in order");
    assert_eq!(link.backlog().queued(), 0);
}

/// Open loop needs a v2 robot: before `Hello` is answered, and to an out-of-range voltage, the
/// station refuses at once with the reason; after it, a SetVoltage goes out and is confirmed.
#[test]
fn set_voltage_waits_for_a_v2_robot_and_its_limits() {
    let source = Source::Sim { effects: EffectsSpec::none(), seed: 3, clock: Clock::Stepped, demo: false, track: None };
    let mut link = LinkHandle::stepped(LinkConfig { source, legacy: None }).expect("a stepped link");
    let volts = |v| Command::SetVoltage { motor: protocol::Motor::Left, voltage_v: v };
    let early = link.send(volts(1.0)).unwrap_err().to_string();
    assert!(early.contains("has not yet said which version"), "{early}");
    link.pump(20);
    while link.try_recv().is_some() {}
    assert_eq!(link.robot_protocol(), Some(protocol::PROTOCOL_VERSION));
    let over = link.send(volts(6.5)).unwrap_err().to_string();
    assert_eq!(over, "not sent: outside the motor driver's ±6 V");
    link.send(volts(1.5)).expect("queued");
    let mut confirmed = false;
    let mut mode = None;
    for _ in 0..20 {
        link.pump(1);
        while let Some(e) = link.try_recv() {
            match e.event {
                Event::Command(CommandEvent::Confirmed { cmd, .. }) => confirmed = cmd == volts(1.5),
                Event::Uplink(Uplink::Mode { open_loop }) => mode = Some(open_loop),
                _ => {}
            }
        }
    }
    assert!(confirmed);
    assert_eq!(mode, Some([true, false]));
}
