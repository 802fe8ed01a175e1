//! Zoom policies (none / out / auto) and wide <-> zoom stream switching (SPEC §5).
//!
//! # Switch points, derived from the fields of view
//! A pad of ground area `P` seen along the same ray fills `S = P / A` of a frame whose footprint
//! there is `A`, and `A` is proportional to `tan(FOV_u / 2) tan(FOV_v / 2)`. So switching the
//! stream with the pad in view scales its area fraction by a fixed factor
//! ([`SensorModel::frame_area_at_unit_distance`](crate::SensorModel::frame_area_at_unit_distance)).
//! With
//!
//! `r = tan(FOVu_zoom(Zmin)/2) tan(FOVv_zoom(Zmin)/2) / (tan(FOVu_wide/2) tan(FOVv_wide/2))`
//!
//! (`r < 1`: the zoom sensor at its lowest factor sees less than the wide one):
//! - zoom -> wide: on the zoom sensor at `Zmin` with `S > S_hi` (zooming out is exhausted). The
//!   pad then fills `S_wide = S r > S_hi r`.
//! - wide -> zoom: on wide with `S_wide < S_hi r m` (`m` = `switch_margin`). The pad then
//!   fills `S = S_wide / r < S_hi m` of the zoom frame at `Zmin`: inside the band, a factor `m`
//!   below its top, so the zoom side does not switch straight back.
//!
//! The two points differ by the factor `1 / m` in `S_wide`, and a switch can only be undone
//! after the pad's area has changed by that factor (a real approach or climb). H20T: `r` =
//! 0.151 (both streams 16:9), so zoom -> wide above 0.0325 puts the pad at >= 0.0049 of the wide frame and wide ->
//! zoom happens below 0.00245 (the flight-tested 0.01 sat above the switch-in value: the
//! stream could flip on every frame).
//!
//! The derivation assumes the zoom sensor is at `Zmin` when switched to, which holds when
//! alight left it there; were it not, auto zoom corrects it from the first detection.
//!
//! # Keeping the pad in the frame (a departure from SPEC §5's area-only band)
//! SPEC's auto zoom reads only the pad's area. With the gimbal tracking the pad that is enough,
//! as the pad stays near the centre. With the gimbal pointing straight down (Yaw and Horizontal
//! Alignment, Descent) the pad sits up to `Theta_a` = 3 deg off the axis, and the zoom sensor's
//! half field is 1.4 deg at Z = 12: area-only zoom puts the pad out of the frame, and the
//! realistic table lost 5 of 11 visual landings there. So the pad's position in the frame
//! ([`FrameEdges::reach`], 0 at the centre, 1 at the edge of the narrower field, read at the
//! zoom factor of now) also bounds the zoom: in only while it is within `zoom_in_within`, out
//! once it is beyond `zoom_out_beyond` (at the lowest factor: to the wide stream), and Yaw
//! Alignment zooms out before it turns the gimbal down until the pad will be inside the frame
//! it turns to ([`FrameEdges::nadir_fits`]). Zooming out that far can shrink a distant pad below
//! what the detector reads (at 100 m, a pad 2.8 deg from nadir fits the zoom frame only at
//! Z = 3.1, where a 1 m pad is 54 px across and was lost on the realistic table), so Approach
//! hands over to Yaw Alignment only where the pad will fill at least `area_low /
//! switch_margin` of the frame it fits in; until then the aircraft approaches on, which
//! brings the pad nearer nadir.
//!
//! # How far to zoom out (a departure from SPEC §5's "to the lowest factor")
//! Zoom Out 1 and 2 zoom out to find a pad that left the frame. At long range the lowest factor
//! shrinks the pad below what the detector reads (a 1 m pad 100 m away is 36 px across at
//! Z = 2), and the search that follows at that factor never finds it (the realistic table's
//! visual failures). So zooming out stops where the pad last seen on the zoom sensor would
//! still fill `area_low` of the frame; a large pad still goes to the lowest factor.

use crate::camera::{CameraRig, Sensor};
use crate::command::{StreamSwitch, ZoomAction};
use crate::geometry::{pixel_of_offset, OffsetAngles};
use crate::observation::{Observation, PadDetection};
use crate::policy::params::ZoomBand;
use std::time::Duration;

/// How close (in zoom-factor units) the reported zoom must be to a limit to count as at it: the
/// lens reports a float that need not equal the range end exactly.
pub const ZOOM_LIMIT_TOLERANCE: f64 = 0.01;

/// Which zoom policy a state runs (SPEC §5 control-signal table).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZoomPolicy {
    /// Leave the zoom unchanged (a zoom still moving is stopped once).
    None,
    /// Zoom out toward the zoom sensor's lowest factor, then stop; no wider than leaves the
    /// pad last seen on it `area_low` of the frame (see the module doc).
    Out,
    /// Keep `S_p` inside the band, preferring no change; switch wide <-> zoom at the edges.
    Auto,
}

/// The stream switch points, in area fraction (see the module doc for the derivation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchPoints {
    /// `r`: the zoom frame's footprint at `Zmin` over the wide frame's.
    pub frame_area_ratio: f64,
    /// Switch zoom -> wide when on the zoom sensor at `Zmin` with `S_p` above this (`S_hi`).
    pub zoom_to_wide_above: f64,
    /// Switch wide -> zoom when on the wide sensor with `S_p` below this (`S_hi r m`).
    pub wide_to_zoom_below: f64,
}

impl SwitchPoints {
    pub fn derive(camera: &CameraRig, band: &ZoomBand) -> SwitchPoints {
        let (zoom_min, _) = camera.zoom.zoom_range();
        let r = camera.zoom.frame_area_at_unit_distance(zoom_min)
            / camera.wide.frame_area_at_unit_distance(1.0);
        SwitchPoints {
            frame_area_ratio: r,
            zoom_to_wide_above: band.area_high,
            wide_to_zoom_below: band.area_high * r * band.switch_margin,
        }
    }
}

/// Where a direction falls in each sensor's frame, from the camera's intrinsics.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameEdges {
    camera: CameraRig,
}

impl FrameEdges {
    pub fn new(camera: &CameraRig) -> FrameEdges {
        FrameEdges {
            camera: camera.clone(),
        }
    }

    /// How far toward the frame's edge a direction at `offset` from the axis lands on `sensor`
    /// at factor `zoom`: 0 at the centre, 1 on the edge (on the axis whose edge is nearer, in
    /// pixels, distortion included), above 1 outside the frame. NaN for a NaN offset.
    pub fn reach(&self, sensor: Sensor, zoom: f64, offset: OffsetAngles) -> f64 {
        let model = self.camera.sensor(sensor);
        let (u, v) = pixel_of_offset(model, zoom, offset);
        let (half_w, half_h) = (
            f64::from(model.width_px) / 2.0,
            f64::from(model.height_px) / 2.0,
        );
        let (ru, rv) = ((u - half_w).abs() / half_w, (v - half_h).abs() / half_h);
        if ru.is_nan() || rv.is_nan() {
            f64::NAN
        } else {
            ru.max(rv)
        }
    }

    /// The reach ([`FrameEdges::reach`]) of the farthest corner of a level pad seen `offset`
    /// from the axis of a camera pointing down, filling `area_fraction` of `sensor`'s frame at
    /// `zoom` (its side on the plane one unit below is `sqrt(S_p A)`, its edges along the
    /// frame's after Yaw Alignment). NaN for NaN inputs.
    pub fn pad_reach(
        &self,
        sensor: Sensor,
        zoom: f64,
        offset: OffsetAngles,
        area_fraction: f64,
    ) -> f64 {
        let area = self.camera.sensor(sensor).frame_area_at_unit_distance(zoom);
        let half = 0.5 * (area_fraction * area).sqrt();
        let (u, v) = (
            offset.phi_u_deg.to_radians().tan(),
            offset.theta_v_deg.to_radians().tan(),
        );
        let corner = |du: f64, dv: f64| {
            self.reach(
                sensor,
                zoom,
                OffsetAngles {
                    phi_u_deg: (u + du).atan().to_degrees(),
                    theta_v_deg: (v + dv).atan().to_degrees(),
                },
            )
        };
        [(-half, -half), (-half, half), (half, -half), (half, half)]
            .into_iter()
            .map(|(du, dv)| corner(du, dv))
            .fold(
                0.0,
                |worst: f64, r| if r.is_nan() { f64::NAN } else { worst.max(r) },
            )
    }

    /// Whether a pad `theta_deg` from nadir, in any direction, lands within `within` of the way
    /// to the edge of `sensor`'s frame at `zoom` once the camera points straight down (the
    /// worst direction is along the narrower field, and a diagonal one reaches no farther).
    pub fn nadir_fits(&self, sensor: Sensor, zoom: f64, theta_deg: f64, within: f64) -> bool {
        self.nadir_reach(sensor, zoom, theta_deg) < within
    }

    /// The reach ([`FrameEdges::reach`]) of a pad `theta_deg` from nadir, in the worst
    /// direction, once the camera points straight down.
    pub fn nadir_reach(&self, sensor: Sensor, zoom: f64, theta_deg: f64) -> f64 {
        let along = |phi_u_deg: f64, theta_v_deg: f64| {
            self.reach(
                sensor,
                zoom,
                OffsetAngles {
                    phi_u_deg,
                    theta_v_deg,
                },
            )
        };
        along(theta_deg, 0.0).max(along(0.0, theta_deg))
    }
}

/// Descent goes on while the pad's farthest corner lies within this of the way from the frame's
/// centre to its edge ([`ZoomControl::pad_in_frame`]): the detector reads only a whole tag.
pub const DESCENT_PAD_WITHIN: f64 = 0.95;

/// The share of the zoom sensor's frame at factor `zoom` that the pad of `d` (seen on the zoom
/// sensor at its own factor) fills: `S_p` scales with the square of the factor.
fn area_at_zoom(d: &PadDetection, zoom: f64) -> f64 {
    if d.zoom > 0.0 && zoom > 0.0 {
        d.area_fraction * (zoom / d.zoom).powi(2)
    } else {
        d.area_fraction
    }
}

/// The wide stream switches to the zoom stream only after the pad has fitted it (small enough,
/// and within `zoom_in_within` of the zoom frame's centre at its lowest factor) for this long
/// without a break. A switch costs about a second without frames (the stream restarts); in
/// gusty wind the pad wanders across the frame faster than that, and a switch on the first
/// fitting frame flipped wide -> zoom -> wide every second or two until the pad was lost.
pub const ZOOM_IN_DWELL: Duration = Duration::from_secs(3);

/// The zoom and stream part of the policy: remembers whether a continuous zoom is running (so it
/// can be stopped exactly once) and when a stream switch was last requested (so detections from
/// before it are not acted on again).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct ZoomControl {
    band: ZoomBand,
    points: SwitchPoints,
    zoom_min: f64,
    zoom_max: f64,
    /// A continuous `In` or `Out` was sent and no `Stop` since.
    zooming: bool,
    /// When the last stream switch was requested.
    switch_requested_at: Option<Duration>,
    /// Since when the pad on the wide stream has fitted the zoom stream without a break
    /// ([`ZOOM_IN_DWELL`]).
    zoom_fits_since: Option<Duration>,
    edges: FrameEdges,
}

impl ZoomControl {
    pub(crate) fn new(camera: &CameraRig, band: ZoomBand) -> ZoomControl {
        let (zoom_min, zoom_max) = camera.zoom.zoom_range();
        ZoomControl {
            band,
            points: SwitchPoints::derive(camera, &band),
            zoom_min,
            zoom_max,
            zooming: false,
            switch_requested_at: None,
            zoom_fits_since: None,
            edges: FrameEdges::new(camera),
        }
    }

    pub(crate) fn points(&self) -> SwitchPoints {
        self.points
    }

    /// How far zooming out goes: the factor at which the pad last seen on the zoom sensor
    /// (however long ago) would fill `area_low` of the frame, not below the lowest factor; the
    /// lowest factor when the pad was not last seen on the zoom sensor (see the module doc).
    pub(crate) fn out_floor(&self, obs: &Observation) -> f64 {
        match &obs.detection {
            Some(d) if d.sensor == Sensor::Zoom && d.area_fraction > 0.0 => (d.zoom
                * (self.band.area_low / d.area_fraction).sqrt())
            .clamp(self.zoom_min, self.zoom_max),
            _ => self.zoom_min,
        }
    }

    /// Whether the whole pad of `d` lies within [`DESCENT_PAD_WITHIN`] of the way to the edge
    /// of its frame (read with its offset of now): Descent corrects a pad that drifts off
    /// nadir without stopping as long as the detector can still read all of it.
    pub(crate) fn pad_in_frame(&self, d: &PadDetection) -> bool {
        self.edges
            .pad_reach(d.sensor, d.zoom, d.offset, d.area_fraction)
            < DESCENT_PAD_WITHIN
    }

    /// Whether the zoom sensor is at its lowest factor.
    fn at_min(&self, zoom: f64) -> bool {
        zoom <= self.zoom_min + ZOOM_LIMIT_TOLERANCE
    }

    /// Whether the pad of `d` will be inside the streaming frame, within `zoom_in_within` of
    /// the way to its edge, once the gimbal points straight down; also when zooming out can do
    /// no more (a fixed lens, or the zoom sensor at its lowest factor).
    pub(crate) fn nadir_in_frame(&self, obs: &Observation, d: &PadDetection) -> bool {
        match obs.sensor {
            Some(Sensor::Zoom) if !self.at_min(obs.zoom) => self.edges.nadir_fits(
                Sensor::Zoom,
                obs.zoom,
                d.theta_deg,
                self.band.zoom_in_within,
            ),
            _ => true,
        }
    }

    /// Whether the gimbal may turn down over the pad of `d`: once it points down, the pad will
    /// be inside the streaming frame (within `zoom_in_within` of the way to its edge) at the
    /// zoom factor of now, or at a lower one that still leaves the pad `area_low /
    /// switch_margin` of the frame (inside the band by the margin a stream switch keeps).
    /// Zooming out further would shrink a distant pad below what the detector reads; the
    /// aircraft approaches on instead, and the pad comes nearer nadir. The focal length a
    /// direction's reach scales with is proportional to the factor (distortion aside).
    pub(crate) fn may_turn_down(&self, obs: &Observation, d: &PadDetection) -> bool {
        let within = self.band.zoom_in_within;
        let Some(sensor) = obs.sensor else {
            return false;
        };
        let zoom = obs.zoom;
        if self.edges.nadir_fits(sensor, zoom, d.theta_deg, within) {
            return true;
        }
        if sensor != Sensor::Zoom || d.sensor != Sensor::Zoom {
            return false;
        }
        let fit_zoom = zoom * within / self.edges.nadir_reach(Sensor::Zoom, zoom, d.theta_deg);
        let area_then = area_at_zoom(d, fit_zoom);
        fit_zoom >= self.zoom_min && area_then >= self.band.area_low / self.band.switch_margin
    }

    /// The caller sent `ZoomAction::Stop` itself (hover).
    /// A new flight: no zoom in progress, no switch requested, no dwell under way.
    pub(crate) fn forget_flight(&mut self) {
        self.zooming = false;
        self.switch_requested_at = None;
        self.zoom_fits_since = None;
    }

    pub(crate) fn note_stopped(&mut self) {
        self.zooming = false;
    }

    /// This tick's zoom action and stream request under `policy`. `det` is the present
    /// detection, if any.
    pub(crate) fn decide(
        &mut self,
        policy: ZoomPolicy,
        obs: &Observation,
        det: Option<&PadDetection>,
        now: Duration,
    ) -> (ZoomAction, Option<StreamSwitch>) {
        let zoom = obs.zoom;
        // The wait for a switch to zoom runs only through consecutive ticks of the wide
        // stream's auto zoom: any other tick (another policy, another sensor) breaks it.
        let fitted_since = self.zoom_fits_since.take();
        let at_min = self.at_min(zoom);
        let at_max = zoom >= self.zoom_max - ZOOM_LIMIT_TOLERANCE;
        let band = self.band;
        match (policy, obs.sensor) {
            (ZoomPolicy::None, _) => (self.stop(), None),
            (ZoomPolicy::Out, Some(Sensor::Zoom))
                if !at_min && zoom > self.out_floor(obs) + ZOOM_LIMIT_TOLERANCE =>
            {
                (self.drive(ZoomAction::Out), None)
            }
            (ZoomPolicy::Out, _) => (self.stop(), None),
            (ZoomPolicy::Auto, Some(Sensor::Zoom)) => match self.current(obs, det) {
                // Where the pad is now on the frame of now (its offset is carried to the
                // camera axis of now, and the factor is the one reported now), and how much of
                // it it fills there: S_p scales with the square of the factor, and the frame
                // was captured at its own (a second ago, mid-zoom, the pad filled far more of a
                // frame at a longer focal length than it does now; read unscaled, a zoom-out
                // ending at the lowest factor sent a pad that fitted it to the wide stream, too
                // small there to be read).
                Some(d) => {
                    let s = area_at_zoom(d, zoom);
                    let reach = self.edges.reach(Sensor::Zoom, zoom, d.offset);
                    let leaving = reach > band.zoom_out_beyond;
                    if s < band.area_low && reach < band.zoom_in_within && !at_max {
                        (self.drive(ZoomAction::In), None)
                    } else if (s > band.area_high || leaving) && !at_min {
                        (self.drive(ZoomAction::Out), None)
                    } else if s > self.points.zoom_to_wide_above || leaving {
                        (self.stop(), self.request(Sensor::Wide, now))
                    } else {
                        (self.stop(), None)
                    }
                }
                None => (self.stop(), None),
            },
            (ZoomPolicy::Auto, Some(Sensor::Wide)) => {
                let fits = self.current(obs, det).is_some_and(|d| {
                    d.area_fraction < self.points.wide_to_zoom_below
                        && self.edges.reach(Sensor::Zoom, self.zoom_min, d.offset)
                            < band.zoom_in_within
                });
                self.zoom_fits_since = fits.then(|| fitted_since.unwrap_or(now));
                match self.zoom_fits_since {
                    Some(since) if now.saturating_sub(since) >= ZOOM_IN_DWELL => {
                        self.zoom_fits_since = None;
                        (self.stop(), self.request(Sensor::Zoom, now))
                    }
                    _ => (self.stop(), None),
                }
            }
            // IR has no optical zoom and is never switched away from by the policy.
            (ZoomPolicy::Auto, Some(Sensor::Ir) | None) => (self.stop(), None),
        }
    }

    /// The present detection if it comes from the streaming sensor and was captured after the
    /// last stream request (a frame from before a switch says nothing about after it).
    fn current<'a>(
        &self,
        obs: &Observation,
        det: Option<&'a PadDetection>,
    ) -> Option<&'a PadDetection> {
        let d = det?;
        let after_switch = match self.switch_requested_at {
            Some(t) => d.captured_at > t,
            None => true,
        };
        (Some(d.sensor) == obs.sensor && after_switch).then_some(d)
    }

    fn drive(&mut self, action: ZoomAction) -> ZoomAction {
        self.zooming = true;
        action
    }

    fn stop(&mut self) -> ZoomAction {
        if std::mem::take(&mut self.zooming) {
            ZoomAction::Stop
        } else {
            ZoomAction::None
        }
    }

    fn request(&mut self, to: Sensor, now: Duration) -> Option<StreamSwitch> {
        self.switch_requested_at = Some(now);
        Some(StreamSwitch { to })
    }
}
