//! alight's detector against the bare library call, per 1920x1080 frame.
//!
//! For each frame (a rendered nested visual pad; the real photo scaled up) and each setting
//! (quad_decimate 1 and 2, 1 and 2 threads), the two are timed alternately on the same gray
//! buffer with the same settings, so machine load hits both alike:
//! - alight: `Detector::detect` on a `Frame` (gray plane in place, conversion of every
//!   detection, pad observation);
//! - bare: `apriltag_detector_detect` + `apriltag_detections_destroy` on an `image_u8_t` over
//!   the same buffer.
//!
//! Prints the median time of each and the ratios of the medians and of the minima (target:
//! alight <= 1.05 x bare). On a shared, loaded machine both vary from run to run (the minima
//! more, as they catch single lucky slots); the medians are the figure to quote.
//! `cargo bench -p alight-vision` (add `-- quick` for fewer rounds).

use alight_core::{
    DetectorSettings, GimbalAngles, Inversion, PadLayout, PadTag, Sensor, TagFamily,
};
use alight_vehicle::{Frame, PixelFormat};
use alight_vision::ffi::{self, Family, ImageU8};
use alight_vision::{load_gray, render_pad, Detector};
use opencv::core::{Mat, Point2f, Rect, Scalar, Size, Vector, BORDER_TRANSPARENT, CV_8UC1};
use opencv::imgproc;
use opencv::prelude::*;
use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

const W: i32 = 1920;
const H: i32 = 1080;

fn photo_pad() -> PadLayout {
    PadLayout {
        id: "photo".into(),
        name: "tag36h11 id 0".into(),
        tags: vec![PadTag {
            id: 0,
            family: TagFamily::Tag36h11,
            scale: 1.0,
            offset: [0.0, 0.0],
        }],
        invert: Inversion::default(),
        sensor: Sensor::Zoom,
        yaw_offset_deg: 0.0,
    }
}

/// A gray field with some texture and the visual pad, 500 px, rotated 25 deg, off centre.
fn rendered_frame(pad: &PadLayout) -> Mat {
    let mut frame =
        Mat::new_rows_cols_with_default(H, W, CV_8UC1, Scalar::all(110.0)).expect("frame");
    for i in 0..40 {
        let r = Rect::new(
            (i * 197) % (W - 60),
            (i * 131) % (H - 60),
            30 + i % 50,
            20 + i % 40,
        );
        imgproc::rectangle(
            &mut frame,
            r,
            Scalar::all(f64::from(60 + (i * 37) % 150)),
            -1,
            imgproc::LINE_8,
            0,
        )
        .expect("rect");
    }
    let side = 1000;
    let img = render_pad(pad, side as u32).expect("render");
    let (s, c) = 25f64.to_radians().sin_cos();
    let k = 500.0 / f64::from(side);
    let (cx, cy) = (1100.0, 500.0);
    let map = |x: f64, y: f64| {
        let (x, y) = (x - f64::from(side) / 2.0, y - f64::from(side) / 2.0);
        Point2f::new(
            (cx + k * (c * x - s * y)) as f32,
            (cy + k * (s * x + c * y)) as f32,
        )
    };
    let src: Vector<Point2f> = [(0.0, 0.0), (1000.0, 0.0), (0.0, 1000.0)]
        .iter()
        .map(|&(x, y)| Point2f::new(x as f32, y as f32))
        .collect();
    let dst: Vector<Point2f> = [(0.0, 0.0), (1000.0, 0.0), (0.0, 1000.0)]
        .iter()
        .map(|&(x, y)| map(x, y))
        .collect();
    let m = imgproc::get_affine_transform(&src, &dst).expect("affine");
    imgproc::warp_affine(
        &img,
        &mut frame,
        &m,
        Size::new(W, H),
        imgproc::INTER_LINEAR,
        BORDER_TRANSPARENT, // keep the background outside the pad
        Scalar::all(0.0),
    )
    .expect("warp");
    frame
}

fn photo_frame() -> Mat {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/apriltag-photos/34085369442_304b6bafd9_c.jpg");
    let gray = load_gray(&path).expect("photo");
    let mut out = Mat::default();
    imgproc::resize(
        &gray,
        &mut out,
        Size::new(W, H),
        0.0,
        0.0,
        imgproc::INTER_LINEAR,
    )
    .expect("resize");
    out
}

/// The library configured as `Detector::new` configures it, except for the worker pool: this
/// keeps the library's own (which can crash in its first detection above one thread; see the
/// crate's `pool` module), so above one thread the comparison includes the two pools.
struct Bare {
    td: *mut ffi::ApriltagDetector,
    _families: Vec<Family>,
}

impl Bare {
    fn new(pad: &PadLayout, s: &DetectorSettings) -> Bare {
        // SAFETY: create, configure and (in Drop) destroy one detector; families outlive it.
        unsafe {
            let td = ffi::apriltag_detector_create();
            let mut families = Vec::new();
            for f in pad.families() {
                let fam = Family::create(f).expect("family");
                ffi::apriltag_detector_add_family_bits(td, fam.as_ptr(), s.max_hamming as i32);
                families.push(fam);
            }
            (*td).nthreads = s.threads as i32;
            (*td).quad_decimate = s.quad_decimate;
            (*td).quad_sigma = s.quad_sigma;
            (*td).refine_edges = s.refine_edges;
            (*td).decode_sharpening = s.decode_sharpening;
            Bare {
                td,
                _families: families,
            }
        }
    }

    fn detect(&mut self, data: &[u8], width: i32, height: i32) -> usize {
        let mut im = ImageU8 {
            width,
            height,
            stride: width,
            buf: data.as_ptr().cast_mut(),
        };
        // SAFETY: `im` covers `data` (width * height bytes); the list is destroyed here.
        unsafe {
            let list = ffi::apriltag_detector_detect(self.td, &mut im);
            let n = ffi::zarray_size(list);
            ffi::apriltag_detections_destroy(list);
            n
        }
    }
}

impl Drop for Bare {
    fn drop(&mut self) {
        // SAFETY: created in `new`, destroyed once.
        unsafe { ffi::apriltag_detector_destroy(self.td) }
    }
}

fn median(v: &mut [Duration]) -> Duration {
    v.sort();
    v[v.len() / 2]
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let cases = [
        (
            "rendered pad",
            PadLayout::nested_visual(),
            rendered_frame(&PadLayout::nested_visual()),
        ),
        ("photo scaled", photo_pad(), photo_frame()),
    ];
    println!(
        "{:<13} {:>8} {:>7} {:>5} {:>10} {:>10} {:>7} {:>7}",
        "frame", "decimate", "threads", "tags", "alight ms", "bare ms", "median", "min"
    );
    for (name, pad, mat) in &cases {
        let bytes = mat.data_bytes().expect("bytes").to_vec();
        let frame = Frame {
            captured_at: Duration::ZERO,
            stamp: alight_vehicle::FrameStamp::Capture,
            sensor: Sensor::Zoom,
            zoom: 2.0,
            gimbal: GimbalAngles::DOWN,
            width: W as u32,
            height: H as u32,
            stride: W as usize,
            format: PixelFormat::Gray8,
            data: Arc::new(bytes.clone()),
        };
        for decimate in [1.0f32, 2.0] {
            for threads in [1u32, 2] {
                let settings = DetectorSettings {
                    quad_decimate: decimate,
                    threads,
                    ..DetectorSettings::default()
                };
                let mut alight = Detector::new(pad, &settings).expect("detector");
                let mut bare = Bare::new(pad, &settings);
                let rounds = match (quick, decimate < 1.5) {
                    (true, _) => 5,
                    (false, true) => 25,
                    (false, false) => 50,
                };
                // Warm-up: worker pool, decode tables, caches.
                let out = alight.detect(&frame).expect("detect");
                let n_tags = out.pad.map_or(0, |p| p.tags.len()) + out.foreign.len();
                let n_bare = bare.detect(&bytes, W, H);
                assert_eq!(n_tags, n_bare, "{name}: alight and bare disagree");
                let (mut ta, mut tb) = (Vec::new(), Vec::new());
                for round in 0..rounds {
                    // Alternate which goes first, so neither always runs on a warmer cache.
                    let mut time_alight = || {
                        let t = Instant::now();
                        black_box(alight.detect(black_box(&frame)).expect("detect"));
                        ta.push(t.elapsed());
                    };
                    let mut time_bare = |tb: &mut Vec<Duration>| {
                        let t = Instant::now();
                        black_box(bare.detect(black_box(&bytes), W, H));
                        tb.push(t.elapsed());
                    };
                    if round % 2 == 0 {
                        time_alight();
                        time_bare(&mut tb);
                    } else {
                        time_bare(&mut tb);
                        time_alight();
                    }
                }
                let (a, b) = (median(&mut ta), median(&mut tb));
                // `median` sorted both: the minima are first.
                let (amin, bmin) = (ta[0], tb[0]);
                println!(
                    "{:<13} {:>8} {:>7} {:>5} {:>10.2} {:>10.2} {:>7.3} {:>7.3}",
                    name,
                    decimate,
                    threads,
                    n_tags,
                    a.as_secs_f64() * 1e3,
                    b.as_secs_f64() * 1e3,
                    a.as_secs_f64() / b.as_secs_f64(),
                    amin.as_secs_f64() / bmin.as_secs_f64()
                );
            }
        }
    }
}
