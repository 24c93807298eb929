//! What a recording holds: topics, their JSON shapes and JSON Schemas.
//!
//! Field names are the protocol's (serde's) names, so a recording reads the same in Foxglove,
//! PlotJuggler, Python and this station.

use protocol::legacy::LegacySample;
use protocol::{Params, Sample, Status};
use serde::{Deserialize, Serialize};

pub const HELLO: &str = "/uplink/hello";
pub const SAMPLE: &str = "/uplink/sample";
pub const ACK: &str = "/uplink/ack";
pub const PARAMS: &str = "/uplink/params";
pub const LOG: &str = "/uplink/log";
pub const DOWNLINK: &str = "/downlink";
pub const RAW_UPLINK: &str = "/raw/uplink";
pub const RAW_DOWNLINK: &str = "/raw/downlink";

/// A sample as recorded. A course-firmware frame leaves out what its layout does not carry;
/// a pair with only one motor's value has `null` for the other.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampleJson {
    pub seq: u32,
    pub t_us: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_rad_s: Option<[Option<f32>; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_rad_s: Option<[Option<f32>; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub voltage_v: Option<[Option<f32>; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub command_v: Option<[Option<f32>; 2]>,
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
        }
    }

    /// Back to what the station ingests: a full v1 sample when every field is there, else a
    /// legacy sample with the fields it has.
    pub fn to_legacy(&self) -> LegacySample {
        let f = |p: Option<[Option<f32>; 2]>| p.unwrap_or([None, None]);
        LegacySample {
            speed_rad_s: f(self.speed_rad_s),
            reference_rad_s: f(self.reference_rad_s),
            voltage_v: f(self.voltage_v),
            command_v: f(self.command_v),
        }
    }

    pub fn to_sample(&self) -> Option<Sample> {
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

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HelloJson {
    pub protocol: u16,
    pub firmware: String,
    pub period_us: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AckJson {
    pub seq: u16,
    pub status: Status,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogJson {
    pub text: String,
}

pub type ParamsJson = Params;

const PAIR: &str = r#"{"type": "array", "items": {"type": ["number", "null"]}, "minItems": 2, "maxItems": 2}"#;

/// The JSON Schema of each JSON topic.
pub fn schema(topic: &str) -> String {
    let pair = PAIR;
    match topic {
        SAMPLE => format!(
            r#"{{"title": "turtlebot.Sample", "type": "object",
 "description": "One 10 ms control tick. Index 0 of every pair is motor 1 (left).",
 "properties": {{
  "seq": {{"type": "integer", "description": "+1 every control tick; gaps are lost samples"}},
  "t_us": {{"type": "integer", "description": "firmware time since boot, µs"}},
  "speed_rad_s": {pair}, "reference_rad_s": {pair}, "voltage_v": {pair}, "command_v": {pair}}},
 "required": ["seq", "t_us"]}}"#
        ),
        HELLO => r#"{"title": "turtlebot.Hello", "type": "object",
 "properties": {"protocol": {"type": "integer"}, "firmware": {"type": "string"}, "period_us": {"type": "integer"}},
 "required": ["protocol", "firmware", "period_us"]}"#
            .into(),
        ACK => r#"{"title": "turtlebot.Ack", "type": "object",
 "properties": {"seq": {"type": "integer"}, "status": {"enum": ["Ok", "OutOfRange", "Unsupported", "Malformed"]}},
 "required": ["seq", "status"]}"#
            .into(),
        PARAMS => format!(
            r#"{{"title": "turtlebot.Params", "type": "object",
 "properties": {{"kp": {pair}, "ki": {pair}, "reference_rad_s": {pair}, "anti_windup": {{"type": "boolean"}},
  "entry": {{"type": "integer", "description": "the keypad's pending number"}}}},
 "required": ["kp", "ki", "reference_rad_s", "anti_windup", "entry"]}}"#
        ),
        LOG => r#"{"title": "turtlebot.Log", "type": "object", "properties": {"text": {"type": "string"}}, "required": ["text"]}"#
            .into(),
        _ => r#"{"title": "turtlebot.Downlink", "type": "object",
 "description": "What the station sent, externally tagged: {\"Key\": {\"seq\": 1, \"key\": \"Digit1\"}}",
 "minProperties": 1, "maxProperties": 1,
 "properties": {"Hello": {"type": "object"}, "Key": {"type": "object"}, "SetReference": {"type": "object"},
  "SetGains": {"type": "object"}, "Stream": {"type": "object"}, "SetAntiWindup": {"type": "object"}}}"#
            .into(),
    }
}
