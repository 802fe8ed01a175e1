//! The pad detector: libapriltag on the frame's own gray buffer, detections in OpenCV's pixel
//! convention, tags of the selected pad turned into one [`PadObservation`].

use crate::ffi::{self, ApriltagDetection, ApriltagDetector, Family, ImageU8};
use crate::pool::WorkerPool;
use crate::VisionError;
use alight_core::angle::wrap_deg;
use alight_core::geometry::{pixel_area_fraction, project, shoelace_area, tag_x_axis_angle_deg};
use alight_core::{DetectorSettings, Inversion, PadLayout, PadTag, Sensor, TagFamily};
use alight_vehicle::{Frame, PixelFormat};
use opencv::core::{Mat, CV_8UC1, CV_8UC3};
use opencv::imgproc;
use opencv::prelude::*;
use std::ptr::NonNull;
use std::time::{Duration, Instant};

/// A borrowed 8-bit gray image: `height` rows of `stride` bytes, the first `width` of each used.
#[derive(Debug, Clone, Copy)]
pub struct GrayView<'a> {
    pub width: u32,
    pub height: u32,
    pub stride: usize,
    pub data: &'a [u8],
}

impl GrayView<'_> {
    /// Check that the buffer holds the image and that the library can address it (`i32`).
    pub fn validate(&self) -> Result<(), VisionError> {
        let bad = |reason: String| Err(VisionError::BadImage(reason));
        if self.width == 0 || self.height == 0 {
            return bad(format!("empty image {}x{}", self.width, self.height));
        }
        if i32::try_from(self.width).is_err()
            || i32::try_from(self.height).is_err()
            || i32::try_from(self.stride).is_err()
        {
            return bad(format!(
                "image {}x{} (stride {}) too large",
                self.width, self.height, self.stride
            ));
        }
        if self.stride < self.width as usize {
            return bad(format!("stride {} below width {}", self.stride, self.width));
        }
        let needed = self.stride * (self.height as usize - 1) + self.width as usize;
        if self.data.len() < needed {
            return bad(format!(
                "buffer of {} bytes for {}x{} with stride {} (needs {needed})",
                self.data.len(),
                self.width,
                self.height,
                self.stride
            ));
        }
        Ok(())
    }
}

/// One decoded tag, in OpenCV's pixel convention (pixel `(i, j)` has its centre at `(i, j)`).
#[derive(Debug, Clone, PartialEq)]
pub struct TagDetection {
    pub family: TagFamily,
    pub id: u32,
    pub center_px: [f64; 2],
    /// The library's corner order: tag coordinates `(-1, 1)`, `(1, 1)`, `(1, -1)`, `(-1, -1)`.
    pub corners_px: [[f64; 2]; 4],
    /// Tag coordinates (`[-1, 1]²`, `x` right and `y` down as drawn) to pixels, row-major,
    /// normalized so `H[2][2] = 1`.
    pub homography: [[f64; 3]; 3],
    /// The library's decision margin (higher is more certain).
    pub margin: f64,
    /// Bits corrected.
    pub hamming: u32,
}

impl TagDetection {
    /// The detected quad's area in pixels.
    pub fn quad_area_px(&self) -> f64 {
        shoelace_area(&self.corners_px)
    }
}

/// The selected pad as seen in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PadObservation {
    /// The pad's tags seen in this frame (one per tag of the layout at most).
    pub tags: Vec<TagDetection>,
    /// The pad centre (pad units `(0, 0)`) in pixels.
    pub center_px: [f64; 2],
    /// The pad's corners in [`PadLayout::CORNERS`] order, pixels.
    pub corners_px: [[f64; 2]; 4],
    /// `S_p` of the whole pad: its area over the frame's area (SPEC §4).
    pub area_fraction: f64,
    /// The pad's yaw in the image plus the layout's offset, degrees, (-180, 180] (SPEC §3).
    pub psi_deg: f64,
}

/// Everything the detector found in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameDetections {
    pub captured_at: Duration,
    pub sensor: Sensor,
    pub width: u32,
    pub height: u32,
    /// The selected pad, if any of its tags was decoded.
    pub pad: Option<PadObservation>,
    /// Tags in view that are not (or not the followed copy of) the selected pad's: reported,
    /// never followed.
    pub foreign: Vec<TagDetection>,
    /// Time spent in [`Detector::detect`] / [`Detector::detect_gray`].
    pub elapsed: Duration,
}

/// Library corners and centres sit +0.5 px from OpenCV's convention (the library puts pixel
/// `i` on `[i, i + 1]`, OpenCV on `[i - 0.5, i + 0.5]`). The one conversion, applied to every
/// point that leaves the library.
pub fn library_to_opencv_px(p: [f64; 2]) -> [f64; 2] {
    [p[0] - LIBRARY_OFFSET_PX, p[1] - LIBRARY_OFFSET_PX]
}

/// Inverse of [`library_to_opencv_px`] (for comparing with the library's reference output).
pub fn opencv_to_library_px(p: [f64; 2]) -> [f64; 2] {
    [p[0] + LIBRARY_OFFSET_PX, p[1] + LIBRARY_OFFSET_PX]
}

const LIBRARY_OFFSET_PX: f64 = 0.5;

/// The same shift applied to a homography (`T(-0.5) * H`), normalized to `H[2][2] = 1`.
fn library_to_opencv_h(h: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut out = h;
    for c in 0..3 {
        out[0][c] -= LIBRARY_OFFSET_PX * h[2][c];
        out[1][c] -= LIBRARY_OFFSET_PX * h[2][c];
    }
    let w = out[2][2];
    if w != 0.0 && w.is_finite() {
        for row in &mut out {
            for v in row.iter_mut() {
                *v /= w;
            }
        }
    }
    out
}

/// libapriltag configured for one pad. The library's detector is not thread-safe: a
/// `Detector` may move to another thread (`Send`) but not be shared (`!Sync`, from the raw
/// pointer it holds); one thread owns it.
///
/// ```compile_fail
/// fn shared<T: Sync>() {}
/// shared::<alight_vision::Detector>();
/// ```
pub struct Detector {
    td: NonNull<ApriltagDetector>,
    /// Must outlive `td`: destroyed after it (see `Drop`).
    families: Vec<Family>,
    pad: PadLayout,
    settings: DetectorSettings,
    /// Reused buffer for inverted frames.
    inverted: Vec<u8>,
    /// Reused gray image for BGR frames.
    gray: Mat,
    /// The library's worker pool (`td->wp`; see [`crate::pool`]): alight's, never the
    /// library's own, and always of `td->nthreads` workers.
    pool: WorkerPool,
    /// The pool of the thread count used before the last change, idle.
    spare: Option<WorkerPool>,
}

// SAFETY: the detector and its family tables are plain heap objects with no thread affinity,
// and the pool's workers serve whichever thread runs the detection. Not Sync: detect mutates
// the detector.
unsafe impl Send for Detector {}

impl Detector {
    /// A detector for `pad`'s families. Tags of those families whose ids are not on the pad
    /// are reported as foreign.
    pub fn new(pad: &PadLayout, settings: &DetectorSettings) -> Result<Detector, VisionError> {
        check_settings(settings)?;
        if pad.tags.is_empty() {
            return Err(VisionError::EmptyPad(pad.id.clone()));
        }
        let pool = WorkerPool::new(settings.threads)?;
        // SAFETY: plain constructor; null checked.
        let td = NonNull::new(unsafe { ffi::apriltag_detector_create() })
            .ok_or(VisionError::DetectorCreate)?;
        // SAFETY: `td` is live and exclusively ours; the pool is moved into the detector,
        // which clears `td->wp` before either is freed.
        unsafe { attach(td.as_ptr(), &pool) };
        let mut det = Detector {
            td,
            families: Vec::new(),
            pad: pad.clone(),
            settings: *settings,
            inverted: Vec::new(),
            gray: Mat::default(),
            pool,
            spare: None,
        };
        for family in pad.families() {
            let fam = Family::create(family).ok_or(VisionError::FamilyCreate(family))?;
            let bytes = decode_table_bytes(&fam, settings.max_hamming);
            if bytes > MAX_DECODE_TABLE_BYTES {
                return Err(VisionError::DecodeTableTooLarge {
                    family,
                    max_hamming: settings.max_hamming,
                    mib: (bytes >> 20) as u64,
                });
            }
            for tag in pad.tags.iter().filter(|t| t.family == family) {
                if tag.id as usize >= fam.codes().len() {
                    return Err(VisionError::UnknownId {
                        family,
                        id: tag.id,
                        ncodes: fam.table().ncodes,
                    });
                }
            }
            // SAFETY: `td` and `fam` are live; `fam` is kept in `families` until after `td`
            // is destroyed.
            unsafe {
                ffi::apriltag_detector_add_family_bits(
                    det.td.as_ptr(),
                    fam.as_ptr(),
                    settings.max_hamming as i32,
                );
            }
            // The library leaves `impl` null (after printing) when the decode table could not
            // be allocated; detecting with it would crash.
            let ok = !fam.table().impl_.is_null();
            det.families.push(fam);
            if !ok {
                return Err(VisionError::DecodeTable {
                    family,
                    max_hamming: settings.max_hamming,
                });
            }
        }
        // SAFETY: `td` is live and exclusively ours.
        unsafe { apply(det.td.as_ptr(), settings) };
        Ok(det)
    }

    /// A detector whose "pad" is every id of `family` (for tools that look at all tags, like
    /// `alight detect`).
    pub fn for_family(
        family: TagFamily,
        settings: &DetectorSettings,
    ) -> Result<Detector, VisionError> {
        let ncodes = Family::create(family)
            .ok_or(VisionError::FamilyCreate(family))?
            .codes()
            .len() as u32;
        let pad = PadLayout {
            id: format!("all-{}", family.name()),
            name: format!("every {} tag", family.name()),
            tags: (0..ncodes)
                .map(|id| PadTag {
                    id,
                    family,
                    scale: 1.0,
                    offset: [0.0, 0.0],
                })
                .collect(),
            invert: Inversion::default(),
            sensor: Sensor::Wide,
            yaw_offset_deg: 0.0,
        };
        Detector::new(&pad, settings)
    }

    pub fn pad(&self) -> &PadLayout {
        &self.pad
    }

    pub fn settings(&self) -> &DetectorSettings {
        &self.settings
    }

    /// Change quad_decimate between detections (the tracker searches a small region at full
    /// resolution); checked like the constructor's setting.
    pub fn set_quad_decimate(&mut self, quad_decimate: f32) -> Result<(), VisionError> {
        self.retune(&DetectorSettings {
            quad_decimate,
            ..self.settings
        })
    }

    /// Change the search settings between detections (decimation, blur, edge refinement,
    /// sharpening, threads), keeping the family decode tables: the tracker searches regions
    /// and whole frames alike with one detector, so the tables (about 95 MB for tagCustom48h12
    /// at max_hamming 1) are built once. A change of `threads` replaces the worker pool (the
    /// old one's workers are joined). `max_hamming` is fixed by the tables built for it:
    /// a different value is refused. Checked like the constructor's settings.
    pub fn retune(&mut self, settings: &DetectorSettings) -> Result<(), VisionError> {
        check_settings(settings)?;
        if settings.max_hamming != self.settings.max_hamming {
            return Err(VisionError::BadSettings {
                field: "max_hamming",
                reason: format!(
                    "{} differs from the {} the decode tables were built for",
                    settings.max_hamming, self.settings.max_hamming
                ),
            });
        }
        if settings.threads != self.pool.threads() {
            // The tracker switches between its region's and the whole frame's thread counts at
            // every acquisition: the pool of the other count is kept, not rebuilt.
            let pool = match self.spare.take() {
                Some(spare) if spare.threads() == settings.threads => spare,
                _ => WorkerPool::new(settings.threads)?,
            };
            // SAFETY: `td` is live and exclusively ours (`&mut self`); the pool it pointed at
            // is kept (or dropped) only after the library stopped pointing at it.
            unsafe { attach(self.td.as_ptr(), &pool) };
            self.spare = Some(std::mem::replace(&mut self.pool, pool));
        }
        if *settings != self.settings {
            // SAFETY: `td` is live and exclusively ours (`&mut self`).
            unsafe { apply(self.td.as_ptr(), settings) };
            self.settings = *settings;
        }
        Ok(())
    }

    /// Detect in a decoded frame: gray and I420 frames are read in place (the Y plane);
    /// BGR frames are converted to gray first. Inverted per `pad.invert` for the frame's
    /// sensor.
    pub fn detect(&mut self, frame: &Frame) -> Result<FrameDetections, VisionError> {
        self.detect_near(frame, None)
    }

    /// [`Detector::detect`], taking the copy of the pad nearest `prefer` (frame pixels) when
    /// several copies of its tags are in view; the others' tags are foreign.
    pub fn detect_near(
        &mut self,
        frame: &Frame,
        prefer: Option<[f64; 2]>,
    ) -> Result<FrameDetections, VisionError> {
        let start = Instant::now();
        let mut out = match frame.format {
            PixelFormat::Gray8 | PixelFormat::I420 => {
                let data = frame.gray_plane().ok_or_else(|| {
                    VisionError::BadImage(format!(
                        "{:?} frame {}x{} stride {} with {} bytes",
                        frame.format,
                        frame.width,
                        frame.height,
                        frame.stride,
                        frame.data.len()
                    ))
                })?;
                let view = GrayView {
                    width: frame.width,
                    height: frame.height,
                    stride: frame.stride,
                    data,
                };
                self.detect_gray_near(view, frame.sensor, frame.captured_at, prefer)?
            }
            PixelFormat::Bgr8 => {
                let mut gray = std::mem::take(&mut self.gray);
                let result = bgr_to_gray(frame, &mut gray).and_then(|()| {
                    let view = mat_gray_view(&gray)?;
                    self.detect_gray_near(view, frame.sensor, frame.captured_at, prefer)
                });
                self.gray = gray;
                result?
            }
        };
        out.elapsed = start.elapsed();
        Ok(out)
    }

    /// Detect in a gray image, inverted first if the pad is inverted on `sensor`.
    pub fn detect_gray(
        &mut self,
        gray: GrayView<'_>,
        sensor: Sensor,
        captured_at: Duration,
    ) -> Result<FrameDetections, VisionError> {
        self.detect_gray_near(gray, sensor, captured_at, None)
    }

    /// [`Detector::detect_gray`], taking the copy of the pad nearest `prefer` (pixels of
    /// `gray`) when several copies of its tags are in view; the others' tags are foreign.
    pub fn detect_gray_near(
        &mut self,
        gray: GrayView<'_>,
        sensor: Sensor,
        captured_at: Duration,
        prefer: Option<[f64; 2]>,
    ) -> Result<FrameDetections, VisionError> {
        let start = Instant::now();
        let tags = self.detect_tags(gray, self.pad.invert.for_sensor(sensor))?;
        let (pad, foreign) = observe(&self.pad, tags, gray.width, gray.height, prefer);
        Ok(FrameDetections {
            captured_at,
            sensor,
            width: gray.width,
            height: gray.height,
            pad,
            foreign,
            elapsed: start.elapsed(),
        })
    }

    /// Every tag of the detector's families, in the library's order, before the pad's
    /// filter; `invert` detects on `255 - v`.
    pub fn detect_tags(
        &mut self,
        gray: GrayView<'_>,
        invert: bool,
    ) -> Result<Vec<TagDetection>, VisionError> {
        gray.validate()?;
        let min_side = min_side_px(self.settings.quad_decimate);
        if gray.width < min_side || gray.height < min_side {
            return Err(VisionError::BadImage(format!(
                "image {}x{} below the {min_side} px minimum for quad_decimate {}",
                gray.width, gray.height, self.settings.quad_decimate
            )));
        }
        if invert {
            let mut buf = std::mem::take(&mut self.inverted);
            invert_into(gray, &mut buf);
            let view = GrayView {
                width: gray.width,
                height: gray.height,
                stride: gray.width as usize,
                data: &buf,
            };
            let tags = self.run(view);
            self.inverted = buf;
            tags
        } else {
            self.run(gray)
        }
    }

    /// Run the library on a validated view; every detection converted to OpenCV's convention.
    fn run(&mut self, gray: GrayView<'_>) -> Result<Vec<TagDetection>, VisionError> {
        // The sizes were checked to fit i32 by `validate`.
        let mut im = ImageU8 {
            width: gray.width as i32,
            height: gray.height as i32,
            stride: gray.stride as i32,
            // The library only reads the image (it copies before blurring); the cast to *mut
            // is for the C signature.
            buf: gray.data.as_ptr().cast_mut(),
        };
        // SAFETY: `td` is live and ours (`&mut self`); `im` points into `gray.data`, which
        // holds `stride * (height - 1) + width` bytes and outlives the call.
        let list = unsafe { ffi::apriltag_detector_detect(self.td.as_ptr(), &mut im) };
        if list.is_null() {
            return Err(VisionError::DetectFailed);
        }
        let mut out = Vec::new();
        // SAFETY: `list` is a zarray of `apriltag_detection_t *` owned by us until destroyed.
        unsafe {
            for i in 0..ffi::zarray_size(list) {
                let det = *(ffi::zarray_get_ptr(list, i) as *const *const ApriltagDetection);
                if let Some(tag) = self.convert(&*det) {
                    out.push(tag);
                }
            }
            ffi::apriltag_detections_destroy(list);
        }
        Ok(out)
    }

    /// # Safety
    /// `det` must be a live detection from this detector.
    unsafe fn convert(&self, det: &ApriltagDetection) -> Option<TagDetection> {
        let family = self
            .families
            .iter()
            .find(|f| f.as_ptr() == det.family)?
            .family;
        let hamming = u32::try_from(det.hamming).ok()?;
        if hamming > self.settings.max_hamming {
            return None;
        }
        let m = det.h;
        if m.is_null() || (*m).nrows != 3 || (*m).ncols != 3 {
            return None;
        }
        let data = std::slice::from_raw_parts((*m).data.as_ptr(), 9);
        let h = [
            [data[0], data[1], data[2]],
            [data[3], data[4], data[5]],
            [data[6], data[7], data[8]],
        ];
        Some(TagDetection {
            family,
            id: u32::try_from(det.id).ok()?,
            center_px: library_to_opencv_px(det.c),
            corners_px: det.p.map(library_to_opencv_px),
            homography: library_to_opencv_h(h),
            margin: f64::from(det.decision_margin),
            hamming,
        })
    }
}

impl Drop for Detector {
    fn drop(&mut self) {
        // SAFETY: `td` came from apriltag_detector_create and is destroyed once, before the
        // family tables it references and the pool (both drop after this body). The pool is
        // alight's: the library must not destroy it (its destroy joins threads it never made).
        unsafe {
            (*self.td.as_ptr()).wp = std::ptr::null_mut();
            ffi::apriltag_detector_destroy(self.td.as_ptr())
        }
    }
}

/// The largest decode table a detector may allocate, bytes. libapriltag builds a hash table
/// of every code with up to `max_hamming` bits flipped: tag36h11 at 2 bits is 36 MB, but
/// tagCustom48h12 at 2 bits would be 4.7 GB (and at 3 bits its size overflows the library's
/// `int`). 1 GiB keeps a Raspberry Pi 4 alive.
pub const MAX_DECODE_TABLE_BYTES: u128 = 1 << 30;

/// The size of libapriltag 3.3's decode table for `family` at `max_hamming`, bytes
/// (`quick_decode_init`: `3 * (n + n b + n b (b - 1) + n b (b - 1) (b - 2))` entries of 16
/// bytes for `n` codes of `b` bits; measured: 36 MB for tag36h11 at 2, 97 MB for
/// tagCustom48h12 at 1).
pub fn family_decode_table_bytes(family: TagFamily, max_hamming: u32) -> Result<u128, VisionError> {
    let fam = Family::create(family).ok_or(VisionError::FamilyCreate(family))?;
    Ok(decode_table_bytes(&fam, max_hamming))
}

fn decode_table_bytes(fam: &Family, max_hamming: u32) -> u128 {
    let n = u128::from(fam.table().ncodes);
    let b = u128::from(fam.table().nbits);
    let mut capacity = n;
    if max_hamming >= 1 {
        capacity += n * b;
    }
    if max_hamming >= 2 {
        capacity += n * b * b.saturating_sub(1);
    }
    if max_hamming >= 3 {
        capacity += n * b * b.saturating_sub(1) * b.saturating_sub(2);
    }
    capacity * 3 * 16
}

/// Write the per-detection settings into the library's detector (the thread count goes with
/// the worker pool: [`attach`]).
///
/// # Safety
/// `d` must point to a live detector that no other thread uses during the call.
unsafe fn apply(d: *mut ApriltagDetector, s: &DetectorSettings) {
    // SAFETY: the caller's contract.
    unsafe {
        (*d).quad_decimate = s.quad_decimate;
        (*d).quad_sigma = s.quad_sigma;
        (*d).refine_edges = s.refine_edges;
        (*d).decode_sharpening = s.decode_sharpening;
    }
}

/// Make `pool` the library's worker pool: `td->wp` and `td->nthreads` change together, or the
/// library would replace the pool with one of its own at the next detection.
///
/// # Safety
/// `d` points to a live detector used by no other thread, and `pool` outlives its use there
/// (it is replaced or `td->wp` cleared before the pool drops).
unsafe fn attach(d: *mut ApriltagDetector, pool: &WorkerPool) {
    // SAFETY: the caller's contract.
    unsafe {
        (*d).wp = pool.as_raw();
        (*d).nthreads = pool.threads() as i32;
    }
}

/// The smallest image side the library handles: libapriltag 3.3 reads out of bounds (and
/// crashes) when the decimated image has fewer than 3 rows; 4 decimated rows and 8 px are kept
/// as a margin (measured: 100x4 at quad_decimate 2 and 8x8 at 4 crash, 8x8 at 2 does not).
fn min_side_px(quad_decimate: f32) -> u32 {
    (4.0 * f64::from(quad_decimate).ceil()).max(8.0) as u32
}

fn check_settings(s: &DetectorSettings) -> Result<(), VisionError> {
    let bad = |field: &'static str, reason: String| Err(VisionError::BadSettings { field, reason });
    if !(s.quad_decimate.is_finite() && (1.0..=64.0).contains(&s.quad_decimate)) {
        return bad(
            "quad_decimate",
            format!("{} is outside 1..=64", s.quad_decimate),
        );
    }
    if !(s.quad_sigma.is_finite() && s.quad_sigma >= 0.0) {
        return bad("quad_sigma", format!("{} is not >= 0", s.quad_sigma));
    }
    if !(s.decode_sharpening.is_finite() && s.decode_sharpening >= 0.0) {
        return bad(
            "decode_sharpening",
            format!("{} is not >= 0", s.decode_sharpening),
        );
    }
    if !(1..=64).contains(&s.threads) {
        return bad("threads", format!("{} is outside 1..=64", s.threads));
    }
    if s.max_hamming > 3 {
        return bad("max_hamming", format!("{} is outside 0..=3", s.max_hamming));
    }
    Ok(())
}

/// `255 - v` into a compact buffer (`stride = width`).
fn invert_into(gray: GrayView<'_>, buf: &mut Vec<u8>) {
    let w = gray.width as usize;
    buf.clear();
    buf.reserve(w * gray.height as usize);
    for row in 0..gray.height as usize {
        let start = row * gray.stride;
        buf.extend(gray.data[start..start + w].iter().map(|v| 255 - v));
    }
}

/// Colour conversion of a BGR frame into `gray` (reallocated only when the size changes).
fn bgr_to_gray(frame: &Frame, gray: &mut Mat) -> Result<(), VisionError> {
    let (w, h) = (frame.width as usize, frame.height as usize);
    let needed = frame.stride * h.saturating_sub(1) + 3 * w;
    if w == 0 || h == 0 || frame.stride < 3 * w || frame.data.len() < needed {
        return Err(VisionError::BadImage(format!(
            "BGR frame {}x{} stride {} with {} bytes",
            frame.width,
            frame.height,
            frame.stride,
            frame.data.len()
        )));
    }
    let (rows, cols) = (
        i32::try_from(h).map_err(|_| VisionError::BadImage("frame too tall".into()))?,
        i32::try_from(w).map_err(|_| VisionError::BadImage("frame too wide".into()))?,
    );
    // SAFETY: a header over the frame's buffer, checked above to hold `rows` rows of `stride`
    // bytes; it is only read, and dropped before `frame` is.
    let src = unsafe {
        Mat::new_rows_cols_with_data_unsafe(
            rows,
            cols,
            CV_8UC3,
            frame.data.as_ptr().cast_mut().cast(),
            frame.stride,
        )
    }?;
    imgproc::cvt_color_def(&src, gray, imgproc::COLOR_BGR2GRAY)?;
    Ok(())
}

/// A gray view of a `CV_8UC1` matrix (any step).
pub fn mat_gray_view(mat: &Mat) -> Result<GrayView<'_>, VisionError> {
    if mat.typ() != CV_8UC1 || mat.dims() != 2 {
        return Err(VisionError::BadImage(format!(
            "expected an 8-bit single-channel image, got type {} with {} dims",
            mat.typ(),
            mat.dims()
        )));
    }
    let (rows, cols) = (mat.rows(), mat.cols());
    let stride = mat
        .mat_step()
        .first()
        .copied()
        .ok_or_else(|| VisionError::BadImage("image without a row step".into()))?;
    if rows <= 0 || cols <= 0 {
        return Err(VisionError::BadImage(format!("empty image {cols}x{rows}")));
    }
    let len = stride * (rows as usize - 1) + cols as usize;
    // SAFETY: a 2-D CV_8UC1 Mat has `rows` rows of `step` bytes from `data()`, the last row
    // `cols` bytes long; the slice borrows `mat`.
    let data = unsafe { std::slice::from_raw_parts(mat.data(), len) };
    Ok(GrayView {
        width: cols as u32,
        height: rows as u32,
        stride,
        data,
    })
}

/// Two tags belong to the same copy of the pad when the pad centres they place lie within this
/// fraction of the pad's side (from the larger tag) of each other: two printed copies cannot lie
/// closer, and one tag's placement error is a few per cent of the side.
const SAME_COPY_SIDE_FRACTION: f64 = 0.25;

/// One copy of the pad in view: its tags (each of the layout's at most once, with their index
/// in the library's order) and where its largest tag places the pad's centre.
struct PadCopy {
    tags: Vec<(usize, TagDetection)>,
    center_px: [f64; 2],
    side_px: f64,
}

/// Split detections into the selected pad's and foreign ones, and place the pad.
///
/// # Copies of the pad
/// The tags of the layout are grouped into copies: a tag joins the copy whose centre it places
/// within [`SAME_COPY_SIDE_FRACTION`] of the pad's side, if that copy lacks its id, and starts a
/// new copy otherwise (tags taken largest first, so each copy is seeded by its best-placed
/// tag). The pad is the copy nearest `prefer` (the followed pad's predicted centre, pixels)
/// when given, else the one holding the largest tag; every other copy's tags are foreign. So a
/// second copy of the pad's tags in view (a decoy, or a pad for another aircraft) is never
/// mixed into the followed one, and is taken only when nothing is followed.
///
/// The pad is placed through the homography of its copy's largest tag in view (the one with
/// the most pixels, hence the most accurate; for the nested pad the outer tag while it is
/// readable).
fn observe(
    pad: &PadLayout,
    tags: Vec<TagDetection>,
    width: u32,
    height: u32,
    prefer: Option<[f64; 2]>,
) -> (Option<PadObservation>, Vec<TagDetection>) {
    let mut foreign = Vec::new();
    let mut mine = Vec::new();
    for (index, tag) in tags.into_iter().enumerate() {
        match pad.tag(tag.family, tag.id) {
            Some(layout) => mine.push((index, tag, layout)),
            None => foreign.push(tag),
        }
    }
    mine.sort_by(|a, b| b.1.quad_area_px().total_cmp(&a.1.quad_area_px()));
    let mut copies: Vec<PadCopy> = Vec::new();
    for (index, tag, layout) in mine {
        let to_px = |p: [f64; 2]| project(&tag.homography, layout.pad_to_tag(p));
        let center_px = to_px([0.0, 0.0]);
        let home = copies.iter_mut().find(|c| {
            let apart = (c.center_px[0] - center_px[0]).hypot(c.center_px[1] - center_px[1]);
            apart < SAME_COPY_SIDE_FRACTION * c.side_px
                && !c
                    .tags
                    .iter()
                    .any(|(_, t)| t.family == tag.family && t.id == tag.id)
        });
        match home {
            Some(copy) => copy.tags.push((index, tag)),
            None => {
                let corners = PadLayout::CORNERS.map(to_px);
                copies.push(PadCopy {
                    tags: vec![(index, tag)],
                    center_px,
                    side_px: shoelace_area(&corners).sqrt(),
                });
            }
        }
    }
    let chosen = match prefer {
        Some(p) => copies
            .iter()
            .enumerate()
            .min_by(|(_, a), (_, b)| {
                let d = |c: &PadCopy| (c.center_px[0] - p[0]).hypot(c.center_px[1] - p[1]);
                d(a).total_cmp(&d(b))
            })
            .map(|(k, _)| k),
        // The first copy holds the largest tag.
        None => (!copies.is_empty()).then_some(0),
    };
    let Some(chosen) = chosen else {
        return (None, foreign);
    };
    let mut copy = copies.swap_remove(chosen);
    for other in copies {
        foreign.extend(other.tags.into_iter().map(|(_, t)| t));
    }
    // The copy's first tag is its largest.
    let Some(layout) = copy.tags.first().and_then(|(_, t)| pad.tag(t.family, t.id)) else {
        return (None, foreign);
    };
    let h = copy.tags[0].1.homography;
    let to_px = |p: [f64; 2]| project(&h, layout.pad_to_tag(p));
    let corners_px = PadLayout::CORNERS.map(to_px);
    // Back to the library's order.
    copy.tags.sort_by_key(|(index, _)| *index);
    let observation = PadObservation {
        center_px: to_px([0.0, 0.0]),
        corners_px,
        area_fraction: pixel_area_fraction(&corners_px, width, height),
        psi_deg: wrap_deg(tag_x_axis_angle_deg(&h) + pad.yaw_offset_deg),
        tags: copy.tags.into_iter().map(|(_, t)| t).collect(),
    };
    (Some(observation), foreign)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn library_offset_converts_both_ways() {
        assert_eq!(library_to_opencv_px([10.0, 20.5]), [9.5, 20.0]);
        assert_eq!(
            opencv_to_library_px(library_to_opencv_px([3.25, 7.0])),
            [3.25, 7.0]
        );
    }

    #[test]
    fn homography_shift_matches_point_shift() {
        let h = [
            [12.0, -3.0, 400.0],
            [2.5, 11.0, 300.0],
            [0.001, -0.002, 1.0],
        ];
        let hc = library_to_opencv_h(h);
        for t in [[-1.0, -1.0], [1.0, 0.3], [0.0, 0.0]] {
            let a = library_to_opencv_px(project(&h, t));
            let b = project(&hc, t);
            assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
        }
        assert_eq!(hc[2][2], 1.0);
    }

    #[test]
    fn gray_view_validation_rejects_bad_geometry() {
        let data = [0u8; 10];
        let view = |width, height, stride, len: usize| GrayView {
            width,
            height,
            stride,
            data: &data[..len],
        };
        // stride below width
        assert!(matches!(
            view(4, 3, 3, 10).validate(),
            Err(VisionError::BadImage(_))
        ));
        // 4 + 4 + 2 = 10 bytes needed for 2 px wide, 3 rows of stride 4
        assert!(view(2, 3, 4, 10).validate().is_ok());
        assert!(view(2, 3, 4, 9).validate().is_err());
        assert!(view(0, 3, 4, 10).validate().is_err());
        assert!(view(2, 0, 4, 10).validate().is_err());
    }

    #[test]
    fn settings_out_of_range_are_typed_errors() {
        let s = DetectorSettings {
            quad_decimate: 0.5,
            ..Default::default()
        };
        assert!(matches!(
            check_settings(&s),
            Err(VisionError::BadSettings {
                field: "quad_decimate",
                ..
            })
        ));
        let s = DetectorSettings {
            threads: 0,
            ..Default::default()
        };
        assert!(matches!(
            check_settings(&s),
            Err(VisionError::BadSettings {
                field: "threads",
                ..
            })
        ));
        let s = DetectorSettings {
            max_hamming: 4,
            ..Default::default()
        };
        assert!(check_settings(&s).is_err());
        assert!(check_settings(&DetectorSettings::default()).is_ok());
    }

    #[test]
    fn decode_table_estimate_matches_measurements_and_caps_big_tables() {
        // Measured RSS growth of apriltag_detector_add_family_bits: 35.7 MB, 97.4 MB.
        let mb = |f, h| family_decode_table_bytes(f, h).expect("family") as f64 / 1e6;
        assert!((mb(TagFamily::Tag36h11, 2) - 36.5).abs() < 0.5);
        assert!((mb(TagFamily::TagCustom48h12, 1) - 99.3).abs() < 0.5);
        let pad = PadLayout {
            id: "visual".into(),
            name: "visual".into(),
            tags: vec![PadTag {
                id: 0,
                family: TagFamily::TagCustom48h12,
                scale: 1.0,
                offset: [0.0, 0.0],
            }],
            invert: Inversion::default(),
            sensor: Sensor::Zoom,
            yaw_offset_deg: 0.0,
        };
        let at = |max_hamming| DetectorSettings {
            max_hamming,
            ..DetectorSettings::default()
        };
        assert!(matches!(
            Detector::new(&pad, &at(2)),
            Err(VisionError::DecodeTableTooLarge { max_hamming: 2, .. })
        ));
        assert!(Detector::new(&pad, &at(1)).is_ok());
    }

    #[test]
    fn detector_is_send() {
        fn assert_send<T: Send>() {}
        assert_send::<Detector>();
    }
}
