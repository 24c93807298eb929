//! The streaming decoder against hostile input: any chunking, garbage, bit flips, truncation.

use proptest::prelude::*;
use protocol::legacy::{self, Layout, LayoutError, LegacyDecoder, LegacyError};
use protocol::{Decoder, Downlink, FrameError, Key, MAX_FRAME_LEN, Motor, Sample, Status, Uplink, encode};

fn frame(m: &Uplink) -> Vec<u8> {
    let mut out = [0u8; MAX_FRAME_LEN];
    let n = encode(m, &mut out).unwrap();
    out[..n].to_vec()
}

fn sample(seq: u32) -> Uplink {
    Uplink::Sample(Sample {
        seq,
        t_us: u64::from(seq) * 10_000,
        speed_rad_s: [seq as f32 * 0.1636, -1.0],
        reference_rad_s: [10.0, -10.0],
        voltage_v: [6.0, -6.0],
        command_v: [80.5, -6.0],
    })
}

#[test]
fn errors_are_typed_and_the_decoder_resynchronises() {
    let good = frame(&sample(1));
    let mut d = Decoder::<Uplink>::new();

    let mut bad_crc = good.clone();
    bad_crc[5] ^= 0x01;
    assert_eq!(d.feed(&bad_crc).collect::<Vec<_>>(), vec![Err(FrameError::BadCrc)]);

    // A COBS code byte pointing past the end of the frame.
    assert_eq!(d.feed(&[0x05, 0x01, 0x02, 0x00]).collect::<Vec<_>>(), vec![Err(FrameError::BadCobs)]);

    let long = vec![0x11u8; 400];
    assert_eq!(d.feed(&long).count(), 0);
    assert_eq!(d.feed(&[0]).collect::<Vec<_>>(), vec![Err(FrameError::TooLong)]);

    // Empty frames (repeated delimiters) are line flushes, not errors.
    assert_eq!(d.feed(&[0, 0, 0]).count(), 0);

    assert_eq!(d.feed(&good).collect::<Vec<_>>(), vec![Ok(sample(1))]);
}

#[test]
fn unknown_variant_is_told_apart_from_corruption_and_carries_seq() {
    // A future command: tag 9, seq 42, then a field — with a correct CRC.
    let payload = [9u8, 42, 7];
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&payload);
    let mut body = payload.to_vec();
    body.extend_from_slice(&crc.to_le_bytes());
    let mut wire = vec![0u8; 16];
    let n = corncobs::encode_buf(&body, &mut wire);
    wire.truncate(n);
    let mut d = Decoder::<Downlink>::new();
    assert_eq!(d.feed(&wire).collect::<Vec<_>>(), vec![Err(FrameError::UnknownVariant { tag: 9, seq: Some(42) })]);

    // A known variant (SetReference) with its float cut off: malformed, seq still readable.
    let payload = [2u8, 5, 0, 0x00, 0x00];
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&payload);
    let mut body = payload.to_vec();
    body.extend_from_slice(&crc.to_le_bytes());
    let mut wire = vec![0u8; 16];
    let n = corncobs::encode_buf(&body, &mut wire);
    wire.truncate(n);
    assert_eq!(d.feed(&wire).collect::<Vec<_>>(), vec![Err(FrameError::Malformed { tag: 2, seq: Some(5) })]);
}

#[test]
fn over_long_strings_are_refused_on_decode() {
    // Log text is at most 64 bytes; hand-build a 65-byte one with a valid CRC.
    let mut payload = vec![4u8, 65];
    payload.extend(std::iter::repeat_n(b'x', 65));
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&payload);
    payload.extend_from_slice(&crc.to_le_bytes());
    assert!(matches!(protocol::frame::decode_body::<Uplink>(&payload), Err(FrameError::Malformed { tag: 4, .. })));
}

#[test]
fn encode_refuses_small_buffers() {
    let mut out = [0u8; 8];
    assert_eq!(encode(&sample(1), &mut out), Err(protocol::EncodeError::BufferTooSmall));
}

#[test]
fn downlink_seq_is_exposed() {
    assert_eq!(Downlink::Hello { protocol: 1 }.seq(), None);
    assert_eq!(Downlink::Key { seq: 9, key: Key::A }.seq(), Some(9));
    assert!(Motor::Both.includes(0) && Motor::Both.includes(1));
    assert!(Motor::Left.includes(0) && !Motor::Left.includes(1));
    assert!(!Motor::Right.includes(0) && Motor::Right.includes(1));
    let _ = Status::Ok;
}

#[derive(Debug, Clone)]
enum Mutation {
    FlipBit { at: usize, bit: u8 },
    Truncate { at: usize },
    Insert { at: usize, bytes: Vec<u8> },
    Delete { at: usize, len: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(at, bit)| Mutation::FlipBit { at, bit }),
        any::<usize>().prop_map(|at| Mutation::Truncate { at }),
        (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..200))
            .prop_map(|(at, bytes)| Mutation::Insert { at, bytes }),
        (any::<usize>(), 1usize..40).prop_map(|(at, len)| Mutation::Delete { at, len }),
    ]
}

fn apply(stream: &mut Vec<u8>, m: &Mutation) {
    if stream.is_empty() {
        return;
    }
    match m {
        Mutation::FlipBit { at, bit } => {
            let i = at % stream.len();
            stream[i] ^= 1 << bit;
        }
        Mutation::Truncate { at } => stream.truncate(at % stream.len()),
        Mutation::Insert { at, bytes } => {
            let i = at % stream.len();
            stream.splice(i..i, bytes.iter().copied());
        }
        Mutation::Delete { at, len } => {
            let i = at % stream.len();
            let end = (i + len).min(stream.len());
            stream.drain(i..end);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Whatever happens to the bytes, the decoder never panics and never yields a message that
    /// was not sent; frames the damage did not touch still come through.
    #[test]
    fn mutated_streams_never_yield_a_message_that_was_not_sent(
        seqs in proptest::collection::vec(any::<u32>(), 1..20),
        mutations in proptest::collection::vec(mutation(), 0..6),
        chunks in proptest::collection::vec(1usize..64, 1..50),
    ) {
        let sent: Vec<Uplink> = seqs.iter().map(|&s| sample(s)).collect();
        let mut stream: Vec<u8> = sent.iter().flat_map(frame).collect();
        let pristine = stream.clone();
        for m in &mutations {
            apply(&mut stream, m);
        }
        let mut d = Decoder::<Uplink>::new();
        let mut got = Vec::new();
        let mut rest = &stream[..];
        for &c in chunks.iter().cycle() {
            if rest.is_empty() { break; }
            let (head, tail) = rest.split_at(c.min(rest.len()));
            got.extend(d.feed(head));
            rest = tail;
        }
        for m in got.iter().flatten() {
            prop_assert!(sent.contains(m), "accepted a message never sent: {m:?}");
        }
        if mutations.is_empty() {
            prop_assert_eq!(stream, pristine);
            let oks: Vec<Uplink> = got.into_iter().map(|r| r.unwrap()).collect();
            prop_assert_eq!(oks, sent);
        }
    }

    #[test]
    fn pure_garbage_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
        let mut d = Decoder::<Downlink>::new();
        for r in d.feed(&bytes) {
            let _ = r;
        }
        let mut l = LegacyDecoder::new(Layout::course());
        for &b in &bytes {
            let _ = l.push(b);
        }
    }

    #[test]
    fn legacy_frames_round_trip(values in proptest::collection::vec(any::<f32>(), 4)) {
        let mut out = [0u8; 32];
        let n = legacy::encode(&values, &mut out).unwrap();
        prop_assert_eq!(n, 18, "course frames are 18 bytes on the wire");
        let mut d = LegacyDecoder::new(Layout::course());
        let mut got = None;
        for &b in &out[..n] {
            if let Some(r) = d.push(b) { got = Some(r.unwrap()); }
        }
        let s = got.unwrap();
        let same = |a: Option<f32>, b: f32| a.map(f32::to_bits) == Some(b.to_bits());
        prop_assert!(same(s.speed_rad_s[0], values[0]) && same(s.speed_rad_s[1], values[1]));
        prop_assert!(same(s.voltage_v[0], values[2]) && same(s.voltage_v[1], values[3]));
        prop_assert_eq!(s.reference_rad_s, [None, None]);
    }
}

#[test]
fn legacy_layouts_parse_and_name_their_errors() {
    let l: Layout = "w1, w2,_,r1,r2,c1,c2,u1,u2".parse().unwrap();
    assert_eq!(l.to_string(), "w1,w2,_,r1,r2,c1,c2,u1,u2");
    assert_eq!(l.body_len(), 36);
    assert_eq!(Layout::course().to_string(), "w1,w2,u1,u2");
    assert_eq!("w1,x2".parse::<Layout>(), Err(LayoutError::UnknownField { index: 1 }));
    assert_eq!("w1,w1".parse::<Layout>(), Err(LayoutError::Duplicate { index: 1 }));
    assert_eq!("".parse::<Layout>(), Err(LayoutError::Empty));
    assert_eq!("_,_,_,_,_,_,_,_,_,_,_,_,_,_,_,_,_".parse::<Layout>(), Err(LayoutError::TooManyFields));

    let mut out = [0u8; 64];
    let n = legacy::encode(&[1.0, 2.0, 3.0], &mut out).unwrap();
    let mut d = LegacyDecoder::new(Layout::course());
    let r = out[..n].iter().find_map(|&b| d.push(b));
    assert_eq!(r, Some(Err(LegacyError::WrongLength { expected: 16, got: 12 })));

    let l: Layout = "_,w2,c1,r1".parse().unwrap();
    let n = legacy::encode(&[9.0, 2.0, 80.0, 10.0], &mut out).unwrap();
    let mut d = LegacyDecoder::new(l);
    let s = out[..n].iter().find_map(|&b| d.push(b)).unwrap().unwrap();
    assert_eq!(s.speed_rad_s, [None, Some(2.0)]);
    assert_eq!(s.command_v, [Some(80.0), None]);
    assert_eq!(s.reference_rad_s, [Some(10.0), None]);
}

/// A student's own floats, named with their units, beside the course's: parsed, written back
/// as given, and carried by index; a NaN stays a NaN (the station counts it as missing).
#[test]
fn user_signals_are_named_with_their_units_and_bad_ones_are_told_why() {
    let l: Layout = "w1,w2,u1,u2,integral1[V],error1[rad/s]".parse().unwrap();
    assert_eq!(l.to_string(), "w1,w2,u1,u2,integral1[V],error1[rad/s]");
    assert_eq!(l.body_len(), 24);
    let names: Vec<(&str, &str)> = l.users().iter().map(|u| (u.name.as_str(), u.unit.as_str())).collect();
    assert_eq!(names, [("integral1", "V"), ("error1", "rad/s")]);
    let mut out = [0u8; 64];
    let n = legacy::encode(&[1.0, 2.0, 3.0, 4.0, 0.25, f32::NAN], &mut out).unwrap();
    let mut d = LegacyDecoder::new(l);
    let s = out[..n].iter().find_map(|&b| d.push(b)).unwrap().unwrap();
    assert_eq!(s.voltage_v, [Some(3.0), Some(4.0)]);
    assert_eq!(s.user[0], Some(0.25));
    assert!(s.user[1].is_some_and(f32::is_nan));
    assert_eq!(s.user[2], None);

    let err = |text: &str| text.parse::<Layout>().unwrap_err();
    assert_eq!(err("w1,integral1"), LayoutError::UnknownField { index: 1 }, "a name needs its unit");
    assert_eq!(err("w1,e[V],e[A]"), LayoutError::Duplicate { index: 2 });
    assert_eq!(err("w1,1st[V]"), LayoutError::BadName { index: 1 });
    assert_eq!(err("w1,a-b[V]"), LayoutError::BadName { index: 1 });
    assert_eq!(err("w1,e[]"), LayoutError::BadUnit { index: 1 });
    assert_eq!(err("w1,e[\u{7}]"), LayoutError::BadUnit { index: 1 });
    assert_eq!(err("w1,e[a unit far too long]"), LayoutError::BadUnit { index: 1 });
    let nine: Vec<String> = (0..9).map(|i| format!("s{i}[V]")).collect();
    assert_eq!(err(&nine.join(",")), LayoutError::TooManyUsers);
    assert!(err("w1,x2").to_string().contains("name[unit]"), "the sentence says how to name one");
}

#[test]
fn feed_each_hands_over_the_exact_body() {
    let m = sample(9);
    let mut body = [0u8; protocol::MAX_BODY_LEN];
    let n = protocol::encode_body(&m, &mut body).unwrap();
    let mut wire = frame(&m);
    wire.extend_from_slice(&[0x05, 0x01, 0x00]);
    let mut d = Decoder::<Uplink>::new();
    let mut got = Vec::new();
    // Split mid-frame to check the body survives chunking.
    let (a, b) = wire.split_at(7);
    d.feed_each(a, |r, raw| got.push((r, raw.to_vec())));
    d.feed_each(b, |r, raw| got.push((r, raw.to_vec())));
    assert_eq!(got.len(), 2);
    assert_eq!(got[0], (Ok(m), body[..n].to_vec()));
    assert_eq!(got[1].0, Err(FrameError::BadCobs));
}
