//! Camera calibration from views of a chessboard or an AprilTag grid: OpenCV's calib3d does the
//! work
//! (`findChessboardCorners`, `cornerSubPix`, `calibrateCamera`, `projectPoints`); this module
//! collects the views, says which it rejected and why, and reports the result in the camera
//! file's model (fx, fy, cx, cy in pixels of the image, OpenCV's distortion order).
//!
//! Corner detection follows OpenCV's own calibration sample (`samples/cpp/calibration.cpp`), so
//! the same images and flags give the same result as its reference
//! (`left_intrinsics.yml` of Debian's `opencv-doc`): adaptive threshold, normalised image and
//! the fast check, then sub-pixel refinement in its 11 px window (half-side), narrowed where
//! the squares image smaller than that window.

use crate::detector::{mat_gray_view, Detector};
use crate::error::VisionError;
use alight_core::camera::Calibration;
use alight_core::{DetectorSettings, TagFamily};
use opencv::core::{self, Mat, Point2f, Point3f, Size, TermCriteria, Vector};
use opencv::prelude::*;
use opencv::{calib3d, imgproc};
use serde::Serialize;

/// A chessboard target: its count of INNER corners along each side (OpenCV's pattern size:
/// a board of 10 x 7 squares has 9 x 6 inner corners) and the side of one square.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chessboard {
    pub inner_cols: u32,
    pub inner_rows: u32,
    pub square_m: f64,
}

impl Chessboard {
    /// A board of `inner_cols` x `inner_rows` inner corners (each at least 2) and squares of
    /// `square_m` metres (finite, positive).
    pub fn new(inner_cols: u32, inner_rows: u32, square_m: f64) -> Result<Chessboard, VisionError> {
        if inner_cols < 2 || inner_rows < 2 || inner_cols > 100 || inner_rows > 100 {
            return Err(VisionError::BadSettings {
                field: "chessboard",
                reason: format!(
                    "{inner_cols}x{inner_rows} inner corners: each side needs 2 to 100"
                ),
            });
        }
        if !(square_m.is_finite() && square_m > 0.0) {
            return Err(VisionError::BadSettings {
                field: "square size",
                reason: format!("{square_m} m is not a positive length"),
            });
        }
        Ok(Chessboard {
            inner_cols,
            inner_rows,
            square_m,
        })
    }

    fn pattern(&self) -> Size {
        Size::new(self.inner_cols as i32, self.inner_rows as i32)
    }

    fn corner_count(&self) -> usize {
        (self.inner_cols * self.inner_rows) as usize
    }

    /// The corners on the board's plane, row by row, in OpenCV's order of detection.
    fn object_points(&self) -> Vector<Point3f> {
        let s = self.square_m as f32;
        (0..self.inner_rows)
            .flat_map(|i| {
                (0..self.inner_cols).map(move |j| Point3f::new(j as f32 * s, i as f32 * s, 0.0))
            })
            .collect()
    }
}

/// An AprilTag grid target (as Kalibr's "aprilgrid"): `cols` x `rows` tags of one of alight's
/// families, ids `first_id, first_id + 1, ...` row by row from the top left, each tag's black
/// quad `tag_m` on a side, quads `spacing` x `tag_m` apart. Detected with libapriltag, so one
/// printed target serves the calibration and the landing's detector; a view needs only part of
/// the grid, and each tag found gives its four quad corners.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AprilGrid {
    pub family: TagFamily,
    pub cols: u32,
    pub rows: u32,
    pub tag_m: f64,
    pub spacing: f64,
    pub first_id: u32,
}

/// Fewest grid tags a view must show (16 corners): fewer leave the view's pose barely fixed.
pub const MIN_GRID_TAGS: usize = 4;

impl AprilGrid {
    pub fn new(
        family: TagFamily,
        (cols, rows): (u32, u32),
        tag_m: f64,
        spacing: f64,
        first_id: u32,
    ) -> Result<AprilGrid, VisionError> {
        let bad =
            |field: &'static str, reason: String| Err(VisionError::BadSettings { field, reason });
        if !(2..=100).contains(&cols) || !(2..=100).contains(&rows) {
            return bad(
                "aprilgrid",
                format!("{cols}x{rows} tags: each side needs 2 to 100"),
            );
        }
        if !(tag_m.is_finite() && tag_m > 0.0) {
            return bad("tag size", format!("{tag_m} m is not a positive length"));
        }
        if !(spacing.is_finite() && (0.0..=2.0).contains(&spacing)) {
            return bad(
                "tag spacing",
                format!("{spacing} is outside [0, 2] tag sides"),
            );
        }
        Ok(AprilGrid {
            family,
            cols,
            rows,
            tag_m,
            spacing,
            first_id,
        })
    }

    /// The grid position of tag `id`, if it is one of the grid's.
    fn place(&self, id: u32) -> Option<(u32, u32)> {
        let k = id.checked_sub(self.first_id)?;
        (k < self.cols * self.rows).then(|| (k % self.cols, k / self.cols))
    }

    /// The grid-plane point of one corner of tag `id`, given in the tag's coordinates
    /// (`[-1, 1]²`, x right and y down as printed).
    fn object_point(&self, id: u32, corner: [f64; 2]) -> Option<Point3f> {
        let (c, r) = self.place(id)?;
        let pitch = self.tag_m * (1.0 + self.spacing);
        let x = f64::from(c) * pitch + (corner[0] + 1.0) / 2.0 * self.tag_m;
        let y = f64::from(r) * pitch + (corner[1] + 1.0) / 2.0 * self.tag_m;
        Some(Point3f::new(x as f32, y as f32, 0.0))
    }
}

/// What the views show.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    Chessboard(Chessboard),
    AprilGrid(AprilGrid),
}

/// OpenCV's calibration flags that `alight calibrate` offers; all off is OpenCV's default
/// (flags 0).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct CalibrationFlags {
    /// `CALIB_FIX_ASPECT_RATIO`: fx / fy stays 1 (square pixels).
    pub fix_aspect_ratio: bool,
    /// `CALIB_ZERO_TANGENT_DIST`: p1 = p2 = 0.
    pub zero_tangent: bool,
    /// `CALIB_RATIONAL_MODEL`: eight coefficients (k1 k2 p1 p2 k3 k4 k5 k6).
    pub rational: bool,
    /// `CALIB_FIX_K3`: k3 = 0. For a narrow lens (the H20T's IR sensor, 32 deg across), whose
    /// views cannot tell k2 from k3: left free, the two grow large with opposite signs, fit
    /// the views and bend the frame's corners, where no view reaches.
    pub fix_k3: bool,
}

impl CalibrationFlags {
    /// The flags as OpenCV's bit set.
    pub fn opencv(self) -> i32 {
        let mut f = 0;
        if self.fix_aspect_ratio {
            f |= calib3d::CALIB_FIX_ASPECT_RATIO;
        }
        if self.zero_tangent {
            f |= calib3d::CALIB_ZERO_TANGENT_DIST;
        }
        if self.rational {
            f |= calib3d::CALIB_RATIONAL_MODEL;
        }
        if self.fix_k3 {
            f |= calib3d::CALIB_FIX_K3;
        }
        f
    }
}

/// Fewest views a calibration accepts. Four parameters of the pinhole and up to eight of the
/// distortion from views that each fix six of their own: OpenCV solves from three, but the
/// distortion terms are then barely constrained; its documentation asks for ten or more.
pub const MIN_VIEWS: usize = 5;

/// A view whose reprojection error exceeds both this (px) and [`WORSE_THAN_MEDIAN`] times the
/// median view's is "much worse than the rest" (corners found on the wrong squares, a blurred
/// or moving board) and is left out. OpenCV's own sample set has one view at 6 times the median
/// (1.18 px against 0.19), which its reference calibration keeps, and so does this rule.
pub const WORSE_FLOOR_PX: f64 = 2.0;
pub const WORSE_THAN_MEDIAN: f64 = 5.0;

/// Why a view did not enter the calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Rejection {
    /// The file could not be read as an image.
    Unreadable { reason: String },
    /// The chessboard was not found (or not all of its inner corners), or fewer than
    /// [`MIN_GRID_TAGS`] of the grid's tags.
    NoTarget,
    /// The image's size differs from the first view's.
    SizeDiffers {
        width_px: u32,
        height_px: u32,
        expected_width_px: u32,
        expected_height_px: u32,
    },
    /// Its reprojection error is much worse than the other views' ([`WORSE_FLOOR_PX`],
    /// [`WORSE_THAN_MEDIAN`]).
    MuchWorse { rms_px: f64, median_rms_px: f64 },
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::Unreadable { reason } => write!(f, "unreadable: {reason}"),
            Rejection::NoTarget => f.write_str("no target found"),
            Rejection::SizeDiffers {
                width_px,
                height_px,
                expected_width_px,
                expected_height_px,
            } => write!(
                f,
                "image is {width_px}x{height_px}, the first view was \
                 {expected_width_px}x{expected_height_px}"
            ),
            Rejection::MuchWorse {
                rms_px,
                median_rms_px,
            } => write!(
                f,
                "reprojection error {rms_px:.3} px, much worse than the median view's \
                 {median_rms_px:.3} px"
            ),
        }
    }
}

/// A view left out, and why.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RejectedView {
    pub file: String,
    pub reason: Rejection,
}

/// A view that entered the calibration and its own RMS reprojection error.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UsedView {
    pub file: String,
    pub rms_px: f64,
}

/// What adding one image to a [`Calibrator`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum ViewOutcome {
    /// The target was found: this many corners.
    Found {
        corners: usize,
    },
    Rejected(Rejection),
}

/// One corner's reprojection: where it was found and where the calibrated model puts it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Residual {
    pub found_px: [f64; 2],
    pub projected_px: [f64; 2],
}

/// The result of a calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationReport {
    pub width_px: u32,
    pub height_px: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// OpenCV's order: k1, k2, p1, p2, k3 (and k4, k5, k6 with the rational model).
    pub distortion: Vec<f64>,
    /// OpenCV's RMS reprojection error over every corner of every used view.
    pub rms_px: f64,
    /// One standard deviation of each of the above, OpenCV's estimate from the residuals and
    /// the views' geometry: how well the views pin the camera down (more views, tilted more,
    /// shrink it).
    pub std: StdDeviations,
    pub flags: CalibrationFlags,
    pub views_used: usize,
    pub views: Vec<UsedView>,
    pub views_rejected: Vec<RejectedView>,
    /// Every used corner's reprojection (for the residual plot); not printed.
    #[serde(skip)]
    pub residuals: Vec<Residual>,
}

/// Standard deviations of a calibration's terms (`calibrateCameraExtended`), px for the
/// intrinsics; a term held fixed by a flag has none (zero). OpenCV also reports zero for a
/// principal point the views leave undetermined (seen at the zoom lens' longest factor).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StdDeviations {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// In the order of [`CalibrationReport::distortion`].
    pub distortion: Vec<f64>,
}

impl CalibrationReport {
    /// The optical axis' uncertainty as an angle, deg: the principal point's standard deviation
    /// over the focal length (a principal point off by it turns every direction by as much).
    pub fn axis_std_deg(&self) -> f64 {
        (self.std.cx / self.fx)
            .hypot(self.std.cy / self.fy)
            .atan()
            .to_degrees()
    }

    /// The result in the camera file's model; none with the rational model's eight
    /// coefficients (the camera file holds five).
    pub fn calibration(&self) -> Option<Calibration> {
        Some(Calibration {
            fx_px: self.fx,
            fy_px: self.fy,
            cx_px: self.cx,
            cy_px: self.cy,
            distortion: self.distortion.as_slice().try_into().ok()?,
        })
    }
}

/// A calibration that could not be made.
#[derive(Debug, thiserror::Error)]
pub enum CalibrateError {
    #[error("no view shows the target ({rejected} image(s) rejected)")]
    NoTarget { rejected: usize },
    #[error(
        "only {found} view(s) show the target well enough; a calibration needs at least \
         {needed}"
    )]
    TooFewViews { found: usize, needed: usize },
    #[error(transparent)]
    Vision(#[from] VisionError),
}

impl From<opencv::Error> for CalibrateError {
    fn from(e: opencv::Error) -> Self {
        CalibrateError::Vision(VisionError::OpenCv(e))
    }
}

struct View {
    file: String,
    /// The target-plane points found, and where.
    object: Vector<Point3f>,
    corners: Vector<Point2f>,
}

/// Collects views of a target and calibrates from them.
pub struct Calibrator {
    target: Target,
    /// libapriltag for an AprilTag grid (exact decodes only: a wrong id would move a corner).
    detector: Option<Detector>,
    flags: CalibrationFlags,
    size: Option<(u32, u32)>,
    views: Vec<View>,
    rejected: Vec<RejectedView>,
}

impl Calibrator {
    pub fn new(target: Target, flags: CalibrationFlags) -> Result<Calibrator, VisionError> {
        let detector = match target {
            Target::Chessboard(_) => None,
            Target::AprilGrid(g) => Some(Detector::for_family(
                g.family,
                &DetectorSettings {
                    quad_decimate: 1.0,
                    refine_edges: true,
                    threads: 1,
                    max_hamming: 0,
                    ..DetectorSettings::default()
                },
            )?),
        };
        Ok(Calibrator {
            target,
            detector,
            flags,
            size: None,
            views: Vec::new(),
            rejected: Vec::new(),
        })
    }

    /// Look for the target in one 8-bit grayscale image named `file`.
    pub fn add_image(&mut self, file: &str, gray: &Mat) -> Result<ViewOutcome, VisionError> {
        if gray.typ() != core::CV_8UC1 || gray.empty() {
            return Err(VisionError::BadImage(format!(
                "{file}: expected a non-empty 8-bit grayscale image"
            )));
        }
        let (w, h) = (gray.cols() as u32, gray.rows() as u32);
        let (ew, eh) = *self.size.get_or_insert((w, h));
        if (w, h) != (ew, eh) {
            return Ok(self.reject(
                file,
                Rejection::SizeDiffers {
                    width_px: w,
                    height_px: h,
                    expected_width_px: ew,
                    expected_height_px: eh,
                },
            ));
        }
        let found = match (self.target, self.detector.as_mut()) {
            (Target::Chessboard(board), _) => chessboard_corners(gray, &board)?,
            (Target::AprilGrid(grid), Some(detector)) => grid_corners(gray, &grid, detector)?,
            (Target::AprilGrid(_), None) => return Err(VisionError::DetectorCreate),
        };
        let Some((object, corners)) = found else {
            return Ok(self.reject(file, Rejection::NoTarget));
        };
        let n = corners.len();
        self.views.push(View {
            file: file.to_string(),
            object,
            corners,
        });
        Ok(ViewOutcome::Found { corners: n })
    }

    /// Record a view that could not be used before detection (e.g. an unreadable file).
    pub fn reject(&mut self, file: &str, reason: Rejection) -> ViewOutcome {
        self.rejected.push(RejectedView {
            file: file.to_string(),
            reason: reason.clone(),
        });
        ViewOutcome::Rejected(reason)
    }

    /// Calibrate from the views found; leave out views much worse than the rest and calibrate
    /// again without them.
    pub fn solve(mut self) -> Result<CalibrationReport, CalibrateError> {
        let Some((w, h)) = self.size else {
            return Err(CalibrateError::NoTarget {
                rejected: self.rejected.len(),
            });
        };
        if self.views.is_empty() {
            return Err(CalibrateError::NoTarget {
                rejected: self.rejected.len(),
            });
        }
        let first = self.run(w, h)?;
        let median = median(first.per_view.iter().copied());
        let worse = |rms: f64| rms > WORSE_FLOOR_PX && rms > WORSE_THAN_MEDIAN * median;
        let solved = if first.per_view.iter().any(|&r| worse(r)) {
            let views = std::mem::take(&mut self.views);
            for (v, &rms) in views.into_iter().zip(&first.per_view) {
                if worse(rms) {
                    self.rejected.push(RejectedView {
                        file: v.file,
                        reason: Rejection::MuchWorse {
                            rms_px: rms,
                            median_rms_px: median,
                        },
                    });
                } else {
                    self.views.push(v);
                }
            }
            self.run(w, h)?
        } else {
            first
        };
        let m = &solved.camera;
        let at = |r: i32, c: i32| m.at_2d::<f64>(r, c).copied();
        Ok(CalibrationReport {
            width_px: w,
            height_px: h,
            fx: at(0, 0)?,
            fy: at(1, 1)?,
            cx: at(0, 2)?,
            cy: at(1, 2)?,
            distortion: solved.distortion,
            rms_px: solved.rms_px,
            std: solved.std,
            flags: self.flags,
            views_used: self.views.len(),
            views: self
                .views
                .iter()
                .zip(&solved.per_view)
                .map(|(v, &rms_px)| UsedView {
                    file: v.file.clone(),
                    rms_px,
                })
                .collect(),
            views_rejected: self.rejected,
            residuals: solved.residuals,
        })
    }

    fn run(&self, w: u32, h: u32) -> Result<Solved, CalibrateError> {
        if self.views.len() < MIN_VIEWS {
            return Err(CalibrateError::TooFewViews {
                found: self.views.len(),
                needed: MIN_VIEWS,
            });
        }
        let object: Vector<Vector<Point3f>> = self.views.iter().map(|v| v.object.clone()).collect();
        let image: Vector<Vector<Point2f>> = self.views.iter().map(|v| v.corners.clone()).collect();
        // Identity start: with CALIB_FIX_ASPECT_RATIO OpenCV keeps its fx / fy, 1.
        let mut camera = Mat::eye(3, 3, core::CV_64F)?.to_mat()?;
        // OpenCV fills an empty matrix with 14 coefficients; the model's own count is 5, or 8
        // with the rational model.
        let n = if self.flags.rational { 8 } else { 5 };
        let mut distortion = Mat::zeros(n, 1, core::CV_64F)?.to_mat()?;
        let mut rvecs = Vector::<Mat>::new();
        let mut tvecs = Vector::<Mat>::new();
        let mut std_intrinsics = Mat::default();
        let rms_px = calib3d::calibrate_camera_extended(
            &object,
            &image,
            Size::new(w as i32, h as i32),
            &mut camera,
            &mut distortion,
            &mut rvecs,
            &mut tvecs,
            &mut std_intrinsics,
            &mut core::no_array(),
            &mut core::no_array(),
            self.flags.opencv(),
            TermCriteria {
                typ: core::TermCriteria_EPS + core::TermCriteria_COUNT,
                max_count: 30,
                epsilon: f64::EPSILON,
            },
        )?;
        let mut per_view = Vec::with_capacity(self.views.len());
        let mut residuals = Vec::new();
        for (i, v) in self.views.iter().enumerate() {
            let mut projected = Vector::<Point2f>::new();
            calib3d::project_points(
                &v.object,
                &rvecs.get(i)?,
                &tvecs.get(i)?,
                &camera,
                &distortion,
                &mut projected,
                &mut core::no_array(),
                0.0,
            )?;
            let mut sum = 0.0;
            for (f, p) in v.corners.iter().zip(projected.iter()) {
                let (dx, dy) = (f64::from(p.x - f.x), f64::from(p.y - f.y));
                sum += dx * dx + dy * dy;
                residuals.push(Residual {
                    found_px: [f64::from(f.x), f64::from(f.y)],
                    projected_px: [f64::from(p.x), f64::from(p.y)],
                });
            }
            per_view.push((sum / v.corners.len() as f64).sqrt());
        }
        let distortion = (0..n.min(distortion.total() as i32))
            .map(|i| distortion.at::<f64>(i).copied())
            .collect::<Result<Vec<f64>, _>>()?;
        // fx, fy, cx, cy, then the distortion terms in their order.
        let sd = |i: i32| -> Result<f64, opencv::Error> {
            if i < std_intrinsics.total() as i32 {
                std_intrinsics.at::<f64>(i).copied()
            } else {
                Ok(0.0)
            }
        };
        let std = StdDeviations {
            // With a fixed aspect ratio fx follows fy: OpenCV reports the pair's under fy.
            fx: if self.flags.fix_aspect_ratio {
                sd(1)?
            } else {
                sd(0)?
            },
            fy: sd(1)?,
            cx: sd(2)?,
            cy: sd(3)?,
            distortion: (0..distortion.len() as i32)
                .map(|i| sd(4 + i))
                .collect::<Result<_, _>>()?,
        };
        Ok(Solved {
            camera,
            distortion,
            std,
            rms_px,
            per_view,
            residuals,
        })
    }
}

struct Solved {
    camera: Mat,
    distortion: Vec<f64>,
    std: StdDeviations,
    rms_px: f64,
    per_view: Vec<f64>,
    residuals: Vec<Residual>,
}

/// A view's target-plane points and where they were found.
type Found = (Vector<Point3f>, Vector<Point2f>);

/// A chessboard's inner corners, refined to sub-pixel, with their board points; none unless
/// every corner is found.
fn chessboard_corners(gray: &Mat, board: &Chessboard) -> Result<Option<Found>, VisionError> {
    let mut corners = Vector::<Point2f>::new();
    let found = calib3d::find_chessboard_corners(
        gray,
        board.pattern(),
        &mut corners,
        calib3d::CALIB_CB_ADAPTIVE_THRESH
            | calib3d::CALIB_CB_NORMALIZE_IMAGE
            | calib3d::CALIB_CB_FAST_CHECK,
    )?;
    if !found || corners.len() != board.corner_count() {
        return Ok(None);
    }
    let half = subpixel_half_window(&corners, board.inner_cols as usize);
    imgproc::corner_sub_pix(
        gray,
        &mut corners,
        Size::new(half, half),
        Size::new(-1, -1),
        TermCriteria {
            typ: core::TermCriteria_EPS + core::TermCriteria_COUNT,
            max_count: 30,
            epsilon: 0.0001,
        },
    )?;
    Ok(Some((board.object_points(), corners)))
}

/// The quad corners of the grid's tags libapriltag decodes, with their grid points; none below
/// [`MIN_GRID_TAGS`] tags. Other tags in view (another family's, ids off the grid) are ignored.
fn grid_corners(
    gray: &Mat,
    grid: &AprilGrid,
    detector: &mut Detector,
) -> Result<Option<Found>, VisionError> {
    let tags = detector.detect_tags(mat_gray_view(gray)?, false)?;
    let mut object = Vector::<Point3f>::new();
    let mut image = Vector::<Point2f>::new();
    let mut seen = std::collections::BTreeSet::new();
    for t in tags.iter().filter(|t| t.family == grid.family) {
        if grid.place(t.id).is_none() || !seen.insert(t.id) {
            continue;
        }
        // The library's corner order, in tag coordinates.
        for (corner, px) in [[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]]
            .into_iter()
            .zip(t.corners_px)
        {
            if let Some(p) = grid.object_point(t.id, corner) {
                object.push(p);
                image.push(Point2f::new(px[0] as f32, px[1] as f32));
            }
        }
    }
    Ok((seen.len() >= MIN_GRID_TAGS).then_some((object, image)))
}

/// Corners at least this far apart (px) are refined in OpenCV's sample's window (half-side 11),
/// the one its reference calibration used; closer ones in a window half their spacing.
const KEEP_WINDOW_FROM_PX: f64 = 18.0;

/// Half the side of `cornerSubPix`'s search window, px: OpenCV's sample's 11 where the squares
/// are large ([`KEEP_WINDOW_FROM_PX`]), half the corners' spacing where they image smaller, so
/// that the window does not take in the next corners (a window much wider than a square pulls
/// the corner toward its neighbours: views of 11-18 px squares reprojected 3 px off). Narrower
/// windows would fit OpenCV's sample better still (its worst view, 22 px squares, 1.2 px off in
/// its reference) but no longer reproduce that reference.
fn subpixel_half_window(corners: &Vector<Point2f>, cols: usize) -> i32 {
    let p: Vec<Point2f> = corners.iter().collect();
    let d = |a: Point2f, b: Point2f| f64::from((a.x - b.x).hypot(a.y - b.y));
    let mut nearest = f64::INFINITY;
    for (i, &a) in p.iter().enumerate() {
        if (i + 1) % cols != 0 {
            if let Some(&b) = p.get(i + 1) {
                nearest = nearest.min(d(a, b));
            }
        }
        if let Some(&b) = p.get(i + cols) {
            nearest = nearest.min(d(a, b));
        }
    }
    if nearest >= KEEP_WINDOW_FROM_PX {
        11
    } else {
        (nearest * 0.5).floor().clamp(2.0, 11.0) as i32
    }
}

fn median(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => (v[n / 2 - 1] + v[n / 2]) / 2.0,
    }
}

/// Draw the residuals across the frame: each corner as a dot where it was found and a line to
/// where the calibration projects it, lengthened `gain` times, on a white image of the
/// calibrated frame's size scaled to at most `max_side` pixels.
pub fn residual_plot(
    report: &CalibrationReport,
    gain: f64,
    max_side: u32,
) -> Result<Mat, VisionError> {
    let scale = (f64::from(max_side) / f64::from(report.width_px.max(report.height_px))).min(1.0);
    let (w, h) = (
        (f64::from(report.width_px) * scale).round().max(1.0) as i32,
        (f64::from(report.height_px) * scale).round().max(1.0) as i32,
    );
    let mut out = Mat::new_rows_cols_with_default(h, w, core::CV_8UC3, core::Scalar::all(255.0))?;
    let px = |p: [f64; 2]| {
        core::Point::new((p[0] * scale).round() as i32, (p[1] * scale).round() as i32)
    };
    for r in &report.residuals {
        let tip = [
            r.found_px[0] + gain * (r.projected_px[0] - r.found_px[0]),
            r.found_px[1] + gain * (r.projected_px[1] - r.found_px[1]),
        ];
        imgproc::line(
            &mut out,
            px(r.found_px),
            px(tip),
            core::Scalar::new(0.0, 0.0, 200.0, 0.0),
            1,
            imgproc::LINE_AA,
            0,
        )?;
        imgproc::circle(
            &mut out,
            px(r.found_px),
            1,
            core::Scalar::new(0.0, 0.0, 0.0, 0.0),
            -1,
            imgproc::LINE_8,
            0,
        )?;
    }
    let label = format!(
        "residuals x{gain:.0}: RMS {:.3} px over {} views",
        report.rms_px, report.views_used
    );
    imgproc::put_text(
        &mut out,
        &label,
        core::Point::new(8, 20),
        imgproc::FONT_HERSHEY_SIMPLEX,
        0.5,
        core::Scalar::new(0.0, 0.0, 0.0, 0.0),
        1,
        imgproc::LINE_AA,
        false,
    )?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boards_need_two_corners_a_side_and_a_positive_square() {
        assert!(Chessboard::new(9, 6, 0.025).is_ok());
        assert!(Chessboard::new(1, 6, 0.025).is_err());
        assert!(Chessboard::new(9, 6, 0.0).is_err());
        assert!(Chessboard::new(9, 6, f64::NAN).is_err());
    }

    #[test]
    fn object_points_run_along_the_rows_first() {
        let b = Chessboard::new(3, 2, 0.5).unwrap();
        let p: Vec<(f32, f32)> = b.object_points().iter().map(|p| (p.x, p.y)).collect();
        assert_eq!(
            p,
            vec![
                (0.0, 0.0),
                (0.5, 0.0),
                (1.0, 0.0),
                (0.0, 0.5),
                (0.5, 0.5),
                (1.0, 0.5)
            ]
        );
    }

    #[test]
    fn grid_tags_are_placed_row_by_row_from_the_first_id() {
        let g = AprilGrid::new(TagFamily::Tag36h11, (3, 2), 0.08, 0.25, 10).unwrap();
        assert_eq!(g.place(10), Some((0, 0)));
        assert_eq!(g.place(14), Some((1, 1)));
        assert_eq!(g.place(9), None);
        assert_eq!(g.place(16), None);
        // Tag 14's top-left and bottom-right quad corners: one pitch (0.1 m) right and down.
        let tl = g.object_point(14, [-1.0, -1.0]).unwrap();
        let br = g.object_point(14, [1.0, 1.0]).unwrap();
        assert!(
            (tl.x - 0.1).abs() < 1e-6 && (tl.y - 0.1).abs() < 1e-6,
            "{tl:?}"
        );
        assert!(
            (br.x - 0.18).abs() < 1e-6 && (br.y - 0.18).abs() < 1e-6,
            "{br:?}"
        );
        assert!(AprilGrid::new(TagFamily::Tag36h11, (1, 2), 0.08, 0.25, 0).is_err());
        assert!(AprilGrid::new(TagFamily::Tag36h11, (3, 2), -0.08, 0.25, 0).is_err());
        assert!(AprilGrid::new(TagFamily::Tag36h11, (3, 2), 0.08, 3.0, 0).is_err());
    }

    #[test]
    fn flags_map_to_opencv_bits() {
        assert_eq!(CalibrationFlags::default().opencv(), 0);
        let all = CalibrationFlags {
            fix_aspect_ratio: true,
            zero_tangent: true,
            rational: true,
            fix_k3: true,
        };
        assert_eq!(
            all.opencv(),
            calib3d::CALIB_FIX_ASPECT_RATIO
                | calib3d::CALIB_ZERO_TANGENT_DIST
                | calib3d::CALIB_RATIONAL_MODEL
                | calib3d::CALIB_FIX_K3
        );
    }

    #[test]
    fn a_blank_image_has_no_target_and_nothing_solves() {
        let mut c = Calibrator::new(
            Target::Chessboard(Chessboard::new(9, 6, 0.025).unwrap()),
            CalibrationFlags::default(),
        )
        .unwrap();
        let blank =
            Mat::new_rows_cols_with_default(480, 640, core::CV_8UC1, core::Scalar::all(128.0))
                .unwrap();
        assert_eq!(
            c.add_image("blank.png", &blank).unwrap(),
            ViewOutcome::Rejected(Rejection::NoTarget)
        );
        assert!(matches!(
            c.solve(),
            Err(CalibrateError::NoTarget { rejected: 1 })
        ));
    }

    #[test]
    fn the_median_of_an_even_count_is_the_mean_of_the_middle_two() {
        assert_eq!(median([3.0, 1.0, 2.0].into_iter()), 2.0);
        assert_eq!(median([4.0, 1.0, 2.0, 3.0].into_iter()), 2.5);
    }
}
