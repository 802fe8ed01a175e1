//! Views of a chessboard calibration target through the world's camera: what a user records
//! on the ground to calibrate a sensor (`alight calibrate`), rendered by the same renderer and
//! the same true lens as the landing's frames, so a calibration of the simulated camera can be
//! measured against the world's own truth.
//!
//! The board lies on the ground as a heated target for the IR sensor (a printed one is
//! invisible in IR) and printed for the visible sensors. The views cover the frame, corners
//! included, square on and oblique along every direction of the frame: what calibrateCamera
//! needs to separate the focal length, the principal point and the distortion.

use crate::error::SimError;
use crate::optics::{Intrinsics, TrueLens};
use crate::pose::CameraPose;
use crate::render::PadView;
use crate::render::{Renderer, Scene};
use crate::scenario::PadIr;
use crate::world::PadPose;
use alight_core::{GimbalAngles, Sensor};
use nalgebra::{Matrix3, Vector3};
use opencv::core::{Mat, Scalar, CV_8UC1};
use opencv::prelude::*;

/// The target's texture is this many squares on a side; the board sits in it with a margin.
pub const TARGET_SQUARES: u32 = 12;

/// A chessboard of `inner_cols` x `inner_rows` inner corners drawn on a square target of
/// `side_m` metres ([`TARGET_SQUARES`] squares on a side).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChessboardTarget {
    pub inner_cols: u32,
    pub inner_rows: u32,
    pub side_m: f64,
}

impl ChessboardTarget {
    /// A target whose board fits the texture with a margin of at least one square.
    pub fn new(inner_cols: u32, inner_rows: u32, side_m: f64) -> Result<Self, SimError> {
        let fits = |n: u32| (2..=TARGET_SQUARES - 3).contains(&n);
        if !(fits(inner_cols) && fits(inner_rows) && side_m.is_finite() && side_m > 0.0) {
            return Err(SimError::PadTexture(format!(
                "a {inner_cols}x{inner_rows} board of side {side_m} m: inner corners 2 to {} \
                 per side, a positive side",
                TARGET_SQUARES - 3
            )));
        }
        Ok(ChessboardTarget {
            inner_cols,
            inner_rows,
            side_m,
        })
    }

    /// Whether the board and a margin of one square around it image inside `camera`'s frame
    /// (2 % in from its edges) from `pose`, with the target lying at `pad`.
    pub fn in_frame(&self, pose: &CameraPose, pad: &PadPose, camera: &Intrinsics) -> bool {
        let n = f64::from(TARGET_SQUARES);
        let (cols, rows) = (
            f64::from(self.inner_cols + 1),
            f64::from(self.inner_rows + 1),
        );
        let (c0, r0) = (((n - cols) / 2.0).floor(), ((n - rows) / 2.0).floor());
        let (w, h) = (f64::from(camera.width_px), f64::from(camera.height_px));
        let (mu, mv) = (0.01 * w, 0.01 * h);
        let corners = [
            (c0 - 0.5, r0 - 0.5),
            (c0 + cols + 0.5, r0 - 0.5),
            (c0 - 0.5, r0 + rows + 0.5),
            (c0 + cols + 0.5, r0 + rows + 0.5),
        ];
        corners.iter().all(|&(x, y)| {
            let ne = pad.pad_to_world([x / n - 0.5, y / n - 0.5]);
            let world = Vector3::new(ne[0], ne[1], -pad.height_m);
            let cam = pose.rotation.transpose() * (world - pose.position_ned);
            camera
                .project(&cam)
                .is_some_and(|(u, v)| u > mu && u < w - mu && v > mv && v < h - mv)
        })
    }

    /// The side of one square, m.
    pub fn square_m(&self) -> f64 {
        self.side_m / f64::from(TARGET_SQUARES)
    }

    /// The texture at `side` px: black squares on white with a white margin, or the negative
    /// (`inverted`: a heated board, whose hot metal looks bright in IR, drawn as the negative so
    /// that it images as dark squares on a bright margin).
    pub fn texture(&self, side: u32, inverted: bool) -> Result<Mat, String> {
        let n = TARGET_SQUARES;
        let (cols, rows) = (self.inner_cols + 1, self.inner_rows + 1);
        let (c0, r0) = ((n - cols) / 2, (n - rows) / 2);
        let (paper, ink) = if inverted { (0u8, 255u8) } else { (255u8, 0u8) };
        let mut m = Mat::new_rows_cols_with_default(
            side as i32,
            side as i32,
            CV_8UC1,
            Scalar::all(f64::from(paper)),
        )
        .map_err(|e| e.to_string())?;
        let data = m.data_bytes_mut().map_err(|e| e.to_string())?;
        // Each texel's ink is the share of it the black squares cover, computed exactly: a
        // texel narrower than a square overlaps at most two squares per axis. (Thresholding
        // each texel's centre instead would make the squares unequal by up to a texel where the
        // side is not a multiple of the square count: a misprinted board.)
        let per = f64::from(n) / f64::from(side);
        let black = |sx: i64, sy: i64| {
            let (sx, sy) = (sx - i64::from(c0), sy - i64::from(r0));
            (0..i64::from(cols)).contains(&sx)
                && (0..i64::from(rows)).contains(&sy)
                && (sx + sy) % 2 == 0
        };
        // The squares texel `i` spans along one axis, with the share of the texel in each.
        let spans = |i: usize| {
            let (a, b) = (i as f64 * per, (i + 1) as f64 * per);
            let k = a.floor();
            if b <= k + 1.0 {
                [(k as i64, 1.0), (k as i64 + 1, 0.0)]
            } else {
                let first = (k + 1.0 - a) / per;
                [(k as i64, first), (k as i64 + 1, 1.0 - first)]
            }
        };
        let s = side as usize;
        for y in 0..s {
            let sy = spans(y);
            for x in 0..s {
                let sx = spans(x);
                let mut ink_share = 0.0;
                for &(qy, wy) in &sy {
                    for &(qx, wx) in &sx {
                        if black(qx, qy) {
                            ink_share += wx * wy;
                        }
                    }
                }
                let v = f64::from(paper) + ink_share * (f64::from(ink) - f64::from(paper));
                data[y * s + x] = v.round().clamp(0.0, 255.0) as u8;
            }
        }
        Ok(m)
    }
}

/// Render views of `target` through `lens` at zoom factor `zoom`: the board at the frame's
/// centre and at eight places toward its edges and corners, large (its long side half the
/// frame's shorter side) and small (reaching into the corners), each seen square on and at 25
/// and 40 deg, rolled differently; only views with the whole board inside the frame are kept
/// (about 40 on the H20T's sensors).
pub fn chessboard_views(
    lens: &TrueLens,
    zoom: f64,
    target: ChessboardTarget,
) -> Result<Vec<Mat>, SimError> {
    let camera = lens.at(zoom);
    let ir = lens.sensor() == Sensor::Ir;
    let texture = move |side: u32| target.texture(side, ir);
    let mut renderer = Renderer::new(Box::new(texture), 0)?;
    let (w, h) = (f64::from(camera.width_px), f64::from(camera.height_px));
    let board_m = target.side_m * f64::from(target.inner_cols + 1) / f64::from(TARGET_SQUARES);
    let places = [
        (0, 0),
        (-1, -1),
        (0, -1),
        (1, -1),
        (-1, 0),
        (1, 0),
        (-1, 1),
        (0, 1),
        (1, 1),
    ];
    let mut candidates = Vec::new();
    // Large boards for the focal length and the principal point, small ones that reach into
    // the frame's corners for the distortion.
    for (size, reach) in [
        (0.5, 0.36),
        (0.5, 0.26),
        (0.5, 0.16),
        (0.3, 0.4),
        (0.3, 0.3),
    ] {
        for (k, &(ou, ov)) in places.iter().enumerate() {
            if (size, reach) != (0.5, 0.36) && (ou, ov) == (0, 0) {
                continue;
            }
            for (j, tilt_deg) in [0.0, 25.0, 40.0].into_iter().enumerate() {
                let distance = board_m * camera.fy_px / (size * w.min(h));
                candidates.push((distance, reach, ou, ov, k, j, tilt_deg));
            }
        }
    }
    let mut views = Vec::with_capacity(candidates.len());
    for (distance, reach, ou, ov, k, j, tilt_deg) in candidates {
        {
            let heading_deg = (k * 40 + j * 120) as f64;
            let (s, c) = heading_deg.to_radians().sin_cos();
            let t = f64::to_radians(tilt_deg);
            // Back from the board along the heading, looking down at `tilt` from nadir with the
            // image's top forward, so the board stands upright in the frame.
            let position = Vector3::new(
                -distance * t.sin() * c,
                -distance * t.sin() * s,
                -distance * t.cos(),
            );
            let look = CameraPose::new(
                position,
                heading_deg,
                GimbalAngles {
                    phi_g_deg: 0.0,
                    theta_g_deg: tilt_deg,
                },
            );
            // Then turn the camera about its own axes so the board's centre lands `reach` of
            // the frame from the centre toward its edges and corners.
            let a = (f64::from(ou) * reach * w / camera.fx_px).atan();
            let b = (f64::from(ov) * reach * h / camera.fy_px).atan();
            let (sa, ca) = a.sin_cos();
            let (sb, cb) = b.sin_cos();
            let turn_y = Matrix3::new(ca, 0.0, sa, 0.0, 1.0, 0.0, -sa, 0.0, ca);
            let turn_x = Matrix3::new(1.0, 0.0, 0.0, 0.0, cb, -sb, 0.0, sb, cb);
            // And roll it about its axis, so that the obliques foreshorten the board along
            // every direction of the frame, not only its vertical (the principal point and
            // the focal lengths are otherwise confounded along the one axis).
            let (sr, cr) = ((k * 35 + j * 65) as f64).to_radians().sin_cos();
            let roll = Matrix3::new(cr, -sr, 0.0, sr, cr, 0.0, 0.0, 0.0, 1.0);
            let pose = CameraPose {
                rotation: look.rotation * roll * turn_y * turn_x,
                ..look
            };
            let pad = PadPose {
                north_m: 0.0,
                east_m: 0.0,
                height_m: 0.0,
                yaw_deg: heading_deg,
                side_m: target.side_m,
            };
            // Only views that show the whole board with a square's margin inside the frame: a
            // board cut by the frame's edge is not a view a user would keep.
            if !target.in_frame(&pose, &pad, &camera) {
                continue;
            }
            let scene = Scene {
                pose,
                camera,
                ground_height_m: 0.0,
                pad: PadView {
                    pose: pad,
                    ir: if ir { PadIr::Heated } else { PadIr::None },
                    visible: true,
                },
                heat: None,
                max_range_m: 10.0 * distance,
                blur_sigma_px: 0.6,
                noise_sigma: 0.0,
            };
            let mut frame = Mat::default();
            renderer.render(&scene, &mut frame)?;
            views.push(frame);
        }
    }
    Ok(views)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boards_must_fit_the_target_with_a_margin() {
        assert!(ChessboardTarget::new(9, 6, 1.2).is_ok());
        assert!(ChessboardTarget::new(10, 6, 1.2).is_err());
        assert!(ChessboardTarget::new(9, 1, 1.2).is_err());
        assert!(ChessboardTarget::new(9, 6, 0.0).is_err());
        let t = ChessboardTarget::new(9, 6, 1.2).unwrap();
        assert!((t.square_m() - 0.1).abs() < 1e-12);
    }

    #[test]
    fn the_texture_carries_exactly_the_boards_ink_at_any_side() {
        let t = ChessboardTarget::new(9, 6, 1.2).unwrap();
        // 10 x 7 squares, 35 of them black, of 144 in the texture.
        let want = 35.0 / 144.0;
        for side in [64u32, 100, 256, 1000] {
            for inverted in [false, true] {
                let m = t.texture(side, inverted).unwrap();
                let bytes = m.data_bytes().unwrap();
                let ink: f64 = bytes
                    .iter()
                    .map(|&b| {
                        let v = f64::from(b) / 255.0;
                        if inverted {
                            v
                        } else {
                            1.0 - v
                        }
                    })
                    .sum::<f64>()
                    / f64::from(side * side);
                assert!((ink - want).abs() < 0.004, "side {side}: {ink} vs {want}");
            }
        }
    }
}
