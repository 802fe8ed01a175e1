//! The byte links to the autopilot (UDP, TCP, serial) and MAVLink 2 framing on them.
//!
//! alight owns its transports rather than using the `mavlink` crate's connections: every read
//! here ends within [`READ_TIMEOUT`], so the reader thread sees its stop flag and the link's
//! silence, and a TCP link that breaks is opened again instead of ending the reader.
//!
//! - `udpin:ADDR:PORT`: listen; answer whoever sent the newest datagram (ArduPilot's and PX4's
//!   SITL send to 14550, a telemetry radio's router likewise).
//! - `udpout:HOST:PORT`: send to HOST:PORT from an ephemeral port; take its answers.
//! - `tcp:HOST:PORT`: connect (ArduPilot SITL's 5760, mavlink-router's TCP server).
//! - `serial:DEVICE:BAUD`: a UART (the flight controller's TELEM port).

use mavlink::common::MavMessage;
use mavlink::peek_reader::PeekReader;
use mavlink::{MavHeader, MavlinkVersion};
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs, UdpSocket};
use std::sync::Mutex;
use std::time::Duration;

/// The longest a read waits before the reader looks at its stop flag again.
pub const READ_TIMEOUT: Duration = Duration::from_millis(100);

/// Where the autopilot is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Endpoint {
    UdpIn(SocketAddr),
    UdpOut(String),
    Tcp(String),
    Serial { device: String, baud: u32 },
}

impl Endpoint {
    /// Parses `udpin:ADDR:PORT`, `udpout:HOST:PORT`, `tcp:HOST:PORT` or `serial:DEVICE:BAUD`.
    pub fn parse(text: &str) -> Result<Endpoint, String> {
        let usage = "must be `udpin:ADDR:PORT`, `udpout:HOST:PORT`, `tcp:HOST:PORT` or \
                     `serial:DEVICE:BAUD`";
        let Some((scheme, rest)) = text.split_once(':') else {
            return Err(format!("{usage}, got {text:?}"));
        };
        let host_port = |rest: &str| -> Result<String, String> {
            match rest.rsplit_once(':') {
                Some((host, port)) if !host.is_empty() && port.parse::<u16>().is_ok() => {
                    Ok(rest.to_string())
                }
                _ => Err(format!(
                    "`{scheme}:` needs HOST:PORT with a port in [0, 65535], got {rest:?}"
                )),
            }
        };
        match scheme {
            "udpin" => rest
                .parse::<SocketAddr>()
                .map(Endpoint::UdpIn)
                .map_err(|_| {
                    format!("`udpin:` needs a local ADDR:PORT such as 0.0.0.0:14550, got {rest:?}")
                }),
            "udpout" => host_port(rest).map(Endpoint::UdpOut),
            "tcp" => host_port(rest).map(Endpoint::Tcp),
            "serial" => match rest.rsplit_once(':') {
                Some((device, baud)) if !device.is_empty() => baud
                    .parse::<u32>()
                    .ok()
                    .filter(|b| (1200..=12_000_000).contains(b))
                    .map(|baud| Endpoint::Serial {
                        device: device.to_string(),
                        baud,
                    })
                    .ok_or_else(|| {
                        format!("`serial:` needs a baud rate in [1200, 12000000], got {baud:?}")
                    }),
                _ => Err(format!(
                    "`serial:` needs DEVICE:BAUD such as /dev/ttyAMA0:921600, got {rest:?}"
                )),
            },
            _ => Err(format!("{usage}, got {text:?}")),
        }
    }
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Endpoint::UdpIn(a) => write!(f, "udpin:{a}"),
            Endpoint::UdpOut(a) => write!(f, "udpout:{a}"),
            Endpoint::Tcp(a) => write!(f, "tcp:{a}"),
            Endpoint::Serial { device, baud } => write!(f, "serial:{device}:{baud}"),
        }
    }
}

fn resolve(address: &str) -> io::Result<SocketAddr> {
    address.to_socket_addrs()?.next().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::NotFound,
            format!("{address} resolves to no address"),
        )
    })
}

/// The sending half, shared by every thread that sends; one sequence counter for the link.
pub struct Sender {
    state: Mutex<SenderState>,
    header: MavHeader,
}

struct SenderState {
    writer: Writer,
    sequence: u8,
}

enum Writer {
    Udp {
        socket: UdpSocket,
        /// `None` until a `udpin` link has heard from its peer.
        peer: std::sync::Arc<Mutex<Option<SocketAddr>>>,
    },
    Stream(Box<dyn Write + Send>),
    /// A broken stream link, until [`Sender::reopen`] opens it again: sends are dropped.
    Down,
}

/// What the reader thread owns.
pub struct Receiver {
    reader: PeekReader<Source>,
}

enum Source {
    Udp {
        socket: UdpSocket,
        datagram: Vec<u8>,
        at: usize,
        len: usize,
        peer: std::sync::Arc<Mutex<Option<SocketAddr>>>,
        /// `udpout`: only the configured peer is answered.
        fixed: bool,
    },
    Stream(Box<dyn Read + Send>),
}

impl Read for Source {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self {
            Source::Udp {
                socket,
                datagram,
                at,
                len,
                peer,
                fixed,
            } => {
                if *at == *len {
                    let (n, from) = match socket.recv_from(datagram) {
                        Ok(r) => r,
                        // An ICMP "port unreachable" for an earlier datagram (the autopilot not
                        // listening yet): UDP has no connection to break, so it is silence.
                        Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => {
                            return Err(io::ErrorKind::TimedOut.into())
                        }
                        Err(e) => return Err(e),
                    };
                    if !*fixed {
                        *peer.lock().unwrap_or_else(|e| e.into_inner()) = Some(from);
                    }
                    *at = 0;
                    *len = n;
                }
                let n = buf.len().min(*len - *at);
                buf[..n].copy_from_slice(&datagram[*at..*at + n]);
                *at += n;
                Ok(n)
            }
            Source::Stream(r) => r.read(buf),
        }
    }
}

/// Opens the link: the sending and the receiving half.
pub fn open(
    endpoint: &Endpoint,
    system_id: u8,
    component_id: u8,
) -> io::Result<(Sender, Receiver)> {
    let (writer, source) = halves(endpoint)?;
    let header = MavHeader {
        system_id,
        component_id,
        sequence: 0,
    };
    Ok((
        Sender {
            state: Mutex::new(SenderState {
                writer,
                sequence: 0,
            }),
            header,
        },
        Receiver {
            reader: PeekReader::new(source),
        },
    ))
}

/// Both halves on one UDP socket: answering whoever sent last (`to` = `None`, udpin) or only
/// `to` (udpout).
fn udp_halves(socket: UdpSocket, to: Option<SocketAddr>) -> io::Result<(Writer, Source)> {
    socket.set_read_timeout(Some(READ_TIMEOUT))?;
    let peer = std::sync::Arc::new(Mutex::new(to));
    let reader = socket.try_clone()?;
    Ok((
        Writer::Udp {
            socket,
            peer: peer.clone(),
        },
        Source::Udp {
            socket: reader,
            datagram: vec![0; 65_536],
            at: 0,
            len: 0,
            peer,
            fixed: to.is_some(),
        },
    ))
}

fn halves(endpoint: &Endpoint) -> io::Result<(Writer, Source)> {
    Ok(match endpoint {
        Endpoint::UdpIn(addr) => udp_halves(UdpSocket::bind(addr)?, None)?,
        Endpoint::UdpOut(address) => {
            let to = resolve(address)?;
            let local: SocketAddr = if to.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" }
                .parse()
                .expect("literal");
            udp_halves(UdpSocket::bind(local)?, Some(to))?
        }
        Endpoint::Tcp(address) => {
            let stream = TcpStream::connect_timeout(&resolve(address)?, Duration::from_secs(3))?;
            stream.set_read_timeout(Some(READ_TIMEOUT))?;
            stream.set_nodelay(true)?;
            (
                Writer::Stream(Box::new(stream.try_clone()?)),
                Source::Stream(Box::new(stream)),
            )
        }
        Endpoint::Serial { device, baud } => {
            let port = serialport::new(device, *baud)
                .timeout(READ_TIMEOUT)
                .open()
                .map_err(|e| io::Error::other(format!("{device}: {e}")))?;
            let reader = port
                .try_clone()
                .map_err(|e| io::Error::other(format!("{device}: {e}")))?;
            (
                Writer::Stream(Box::new(port)),
                Source::Stream(Box::new(reader)),
            )
        }
    })
}

/// Why a receive returned no message.
#[derive(Debug)]
pub enum RecvError {
    /// Nothing within [`READ_TIMEOUT`].
    Timeout,
    /// The link is broken (a closed TCP connection, a vanished serial device).
    Broken(io::Error),
}

impl Receiver {
    /// The next well-formed message of the common dialect. Frames with a bad checksum or of
    /// another dialect are skipped, as are fields this dialect does not know.
    pub fn recv(&mut self) -> Result<(MavHeader, MavMessage), RecvError> {
        loop {
            match mavlink::read_any_msg::<MavMessage, _>(&mut self.reader) {
                Ok(m) => return Ok(m),
                Err(mavlink::error::MessageReadError::Io(e)) => {
                    return Err(match e.kind() {
                        io::ErrorKind::WouldBlock
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::Interrupted => RecvError::Timeout,
                        _ => RecvError::Broken(e),
                    })
                }
                // A frame whose enum or flag values this dialect does not know: skipped.
                Err(mavlink::error::MessageReadError::Parse(_)) => continue,
            }
        }
    }
}

impl Sender {
    /// Frames `message` as MAVLink 2 with alight's ids and the link's next sequence number and
    /// sends it. A `udpin` link that has not heard from its peer yet drops it (Ok(false)).
    pub fn send(&self, message: &MavMessage) -> io::Result<bool> {
        let mut state = self.state.lock().unwrap_or_else(|e| e.into_inner());
        let mut header = self.header;
        header.sequence = state.sequence;
        state.sequence = state.sequence.wrapping_add(1);
        let mut frame = Vec::with_capacity(300);
        mavlink::write_versioned_msg(&mut frame, MavlinkVersion::V2, header, message)
            .map_err(|e| io::Error::other(e.to_string()))?;
        match &mut state.writer {
            Writer::Udp { socket, peer } => {
                let to = *peer.lock().unwrap_or_else(|e| e.into_inner());
                match to {
                    Some(to) => socket.send_to(&frame, to).map(|_| true),
                    None => Ok(false),
                }
            }
            Writer::Stream(w) => w.write_all(&frame).map(|_| true),
            Writer::Down => Ok(false),
        }
    }

    /// After the receiving half found a stream link broken: drops the sending half, so sends
    /// fail quietly instead of into a dead socket.
    pub fn mark_down(&self) {
        self.state.lock().unwrap_or_else(|e| e.into_inner()).writer = Writer::Down;
    }

    /// Opens a broken link again (TCP, serial) and returns its new receiving half; the
    /// sequence numbers carry on.
    pub fn reopen(&self, endpoint: &Endpoint) -> io::Result<Receiver> {
        let (writer, source) = halves(endpoint)?;
        self.state.lock().unwrap_or_else(|e| e.into_inner()).writer = writer;
        Ok(Receiver {
            reader: PeekReader::new(source),
        })
    }
}
