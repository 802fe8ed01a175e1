//! Region-of-interest tracking: once the pad is found, the next frame is searched only around
//! the pad's predicted position, at full resolution while the pad is small and decimated as it
//! grows (so the decimated pad keeps about the same size in pixels), and the whole frame is
//! searched again when the region comes up empty.
//!
//! A region is searched by the same detector retuned ([`Detector::retune`]; one set of
//! family decode tables, about 95 MB for tagCustom48h12): one thread (a region is too small
//! to pay for the library's worker pool, which the library rebuilds when the thread count
//! changes, so only on a switch between region and whole frame) and edge refinement on (it
//! snaps the decimated quad's edges to the full-resolution gradients, so a region decimated
//! by 4 keeps the corner accuracy of full resolution for the cost of a walk along four
//! edges).
//!
//! The prediction moves the last detection by the change of gimbal and zoom between the two
//! frames (each corner turned into offset angles with the sensor model at the old zoom, shifted
//! by the gimbal's change, and projected back at the new zoom). Without a camera model the
//! corners are scaled about the image centre by the zoom ratio. The drone's own motion is left
//! to the margin.
//!
//! The library reads the region in place: the `image_u8_t` points into the frame's buffer at
//! the region's offset with the frame's stride (no copy). Detections are mapped back to
//! full-frame pixels (corners, centres, homographies) and `S_p` is relative to the full frame.
//!
//! # Copies of the pad
//! Two copies of the pad's tags in view (a decoy, another aircraft's pad) look the same; only
//! where they are tells them apart. The tracker remembers where it last saw the pad (after a
//! loss too) and asks the detector for the copy nearest its predicted place, so the followed
//! pad is kept when a larger copy comes into view. A lone copy elsewhere is still reported as
//! the pad: telling it from the pad itself needs the aircraft's own motion (a turn of the
//! heading moves the pad across a zoomed frame by more than a decoy two pad sides away), which
//! frames do not carry; that is the loop's part.

use crate::detector::{Detector, FrameDetections, GrayView, PadObservation, TagDetection};
use crate::VisionError;
use alight_core::geometry::{offset_angles, pixel_area_fraction, pixel_of_offset};
use alight_core::{CameraRig, DetectorSettings, GimbalAngles, OffsetAngles, PadLayout, Sensor};
use alight_vehicle::Frame;
use std::time::{Duration, Instant};

/// How the tracker sizes its region of interest and searches it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerSettings {
    /// Margin added on each side of the predicted pad's bounding box, as a fraction of the
    /// box's larger side (covers the drone's motion and prediction error); 0.1..=10,
    /// default 0.5.
    pub margin: f64,
    /// Smallest side of the region, pixels (a far pad still gets context around it); 16..=4096,
    /// default 96.
    pub min_roi_px: u32,
    /// The region is decimated by the largest whole factor up to `max_quad_decimate` that
    /// keeps the predicted pad (larger side of its box) at least this many decimated pixels
    /// across; a pad smaller than twice this is searched at full resolution. Full-frame
    /// decimate 2 finds the pad down to about 32 decimated pixels; the default 48 keeps a
    /// margin for blur and noise. 8..=1000, default 48.
    pub min_decimated_side_px: f64,
    /// Highest decimation of a region; 1..=8, default 4.
    pub max_quad_decimate: u32,
    /// When the region would cover more than this fraction of the frame, the full frame is
    /// searched instead (no gain from a region); 0.05..=1, default 0.5.
    pub max_roi_fraction: f64,
    /// Refine the region's quad edges on the full-resolution image (see the module doc);
    /// default true.
    pub refine_edges: bool,
    /// Worker threads of the region's detector; 1..=64, default 1.
    pub threads: u32,
}

impl Default for TrackerSettings {
    fn default() -> Self {
        TrackerSettings {
            margin: 0.5,
            min_roi_px: 96,
            min_decimated_side_px: 48.0,
            max_quad_decimate: 4,
            max_roi_fraction: 0.5,
            refine_edges: true,
            threads: 1,
        }
    }
}

impl TrackerSettings {
    /// Check every field's range.
    pub fn validate(&self) -> Result<(), VisionError> {
        let bad =
            |field: &'static str, reason: String| Err(VisionError::BadSettings { field, reason });
        if !(self.margin.is_finite() && (0.1..=10.0).contains(&self.margin)) {
            return bad("margin", format!("{} is outside 0.1..=10", self.margin));
        }
        if !(16..=4096).contains(&self.min_roi_px) {
            return bad(
                "min_roi_px",
                format!("{} is outside 16..=4096", self.min_roi_px),
            );
        }
        let f = self.min_decimated_side_px;
        if !(f.is_finite() && (8.0..=1000.0).contains(&f)) {
            return bad("min_decimated_side_px", format!("{f} is outside 8..=1000"));
        }
        if !(1..=8).contains(&self.max_quad_decimate) {
            return bad(
                "max_quad_decimate",
                format!("{} is outside 1..=8", self.max_quad_decimate),
            );
        }
        let m = self.max_roi_fraction;
        if !(m.is_finite() && (0.05..=1.0).contains(&m)) {
            return bad("max_roi_fraction", format!("{m} is outside 0.05..=1"));
        }
        if !(1..=64).contains(&self.threads) {
            return bad("threads", format!("{} is outside 1..=64", self.threads));
        }
        Ok(())
    }

    /// The decimation of a region around a pad `side_px` across (see
    /// [`TrackerSettings::min_decimated_side_px`]).
    pub fn roi_decimate(&self, side_px: f64) -> f32 {
        let d = (side_px / self.min_decimated_side_px).floor();
        d.clamp(1.0, f64::from(self.max_quad_decimate)) as f32
    }
}

/// A rectangle of the frame, pixels: columns `x..x + width`, rows `y..y + height`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Roi {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl Roi {
    /// Whether the pixel `p` lies inside the region.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let (x, y) = (f64::from(self.x), f64::from(self.y));
        (x..x + f64::from(self.width)).contains(&p[0])
            && (y..y + f64::from(self.height)).contains(&p[1])
    }
}

/// Where the last detection ran.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Searched {
    /// The whole frame at the configured decimation (no track, or the region was empty).
    FullFrame {
        /// A region was tried first and came up empty.
        after_empty_roi: bool,
    },
    /// Only the region, at `quad_decimate`; the pad was found there.
    Roi { roi: Roi, quad_decimate: f32 },
}

/// What the tracker remembers of the last frame with the pad.
#[derive(Debug, Clone, Copy)]
struct Track {
    corners_px: [[f64; 2]; 4],
    sensor: Sensor,
    zoom: f64,
    gimbal: GimbalAngles,
    width: u32,
    height: u32,
}

/// A [`Detector`] that searches a region of interest around the pad's predicted position.
pub struct Tracker {
    /// Regions and whole frames alike, retuned before each search.
    detector: Detector,
    /// The whole frame's search (the configured settings), and the regions' (one thread,
    /// edges refined; the decimation set per region).
    full_settings: DetectorSettings,
    roi_settings: DetectorSettings,
    settings: TrackerSettings,
    rig: Option<CameraRig>,
    track: Option<Track>,
    /// The last frame the pad was found in, kept after a loss: when several copies of the
    /// pad's tags are in view, the one nearest its predicted place is the pad.
    last_seen: Option<Track>,
    last_searched: Option<Searched>,
}

impl Tracker {
    /// A tracker for `pad`. `rig` gives the sensor models used to predict the pad's move from
    /// the gimbal's and zoom's change; without it only the zoom's change is predicted.
    pub fn new(
        pad: &PadLayout,
        detector_settings: &DetectorSettings,
        settings: TrackerSettings,
        rig: Option<CameraRig>,
    ) -> Result<Tracker, VisionError> {
        settings.validate()?;
        let roi_settings = DetectorSettings {
            threads: settings.threads,
            refine_edges: settings.refine_edges,
            ..*detector_settings
        };
        Ok(Tracker {
            detector: Detector::new(pad, detector_settings)?,
            full_settings: *detector_settings,
            roi_settings,
            settings,
            rig,
            track: None,
            last_seen: None,
            last_searched: None,
        })
    }

    pub fn pad(&self) -> &PadLayout {
        self.detector.pad()
    }

    pub fn settings(&self) -> &TrackerSettings {
        &self.settings
    }

    /// Where the last call to [`Tracker::detect`] searched.
    pub fn last_searched(&self) -> Option<Searched> {
        self.last_searched
    }

    /// Forget the track and the pad's last place: the next frame is searched whole, and the
    /// largest copy of the pad in it is taken.
    pub fn reset(&mut self) {
        self.track = None;
        self.last_seen = None;
    }

    /// Detect the pad in `frame`: in the predicted region when tracking, else (or when the
    /// region comes up empty) in the whole frame. BGR frames are always searched whole (they
    /// need a colour conversion of the full frame anyway).
    pub fn detect(&mut self, frame: &Frame) -> Result<FrameDetections, VisionError> {
        self.detect_expecting(frame, None)
    }

    /// [`Tracker::detect`], told where the pad is expected in `frame` (pixels; the caller's
    /// estimate, which knows more than the tracker: which detections were the pad). Of several
    /// copies of the pad the one nearest `expected` is taken, and a region that does not hold
    /// `expected` is not searched (the track had followed something else): the whole frame is.
    pub fn detect_expecting(
        &mut self,
        frame: &Frame,
        expected: Option<[f64; 2]>,
    ) -> Result<FrameDetections, VisionError> {
        let start = Instant::now();
        let roi = self
            .track
            .and_then(|t| self.plan(&t, frame))
            .filter(|(roi, _)| expected.is_none_or(|e| roi.contains(e)));
        let prefer = expected.or_else(|| self.preferred_centre(frame));
        let mut after_empty_roi = false;
        if let (Some((roi, quad_decimate)), Some(plane)) = (roi, frame.gray_plane()) {
            let found = self.detect_roi(frame, plane, roi, quad_decimate, prefer);
            match found {
                // A pad cut by the region's edge may be placed from an inner tag alone (its
                // corners extrapolated): only a pad wholly inside the region is taken.
                Ok(d)
                    if d.pad
                        .as_ref()
                        .is_some_and(|p| inside(&p.corners_px, roi, frame)) =>
                {
                    self.remember(frame, &d);
                    self.last_searched = Some(Searched::Roi { roi, quad_decimate });
                    return Ok(FrameDetections {
                        elapsed: start.elapsed(),
                        ..d
                    });
                }
                Ok(_) => after_empty_roi = true,
                Err(e) => {
                    self.track = None;
                    return Err(e);
                }
            }
        }
        self.last_searched = Some(Searched::FullFrame { after_empty_roi });
        let d = self
            .detector
            .retune(&self.full_settings)
            .and_then(|()| self.detector.detect_near(frame, prefer));
        match &d {
            Ok(d) => self.remember(frame, d),
            Err(_) => self.track = None,
        }
        d.map(|d| FrameDetections {
            elapsed: start.elapsed(),
            ..d
        })
    }

    fn remember(&mut self, frame: &Frame, d: &FrameDetections) {
        self.track = d.pad.as_ref().map(|pad| Track {
            corners_px: pad.corners_px,
            sensor: frame.sensor,
            zoom: frame.zoom,
            gimbal: frame.gimbal,
            width: frame.width,
            height: frame.height,
        });
        if self.track.is_some() {
            self.last_seen = self.track;
        }
    }

    /// Where the pad last seen should be in `frame`, if its place can be predicted.
    fn preferred_centre(&self, frame: &Frame) -> Option<[f64; 2]> {
        let corners = self.predict(&self.last_seen?, frame)?;
        let mean = |k: usize| corners.iter().map(|c| c[k]).sum::<f64>() / 4.0;
        Some([mean(0), mean(1)])
    }

    /// The region and decimation for `frame`, or `None` to search it whole.
    fn plan(&self, track: &Track, frame: &Frame) -> Option<(Roi, f32)> {
        if track.sensor != frame.sensor
            || track.width != frame.width
            || track.height != frame.height
        {
            return None;
        }
        let predicted = self.predict(track, frame)?;
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for c in predicted {
            for k in 0..2 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        let side = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        if !side.is_finite() || side <= 0.0 {
            return None;
        }
        let quad_decimate = self.settings.roi_decimate(side);
        let pad = self.settings.margin * side;
        let half_min = f64::from(self.settings.min_roi_px) / 2.0;
        // The region starts on the decimated grid of the full frame, so the library samples
        // the same pixels as it would in the whole frame (same quads, same corners).
        let grid = f64::from(quad_decimate).ceil().max(1.0);
        let axis = |k: usize, len: u32| -> Option<(u32, u32)> {
            let centre = (lo[k] + hi[k]) / 2.0;
            let half = ((hi[k] - lo[k]) / 2.0 + pad).max(half_min);
            let a = ((centre - half) / grid).floor().max(0.0) * grid;
            let b = (centre + half).ceil().min(f64::from(len));
            // The predicted pad entirely off this side of the frame: nothing to search.
            (b - a >= 1.0).then_some((a as u32, (b - a) as u32))
        };
        let (x, width) = axis(0, frame.width)?;
        let (y, height) = axis(1, frame.height)?;
        let fraction = f64::from(width) * f64::from(height)
            / (f64::from(frame.width) * f64::from(frame.height));
        // The library needs a few decimated rows and columns (see `Detector::detect_tags`).
        let min_side = (4.0 * f64::from(quad_decimate).ceil()).max(8.0) as u32;
        if fraction > self.settings.max_roi_fraction || width < min_side || height < min_side {
            return None;
        }
        Some((
            Roi {
                x,
                y,
                width,
                height,
            },
            quad_decimate,
        ))
    }

    /// The last pad corners moved to `frame`'s gimbal and zoom (and sensor: the three share
    /// the gimbal's axis).
    fn predict(&self, track: &Track, frame: &Frame) -> Option<[[f64; 2]; 4]> {
        let model_of = |sensor: Sensor, width: u32, height: u32| {
            self.rig
                .as_ref()
                .map(|rig| rig.sensor(sensor))
                .filter(|m| m.width_px == width && m.height_px == height)
        };
        let models = model_of(track.sensor, track.width, track.height).zip(model_of(
            frame.sensor,
            frame.width,
            frame.height,
        ));
        let ok = |p: [f64; 2]| p.iter().all(|v| v.is_finite());
        let corners = match models {
            Some((old, model)) => {
                let (dphi, dtheta) = (
                    frame.gimbal.phi_g_deg - track.gimbal.phi_g_deg,
                    frame.gimbal.theta_g_deg - track.gimbal.theta_g_deg,
                );
                track.corners_px.map(|c| {
                    let o = offset_angles(old, track.zoom, c[0], c[1]);
                    let moved = OffsetAngles {
                        phi_u_deg: o.phi_u_deg - dphi,
                        theta_v_deg: o.theta_v_deg - dtheta,
                    };
                    // Behind the camera or past the lens's reach: no prediction.
                    if moved.phi_u_deg.abs() >= 89.0 || moved.theta_v_deg.abs() >= 89.0 {
                        return [f64::NAN; 2];
                    }
                    let (u, v) = pixel_of_offset(model, frame.zoom, moved);
                    [u, v]
                })
            }
            None if track.sensor != frame.sensor
                || track.width != frame.width
                || track.height != frame.height =>
            {
                return None;
            }
            None => {
                let k = if track.zoom > 0.0 && frame.zoom > 0.0 {
                    frame.zoom / track.zoom
                } else {
                    1.0
                };
                // Pixel centres at integers: the image centre is at (w - 1) / 2.
                let cx = (f64::from(frame.width) - 1.0) / 2.0;
                let cy = (f64::from(frame.height) - 1.0) / 2.0;
                track
                    .corners_px
                    .map(|c| [cx + k * (c[0] - cx), cy + k * (c[1] - cy)])
            }
        };
        corners.iter().all(|&c| ok(c)).then_some(corners)
    }

    /// Detect in `roi` of the frame's gray plane (read in place) at `quad_decimate`, mapped
    /// back to the full frame.
    fn detect_roi(
        &mut self,
        frame: &Frame,
        plane: &[u8],
        roi: Roi,
        quad_decimate: f32,
        prefer: Option<[f64; 2]>,
    ) -> Result<FrameDetections, VisionError> {
        let offset = roi.y as usize * frame.stride + roi.x as usize;
        let data = plane.get(offset..).ok_or_else(|| {
            VisionError::BadImage(format!("region {roi:?} outside the frame's buffer"))
        })?;
        let view = GrayView {
            width: roi.width,
            height: roi.height,
            stride: frame.stride,
            data,
        };
        self.detector.retune(&DetectorSettings {
            quad_decimate,
            ..self.roi_settings
        })?;
        let shift = [f64::from(roi.x), f64::from(roi.y)];
        let prefer = prefer.map(|p| [p[0] - shift[0], p[1] - shift[1]]);
        let d = self
            .detector
            .detect_gray_near(view, frame.sensor, frame.captured_at, prefer)?;
        Ok(FrameDetections {
            captured_at: d.captured_at,
            sensor: d.sensor,
            width: frame.width,
            height: frame.height,
            pad: d
                .pad
                .map(|p| shift_pad(p, shift, frame.width, frame.height)),
            foreign: d.foreign.into_iter().map(|t| shift_tag(t, shift)).collect(),
            elapsed: Duration::ZERO,
        })
    }
}

/// Every corner inside `roi`, one pixel clear of each edge that is not the frame's own edge
/// (there the full frame would cut the pad alike).
fn inside(corners: &[[f64; 2]; 4], roi: Roi, frame: &Frame) -> bool {
    let (x0, y0) = (f64::from(roi.x), f64::from(roi.y));
    let (x1, y1) = (x0 + f64::from(roi.width), y0 + f64::from(roi.height));
    let lo = |edge: f64| {
        if edge <= 0.0 {
            f64::NEG_INFINITY
        } else {
            edge + 1.0
        }
    };
    let hi = |edge: f64, len: u32| {
        if edge >= f64::from(len) {
            f64::INFINITY
        } else {
            edge - 2.0
        }
    };
    corners.iter().all(|c| {
        c[0] >= lo(x0)
            && c[0] <= hi(x1, frame.width)
            && c[1] >= lo(y0)
            && c[1] <= hi(y1, frame.height)
    })
}

fn shift_point(p: [f64; 2], s: [f64; 2]) -> [f64; 2] {
    [p[0] + s[0], p[1] + s[1]]
}

/// A detection in region coordinates moved to the full frame: points shifted, and the
/// homography pre-multiplied by the translation (`T(s) * H`; its last row, hence the
/// normalization `H[2][2] = 1`, is unchanged).
fn shift_tag(mut t: TagDetection, s: [f64; 2]) -> TagDetection {
    t.center_px = shift_point(t.center_px, s);
    t.corners_px = t.corners_px.map(|c| shift_point(c, s));
    let [r0, r1, r2] = t.homography;
    t.homography = [
        [0, 1, 2].map(|c| r0[c] + s[0] * r2[c]),
        [0, 1, 2].map(|c| r1[c] + s[1] * r2[c]),
        r2,
    ];
    t
}

/// The pad moved to the full frame; `S_p` recomputed over the full frame's area.
fn shift_pad(p: PadObservation, s: [f64; 2], width: u32, height: u32) -> PadObservation {
    let corners_px = p.corners_px.map(|c| shift_point(c, s));
    PadObservation {
        tags: p.tags.into_iter().map(|t| shift_tag(t, s)).collect(),
        center_px: shift_point(p.center_px, s),
        area_fraction: pixel_area_fraction(&corners_px, width, height),
        corners_px,
        psi_deg: p.psi_deg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_core::geometry::project;

    #[test]
    fn shifted_homography_projects_to_shifted_points() {
        let tag = TagDetection {
            family: alight_core::TagFamily::Tag36h11,
            id: 1,
            center_px: [10.0, 20.0],
            corners_px: [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
            homography: [[12.0, -3.0, 10.0], [2.5, 11.0, 20.0], [0.001, -0.002, 1.0]],
            margin: 50.0,
            hamming: 0,
        };
        let s = [300.0, 40.0];
        let moved = shift_tag(tag.clone(), s);
        for p in [[-1.0, -1.0], [1.0, 0.3], [0.0, 0.0], [0.7, -0.9]] {
            let a = shift_point(project(&tag.homography, p), s);
            let b = project(&moved.homography, p);
            assert!(
                (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
                "{a:?} {b:?}"
            );
        }
        assert_eq!(moved.center_px, [310.0, 60.0]);
        assert_eq!(moved.homography[2], tag.homography[2]);
    }

    #[test]
    fn region_decimation_keeps_the_decimated_pad_size() {
        let s = TrackerSettings::default();
        // Full resolution below twice the minimum, then the largest factor that keeps it.
        assert_eq!(s.roi_decimate(20.0), 1.0);
        assert_eq!(s.roi_decimate(95.9), 1.0);
        assert_eq!(s.roi_decimate(96.0), 2.0);
        assert_eq!(s.roi_decimate(150.0), 3.0);
        assert_eq!(s.roi_decimate(191.0), 3.0);
        assert_eq!(s.roi_decimate(192.0), 4.0);
        // Capped.
        assert_eq!(s.roi_decimate(5000.0), 4.0);
        let one = TrackerSettings {
            max_quad_decimate: 1,
            ..s
        };
        assert_eq!(one.roi_decimate(5000.0), 1.0);
        for side in [1.0, 50.0, 100.0, 300.0, 1000.0] {
            let d = f64::from(s.roi_decimate(side));
            assert!(d == 1.0 || side / d >= s.min_decimated_side_px, "{side}");
        }
    }

    #[test]
    fn settings_out_of_range_are_typed_errors() {
        assert!(TrackerSettings::default().validate().is_ok());
        let bad = [
            TrackerSettings {
                margin: 0.0,
                ..Default::default()
            },
            TrackerSettings {
                min_roi_px: 4,
                ..Default::default()
            },
            TrackerSettings {
                min_decimated_side_px: f64::NAN,
                ..Default::default()
            },
            TrackerSettings {
                max_quad_decimate: 0,
                ..Default::default()
            },
            TrackerSettings {
                threads: 0,
                ..Default::default()
            },
            TrackerSettings {
                max_roi_fraction: 2.0,
                ..Default::default()
            },
        ];
        for s in bad {
            assert!(
                matches!(s.validate(), Err(VisionError::BadSettings { .. })),
                "{s:?}"
            );
        }
    }
}
