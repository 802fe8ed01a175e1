//! systemd's service notifications (`sd_notify(3)`), spoken directly on the datagram socket
//! systemd names in `NOTIFY_SOCKET`: `READY=1` once the service serves, `WATCHDOG=1` while the
//! control loop ticks, `STOPPING=1` on the way out.
//!
//! The keep-alive follows the loop, not the process: a loop stuck in a call (the vehicle's
//! library, the detector) stops it, and systemd (`WatchdogSec=` in `deploy/alight.service`)
//! kills and restarts the service, which comes up idle and commands nothing until armed again.
//! The HTTP runtime sends it, so a stuck runtime stops it too.

use crate::runner::Status;
use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::watch;

/// Where to send notifications, and the watchdog's timeout if systemd set one.
#[derive(Debug)]
pub struct Notifier {
    socket: UnixDatagram,
    addr: SocketAddr,
    watchdog: Option<Duration>,
}

impl Notifier {
    /// From `NOTIFY_SOCKET`, `WATCHDOG_USEC` and `WATCHDOG_PID`, as systemd sets them for
    /// `Type=notify` with `WatchdogSec=`; `None` when not started that way. An unusable value
    /// is logged and ignored: a notification never keeps the service from running.
    pub fn from_env() -> Option<Notifier> {
        let socket = std::env::var("NOTIFY_SOCKET").ok()?;
        let for_us = std::env::var("WATCHDOG_PID")
            .ok()
            .is_none_or(|pid| pid.trim() == std::process::id().to_string());
        let watchdog = std::env::var("WATCHDOG_USEC")
            .ok()
            .and_then(|us| us.trim().parse::<u64>().ok())
            .filter(|us| *us > 0 && for_us)
            .map(Duration::from_micros);
        match Notifier::new(&socket, watchdog) {
            Ok(n) => Some(n),
            Err(e) => {
                tracing::warn!(socket, "cannot use systemd's NOTIFY_SOCKET: {e}");
                None
            }
        }
    }

    /// Notifications to `socket` (a path, or `@name` for an abstract address); keep-alives
    /// every half of `watchdog` while the loop ticks.
    pub fn new(socket: &str, watchdog: Option<Duration>) -> std::io::Result<Notifier> {
        let addr = match socket.strip_prefix('@') {
            Some(name) => {
                use std::os::linux::net::SocketAddrExt;
                SocketAddr::from_abstract_name(name.as_bytes())?
            }
            None => SocketAddr::from_pathname(socket)?,
        };
        let socket = UnixDatagram::unbound()?;
        socket.set_nonblocking(true)?;
        Ok(Notifier {
            socket,
            addr,
            watchdog,
        })
    }

    /// The watchdog's timeout, if systemd set one.
    pub fn watchdog(&self) -> Option<Duration> {
        self.watchdog
    }

    /// Send one notification (`READY=1`, ...); never blocks.
    pub fn notify(&self, state: &str) {
        if let Err(e) = self.socket.send_to_addr(state.as_bytes(), &self.addr) {
            tracing::warn!(state, "systemd notification not sent: {e}");
        }
    }
}

/// Send `WATCHDOG=1` every half timeout while the loop's tick count moves, until `stop`. A loop
/// that has not ticked in that time gets no keep-alive, and an error in the log.
pub async fn keep_alive(
    notifier: Arc<Notifier>,
    timeout: Duration,
    status: watch::Receiver<Arc<Status>>,
    mut stop: watch::Receiver<bool>,
) {
    let half = timeout / 2;
    let mut every = tokio::time::interval_at(tokio::time::Instant::now() + half, half);
    every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut last = status.borrow().tick;
    let mut stalled = false;
    loop {
        tokio::select! {
            _ = every.tick() => {}
            _ = stop.wait_for(|s| *s) => return,
        }
        let tick = status.borrow().tick;
        if tick != last {
            last = tick;
            if stalled {
                tracing::info!("the control loop ticks again: watchdog keep-alives resumed");
                stalled = false;
            }
            notifier.notify("WATCHDOG=1");
        } else if !stalled {
            stalled = true;
            tracing::error!(
                tick,
                half_timeout_s = half.as_secs_f64(),
                "the control loop has stalled: no watchdog keep-alive, systemd restarts the \
                 service when its watchdog runs out"
            );
        }
    }
}
