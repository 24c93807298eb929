//! The live session served over the Foxglove WebSocket protocol (`foxglove.websocket.v1`), so
//! Foxglove and PlotJuggler's Foxglove bridge plot it as it happens: the recording's JSON
//! topics with their JSON Schemas, the same bytes the recording writes.
//!
//! The sockets live on a tokio runtime on the thread `foxglove`. The session hands each
//! message to every subscribed client's bounded queue without waiting: a client that reads too
//! slowly loses messages, counted per client, and the station, the store and the recording lose
//! nothing. Memory stays bounded by the queues and a small socket send buffer.
//!
//! The Foxglove SDK's own server (`foxglove` 0.30) negotiates only `foxglove.sdk.v1`, which
//! PlotJuggler's bridge and older Foxglove clients do not offer, and it drops a slow client's
//! messages without counting them; the protocol's few messages are written here instead, on
//! tokio-tungstenite.
//!
//! A replay is served as its cursor moves ([`paced`]), not as fast as the file loads.

pub mod paced;

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::Mutex;
use std::thread::JoinHandle;

use futures_util::{SinkExt, StreamExt};
use serde::Deserialize;
use serde_json::json;
use tokio::sync::mpsc;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::handshake::server::{ErrorResponse, Request, Response};
use tokio_tungstenite::tungstenite::http::HeaderValue;

use crate::link::Inbound;
use crate::record::topic::station_message;
use crate::record::{Topic, json_message};
use crate::recorded::StationRecord;

/// The subprotocols spoken: the protocol's name, and the SDK's name for the same v1.
const SUBPROTOCOLS: [&str; 2] = ["foxglove.websocket.v1", "foxglove.sdk.v1"];

/// Messages queued per client before its oldest news is dropped: 2.5 s of samples.
pub const CLIENT_QUEUE: usize = 256;

/// The kernel's send buffer per client: about a second of samples.
const SEND_BUFFER_BYTES: usize = 16 * 1024;

#[derive(Debug, thiserror::Error)]
pub enum FoxgloveError {
    #[error("cannot serve Foxglove on {addr}: {source}")]
    Bind { addr: String, source: std::io::Error },
    #[error("cannot start the Foxglove thread: {0}")]
    Thread(std::io::Error),
}

/// One connected client, as the status bar shows it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ClientStats {
    pub peer: SocketAddr,
    /// Messages handed to its queue.
    pub sent: u64,
    /// Messages it was too slow for.
    pub dropped: u64,
    /// Topics it has subscribed to.
    pub subscriptions: usize,
}

struct Client {
    peer: SocketAddr,
    tx: mpsc::Sender<Message>,
    /// Channel id → the client's subscription id.
    subscriptions: HashMap<u64, u32>,
    sent: u64,
    dropped: u64,
}

#[derive(Default)]
struct Shared {
    clients: Mutex<HashMap<u64, Client>>,
    /// Dropped by clients that have since gone.
    dropped_gone: std::sync::atomic::AtomicU64,
}

/// A running server. Dropping it stops it.
pub struct FoxgloveServer {
    addr: SocketAddr,
    shared: Arc<Shared>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<JoinHandle<()>>,
    buf: Vec<u8>,
}

impl std::fmt::Debug for FoxgloveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FoxgloveServer").field("addr", &self.addr).finish_non_exhaustive()
    }
}

impl FoxgloveServer {
    /// Listens on `addr` (only there: a loopback address keeps it on this machine) and serves.
    /// Binding happens here, so a taken port is an error now, not a silent thread.
    pub fn start(addr: &str) -> Result<Self, FoxgloveError> {
        let bind = |source| FoxgloveError::Bind { addr: addr.to_owned(), source };
        let listener = std::net::TcpListener::bind(addr).map_err(bind)?;
        listener.set_nonblocking(true).map_err(bind)?;
        let local = listener.local_addr().map_err(bind)?;
        let shared = Arc::new(Shared::default());
        let (stop_tx, stop_rx) = tokio::sync::oneshot::channel();
        let serve = shared.clone();
        let thread = std::thread::Builder::new()
            .name("foxglove".into())
            .spawn(move || {
                let Ok(rt) = tokio::runtime::Builder::new_current_thread().enable_all().build() else { return };
                rt.block_on(accept_loop(listener, serve, stop_rx));
            })
            .map_err(FoxgloveError::Thread)?;
        Ok(FoxgloveServer { addr: local, shared, stop: Some(stop_tx), thread: Some(thread), buf: Vec::new() })
    }

    /// Where it listens (with the port the system chose, for `:0`).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The clients connected now.
    pub fn clients(&self) -> Vec<ClientStats> {
        let clients = self.shared.clients.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let mut v: Vec<ClientStats> = clients
            .values()
            .map(|c| ClientStats {
                peer: c.peer,
                sent: c.sent,
                dropped: c.dropped,
                subscriptions: c.subscriptions.len(),
            })
            .collect();
        v.sort_by_key(|c| c.peer);
        v
    }

    /// Messages dropped for slow clients, those gone included.
    pub fn dropped_total(&self) -> u64 {
        let clients = self.shared.clients.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let now: u64 = clients.values().map(|c| c.dropped).sum();
        now + self.shared.dropped_gone.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Serves `event` to every client subscribed to its topic, without waiting for any.
    pub fn publish(&mut self, event: &Inbound) {
        self.serve(|buf| json_message(event, buf));
    }

    /// Serves a record the station made (a prediction) as [`publish`](Self::publish) does.
    pub fn publish_station(&mut self, record: &StationRecord) {
        self.serve(|buf| station_message(record, buf));
    }

    /// Encodes a message with `encode` into the buffer and sends it to the subscribers of its
    /// topic, under one lock of the client table; with nobody subscribed to anything, not even
    /// the JSON is made.
    fn serve(&mut self, encode: impl FnOnce(&mut Vec<u8>) -> Result<Option<(Topic, u64)>, serde_json::Error>) {
        let mut clients = self.shared.clients.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if clients.values().all(|c| c.subscriptions.is_empty()) {
            return;
        }
        let Ok(Some((topic, log_time_ns))) = encode(&mut self.buf) else { return };
        let channel = topic.channel_id();
        for c in clients.values_mut() {
            let Some(&sub) = c.subscriptions.get(&channel) else { continue };
            match c.tx.try_send(Message::Binary(message_data(sub, log_time_ns, &self.buf).into())) {
                Ok(()) => c.sent += 1,
                Err(_) => c.dropped += 1,
            }
        }
    }
}

impl Drop for FoxgloveServer {
    fn drop(&mut self) {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The protocol's binary `MessageData`: opcode 1, subscription id, log time (ns), payload.
pub fn message_data(subscription: u32, log_time_ns: u64, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(13 + payload.len());
    out.push(1);
    out.extend_from_slice(&subscription.to_le_bytes());
    out.extend_from_slice(&log_time_ns.to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// `serverInfo` then `advertise`: every JSON topic with its schema, as in the recording.
fn greeting() -> [String; 2] {
    let info = json!({
        "op": "serverInfo",
        "name": concat!("groundstation ", env!("CARGO_PKG_VERSION")),
        "capabilities": [],
        "supportedEncodings": [],
        "metadata": {},
        "sessionId": format!("{}", crate::link::host_time_ns()),
    });
    let channels: Vec<serde_json::Value> = Topic::ALL
        .iter()
        .map(|t| {
            json!({
                "id": t.channel_id(),
                "topic": t.path(),
                "encoding": "json",
                "schemaName": t.schema_name(),
                "schemaEncoding": "jsonschema",
                "schema": t.schema(),
            })
        })
        .collect();
    [info.to_string(), json!({ "op": "advertise", "channels": channels }).to_string()]
}

async fn accept_loop(
    listener: std::net::TcpListener,
    shared: Arc<Shared>,
    mut stop: tokio::sync::oneshot::Receiver<()>,
) {
    let Ok(listener) = tokio::net::TcpListener::from_std(listener) else { return };
    let mut next_id = 0u64;
    loop {
        tokio::select! {
            _ = &mut stop => return,
            got = listener.accept() => {
                let Ok((stream, peer)) = got else { continue };
                let _ = socket2::SockRef::from(&stream).set_send_buffer_size(SEND_BUFFER_BYTES);
                let _ = stream.set_nodelay(true);
                next_id += 1;
                tokio::spawn(serve_client(stream, peer, next_id, shared.clone()));
            }
        }
    }
}

/// Picks the first subprotocol we speak from the client's offer; refuses a client offering none.
#[allow(clippy::result_large_err)] // tungstenite's callback signature
fn negotiate(req: &Request, mut res: Response) -> Result<Response, ErrorResponse> {
    let offered =
        req.headers().get_all("sec-websocket-protocol").iter().flat_map(|h| {
            h.to_str().unwrap_or_default().split(',').map(str::trim).map(str::to_owned).collect::<Vec<_>>()
        });
    let chosen = offered.into_iter().find(|p| SUBPROTOCOLS.contains(&p.as_str()));
    match chosen.and_then(|p| HeaderValue::from_str(&p).ok()) {
        Some(v) => {
            res.headers_mut().insert("sec-websocket-protocol", v);
            Ok(res)
        }
        None => {
            let mut refuse = ErrorResponse::new(Some("offer the foxglove.websocket.v1 subprotocol".into()));
            *refuse.status_mut() = tokio_tungstenite::tungstenite::http::StatusCode::BAD_REQUEST;
            Err(refuse)
        }
    }
}

#[derive(Deserialize)]
#[serde(tag = "op", rename_all = "camelCase")]
enum ClientOp {
    Subscribe {
        subscriptions: Vec<Subscription>,
    },
    Unsubscribe {
        #[serde(rename = "subscriptionIds")]
        subscription_ids: Vec<u32>,
    },
}

#[derive(Deserialize)]
struct Subscription {
    id: u32,
    #[serde(rename = "channelId")]
    channel_id: u64,
}

async fn serve_client(stream: tokio::net::TcpStream, peer: SocketAddr, id: u64, shared: Arc<Shared>) {
    let Ok(ws) = tokio_tungstenite::accept_hdr_async(stream, negotiate).await else { return };
    let (mut sink, mut source) = ws.split();
    for text in greeting() {
        if sink.send(Message::Text(text.into())).await.is_err() {
            return;
        }
    }
    let (tx, mut rx) = mpsc::channel(CLIENT_QUEUE);
    shared
        .clients
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .insert(id, Client { peer, tx, subscriptions: HashMap::new(), sent: 0, dropped: 0 });
    loop {
        tokio::select! {
            out = rx.recv() => match out {
                Some(m) => if sink.send(m).await.is_err() { break },
                None => break,
            },
            inbound = source.next() => match inbound {
                Some(Ok(Message::Text(t))) => handle(&shared, id, &t),
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => break,
                Some(Ok(_)) => {}
            },
        }
    }
    let gone = shared.clients.lock().unwrap_or_else(std::sync::PoisonError::into_inner).remove(&id);
    if let Some(c) = gone {
        shared.dropped_gone.fetch_add(c.dropped, std::sync::atomic::Ordering::Relaxed);
    }
}

/// A client's JSON request: subscriptions change; anything else is ignored, as the protocol
/// allows for capabilities not advertised.
fn handle(shared: &Shared, id: u64, text: &str) {
    let Ok(op) = serde_json::from_str::<ClientOp>(text) else { return };
    let mut clients = shared.clients.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    let Some(c) = clients.get_mut(&id) else { return };
    match op {
        ClientOp::Subscribe { subscriptions } => {
            for s in subscriptions {
                if Topic::of_channel(s.channel_id).is_some() {
                    c.subscriptions.insert(s.channel_id, s.id);
                }
            }
        }
        ClientOp::Unsubscribe { subscription_ids } => c.subscriptions.retain(|_, sub| !subscription_ids.contains(sub)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_data_is_opcode_subscription_time_payload() {
        let m = message_data(7, 0x0102_0304_0506_0708, b"{}");
        assert_eq!(m, [1, 7, 0, 0, 0, 8, 7, 6, 5, 4, 3, 2, 1, b'{', b'}']);
    }

    #[test]
    fn the_advertisement_holds_every_recorded_topic_with_its_schema() {
        let [info, adv] = greeting();
        let info: serde_json::Value = serde_json::from_str(&info).unwrap_or_default();
        assert_eq!(info["op"], "serverInfo");
        let adv: serde_json::Value = serde_json::from_str(&adv).unwrap_or_default();
        let channels = adv["channels"].as_array().cloned().unwrap_or_default();
        assert_eq!(channels.len(), Topic::ALL.len());
        let sample = channels.iter().find(|c| c["topic"] == Topic::Sample.path()).cloned().unwrap_or_default();
        assert_eq!(sample["schemaName"], "turtlebot.Sample");
        assert_eq!(sample["schema"], Topic::Sample.schema());
    }
}
