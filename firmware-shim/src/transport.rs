//! Byte transports to the other end: a serial device (or pty), or UDP as through the course's
//! Wi-Fi bridge. One implementation for both ends of the link — the `firmware-shim` host
//! binary (the robot) and the station — which differ only in what a stalled write does.

use std::io::{self, Read, Write};
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use serialport::{SerialPort, TTYPort};

/// Bytes in and out with a read timeout. `read` or `write` returning `Err` means the link is
/// down; [`Transport::reopen`] tries to bring it back.
pub trait Transport: Send {
    /// Waits up to `timeout`; `Ok(0)` when nothing came.
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize>;
    fn write(&mut self, bytes: &[u8]) -> io::Result<()>;
    fn reopen(&mut self) -> io::Result<()>;
    fn describe(&self) -> String;
}

/// What a write does when the other end does not take the bytes in time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnStall {
    /// The robot's way: after 20 ms the bytes are dropped and the control loop goes on, as the
    /// firmware's UART never blocks it; a station that is not listening is no error.
    Drop,
    /// The station's way: a write that cannot finish in 100 ms means the link is down.
    Fail,
}

impl OnStall {
    fn write_timeout(self) -> Duration {
        match self {
            OnStall::Drop => Duration::from_millis(20),
            OnStall::Fail => Duration::from_millis(100),
        }
    }
}

/// A read that found nothing in time (or was interrupted): not an error for a polling loop.
pub fn is_timeout(e: &io::Error) -> bool {
    matches!(e.kind(), io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted)
}

/// A serial device (the ST-LINK's virtual COM port, a USB-serial adapter, a pty).
#[derive(Debug)]
pub struct Serial {
    path: String,
    baud: u32,
    port: Option<TTYPort>,
    on_stall: OnStall,
    /// For a pty made here: the other end, held open so reads never see EIO between clients.
    _keep_slave: Option<TTYPort>,
}

fn open_port(path: &str, baud: u32) -> io::Result<TTYPort> {
    let mut port = serialport::new(path, baud).timeout(Duration::from_millis(10)).open_native()?;
    // Whoever opens the port next (a station reconnecting) must not be locked out by us.
    port.set_exclusive(false)?;
    // What the driver buffered before we opened was sent to nobody: start from what comes
    // now, or a robot that streamed for a minute shows a burst of stale samples and a seq gap
    // that no link lost.
    port.clear(serialport::ClearBuffer::Input)?;
    Ok(port)
}

impl Serial {
    pub fn open(path: &str, baud: u32, on_stall: OnStall) -> io::Result<Self> {
        let port = open_port(path, baud)?;
        Ok(Serial { path: path.to_owned(), baud, port: Some(port), on_stall, _keep_slave: None })
    }

    /// A new pty pair: this end, and the path the other side opens.
    pub fn pty(on_stall: OnStall) -> io::Result<(Self, String)> {
        let (master, slave) = TTYPort::pair().map_err(io::Error::from)?;
        let path = slave.name().ok_or_else(|| io::Error::other("the pty has no path"))?;
        let serial = Serial {
            path: path.clone(),
            baud: protocol::BAUD_RATE,
            port: Some(master),
            on_stall,
            _keep_slave: Some(slave),
        };
        Ok((serial, path))
    }

    fn closed() -> io::Error {
        io::Error::new(io::ErrorKind::NotConnected, "port closed")
    }
}

impl Transport for Serial {
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let port = self.port.as_mut().ok_or_else(Self::closed)?;
        port.set_timeout(timeout.max(Duration::from_micros(100)))?;
        match port.read(buf) {
            // serialport reports a timeout as an error, so 0 bytes means end of file: the
            // other end (pty, USB device) is gone.
            Ok(0) => {
                self.port = None;
                Err(io::Error::new(io::ErrorKind::UnexpectedEof, "the device closed"))
            }
            Ok(n) => Ok(n),
            Err(e) if is_timeout(&e) => Ok(0),
            Err(e) => {
                self.port = None;
                Err(e)
            }
        }
    }

    fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        let port = self.port.as_mut().ok_or_else(Self::closed)?;
        port.set_timeout(self.on_stall.write_timeout())?;
        match port.write_all(bytes) {
            Ok(()) => Ok(()),
            Err(e) if self.on_stall == OnStall::Drop && e.kind() == io::ErrorKind::TimedOut => Ok(()),
            Err(e) => {
                self.port = None;
                Err(e)
            }
        }
    }

    fn reopen(&mut self) -> io::Result<()> {
        self.port = Some(open_port(&self.path, self.baud)?);
        Ok(())
    }

    fn describe(&self) -> String {
        format!("{} at {} baud", self.path, self.baud)
    }
}

/// UDP as through the course's Wi-Fi bridge: listen where told, send to the peer.
#[derive(Debug)]
pub struct Udp {
    socket: UdpSocket,
    listen: SocketAddr,
    peer: SocketAddr,
    on_stall: OnStall,
}

impl Udp {
    pub fn bind(listen: SocketAddr, peer: SocketAddr, on_stall: OnStall) -> io::Result<Self> {
        let socket = UdpSocket::bind(listen)?;
        let listen = socket.local_addr()?;
        Ok(Udp { socket, listen, peer, on_stall })
    }
}

impl Transport for Udp {
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        self.socket.set_read_timeout(Some(timeout.max(Duration::from_micros(100))))?;
        match self.socket.recv_from(buf) {
            Ok((n, _from)) => Ok(n),
            Err(e) if is_timeout(&e) => Ok(0),
            // ICMP errors from earlier sends (the peer not up yet) surface here: not a lost link.
            Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => Ok(0),
            Err(e) => Err(e),
        }
    }

    fn write(&mut self, bytes: &[u8]) -> io::Result<()> {
        match self.socket.send_to(bytes, self.peer) {
            Ok(_) => Ok(()),
            Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => Ok(()),
            Err(_) if self.on_stall == OnStall::Drop => Ok(()),
            Err(e) => Err(e),
        }
    }

    fn reopen(&mut self) -> io::Result<()> {
        Ok(())
    }

    fn describe(&self) -> String {
        format!("UDP {} -> {}", self.listen, self.peer)
    }
}
