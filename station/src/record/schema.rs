//! What a recording holds: topics, their JSON shapes and JSON Schemas.
//!
//! Field names are the protocol's (serde's) names, so a recording reads the same in Foxglove,
//! PlotJuggler, Python and this station.

use protocol::legacy::LegacySample;
use protocol::{Params, Sample, Status};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

pub use protocol::contract::names::{
    ACK, DOWNLINK, HELLO, LOG, MODE, PARAMS, PREDICTION, RAW_DOWNLINK, RAW_UPLINK, SAMPLE,
};

/// One 10 ms control tick. Index 0 of every pair is motor 1 (left). A course-firmware frame
/// leaves out what its layout does not carry; a pair with only one motor's value has `null`
/// for the other.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SampleJson {
    /// +1 every control tick; gaps are lost samples.
    pub seq: u32,
    /// Firmware time since boot, µs.
    pub t_us: u64,
    /// Measured wheel speed, rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_rad_s: Option<[Option<f32>; 2]>,
    /// PI setpoint, rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_rad_s: Option<[Option<f32>; 2]>,
    /// Voltage applied to the motor after the ±6 V clamp, V.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub voltage_v: Option<[Option<f32>; 2]>,
    /// PI output before the clamp, V: it runs away from `voltage_v` when the integrator winds up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command_v: Option<[Option<f32>; 2]>,
    /// The course stream's signals of the student's own, in its layout's order (their names
    /// and units are the session metadata's `layout`); `null` where the float was NaN or
    /// infinite.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub user: Option<Vec<Option<f32>>>,
}

fn pair(p: [f32; 2]) -> Option<[Option<f32>; 2]> {
    Some([Some(p[0]), Some(p[1])])
}

fn opt_pair(p: [Option<f32>; 2]) -> Option<[Option<f32>; 2]> {
    (p[0].is_some() || p[1].is_some()).then_some(p)
}

impl SampleJson {
    pub fn from_sample(s: &Sample) -> Self {
        SampleJson {
            seq: s.seq,
            t_us: s.t_us,
            speed_rad_s: pair(s.speed_rad_s),
            reference_rad_s: pair(s.reference_rad_s),
            voltage_v: pair(s.voltage_v),
            command_v: pair(s.command_v),
            user: None,
        }
    }

    pub fn from_legacy(seq: u32, t_us: u64, s: &LegacySample) -> Self {
        SampleJson {
            seq,
            t_us,
            speed_rad_s: opt_pair(s.speed_rad_s),
            reference_rad_s: opt_pair(s.reference_rad_s),
            voltage_v: opt_pair(s.voltage_v),
            command_v: opt_pair(s.command_v),
            user: {
                let n = s.user.iter().rposition(Option::is_some).map_or(0, |i| i + 1);
                (n > 0).then(|| s.user[..n].iter().map(|v| v.filter(|x| x.is_finite())).collect())
            },
        }
    }

    /// Back to what the station ingests: a full v1 sample when every field is there, else a
    /// legacy sample with the fields it has.
    pub fn to_legacy(&self) -> LegacySample {
        let f = |p: Option<[Option<f32>; 2]>| p.unwrap_or([None, None]);
        let mut user = [None; protocol::legacy::MAX_USER];
        for (slot, v) in user.iter_mut().zip(self.user.iter().flatten()) {
            // A missing value read back is the NaN it was sent as, counted again as missing.
            *slot = Some(v.unwrap_or(f32::NAN));
        }
        LegacySample {
            speed_rad_s: f(self.speed_rad_s),
            reference_rad_s: f(self.reference_rad_s),
            voltage_v: f(self.voltage_v),
            command_v: f(self.command_v),
            user,
        }
    }

    pub fn to_sample(&self) -> Option<Sample> {
        // A course stream with signals of its own stays one: a v1 sample has no room for them.
        if self.user.is_some() {
            return None;
        }
        let full = |p: Option<[Option<f32>; 2]>| match p {
            Some([Some(a), Some(b)]) => Some([a, b]),
            _ => None,
        };
        Some(Sample {
            seq: self.seq,
            t_us: self.t_us,
            speed_rad_s: full(self.speed_rad_s)?,
            reference_rad_s: full(self.reference_rad_s)?,
            voltage_v: full(self.voltage_v)?,
            command_v: full(self.command_v)?,
        })
    }
}

/// The robot's answer to `Hello`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct HelloJson {
    pub protocol: u16,
    pub firmware: String,
    pub period_us: u32,
}

/// The robot's answer to a command with this `seq`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct AckJson {
    pub seq: u16,
    pub status: Status,
}

/// Free text from the robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct LogJson {
    pub text: String,
}

pub type ParamsJson = Params;

/// Protocol v3: one tick of the line follower. `yaw_command` is null where it was not
/// recorded: a MATLAB file of the lab's holds the line byte alone (the yaw error follows from
/// the byte, the command needs the K the robot ran).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct LineJson {
    pub seq: u32,
    pub line: u8,
    pub yaw_error: f32,
    pub yaw_command: Option<f32>,
}

impl LineJson {
    pub fn from_sample(l: &protocol::LineSample) -> Self {
        LineJson {
            seq: l.seq,
            line: l.line,
            yaw_error: l.yaw_error,
            yaw_command: l.yaw_command.is_finite().then_some(l.yaw_command),
        }
    }

    /// The tick, NaN for a command not recorded.
    pub fn to_sample(self) -> protocol::LineSample {
        protocol::LineSample {
            seq: self.seq,
            line: self.line,
            yaw_error: self.yaw_error,
            yaw_command: self.yaw_command.unwrap_or(f32::NAN),
        }
    }
}

/// Protocol v2: which motors run open loop (index 0 = motor 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ModeJson {
    pub open_loop: [bool; 2],
}

#[cfg(test)]
mod tests {
    use crate::record::Topic;

    #[test]
    fn schemas_name_the_types_fields_and_variants() {
        let sample: serde_json::Value = serde_json::from_str(&Topic::Sample.schema()).expect("JSON");
        assert_eq!(sample["title"], "turtlebot.Sample");
        assert!(sample["properties"]["speed_rad_s"].is_object());
        assert_eq!(sample["required"], serde_json::json!(["seq", "t_us"]));
        let downlink = Topic::Downlink.schema();
        for variant in ["Hello", "Key", "SetReference", "SetGains", "Stream", "SetAntiWindup"] {
            assert!(downlink.contains(&format!("\"{variant}\"")), "{variant} in {downlink}");
        }
        let ack = Topic::Ack.schema();
        assert!(ack.contains("OutOfRange") && ack.contains("Malformed"), "{ack}");
    }
}
