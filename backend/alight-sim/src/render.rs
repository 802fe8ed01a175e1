//! Camera frames with OpenCV: perspective warps of the ground and pad textures through the
//! streaming sensor's pinhole model.
//!
//! Per frame, in this order:
//! 1. the ground: one `warpPerspective` (at half resolution on frames 1280 px and wider, then
//!    scaled up) of a periodic ground tile (`BORDER_WRAP` tiles it) through
//!    the homography of the ground plane at the look point's terrain height, at the mip level
//!    whose metres per texel match the metres per pixel at the look point;
//! 2. the sky and the haze: the image half-plane whose rays do not meet the ground within
//!    `max_range_m` is filled flat (views toward the horizon);
//! 3. the pad: `warpPerspective` of the pad texture (from `alight_vision::render_pad`, cached
//!    per power-of-two side and chosen to match the pad's size on screen) through the homography
//!    of the pad's own plane, into the pad's bounding box only, `BORDER_TRANSPARENT` so the
//!    ground stays around it;
//! 4. when the true lens distorts: steps 1-3 draw the ideal pinhole image (the true fx, fy, cx,
//!    cy) on a canvas large enough to cover the distorted frame's corners, and one `remap`
//!    takes it through the true distortion (maps built once per set of intrinsics and kept for
//!    the sensors seen; a lens without distortion skips this, so the ideal path costs what it
//!    did);
//! 5. optional Gaussian blur and noise.
//!
//! Frames are 8-bit gray (the luma a decoder gives the detector). The camera is the world's
//! true one ([`crate::optics`]), not alight's configured model.

use crate::error::SimError;
use crate::optics::Intrinsics;
use crate::pose::CameraPose;
use crate::scenario::PadIr;
use crate::world::{PadPose, ValueNoise};
use alight_core::Sensor;
use nalgebra::{Matrix3, Vector3};
use opencv::boxed_ref::BoxedRef;
use opencv::core::{
    Mat, Point, Rect, Scalar, Size, Vector, BORDER_REPLICATE, BORDER_TRANSPARENT, BORDER_WRAP,
    CV_16SC2, CV_32FC1, CV_64F, CV_8UC1,
};
use opencv::imgproc;
use opencv::prelude::*;
use std::sync::OnceLock;

/// Side of the finest ground tile, texels.
const TILE_PX: usize = 512;
/// Metres per texel of the finest ground tile.
const TILE_BASE_M: f64 = 0.02;
/// Side of the ground mosaics, texels (a multiple of `TILE_PX`).
const MOSAIC_PX: usize = 2048;
/// Frames at least 1280 px wide render the ground at 1 / GROUND_DIV of their resolution.
const GROUND_DIV: i32 = 2;
/// Smallest and largest pad texture sides, px (powers of two).
const PAD_MIN_SIDE: u32 = 16;
const PAD_MAX_SIDE: u32 = 2048;

/// Gray levels of the scene.
mod level {
    pub const SKY_VISIBLE: f64 = 205.0;
    /// The clear sky is cold in IR.
    pub const SKY_IR: f64 = 25.0;
    /// Ground at ambient temperature.
    pub const AMBIENT_IR: f64 = 105.0;
    /// Pad print, visible light.
    pub const PAD_BLACK: f64 = 30.0;
    pub const PAD_WHITE: f64 = 225.0;
    /// Heated tag metal.
    pub const HOT_IR: f64 = 230.0;
    /// Polished aluminium mirroring the cold sky.
    pub const MIRROR_IR: f64 = 70.0;
    /// The drone's warm body as a mirror shows it.
    pub const DRONE_HEAT_IR: f64 = 250.0;
}

/// The pad's appearance in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PadView {
    pub pose: PadPose,
    pub ir: PadIr,
    /// Whether the pad is in the scene (false while a `pad_hidden` fault covers it).
    pub visible: bool,
}

/// The drone's heat as mirrored by a passive pad (SPEC §4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeatReflection {
    /// The point under the drone, world NE m.
    pub under_drone_ne: [f64; 2],
    /// Drone height above the pad, m.
    pub height_m: f64,
    pub heat_radius_m: f64,
    pub spread_deg: f64,
}

impl HeatReflection {
    /// Radius (m, on the pad) and peak contrast in [0, 1] of the blob. A perfect mirror would
    /// show the drone's body at half its radius where the pad meets the line to its mirror
    /// image; the pad's roughness spreads that by `height * spread`, which dims the peak at
    /// altitude and lets it sharpen and brighten as the drone comes down.
    pub fn blob(&self) -> (f64, f64) {
        let sharp = self.heat_radius_m / 2.0;
        let spread = self.height_m.max(0.0) * self.spread_deg.to_radians();
        let radius = sharp.hypot(spread);
        let contrast = (sharp / radius).powi(2);
        (radius, contrast)
    }
}

/// Everything a frame depends on.
#[derive(Debug, Clone, Copy)]
pub struct Scene {
    pub pose: CameraPose,
    /// The streaming sensor's true intrinsics and distortion at its current zoom.
    pub camera: Intrinsics,
    /// Terrain height at the camera's look point, m up (the ground plane drawn).
    pub ground_height_m: f64,
    pub pad: PadView,
    pub heat: Option<HeatReflection>,
    pub max_range_m: f64,
    pub blur_sigma_px: f64,
    pub noise_sigma: f64,
}

/// Produces the pad's texture (`CV_8UC1`, black tags on white) at a side in pixels.
pub type PadTextureFn = Box<dyn FnMut(u32) -> Result<Mat, String> + Send>;

/// Renders frames, keeping its textures and buffers between frames.
pub struct Renderer {
    /// Ground mosaics per mip level, visible and IR (static data, shared by every renderer).
    ground_visible: Vec<BoxedRef<'static, Mat>>,
    ground_ir: Vec<BoxedRef<'static, Mat>>,
    pad_source: PadTextureFn,
    /// `pad_cache[k]`: the raw texture of side `PAD_MIN_SIDE << k`.
    pad_cache: Vec<Option<Mat>>,
    /// Appearance-mapped textures: `[visible, heated, passive][k]`.
    pad_look: [Vec<Option<Mat>>; 3],
    scratch: Mat,
    ground_small: Mat,
    noise: Mat,
    rng: opencv::core::RNG,
    /// Distortion remaps, one per distorted lens seen (at most a few: maps are rebuilt only
    /// when a lens's intrinsics change, e.g. a distorted zoom lens while it zooms).
    lens_maps: Vec<LensMap>,
    canvas: Mat,
    /// Copies of the pad lying in the scene ([`Renderer::with_decoys`]).
    decoys: Vec<PadPose>,
}

/// The pinhole canvas of a distorted lens and the remap from it to the frame.
struct LensMap {
    lens: Intrinsics,
    /// The pinhole the canvas is drawn with (the lens's focal lengths, its principal point
    /// moved by the canvas's margin, its size).
    canvas: Intrinsics,
    /// Fixed-point maps (`convertMaps` of the float maps: remap's fast path).
    map1: Mat,
    map2: Mat,
}

/// Keep at most this many lens maps (wide, IR, a zoom factor or two).
const LENS_MAPS: usize = 4;

impl LensMap {
    fn new(lens: &Intrinsics) -> Result<LensMap, SimError> {
        let (w, h) = (lens.width_px as i32, lens.height_px as i32);
        // The canvas must hold the undistorted rays of the frame's whole border (half a pixel
        // beyond the outer pixel centres, plus 2 px for interpolation).
        let (mut lo_u, mut lo_v, mut hi_u, mut hi_v) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        let n = 64;
        let (fw, fh) = (f64::from(w), f64::from(h));
        for i in 0..=n {
            let t = f64::from(i) / f64::from(n);
            for (u, v) in [
                (t * fw - 0.5, -0.5),
                (t * fw - 0.5, fh - 0.5),
                (-0.5, t * fh - 0.5),
                (fw - 0.5, t * fh - 0.5),
            ] {
                let (x, y) = lens.ray(u, v);
                let (pu, pv) = (lens.cx_px + lens.fx_px * x, lens.cy_px + lens.fy_px * y);
                lo_u = lo_u.min(pu);
                lo_v = lo_v.min(pv);
                hi_u = hi_u.max(pu);
                hi_v = hi_v.max(pv);
            }
        }
        let (lo_u, lo_v) = (lo_u.min(0.0).floor() - 2.0, lo_v.min(0.0).floor() - 2.0);
        let (hi_u, hi_v) = (hi_u.max(fw).ceil() + 2.0, hi_v.max(fh).ceil() + 2.0);
        // Even sizes keep the ground's half-resolution path.
        let cw = ((hi_u - lo_u) as u32 + 1) & !1;
        let ch = ((hi_v - lo_v) as u32 + 1) & !1;
        let canvas = Intrinsics {
            width_px: cw,
            height_px: ch,
            cx_px: lens.cx_px - lo_u,
            cy_px: lens.cy_px - lo_v,
            ..lens.pinhole()
        };
        let mut map_x = Mat::new_rows_cols_with_default(h, w, CV_32FC1, Scalar::all(0.0))?;
        let mut map_y = Mat::new_rows_cols_with_default(h, w, CV_32FC1, Scalar::all(0.0))?;
        {
            let mx = map_x.data_typed_mut::<f32>()?;
            let my = map_y.data_typed_mut::<f32>()?;
            let wu = w as usize;
            for j in 0..h as usize {
                for i in 0..wu {
                    let (x, y) = lens.ray(i as f64, j as f64);
                    mx[j * wu + i] = (canvas.cx_px + canvas.fx_px * x) as f32;
                    my[j * wu + i] = (canvas.cy_px + canvas.fy_px * y) as f32;
                }
            }
        }
        let (mut map1, mut map2) = (Mat::default(), Mat::default());
        imgproc::convert_maps(&map_x, &map_y, &mut map1, &mut map2, CV_16SC2, false)?;
        Ok(LensMap {
            lens: *lens,
            canvas,
            map1,
            map2,
        })
    }
}

/// Gray tiles of the finest level and its mips, built once per process (deterministic).
fn ground_tiles() -> &'static Vec<Vec<u8>> {
    static TILES: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    TILES.get_or_init(|| {
        let noise = ValueNoise::new(0x0067_7261_7373);
        let n = TILE_PX;
        let mut base = vec![0u8; n * n];
        // Periods in lattice cells must divide the tile: grass at several scales, snow patches.
        let octave = |x: f64, y: f64, cells: i64, salt: f64| {
            let s = cells as f64 / n as f64;
            noise.at_periodic(x * s + salt, y * s + salt, Some(cells))
        };
        for j in 0..n {
            for i in 0..n {
                let (x, y) = (i as f64, j as f64);
                let grass = 0.45 * octave(x, y, 128, 0.0)
                    + 0.3 * octave(x, y, 32, 0.0)
                    + 0.25 * octave(x, y, 256, 0.0);
                let field = octave(x, y, 4, 0.0) * 0.6 + octave(x, y, 8, 0.0) * 0.4;
                let snow = ((field - 0.25) / 0.15).clamp(0.0, 1.0);
                let g = 105.0 + 35.0 * grass + 15.0 * octave(x, y, 16, 0.0);
                let v = g + snow * (232.0 + 8.0 * grass - g);
                base[j * n + i] = v.round().clamp(0.0, 255.0) as u8;
            }
        }
        let mut levels = vec![base];
        let mut side = n;
        while side > 4 {
            let prev = &levels[levels.len() - 1];
            let half = side / 2;
            let mut next = vec![0u8; half * half];
            for j in 0..half {
                for i in 0..half {
                    let at =
                        |di: usize, dj: usize| u32::from(prev[(2 * j + dj) * side + 2 * i + di]);
                    next[j * half + i] =
                        ((at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1) + 2) / 4) as u8;
                }
            }
            levels.push(next);
            side = half;
        }
        levels
    })
}

/// The ground tiles of every level repeated to `MOSAIC_PX` texels a side, visible and IR. A
/// footprint inside the mosaic takes OpenCV's fast path (no border handling per pixel);
/// `BORDER_WRAP` still tiles beyond it.
struct Mosaics {
    visible: Vec<Vec<u8>>,
    ir: Vec<Vec<u8>>,
}

fn ground_mosaics() -> &'static Mosaics {
    static MOSAICS: OnceLock<Mosaics> = OnceLock::new();
    MOSAICS.get_or_init(|| {
        let tiles = ground_tiles();
        let repeat = |t: &[u8], side: usize| {
            let mut m = vec![0u8; MOSAIC_PX * MOSAIC_PX];
            for (j, row) in m.chunks_exact_mut(MOSAIC_PX).enumerate() {
                let src = &t[(j % side) * side..(j % side + 1) * side];
                for chunk in row.chunks_exact_mut(side) {
                    chunk.copy_from_slice(src);
                }
            }
            m
        };
        let visible: Vec<Vec<u8>> = tiles
            .iter()
            .enumerate()
            .map(|(k, t)| repeat(t, TILE_PX >> k))
            .collect();
        // IR: ambient with a faint trace of the ground's structure (moisture, shade).
        let ir = visible
            .iter()
            .map(|m| {
                m.iter()
                    .map(|&v| (level::AMBIENT_IR + (f64::from(v) - 128.0) * 0.08).round() as u8)
                    .collect()
            })
            .collect();
        Mosaics { visible, ir }
    })
}

fn mat3(h: &Matrix3<f64>) -> Result<Mat, SimError> {
    let mut m = Mat::new_rows_cols_with_default(3, 3, CV_64F, Scalar::all(0.0))?;
    for r in 0..3 {
        for c in 0..3 {
            *m.at_2d_mut::<f64>(r as i32, c as i32)? = h[(r, c)];
        }
    }
    Ok(m)
}

impl Renderer {
    pub fn new(pad_source: PadTextureFn, seed: u64) -> Result<Renderer, SimError> {
        let mosaics = ground_mosaics();
        let side = MOSAIC_PX as i32;
        let wrap = |levels: &'static [Vec<u8>]| -> Result<Vec<BoxedRef<'static, Mat>>, SimError> {
            levels
                .iter()
                .map(|m| Ok(Mat::new_rows_cols_with_data(side, side, m.as_slice())?))
                .collect()
        };
        let ground_visible = wrap(&mosaics.visible)?;
        let ground_ir = wrap(&mosaics.ir)?;
        let levels = (PAD_MAX_SIDE / PAD_MIN_SIDE).trailing_zeros() as usize + 1;
        Ok(Renderer {
            ground_visible,
            ground_ir,
            pad_source,
            pad_cache: vec![None; levels],
            pad_look: [vec![None; levels], vec![None; levels], vec![None; levels]],
            scratch: Mat::default(),
            ground_small: Mat::default(),
            noise: Mat::default(),
            rng: opencv::core::RNG::new((seed ^ 0x006e_6f69_7365) | 1)?,
            lens_maps: Vec::new(),
            canvas: Mat::default(),
            decoys: Vec::new(),
        })
    }

    /// Also draw a copy of the pad at each of `decoys` in every frame (the same texture and IR
    /// look; a `pad_hidden` fault does not cover them, and the drone's heat is mirrored only on
    /// the pad it flies over).
    pub fn with_decoys(self, decoys: Vec<PadPose>) -> Renderer {
        Renderer { decoys, ..self }
    }

    /// The map of `lens`, built when first seen (the oldest map is dropped beyond
    /// `LENS_MAPS`).
    fn lens_map(&mut self, lens: &Intrinsics) -> Result<usize, SimError> {
        if let Some(i) = self.lens_maps.iter().position(|m| m.lens == *lens) {
            return Ok(i);
        }
        if self.lens_maps.len() >= LENS_MAPS {
            self.lens_maps.remove(0);
        }
        self.lens_maps.push(LensMap::new(lens)?);
        Ok(self.lens_maps.len() - 1)
    }

    /// Render one frame into `out` (reallocated only when the sensor's size changes).
    pub fn render(&mut self, scene: &Scene, out: &mut Mat) -> Result<(), SimError> {
        let camera = scene.camera;
        let (w, h) = (camera.width_px as i32, camera.height_px as i32);
        if out.rows() != h || out.cols() != w || out.typ() != CV_8UC1 {
            *out = Mat::new_rows_cols_with_default(h, w, CV_8UC1, Scalar::all(0.0))?;
        }
        if camera.is_distorted() {
            let k = self.lens_map(&camera)?;
            let pinhole = self.lens_maps[k].canvas;
            let mut canvas = std::mem::take(&mut self.canvas);
            self.draw_pinhole(scene, &pinhole, &mut canvas)?;
            let map = &self.lens_maps[k];
            imgproc::remap(
                &canvas,
                out,
                &map.map1,
                &map.map2,
                imgproc::INTER_LINEAR,
                BORDER_REPLICATE,
                Scalar::all(0.0),
            )?;
            self.canvas = canvas;
        } else {
            self.draw_pinhole(scene, &camera, out)?;
        }
        if scene.blur_sigma_px > 0.0 {
            imgproc::gaussian_blur(
                &*out,
                &mut self.scratch,
                Size::new(0, 0),
                scene.blur_sigma_px,
                scene.blur_sigma_px,
                opencv::core::BORDER_REPLICATE,
            )?;
            std::mem::swap(out, &mut self.scratch);
        }
        if scene.noise_sigma > 0.0 {
            if self.noise.rows() != h || self.noise.cols() != w {
                self.noise = Mat::new_rows_cols_with_default(h, w, CV_8UC1, Scalar::all(0.0))?;
            }
            use opencv::core::RNGTrait;
            self.rng.fill(
                &mut self.noise,
                opencv::core::RNG_NORMAL,
                &Scalar::all(128.0),
                &Scalar::all(scene.noise_sigma),
                false,
            )?;
            opencv::core::add_weighted(
                &*out,
                1.0,
                &self.noise,
                1.0,
                -128.0,
                &mut self.scratch,
                -1,
            )?;
            std::mem::swap(out, &mut self.scratch);
        }
        Ok(())
    }

    /// The scene through the pinhole `camera` (no distortion) into `out`, at its size.
    fn draw_pinhole(
        &mut self,
        scene: &Scene,
        camera: &Intrinsics,
        out: &mut Mat,
    ) -> Result<(), SimError> {
        let (w, h) = (camera.width_px as i32, camera.height_px as i32);
        if out.rows() != h || out.cols() != w || out.typ() != CV_8UC1 {
            *out = Mat::new_rows_cols_with_default(h, w, CV_8UC1, Scalar::all(0.0))?;
        }
        let ir = camera.sensor == Sensor::Ir;
        let sky = if ir {
            level::SKY_IR
        } else {
            level::SKY_VISIBLE
        };
        self.draw_ground(scene, camera, out, Size::new(w, h), sky, ir)?;
        for k in 0..self.decoys.len() {
            let decoy = self.decoys[k];
            self.draw_pad(scene, &decoy, None, camera, out, ir)?;
        }
        if scene.pad.visible {
            self.draw_pad(scene, &scene.pad.pose, scene.heat, camera, out, ir)?;
        }
        Ok(())
    }

    fn draw_ground(
        &mut self,
        scene: &Scene,
        camera: &Intrinsics,
        out: &mut Mat,
        size: Size,
        sky: f64,
        ir: bool,
    ) -> Result<(), SimError> {
        let pose = &scene.pose;
        let (fx, fy, cx, cy) = (camera.fx_px, camera.fy_px, camera.cx_px, camera.cy_px);
        // Camera height above the ground plane; keep the plane below the camera.
        let cam_up = -pose.position_ned.z;
        let plane = scene.ground_height_m.min(cam_up - 0.05);
        let height = cam_up - plane;
        // Rays (x, y, 1) in camera coordinates go down by a . d; they meet the ground within the
        // range where a . d > height / max_range.
        let down_cam = pose.rotation.transpose() * Vector3::new(0.0, 0.0, 1.0);
        let visible = |u: f64, v: f64| {
            down_cam.x * (u - cx) / fx + down_cam.y * (v - cy) / fy + down_cam.z
                - height / scene.max_range_m
        };
        let corners = [
            (0.0, 0.0),
            (f64::from(size.width), 0.0),
            (f64::from(size.width), f64::from(size.height)),
            (0.0, f64::from(size.height)),
        ];
        let sky_poly = clip_half_plane(&corners, |u, v| -visible(u, v));
        if sky_poly.len() >= 3 && corners.iter().all(|&(u, v)| visible(u, v) <= 0.0) {
            out.set_to(&Scalar::all(sky), &opencv::core::no_array())?;
            return Ok(());
        }
        // The look point: where the optical axis meets the plane, or the farthest drawn ground.
        let axis = pose.rotation.column(2).into_owned();
        let range = if axis.z > height / scene.max_range_m {
            height / axis.z
        } else {
            scene.max_range_m
        };
        let look = pose.position_ned + axis * range;
        // Large frames draw the ground at a reduced resolution and scale it up: the ground is
        // background, and its warp is most of a frame's cost. The pad is drawn at full size.
        let div: i32 = if size.width >= 1280 && size.width % 2 == 0 && size.height % 2 == 0 {
            GROUND_DIV
        } else {
            1
        };
        let m_per_px = range / fx.min(fy) * f64::from(div);
        let level = ((m_per_px / TILE_BASE_M).log2().floor().max(0.0) as usize)
            .min(self.ground_visible.len() - 1);
        let texel_m = TILE_BASE_M * f64::from(1u32 << level);
        let tile_m = TILE_BASE_M * TILE_PX as f64;
        // Tile-aligned origin near the look point keeps texel coordinates small (OpenCV's warp
        // uses 16-bit fixed point).
        // Centre the mosaic on the look point (tile-aligned, so the pattern stays put).
        let half = ((MOSAIC_PX / (TILE_PX >> level)) / 2) as f64 * tile_m;
        let n0 = (look.x / tile_m).floor() * tile_m + half;
        let e0 = (look.y / tile_m).floor() * tile_m - half;
        // Texel (i, j): east = e0 + i * texel, north = n0 - j * texel.
        let tex_to_ground = Matrix3::new(0.0, -texel_m, n0, texel_m, 0.0, e0, 0.0, 0.0, 1.0);
        let hmat = pose.plane_homography(camera, plane) * tex_to_ground;
        let tile = if ir {
            &self.ground_ir[level]
        } else {
            &self.ground_visible[level]
        };
        if div > 1 {
            // Ground pixel (x, y) of the reduced image is at (d x + (d - 1) / 2, ...) in the frame.
            let d = f64::from(div);
            let off = (d - 1.0) / 2.0;
            let down = Matrix3::new(
                1.0 / d,
                0.0,
                -off / d,
                0.0,
                1.0 / d,
                -off / d,
                0.0,
                0.0,
                1.0,
            );
            let small = Size::new(size.width / div, size.height / div);
            imgproc::warp_perspective(
                tile,
                &mut self.ground_small,
                &mat3(&(down * hmat))?,
                small,
                imgproc::INTER_LINEAR,
                BORDER_WRAP,
                Scalar::all(0.0),
            )?;
            imgproc::resize(
                &self.ground_small,
                out,
                size,
                0.0,
                0.0,
                imgproc::INTER_LINEAR,
            )?;
        } else {
            imgproc::warp_perspective(
                tile,
                out,
                &mat3(&hmat)?,
                size,
                imgproc::INTER_LINEAR,
                BORDER_WRAP,
                Scalar::all(0.0),
            )?;
        }
        if sky_poly.len() >= 3 {
            let pts: Vector<Point> = sky_poly
                .iter()
                .map(|&(u, v)| Point::new(u.round() as i32, v.round() as i32))
                .collect();
            let polys: Vector<Vector<Point>> = std::iter::once(pts).collect();
            imgproc::fill_poly(
                out,
                &polys,
                Scalar::all(sky),
                imgproc::LINE_8,
                0,
                Point::new(0, 0),
            )?;
        }
        Ok(())
    }

    fn pad_texture(&mut self, k: usize, look: usize) -> Result<&Mat, SimError> {
        if self.pad_look[look][k].is_none() {
            if self.pad_cache[k].is_none() {
                let side = PAD_MIN_SIDE << k;
                let tex = (self.pad_source)(side).map_err(SimError::PadTexture)?;
                if tex.typ() != CV_8UC1 || tex.rows() != side as i32 || tex.cols() != side as i32 {
                    return Err(SimError::PadTexture(format!(
                        "expected a {side}x{side} CV_8UC1 texture, got {}x{} type {}",
                        tex.cols(),
                        tex.rows(),
                        tex.typ()
                    )));
                }
                self.pad_cache[k] = Some(tex);
            }
            let raw = self.pad_cache[k]
                .as_ref()
                .ok_or_else(|| SimError::PadTexture("cache".into()))?;
            // value = alpha * texel + beta maps black (0) and white (255) to the scene's levels.
            let (black, white) = match look {
                0 => (level::PAD_BLACK, level::PAD_WHITE),
                // Heated: the tag's black cells are the hot metal.
                1 => (level::HOT_IR, level::AMBIENT_IR),
                // Passive: the metal mirrors the cold sky, the rest is at ambient.
                _ => (level::MIRROR_IR, level::AMBIENT_IR),
            };
            let mut mapped = Mat::default();
            raw.convert_to(&mut mapped, CV_8UC1, (white - black) / 255.0, black)?;
            self.pad_look[look][k] = Some(mapped);
        }
        self.pad_look[look][k]
            .as_ref()
            .ok_or_else(|| SimError::PadTexture("cache".into()))
    }

    /// The pad's texture at `pad` (the scene's pad or a decoy), with `heat` mirrored on it.
    fn draw_pad(
        &mut self,
        scene: &Scene,
        pad: &PadPose,
        heat: Option<HeatReflection>,
        camera: &Intrinsics,
        out: &mut Mat,
        ir: bool,
    ) -> Result<(), SimError> {
        let look = match (ir, scene.pad.ir) {
            (false, _) => 0,
            (true, PadIr::Heated) => 1,
            (true, PadIr::Passive) => 2,
            // A printed pad is at ambient temperature: invisible in IR.
            (true, PadIr::None) => return Ok(()),
        };
        let Some(px) = pad_corners_px(&scene.pose, camera, pad, scene.max_range_m) else {
            return Ok(());
        };
        let (w, h) = (out.cols(), out.rows());
        let x0 = px.iter().map(|p| p[0]).fold(f64::MAX, f64::min).floor() as i64 - 1;
        let y0 = px.iter().map(|p| p[1]).fold(f64::MAX, f64::min).floor() as i64 - 1;
        let x1 = px.iter().map(|p| p[0]).fold(f64::MIN, f64::max).ceil() as i64 + 2;
        let y1 = px.iter().map(|p| p[1]).fold(f64::MIN, f64::max).ceil() as i64 + 2;
        let (x0, y0) = (x0.max(0), y0.max(0));
        let (x1, y1) = (x1.min(i64::from(w)), y1.min(i64::from(h)));
        if x1 <= x0 || y1 <= y0 {
            return Ok(());
        }
        let on_screen = (0..4)
            .map(|i| {
                let (a, b) = (px[i], px[(i + 1) % 4]);
                (a[0] - b[0]).hypot(a[1] - b[1])
            })
            .fold(0.0, f64::max);
        let mut k = 0usize;
        while (PAD_MIN_SIDE << k) < PAD_MAX_SIDE && f64::from(PAD_MIN_SIDE << k) < on_screen {
            k += 1;
        }
        let side = f64::from(PAD_MIN_SIDE << k);
        // Texel (i, j) centre is pad units ((i + 0.5) / side - 0.5, (j + 0.5) / side - 0.5).
        let tex_to_pad = Matrix3::new(
            1.0 / side,
            0.0,
            0.5 / side - 0.5,
            0.0,
            1.0 / side,
            0.5 / side - 0.5,
            0.0,
            0.0,
            1.0,
        );
        let shift = Matrix3::new(
            1.0,
            0.0,
            -(x0 as f64),
            0.0,
            1.0,
            -(y0 as f64),
            0.0,
            0.0,
            1.0,
        );
        let hmat = shift * scene.pose.surface_homography(camera, pad) * tex_to_pad;
        let heat = if look == 2 { heat } else { None };
        let roi_rect = Rect::new(x0 as i32, y0 as i32, (x1 - x0) as i32, (y1 - y0) as i32);
        let cached = self.pad_texture(k, look)?;
        // The heat reflection changes every frame: paint it on a copy.
        let warm;
        let texture: &Mat = match heat {
            Some(reflection) => {
                let mut copy = cached.try_clone()?;
                paint_heat(&mut copy, pad, &reflection)?;
                warm = copy;
                &warm
            }
            None => cached,
        };
        let mut roi = Mat::roi_mut(out, roi_rect)?;
        let roi_size = roi_rect.size();
        imgproc::warp_perspective(
            texture,
            &mut roi,
            &mat3(&hmat)?,
            roi_size,
            imgproc::INTER_LINEAR,
            BORDER_TRANSPARENT,
            Scalar::all(0.0),
        )?;
        Ok(())
    }
}

/// The pad's four corners (world drawing order, [`PadPose::corners`]) projected into the
/// frame through `camera` (distortion included), pixels with centres at integers (the frame
/// the renderer draws and the detector reports in); `None` when a corner is behind the camera
/// or past `max_range_m` (the pad is then not drawn).
pub fn pad_corners_px(
    pose: &CameraPose,
    camera: &Intrinsics,
    pad: &PadPose,
    max_range_m: f64,
) -> Option<[[f64; 2]; 4]> {
    let mut px = [[0.0; 2]; 4];
    for (i, c) in alight_core::PadLayout::CORNERS.iter().enumerate() {
        let cam = pose.to_camera(&pad.point_ned(*c));
        if cam.z < 0.05 || cam.z > max_range_m {
            return None;
        }
        let (u, v) = camera.project(&cam)?;
        px[i] = [u, v];
    }
    Some(px)
}

/// Add the mirrored drone heat to a passive pad's texture (pad space, so it stays on the pad).
fn paint_heat(tex: &mut Mat, pad: &PadPose, heat: &HeatReflection) -> Result<(), SimError> {
    let (radius_m, contrast) = heat.blob();
    if contrast <= 0.0 {
        return Ok(());
    }
    let side = tex.cols() as usize;
    let s = side as f64;
    let c = pad.world_to_pad(heat.under_drone_ne);
    let (ci, cj) = ((c[0] + 0.5) * s - 0.5, (c[1] + 0.5) * s - 0.5);
    let sigma = (radius_m / pad.side_m * s).max(0.5);
    let reach = 3.0 * sigma;
    let i0 = (ci - reach).floor().max(0.0) as usize;
    let j0 = (cj - reach).floor().max(0.0) as usize;
    let i1 = ((ci + reach).ceil().max(0.0) as usize).min(side);
    let j1 = ((cj + reach).ceil().max(0.0) as usize).min(side);
    if i0 >= i1 || j0 >= j1 {
        return Ok(());
    }
    let data = tex.data_bytes_mut()?;
    for j in j0..j1 {
        for i in i0..i1 {
            let d2 = (i as f64 - ci).powi(2) + (j as f64 - cj).powi(2);
            let wgt = contrast * (-d2 / (2.0 * sigma * sigma)).exp();
            let p = &mut data[j * side + i];
            let v = f64::from(*p);
            *p = (v + wgt * (level::DRONE_HEAT_IR - v))
                .round()
                .clamp(0.0, 255.0) as u8;
        }
    }
    Ok(())
}

/// Sutherland-Hodgman: the part of a convex polygon where `f(u, v) >= 0` (f affine).
fn clip_half_plane(poly: &[(f64, f64)], f: impl Fn(f64, f64) -> f64) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        let (fa, fb) = (f(a.0, a.1), f(b.0, b.1));
        if fa >= 0.0 {
            out.push(a);
        }
        if (fa >= 0.0) != (fb >= 0.0) {
            let t = fa / (fa - fb);
            out.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_plane_clip_of_a_rectangle() {
        let rect = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)];
        // Keep v <= 4 (the top part).
        let top = clip_half_plane(&rect, |_, v| 4.0 - v);
        assert_eq!(top.len(), 4);
        assert!(top.iter().all(|&(_, v)| v <= 4.0 + 1e-12));
        assert!(clip_half_plane(&rect, |_, _| -1.0).is_empty());
        assert_eq!(clip_half_plane(&rect, |_, _| 1.0).len(), 4);
    }

    #[test]
    fn heat_blob_brightens_and_sharpens_as_the_drone_descends() {
        let at = |h| HeatReflection {
            under_drone_ne: [0.0; 2],
            height_m: h,
            heat_radius_m: 0.3,
            spread_deg: 2.0,
        };
        let (r20, c20) = at(20.0).blob();
        let (r7, c7) = at(7.0).blob();
        let (r1, c1) = at(1.0).blob();
        assert!(c20 < c7 && c7 < c1 && c1 <= 1.0, "{c20} {c7} {c1}");
        assert!(r20 > r7 && r7 > r1 && r1 >= 0.15, "{r20} {r7} {r1}");
    }
}
