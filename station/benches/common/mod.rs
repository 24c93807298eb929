//! Synthetic sessions shared by the benches: a 100 Hz sample stream with a setpoint change
//! (sent, acked, read back) every minute, as a real tuning session has.

#![allow(dead_code)] // each bench uses its own part

use protocol::frame::encode_body;
use protocol::{Downlink, MAX_BODY_LEN, Motor, Params, Sample, Status, Uplink};
use station::link::{Event, Inbound};

pub const T0_NS: u64 = 1_700_000_000_000_000_000;

pub fn sample(seq: u32) -> Uplink {
    let x = seq as f32 * 1e-3;
    Uplink::Sample(Sample {
        seq,
        t_us: u64::from(seq) * 10_000,
        speed_rad_s: [x.sin() * 10.0, x.cos() * 10.0],
        reference_rad_s: [10.0, 10.0],
        voltage_v: [x.sin() * 6.0, x.cos() * 6.0],
        command_v: [x.sin() * 8.0, x.cos() * 8.0],
    })
}

pub fn host_time_ns(seq: u32) -> u64 {
    T0_NS + u64::from(seq) * 10_000_000
}

/// The store's view of sample `seq`.
pub fn event(seq: u32) -> Inbound {
    Inbound::at(host_time_ns(seq), Event::Uplink(sample(seq)))
}

fn raw(msg: &Uplink, host_time_ns: u64) -> Inbound {
    let mut body = [0u8; MAX_BODY_LEN];
    let len = encode_body(msg, &mut body).unwrap_or(0);
    Inbound::at(host_time_ns, Event::RawUplink(body[..len].to_vec()))
}

/// What a link emits for `n` samples: each raw body then its decoding, and every 6000
/// samples (a minute) a setpoint write, its ack and the read-back.
pub fn session(n: u32) -> Vec<Inbound> {
    let mut out = Vec::with_capacity(2 * n as usize + 16);
    for seq in 0..n {
        let t = host_time_ns(seq);
        let msg = sample(seq);
        out.push(raw(&msg, t));
        out.push(Inbound::at(t, Event::Uplink(msg)));
        if seq % 6000 == 3000 {
            let k = (seq / 6000) as u16;
            let rad_s = f32::from(k % 12);
            out.push(Inbound::at(t, Event::Downlink(Downlink::SetReference { seq: k, motor: Motor::Both, rad_s })));
            for up in [
                Uplink::Ack { seq: k, status: Status::Ok },
                Uplink::Params(Params {
                    kp: [3.98, 3.6],
                    ki: [10.0, 6.9],
                    reference_rad_s: [rad_s, rad_s],
                    entry: 0,
                    anti_windup: true,
                }),
            ] {
                out.push(raw(&up, t));
                out.push(Inbound::at(t, Event::Uplink(up)));
            }
        }
    }
    out
}
