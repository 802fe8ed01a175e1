//! A short history of the aircraft's pointing: gimbal, heading and zoom over the last seconds of
//! telemetry, read at any instant in it.
//!
//! What it is for (issue 14, item 1): a frame's direction to the pad belongs to its capture, not
//! its arrival. A frame stamped on arrival ([`alight_vehicle::FrameStamp::Arrival`]) was
//! captured a link latency earlier, when the gimbal and the heading may have been elsewhere;
//! and a detection taken now was computed from a frame the aircraft has turned away from since.
//! [`PoseHistory::at`] gives the pointing at the capture (interpolated between the two samples
//! around it), so the loop can place the frame there and carry it forward to now.

use alight_core::angle::wrap_deg;
use alight_core::{GimbalAngles, Sensor};
use alight_vehicle::Telemetry;
use std::collections::VecDeque;
use std::time::Duration;

/// The aircraft's pointing at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub time: Duration,
    pub gimbal: GimbalAngles,
    /// Heading, degrees clockwise from north.
    pub heading_deg: f64,
    /// The streaming sensor.
    pub sensor: Sensor,
    /// The zoom sensor's factor (1 while wide or IR stream).
    pub zoom: f64,
}

impl Pose {
    pub fn of(t: &Telemetry) -> Pose {
        Pose {
            time: t.time,
            gimbal: t.gimbal,
            heading_deg: t.heading_deg(),
            sensor: t.sensor,
            zoom: t.zoom,
        }
    }
}

/// The telemetry's pointing over the last `span`, oldest first.
#[derive(Debug, Clone)]
pub struct PoseHistory {
    span: Duration,
    poses: VecDeque<Pose>,
}

impl PoseHistory {
    /// A history that keeps `span` of samples behind the newest.
    pub fn new(span: Duration) -> PoseHistory {
        PoseHistory {
            span,
            poses: VecDeque::new(),
        }
    }

    /// Add a sample. One not newer than the newest (the same sample read again, or a clock that
    /// ran back) is ignored; samples older than `span` behind it are dropped.
    pub fn push(&mut self, pose: Pose) {
        if self.poses.back().is_some_and(|b| pose.time <= b.time) {
            return;
        }
        self.poses.push_back(pose);
        while self
            .poses
            .front()
            .is_some_and(|f| pose.time.saturating_sub(f.time) > self.span)
        {
            self.poses.pop_front();
        }
    }

    /// The newest sample.
    pub fn newest(&self) -> Option<&Pose> {
        self.poses.back()
    }

    /// The pointing at `time`: interpolated between the samples around it (angles the short
    /// way round), the oldest sample before the history starts and the newest after it ends.
    /// Across a stream switch the zoom is the nearer sample's. `None` with no samples.
    pub fn at(&self, time: Duration) -> Option<Pose> {
        let after = self.poses.partition_point(|p| p.time <= time);
        let (a, b) = match (
            after.checked_sub(1).and_then(|i| self.poses.get(i)),
            self.poses.get(after),
        ) {
            (Some(a), Some(b)) => (a, b),
            (Some(only), None) | (None, Some(only)) => return Some(Pose { time, ..*only }),
            (None, None) => return None,
        };
        let f = (time - a.time).as_secs_f64() / (b.time - a.time).as_secs_f64();
        let angle = |x: f64, y: f64| wrap_deg(x + f * wrap_deg(y - x));
        let nearer = if f < 0.5 { a } else { b };
        Some(Pose {
            time,
            gimbal: GimbalAngles {
                phi_g_deg: angle(a.gimbal.phi_g_deg, b.gimbal.phi_g_deg),
                theta_g_deg: a.gimbal.theta_g_deg
                    + f * (b.gimbal.theta_g_deg - a.gimbal.theta_g_deg),
            },
            heading_deg: angle(a.heading_deg, b.heading_deg),
            sensor: nearer.sensor,
            zoom: if a.sensor == b.sensor {
                a.zoom + f * (b.zoom - a.zoom)
            } else {
                nearer.zoom
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(ms: u64, phi_g: f64, theta_g: f64, heading: f64, sensor: Sensor, zoom: f64) -> Pose {
        Pose {
            time: Duration::from_millis(ms),
            gimbal: GimbalAngles {
                phi_g_deg: phi_g,
                theta_g_deg: theta_g,
            },
            heading_deg: heading,
            sensor,
            zoom,
        }
    }

    #[test]
    fn reads_between_samples_the_short_way_round_and_holds_the_ends() {
        let mut h = PoseHistory::new(Duration::from_secs(3));
        assert_eq!(h.at(Duration::ZERO), None);
        h.push(pose(1000, 170.0, 40.0, 350.0, Sensor::Zoom, 4.0));
        h.push(pose(1100, -170.0, 50.0, 10.0, Sensor::Zoom, 6.0));
        let mid = h.at(Duration::from_millis(1025)).unwrap();
        assert!((mid.gimbal.phi_g_deg - 175.0).abs() < 1e-9, "{mid:?}");
        assert!((mid.gimbal.theta_g_deg - 42.5).abs() < 1e-9, "{mid:?}");
        assert!((wrap_deg(mid.heading_deg - 355.0)).abs() < 1e-9, "{mid:?}");
        assert!((mid.zoom - 4.5).abs() < 1e-9, "{mid:?}");
        assert_eq!(mid.time, Duration::from_millis(1025));
        // Before the first and after the last sample: the end samples.
        let early = h.at(Duration::from_millis(500)).unwrap();
        assert_eq!(early.gimbal.theta_g_deg, 40.0);
        let late = h.at(Duration::from_millis(2000)).unwrap();
        assert_eq!(late.gimbal.theta_g_deg, 50.0);
        assert_eq!(h.at(Duration::from_millis(1100)).unwrap().zoom, 6.0);
    }

    #[test]
    fn a_stream_switch_takes_the_nearer_samples_sensor_and_zoom() {
        let mut h = PoseHistory::new(Duration::from_secs(3));
        h.push(pose(0, 0.0, 0.0, 0.0, Sensor::Zoom, 2.0));
        h.push(pose(100, 0.0, 0.0, 0.0, Sensor::Wide, 1.0));
        let a = h.at(Duration::from_millis(40)).unwrap();
        assert_eq!((a.sensor, a.zoom), (Sensor::Zoom, 2.0));
        let b = h.at(Duration::from_millis(60)).unwrap();
        assert_eq!((b.sensor, b.zoom), (Sensor::Wide, 1.0));
    }

    #[test]
    fn keeps_only_its_span_and_ignores_samples_that_are_not_newer() {
        let mut h = PoseHistory::new(Duration::from_secs(1));
        for ms in [0, 500, 1000, 1000, 900, 1500] {
            h.push(pose(ms, ms as f64, 0.0, 0.0, Sensor::Wide, 1.0));
        }
        let times: Vec<u64> = h.poses.iter().map(|p| p.time.as_millis() as u64).collect();
        assert_eq!(times, [500, 1000, 1500]);
        assert_eq!(h.newest().unwrap().gimbal.phi_g_deg, 1500.0);
    }
}
