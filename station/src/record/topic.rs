//! The recording's JSON topics in one table. Each [`Topic`] carries its path, the type its
//! messages are written from (and so its JSON Schema and the schema's name), its Foxglove
//! channel id, the events that make a message on it, and how one reads back. The recorder,
//! the schemas, the reader and the Foxglove server all go through it: a new recorded topic is a
//! variant here and its path in `protocol::contract::names`, and every match on it is
//! exhaustive, so nothing falls back to another topic in silence.

use protocol::contract::names;
use protocol::{Downlink, ExciteSample, LineParams, Uplink};
use serde::Serialize;

use super::schema::{AckJson, HelloJson, LineJson, LogJson, ModeJson, ParamsJson, SampleJson};
use crate::link::{Event, Inbound};
use crate::recorded::StationRecord;

/// A JSON topic of the recording (and of the Foxglove server).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    Hello,
    Sample,
    Ack,
    Params,
    Log,
    /// Protocol v2: which motors run open loop.
    Mode,
    Downlink,
    /// The station's own: what its model predicted for a step (not on the wire).
    Prediction,
    /// Protocol v3: the line follower's tick (line byte, yaw error, yaw command).
    Line,
    /// Protocol v3: the line follower's read-back (following, base speed, K).
    LineParams,
    /// The station's own: a mark the student made (a lap).
    Mark,
    /// The station's own: a motor's frequency response, measured as an excitation ends.
    Frf,
    /// Protocol v4: the robot's excitation generator, each tick it runs.
    Excite,
    /// The station's own: gains judged by the gate before they went to the robot.
    Gate,
}

impl Topic {
    /// Every JSON topic, in the order of their Foxglove channel ids (1, 2, …): append only.
    pub const ALL: [Topic; 14] = [
        Topic::Hello,
        Topic::Sample,
        Topic::Ack,
        Topic::Params,
        Topic::Log,
        Topic::Mode,
        Topic::Downlink,
        Topic::Prediction,
        Topic::Line,
        Topic::LineParams,
        Topic::Mark,
        Topic::Frf,
        Topic::Excite,
        Topic::Gate,
    ];

    /// The topic's path in a recording, e.g. `/uplink/sample`.
    pub const fn path(self) -> &'static str {
        match self {
            Topic::Hello => names::HELLO,
            Topic::Sample => names::SAMPLE,
            Topic::Ack => names::ACK,
            Topic::Params => names::PARAMS,
            Topic::Log => names::LOG,
            Topic::Mode => names::MODE,
            Topic::Downlink => names::DOWNLINK,
            Topic::Prediction => names::PREDICTION,
            Topic::Line => names::LINE,
            Topic::LineParams => names::LINE_PARAMS,
            Topic::Mark => names::MARK,
            Topic::Frf => names::FRF,
            Topic::Excite => names::EXCITE,
            Topic::Gate => names::GATE,
        }
    }

    /// The protocol's name of the message type, e.g. `Sample`.
    pub const fn type_name(self) -> &'static str {
        match self {
            Topic::Hello => "Hello",
            Topic::Sample => "Sample",
            Topic::Ack => "Ack",
            Topic::Params => "Params",
            Topic::Log => "Log",
            Topic::Mode => "Mode",
            Topic::Downlink => "Downlink",
            Topic::Prediction => "Prediction",
            Topic::Line => "Line",
            Topic::LineParams => "LineParams",
            Topic::Mark => "Mark",
            Topic::Frf => "FrequencyResponse",
            Topic::Excite => "Excite",
            Topic::Gate => "Gate",
        }
    }

    /// The schema's name, e.g. `turtlebot.Sample`.
    pub fn schema_name(self) -> String {
        format!("{}{}", names::SCHEMA_PREFIX, self.type_name())
    }

    /// The JSON Schema of the topic's messages, derived from the type they are written from
    /// (`Downlink` externally tagged, as serde writes it) and titled with the schema's name.
    pub fn schema(self) -> String {
        let mut schema = match self {
            Topic::Sample => schemars::schema_for!(SampleJson),
            Topic::Hello => schemars::schema_for!(HelloJson),
            Topic::Ack => schemars::schema_for!(AckJson),
            Topic::Params => schemars::schema_for!(ParamsJson),
            Topic::Log => schemars::schema_for!(LogJson),
            Topic::Mode => schemars::schema_for!(ModeJson),
            Topic::Prediction => schemars::schema_for!(crate::recorded::Prediction),
            Topic::Downlink => schemars::schema_for!(Downlink),
            Topic::Line => schemars::schema_for!(LineJson),
            Topic::LineParams => schemars::schema_for!(LineParams),
            Topic::Mark => schemars::schema_for!(crate::recorded::Mark),
            Topic::Frf => schemars::schema_for!(crate::recorded::MotorFrf),
            Topic::Excite => schemars::schema_for!(ExciteSample),
            Topic::Gate => schemars::schema_for!(crate::recorded::GateRecord),
        };
        schema.insert("title".into(), self.schema_name().into());
        schema.to_value().to_string()
    }

    /// The topic at `path`; `None` for the raw topics and any other.
    pub fn of_path(path: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.path() == path)
    }

    /// The Foxglove server's channel id: 1 + the topic's place in [`Topic::ALL`].
    pub fn channel_id(self) -> u64 {
        Topic::ALL.iter().position(|t| *t == self).map_or(0, |i| i as u64 + 1)
    }

    /// The topic of Foxglove channel `id`.
    pub fn of_channel(id: u64) -> Option<Topic> {
        usize::try_from(id).ok().and_then(|i| i.checked_sub(1)).and_then(|i| Topic::ALL.get(i).copied())
    }

    /// The topic `event` makes a message on; `None` for events that make none.
    pub fn of_event(event: &Inbound) -> Option<Topic> {
        Message::of(event).map(|(topic, _, _)| topic)
    }

    /// The event a recorded message of this topic stands for (logged at `t_ns`), as a live
    /// link would have produced it; `None` when the JSON does not parse.
    pub fn read(self, data: &[u8], t_ns: u64) -> Option<Inbound> {
        let at = |event| Some(Inbound::at(t_ns, event));
        let up = |msg| at(Event::Uplink(msg));
        match self {
            Topic::Sample => {
                let s: SampleJson = serde_json::from_slice(data).ok()?;
                match s.to_sample() {
                    Some(full) => up(Uplink::Sample(full)),
                    None => at(Event::Legacy { seq: s.seq, t_us: s.t_us, sample: Box::new(s.to_legacy()) }),
                }
            }
            Topic::Hello => {
                let h: HelloJson = serde_json::from_slice(data).ok()?;
                let mut name = protocol::FirmwareName::new();
                for c in h.firmware.chars() {
                    if name.push(c).is_err() {
                        break;
                    }
                }
                up(Uplink::Hello { protocol: h.protocol, firmware: name, period_us: h.period_us })
            }
            Topic::Ack => {
                let a: AckJson = serde_json::from_slice(data).ok()?;
                up(Uplink::Ack { seq: a.seq, status: a.status })
            }
            Topic::Params => up(Uplink::Params(serde_json::from_slice::<ParamsJson>(data).ok()?)),
            Topic::Log => {
                let l: LogJson = serde_json::from_slice(data).ok()?;
                let mut text = protocol::LogText::new();
                for c in l.text.chars() {
                    if text.push(c).is_err() {
                        break;
                    }
                }
                up(Uplink::Log { text })
            }
            Topic::Prediction => {
                let p = serde_json::from_slice(data).ok()?;
                at(Event::Recorded(StationRecord::Prediction(Box::new(p))))
            }
            Topic::Mode => up(Uplink::Mode { open_loop: serde_json::from_slice::<ModeJson>(data).ok()?.open_loop }),
            Topic::Downlink => at(Event::Downlink(serde_json::from_slice::<Downlink>(data).ok()?)),
            Topic::Line => up(Uplink::Line(serde_json::from_slice::<LineJson>(data).ok()?.to_sample())),
            Topic::LineParams => up(Uplink::LineParams(serde_json::from_slice(data).ok()?)),
            Topic::Mark => at(Event::Recorded(StationRecord::Mark(serde_json::from_slice(data).ok()?))),
            Topic::Frf => at(Event::Recorded(StationRecord::Frf(Box::new(serde_json::from_slice(data).ok()?)))),
            Topic::Excite => up(Uplink::Excite(serde_json::from_slice(data).ok()?)),
            Topic::Gate => at(Event::Recorded(StationRecord::Gate(Box::new(serde_json::from_slice(data).ok()?)))),
        }
    }
}

/// The JSON message an event makes, before it is written: one place decides the topic, the
/// time and the content, so the topic and the message cannot disagree.
#[derive(Debug, Serialize)]
#[serde(untagged)]
enum Message<'a> {
    Hello(HelloJson),
    Sample(SampleJson),
    Ack(AckJson),
    Params(&'a ParamsJson),
    Log(LogJson),
    Mode(ModeJson),
    Prediction(&'a crate::recorded::Prediction),
    Downlink(&'a Downlink),
    Line(LineJson),
    LineParams(&'a LineParams),
    Mark(&'a crate::recorded::Mark),
    Frf(&'a crate::recorded::MotorFrf),
    Excite(&'a ExciteSample),
    Gate(&'a crate::recorded::GateRecord),
}

impl<'a> Message<'a> {
    /// The topic, log time (ns) and message of `event`; `None` for events that make none.
    fn of(inbound: &'a Inbound) -> Option<(Topic, u64, Message<'a>)> {
        let t = &inbound.host_time_ns;
        Some(match &inbound.event {
            Event::Uplink(msg) => match msg {
                Uplink::Hello { protocol, firmware, period_us } => {
                    let h = HelloJson {
                        protocol: *protocol,
                        firmware: firmware.as_str().to_owned(),
                        period_us: *period_us,
                    };
                    (Topic::Hello, *t, Message::Hello(h))
                }
                Uplink::Sample(s) => (Topic::Sample, *t, Message::Sample(SampleJson::from_sample(s))),
                Uplink::Ack { seq, status } => (Topic::Ack, *t, Message::Ack(AckJson { seq: *seq, status: *status })),
                Uplink::Params(p) => (Topic::Params, *t, Message::Params(p)),
                Uplink::Log { text } => (Topic::Log, *t, Message::Log(LogJson { text: text.as_str().to_owned() })),
                Uplink::Mode { open_loop } => (Topic::Mode, *t, Message::Mode(ModeJson { open_loop: *open_loop })),
                Uplink::Line(l) => (Topic::Line, *t, Message::Line(LineJson::from_sample(l))),
                Uplink::LineParams(p) => (Topic::LineParams, *t, Message::LineParams(p)),
                Uplink::Excite(e) => (Topic::Excite, *t, Message::Excite(e)),
            },
            Event::Recorded(r) => return Message::of_station(r),
            Event::Legacy { seq, t_us, sample } => {
                (Topic::Sample, *t, Message::Sample(SampleJson::from_legacy(*seq, *t_us, sample)))
            }
            Event::Downlink(msg) => (Topic::Downlink, *t, Message::Downlink(msg)),
            _ => return None,
        })
    }
}

impl<'a> Message<'a> {
    /// The topic, log time (ns) and message of a station record; `None` for a metadata record
    /// (the recording's metadata, not a message).
    fn of_station(record: &'a StationRecord) -> Option<(Topic, u64, Message<'a>)> {
        match record {
            StationRecord::Prediction(p) => {
                Some((Topic::Prediction, crate::link::host_time_ns(), Message::Prediction(p)))
            }
            StationRecord::Mark(m) => Some((Topic::Mark, crate::link::host_time_ns(), Message::Mark(m))),
            StationRecord::Frf(f) => Some((Topic::Frf, crate::link::host_time_ns(), Message::Frf(f))),
            StationRecord::Gate(g) => Some((Topic::Gate, crate::link::host_time_ns(), Message::Gate(g))),
            StationRecord::Metadata { .. } => None,
        }
    }
}

/// The JSON message a station record makes, as [`json_message`] for a link event.
pub fn station_message(record: &StationRecord, buf: &mut Vec<u8>) -> Result<Option<(Topic, u64)>, serde_json::Error> {
    buf.clear();
    let Some((topic, t, message)) = Message::of_station(record) else { return Ok(None) };
    serde_json::to_writer(&mut *buf, &message)?;
    Ok(Some((topic, t)))
}

/// The JSON message an event makes on its topic, as the recording writes it and the Foxglove
/// server serves it (one encoding for both): written into `buf`, returning the topic and log
/// time. Events that carry no JSON message give `None`.
pub fn json_message(event: &Inbound, buf: &mut Vec<u8>) -> Result<Option<(Topic, u64)>, serde_json::Error> {
    buf.clear();
    let Some((topic, t, message)) = Message::of(event) else { return Ok(None) };
    serde_json::to_writer(&mut *buf, &message)?;
    Ok(Some((topic, t)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_has_one_path_one_channel_and_its_own_schema() {
        let mut paths: Vec<&str> = Topic::ALL.iter().map(|t| t.path()).collect();
        paths.sort_unstable();
        paths.dedup();
        assert_eq!(paths.len(), Topic::ALL.len(), "one path per topic");
        for t in Topic::ALL {
            assert_eq!(Topic::of_path(t.path()), Some(t));
            assert_eq!(Topic::of_channel(t.channel_id()), Some(t));
            let schema: serde_json::Value = serde_json::from_str(&t.schema()).expect("a JSON schema");
            assert_eq!(schema["title"], t.schema_name());
        }
        assert_eq!(Topic::of_channel(0), None);
        assert_eq!(Topic::of_channel(Topic::ALL.len() as u64 + 1), None);
        assert_eq!(Topic::of_path(names::RAW_UPLINK), None, "raw topics carry no JSON");
        // The channel ids Foxglove layouts were saved with.
        assert_eq!(Topic::Sample.channel_id(), 2);
        assert_eq!(Topic::Prediction.channel_id(), 8);
    }

    #[test]
    fn a_message_reads_back_as_the_event_it_was_written_from() {
        let events = [
            Inbound::at(5, Event::Uplink(Uplink::Ack { seq: 7, status: protocol::Status::Ok })),
            Inbound::at(6, Event::Uplink(Uplink::Mode { open_loop: [true, false] })),
            Inbound::at(9, Event::Downlink(Downlink::Stream { seq: 3, on: true })),
            Inbound::at(
                11,
                Event::Uplink(Uplink::Excite(ExciteSample {
                    seq: 4,
                    active: [true, false],
                    tick: [3, 0],
                    frequency_hz: [Some(0.25), None],
                })),
            ),
        ];
        let mut buf = Vec::new();
        for e in events {
            let (topic, t) = json_message(&e, &mut buf).expect("serialises").expect("a JSON message");
            assert_eq!(Topic::of_event(&e), Some(topic));
            assert_eq!(topic.read(&buf, t).as_ref(), Some(&e), "{topic:?}");
        }
    }
}
