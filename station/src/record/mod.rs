//! Recording sessions to MCAP, and reading them back however damaged. No egui in here.
//!
//! Every received message and every sent command goes into its own JSON topic (with a JSON
//! Schema, so Foxglove and PlotJuggler plot it) and, byte for byte, into `/raw/*`. Chunks are
//! zstd-compressed and closed at least once a second, so a killed recorder loses at most the
//! last second.

pub mod export;
pub mod live;
pub mod mat;
pub mod read;
pub mod replay;
pub mod schema;
pub mod topic;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use protocol::frame::encode_body;
use protocol::{MAX_BODY_LEN, PROTOCOL_VERSION, Uplink};

use crate::link::{Event, Inbound, LinkConfig, Source};
use crate::recorded::StationRecord;

/// How often a chunk is closed at the latest: what a kill can lose.
pub const CHUNK_EVERY: Duration = Duration::from_secs(1);

#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("cannot create {path}: {source}")]
    Create { path: PathBuf, source: std::io::Error },
    #[error("cannot open {path}: {source}")]
    Open { path: PathBuf, source: std::io::Error },
    #[error("writing the recording: {0}")]
    Write(#[from] mcap::McapError),
    #[error("encoding a message: {0}")]
    Json(#[from] serde_json::Error),
    #[error("{path} is not an MCAP recording this station can read: {reason}")]
    Unreadable { path: PathBuf, reason: String },
    #[error(transparent)]
    Mat(#[from] mat::MatError),
    /// The recorder thread panicked or vanished: the file may lack its summary and index
    /// (`groundstation recover` makes a clean copy of what it holds).
    #[error("the recorder thread for {path} died before finishing it")]
    RecorderDied { path: PathBuf },
}

pub use topic::{Topic, json_message};

/// What the metadata record says about a session.
pub fn describe_source(config: &LinkConfig) -> String {
    match &config.source {
        Source::Sim { effects, seed, .. } => format!("simulated robot (effects {effects}, seed {seed})"),
        Source::Serial { path, baud } => format!("serial {path} at {baud} baud"),
        Source::Udp { listen, robot } => format!("udp listen {listen}, robot {robot}"),
    }
}

struct Channels {
    ids: BTreeMap<&'static str, u16>,
}

/// Writes one session.
pub struct Recorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    channels: Channels,
    sequence: u32,
    last_chunk: Instant,
    messages: u64,
    firmware_noted: bool,
    /// Reused for every JSON message, so recording does not allocate per message.
    json_buf: Vec<u8>,
}

impl<W: Write + Seek> std::fmt::Debug for Recorder<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder").field("messages", &self.messages).finish_non_exhaustive()
    }
}

impl Recorder<BufWriter<File>> {
    /// Creates `path` (replacing it) for a session from `config`.
    pub fn create(path: &Path, config: &LinkConfig) -> Result<Self, RecordError> {
        Recorder::create_with(path, config, BTreeMap::new())
    }

    /// [`Recorder::create`] with `extra` entries in the session metadata (the pose a
    /// recording started mid-run begins at).
    pub fn create_with(path: &Path, config: &LinkConfig, extra: BTreeMap<String, String>) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Create { path: path.to_owned(), source })?;
        let mut session = session_metadata(config);
        session.extend(extra);
        Recorder::with_metadata(BufWriter::new(file), config.legacy.is_some(), session)
    }
}

/// The session metadata record for a live link.
pub fn session_metadata(config: &LinkConfig) -> BTreeMap<String, String> {
    let mut session = BTreeMap::new();
    session.insert("protocol_version".to_owned(), PROTOCOL_VERSION.to_string());
    session.insert("station_version".to_owned(), env!("CARGO_PKG_VERSION").to_owned());
    session.insert("source".to_owned(), describe_source(config));
    session.insert(
        "layout".to_owned(),
        config.legacy.as_ref().map_or_else(|| "protocol v1".to_owned(), |l| format!("legacy {l}")),
    );
    // The built-in robot's track, so a replay can draw it under the path.
    if let Source::Sim { track: Some(t), .. } = &config.source {
        session.insert(TRACK_NAME_KEY.to_owned(), t.name.clone());
        session.insert(TRACK_KEY.to_owned(), t.to_text());
    }
    session
}

/// The session metadata's keys for the built-in robot's track: its name and its segments.
pub const TRACK_NAME_KEY: &str = "track";
pub const TRACK_KEY: &str = "track_segments";

impl<W: Write + Seek> Recorder<W> {
    pub fn new(w: W, config: &LinkConfig) -> Result<Self, RecordError> {
        Recorder::with_metadata(w, config.legacy.is_some(), session_metadata(config))
    }

    /// A recorder whose session metadata is given (a recovered copy keeps the original's).
    pub fn with_metadata(w: W, legacy: bool, session: BTreeMap<String, String>) -> Result<Self, RecordError> {
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("")
            .library(concat!("groundstation ", env!("CARGO_PKG_VERSION")))
            // Large enough that chunks close on time, not size, at 100 Hz.
            .chunk_size(Some(4 * 1024 * 1024))
            // zstd's fastest level: JSON samples still shrink ~5x, and recording stays far
            // ahead of any link (the 500 k samples/s budget).
            .compression_level(1);
        let mut writer = options.create(w)?;
        let mut ids = BTreeMap::new();
        for topic in Topic::ALL {
            let schema_id = writer.add_schema(&topic.schema_name(), "jsonschema", topic.schema().as_bytes())?;
            ids.insert(topic.path(), writer.add_channel(schema_id, topic.path(), "json", &BTreeMap::new())?);
        }
        for topic in [schema::RAW_UPLINK, schema::RAW_DOWNLINK] {
            let mut meta = BTreeMap::new();
            let what = if legacy && topic == schema::RAW_UPLINK {
                "course frame: the COBS-decoded floats, little-endian"
            } else {
                "protocol v1 body: postcard bytes then their CRC-32 (little-endian)"
            };
            meta.insert("content".to_owned(), what.to_owned());
            ids.insert(topic, writer.add_channel(0, topic, "application/octet-stream", &meta)?);
        }
        writer.write_metadata(&mcap::records::Metadata { name: "groundstation".into(), metadata: session })?;
        // The schemas and channels go out at once, so even a file killed in its first second
        // tells what it holds.
        writer.flush()?;
        Ok(Recorder {
            writer,
            channels: Channels { ids },
            sequence: 0,
            last_chunk: Instant::now(),
            messages: 0,
            firmware_noted: false,
            json_buf: Vec::with_capacity(512),
        })
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Writes a message to one of the recording's topics; an unknown topic is skipped.
    pub fn put(&mut self, topic: &str, log_time: u64, data: &[u8]) -> Result<(), RecordError> {
        let Some(&channel_id) = self.channels.ids.get(topic) else { return Ok(()) };
        self.sequence = self.sequence.wrapping_add(1);
        let header =
            mcap::records::MessageHeader { channel_id, sequence: self.sequence, log_time, publish_time: log_time };
        self.writer.write_to_known_channel(&header, data)?;
        self.messages += 1;
        Ok(())
    }

    /// Records what the station itself adds: a prediction as a message, a metadata record as
    /// the recording's metadata.
    pub fn record_station(&mut self, record: &StationRecord) -> Result<(), RecordError> {
        if let StationRecord::Metadata { name, entries } = record {
            self.writer.write_metadata(&mcap::records::Metadata { name: name.clone(), metadata: entries.clone() })?;
            return self.tick();
        }
        let mut buf = std::mem::take(&mut self.json_buf);
        let written = match topic::station_message(record, &mut buf) {
            Ok(Some((topic, t))) => self.put(topic.path(), t, &buf),
            Ok(None) => Ok(()),
            Err(e) => Err(e.into()),
        };
        self.json_buf = buf;
        written?;
        self.tick()
    }

    /// Records one event of a live link; events that carry no message are skipped.
    pub fn record(&mut self, event: &Inbound) -> Result<(), RecordError> {
        let host_time_ns = event.host_time_ns;
        match &event.event {
            Event::Uplink(Uplink::Hello { protocol, firmware, period_us }) if !self.firmware_noted => {
                self.firmware_noted = true;
                let mut robot = BTreeMap::new();
                robot.insert("firmware".to_owned(), firmware.as_str().to_owned());
                robot.insert("protocol".to_owned(), protocol.to_string());
                robot.insert("period_us".to_owned(), period_us.to_string());
                self.writer.write_metadata(&mcap::records::Metadata { name: "robot".into(), metadata: robot })?;
            }
            // No chunk closes right after a raw body: its decoding follows, and a file cut at a
            // chunk boundary should hold both or neither.
            Event::RawUplink(body) => return self.put(schema::RAW_UPLINK, host_time_ns, body),
            _ => {}
        }
        let mut buf = std::mem::take(&mut self.json_buf);
        let written = match json_message(event, &mut buf) {
            Ok(Some((topic, t))) => self.put(topic.path(), t, &buf),
            Ok(None) => Ok(()),
            Err(e) => Err(e.into()),
        };
        self.json_buf = buf;
        written?;
        if let Event::Downlink(msg) = &event.event {
            let mut body = [0u8; MAX_BODY_LEN];
            if let Ok(n) = encode_body(msg, &mut body) {
                self.put(schema::RAW_DOWNLINK, host_time_ns, &body[..n])?;
            }
        }
        self.tick()
    }

    /// Closes the chunk if it is a second old; call this now and then even when idle.
    pub fn tick(&mut self) -> Result<(), RecordError> {
        if self.last_chunk.elapsed() >= CHUNK_EVERY {
            self.writer.flush()?;
            self.last_chunk = Instant::now();
        }
        Ok(())
    }

    /// Writes the summary and index so indexed readers (PlotJuggler, Python's reader) open the
    /// file. Without this the file is still readable, and recoverable, up to its last chunk.
    pub fn finish(mut self) -> Result<u64, RecordError> {
        self.writer.finish()?;
        Ok(self.messages)
    }

    /// As [`Recorder::finish`], handing back the writer (an in-memory recording's bytes).
    pub fn finish_into(mut self) -> Result<W, RecordError> {
        self.writer.finish()?;
        Ok(self.writer.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::Lifecycle;

    /// The built-in robot's track goes into the session metadata and reads back for a replay;
    /// a recording without one has none.
    #[test]
    fn a_recordings_track_reads_back() {
        let dir = std::env::temp_dir();
        for (name, track) in [("with", crate::line::Track::built_in("circuit-b")), ("without", None)] {
            let path = dir.join(format!("gs-track-{}-{name}.mcap", std::process::id()));
            let source = Source::Sim {
                effects: model::EffectsSpec::lab(),
                seed: 1,
                clock: crate::link::Clock::Stepped,
                demo: false,
                track: track.clone().map(Box::new),
            };
            let mut rec = Recorder::create(&path, &LinkConfig { source, legacy: None }).unwrap();
            rec.record(&Inbound::at(1, Event::Uplink(Uplink::Sample(protocol::Sample::default())))).unwrap();
            rec.finish().unwrap();
            assert_eq!(read::track_of(&path), track, "{name}");
            let _ = std::fs::remove_file(&path);
        }
    }

    /// `info` says what a recording started with (the first read-back of each kind) and how
    /// often each changed after; the keypad's typing alone is not a change.
    #[test]
    fn info_reads_what_was_in_force_at_the_start_and_the_changes() {
        let path = std::env::temp_dir().join(format!("gs-in-force-{}.mcap", std::process::id()));
        let mut rec = Recorder::create(&path, &LinkConfig { source: Source::demo(), legacy: None }).unwrap();
        let params = |kp: f32, entry: i32| protocol::Params {
            kp: [kp, 3.6],
            ki: [10.0, 6.9],
            reference_rad_s: [8.0, 8.0],
            entry,
            anti_windup: true,
        };
        let line = protocol::LineParams { following: false, base_speed_rad_s: 6.0, k: 2.5 };
        let hello = Uplink::Hello { protocol: 4, firmware: "shim 0.1".try_into().unwrap(), period_us: 10_000 };
        let events = [
            hello,
            Uplink::Params(params(3.98, 0)),
            Uplink::Mode { open_loop: [false, false] },
            Uplink::LineParams(line),
            Uplink::Sample(protocol::Sample::default()),
            Uplink::Params(params(3.98, 5)),
            Uplink::Params(params(2.0, 0)),
            Uplink::Mode { open_loop: [true, false] },
            Uplink::Mode { open_loop: [true, false] },
        ];
        for (i, e) in events.into_iter().enumerate() {
            rec.record(&Inbound::at(1 + i as u64 * 10_000_000, Event::Uplink(e))).unwrap();
        }
        rec.finish().unwrap();
        let (info, _) = read::info(&path).unwrap();
        let f = &info.in_force;
        assert_eq!(f.firmware.as_deref(), Some("shim 0.1"));
        assert_eq!(f.protocol, Some(4));
        assert_eq!(f.params, Some(params(3.98, 0)));
        assert_eq!(f.open_loop, Some([false, false]));
        assert_eq!(f.line, Some(line));
        assert_eq!((f.params_changes, f.mode_changes, f.line_changes), (1, 1, 0));
        let json = serde_json::to_value(&info).unwrap();
        assert_eq!(json["in_force"]["params"]["kp"][0].as_f64(), Some(f64::from(3.98f32)));
        let _ = std::fs::remove_file(&path);
    }

    /// Exactly the events with a topic make a JSON message.
    #[test]
    fn the_events_with_a_topic_are_the_ones_with_a_message() {
        let events = [
            Inbound::at(1, Event::Uplink(Uplink::Sample(protocol::Sample::default()))),
            Inbound::at(1, Event::Uplink(Uplink::Mode { open_loop: [false; 2] })),
            Inbound::at(1, Event::Legacy { seq: 0, t_us: 0, sample: Box::default() }),
            Inbound::at(1, Event::Downlink(protocol::Downlink::Hello { protocol: 2 })),
            Inbound::at(1, Event::RawUplink(vec![1, 2])),
            Inbound::at(1, Event::Link(Lifecycle::Connected { description: "x".into() })),
            Inbound::at(1, Event::Link(Lifecycle::NoHello)),
            Inbound::at(1, Event::Link(Lifecycle::ReplayLoaded { note: None })),
        ];
        let mut buf = Vec::new();
        for e in &events {
            let written = json_message(e, &mut buf).unwrap().map(|(t, _)| t);
            assert_eq!(Topic::of_event(e), written, "{e:?}");
        }
        assert_eq!(events.iter().filter(|e| Topic::of_event(e).is_some()).count(), 4);
    }
}
