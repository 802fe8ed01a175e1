//! The scenario's scripted faults, queried by time.

use crate::scenario::Fault;
use alight_vehicle::Sticks;
use std::time::Duration;

/// Faults active at a given time. Intervals are half-open: `[from, to)`.
#[derive(Debug, Clone, Default)]
pub struct FaultSchedule {
    faults: Vec<Fault>,
}

fn within(t: Duration, from: Duration, to: Duration) -> bool {
    t >= from && t < to
}

impl FaultSchedule {
    pub fn new(faults: Vec<Fault>) -> Self {
        FaultSchedule { faults }
    }

    pub fn pad_hidden(&self, t: Duration) -> bool {
        self.faults
            .iter()
            .any(|f| matches!(*f, Fault::PadHidden { from, to } if within(t, from, to)))
    }

    pub fn gimbal_stuck(&self, t: Duration) -> bool {
        self.faults
            .iter()
            .any(|f| matches!(*f, Fault::GimbalStuck { from, to } if within(t, from, to)))
    }

    pub fn link_down(&self, t: Duration) -> bool {
        self.faults
            .iter()
            .any(|f| matches!(*f, Fault::TelemetryDropout { from, to } if within(t, from, to)))
    }

    /// Probability that a frame due at `t` is dropped (the largest of the active drops).
    pub fn frame_drop_probability(&self, t: Duration) -> f64 {
        self.faults
            .iter()
            .filter_map(|f| match *f {
                Fault::FrameDrop {
                    from,
                    to,
                    probability,
                } if within(t, from, to) => Some(probability),
                _ => None,
            })
            .fold(0.0, f64::max)
    }

    /// The pilot's sticks at `t` (centred unless an override is scripted).
    pub fn sticks(&self, t: Duration) -> Sticks {
        self.faults
            .iter()
            .find_map(|f| match *f {
                Fault::StickOverride { from, to, sticks } if within(t, from, to) => Some(sticks),
                _ => None,
            })
            .unwrap_or_default()
    }

    /// Pad moves with `at` in `(after, until]`: `(north_m, east_m, yaw_deg)` offsets.
    pub fn pad_moves(&self, after: Duration, until: Duration) -> Vec<(f64, f64, f64)> {
        self.faults
            .iter()
            .filter_map(|f| match *f {
                Fault::PadMoved {
                    at,
                    north_m,
                    east_m,
                    yaw_deg,
                } if at > after && at <= until => Some((north_m, east_m, yaw_deg)),
                _ => None,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(x: f64) -> Duration {
        Duration::from_secs_f64(x)
    }

    #[test]
    fn faults_are_active_exactly_in_their_intervals() {
        let sched = FaultSchedule::new(vec![
            Fault::PadHidden {
                from: s(40.0),
                to: s(44.0),
            },
            Fault::GimbalStuck {
                from: s(10.0),
                to: s(11.0),
            },
            Fault::TelemetryDropout {
                from: s(20.0),
                to: s(21.5),
            },
            Fault::FrameDrop {
                from: s(5.0),
                to: s(6.0),
                probability: 0.3,
            },
            Fault::PadMoved {
                at: s(40.0),
                north_m: 2.0,
                east_m: -3.0,
                yaw_deg: 10.0,
            },
            Fault::StickOverride {
                from: s(30.0),
                to: s(31.0),
                sticks: Sticks {
                    roll: 0.4,
                    ..Sticks::default()
                },
            },
        ]);
        assert!(
            !sched.pad_hidden(s(39.99)) && sched.pad_hidden(s(40.0)) && !sched.pad_hidden(s(44.0))
        );
        assert!(sched.gimbal_stuck(s(10.5)) && !sched.gimbal_stuck(s(11.0)));
        assert!(sched.link_down(s(21.0)) && !sched.link_down(s(19.0)));
        assert_eq!(sched.frame_drop_probability(s(5.5)), 0.3);
        assert_eq!(sched.frame_drop_probability(s(6.5)), 0.0);
        assert_eq!(sched.sticks(s(30.5)).roll, 0.4);
        assert_eq!(sched.sticks(s(31.5)), Sticks::default());
        assert_eq!(sched.pad_moves(s(39.95), s(40.0)), vec![(2.0, -3.0, 10.0)]);
        assert!(
            sched.pad_moves(s(40.0), s(41.0)).is_empty(),
            "a move happens once"
        );
    }
}
