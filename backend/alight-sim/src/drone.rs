//! The airframe and its flight controller: velocity mode with lag and limits, imperfect wind
//! rejection, ground contact, and the flight controller's own landing.
//!
//! Velocity loop: the commanded body velocity is clamped to the flight controller's limits,
//! turned into NED by the heading, and followed with a first-order lag. Wind enters through
//! imperfect rejection: a steady fraction `1 - wind_rejection` of the air's velocity leaks
//! through, plus the part of each gust the loop has not yet adapted to (its wind estimate
//! follows the air with a 1.5 s time constant).
//!
//! Landing (`start_landing`): the flight controller holds horizontal position (a share of the
//! gusts still drifts it, and its position hold wanders and is stirred by its own downwash
//! near the ground: [`LandingDrift`]) unless the joystick's horizontal command moves it,
//! descends at its landing speed, stops at the
//! confirmation height and asks; after `confirm_landing` it descends to the ground, reports
//! on-ground, and stops the motors after a delay.

use crate::aircraft::LandingDrift;
use crate::hardware::FlightSpec;
use crate::scenario::DroneSpec;
use alight_core::Velocity;
use alight_vehicle::FlightStatus;
use nalgebra::Vector3;
use std::time::Duration;

/// The flight controller's landing sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Landing {
    /// No landing in progress.
    Off,
    /// Descending toward the confirmation height.
    Descending,
    /// Hovering at the confirmation height until `confirm_landing`.
    AwaitingConfirmation,
    /// Confirmed: descending to the ground and stopping the motors.
    Confirmed,
}

/// First ground contact after flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    pub time: Duration,
    pub north_m: f64,
    pub east_m: f64,
    pub heading_deg: f64,
    /// Vertical speed at contact, m/s downward.
    pub vertical_speed_mps: f64,
    /// Horizontal speed at contact, m/s.
    pub horizontal_speed_mps: f64,
    /// Horizontal velocity at contact, m/s north and east.
    pub velocity_ne: [f64; 2],
}

/// Adaptation time of the velocity loop's wind estimate.
const WIND_ADAPT_S: f64 = 1.5;

#[derive(Debug, Clone)]
pub struct Drone {
    spec: DroneSpec,
    flight: FlightSpec,
    drift: LandingDrift,
    pub position_ned: Vector3<f64>,
    /// Ground velocity, NED m/s.
    pub velocity_ned: Vector3<f64>,
    /// The velocity loop's own (lagged) velocity, NED m/s, before wind.
    loop_velocity_ned: Vector3<f64>,
    /// What the flight controller's own velocity estimate misses, NE m/s: the aircraft
    /// wanders because its estimate does, so that wander is not in its telemetry (the
    /// downwash's stirring near the ground and the gusts are: they move the aircraft against
    /// its estimate, which sees them).
    unseen_ne: [f64; 2],
    pub heading_deg: f64,
    yaw_rate_dps: f64,
    wind_estimate_ne: [f64; 2],
    pub status: FlightStatus,
    pub landing: Landing,
    /// Velocity commands flown through a position controller (ArduCopter): gusts drift the
    /// aircraft only as they drift the landing's position hold. Off: DJI's joystick velocity
    /// mode, whose velocity loop lets the gust it has not yet adapted to through.
    pub position_controlled: bool,
    /// When the motors stop (set on touchdown of a confirmed landing).
    motors_stop_at: Option<Duration>,
    /// Set once when the landing reaches the confirmation height; taken by the owner.
    pub confirmation_requested: bool,
    pub first_contact: Option<Contact>,
}

impl Drone {
    pub fn new(
        spec: DroneSpec,
        flight: FlightSpec,
        drift: LandingDrift,
        position_ned: Vector3<f64>,
        heading_deg: f64,
    ) -> Self {
        Drone {
            spec,
            flight,
            drift,
            position_ned,
            velocity_ned: Vector3::zeros(),
            loop_velocity_ned: Vector3::zeros(),
            unseen_ne: [0.0; 2],
            heading_deg: alight_core::angle::wrap_deg(heading_deg),
            yaw_rate_dps: 0.0,
            wind_estimate_ne: [0.0; 2],
            status: FlightStatus::InAir,
            landing: Landing::Off,
            position_controlled: false,
            motors_stop_at: None,
            confirmation_requested: false,
            first_contact: None,
        }
    }

    /// Clamp a body command to the flight controller's limits.
    pub fn clamp(&self, v: Velocity) -> Velocity {
        let f = &self.flight;
        let h = v.forward_mps.hypot(v.right_mps);
        let scale = if h > f.max_horizontal_mps {
            f.max_horizontal_mps / h
        } else {
            1.0
        };
        Velocity {
            forward_mps: v.forward_mps * scale,
            right_mps: v.right_mps * scale,
            up_mps: v.up_mps.clamp(-f.max_down_mps, f.max_up_mps),
            yaw_rate_dps: v
                .yaw_rate_dps
                .clamp(-f.max_yaw_rate_dps, f.max_yaw_rate_dps),
        }
    }

    /// Height above the ground below, m.
    pub fn height_above(&self, ground_m: f64) -> f64 {
        -self.position_ned.z - ground_m
    }

    /// Begin the flight controller's landing.
    pub fn start_landing(&mut self) {
        if self.landing == Landing::Off && self.status == FlightStatus::InAir {
            self.landing = Landing::Descending;
        }
    }

    /// Confirm the landing. Accepted while a landing is in progress.
    pub fn confirm_landing(&mut self) -> bool {
        match self.landing {
            Landing::Off => false,
            _ => {
                self.landing = Landing::Confirmed;
                true
            }
        }
    }

    /// Disarm: the motors stop at once. Only on the ground (a flight controller refuses to
    /// disarm in the air without being forced, and nothing here forces it). True when they
    /// stopped.
    pub fn disarm(&mut self) -> bool {
        if self.status == FlightStatus::OnGround {
            self.status = FlightStatus::Stopped;
            self.velocity_ned = Vector3::zeros();
            self.loop_velocity_ned = Vector3::zeros();
            true
        } else {
            false
        }
    }

    /// Leave the landing sequence (the pilot took over); the aircraft hovers.
    pub fn cancel_landing(&mut self) {
        if self.status == FlightStatus::InAir {
            self.landing = Landing::Off;
        }
    }

    /// Advance by `dt` with body command `command` (ignored while the flight controller lands),
    /// air velocity `wind_ne` and `ground_m`, the ground height under the drone.
    pub fn advance(
        &mut self,
        now: Duration,
        dt: Duration,
        command: Velocity,
        wind_ne: [f64; 2],
        ground_m: f64,
    ) {
        let dts = dt.as_secs_f64();
        if dts <= 0.0 {
            return;
        }
        if let Some(at) = self.motors_stop_at {
            if now >= at {
                self.status = FlightStatus::Stopped;
            }
        }
        if self.status == FlightStatus::Stopped {
            self.velocity_ned = Vector3::zeros();
            self.loop_velocity_ned = Vector3::zeros();
            return;
        }
        let height = self.height_above(ground_m);
        // The joystick command in NED: the whole of it outside a landing; during one, its
        // horizontal part (the flight controller descends at its own speed, and the pilot's or
        // the payload's horizontal sticks still move it, as on DJI's auto-landing).
        let c = self.clamp(command);
        let (s, co) = self.heading_deg.to_radians().sin_cos();
        let commanded = Vector3::new(
            c.forward_mps * co - c.right_mps * s,
            c.forward_mps * s + c.right_mps * co,
            -c.up_mps,
        );
        let horizontal = |down_mps: f64| Vector3::new(commanded.x, commanded.y, down_mps);
        let (target, yaw_rate) = match self.landing {
            Landing::Off => (commanded, c.yaw_rate_dps),
            Landing::Descending => {
                // Brake one lag time early so the descent stops at the confirmation height.
                let braking =
                    self.flight.landing_speed_mps * self.spec.velocity_time_constant.as_secs_f64();
                if height <= self.flight.landing_confirm_height_m + braking {
                    self.landing = Landing::AwaitingConfirmation;
                    self.confirmation_requested = true;
                    (horizontal(0.0), 0.0)
                } else {
                    (horizontal(self.flight.landing_speed_mps), 0.0)
                }
            }
            Landing::AwaitingConfirmation => (horizontal(0.0), 0.0),
            Landing::Confirmed => (horizontal(self.flight.landing_speed_mps), 0.0),
        };
        // On the ground with motors running, only a climb command lifts off.
        if self.status == FlightStatus::OnGround {
            if target.z < -1e-6 && self.landing == Landing::Off {
                self.status = FlightStatus::InAir;
            } else {
                self.velocity_ned = Vector3::zeros();
                self.loop_velocity_ned = Vector3::zeros();
                return;
            }
        }
        let a = 1.0 - (-dts / self.spec.velocity_time_constant.as_secs_f64()).exp();
        self.loop_velocity_ned += (target - self.loop_velocity_ned) * a;
        self.yaw_rate_dps += (yaw_rate - self.yaw_rate_dps) * a;

        let aw = 1.0 - (-dts / WIND_ADAPT_S).exp();
        for (est, w) in self.wind_estimate_ne.iter_mut().zip(wind_ne) {
            *est += (w - *est) * aw;
        }
        let transient = [
            wind_ne[0] - self.wind_estimate_ne[0],
            wind_ne[1] - self.wind_estimate_ne[1],
        ];
        // The flight controller's velocity estimate errs (it wanders), in velocity mode and
        // in its landing's position hold alike; it does not see its own error.
        let wander = self.drift.advance(dt, height);
        self.unseen_ne = self.drift.hold_ne();
        let push = if self.landing == Landing::Off && !self.position_controlled {
            let g = self.spec.wind_rejection;
            [
                (1.0 - g) * wind_ne[0] + g * transient[0] + wander[0],
                (1.0 - g) * wind_ne[1] + g * transient[1] + wander[1],
            ]
        } else {
            // A position hold (the landing's, or a position controller flying the velocity
            // commands): a share of the gusts drifts it.
            let k = self.drift.gust_share();
            [k * transient[0] + wander[0], k * transient[1] + wander[1]]
        };
        self.velocity_ned = self.loop_velocity_ned + Vector3::new(push[0], push[1], 0.0);
        self.position_ned += self.velocity_ned * dts;
        self.heading_deg = alight_core::angle::wrap_deg(self.heading_deg + self.yaw_rate_dps * dts);

        // Ground contact: the skids stop at the ground.
        if self.height_above(ground_m) <= 0.0 {
            let vertical_speed = self.velocity_ned.z.max(0.0);
            let velocity_ne = [self.velocity_ned.x, self.velocity_ned.y];
            let horizontal_speed = velocity_ne[0].hypot(velocity_ne[1]);
            self.position_ned.z = -ground_m;
            self.velocity_ned = Vector3::zeros();
            self.loop_velocity_ned = Vector3::zeros();
            self.yaw_rate_dps = 0.0;
            self.status = FlightStatus::OnGround;
            if self.first_contact.is_none() {
                self.first_contact = Some(Contact {
                    time: now + dt,
                    north_m: self.position_ned.x,
                    east_m: self.position_ned.y,
                    heading_deg: self.heading_deg,
                    vertical_speed_mps: vertical_speed,
                    horizontal_speed_mps: horizontal_speed,
                    velocity_ne,
                });
            }
            if self.landing == Landing::Confirmed && self.motors_stop_at.is_none() {
                self.motors_stop_at = Some(now + dt + self.flight.motor_stop_delay);
            }
        }
    }

    /// The velocity the flight controller reports, NED m/s: the ground velocity less what its
    /// own estimate misses (the landing's position-hold wander).
    pub fn reported_velocity_ned(&self) -> Vector3<f64> {
        self.velocity_ned - Vector3::new(self.unseen_ne[0], self.unseen_ne[1], 0.0)
    }

    /// The velocity loop's own velocity, NED m/s: what the thrust accelerates (the wind's push
    /// on top of it is kinematic, so its steps carry no attitude).
    pub fn loop_velocity_ned(&self) -> Vector3<f64> {
        self.loop_velocity_ned
    }

    pub fn motors_stopped(&self) -> bool {
        self.status == FlightStatus::Stopped
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aircraft::LandingTruth;
    use crate::hardware::Hardware;
    use crate::scenario::{Conditions, DroneSpec};

    fn spec() -> DroneSpec {
        DroneSpec {
            skid_width_m: 0.6,
            skid_length_m: 0.45,
            velocity_time_constant: Duration::from_millis(400),
            wind_rejection: 0.98,
            heat_radius_m: 0.35,
            reflection_spread_deg: 1.5,
        }
    }

    fn drone(alt: f64, heading: f64) -> Drone {
        Drone::new(
            spec(),
            Hardware::h20t().flight,
            LandingDrift::new(LandingTruth::of(Conditions::Ideal), 0),
            Vector3::new(0.0, 0.0, -alt),
            heading,
        )
    }

    const DT: Duration = Duration::from_millis(10);

    fn run(
        d: &mut Drone,
        seconds: f64,
        cmd: Velocity,
        wind: [f64; 2],
        ground: f64,
        t: &mut Duration,
    ) {
        for _ in 0..(seconds / DT.as_secs_f64()).round() as usize {
            d.advance(*t, DT, cmd, wind, ground);
            *t += DT;
        }
    }

    fn fwd(v: f64) -> Velocity {
        Velocity {
            forward_mps: v,
            ..Velocity::ZERO
        }
    }

    #[test]
    fn velocity_follows_command_with_first_order_lag() {
        let mut d = drone(20.0, 90.0);
        let mut t = Duration::ZERO;
        // After one time constant: 1 - 1/e of the step.
        run(&mut d, 0.4, fwd(2.0), [0.0; 2], 0.0, &mut t);
        let east = d.velocity_ned.y;
        assert!((east - 2.0 * (1.0 - (-1f64).exp())).abs() < 0.02, "{east}");
        assert!(d.velocity_ned.x.abs() < 1e-9, "heading 90: forward is east");
        run(&mut d, 3.0, fwd(2.0), [0.0; 2], 0.0, &mut t);
        assert!((d.velocity_ned.y - 2.0).abs() < 1e-3);
    }

    #[test]
    fn commands_are_clamped_to_flight_controller_limits() {
        let d = drone(20.0, 0.0);
        let c = d.clamp(Velocity {
            forward_mps: 30.0,
            right_mps: 40.0,
            up_mps: -9.0,
            yaw_rate_dps: 500.0,
        });
        assert!((c.forward_mps.hypot(c.right_mps) - 15.0).abs() < 1e-9);
        assert!((c.forward_mps / c.right_mps - 0.75).abs() < 1e-9);
        assert_eq!((c.up_mps, c.yaw_rate_dps), (-5.0, 100.0));
    }

    #[test]
    fn wind_pushes_a_hovering_drone() {
        let mut d = drone(20.0, 0.0);
        let mut t = Duration::ZERO;
        // A sudden 5 m/s wind from the west: a transient push east, then a small steady leak.
        run(&mut d, 0.5, Velocity::ZERO, [0.0, 5.0], 0.0, &mut t);
        let early = d.velocity_ned.y;
        run(&mut d, 20.0, Velocity::ZERO, [0.0, 5.0], 0.0, &mut t);
        let steady = d.velocity_ned.y;
        assert!(early > 2.0, "{early}");
        assert!((steady - 0.1).abs() < 0.01, "{steady}");
        assert!(d.position_ned.y > 3.0, "{:?}", d.position_ned);
    }

    #[test]
    fn a_position_controller_lets_only_the_holds_share_of_a_gust_through() {
        // The same sudden 5 m/s wind: ArduCopter's position controller flies the (zero)
        // velocity command, so the drone drifts as the landing's position hold does (2 % of
        // the transient in ideal conditions), with no steady leak.
        let mut d = drone(20.0, 0.0);
        d.position_controlled = true;
        let mut t = Duration::ZERO;
        run(&mut d, 0.5, Velocity::ZERO, [0.0, 5.0], 0.0, &mut t);
        let early = d.velocity_ned.y;
        run(&mut d, 20.0, Velocity::ZERO, [0.0, 5.0], 0.0, &mut t);
        assert!(early > 0.0 && early < 0.1, "{early}");
        assert!(d.velocity_ned.y.abs() < 1e-3, "{}", d.velocity_ned.y);
        assert!(d.position_ned.y < 0.15, "{:?}", d.position_ned);
        // And it still flies what it is told.
        run(&mut d, 3.0, fwd(2.0), [0.0, 5.0], 0.0, &mut t);
        assert!(
            (d.velocity_ned.x - 2.0).abs() < 1e-2,
            "{:?}",
            d.velocity_ned
        );
    }

    #[test]
    fn disarm_stops_the_motors_on_the_ground_only() {
        let mut d = drone(1.0, 0.0);
        assert!(!d.disarm(), "no disarm in the air");
        assert_eq!(d.status, FlightStatus::InAir);
        let mut t = Duration::ZERO;
        let down = Velocity {
            up_mps: -1.0,
            ..Velocity::ZERO
        };
        run(&mut d, 3.0, down, [0.0; 2], 0.0, &mut t);
        assert_eq!(d.status, FlightStatus::OnGround);
        assert!(d.disarm());
        assert!(d.motors_stopped());
    }

    #[test]
    fn ground_stops_descent_and_records_contact() {
        let mut d = drone(2.0, 0.0);
        let mut t = Duration::ZERO;
        let down = Velocity {
            up_mps: -1.0,
            ..Velocity::ZERO
        };
        run(&mut d, 6.0, down, [0.0; 2], 0.5, &mut t);
        assert!((d.position_ned.z + 0.5).abs() < 1e-12);
        assert_eq!(d.status, FlightStatus::OnGround);
        let c = d.first_contact.unwrap();
        assert!(c.vertical_speed_mps > 0.9 && c.time > Duration::from_millis(1400));
        // Motors keep running without a landing; a climb command lifts off again.
        let up = Velocity {
            up_mps: 1.0,
            ..Velocity::ZERO
        };
        run(&mut d, 1.0, up, [0.0; 2], 0.5, &mut t);
        assert_eq!(d.status, FlightStatus::InAir);
        assert!(d.height_above(0.5) > 0.3);
    }

    #[test]
    fn flight_controller_landing_asks_confirmation_then_stops_motors() {
        let mut d = drone(5.0, 0.0);
        let mut t = Duration::ZERO;
        d.start_landing();
        // The landing descends at its own speed whatever the joystick's vertical command.
        let climb = Velocity {
            up_mps: 2.0,
            ..Velocity::ZERO
        };
        run(&mut d, 10.0, climb, [0.0, 3.0], 0.0, &mut t);
        assert_eq!(d.landing, Landing::AwaitingConfirmation);
        assert!(d.confirmation_requested);
        let h = d.height_above(0.0);
        assert!((h - 0.5).abs() < 0.1, "{h}");
        assert_eq!(d.status, FlightStatus::InAir);
        // Position held: far less drift than the wind would cause.
        assert!(d.position_ned.xy().norm() < 0.3, "{:?}", d.position_ned);
        assert!(d.confirm_landing());
        run(&mut d, 1.5, Velocity::ZERO, [0.0, 3.0], 0.0, &mut t);
        assert_eq!(d.status, FlightStatus::OnGround);
        run(&mut d, 1.0, Velocity::ZERO, [0.0, 3.0], 0.0, &mut t);
        assert_eq!(d.status, FlightStatus::Stopped);
        assert!(d.motors_stopped());
        let p = d.position_ned;
        run(&mut d, 2.0, fwd(2.0), [0.0, 5.0], 0.0, &mut t);
        assert_eq!(d.position_ned, p, "stopped motors: nothing moves");
    }

    #[test]
    fn the_joystick_moves_the_landing_aircraft_horizontally_only() {
        let mut d = drone(5.0, 90.0);
        let mut t = Duration::ZERO;
        d.start_landing();
        // Heading east, 0.5 m/s forward for 2 s: about 1 m east (less the lag), while the
        // descent goes on at the landing speed.
        run(&mut d, 2.0, fwd(0.5), [0.0, 0.0], 0.0, &mut t);
        let p = d.position_ned;
        assert!(p.x.abs() < 0.05 && (0.6..1.0).contains(&p.y), "{p:?}");
        assert!(d.height_above(0.0) < 4.0, "{}", d.height_above(0.0));
        assert_eq!(d.landing, Landing::Descending);
        // With the stick centred, the position holds again.
        run(&mut d, 2.0, Velocity::ZERO, [0.0, 0.0], 0.0, &mut t);
        let q = d.position_ned;
        assert!((q.y - p.y) < 0.3, "{q:?}");
        run(&mut d, 1.0, Velocity::ZERO, [0.0, 0.0], 0.0, &mut t);
        assert!((d.position_ned.y - q.y).abs() < 0.01);
    }

    #[test]
    fn the_flight_controllers_wander_is_not_in_the_reported_velocity() {
        let truth = LandingTruth {
            ground_effect_height_m: 0.0,
            ..LandingTruth::of(Conditions::Realistic)
        };
        let mut d = Drone::new(
            spec(),
            Hardware::h20t().flight,
            LandingDrift::new(truth, 7),
            Vector3::new(0.0, 0.0, -20.0),
            0.0,
        );
        let mut t = Duration::ZERO;
        // No wind, no command: in velocity mode and in the landing alike the aircraft wanders,
        // and its telemetry says it is still.
        for landing in [false, true] {
            if landing {
                d.start_landing();
            }
            run(&mut d, 5.0, Velocity::ZERO, [0.0, 0.0], 0.0, &mut t);
            assert!(d.velocity_ned.xy().norm() > 1e-3, "{:?}", d.velocity_ned);
            assert!(d.reported_velocity_ned().xy().norm() < 1e-6);
        }
        assert!(d.position_ned.xy().norm() > 1e-3);
    }

    #[test]
    fn confirm_without_landing_is_refused() {
        let mut d = drone(5.0, 0.0);
        assert!(!d.confirm_landing());
    }
}
