//! The host binary's byte links to the station: a serial device or pty, or UDP.

use std::io::{self, Read, Write};
use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use anyhow::Context;
use serialport::{SerialPort, TTYPort};

/// How long a write may wait for a reader before its bytes are dropped: the firmware's UART
/// does not block the control loop either.
const WRITE_TIMEOUT: Duration = Duration::from_millis(20);
const REOPEN_EVERY: Duration = Duration::from_millis(500);

/// A read that found nothing in time (or was interrupted): not an error for a polling loop.
fn is_timeout(e: &io::Error) -> bool {
    matches!(e.kind(), io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted)
}

pub trait Link {
    /// Waits up to `timeout` for bytes; `Ok(0)` when none came.
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize>;
    /// Sends one frame; a frame that cannot go out now is dropped, as on the robot.
    fn send(&mut self, frame: &[u8]) -> io::Result<()>;
}

/// A serial device, reopened by itself when it vanishes (USB unplugged).
pub struct SerialLink {
    path: String,
    baud: u32,
    port: Option<TTYPort>,
    last_attempt: Instant,
    /// For `--pty`: the slave end, held open so the master never sees EIO between clients.
    _keep_slave: Option<TTYPort>,
}

impl SerialLink {
    pub fn open(path: &str, baud: u32) -> anyhow::Result<Self> {
        let port = open_port(path, baud).with_context(|| format!("opening serial port {path}"))?;
        Ok(SerialLink {
            path: path.to_owned(),
            baud,
            port: Some(port),
            last_attempt: Instant::now(),
            _keep_slave: None,
        })
    }

    /// Creates a pty pair; returns the link (master side) and the path clients open.
    pub fn pty() -> anyhow::Result<(Self, String)> {
        let (master, slave) = TTYPort::pair().context("creating a pty pair")?;
        let path = slave.name().context("the pty has no path")?;
        let link = SerialLink {
            path: path.clone(),
            baud: protocol::BAUD_RATE,
            port: Some(master),
            last_attempt: Instant::now(),
            _keep_slave: Some(slave),
        };
        Ok((link, path))
    }

    fn lost(&mut self, err: &io::Error) {
        eprintln!("firmware-shim: {} lost ({err}); reopening every {:?}", self.path, REOPEN_EVERY);
        self.port = None;
        self.last_attempt = Instant::now();
    }
}

fn open_port(path: &str, baud: u32) -> serialport::Result<TTYPort> {
    let mut port = serialport::new(path, baud).timeout(WRITE_TIMEOUT).open_native()?;
    // A station reopening the port must not be locked out by our own exclusive flag.
    port.set_exclusive(false)?;
    Ok(port)
}

impl Link for SerialLink {
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let Some(port) = self.port.as_mut() else {
            if self.last_attempt.elapsed() >= REOPEN_EVERY {
                self.last_attempt = Instant::now();
                if let Ok(p) = open_port(&self.path, self.baud) {
                    eprintln!("firmware-shim: {} is back", self.path);
                    self.port = Some(p);
                }
            }
            std::thread::sleep(timeout);
            return Ok(0);
        };
        port.set_timeout(timeout.max(Duration::from_micros(100)))?;
        match port.read(buf) {
            Ok(n) => Ok(n),
            Err(e) if is_timeout(&e) => Ok(0),
            Err(e) => {
                self.lost(&e);
                Ok(0)
            }
        }
    }

    fn send(&mut self, frame: &[u8]) -> io::Result<()> {
        let Some(port) = self.port.as_mut() else {
            return Ok(());
        };
        port.set_timeout(WRITE_TIMEOUT)?;
        match port.write_all(frame) {
            Ok(()) => Ok(()),
            // Nobody reading: the bytes are dropped, the loop goes on.
            Err(e) if e.kind() == io::ErrorKind::TimedOut => Ok(()),
            Err(e) => {
                self.lost(&e);
                Ok(())
            }
        }
    }
}

/// The Wi-Fi bridge's UDP: frames from anyone to our port, frames to the station's address.
pub struct UdpLink {
    socket: UdpSocket,
    station: SocketAddr,
}

impl UdpLink {
    pub fn bind(listen: SocketAddr, station: SocketAddr) -> anyhow::Result<Self> {
        let socket = UdpSocket::bind(listen).with_context(|| format!("binding UDP {listen}"))?;
        Ok(UdpLink { socket, station })
    }
}

impl Link for UdpLink {
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        self.socket.set_read_timeout(Some(timeout.max(Duration::from_micros(100))))?;
        match self.socket.recv_from(buf) {
            Ok((n, _from)) => Ok(n),
            Err(e) if is_timeout(&e) => Ok(0),
            // e.g. ICMP "port unreachable" surfacing from an earlier send: not fatal.
            Err(_) => Ok(0),
        }
    }

    fn send(&mut self, frame: &[u8]) -> io::Result<()> {
        // A station that is not listening yet is not an error for a robot.
        let _ = self.socket.send_to(frame, self.station);
        Ok(())
    }
}
