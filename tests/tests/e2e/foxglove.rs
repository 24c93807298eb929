//! Live in Foxglove: `groundstation record --foxglove` serves the session over the Foxglove
//! WebSocket protocol. A client here (blocking tungstenite, loopback only) connects with the
//! `foxglove.websocket.v1` subprotocol, reads the advertisement, subscribes to
//! `/uplink/sample` and decodes the samples, which must be the ones the station recorded. A
//! client that never reads loses messages, counted, while the recording loses none.

use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use e2e_tests::binary;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::client::IntoClientRequest;
use tokio_tungstenite::tungstenite::{self, Message, WebSocket};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gs-foxglove-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// `record --sim --foxglove 127.0.0.1:0` for `secs`; returns the process, the address it
/// serves on (read from its stderr) and the rest of its stderr, as a thread collecting it.
fn record(out: &Path, secs: &str) -> (Child, String, std::thread::JoinHandle<String>) {
    let mut child = Command::new(binary("groundstation", "groundstation"))
        .args(["record", "--sim", "--seed", "4", "--foxglove", "127.0.0.1:0", "--duration", secs, "--out"])
        .arg(out)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    err.read_line(&mut line).unwrap();
    let addr = line.trim().strip_prefix("serving Foxglove on ws://").unwrap_or_else(|| panic!("{line}"));
    let addr = addr.split_whitespace().next().unwrap().to_owned();
    let rest = std::thread::spawn(move || {
        let mut s = String::new();
        for l in err.lines().map_while(Result::ok) {
            s.push_str(&l);
            s.push('\n');
        }
        s
    });
    (child, addr, rest)
}

/// Connects as Foxglove does, over `stream`, offering `foxglove.websocket.v1`.
fn connect(addr: &str, stream: TcpStream) -> WebSocket<TcpStream> {
    let mut req = format!("ws://{addr}/").into_client_request().unwrap();
    req.headers_mut().insert("sec-websocket-protocol", "foxglove.websocket.v1".parse().unwrap());
    let (ws, res) = tungstenite::client::client(req, stream).unwrap();
    assert_eq!(res.headers()["sec-websocket-protocol"], "foxglove.websocket.v1");
    ws
}

/// Reads `serverInfo` and `advertise`, and subscribes (subscription 7) to `/uplink/sample`.
/// Returns the sample channel's advertisement.
fn subscribe_samples(ws: &mut WebSocket<TcpStream>) -> Value {
    let mut text = || match ws.read().unwrap() {
        Message::Text(t) => serde_json::from_str::<Value>(&t).unwrap(),
        other => panic!("expected JSON, got {other:?}"),
    };
    let info = text();
    assert_eq!(info["op"], "serverInfo", "{info}");
    let adv = text();
    assert_eq!(adv["op"], "advertise", "{adv}");
    let channel = adv["channels"].as_array().unwrap().iter().find(|c| c["topic"] == "/uplink/sample").unwrap().clone();
    let sub = json!({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": channel["id"]}]});
    ws.send(Message::Text(sub.to_string().into())).unwrap();
    channel
}

/// The next sample's (log time, JSON bytes).
fn next_sample(ws: &mut WebSocket<TcpStream>) -> (u64, Vec<u8>) {
    loop {
        if let Message::Binary(b) = ws.read().unwrap() {
            assert_eq!(b[0], 1, "MessageData opcode");
            assert_eq!(u32::from_le_bytes(b[1..5].try_into().unwrap()), 7, "our subscription id");
            return (u64::from_le_bytes(b[5..13].try_into().unwrap()), b[13..].to_vec());
        }
    }
}

/// The recording's samples: seq → (log time, JSON bytes).
fn recorded(path: &Path) -> std::collections::BTreeMap<u64, (u64, Vec<u8>)> {
    let m = station::record::read::read_messages(path).unwrap();
    m.messages
        .into_iter()
        .filter(|x| x.topic == "/uplink/sample")
        .map(|x| {
            let v: Value = serde_json::from_slice(&x.data).unwrap();
            (v["seq"].as_u64().unwrap(), (x.log_time, x.data))
        })
        .collect()
}

#[test]
fn foxglove_receives_the_samples_the_station_stored() {
    let out = tmp("served.mcap");
    let (mut child, addr, rest) = record(&out, "4");
    let mut ws = connect(&addr, TcpStream::connect(&addr).unwrap());
    let channel = subscribe_samples(&mut ws);
    assert_eq!(channel["encoding"], "json");
    assert_eq!(channel["schemaName"], "turtlebot.Sample");
    assert_eq!(channel["schemaEncoding"], "jsonschema");
    let schema: Value = serde_json::from_str(channel["schema"].as_str().unwrap()).unwrap();
    assert!(schema["properties"]["seq"].is_object(), "{schema}");
    let got: Vec<(u64, Vec<u8>)> = (0..150).map(|_| next_sample(&mut ws)).collect();
    assert!(child.wait().unwrap().success(), "{}", rest.join().unwrap());
    let stored = recorded(&out);
    let seqs: Vec<u64> =
        got.iter().map(|(_, b)| serde_json::from_slice::<Value>(b).unwrap()["seq"].as_u64().unwrap()).collect();
    assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1), "consecutive: {seqs:?}");
    for ((t, bytes), seq) in got.iter().zip(&seqs) {
        let (t_rec, rec) = &stored[seq];
        assert_eq!(bytes, rec, "sample {seq} as served is the sample as stored");
        assert_eq!(t, t_rec, "and at the same log time");
    }
}

/// One client subscribes and never reads (its receive buffer held small); another reads. The
/// stalled one's messages are dropped and counted; the reader misses nothing; the recording
/// has every sample; the station keeps its pace.
#[test]
fn a_client_that_never_reads_loses_messages_counted_and_nothing_else_is_lost() {
    let out = tmp("stalled.mcap");
    let (mut child, addr, rest) = record(&out, "9");
    let stalled = {
        let sock = socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None).unwrap();
        sock.set_recv_buffer_size(4096).unwrap();
        sock.connect(&addr.parse::<std::net::SocketAddr>().unwrap().into()).unwrap();
        let mut ws = connect(&addr, sock.into());
        subscribe_samples(&mut ws);
        ws
    };
    let mut reader = connect(&addr, TcpStream::connect(&addr).unwrap());
    subscribe_samples(&mut reader);
    let start = Instant::now();
    let mut seqs = Vec::new();
    reader.get_ref().set_read_timeout(Some(Duration::from_secs(3))).unwrap();
    while start.elapsed() < Duration::from_secs(7) {
        let (_, b) = next_sample(&mut reader);
        seqs.push(serde_json::from_slice::<Value>(&b).unwrap()["seq"].as_u64().unwrap());
    }
    assert!(child.wait().unwrap().success());
    let said = rest.join().unwrap();
    drop(stalled);
    assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1), "the reading client missed nothing");
    assert!(seqs.len() > 500, "it kept up with the robot: {} samples in 7 s", seqs.len());
    let stored = recorded(&out);
    let (first, last) = (*stored.keys().next().unwrap(), *stored.keys().last().unwrap());
    assert_eq!(stored.len() as u64, last - first + 1, "the recording has every sample");
    assert!(stored.len() > 800, "9 s at 100 Hz: {}", stored.len());
    let drops: Vec<u64> = said
        .lines()
        .filter(|l| l.starts_with("foxglove client"))
        .map(|l| l.split(", ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(drops.len(), 2, "{said}");
    assert!(drops.iter().filter(|d| **d == 0).count() == 1, "the reader lost nothing: {said}");
    assert!(drops.iter().any(|d| *d > 100), "the stalled client's drops are counted: {said}");
}

/// The Foxglove layout shipped in `assets/` plots fields that exist: each path's topic is one
/// the server advertises and its field is in that topic's schema.
#[test]
fn the_shipped_layout_plots_fields_the_server_serves() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/foxglove-layout.json");
    let layout: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut checked = 0;
    for (id, cfg) in layout["configById"].as_object().unwrap() {
        let paths: Vec<String> = match cfg["paths"].as_array() {
            Some(p) => p.iter().map(|p| p["value"].as_str().unwrap().to_owned()).collect(),
            None => vec![cfg["topicPath"].as_str().unwrap().to_owned()],
        };
        for p in paths {
            let (topic, field) = p.split_once('.').map_or((p.as_str(), None), |(t, f)| (t, Some(f)));
            let served = station::record::Topic::of_path(topic);
            assert!(served.is_some(), "{id}: {topic} is not served");
            if let Some(f) = field {
                let name = f.split('[').next().unwrap();
                let schema: Value = serde_json::from_str(&served.unwrap().schema()).unwrap();
                assert!(schema["properties"][name].is_object(), "{id}: {topic} has no field {name}");
            }
            checked += 1;
        }
    }
    assert!(checked >= 9, "{checked} paths");
}

/// The samples that arrive within `quiet` of each other, as seqs (each checked against the
/// recording, byte for byte and at its log time).
fn drain_samples(
    ws: &mut WebSocket<TcpStream>,
    stored: &std::collections::BTreeMap<u64, (u64, Vec<u8>)>,
    quiet: Duration,
) -> Vec<u64> {
    ws.get_ref().set_read_timeout(Some(quiet)).unwrap();
    let mut seqs = Vec::new();
    loop {
        match ws.read() {
            Ok(Message::Binary(b)) => {
                let (t, bytes) = (u64::from_le_bytes(b[5..13].try_into().unwrap()), b[13..].to_vec());
                let seq = serde_json::from_slice::<Value>(&bytes).unwrap()["seq"].as_u64().unwrap();
                assert_eq!(stored[&seq], (t, bytes), "sample {seq} served as recorded");
                seqs.push(seq);
            }
            Ok(_) => {}
            Err(tungstenite::Error::Io(e))
                if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) =>
            {
                return seqs;
            }
            Err(e) => panic!("{e}"),
        }
    }
}

/// A replay goes to Foxglove as its cursor moves, not in one burst as the file loads: the
/// samples the cursor passes, in order; after a jump, the last 2 s before the cursor; after a
/// seek back, from 2 s before the new cursor again.
#[test]
fn a_replay_is_served_as_its_cursor_moves_not_as_it_loads() {
    let out = tmp("replayed.mcap");
    let (mut child, _, rest) = record(&out, "5");
    assert!(child.wait().unwrap().success(), "{}", rest.join().unwrap());
    let stored = recorded(&out);
    let s0 = *stored.keys().next().unwrap();

    let mut session = station::session::Session::new(std::sync::Arc::new(|| {}));
    let addr = session.serve_foxglove("127.0.0.1:0").unwrap().to_string();
    let mut ws = connect(&addr, TcpStream::connect(&addr).unwrap());
    subscribe_samples(&mut ws);
    let deadline = Instant::now() + Duration::from_secs(10);
    while session.foxglove().unwrap().clients().first().is_none_or(|c| c.subscriptions == 0) {
        assert!(Instant::now() < deadline, "the subscription never arrived");
        std::thread::sleep(Duration::from_millis(5));
    }

    session.open_replay(&out, 1.005);
    let deadline = Instant::now() + Duration::from_secs(20);
    while !matches!(session.store().link, station::store::LinkState::Replay { loading: false, .. }) {
        assert!(Instant::now() < deadline, "the replay never finished loading");
        session.wait_and_drain(Duration::from_millis(20), Duration::from_millis(50));
    }
    assert!(session.store().series.len() >= 450, "the whole file is in: {}", session.store().series.len());
    let quiet = Duration::from_millis(300);
    let first = drain_samples(&mut ws, &stored, quiet);
    assert_eq!(first, (s0..=s0 + 100).collect::<Vec<_>>(), "only the first second, not the file");

    let seek = |session: &mut station::session::Session, t_s: f64| {
        session.seek(t_s);
        session.drain(Duration::from_millis(5));
    };
    seek(&mut session, 1.505);
    assert_eq!(drain_samples(&mut ws, &stored, quiet), (s0 + 101..=s0 + 150).collect::<Vec<_>>(), "played on");
    seek(&mut session, 4.005);
    assert_eq!(drain_samples(&mut ws, &stored, quiet), (s0 + 201..=s0 + 400).collect::<Vec<_>>(), "a jump: 2 s");
    seek(&mut session, 0.505);
    assert_eq!(drain_samples(&mut ws, &stored, quiet), (s0..=s0 + 50).collect::<Vec<_>>(), "a seek back");
    assert_eq!(session.foxglove().unwrap().dropped_total(), 0, "nothing dropped on the way");
}
