//! A short history of the aircraft's pointing: gimbal, heading and zoom over the last seconds of
//! telemetry, read at any instant in it.
//!
//! What it is for: a frame's direction to the pad belongs to its capture, not its arrival. A
//! frame stamped on arrival ([`alight_vehicle::FrameStamp::Arrival`]) was captured a link
//! latency earlier, when the gimbal and the heading may have been elsewhere; and a detection
//! taken now was computed from a frame the aircraft has turned away from since.
//! [`PoseHistory::at`] gives the pointing at the capture (interpolated between the two samples
//! around it), so the loop can place the frame there and carry it forward to now.
//!
//! It also integrates the telemetry's velocity into an odometry (the aircraft's displacement
//! from its first sample), so the pad estimator can tell how far the aircraft moved between a
//! capture and now.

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
    /// Velocity, north-east-down, m/s.
    pub velocity_ned_mps: [f64; 3],
    /// Displacement since the history's first sample, north-east-down, m: the velocity
    /// integrated by [`PoseHistory::push`] (trapezoids), whatever a sample brings in.
    pub odometry_ned_m: [f64; 3],
}

impl Pose {
    pub fn of(t: &Telemetry) -> Pose {
        Pose {
            time: t.time,
            gimbal: t.gimbal,
            heading_deg: t.heading_deg(),
            sensor: t.sensor,
            zoom: t.zoom,
            velocity_ned_mps: t.velocity_ned_mps,
            odometry_ned_m: [0.0; 3],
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
    /// ran back) is ignored; samples older than `span` behind it are dropped. The sample's
    /// odometry is the newest one's plus the mean velocity of the two over the time between.
    pub fn push(&mut self, mut pose: Pose) {
        match self.poses.back() {
            Some(b) if pose.time <= b.time => return,
            Some(b) => {
                let dt = (pose.time - b.time).as_secs_f64();
                pose.odometry_ned_m = std::array::from_fn(|i| {
                    b.odometry_ned_m[i]
                        + 0.5 * (b.velocity_ned_mps[i] + pose.velocity_ned_mps[i]) * dt
                });
            }
            None => pose.odometry_ned_m = [0.0; 3],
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
        let mix = |x: [f64; 3], y: [f64; 3]| std::array::from_fn(|i| x[i] + f * (y[i] - x[i]));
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
            velocity_ned_mps: mix(a.velocity_ned_mps, b.velocity_ned_mps),
            odometry_ned_m: mix(a.odometry_ned_m, b.odometry_ned_m),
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
            velocity_ned_mps: [0.0; 3],
            odometry_ned_m: [0.0; 3],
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

    #[test]
    fn integrates_the_velocity_into_an_odometry_read_between_samples() {
        let mut h = PoseHistory::new(Duration::from_secs(10));
        let moving = |ms, v: [f64; 3]| Pose {
            velocity_ned_mps: v,
            // Whatever a sample brings in is replaced.
            odometry_ned_m: [99.0; 3],
            ..pose(ms, 0.0, 0.0, 0.0, Sensor::Wide, 1.0)
        };
        h.push(moving(1000, [0.0, 0.0, 0.0]));
        h.push(moving(2000, [2.0, -1.0, 0.5]));
        h.push(moving(3000, [2.0, -1.0, 0.5]));
        assert_eq!(
            h.at(Duration::from_millis(1000)).unwrap().odometry_ned_m,
            [0.0; 3]
        );
        assert_eq!(h.newest().unwrap().odometry_ned_m, [3.0, -1.5, 0.75]);
        let mid = h.at(Duration::from_millis(2500)).unwrap();
        assert_eq!(mid.odometry_ned_m, [2.0, -1.0, 0.5]);
        assert_eq!(mid.velocity_ned_mps, [2.0, -1.0, 0.5]);
    }
}
