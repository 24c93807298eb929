//! The link under a station that stops draining.

use super::*;

/// A station that stops draining: the link goes on reading, drops samples (counted) and
/// keeps every command outcome, in order, for when the station catches up.
#[test]
fn a_stalled_station_costs_samples_never_a_blocked_port() {
    let source = Source::Sim { effects: EffectsSpec::none(), seed: 3, clock: Clock::Stepped, demo: false };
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
            match e {
                Inbound::Command(CommandEvent::Confirmed { seq, .. }) => acked.push(seq),
                Inbound::Uplink { msg: Uplink::Sample(_), .. } => samples += 1,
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
