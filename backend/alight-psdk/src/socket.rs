//! The PSDK's socket handler ([`HANDLER`], a `T_DjiSocketHandler` registered with
//! `DjiPlatform_RegSocketHandler`): IPv4 UDP and TCP on libc sockets.
//!
//! With a network link the SDK carries live view over UDP: `DjiLiveview_Init` creates a stream
//! channel (`DjiStreamChannelUdp_Create`) that calls `DjiPlatform_GetSocketHandler()` and uses
//! the result without a null check, so the library dereferences null unless this handler is
//! registered.
//!
//! - Every socket is non-blocking and every call is bounded: it waits in `poll` for at most
//!   [`SOCKET_TIMEOUT`], in slices of [`CANCEL_POLL`], and gives up early once its SDK task is
//!   being destroyed. DJI's Linux sample blocks in `recvfrom` for ever and relies on
//!   `pthread_cancel` acting there; alight's callbacks run with cancellation disabled (see
//!   [`crate::osal`]), so it is this bound that lets `TaskDestroy` join a receive task.
//! - The receives, `TcpAccept` and `TcpConnect` are cancellation points, as `recvfrom`, `recv`,
//!   `accept` and `connect` are in glibc; socket creation, bind, listen, the sends and close
//!   are not (a task is never cancelled half-way through handing a datagram over).
//! - Results: a call that runs out of time returns `DJI_ERROR_SYSTEM_MODULE_CODE_TIMEOUT` with
//!   nothing transferred; bad arguments `..._INVALID_PARAMETER`; failures of the OS
//!   `..._SYSTEM_ERROR` (out of memory or buffers: `..._MEMORY_ALLOC_FAILED`), logged with the
//!   OS's reason ([`SocketError`]).
//! - Sends report the bytes really sent: a TCP send the peer's window cuts short returns its
//!   prefix, so the SDK can send the rest. A TCP receive of 0 bytes means the peer closed.
//! - Received peer addresses: the port is written; `ipAddr` is left as the SDK passed it,
//!   since `dji_platform.h` does not say how large that buffer is and DJI's own Linux port
//!   never writes it (so the library cannot depend on it).
//! - Port 0 in `Bind` asks for an ephemeral port.
//! - UDP sockets ask for a receive buffer of [`UDP_RECEIVE_BUFFER_BYTES`] (H.264 arrives in
//!   bursts of datagrams); the kernel caps the request at `net.core.rmem_max`, and a smaller
//!   result is logged with the sysctl that raises it.

use crate::osal::{cancellation_point, destroying, no_cancel, CANCEL_POLL};
use crate::sys::*;
use std::ffi::{c_char, c_int, c_void, CStr};
use std::io::ErrorKind;
use std::net::{Ipv4Addr, SocketAddrV4};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::time::{Duration, Instant};

/// The longest any socket call waits (for a datagram, a connection, room to send).
pub const SOCKET_TIMEOUT: Duration = Duration::from_secs(1);

/// Receive buffer asked for on UDP sockets (DJI's Linux sample asks for 10 MB).
pub const UDP_RECEIVE_BUFFER_BYTES: usize = 8 * 1024 * 1024;

/// Pending connections a listening socket holds.
const LISTEN_BACKLOG: c_int = 8;

/// The handler table for `DjiPlatform_RegSocketHandler` (the SDK keeps the pointer).
pub static HANDLER: T_DjiSocketHandler = T_DjiSocketHandler {
    Socket: Some(socket_open),
    Close: Some(socket_close),
    Bind: Some(socket_bind),
    UdpSendData: Some(udp_send),
    UdpRecvData: Some(udp_recv),
    TcpListen: Some(tcp_listen),
    TcpAccept: Some(tcp_accept),
    TcpConnect: Some(tcp_connect),
    TcpSendData: Some(tcp_send),
    TcpRecvData: Some(tcp_recv),
};

/// Why a socket call failed.
#[derive(Debug, thiserror::Error)]
pub enum SocketError {
    #[error("{0} is null")]
    NullArgument(&'static str),
    #[error("unknown socket mode {0} (0 is UDP, 1 is TCP)")]
    UnknownMode(E_DjiSocketMode),
    #[error("{call} is not a call for a {mode} socket")]
    WrongMode {
        call: &'static str,
        mode: &'static str,
    },
    #[error("{0:?} is not a dotted IPv4 address")]
    BadAddress(String),
    #[error("port {0} is out of range")]
    BadPort(u32),
    #[error("{call} timed out after {SOCKET_TIMEOUT:?}")]
    TimedOut { call: &'static str },
    #[error("{call} gave up: its SDK task is being destroyed")]
    TaskDestroyed { call: &'static str },
    #[error("{call}: {source}")]
    Os {
        call: &'static str,
        source: std::io::Error,
    },
}

impl SocketError {
    /// The PSDK return code the SDK gets for this error.
    pub fn code(&self) -> T_DjiReturnCode {
        match self {
            SocketError::NullArgument(_)
            | SocketError::UnknownMode(_)
            | SocketError::WrongMode { .. }
            | SocketError::BadAddress(_)
            | SocketError::BadPort(_) => DJI_ERROR_SYSTEM_MODULE_CODE_INVALID_PARAMETER,
            SocketError::TimedOut { .. } | SocketError::TaskDestroyed { .. } => {
                DJI_ERROR_SYSTEM_MODULE_CODE_TIMEOUT
            }
            SocketError::Os { source, .. } => match source.raw_os_error() {
                Some(libc::ENOMEM | libc::ENOBUFS) => {
                    DJI_ERROR_SYSTEM_MODULE_CODE_MEMORY_ALLOC_FAILED
                }
                _ => DJI_ERROR_SYSTEM_MODULE_CODE_SYSTEM_ERROR,
            },
        }
    }

    fn last_os(call: &'static str) -> SocketError {
        SocketError::Os {
            call,
            source: std::io::Error::last_os_error(),
        }
    }
}

/// A socket the SDK holds a handle to.
struct SdkSocket {
    mode: E_DjiSocketMode,
    fd: OwnedFd,
}

fn sockaddr_in(addr: SocketAddrV4) -> libc::sockaddr_in {
    libc::sockaddr_in {
        sin_family: libc::AF_INET as libc::sa_family_t,
        sin_port: addr.port().to_be(),
        sin_addr: libc::in_addr {
            s_addr: u32::from(*addr.ip()).to_be(),
        },
        sin_zero: [0; 8],
    }
}

fn from_sockaddr_in(sa: &libc::sockaddr_in) -> SocketAddrV4 {
    SocketAddrV4::new(
        Ipv4Addr::from(u32::from_be(sa.sin_addr.s_addr)),
        u16::from_be(sa.sin_port),
    )
}

const SOCKADDR_IN_LEN: libc::socklen_t = std::mem::size_of::<libc::sockaddr_in>() as _;

/// An all-zero `sockaddr_in` for the kernel to fill.
fn empty_sockaddr_in() -> libc::sockaddr_in {
    sockaddr_in(SocketAddrV4::new(Ipv4Addr::UNSPECIFIED, 0))
}

/// Waits until `fd` is ready for `events`, until `deadline`, in slices of [`CANCEL_POLL`];
/// gives up early when the calling SDK task is being destroyed.
fn wait_ready(
    fd: RawFd,
    events: libc::c_short,
    deadline: Instant,
    call: &'static str,
) -> Result<(), SocketError> {
    loop {
        if destroying() {
            return Err(SocketError::TaskDestroyed { call });
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(SocketError::TimedOut { call });
        }
        // Rounded up, so a last slice under 1 ms still waits.
        let slice_ms = left.min(CANCEL_POLL).as_micros().div_ceil(1000) as c_int;
        let mut pfd = libc::pollfd {
            fd,
            events,
            revents: 0,
        };
        // SAFETY: one valid pollfd for the duration of the call.
        let rc = unsafe { libc::poll(&mut pfd, 1, slice_ms) };
        if rc > 0 {
            // Ready, or an error/hang-up the next attempt reports.
            return Ok(());
        }
        if rc < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() != ErrorKind::Interrupted {
                return Err(SocketError::Os { call, source: e });
            }
        }
    }
}

/// Runs the non-blocking `attempt` (a syscall returning -1 and `errno` on failure) until it
/// succeeds, waiting for `events` in between, within [`SOCKET_TIMEOUT`].
fn within_timeout(
    fd: RawFd,
    events: libc::c_short,
    call: &'static str,
    mut attempt: impl FnMut() -> isize,
) -> Result<usize, SocketError> {
    let deadline = Instant::now() + SOCKET_TIMEOUT;
    loop {
        let rc = attempt();
        if rc >= 0 {
            return Ok(rc as usize);
        }
        let e = std::io::Error::last_os_error();
        match e.kind() {
            ErrorKind::WouldBlock => wait_ready(fd, events, deadline, call)?,
            ErrorKind::Interrupted => {}
            _ => return Err(SocketError::Os { call, source: e }),
        }
    }
}

impl SdkSocket {
    fn open(mode: E_DjiSocketMode) -> Result<SdkSocket, SocketError> {
        let kind = match mode {
            DJI_SOCKET_MODE_UDP => libc::SOCK_DGRAM,
            DJI_SOCKET_MODE_TCP => libc::SOCK_STREAM,
            other => return Err(SocketError::UnknownMode(other)),
        };
        // SAFETY: socket(2) takes integers only; the descriptor it returns is owned right
        // below.
        let raw = unsafe {
            libc::socket(
                libc::AF_INET,
                kind | libc::SOCK_NONBLOCK | libc::SOCK_CLOEXEC,
                0,
            )
        };
        if raw < 0 {
            return Err(SocketError::last_os("socket"));
        }
        let socket = SdkSocket {
            mode,
            // SAFETY: `raw` is a fresh descriptor nothing else owns.
            fd: unsafe { OwnedFd::from_raw_fd(raw) },
        };
        match mode {
            DJI_SOCKET_MODE_UDP => socket.ask_for_receive_buffer(),
            // A restarted service can listen on its port again at once (TIME_WAIT).
            _ => socket.set_int_option(libc::SO_REUSEADDR, 1, "setsockopt(SO_REUSEADDR)")?,
        }
        Ok(socket)
    }

    fn raw(&self) -> RawFd {
        self.fd.as_raw_fd()
    }

    fn mode_name(&self) -> &'static str {
        if self.mode == DJI_SOCKET_MODE_UDP {
            "UDP"
        } else {
            "TCP"
        }
    }

    fn expect_mode(&self, mode: E_DjiSocketMode, call: &'static str) -> Result<(), SocketError> {
        if self.mode == mode {
            Ok(())
        } else {
            Err(SocketError::WrongMode {
                call,
                mode: self.mode_name(),
            })
        }
    }

    fn set_int_option(
        &self,
        name: c_int,
        value: c_int,
        call: &'static str,
    ) -> Result<(), SocketError> {
        // SAFETY: `value` is a c_int and its size is passed with it.
        let rc = unsafe {
            libc::setsockopt(
                self.raw(),
                libc::SOL_SOCKET,
                name,
                (&value as *const c_int).cast(),
                std::mem::size_of::<c_int>() as libc::socklen_t,
            )
        };
        if rc < 0 {
            return Err(SocketError::last_os(call));
        }
        Ok(())
    }

    fn int_option(&self, name: c_int, call: &'static str) -> Result<c_int, SocketError> {
        let mut value: c_int = 0;
        let mut len = std::mem::size_of::<c_int>() as libc::socklen_t;
        // SAFETY: `value` and `len` are valid out-pointers of the sizes given.
        let rc = unsafe {
            libc::getsockopt(
                self.raw(),
                libc::SOL_SOCKET,
                name,
                (&mut value as *mut c_int).cast(),
                &mut len,
            )
        };
        if rc < 0 {
            return Err(SocketError::last_os(call));
        }
        Ok(value)
    }

    /// Asks for [`UDP_RECEIVE_BUFFER_BYTES`]; a smaller grant is logged, not an error.
    fn ask_for_receive_buffer(&self) {
        let wanted = UDP_RECEIVE_BUFFER_BYTES as c_int;
        let granted = self
            .set_int_option(libc::SO_RCVBUF, wanted, "setsockopt(SO_RCVBUF)")
            .and_then(|()| self.int_option(libc::SO_RCVBUF, "getsockopt(SO_RCVBUF)"));
        match granted {
            // Linux reports twice the usable size it granted.
            Ok(doubled) if doubled / 2 >= wanted => {}
            Ok(doubled) => tracing::warn!(
                wanted,
                granted = doubled / 2,
                "UDP receive buffer capped by the kernel; live view may drop datagrams in \
                 bursts (raise it with `sysctl -w net.core.rmem_max={wanted}`)"
            ),
            Err(e) => tracing::warn!(error = %e, "cannot size the UDP receive buffer"),
        }
    }

    fn local_addr(&self) -> Result<SocketAddrV4, SocketError> {
        let mut sa = empty_sockaddr_in();
        let mut len = SOCKADDR_IN_LEN;
        // SAFETY: `sa` and `len` describe a writable sockaddr_in.
        let rc = unsafe {
            libc::getsockname(
                self.raw(),
                (&mut sa as *mut libc::sockaddr_in).cast(),
                &mut len,
            )
        };
        if rc < 0 {
            return Err(SocketError::last_os("getsockname"));
        }
        Ok(from_sockaddr_in(&sa))
    }

    fn bind(&self, addr: SocketAddrV4) -> Result<(), SocketError> {
        let sa = sockaddr_in(addr);
        // SAFETY: `sa` is a valid sockaddr_in of the length given.
        let rc = unsafe {
            libc::bind(
                self.raw(),
                (&sa as *const libc::sockaddr_in).cast(),
                SOCKADDR_IN_LEN,
            )
        };
        if rc < 0 {
            return Err(SocketError::last_os("bind"));
        }
        let bound = self.local_addr()?;
        tracing::debug!(%bound, mode = self.mode_name(), "PSDK socket bound");
        Ok(())
    }

    fn udp_send(&self, to: SocketAddrV4, data: &[u8]) -> Result<usize, SocketError> {
        self.expect_mode(DJI_SOCKET_MODE_UDP, "UdpSendData")?;
        let sa = sockaddr_in(to);
        within_timeout(self.raw(), libc::POLLOUT, "sendto", || {
            // SAFETY: `data` and `sa` are valid for the lengths given.
            unsafe {
                libc::sendto(
                    self.raw(),
                    data.as_ptr().cast(),
                    data.len(),
                    libc::MSG_NOSIGNAL,
                    (&sa as *const libc::sockaddr_in).cast(),
                    SOCKADDR_IN_LEN,
                )
            }
        })
    }

    fn udp_recv(&self, buf: &mut [u8]) -> Result<(usize, SocketAddrV4), SocketError> {
        self.expect_mode(DJI_SOCKET_MODE_UDP, "UdpRecvData")?;
        let mut sa = empty_sockaddr_in();
        let n = within_timeout(self.raw(), libc::POLLIN, "recvfrom", || {
            let mut len = SOCKADDR_IN_LEN;
            // SAFETY: `buf`, `sa` and `len` are valid and writable for the lengths given.
            unsafe {
                libc::recvfrom(
                    self.raw(),
                    buf.as_mut_ptr().cast(),
                    buf.len(),
                    0,
                    (&mut sa as *mut libc::sockaddr_in).cast(),
                    &mut len,
                )
            }
        })?;
        Ok((n, from_sockaddr_in(&sa)))
    }

    fn listen(&self) -> Result<(), SocketError> {
        self.expect_mode(DJI_SOCKET_MODE_TCP, "TcpListen")?;
        // SAFETY: a plain listen(2) on our descriptor.
        if unsafe { libc::listen(self.raw(), LISTEN_BACKLOG) } < 0 {
            return Err(SocketError::last_os("listen"));
        }
        Ok(())
    }

    fn accept(&self) -> Result<(SdkSocket, SocketAddrV4), SocketError> {
        self.expect_mode(DJI_SOCKET_MODE_TCP, "TcpAccept")?;
        let mut sa = empty_sockaddr_in();
        let raw = within_timeout(self.raw(), libc::POLLIN, "accept", || {
            let mut len = SOCKADDR_IN_LEN;
            // SAFETY: `sa` and `len` describe a writable sockaddr_in.
            unsafe {
                libc::accept4(
                    self.raw(),
                    (&mut sa as *mut libc::sockaddr_in).cast(),
                    &mut len,
                    libc::SOCK_NONBLOCK | libc::SOCK_CLOEXEC,
                ) as isize
            }
        })?;
        // SAFETY: accept4 returned a fresh descriptor nothing else owns.
        let fd = unsafe { OwnedFd::from_raw_fd(raw as RawFd) };
        let peer = from_sockaddr_in(&sa);
        Ok((
            SdkSocket {
                mode: DJI_SOCKET_MODE_TCP,
                fd,
            },
            peer,
        ))
    }

    fn connect(&self, to: SocketAddrV4) -> Result<(), SocketError> {
        self.expect_mode(DJI_SOCKET_MODE_TCP, "TcpConnect")?;
        let sa = sockaddr_in(to);
        // SAFETY: `sa` is a valid sockaddr_in of the length given.
        let rc = unsafe {
            libc::connect(
                self.raw(),
                (&sa as *const libc::sockaddr_in).cast(),
                SOCKADDR_IN_LEN,
            )
        };
        if rc == 0 {
            return Ok(());
        }
        let e = std::io::Error::last_os_error();
        match e.raw_os_error() {
            Some(libc::EISCONN) => return Ok(()),
            // In progress (also from an earlier call that timed out): wait for the outcome.
            Some(libc::EINPROGRESS | libc::EALREADY | libc::EINTR) => {}
            _ => {
                return Err(SocketError::Os {
                    call: "connect",
                    source: e,
                })
            }
        }
        wait_ready(
            self.raw(),
            libc::POLLOUT,
            Instant::now() + SOCKET_TIMEOUT,
            "connect",
        )?;
        match self.int_option(libc::SO_ERROR, "getsockopt(SO_ERROR)")? {
            0 => Ok(()),
            errno => Err(SocketError::Os {
                call: "connect",
                source: std::io::Error::from_raw_os_error(errno),
            }),
        }
    }

    /// Sends what the connection takes of `data` within [`SOCKET_TIMEOUT`]: all of it, or the
    /// prefix sent before it stalled. `Err` only when nothing was sent.
    fn tcp_send(&self, data: &[u8]) -> Result<usize, SocketError> {
        self.expect_mode(DJI_SOCKET_MODE_TCP, "TcpSendData")?;
        let deadline = Instant::now() + SOCKET_TIMEOUT;
        let mut sent = 0;
        while sent < data.len() {
            let rest = &data[sent..];
            // SAFETY: `rest` is valid for its length.
            let rc = unsafe {
                libc::send(
                    self.raw(),
                    rest.as_ptr().cast(),
                    rest.len(),
                    libc::MSG_NOSIGNAL,
                )
            };
            if rc >= 0 {
                sent += rc as usize;
                continue;
            }
            let e = std::io::Error::last_os_error();
            let stalled = match e.kind() {
                ErrorKind::Interrupted => continue,
                ErrorKind::WouldBlock => {
                    match wait_ready(self.raw(), libc::POLLOUT, deadline, "send") {
                        Ok(()) => continue,
                        Err(e) => e,
                    }
                }
                _ => SocketError::Os {
                    call: "send",
                    source: e,
                },
            };
            if sent == 0 {
                return Err(stalled);
            }
            tracing::debug!(sent, len = data.len(), reason = %stalled, "PSDK TCP send partial");
            break;
        }
        Ok(sent)
    }

    fn tcp_recv(&self, buf: &mut [u8]) -> Result<usize, SocketError> {
        self.expect_mode(DJI_SOCKET_MODE_TCP, "TcpRecvData")?;
        within_timeout(self.raw(), libc::POLLIN, "recv", || {
            // SAFETY: `buf` is writable for its length.
            unsafe { libc::recv(self.raw(), buf.as_mut_ptr().cast(), buf.len(), 0) }
        })
    }
}

/// # Safety
/// `handle` is null or a live handle made by [`socket_open`] or [`tcp_accept`].
unsafe fn socket_ref<'a>(handle: T_DjiSocketHandle) -> Result<&'a SdkSocket, SocketError> {
    // SAFETY: per the function contract.
    unsafe { handle.cast::<SdkSocket>().as_ref() }.ok_or(SocketError::NullArgument("socket handle"))
}

/// # Safety
/// `addr` is null or a NUL-terminated string.
unsafe fn parse_addr(addr: *const c_char, port: u32) -> Result<SocketAddrV4, SocketError> {
    if addr.is_null() {
        return Err(SocketError::NullArgument("ipAddr"));
    }
    // SAFETY: per the function contract.
    let text = unsafe { CStr::from_ptr(addr) }.to_string_lossy();
    let ip: Ipv4Addr = text
        .parse()
        .map_err(|_| SocketError::BadAddress(text.clone().into_owned()))?;
    let port = u16::try_from(port).map_err(|_| SocketError::BadPort(port))?;
    Ok(SocketAddrV4::new(ip, port))
}

/// # Safety
/// `buf` is null or readable for `len` bytes.
unsafe fn in_bytes<'a>(buf: *const u8, len: u32) -> Result<&'a [u8], SocketError> {
    if len == 0 {
        return Ok(&[]);
    }
    if buf.is_null() {
        return Err(SocketError::NullArgument("buf"));
    }
    // SAFETY: per the function contract.
    Ok(unsafe { std::slice::from_raw_parts(buf, len as usize) })
}

/// # Safety
/// `buf` is null or writable for `len` bytes.
unsafe fn out_bytes<'a>(buf: *mut u8, len: u32) -> Result<&'a mut [u8], SocketError> {
    if len == 0 {
        return Ok(&mut []);
    }
    if buf.is_null() {
        return Err(SocketError::NullArgument("buf"));
    }
    // SAFETY: per the function contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(buf, len as usize) })
}

/// The return code for `result`, logging failures (a timeout only at debug: receives time out
/// whenever nothing arrives).
fn report(call: &'static str, result: Result<(), SocketError>) -> T_DjiReturnCode {
    match result {
        Ok(()) => DJI_ERROR_SYSTEM_MODULE_CODE_SUCCESS,
        Err(e) => {
            match e {
                SocketError::TimedOut { .. } | SocketError::TaskDestroyed { .. } => {
                    tracing::debug!(call, error = %e, "PSDK socket call")
                }
                _ => tracing::warn!(call, error = %e, "PSDK socket call failed"),
            }
            e.code()
        }
    }
}

/// Writes `n` to `real_len` (checked non-null by the caller).
///
/// # Safety
/// `real_len` is valid for a write.
unsafe fn set_len(real_len: *mut u32, n: usize) {
    // SAFETY: per the function contract; n never exceeds the u32 length the SDK passed.
    unsafe { *real_len = u32::try_from(n).unwrap_or(u32::MAX) };
}

/// The SDK's `realLen` convention in one place: zeroed first, then the bytes `transfer` moved.
///
/// # Safety
/// `real_len` is null or valid for a write.
unsafe fn with_real_len(
    call: &'static str,
    real_len: *mut u32,
    transfer: impl FnOnce() -> Result<usize, SocketError>,
) -> T_DjiReturnCode {
    if real_len.is_null() {
        return report(call, Err(SocketError::NullArgument("realLen")));
    }
    // SAFETY: checked non-null, valid per the function contract.
    unsafe { *real_len = 0 };
    // SAFETY: as above.
    let result = transfer().map(|n| unsafe { set_len(real_len, n) });
    report(call, result)
}

unsafe extern "C-unwind" fn socket_open(
    mode: E_DjiSocketMode,
    handle: *mut T_DjiSocketHandle,
) -> T_DjiReturnCode {
    // SAFETY: same contract as the body; see `osal::no_cancel`.
    no_cancel(|| unsafe { socket_open_body(mode, handle) })
}

unsafe fn socket_open_body(
    mode: E_DjiSocketMode,
    handle: *mut T_DjiSocketHandle,
) -> T_DjiReturnCode {
    let result = (|| {
        if handle.is_null() {
            return Err(SocketError::NullArgument("socketHandle"));
        }
        let socket = SdkSocket::open(mode)?;
        // SAFETY: checked non-null; the SDK passes a place for the handle.
        unsafe { *handle = Box::into_raw(Box::new(socket)).cast() };
        Ok(())
    })();
    report("Socket", result)
}

unsafe extern "C-unwind" fn socket_close(handle: T_DjiSocketHandle) -> T_DjiReturnCode {
    // SAFETY: same contract as the body; see `osal::no_cancel`.
    no_cancel(|| unsafe { socket_close_body(handle) })
}

unsafe fn socket_close_body(handle: T_DjiSocketHandle) -> T_DjiReturnCode {
    if handle.is_null() {
        return report("Close", Err(SocketError::NullArgument("socketHandle")));
    }
    // SAFETY: made by socket_open or tcp_accept and closed once by the SDK; dropping the box
    // closes the descriptor.
    drop(unsafe { Box::from_raw(handle.cast::<SdkSocket>()) });
    DJI_ERROR_SYSTEM_MODULE_CODE_SUCCESS
}

unsafe extern "C-unwind" fn socket_bind(
    handle: T_DjiSocketHandle,
    ip_addr: *const c_char,
    port: u32,
) -> T_DjiReturnCode {
    // SAFETY: same contract as the body; see `osal::no_cancel`.
    no_cancel(|| unsafe { socket_bind_body(handle, ip_addr, port) })
}

unsafe fn socket_bind_body(
    handle: T_DjiSocketHandle,
    ip_addr: *const c_char,
    port: u32,
) -> T_DjiReturnCode {
    // SAFETY: the SDK passes a handle from socket_open and a C string.
    let result = unsafe { socket_ref(handle).and_then(|s| Ok((s, parse_addr(ip_addr, port)?))) }
        .and_then(|(s, addr)| s.bind(addr));
    report("Bind", result)
}

unsafe extern "C-unwind" fn udp_send(
    handle: T_DjiSocketHandle,
    ip_addr: *const c_char,
    port: u32,
    buf: *const u8,
    len: u32,
    real_len: *mut u32,
) -> T_DjiReturnCode {
    // SAFETY: same contract as the body; see `osal::no_cancel`.
    no_cancel(|| unsafe { udp_send_body(handle, ip_addr, port, buf, len, real_len) })
}

unsafe fn udp_send_body(
    handle: T_DjiSocketHandle,
    ip_addr: *const c_char,
    port: u32,
    buf: *const u8,
    len: u32,
    real_len: *mut u32,
) -> T_DjiReturnCode {
    // SAFETY: the SDK passes a handle from socket_open, a C string, `len` readable bytes and a
    // writable `realLen`.
    unsafe {
        with_real_len("UdpSendData", real_len, || {
            let s = socket_ref(handle)?;
            s.udp_send(parse_addr(ip_addr, port)?, in_bytes(buf, len)?)
        })
    }
}

unsafe extern "C-unwind" fn udp_recv(
    handle: T_DjiSocketHandle,
    ip_addr: *mut c_char,
    port: *mut u32,
    buf: *mut u8,
    len: u32,
    real_len: *mut u32,
) -> T_DjiReturnCode {
    // SAFETY: same contract as the body; a cancellation point (see the module doc).
    cancellation_point(|| unsafe { udp_recv_body(handle, ip_addr, port, buf, len, real_len) })
}

unsafe fn udp_recv_body(
    handle: T_DjiSocketHandle,
    ip_addr: *mut c_char,
    port: *mut u32,
    buf: *mut u8,
    len: u32,
    real_len: *mut u32,
) -> T_DjiReturnCode {
    if real_len.is_null() || port.is_null() || ip_addr.is_null() {
        return report(
            "UdpRecvData",
            Err(SocketError::NullArgument("an out-pointer")),
        );
    }
    // SAFETY: checked non-null.
    unsafe { *real_len = 0 };
    // SAFETY: the SDK passes a handle from socket_open and `len` writable bytes.
    let result = unsafe { socket_ref(handle).and_then(|s| Ok((s, out_bytes(buf, len)?))) }
        .and_then(|(s, out)| s.udp_recv(out))
        .map(|(n, from)| {
            // SAFETY: both checked non-null above.
            unsafe {
                set_len(real_len, n);
                *port = u32::from(from.port());
            }
        });
    report("UdpRecvData", result)
}

unsafe extern "C-unwind" fn tcp_listen(handle: T_DjiSocketHandle) -> T_DjiReturnCode {
    // SAFETY: same contract as the body; see `osal::no_cancel`.
    no_cancel(|| unsafe { tcp_listen_body(handle) })
}

unsafe fn tcp_listen_body(handle: T_DjiSocketHandle) -> T_DjiReturnCode {
    // SAFETY: the SDK passes a handle from socket_open.
    let result = unsafe { socket_ref(handle) }.and_then(SdkSocket::listen);
    report("TcpListen", result)
}

unsafe extern "C-unwind" fn tcp_accept(
    handle: T_DjiSocketHandle,
    ip_addr: *mut c_char,
    port: *mut u32,
    out_handle: *mut T_DjiSocketHandle,
) -> T_DjiReturnCode {
    // SAFETY: same contract as the body; a cancellation point (see the module doc).
    cancellation_point(|| unsafe { tcp_accept_body(handle, ip_addr, port, out_handle) })
}

unsafe fn tcp_accept_body(
    handle: T_DjiSocketHandle,
    ip_addr: *mut c_char,
    port: *mut u32,
    out_handle: *mut T_DjiSocketHandle,
) -> T_DjiReturnCode {
    if ip_addr.is_null() || port.is_null() || out_handle.is_null() {
        return report(
            "TcpAccept",
            Err(SocketError::NullArgument("an out-pointer")),
        );
    }
    // SAFETY: the SDK passes a handle from socket_open.
    let result = unsafe { socket_ref(handle) }
        .and_then(SdkSocket::accept)
        .map(|(socket, peer)| {
            tracing::debug!(%peer, "PSDK TCP connection accepted");
            // SAFETY: both checked non-null above; the SDK closes the new handle.
            unsafe {
                *port = u32::from(peer.port());
                *out_handle = Box::into_raw(Box::new(socket)).cast::<c_void>();
            }
        });
    report("TcpAccept", result)
}

unsafe extern "C-unwind" fn tcp_connect(
    handle: T_DjiSocketHandle,
    ip_addr: *const c_char,
    port: u32,
) -> T_DjiReturnCode {
    // SAFETY: same contract as the body; a cancellation point (see the module doc).
    cancellation_point(|| unsafe { tcp_connect_body(handle, ip_addr, port) })
}

unsafe fn tcp_connect_body(
    handle: T_DjiSocketHandle,
    ip_addr: *const c_char,
    port: u32,
) -> T_DjiReturnCode {
    // SAFETY: the SDK passes a handle from socket_open and a C string.
    let result = unsafe { socket_ref(handle).and_then(|s| Ok((s, parse_addr(ip_addr, port)?))) }
        .and_then(|(s, to)| s.connect(to));
    report("TcpConnect", result)
}

unsafe extern "C-unwind" fn tcp_send(
    handle: T_DjiSocketHandle,
    buf: *const u8,
    len: u32,
    real_len: *mut u32,
) -> T_DjiReturnCode {
    // SAFETY: same contract as the body; see `osal::no_cancel`.
    no_cancel(|| unsafe { tcp_send_body(handle, buf, len, real_len) })
}

unsafe fn tcp_send_body(
    handle: T_DjiSocketHandle,
    buf: *const u8,
    len: u32,
    real_len: *mut u32,
) -> T_DjiReturnCode {
    // SAFETY: the SDK passes a handle from socket_open/tcp_accept, `len` readable bytes and a
    // writable `realLen`.
    unsafe {
        with_real_len("TcpSendData", real_len, || {
            socket_ref(handle)?.tcp_send(in_bytes(buf, len)?)
        })
    }
}

unsafe extern "C-unwind" fn tcp_recv(
    handle: T_DjiSocketHandle,
    buf: *mut u8,
    len: u32,
    real_len: *mut u32,
) -> T_DjiReturnCode {
    // SAFETY: same contract as the body; a cancellation point (see the module doc).
    cancellation_point(|| unsafe { tcp_recv_body(handle, buf, len, real_len) })
}

unsafe fn tcp_recv_body(
    handle: T_DjiSocketHandle,
    buf: *mut u8,
    len: u32,
    real_len: *mut u32,
) -> T_DjiReturnCode {
    // SAFETY: the SDK passes a handle from socket_open/tcp_accept, `len` writable bytes and a
    // writable `realLen`.
    unsafe {
        with_real_len("TcpRecvData", real_len, || {
            socket_ref(handle)?.tcp_recv(out_bytes(buf, len)?)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicU64, Ordering};

    static H: &T_DjiSocketHandler = &HANDLER;

    /// A socket made through the handler table, closed through it on drop.
    struct Handle(T_DjiSocketHandle);

    impl Handle {
        fn open(mode: E_DjiSocketMode) -> Handle {
            let mut h: T_DjiSocketHandle = std::ptr::null_mut();
            // SAFETY: valid out-pointer.
            assert_eq!(unsafe { H.Socket.unwrap()(mode, &mut h) }, 0);
            assert!(!h.is_null());
            Handle(h)
        }

        /// Bound to 127.0.0.1 on an ephemeral port; returns the port.
        fn bind_loopback(&self) -> u16 {
            // SAFETY: a live handle and a 'static C string.
            let bound = unsafe { H.Bind.unwrap()(self.0, c"127.0.0.1".as_ptr(), 0) };
            assert_eq!(bound, 0);
            self.port()
        }

        fn port(&self) -> u16 {
            // SAFETY: a live handle made by socket_open.
            let s = unsafe { socket_ref(self.0) }.expect("handle");
            s.local_addr().expect("bound").port()
        }
    }

    impl Drop for Handle {
        fn drop(&mut self) {
            // SAFETY: made by the table, closed once.
            assert_eq!(unsafe { H.Close.unwrap()(self.0) }, 0);
        }
    }

    fn udp_recv(h: &Handle, buf: &mut [u8]) -> (T_DjiReturnCode, usize, u32) {
        let (mut ip, mut port, mut n) = ([0 as c_char; 16], 0u32, 0u32);
        // SAFETY: valid buffers for the lengths given.
        let rc = unsafe {
            H.UdpRecvData.unwrap()(
                h.0,
                ip.as_mut_ptr(),
                &mut port,
                buf.as_mut_ptr(),
                buf.len() as u32,
                &mut n,
            )
        };
        (rc, n as usize, port)
    }

    fn tcp_recv_exact(h: &Handle, want: usize) -> Vec<u8> {
        let mut got = Vec::new();
        let deadline = Instant::now() + Duration::from_secs(20);
        while got.len() < want && Instant::now() < deadline {
            let mut buf = [0u8; 64];
            let mut n = 0u32;
            // SAFETY: valid buffers for the lengths given.
            let rc =
                unsafe { H.TcpRecvData.unwrap()(h.0, buf.as_mut_ptr(), buf.len() as u32, &mut n) };
            assert!(
                rc == 0 || rc == DJI_ERROR_SYSTEM_MODULE_CODE_TIMEOUT,
                "0x{rc:X}"
            );
            got.extend_from_slice(&buf[..n as usize]);
        }
        got
    }

    #[test]
    fn udp_datagrams_go_both_ways_on_loopback_with_the_senders_port() {
        let (a, b) = (
            Handle::open(DJI_SOCKET_MODE_UDP),
            Handle::open(DJI_SOCKET_MODE_UDP),
        );
        let (port_a, port_b) = (a.bind_loopback(), b.bind_loopback());
        let mut sent = 0u32;
        // SAFETY: valid buffers and C string.
        let rc = unsafe {
            H.UdpSendData.unwrap()(
                a.0,
                c"127.0.0.1".as_ptr(),
                u32::from(port_b),
                b"h264 nal".as_ptr(),
                8,
                &mut sent,
            )
        };
        assert_eq!((rc, sent), (0, 8));
        let mut buf = [0u8; 1500];
        let (rc, n, from) = udp_recv(&b, &mut buf);
        assert_eq!(
            (rc, &buf[..n], from),
            (0, &b"h264 nal"[..], u32::from(port_a))
        );
    }

    #[test]
    fn tcp_connects_accepts_and_carries_bytes_both_ways_on_loopback() {
        let listener = Handle::open(DJI_SOCKET_MODE_TCP);
        let port = listener.bind_loopback();
        // SAFETY: live handles, valid C strings and out-pointers throughout.
        unsafe {
            assert_eq!(H.TcpListen.unwrap()(listener.0), 0);
            let client = Handle::open(DJI_SOCKET_MODE_TCP);
            assert_eq!(
                H.TcpConnect.unwrap()(client.0, c"127.0.0.1".as_ptr(), u32::from(port)),
                0
            );
            let (mut ip, mut peer_port) = ([0 as c_char; 16], 0u32);
            let mut accepted: T_DjiSocketHandle = std::ptr::null_mut();
            assert_eq!(
                H.TcpAccept.unwrap()(listener.0, ip.as_mut_ptr(), &mut peer_port, &mut accepted),
                0
            );
            let server = Handle(accepted);
            assert_eq!(peer_port, u32::from(client.port()), "the peer's port");

            let mut n = 0u32;
            assert_eq!(
                H.TcpSendData.unwrap()(client.0, b"ping".as_ptr(), 4, &mut n),
                0
            );
            assert_eq!(n, 4);
            assert_eq!(tcp_recv_exact(&server, 4), b"ping");
            assert_eq!(
                H.TcpSendData.unwrap()(server.0, b"pong".as_ptr(), 4, &mut n),
                0
            );
            assert_eq!(tcp_recv_exact(&client, 4), b"pong");
        }
    }

    /// Nothing to receive, no one connecting, no listener answering: each call gives up
    /// after [`SOCKET_TIMEOUT`] with the timeout code, not later (DJI's sample blocks for ever).
    #[test]
    fn receive_accept_and_connect_time_out_promptly() {
        let bound = |limit: Duration, call: &dyn Fn() -> T_DjiReturnCode| {
            let started = Instant::now();
            let rc = call();
            let took = started.elapsed();
            assert_eq!(rc, DJI_ERROR_SYSTEM_MODULE_CODE_TIMEOUT, "0x{rc:X}");
            assert!(
                took >= SOCKET_TIMEOUT.mul_f32(0.9) && took < limit,
                "took {took:?}"
            );
        };
        let limit = SOCKET_TIMEOUT + Duration::from_secs(3);
        let udp = Handle::open(DJI_SOCKET_MODE_UDP);
        udp.bind_loopback();
        bound(limit, &|| udp_recv(&udp, &mut [0u8; 64]).0);

        let listener = Handle::open(DJI_SOCKET_MODE_TCP);
        listener.bind_loopback();
        // SAFETY: live handles and valid out-pointers.
        unsafe {
            assert_eq!(H.TcpListen.unwrap()(listener.0), 0);
            bound(limit, &|| {
                let (mut ip, mut port) = ([0 as c_char; 16], 0u32);
                let mut out: T_DjiSocketHandle = std::ptr::null_mut();
                H.TcpAccept.unwrap()(listener.0, ip.as_mut_ptr(), &mut port, &mut out)
            });
        }
        // A connected stream with nothing sent.
        let port = listener.port();
        let client = Handle::open(DJI_SOCKET_MODE_TCP);
        // SAFETY: as above.
        unsafe {
            assert_eq!(
                H.TcpConnect.unwrap()(client.0, c"127.0.0.1".as_ptr(), u32::from(port)),
                0
            );
            bound(limit, &|| {
                let (mut buf, mut n) = ([0u8; 16], 0u32);
                H.TcpRecvData.unwrap()(client.0, buf.as_mut_ptr(), 16, &mut n)
            });
        }
    }

    #[test]
    fn bad_arguments_are_refused_with_the_invalid_parameter_code() {
        let udp = Handle::open(DJI_SOCKET_MODE_UDP);
        let invalid = DJI_ERROR_SYSTEM_MODULE_CODE_INVALID_PARAMETER;
        let mut h: T_DjiSocketHandle = std::ptr::null_mut();
        let mut n = 0u32;
        // SAFETY: null and malformed arguments are what is being tested; the rest is valid.
        unsafe {
            assert_eq!(H.Socket.unwrap()(7, &mut h), invalid);
            assert!(h.is_null());
            assert_eq!(
                H.Socket.unwrap()(DJI_SOCKET_MODE_UDP, std::ptr::null_mut()),
                invalid
            );
            assert_eq!(H.Bind.unwrap()(udp.0, c"localhost".as_ptr(), 1), invalid);
            assert_eq!(
                H.Bind.unwrap()(udp.0, c"127.0.0.1".as_ptr(), 70_000),
                invalid
            );
            assert_eq!(
                H.Bind.unwrap()(std::ptr::null_mut(), c"127.0.0.1".as_ptr(), 1),
                invalid
            );
            assert_eq!(H.TcpListen.unwrap()(udp.0), invalid, "not a TCP socket");
            assert_eq!(
                H.UdpSendData.unwrap()(
                    udp.0,
                    c"127.0.0.1".as_ptr(),
                    9,
                    std::ptr::null(),
                    4,
                    &mut n
                ),
                invalid
            );
            assert_eq!(H.Close.unwrap()(std::ptr::null_mut()), invalid);
        }
    }

    /// `fake/fake_psdk.c`'s `struct udp_recv_job`.
    #[repr(C)]
    struct UdpRecvJob {
        osal: *const T_DjiOsalHandler,
        sockets: *const T_DjiSocketHandler,
        socket: T_DjiSocketHandle,
        recv_calls: AtomicU64,
        bytes: AtomicU64,
    }

    #[cfg(not(psdk_real))]
    extern "C" {
        fn fake_psdk_udp_recv_task(job: *mut c_void) -> *mut c_void;
    }

    /// The stream channel's receive task loops on UdpRecvData; destroying it (as
    /// `DjiLiveview_Deinit` does) returns within a poll slice, not after a whole timeout or
    /// never, and the task receives what is sent to it meanwhile.
    #[cfg(not(psdk_real))]
    #[test]
    fn a_receive_task_blocked_in_udp_recv_is_destroyed_promptly() {
        let osal = crate::osal::handler();
        let rx = Handle::open(DJI_SOCKET_MODE_UDP);
        let port = rx.bind_loopback();
        let mut job = UdpRecvJob {
            osal: &osal,
            sockets: H,
            socket: rx.0,
            recv_calls: AtomicU64::new(0),
            bytes: AtomicU64::new(0),
        };
        let tx = Handle::open(DJI_SOCKET_MODE_UDP);
        let mut task: T_DjiTaskHandle = std::ptr::null_mut();
        // SAFETY: the job, the table and the sockets outlive the task (joined below).
        unsafe {
            let rc = osal.TaskCreate.unwrap()(
                c"udp_recv".as_ptr(),
                Some(fake_psdk_udp_recv_task),
                2048,
                (&mut job as *mut UdpRecvJob).cast(),
                &mut task,
            );
            assert_eq!(rc, 0);
            let deadline = Instant::now() + Duration::from_secs(30);
            while job.bytes.load(Ordering::SeqCst) < 5 && Instant::now() < deadline {
                let mut n = 0u32;
                let rc = H.UdpSendData.unwrap()(
                    tx.0,
                    c"127.0.0.1".as_ptr(),
                    u32::from(port),
                    b"frame".as_ptr(),
                    5,
                    &mut n,
                );
                assert_eq!(rc, 0);
                std::thread::sleep(Duration::from_millis(10));
            }
            assert!(job.bytes.load(Ordering::SeqCst) >= 5, "the task received");
            // Now blocked in a receive nobody answers.
            let started = Instant::now();
            assert_eq!(osal.TaskDestroy.unwrap()(task), 0);
            let took = started.elapsed();
            assert!(
                took < SOCKET_TIMEOUT / 2,
                "destroy waited {took:?}: the receive did not notice its task ending"
            );
        }
    }
}
