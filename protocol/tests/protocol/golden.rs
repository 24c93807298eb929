//! Golden byte vectors: one per variant. If one of these fails, the wire format changed. That is
//! only allowed by appending variants and bumping `PROTOCOL_VERSION` — never by editing a vector.

use protocol::frame::{decode_body, encode_body};
use protocol::{
    Decoder, Downlink, Excitation, ExciteSample, Key, LineParams, LineSample, MAX_BODY_LEN, MAX_FRAME_LEN, Message,
    Motor, Params, Sample, Status, Uplink, Waveform, encode,
};

fn frame<M: Message>(m: &M) -> Vec<u8> {
    let mut out = [0u8; MAX_FRAME_LEN];
    let n = encode(m, &mut out).unwrap();
    out[..n].to_vec()
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect::<Vec<_>>().join(" ")
}

fn unhex(s: &str) -> Vec<u8> {
    s.split_whitespace().map(|h| u8::from_str_radix(h, 16).unwrap()).collect()
}

fn sample() -> Sample {
    Sample {
        seq: 300,
        t_us: 3_000_000,
        speed_rad_s: [9.817477, -0.16362461],
        reference_rad_s: [10.0, 0.0],
        voltage_v: [6.0, -0.5],
        command_v: [7.25, -0.5],
    }
}

fn params() -> Params {
    Params { kp: [3.98, 3.6], ki: [10.0, 6.9], reference_rad_s: [10.0, -7.0], anti_windup: true, entry: -12 }
}

fn uplinks() -> Vec<Uplink> {
    vec![
        Uplink::Hello { protocol: 1, firmware: "turtlebot 1.0".try_into().unwrap(), period_us: 10_000 },
        Uplink::Sample(sample()),
        Uplink::Ack { seq: 7, status: Status::OutOfRange },
        Uplink::Params(params()),
        Uplink::Log { text: "bad CRC".try_into().unwrap() },
        Uplink::Mode { open_loop: [true, false] },
        Uplink::Line(LineSample { seq: 300, line: 0b0000_1100, yaw_error: 0.094_117_65, yaw_command: 1.355_294_1 }),
        Uplink::LineParams(LineParams { following: true, base_speed_rad_s: 12.0, k: 14.4 }),
        Uplink::Excite(ExciteSample {
            seq: 300,
            active: [true, false],
            tick: [250, 0],
            frequency_hz: [Some(0.125), None],
        }),
    ]
}

fn downlinks() -> Vec<Downlink> {
    vec![
        Downlink::Hello { protocol: 1 },
        Downlink::Key { seq: 1, key: Key::Hash },
        Downlink::SetReference { seq: 2, motor: Motor::Left, rad_s: 10.0 },
        Downlink::SetGains { seq: 3, motor: Motor::Right, kp: 3.6, ki: 6.9 },
        Downlink::Stream { seq: 4, on: false },
        Downlink::SetAntiWindup { seq: 300, on: true },
        Downlink::SetVoltage { seq: 6, motor: Motor::Both, voltage_v: -2.5 },
        Downlink::SetLineFollow { seq: 7, following: true, base_speed_rad_s: 12.0, k: 14.4 },
        Downlink::Excite {
            seq: 8,
            motor: Motor::Left,
            excitation: Excitation {
                waveform: Waveform::Chirp { f0_hz: 0.125, f1_hz: 10.0, duration_s: 40.0 },
                offset_v: 3.5,
                amplitude_v: 1.5,
            },
        },
    ]
}

/// What a message encodes to, next to what it must encode to (verified against zlib.crc32).
struct Golden {
    body: Vec<u8>,
    frame: Vec<u8>,
    want_body: &'static str,
    want_frame: &'static str,
}

const UPLINK_VECTORS: [(&str, &str); 9] = [
    (
        "00 01 0d 74 75 72 74 6c 65 62 6f 74 20 31 2e 30 90 4e 22 3c c8 e7",
        "01 16 01 0d 74 75 72 74 6c 65 62 6f 74 20 31 2e 30 90 4e 22 3c c8 e7 00",
    ),
    (
        "01 ac 02 c0 8d b7 01 63 14 1d 41 36 8d 27 be 00 00 20 41 00 00 00 00 00 00 c0 40 00 00 00 bf 00 00 e8 40 00 00 00 bf ca 84 b3 60",
        "10 01 ac 02 c0 8d b7 01 63 14 1d 41 36 8d 27 be 01 03 20 41 01 01 01 01 01 03 c0 40 01 01 02 bf 01 03 e8 40 01 01 06 bf ca 84 b3 60 00",
    ),
    ("02 07 01 2d ab 83 c4", "08 02 07 01 2d ab 83 c4 00"),
    (
        "03 52 b8 7e 40 66 66 66 40 00 00 20 41 cd cc dc 40 00 00 20 41 00 00 e0 c0 01 17 55 68 0a e7",
        "0a 03 52 b8 7e 40 66 66 66 40 01 07 20 41 cd cc dc 40 01 03 20 41 01 09 e0 c0 01 17 55 68 0a e7 00",
    ),
    ("04 07 62 61 64 20 43 52 43 5e af a5 b7", "0e 04 07 62 61 64 20 43 52 43 5e af a5 b7 00"),
    // v2
    ("05 01 00 b8 2a 91 e0", "03 05 01 05 b8 2a 91 e0 00"),
    // v3
    ("06 ac 02 0c c1 c0 c0 3d 47 7a ad 3f 13 b0 6c 4d", "11 06 ac 02 0c c1 c0 c0 3d 47 7a ad 3f 13 b0 6c 4d 00"),
    ("07 01 00 00 40 41 66 66 66 41 b3 be 8d 1c", "03 07 01 01 0b 40 41 66 66 66 41 b3 be 8d 1c 00"),
    // v4
    (
        "08 ac 02 01 00 fa 01 00 01 00 00 00 3e 00 f5 70 12 03",
        "05 08 ac 02 01 03 fa 01 02 01 01 01 02 3e 05 f5 70 12 03 00",
    ),
];

const DOWNLINK_VECTORS: [(&str, &str); 9] = [
    ("00 01 69 22 de 36", "01 06 01 69 22 de 36 00"),
    ("01 01 0b ec 5b 4a 70", "08 01 01 0b ec 5b 4a 70 00"),
    ("02 02 00 00 00 20 41 f8 3a 64 d3", "03 02 02 01 01 07 20 41 f8 3a 64 d3 00"),
    ("03 03 01 66 66 66 40 cd cc dc 40 3c 8e 56 31", "10 03 03 01 66 66 66 40 cd cc dc 40 3c 8e 56 31 00"),
    ("04 04 00 ca b4 24 9c", "03 04 04 05 ca b4 24 9c 00"),
    ("05 ac 02 01 3e d9 c9 83", "09 05 ac 02 01 3e d9 c9 83 00"),
    // v2
    ("06 06 02 00 00 20 c0 2b bc c5 5c", "04 06 06 02 01 07 20 c0 2b bc c5 5c 00"),
    // v3
    ("07 07 01 00 00 40 41 66 66 66 41 aa 72 bb bd", "04 07 07 01 01 0b 40 41 66 66 66 41 aa 72 bb bd 00"),
    // v4
    (
        "08 08 00 00 00 00 00 3e 00 00 20 41 00 00 20 42 00 00 60 40 00 00 c0 3f 6e 53 7e 36",
        "03 08 08 01 01 01 01 02 3e 01 03 20 41 01 03 20 42 01 03 60 40 01 07 c0 3f 6e 53 7e 36 00",
    ),
];

fn golden() -> Vec<Golden> {
    assert_eq!(UPLINK_VECTORS.len(), Uplink::VARIANTS as usize, "a golden vector for every Uplink variant");
    assert_eq!(DOWNLINK_VECTORS.len(), Downlink::VARIANTS as usize, "a golden vector for every Downlink variant");
    let ups = uplinks().into_iter().map(|m| (body(&m), frame(&m)));
    let downs = downlinks().into_iter().map(|m| (body(&m), frame(&m)));
    ups.chain(downs)
        .zip(UPLINK_VECTORS.into_iter().chain(DOWNLINK_VECTORS))
        .map(|((body, frame), (want_body, want_frame))| Golden { body, frame, want_body, want_frame })
        .collect()
}

fn body<M: Message>(m: &M) -> Vec<u8> {
    let mut out = [0u8; MAX_BODY_LEN];
    let n = encode_body(m, &mut out).unwrap();
    out[..n].to_vec()
}

#[test]
fn encoding_matches_golden_vectors() {
    for g in golden() {
        assert_eq!(hex(&g.body), g.want_body, "postcard body drifted");
        assert_eq!(hex(&g.frame), g.want_frame, "frame drifted");
    }
}

#[test]
fn golden_frames_decode_to_their_messages() {
    let mut up = Decoder::<Uplink>::new();
    for (m, (_, f)) in uplinks().into_iter().zip(UPLINK_VECTORS) {
        let got: Vec<_> = up.feed(&unhex(f)).collect();
        assert_eq!(got, vec![Ok(m)]);
    }
    let mut down = Decoder::<Downlink>::new();
    for (m, (_, f)) in downlinks().into_iter().zip(DOWNLINK_VECTORS) {
        let got: Vec<_> = down.feed(&unhex(f)).collect();
        assert_eq!(got, vec![Ok(m)]);
    }
}

#[test]
fn every_message_round_trips_through_body_and_frame() {
    for m in uplinks() {
        assert_eq!(decode_body::<Uplink>(&body(&m)), Ok(m.clone()));
    }
    for m in downlinks() {
        assert_eq!(decode_body::<Downlink>(&body(&m)), Ok(m));
    }
}

#[test]
fn keys_encode_as_their_documented_indices() {
    let chars = "0123456789*#ABCD";
    for (index, c) in chars.chars().enumerate() {
        let key = Key::from_char(c).unwrap();
        assert_eq!(key.as_char(), c);
        let b = body(&Downlink::Key { seq: 0, key });
        assert_eq!(b[2] as usize, index, "key {c}");
    }
    for (index, motor) in [Motor::Left, Motor::Right, Motor::Both].into_iter().enumerate() {
        let b = body(&Downlink::SetReference { seq: 0, motor, rad_s: 0.0 });
        assert_eq!(b[2] as usize, index);
    }
}

#[test]
fn the_legacy_example_in_the_readme() {
    let mut out = [0u8; 32];
    let n = protocol::legacy::encode(&[1.0, 2.0, 3.0, 4.0], &mut out).unwrap();
    assert_eq!(hex(&out[..n]), "01 01 03 80 3f 01 01 02 40 01 03 40 40 01 03 80 40 00");
    assert!(include_str!("../../README.md").contains("01 01 03 80 3f 01 01 02 40 01 03 40 40 01 03 80 40 00"));
}

#[test]
fn readme_examples_are_the_golden_vectors() {
    let readme = include_str!("../../README.md");
    for (_, frame) in UPLINK_VECTORS.into_iter().chain(DOWNLINK_VECTORS) {
        // The README wraps the long Sample frame over two lines; compare without whitespace.
        let squash = |s: &str| s.split_whitespace().collect::<String>();
        assert!(squash(readme).contains(&squash(frame)), "README lacks frame {frame}");
    }
}
