//! Reading recordings — complete, cut short, or hostile — without ever trusting their sizes.
//!
//! mcap's default readers can abort the process on a corrupted compressed chunk; this reads
//! with the streaming `io::MessageReader` and a record-length limit, stops at the first damage
//! and keeps every complete message before it.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use mcap::sans_io::LinearReaderOptions;

use serde::Serialize;

use super::RecordError;
use super::schema::{self, SampleJson};
use crate::link::Inbound;
use crate::store::Store;

/// No record of ours comes near this: a chunk closes every second at 100 Hz (a few hundred kB).
pub const RECORD_LENGTH_LIMIT: usize = 64 * 1024 * 1024;

/// One message as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct RawMessage {
    pub topic: String,
    pub log_time: u64,
    pub data: Vec<u8>,
}

/// Every message that could be read, in file order.
#[derive(Debug, Clone, Default)]
pub struct Messages {
    pub messages: Vec<RawMessage>,
    /// The file ends with a footer and read cleanly to it.
    pub complete: bool,
    /// What stopped the reading early, if anything.
    pub damage: Option<String>,
    /// For a MATLAB file: what was made of it, and how.
    pub import_note: Option<String>,
    /// For a MATLAB file: the layout its rows were read with, as its code (`w1,w2,r1,r2`).
    pub import_layout: Option<String>,
}

/// The messages of a file one at a time, in file order, stopping at the first damage: a
/// replay streams an hour-long recording without holding it in memory twice.
pub struct MessageStream {
    path: std::path::PathBuf,
    reader: mcap::io::MessageReader<Box<dyn Read + Send>>,
    ends_with_magic: bool,
    any: bool,
    /// What stopped the reading early, once it has.
    pub damage: Option<String>,
    /// For a file that was not an MCAP (a MATLAB file): what was made of it, and how.
    pub import_note: Option<String>,
    /// For a MATLAB file: the layout its rows were read with, as its code.
    pub import_layout: Option<String>,
}

impl std::fmt::Debug for MessageStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MessageStream").field("path", &self.path).finish_non_exhaustive()
    }
}

impl MessageStream {
    /// Opens an MCAP recording, or a MATLAB file as the recording it converts to (its second
    /// pair's layout guessed: see [`MessageStream::open_with`]).
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        MessageStream::open_with(path, None)
    }

    /// As [`MessageStream::open`], with the layout of a MATLAB file's rows given.
    pub fn open_with(path: &Path, mat_layout: Option<&protocol::legacy::Layout>) -> Result<Self, RecordError> {
        let open = |p: &Path| File::open(p).map_err(|source| RecordError::Open { path: p.to_owned(), source });
        let mut file = open(path)?;
        if super::mat::meant_as_mat(path) {
            return MessageStream::from_mat(path, mat_layout);
        }
        if !starts_with_magic(path) {
            return Err(RecordError::Unreadable {
                path: path.to_owned(),
                reason: "it is neither an MCAP recording nor a MATLAB file".into(),
            });
        }
        let ends_with_magic = file_ends_with_magic(&mut file);
        file.seek(SeekFrom::Start(0)).map_err(|source| RecordError::Open { path: path.to_owned(), source })?;
        Ok(MessageStream::over(path, Box::new(BufReader::new(file)), ends_with_magic, None))
    }

    /// A MATLAB file's first run, as the station's recording of it (made in memory). Further
    /// runs in the file are named in the note: `groundstation import` converts each.
    fn from_mat(path: &Path, layout: Option<&protocol::legacy::Layout>) -> Result<Self, RecordError> {
        let runs = super::mat::read_runs(path)?;
        let Some(run) = runs.first() else {
            return Err(RecordError::Unreadable { path: path.to_owned(), reason: "it holds no run".into() });
        };
        let (bytes, mut note) = super::mat::to_mcap(path, run, layout)?;
        if runs.len() > 1 {
            let rest: Vec<&str> = runs[1..].iter().map(|r| r.variable.as_str()).collect();
            note.push_str(&format!(
                "; the file also holds {} (groundstation import converts every run)",
                rest.join(", ")
            ));
        }
        let code = layout.map_or_else(|| super::mat::guess_layout(run).0.to_string(), ToString::to_string);
        let mut stream = MessageStream::over(path, Box::new(std::io::Cursor::new(bytes)), true, Some(note));
        stream.import_layout = Some(code);
        Ok(stream)
    }

    fn over(path: &Path, r: Box<dyn Read + Send>, ends_with_magic: bool, import_note: Option<String>) -> Self {
        let options = LinearReaderOptions::default().with_record_length_limit(RECORD_LENGTH_LIMIT);
        let reader = mcap::io::MessageReader::new_with_options(r, options);
        MessageStream {
            path: path.to_owned(),
            reader,
            ends_with_magic,
            any: false,
            damage: None,
            import_note,
            import_layout: None,
        }
    }

    /// The file ended with a footer and read cleanly to it (meaningful once exhausted).
    pub fn complete(&self) -> bool {
        self.damage.is_none() && self.ends_with_magic
    }

    /// Whether any message has been read yet.
    pub fn any(&self) -> bool {
        self.any
    }
}

impl Iterator for MessageStream {
    type Item = RawMessage;

    fn next(&mut self) -> Option<RawMessage> {
        if self.damage.is_some() {
            return None;
        }
        match self.reader.next()? {
            Ok(m) => {
                self.any = true;
                Some(RawMessage { topic: m.channel.topic.clone(), log_time: m.log_time, data: m.data.into_owned() })
            }
            Err(e) => {
                self.damage = Some(e.to_string());
                None
            }
        }
    }
}

/// Every metadata record of an MCAP recording, by name (`groundstation`: the session, `robot`:
/// its Hello, `experiment`: the plan, `import`: where a MATLAB file came from), read up to the
/// first damage; a later record of the same name replaces an earlier one. Metadata never sits
/// inside a chunk, so the chunks are passed over whole, not decompressed.
pub fn metadata_of(path: &Path) -> Result<BTreeMap<String, BTreeMap<String, String>>, RecordError> {
    let mut file = File::open(path).map_err(|source| RecordError::Open { path: path.to_owned(), source })?;
    let options = LinearReaderOptions::default().with_record_length_limit(RECORD_LENGTH_LIMIT).with_emit_chunks(true);
    let mut reader = mcap::sans_io::LinearReader::new_with_options(options);
    let mut out = BTreeMap::new();
    while let Some(event) = reader.next_event() {
        let Ok(event) = event else { break };
        match event {
            mcap::sans_io::LinearReadEvent::ReadRequest(n) => {
                let read = file
                    .read(reader.insert(n))
                    .map_err(|source| RecordError::Open { path: path.to_owned(), source })?;
                reader.notify_read(read);
            }
            mcap::sans_io::LinearReadEvent::Record { opcode, data } if opcode == mcap::records::op::METADATA => {
                if let Ok(mcap::records::Record::Metadata(m)) = mcap::parse_record(opcode, data) {
                    out.insert(m.name.clone(), m.metadata.clone());
                }
            }
            mcap::sans_io::LinearReadEvent::Record { .. } => {}
        }
    }
    Ok(out)
}

/// The line-following track a recording's session metadata names (a built-in robot's); `None`
/// for a recording without one or one that does not parse.
pub fn track_of(path: &Path) -> Option<model::track::Track> {
    let m = session_metadata_of(path)?;
    model::track::Track::parse(m.get(super::TRACK_NAME_KEY)?, m.get(super::TRACK_KEY)?).ok()
}

/// The course stream's layout a recording was made with (its session metadata's
/// `legacy w1,w2,…`), user signals and all; `None` for protocol v1 or a file without it.
pub fn legacy_layout_of(path: &Path) -> Option<protocol::legacy::Layout> {
    session_metadata_of(path)?.get("layout")?.strip_prefix("legacy ")?.parse().ok()
}

/// The drive mode a recording's session metadata says it was made in; `None` where it does
/// not say (or the file is no recording).
pub fn drive_mode_of(path: &Path) -> Option<crate::recorded::DriveMode> {
    session_metadata_of(path)?.get(crate::recorded::DriveMode::METADATA_KEY)?.parse().ok()
}

/// A file's drive mode: as its recording says, else as its name does (the lab's `…FC…`).
pub fn drive_mode_of_file(path: &Path) -> Option<crate::recorded::DriveMode> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    drive_mode_of(path).or_else(|| crate::recorded::drive_mode_of_name(&name))
}

/// The pose a recording began at, where its session metadata has one (a recording started
/// mid-run; see [`crate::odometry::start_of`]).
pub fn start_pose_of(path: &Path) -> Option<crate::odometry::Pose> {
    crate::odometry::start_of(&session_metadata_of(path)?)
}

/// A recording's session metadata (the `groundstation` record), read from the records before
/// the first chunk or message, where the recorder writes it.
fn session_metadata_of(path: &Path) -> Option<BTreeMap<String, String>> {
    let mut file = File::open(path).ok()?;
    let options = LinearReaderOptions::default().with_record_length_limit(RECORD_LENGTH_LIMIT);
    let mut reader = mcap::sans_io::LinearReader::new_with_options(options);
    while let Some(event) = reader.next_event() {
        match event.ok()? {
            mcap::sans_io::LinearReadEvent::ReadRequest(n) => {
                let read = file.read(reader.insert(n)).ok()?;
                reader.notify_read(read);
            }
            mcap::sans_io::LinearReadEvent::Record { opcode, data } => match mcap::parse_record(opcode, data).ok()? {
                mcap::records::Record::Metadata(m) if m.name == "groundstation" => return Some(m.metadata),
                mcap::records::Record::Message { .. } | mcap::records::Record::Chunk { .. } => return None,
                _ => {}
            },
        }
    }
    None
}

/// Reads every message that is whole, stopping at the first damage.
pub fn read_messages(path: &Path) -> Result<Messages, RecordError> {
    read_messages_with(path, None)
}

/// As [`read_messages`], with the layout of a MATLAB file's rows given.
pub fn read_messages_with(path: &Path, mat_layout: Option<&protocol::legacy::Layout>) -> Result<Messages, RecordError> {
    let mut stream = MessageStream::open_with(path, mat_layout)?;
    let messages: Vec<RawMessage> = stream.by_ref().collect();
    Ok(Messages {
        messages,
        complete: stream.complete(),
        damage: stream.damage,
        import_note: stream.import_note,
        import_layout: stream.import_layout,
    })
}

fn file_ends_with_magic(file: &mut File) -> bool {
    let mut tail = [0u8; 8];
    file.seek(SeekFrom::End(-8)).is_ok() && file.read_exact(&mut tail).is_ok() && tail == mcap::MAGIC
}

/// Whether `path` begins with the MCAP magic.
pub(crate) fn starts_with_magic(path: &Path) -> bool {
    let mut head = [0u8; 8];
    File::open(path).and_then(|mut f| f.read_exact(&mut head)).is_ok() && head == mcap::MAGIC
}

/// A recorded message as the event a live link would have produced: replay and analysis go
/// through the same door as live data. Unknown or unparsable messages give `None`.
pub fn to_inbound(m: &RawMessage) -> Option<Inbound> {
    if let Some(topic) = super::Topic::of_path(&m.topic) {
        return topic.read(&m.data, m.log_time);
    }
    (m.topic == schema::RAW_UPLINK).then(|| Inbound::at(m.log_time, crate::link::Event::RawUplink(m.data.clone())))
}

/// What `groundstation info` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Info {
    pub duration_s: f64,
    pub topics: BTreeMap<String, u64>,
    pub samples: u64,
    pub lost_samples: u64,
    pub complete: bool,
    pub recovered_messages: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damage: Option<String>,
    /// For a MATLAB file: which run and layout were read, and why that layout.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub imported: Option<String>,
    /// For a MATLAB file: the layout its rows were read with, as its code (`w1,w2,u1,u2`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub layout: Option<String>,
    /// The first message's log time, ns since the Unix epoch (an imported file's own clock
    /// starts at 0: `None` there).
    #[serde(skip)]
    pub start_ns: Option<u64>,
    /// What was in force when the recording began: the first of each read-back it holds
    /// (a station's recording opens with them), and how often each changed after.
    pub in_force: InForce,
}

/// The robot's settings a recording starts with, and how many times each changed later.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct InForce {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub firmware: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub protocol: Option<u16>,
    /// Gains, references, anti-windup (the first `Params`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub params: Option<protocol::Params>,
    /// Which motors ran open loop (index 0 = motor 1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub open_loop: Option<[bool; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line: Option<protocol::LineParams>,
    /// Read-backs after the first that differ from the one before: a change made during the run.
    pub params_changes: usize,
    pub mode_changes: usize,
    pub line_changes: usize,
}

/// [`InForce`] as a recording's events are read, with the last read-back of each kind.
#[derive(Debug, Default)]
struct InForceScan {
    out: InForce,
    last_params: Option<protocol::Params>,
    last_mode: Option<[bool; 2]>,
    last_line: Option<protocol::LineParams>,
}

/// The first `v` into `first`; a later one that differs from `last` counts as a change.
fn keep<T: PartialEq + Copy>(first: &mut Option<T>, last: &mut Option<T>, v: T, changes: &mut usize) {
    if first.is_none() {
        *first = Some(v);
    } else if *last != Some(v) {
        *changes += 1;
    }
    *last = Some(v);
}

impl InForceScan {
    /// Takes in one event of the recording, in order.
    fn see(&mut self, event: &crate::link::Event) {
        use protocol::Uplink;
        let crate::link::Event::Uplink(up) = event else { return };
        let o = &mut self.out;
        match up {
            Uplink::Hello { protocol, firmware, .. } if o.firmware.is_none() => {
                o.firmware = Some(firmware.as_str().to_owned());
                o.protocol = Some(*protocol);
            }
            // The keypad's pending entry changes with every key: it is not a setting.
            Uplink::Params(p) => {
                keep(&mut o.params, &mut self.last_params, protocol::Params { entry: 0, ..*p }, &mut o.params_changes)
            }
            Uplink::Mode { open_loop } => keep(&mut o.open_loop, &mut self.last_mode, *open_loop, &mut o.mode_changes),
            Uplink::LineParams(l) => keep(&mut o.line, &mut self.last_line, *l, &mut o.line_changes),
            _ => {}
        }
    }
}

/// Summarises a recording; a damaged one is summarised up to its damage.
pub fn info(path: &Path) -> Result<(Info, Store), RecordError> {
    info_with(path, None)
}

/// As [`info`], with the layout of a MATLAB file's rows given.
pub fn info_with(path: &Path, mat_layout: Option<&protocol::legacy::Layout>) -> Result<(Info, Store), RecordError> {
    let m = read_messages_with(path, mat_layout)?;
    let mut topics: BTreeMap<String, u64> = BTreeMap::new();
    let mut store = Store::new();
    if let Some(layout) = legacy_layout_of(path) {
        store.user.declare(&layout);
    }
    let mut in_force = InForceScan::default();
    for msg in &m.messages {
        *topics.entry(msg.topic.clone()).or_default() += 1;
        if let Some(e) = to_inbound(msg) {
            in_force.see(&e.event);
            store.ingest(e);
        }
    }
    let first = m.messages.iter().map(|x| x.log_time).min().unwrap_or(0);
    let last = m.messages.iter().map(|x| x.log_time).max().unwrap_or(0);
    let info = Info {
        duration_s: (last - first) as f64 * 1e-9,
        samples: topics.get(schema::SAMPLE).copied().unwrap_or(0),
        topics,
        lost_samples: store.lost_samples,
        complete: m.complete,
        recovered_messages: if m.complete { 0 } else { m.messages.len() as u64 },
        damage: m.damage,
        start_ns: (m.import_note.is_none() && !m.messages.is_empty()).then_some(first),
        imported: m.import_note,
        layout: m.import_layout,
        in_force: in_force.out,
    };
    Ok((info, store))
}

/// Writes every readable message of `input` to a clean, indexed `output`; returns how many.
pub fn recover(input: &Path, output: &Path) -> Result<u64, RecordError> {
    let m = read_messages(input)?;
    let legacy = m.messages.iter().any(|x| {
        x.topic == schema::SAMPLE
            && serde_json::from_slice::<SampleJson>(&x.data).is_ok_and(|s| s.to_sample().is_none())
    });
    let mut meta = BTreeMap::new();
    meta.insert("recovered_from".to_owned(), input.display().to_string());
    meta.insert("complete_original".to_owned(), m.complete.to_string());
    let file = File::create(output).map_err(|source| RecordError::Create { path: output.to_owned(), source })?;
    let mut rec = super::Recorder::with_metadata(std::io::BufWriter::new(file), legacy, meta)?;
    for msg in &m.messages {
        rec.put(&msg.topic, msg.log_time, &msg.data)?;
    }
    rec.finish()
}
