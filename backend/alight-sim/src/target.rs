//! Views of a calibration target (a chessboard or an AprilTag grid) through the world's
//! camera: what a user records on the ground to calibrate a sensor (`alight calibrate`),
//! rendered by the same renderer and the same true lens as the landing's frames, so a
//! calibration of the simulated camera can be measured against the world's own truth.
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

/// A chessboard's texture is this many squares on a side; the board sits in it with a margin.
pub const CHESSBOARD_SQUARES: u32 = 12;

/// A calibration target as printed: a square of `side_m` metres ruled into `cells` x `cells`
/// black or white cells (a chessboard's squares, or an AprilTag grid's tag cells), with the
/// printed pattern inside a white margin.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetDrawing {
    cells: u32,
    /// Row-major, `true` black.
    ink: Vec<bool>,
    /// The pattern's cells: columns `x0..x1`, rows `y0..y1`.
    pattern: [u32; 4],
    pub side_m: f64,
}

impl TargetDrawing {
    /// A chessboard of `inner_cols` x `inner_rows` inner corners on [`CHESSBOARD_SQUARES`]
    /// squares a side, with a margin of at least one square.
    pub fn chessboard(inner_cols: u32, inner_rows: u32, side_m: f64) -> Result<Self, SimError> {
        let n = CHESSBOARD_SQUARES;
        let fits = |k: u32| (2..=n - 3).contains(&k);
        if !(fits(inner_cols) && fits(inner_rows) && side_m.is_finite() && side_m > 0.0) {
            return Err(SimError::PadTexture(format!(
                "a {inner_cols}x{inner_rows} board of side {side_m} m: inner corners 2 to {} \
                 per side, a positive side",
                n - 3
            )));
        }
        let (cols, rows) = (inner_cols + 1, inner_rows + 1);
        let (x0, y0) = ((n - cols) / 2, (n - rows) / 2);
        let ink = (0..n * n)
            .map(|i| {
                let (x, y) = (i % n, i / n);
                (x0..x0 + cols).contains(&x)
                    && (y0..y0 + rows).contains(&y)
                    && (x - x0 + y - y0) % 2 == 0
            })
            .collect();
        Ok(TargetDrawing {
            cells: n,
            ink,
            pattern: [x0, y0, x0 + cols, y0 + rows],
            side_m,
        })
    }

    /// An AprilTag grid of `cols` x `rows` tags of `family`, ids from `first_id` row by row,
    /// each tag's own bitmap (its white border included) side by side, in a one-cell margin:
    /// quads `(total - border) / border` of their side apart (tag36h11: 0.25).
    pub fn aprilgrid(
        family: alight_core::TagFamily,
        (cols, rows): (u32, u32),
        first_id: u32,
        side_m: f64,
    ) -> Result<Self, SimError> {
        let (_, total) = family.cells();
        let across = cols.max(rows) * total + 2;
        if !((2..=12).contains(&cols)
            && (2..=12).contains(&rows)
            && side_m.is_finite()
            && side_m > 0.0)
        {
            return Err(SimError::PadTexture(format!(
                "a {cols}x{rows} grid of side {side_m} m: 2 to 12 tags per side, a positive side"
            )));
        }
        let mut ink = vec![false; (across * across) as usize];
        let (x0, y0) = ((across - cols * total) / 2, (across - rows * total) / 2);
        for r in 0..rows {
            for c in 0..cols {
                let bitmap = alight_vision::tag_bitmap(family, first_id + r * cols + c)
                    .map_err(|e| SimError::PadTexture(e.to_string()))?;
                for (j, row) in bitmap.iter().enumerate() {
                    for (i, &v) in row.iter().enumerate() {
                        let x = x0 + c * total + i as u32;
                        let y = y0 + r * total + j as u32;
                        ink[(y * across + x) as usize] = v < 128;
                    }
                }
            }
        }
        Ok(TargetDrawing {
            cells: across,
            ink,
            pattern: [x0, y0, x0 + cols * total, y0 + rows * total],
            side_m,
        })
    }

    /// The side of one cell, m: a chessboard's square, or one cell of a grid tag.
    pub fn cell_m(&self) -> f64 {
        self.side_m / f64::from(self.cells)
    }

    /// The printed pattern's longer side, m.
    fn pattern_m(&self) -> f64 {
        let [x0, y0, x1, y1] = self.pattern;
        f64::from((x1 - x0).max(y1 - y0)) * self.cell_m()
    }

    /// Whether the pattern and a margin of half a cell around it image inside `camera`'s frame
    /// (1 % in from its edges) from `pose`, with the target lying at `pad`.
    pub fn in_frame(&self, pose: &CameraPose, pad: &PadPose, camera: &Intrinsics) -> bool {
        let n = f64::from(self.cells);
        let [x0, y0, x1, y1] = self.pattern.map(f64::from);
        let (w, h) = (f64::from(camera.width_px), f64::from(camera.height_px));
        let (mu, mv) = (0.01 * w, 0.01 * h);
        let corners = [
            (x0 - 0.5, y0 - 0.5),
            (x1 + 0.5, y0 - 0.5),
            (x0 - 0.5, y1 + 0.5),
            (x1 + 0.5, y1 + 0.5),
        ];
        corners.iter().all(|&(x, y)| {
            let world = pad.point_ned([x / n - 0.5, y / n - 0.5]);
            camera
                .project(&pose.to_camera(&world))
                .is_some_and(|(u, v)| u > mu && u < w - mu && v > mv && v < h - mv)
        })
    }

    /// The texture at `side` px: the black cells on white, or the negative (`inverted`: a heated
    /// target, whose hot metal looks bright in IR, drawn as the negative so that it images as
    /// dark cells on a bright margin).
    pub fn texture(&self, side: u32, inverted: bool) -> Result<Mat, String> {
        let n = self.cells;
        let (paper, ink) = if inverted { (0u8, 255u8) } else { (255u8, 0u8) };
        let mut m = Mat::new_rows_cols_with_default(
            side as i32,
            side as i32,
            CV_8UC1,
            Scalar::all(f64::from(paper)),
        )
        .map_err(|e| e.to_string())?;
        let data = m.data_bytes_mut().map_err(|e| e.to_string())?;
        // Each texel's ink is the share of it the black cells cover, computed exactly: a texel
        // narrower than a cell overlaps at most two cells per axis. (Thresholding each texel's
        // centre instead would make the cells unequal by up to a texel where the side is not a
        // multiple of the cell count: a misprinted target.)
        let per = f64::from(n) / f64::from(side);
        let black = |cx: i64, cy: i64| {
            (0..i64::from(n)).contains(&cx)
                && (0..i64::from(n)).contains(&cy)
                && self.ink[(cy * i64::from(n) + cx) as usize]
        };
        // The cells texel `i` spans along one axis, with the share of the texel in each.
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
pub fn target_views(
    lens: &TrueLens,
    zoom: f64,
    target: &TargetDrawing,
) -> Result<Vec<Mat>, SimError> {
    let camera = lens.at(zoom);
    let ir = lens.sensor() == Sensor::Ir;
    let drawing = target.clone();
    let texture = move |side: u32| drawing.texture(side, ir);
    let mut renderer = Renderer::new(Box::new(texture), 0)?;
    let (w, h) = (f64::from(camera.width_px), f64::from(camera.height_px));
    let board_m = target.pattern_m();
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
            slope_ne: [0.0, 0.0],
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
    Ok(views)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boards_must_fit_the_target_with_a_margin() {
        assert!(TargetDrawing::chessboard(9, 6, 1.2).is_ok());
        assert!(TargetDrawing::chessboard(10, 6, 1.2).is_err());
        assert!(TargetDrawing::chessboard(9, 1, 1.2).is_err());
        assert!(TargetDrawing::chessboard(9, 6, 0.0).is_err());
        let t = TargetDrawing::chessboard(9, 6, 1.2).unwrap();
        assert!((t.cell_m() - 0.1).abs() < 1e-12);
        assert!((t.pattern_m() - 1.0).abs() < 1e-12);
    }

    fn ink_share(t: &TargetDrawing, side: u32, inverted: bool) -> f64 {
        let m = t.texture(side, inverted).unwrap();
        let sum: f64 = m
            .data_bytes()
            .unwrap()
            .iter()
            .map(|&b| {
                let v = f64::from(b) / 255.0;
                if inverted {
                    v
                } else {
                    1.0 - v
                }
            })
            .sum();
        sum / f64::from(side * side)
    }

    #[test]
    fn the_texture_carries_exactly_the_targets_ink_at_any_side() {
        let board = TargetDrawing::chessboard(9, 6, 1.2).unwrap();
        // 10 x 7 squares, 35 of them black, of 144 in the texture.
        let grid =
            TargetDrawing::aprilgrid(alight_core::TagFamily::Tag36h11, (3, 2), 5, 1.0).unwrap();
        let grid_ink = grid.ink.iter().filter(|&&b| b).count() as f64 / grid.ink.len() as f64;
        for (t, want) in [(&board, 35.0 / 144.0), (&grid, grid_ink)] {
            for side in [64u32, 100, 256, 1000] {
                for inverted in [false, true] {
                    let ink = ink_share(t, side, inverted);
                    assert!((ink - want).abs() < 0.004, "side {side}: {ink} vs {want}");
                }
            }
        }
        // tag36h11: 10 cells a tag, three across plus a cell of margin each side.
        assert_eq!(grid.cells, 32);
        assert_eq!(grid.pattern, [1, 6, 31, 26]);
    }
}
