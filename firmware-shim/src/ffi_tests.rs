//! The C API's header against the Rust side: constants, sizes and the declared functions.

use super::*;
use protocol::MAX_FRAME_LEN;

#[test]
fn header_constants_match() {
    let header = include_str!("../include/firmware_shim.h");
    let define = |name: &str| -> usize {
        let line = header.lines().find(|l| l.starts_with(&format!("#define {name} "))).unwrap();
        line.split_whitespace().nth(2).unwrap().parse().unwrap()
    };
    assert_eq!(define("FS_SHIM_SIZE"), FS_SHIM_SIZE);
    assert_eq!(define("FS_MAX_FRAME_LEN"), MAX_FRAME_LEN);
    assert_eq!(define("FS_EVENT_KEY"), usize::from(FS_EVENT_KEY));
    assert_eq!(define("FS_EVENT_STREAM"), usize::from(FS_EVENT_STREAM));
    assert_eq!(define("FS_EVENT_VOLTAGE"), usize::from(FS_EVENT_VOLTAGE));
    assert_eq!(define("FS_EVENT_LINE"), usize::from(FS_EVENT_LINE));
    assert_eq!(define("FS_EVENT_EXCITE"), usize::from(FS_EVENT_EXCITE));
    assert_eq!(size_of::<FsSample>(), 48);
    assert_eq!(size_of::<FsEvent>(), 12);
}

/// The header is written by hand, for its comments on contexts; this keeps it honest:
/// every exported function is declared, and nothing else is.
#[test]
fn header_declares_every_exported_function() {
    let header = include_str!("../include/firmware_shim.h");
    let source = include_str!("ffi.rs");
    let exported: Vec<&str> = source
        .lines()
        .filter_map(|l| l.strip_prefix("pub unsafe extern \"C\" fn "))
        .map(|l| l.split('(').next().unwrap_or_default())
        .collect();
    let declared: Vec<&str> = header
        .lines()
        .filter(|l| {
            !l.starts_with(' ') && !l.starts_with('#') && !l.starts_with("/*") && l.contains("fs_") && l.contains('(')
        })
        .filter_map(|l| l.split('(').next()?.rsplit([' ', '*']).next())
        .collect();
    assert!(exported.len() >= 11, "{exported:?}");
    assert_eq!(exported, declared, "header and ffi.rs declare different functions");
}

/// The room the owner keeps in its output queue: every command's replies fit
/// [`REPLY_ROOM`], the largest tick's frames [`TICK_ROOM`], at the values that encode longest.
#[test]
fn replies_and_ticks_fit_the_room_kept_for_them() {
    use crate::Firmware;
    use protocol::{Excitation, Key, Waveform};
    let frames_len = |msgs: &mut dyn Iterator<Item = protocol::Uplink>| -> usize {
        msgs.map(|m| {
            let mut n = 0;
            crate::firmware::encode_frame(&m, |f| n = f.len());
            n
        })
        .sum()
    };
    let mut fw = Firmware::new();
    fw.handle(Downlink::Hello { protocol: protocol::PROTOCOL_VERSION }, &mut |_| {});
    for _ in 0..9 {
        fw.handle(Downlink::Key { seq: 1, key: Key::Digit9 }, &mut |_| {});
    }
    let excitation = Excitation {
        waveform: Waveform::Multisine { f0_hz: 0.1, f1_hz: 19.9, tones: 32, duration_s: 599.9 },
        offset_v: -3.3,
        amplitude_v: 2.7,
    };
    let worst = [
        Downlink::SetGains { seq: u16::MAX, motor: Motor::Both, kp: 49.9, ki: 199.9 },
        Downlink::SetReference { seq: u16::MAX - 1, motor: Motor::Both, rad_s: -19.9 },
        Downlink::SetVoltage { seq: u16::MAX - 2, motor: Motor::Both, voltage_v: -5.9 },
        Downlink::SetLineFollow { seq: u16::MAX - 3, following: true, base_speed_rad_s: 19.9, k: 99.9 },
        Downlink::Excite { seq: u16::MAX - 4, motor: Motor::Both, excitation },
        Downlink::Key { seq: u16::MAX - 5, key: Key::D },
        Downlink::Hello { protocol: protocol::PROTOCOL_VERSION },
    ];
    for cmd in worst {
        let replies = fw.handle(cmd, &mut |_| {});
        let n = frames_len(&mut replies.into_iter());
        assert!(n <= REPLY_ROOM, "{cmd:?}: {n} bytes");
    }
    // A tick that samples, follows the line, excites and stops both motors by the watchdog.
    let mut fw = Firmware::new();
    fw.handle(Downlink::Hello { protocol: protocol::PROTOCOL_VERSION }, &mut |_| {});
    fw.handle(Downlink::Excite { seq: 1, motor: Motor::Both, excitation }, &mut |_| {});
    let mut longest = 0;
    for k in 0..60u64 {
        let out = fw.tick(u64::MAX / 2 + k * 10_000, [-19.9, 19.9]);
        let mut all = out.notices.clone().into_iter().chain(out.sample.map(protocol::Uplink::Sample));
        let n = frames_len(&mut all) + 40; // the Line and Excite frames beside them
        longest = longest.max(n);
    }
    assert!(longest <= TICK_ROOM, "{longest} bytes");
}
