//! Prometheus metrics, written lock-free by the loop thread and read by `GET /metrics`.

use std::fmt::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Duration;

/// Upper bounds of the duration histograms, seconds.
const BUCKETS_S: [f64; 20] = [
    0.000_05, 0.000_1, 0.000_2, 0.000_3, 0.000_5, 0.000_75, 0.001, 0.001_5, 0.002, 0.003, 0.005,
    0.007_5, 0.01, 0.015, 0.02, 0.03, 0.05, 0.1, 0.25, 1.0,
];

/// A cumulative-on-export histogram of durations.
#[derive(Debug, Default)]
pub struct Histogram {
    /// Per-bucket counts (not cumulative); the last slot is `+Inf`.
    counts: [AtomicU64; BUCKETS_S.len() + 1],
    sum_ns: AtomicU64,
    total: AtomicU64,
}

impl Histogram {
    pub fn observe(&self, d: Duration) {
        let s = d.as_secs_f64();
        let i = BUCKETS_S
            .iter()
            .position(|b| s <= *b)
            .unwrap_or(BUCKETS_S.len());
        self.counts[i].fetch_add(1, Ordering::Relaxed);
        let ns = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        self.sum_ns.fetch_add(ns, Ordering::Relaxed);
        self.total.fetch_add(1, Ordering::Relaxed);
    }

    pub fn count(&self) -> u64 {
        self.total.load(Ordering::Relaxed)
    }

    /// Upper bound of the bucket holding quantile `q` (0..1), seconds; `None` when empty or
    /// past the last finite bucket.
    pub fn quantile_upper_bound_s(&self, q: f64) -> Option<f64> {
        let counts: Vec<u64> = self
            .counts
            .iter()
            .map(|c| c.load(Ordering::Relaxed))
            .collect();
        let total: u64 = counts.iter().sum();
        if total == 0 {
            return None;
        }
        let rank = (q.clamp(0.0, 1.0) * total as f64).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (i, c) in counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return BUCKETS_S.get(i).copied();
            }
        }
        None
    }

    fn export(&self, out: &mut String, name: &str, help: &str) {
        let _ = writeln!(out, "# HELP {name} {help}");
        let _ = writeln!(out, "# TYPE {name} histogram");
        let mut cumulative = 0;
        for (i, c) in self.counts.iter().enumerate() {
            cumulative += c.load(Ordering::Relaxed);
            match BUCKETS_S.get(i) {
                Some(b) => {
                    let _ = writeln!(out, "{name}_bucket{{le=\"{b}\"}} {cumulative}");
                }
                None => {
                    let _ = writeln!(out, "{name}_bucket{{le=\"+Inf\"}} {cumulative}");
                }
            }
        }
        let sum = self.sum_ns.load(Ordering::Relaxed) as f64 / 1e9;
        let _ = writeln!(out, "{name}_sum {sum}");
        let _ = writeln!(out, "{name}_count {cumulative}");
    }
}

/// Everything `/metrics` reports.
#[derive(Debug, Default)]
pub struct Metrics {
    /// Wall time of one control tick (the `Pilot::tick` call).
    pub tick: Histogram,
    /// Detector time per processed frame.
    pub detection: Histogram,
    /// End-to-end latency, wall clock: from the vehicle handing a frame over to the velocity
    /// command computed from that frame's detection being sent (observed on each tick that
    /// takes a new detection of the selected pad while armed; see `flight::LoopPilot`).
    pub frame_to_command: Histogram,
    /// Ticks that started later than one control period after they were due.
    pub overruns: AtomicU64,
    /// Frames received from the vehicle.
    pub frames: AtomicU64,
    /// Frames per second over the last second, times 1000.
    pub frame_rate_milli: AtomicU64,
    /// Open `/api/live` connections.
    pub live_clients: AtomicU64,
    /// Of those, the ones opened with the operator's token (they keep a landing going when
    /// `hover_on_client_loss` is set).
    pub operator_live_clients: AtomicU64,
    /// Open `/api/video.mjpeg` connections.
    pub video_clients: AtomicU64,
    /// Flight log lines not written: the writer fell behind, or the disk was below the
    /// recorder's free-space floor.
    pub recorder_dropped: AtomicU64,
    /// Flight logs deleted to keep the recorder's disk budget.
    pub recorder_deleted: AtomicU64,
    /// 1 while the flight log's file system is below the recorder's free-space floor.
    pub recorder_below_floor: AtomicU64,
    /// Why flight logs are not being written, while they are not: the directory or file cannot
    /// be created, a write failed, the disk is below the free-space floor. `/metrics` shows it
    /// as the gauge `alight_recorder_fault`, `/api/status` as `recorder_fault`.
    pub recorder_fault: Mutex<Option<String>>,
    /// Events dropped for a slow WebSocket client.
    pub live_lagged: AtomicU64,
    /// Requests refused for a wrong token.
    pub auth_failures: AtomicU64,
    /// Requests refused because their address sent too many wrong tokens.
    pub auth_limited: AtomicU64,
    /// TLS connections that did not complete their handshake.
    pub tls_failures: AtomicU64,
    /// Connections closed because the peer took no data while a write waited (see
    /// `transport::WriteDeadline`).
    pub write_stalls: AtomicU64,
    /// Live-feed clients disconnected for not taking a message in time.
    pub live_dropped: AtomicU64,
}

impl Metrics {
    /// Why flight logs are not being written, if they are not.
    pub fn recorder_fault(&self) -> Option<String> {
        self.recorder_fault
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone()
    }

    /// The Prometheus text exposition.
    pub fn render(&self) -> String {
        let mut out = String::new();
        self.tick.export(
            &mut out,
            "alight_loop_tick_seconds",
            "Wall time of one control tick.",
        );
        self.detection.export(
            &mut out,
            "alight_detection_seconds",
            "Detector time per processed frame.",
        );
        self.frame_to_command.export(
            &mut out,
            "alight_frame_to_command_seconds",
            "Frame handed over by the vehicle to the velocity command computed from its detection sent.",
        );
        let counters: [(&str, &str, &str, u64); 12] = [
            (
                "alight_loop_overruns_total",
                "counter",
                "Ticks started more than one period late.",
                self.overruns.load(Ordering::Relaxed),
            ),
            (
                "alight_frames_total",
                "counter",
                "Frames received from the vehicle.",
                self.frames.load(Ordering::Relaxed),
            ),
            (
                "alight_recorder_dropped_total",
                "counter",
                "Flight log lines not written: the writer fell behind or the disk reached its free-space floor.",
                self.recorder_dropped.load(Ordering::Relaxed),
            ),
            (
                "alight_recorder_deleted_total",
                "counter",
                "Flight logs deleted, oldest first, to keep the recorder's disk budget.",
                self.recorder_deleted.load(Ordering::Relaxed),
            ),
            (
                "alight_recorder_below_floor",
                "gauge",
                "1 while the flight log's file system is below the recorder's free-space floor.",
                self.recorder_below_floor.load(Ordering::Relaxed),
            ),
            (
                "alight_recorder_fault",
                "gauge",
                "1 while flight logs cannot be written (see recorder_fault in /api/status).",
                u64::from(self.recorder_fault().is_some()),
            ),
            (
                "alight_live_lagged_total",
                "counter",
                "Events skipped for slow WebSocket clients.",
                self.live_lagged.load(Ordering::Relaxed),
            ),
            (
                "alight_auth_failures_total",
                "counter",
                "Requests refused for a wrong token.",
                self.auth_failures.load(Ordering::Relaxed),
            ),
            (
                "alight_auth_limited_total",
                "counter",
                "Requests refused (429) because their address sent too many wrong tokens.",
                self.auth_limited.load(Ordering::Relaxed),
            ),
            (
                "alight_tls_handshake_failures_total",
                "counter",
                "TLS connections closed before their handshake completed.",
                self.tls_failures.load(Ordering::Relaxed),
            ),
            (
                "alight_write_stalls_total",
                "counter",
                "Connections closed because the peer took no data while a write waited.",
                self.write_stalls.load(Ordering::Relaxed),
            ),
            (
                "alight_live_dropped_total",
                "counter",
                "Live-feed clients disconnected for not taking a message in time.",
                self.live_dropped.load(Ordering::Relaxed),
            ),
        ];
        for (name, kind, help, v) in counters {
            let _ = writeln!(
                out,
                "# HELP {name} {help}\n# TYPE {name} {kind}\n{name} {v}"
            );
        }
        let fps = self.frame_rate_milli.load(Ordering::Relaxed) as f64 / 1000.0;
        let _ = writeln!(
            out,
            "# HELP alight_frame_rate_hz Frames received per second over the last second.\n\
             # TYPE alight_frame_rate_hz gauge\nalight_frame_rate_hz {fps}"
        );
        let _ = writeln!(
            out,
            "# HELP alight_clients Open streaming connections.\n# TYPE alight_clients gauge\n\
             alight_clients{{endpoint=\"live\"}} {}\nalight_clients{{endpoint=\"video\"}} {}\n\
             # HELP alight_operator_live_clients Open /api/live connections with the operator's token.\n\
             # TYPE alight_operator_live_clients gauge\nalight_operator_live_clients {}",
            self.live_clients.load(Ordering::Relaxed),
            self.video_clients.load(Ordering::Relaxed),
            self.operator_live_clients.load(Ordering::Relaxed),
        );
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_quantiles_come_from_bucket_bounds() {
        let h = Histogram::default();
        assert_eq!(h.quantile_upper_bound_s(0.99), None);
        for _ in 0..99 {
            h.observe(Duration::from_micros(80));
        }
        h.observe(Duration::from_millis(40));
        assert_eq!(h.count(), 100);
        assert_eq!(h.quantile_upper_bound_s(0.5), Some(0.000_1));
        assert_eq!(h.quantile_upper_bound_s(0.99), Some(0.000_1));
        assert_eq!(h.quantile_upper_bound_s(1.0), Some(0.05));
    }

    #[test]
    fn exposition_is_cumulative_and_names_every_family() {
        let m = Metrics::default();
        m.tick.observe(Duration::from_micros(80));
        m.tick.observe(Duration::from_secs(3));
        let text = m.render();
        assert!(text.contains("alight_loop_tick_seconds_bucket{le=\"0.0001\"} 1"));
        assert!(text.contains("alight_loop_tick_seconds_bucket{le=\"+Inf\"} 2"));
        assert!(text.contains("alight_loop_tick_seconds_count 2"));
        for name in [
            "alight_detection_seconds_count",
            "alight_frame_to_command_seconds_count",
            "alight_frame_rate_hz",
            "alight_clients{endpoint=\"live\"}",
            "alight_recorder_dropped_total",
            "alight_recorder_deleted_total",
            "alight_recorder_below_floor 0",
            "alight_recorder_fault 0",
            "alight_auth_failures_total 0",
            "alight_auth_limited_total 0",
            "alight_tls_handshake_failures_total 0",
            "alight_write_stalls_total 0",
            "alight_live_dropped_total 0",
        ] {
            assert!(text.contains(name), "{name} missing");
        }
    }
}
