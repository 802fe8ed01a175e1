//! The pure-Rust `kornia-apriltag` 0.2 detector as a peer of libapriltag: both timed on the
//! same gray buffers with the closest settings, and their detections of the pad's tags counted
//! by pad size, so the choice of detector rests on figures.
//!
//! Three sets of frames, each run through both detectors at `quad_decimate` 1 and 2:
//! - the approach frames of the landing (the visual pad, tagCustom48h12, which kornia has);
//! - a ladder per pad: the simulator renders a 1 m pad straight below the zoom camera at Z = 2
//!   (textured ground, noise) from ~8 px to ~600 px across, so the range of each frame is its
//!   altitude; the tag36h11 pad (`passive-ir`, seen printed on the zoom camera) and the visual
//!   pad;
//! - the real photograph (tag36h11) against the C library's 25 reference detections.
//!
//! Settings: the configured `quad_decimate` is replaced by 1 and 2; `refine_edges`,
//! `decode_sharpening` and `max_hamming` are passed to kornia as they are. kornia has no
//! `quad_sigma` (the configuration's 0 is its only behaviour) and binarizes each tile at
//! `min + (max - min) * threshold_split`: C's midpoint is 0.5, kornia's default 0.33; the C
//! value is used ([`THRESHOLD_SPLIT`]). Quad-fit thresholds (min cluster 5 px, max 10 maxima,
//! line-fit MSE 10, 10 degrees critical angle, min white-black difference 5) are both
//! libraries' defaults.
//!
//! Threads: kornia parallelizes with rayon. Each detector runs with one thread (C's
//! `nthreads = 1`, kornia inside a one-thread rayon pool), and at decimate 2 also with the
//! configured thread count (C's `nthreads`, a rayon pool of that size). The C library is timed
//! through the bare call ([`crate::bare`]); its detections (ids, corners) come from alight's
//! [`Detector`] on the same buffer with the same settings, outside the timing. kornia takes an
//! owned image: the copy of the frame into it is timed apart (`kornia_copy_ms`), not in the
//! detector's time.
//!
//! Found with it: at decimate 1 kornia 0.2 loses tags over ~100 px across that lie far from
//! the image origin (the same 200 px ladder tag is found when moved to the top-left corner,
//! and at decimate 2 everywhere). Its quad fit keeps the line-fit prefix sums (weighted `x`,
//! `x²`, `xy`) in `f32` where the C library uses `double`; at full-resolution coordinates
//! and long edges the differences of those sums lose the fit's precision and the quad is
//! rejected.
//!
//! Corners are compared in the library's pixel convention (pixel `i` on `[i, i + 1]`), which
//! kornia follows; each kornia corner is matched to the nearest C corner (the two libraries
//! list a tag's corners in different orders).

use crate::bare::Bare;
use crate::tracking::{box_side_px, nearest_corner_distances};
use crate::{best_of, photo_frame, BenchError};
use alight_core::{DetectorSettings, PadLayout, TagFamily};
use alight_trials::run::build_sim;
use alight_trials::Setup;
use alight_vehicle::{Frame, PixelFormat};
use alight_vision::{opencv_to_library_px, Detector, GrayView};
use kornia_apriltag::family::{TagFamily as KFamily, TagFamilyKind};
use kornia_apriltag::{AprilTagDecoder, DecodeTagsConfig};
use kornia_image::{Image, ImageSize};
use serde::Serialize;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// kornia's tile threshold split set to the C library's midpoint.
pub const THRESHOLD_SPLIT: f32 = 0.5;

/// Pad sides of the ladder, px (the largest side of the pad's box, as in [`crate::SizeBin`]):
/// three per bin below 32 px, where detection ends, two per bin above.
pub const LADDER_SIDES_PX: [f64; 16] = [
    7.5, 9.0, 11.0, 14.0, 18.0, 23.0, 28.0, 40.0, 56.0, 80.0, 112.0, 160.0, 224.0, 320.0, 448.0,
    600.0,
];

/// The ladder's pad yaw, degrees: off the pixel grid, as a pad seen on an approach.
const LADDER_YAW_DEG: f64 = 10.0;

/// Ranges of the ladder are those of a pad of this side, m; beyond [`LADDER_MAX_ALTITUDE_M`]
/// (the simulator starts at most 500 m up) a half-size pad is drawn at half the range, which
/// gives the same frame.
const LADDER_PAD_SIDE_M: f64 = 1.0;
const LADDER_MAX_ALTITUDE_M: f64 = 450.0;

/// Zoom factor of the ladder.
const LADDER_ZOOM: f64 = 2.0;

/// Edges of the size bins, px: those of the tracking figures' [`crate::SizeBin`].
use crate::tracking::SIZE_EDGES as SIZE_EDGES_PX;

/// A reference detection on the photo counts as found by a detection of its id whose corners
/// all lie within this share of the reference tag's shortest side (the same tag, not a
/// neighbour with the same id), and as reproduced within [`PHOTO_CLOSE_PX`].
const PHOTO_MATCH_SIDE_SHARE: f64 = 0.25;
const PHOTO_CLOSE_PX: f64 = 1.0;

/// The reference detections were made with the library's default 2 corrected bits (one of
/// them decodes with hamming 2), so the photo is run at that.
const PHOTO_MAX_HAMMING: u32 = 2;

/// kornia beside the C library.
#[derive(Debug, Clone, Default, Serialize)]
pub struct KorniaPeer {
    pub kornia_version: &'static str,
    /// kornia's tile threshold split used (C: 0.5).
    pub threshold_split: f32,
    /// The configured thread count of the `*_threads` figures.
    pub threads: u32,
    /// kornia time over bare C time on the approach frames, summed (minimum of the repetitions
    /// per frame), one thread each, decimate 2 and 1.
    pub kornia_vs_c_time_ratio_d2: f64,
    pub kornia_vs_c_time_ratio_d1: f64,
    /// The same at decimate 2 with the configured thread count for both.
    pub kornia_vs_c_time_ratio_d2_threads: f64,
    /// Largest corner distance between kornia and C over every tag of a pad both found in the
    /// same frame at the same decimation (approach and ladders), px.
    pub kornia_corner_diff_px: f64,
    /// Frames where the pad was found, by pad size, on the tag36h11 ladder.
    pub kornia_found_by_size: Vec<PeerBin>,
    pub approach: PeerSet,
    pub ladder_tag36h11: PeerSet,
    pub ladder_visual: PeerSet,
    pub photo: PhotoPeer,
}

/// Both detectors over one set of frames.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PeerSet {
    pub pad: String,
    pub frames: usize,
    /// Mean time per frame (minimum of the repetitions), ms; `_threads`: the configured thread
    /// count, decimate 2.
    pub c_d1_ms: f64,
    pub c_d2_ms: f64,
    pub c_d2_threads_ms: f64,
    pub kornia_d1_ms: f64,
    pub kornia_d2_ms: f64,
    pub kornia_d2_threads_ms: f64,
    /// The copy of a frame into kornia's image, ms per frame (not in kornia's times).
    pub kornia_copy_ms: f64,
    pub time_ratio_d1: f64,
    pub time_ratio_d2: f64,
    pub time_ratio_d2_threads: f64,
    /// Frames where any tag of the pad was found.
    pub c_d1_found: usize,
    pub c_d2_found: usize,
    pub kornia_d1_found: usize,
    pub kornia_d2_found: usize,
    /// Tags of the pad found, over all frames (a nested pad shows several per frame).
    pub c_d1_tags: usize,
    pub c_d2_tags: usize,
    pub kornia_d1_tags: usize,
    pub kornia_d2_tags: usize,
    /// Largest corner distance kornia vs C over the tags both found, px, per decimation;
    /// `corner_pairs`: how many tags that is.
    pub corner_diff_d1_px: f64,
    pub corner_diff_d2_px: f64,
    pub corner_pairs: usize,
    pub found_by_size: Vec<PeerBin>,
    /// Ladders: each frame's pad size, range and results.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub rungs: Vec<Rung>,
}

/// Frames where the pad was found, in one band of pad sizes.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PeerBin {
    pub min_side_px: f64,
    pub max_side_px: f64,
    /// Ladders: the nearest and farthest range of the bin's frames (1 m pad, zoom at Z = 2), m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range_m: Option<[f64; 2]>,
    pub frames: usize,
    pub c_d1: usize,
    pub c_d2: usize,
    pub kornia_d1: usize,
    pub kornia_d2: usize,
}

/// One ladder frame.
#[derive(Debug, Clone, Serialize)]
pub struct Rung {
    /// The pad's box side in the frame, px.
    pub side_px: f64,
    /// Distance from the camera to the 1 m pad (zoom camera at Z = 2), m.
    pub range_m: f64,
    pub c_d1: bool,
    pub c_d2: bool,
    pub kornia_d1: bool,
    pub kornia_d2: bool,
}

/// The real photograph against the C library's reference detections (decimate 1,
/// refine_edges off, 2 corrected bits), one thread.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PhotoPeer {
    pub reference: usize,
    pub c_d1: PhotoRun,
    pub c_d2: PhotoRun,
    pub kornia_d1: PhotoRun,
    pub kornia_d2: PhotoRun,
}

/// One detector on the photo.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PhotoRun {
    /// References found (each by a distinct detection of its id, every corner within a
    /// quarter of the tag's side).
    pub found: usize,
    /// Of those, reproduced with every corner within 1 px.
    pub within_1px: usize,
    /// Detections that found no reference.
    pub extra: usize,
    /// Largest corner distance of the found detections from the reference, px.
    pub corner_diff_px: f64,
    /// Time of one detection (minimum of the repetitions), ms.
    pub ms: f64,
}

/// A tag found by either library, corners in the library's pixel convention.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    pub family: TagFamily,
    pub id: u32,
    pub corners: [[f64; 2]; 4],
}

/// Everything: approach frames, the two ladders, the photo.
pub fn kornia_peer(
    setup: &Setup,
    pad: &PadLayout,
    frames: &[Frame],
    photo: &Path,
    repeats: usize,
) -> Result<KorniaPeer, BenchError> {
    let settings = &setup.detector;
    let approach = run_set(pad, settings, &sized(frames, None), repeats)?;
    let ladder_pad = |id: &str| {
        setup.pads.get(id).cloned().ok_or_else(|| {
            BenchError::Config(format!("the kornia ladder needs pad `{id}` in config/pads"))
        })
    };
    let tag36h11 = ladder_pad("passive-ir")?;
    let visual = ladder_pad("visual")?;
    let ladder_tag36h11 = run_set(
        &tag36h11,
        settings,
        &ladder_frames(setup, &tag36h11.id, &LADDER_SIDES_PX)?,
        repeats,
    )?;
    let ladder_visual = run_set(
        &visual,
        settings,
        &ladder_frames(setup, &visual.id, &LADDER_SIDES_PX)?,
        repeats,
    )?;
    let photo = photo_peer(photo, settings, repeats)?;
    let kornia_corner_diff_px = [&approach, &ladder_tag36h11, &ladder_visual]
        .iter()
        .map(|s| s.corner_diff_d1_px.max(s.corner_diff_d2_px))
        .fold(0.0, f64::max);
    Ok(KorniaPeer {
        kornia_version: "0.2",
        threshold_split: THRESHOLD_SPLIT,
        threads: settings.threads,
        kornia_vs_c_time_ratio_d2: approach.time_ratio_d2,
        kornia_vs_c_time_ratio_d1: approach.time_ratio_d1,
        kornia_vs_c_time_ratio_d2_threads: approach.time_ratio_d2_threads,
        kornia_corner_diff_px,
        kornia_found_by_size: ladder_tag36h11.found_by_size.clone(),
        approach,
        ladder_tag36h11,
        ladder_visual,
        photo,
    })
}

/// A frame with, for ladders, its known pad side (px) and range (m).
pub struct SizedFrame {
    pub frame: Frame,
    pub truth: Option<(f64, f64)>,
}

fn sized(frames: &[Frame], truth: Option<(f64, f64)>) -> Vec<SizedFrame> {
    frames
        .iter()
        .map(|f| SizedFrame {
            frame: f.clone(),
            truth,
        })
        .collect()
}

/// The pad `pad_id` (1 m) rendered by the simulator straight below the zoom camera at Z = 2,
/// its box `side_px` across: at range `fx * side_m * (cos + sin)(yaw) / side_px`, on the
/// simulator's textured ground with noise. One frame per side, with its side and range.
pub fn ladder_frames(
    setup: &Setup,
    pad_id: &str,
    sides_px: &[f64],
) -> Result<Vec<SizedFrame>, BenchError> {
    let (fx, _, _, _) = setup.hardware.rig.zoom.intrinsics_px(LADDER_ZOOM);
    let yaw = LADDER_YAW_DEG.to_radians();
    let spread = yaw.cos().abs() + yaw.sin().abs();
    let mut out = Vec::with_capacity(sides_px.len());
    for (i, &side_px) in sides_px.iter().enumerate() {
        let range_m = fx * LADDER_PAD_SIDE_M * spread / side_px;
        let scale = if range_m > LADDER_MAX_ALTITUDE_M {
            0.5
        } else {
            1.0
        };
        let (altitude_m, side_m) = (range_m * scale, LADDER_PAD_SIDE_M * scale);
        let text = format!(
            "name = \"kornia-ladder\"\nseed = {seed}\ntime_limit_s = 10\n\
             [start]\ndistance_m = 0.0\naltitude_m = {altitude_m}\nbearing_deg = 0.0\n\
             heading_deg = 0.0\ngimbal_pitch_deg = -90.0\n\
             [pad]\nid = \"{pad_id}\"\nside_m = {side_m}\nyaw_deg = {LADDER_YAW_DEG}\n\
             [camera]\nsensor = \"zoom\"\nzoom = {LADDER_ZOOM}\n\
             [render]\nnoise_sigma = 2.0\n",
            seed = 800 + i
        );
        let scenario = alight_sim::Scenario::parse(&text, Path::new("<kornia ladder>"))
            .map_err(|e| BenchError::Scenario(e.to_string()))?;
        let (mut sim, _) = build_sim(&scenario, setup)?;
        let frame = sim
            .render_now()
            .map_err(|e| BenchError::Scenario(format!("ladder frame at {side_px} px: {e}")))?;
        out.push(SizedFrame {
            frame,
            truth: Some((side_px, range_m)),
        });
    }
    Ok(out)
}

/// kornia-apriltag for a set of families, at one decimation and thread count.
pub struct Kornia {
    decoder: AprilTagDecoder,
    /// alight's family of each of the decoder's families, in its order (`_family_idx`).
    families: Vec<TagFamily>,
    pool: rayon::ThreadPool,
}

impl Kornia {
    pub fn new(
        families: &[TagFamily],
        settings: &DetectorSettings,
        quad_decimate: usize,
        threads: usize,
        width: u32,
        height: u32,
    ) -> Result<Kornia, BenchError> {
        let err = |e: kornia_apriltag::errors::AprilTagError| BenchError::Kornia(e.to_string());
        let max_hamming = u8::try_from(settings.max_hamming)
            .map_err(|e| BenchError::Kornia(format!("max_hamming: {e}")))?;
        let kinds = families
            .iter()
            .map(|&f| {
                Ok(TagFamilyKind::from(
                    kornia_family(f)
                        .map_err(err)?
                        .with_max_hamming(max_hamming)
                        .map_err(err)?,
                ))
            })
            .collect::<Result<Vec<_>, BenchError>>()?;
        let mut config = DecodeTagsConfig::new(kinds).map_err(err)?;
        config.downscale_factor = quad_decimate;
        config.refine_edges_enabled = settings.refine_edges;
        config.decode_sharpening = settings.decode_sharpening as f32;
        config.threshold_split = THRESHOLD_SPLIT;
        let size = ImageSize {
            width: width as usize,
            height: height as usize,
        };
        let decoder = AprilTagDecoder::new(config, size).map_err(err)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()
            .map_err(|e| BenchError::Kornia(format!("rayon pool: {e}")))?;
        Ok(Kornia {
            decoder,
            families: families.to_vec(),
            pool,
        })
    }

    /// Every tag of the decoder's families in `image`.
    pub fn detect(&mut self, image: &Image<u8, 1>) -> Result<Vec<Found>, BenchError> {
        let decoder = &mut self.decoder;
        let dets = self
            .pool
            .install(|| decoder.decode(image))
            .map_err(|e| BenchError::Kornia(e.to_string()))?;
        self.decoder.clear();
        Ok(dets
            .iter()
            .filter_map(|d| {
                Some(Found {
                    family: *self.families.get(d._family_idx)?,
                    id: u32::from(d.id),
                    corners: d.quad.corners.map(|c| [f64::from(c.x), f64::from(c.y)]),
                })
            })
            .collect())
    }
}

fn kornia_family(f: TagFamily) -> Result<KFamily, kornia_apriltag::errors::AprilTagError> {
    match f {
        TagFamily::Tag36h11 => KFamily::tag36_h11(),
        TagFamily::Tag25h9 => KFamily::tag25_h9(),
        TagFamily::Tag16h5 => KFamily::tag16_h5(),
        TagFamily::TagCircle21h7 => KFamily::tagcircle21_h7(),
        TagFamily::TagCircle49h12 => KFamily::tagcircle49_h12(),
        TagFamily::TagCustom48h12 => KFamily::tagcustom48_h12(),
        TagFamily::TagStandard41h12 => KFamily::tagstandard41_h12(),
        TagFamily::TagStandard52h13 => KFamily::tagstandard52_h13(),
    }
}

/// The frame's gray plane packed (stride = width), inverted when the pad is inverted on the
/// frame's sensor: the one buffer both libraries read.
fn packed(frame: &Frame, pad: &PadLayout) -> Result<Frame, BenchError> {
    let plane = frame
        .gray_plane()
        .ok_or_else(|| BenchError::Bare("the kornia peer needs gray frames".into()))?;
    let w = frame.width as usize;
    let invert = pad.invert.for_sensor(frame.sensor);
    let data: Vec<u8> = (0..frame.height as usize)
        .flat_map(|r| plane[r * frame.stride..r * frame.stride + w].iter())
        .map(|&v| if invert { 255 - v } else { v })
        .collect();
    Ok(Frame {
        stride: w,
        format: PixelFormat::Gray8,
        data: Arc::new(data),
        ..frame.clone()
    })
}

/// C's detections of every tag of the detector's families, library convention.
pub fn c_found(detector: &mut Detector, frame: &Frame) -> Result<Vec<Found>, BenchError> {
    let view = GrayView {
        width: frame.width,
        height: frame.height,
        stride: frame.stride,
        data: frame.gray_plane().unwrap_or_default(),
    };
    Ok(detector
        .detect_tags(view, false)?
        .into_iter()
        .map(|t| Found {
            family: t.family,
            id: t.id,
            corners: t.corners_px.map(opencv_to_library_px),
        })
        .collect())
}

/// Largest distance from a corner of `a` to the nearest corner of `b`, px (the libraries'
/// corner orders differ; for a tag over a few pixels across the nearest corner is its own).
pub fn corner_gap(a: &[[f64; 2]; 4], b: &[[f64; 2]; 4]) -> f64 {
    nearest_corner_distances(a, b)
        .into_iter()
        .fold(0.0, f64::max)
}

fn of_pad<'a>(pad: &'a PadLayout, found: &'a [Found]) -> impl Iterator<Item = &'a Found> + 'a {
    found.iter().filter(|t| pad.tag(t.family, t.id).is_some())
}

/// The pad's box side estimated from its largest detected tag (its box over its quad's share
/// of the pad).
fn pad_side_px(pad: &PadLayout, found: &[Found]) -> Option<f64> {
    of_pad(pad, found)
        .filter_map(|t| {
            let tag = pad.tag(t.family, t.id)?;
            Some(box_side_px(&t.corners) / tag.quad_side())
        })
        .reduce(f64::max)
}

fn settings_at(settings: &DetectorSettings, quad_decimate: f32, threads: u32) -> DetectorSettings {
    DetectorSettings {
        quad_decimate,
        threads,
        ..*settings
    }
}

fn kornia_image(frame: &Frame) -> Result<Image<u8, 1>, BenchError> {
    let size = ImageSize {
        width: frame.width as usize,
        height: frame.height as usize,
    };
    Image::new(size, frame.data.to_vec()).map_err(|e| BenchError::Kornia(e.to_string()))
}

/// Both libraries over `frames` at decimate 1 and 2, one thread, and at
/// decimate 2 with the configured threads; interleaved per frame.
pub fn run_set(
    pad: &PadLayout,
    settings: &DetectorSettings,
    frames: &[SizedFrame],
    repeats: usize,
) -> Result<PeerSet, BenchError> {
    if frames.is_empty() {
        return Err(BenchError::NoFrames);
    }
    let threads = settings.threads;
    let families = pad.families();
    let mut c_bare = [
        Bare::new(pad, &settings_at(settings, 1.0, 1))?,
        Bare::new(pad, &settings_at(settings, 2.0, 1))?,
        Bare::new(pad, &settings_at(settings, 2.0, threads))?,
    ];
    let mut c_tags = [
        Detector::new(pad, &settings_at(settings, 1.0, 1))?,
        Detector::new(pad, &settings_at(settings, 2.0, 1))?,
    ];
    // kornia's decoders are made for one image size: remade when the size changes.
    let kornia_at = |w: u32, h: u32| -> Result<[Kornia; 3], BenchError> {
        Ok([
            Kornia::new(&families, settings, 1, 1, w, h)?,
            Kornia::new(&families, settings, 2, 1, w, h)?,
            Kornia::new(&families, settings, 2, threads as usize, w, h)?,
        ])
    };
    let mut kornia: Option<((u32, u32), [Kornia; 3])> = None;
    let mut set = PeerSet {
        pad: pad.id.clone(),
        frames: frames.len(),
        c_d1_ms: 0.0,
        c_d2_ms: 0.0,
        c_d2_threads_ms: 0.0,
        kornia_d1_ms: 0.0,
        kornia_d2_ms: 0.0,
        kornia_d2_threads_ms: 0.0,
        kornia_copy_ms: 0.0,
        time_ratio_d1: 0.0,
        time_ratio_d2: 0.0,
        time_ratio_d2_threads: 0.0,
        c_d1_found: 0,
        c_d2_found: 0,
        kornia_d1_found: 0,
        kornia_d2_found: 0,
        c_d1_tags: 0,
        c_d2_tags: 0,
        kornia_d1_tags: 0,
        kornia_d2_tags: 0,
        corner_diff_d1_px: 0.0,
        corner_diff_d2_px: 0.0,
        corner_pairs: 0,
        found_by_size: SIZE_EDGES_PX
            .windows(2)
            .map(|e| PeerBin {
                min_side_px: e[0],
                max_side_px: e[1],
                range_m: None,
                frames: 0,
                c_d1: 0,
                c_d2: 0,
                kornia_d1: 0,
                kornia_d2: 0,
            })
            .collect(),
        rungs: Vec::new(),
    };
    // Seconds summed over frames: C d1, d2, d2 threads, kornia d1, d2, d2 threads.
    let mut secs = [0.0_f64; 6];
    for sf in frames {
        let frame = packed(&sf.frame, pad)?;
        let size = (frame.width, frame.height);
        let kornia = match &mut kornia {
            Some((s, k)) if *s == size => k,
            slot => &mut slot.insert((size, kornia_at(size.0, size.1)?)).1,
        };
        let t0 = Instant::now();
        let image = kornia_image(&frame)?;
        set.kornia_copy_ms += t0.elapsed().as_secs_f64() * 1e3;
        for (i, bare) in c_bare.iter_mut().enumerate() {
            secs[i] += best_of(repeats, || bare.detect(&frame))?.0;
        }
        let mut k_found: Vec<Vec<Found>> = Vec::new();
        for (i, k) in kornia.iter_mut().enumerate() {
            let (s, found) = best_of(repeats, || k.detect(&image))?;
            secs[3 + i] += s;
            k_found.push(found);
        }
        let c = [
            c_found(&mut c_tags[0], &frame)?,
            c_found(&mut c_tags[1], &frame)?,
        ];
        let k = [&k_found[0], &k_found[1]];
        let found = |v: &[Found]| of_pad(pad, v).count();
        let hits = [found(&c[0]), found(&c[1]), found(k[0]), found(k[1])];
        set.c_d1_tags += hits[0];
        set.c_d2_tags += hits[1];
        set.kornia_d1_tags += hits[2];
        set.kornia_d2_tags += hits[3];
        let yes = hits.map(|n| n > 0);
        set.c_d1_found += usize::from(yes[0]);
        set.c_d2_found += usize::from(yes[1]);
        set.kornia_d1_found += usize::from(yes[2]);
        set.kornia_d2_found += usize::from(yes[3]);
        for (d, (cd, kd)) in c.iter().zip(k).enumerate() {
            for kt in of_pad(pad, kd) {
                let gap = of_pad(pad, cd)
                    .filter(|ct| ct.family == kt.family && ct.id == kt.id)
                    .map(|ct| corner_gap(&kt.corners, &ct.corners))
                    .reduce(f64::min);
                if let Some(gap) = gap {
                    set.corner_pairs += 1;
                    let max = if d == 0 {
                        &mut set.corner_diff_d1_px
                    } else {
                        &mut set.corner_diff_d2_px
                    };
                    *max = max.max(gap);
                }
            }
        }
        let side = sf.truth.map(|(s, _)| s).or_else(|| {
            [&c[1], &c[0], k[1], k[0]]
                .into_iter()
                .find_map(|v| pad_side_px(pad, v))
        });
        if let Some(side) = side {
            if let Some(bin) = set
                .found_by_size
                .iter_mut()
                .find(|b| side >= b.min_side_px && side < b.max_side_px)
            {
                bin.frames += 1;
                bin.c_d1 += usize::from(yes[0]);
                bin.c_d2 += usize::from(yes[1]);
                bin.kornia_d1 += usize::from(yes[2]);
                bin.kornia_d2 += usize::from(yes[3]);
                if let Some((_, range_m)) = sf.truth {
                    let r = bin.range_m.get_or_insert([range_m, range_m]);
                    *r = [r[0].min(range_m), r[1].max(range_m)];
                }
            }
        }
        if let Some((side_px, range_m)) = sf.truth {
            set.rungs.push(Rung {
                side_px,
                range_m,
                c_d1: yes[0],
                c_d2: yes[1],
                kornia_d1: yes[2],
                kornia_d2: yes[3],
            });
        }
    }
    let n = frames.len() as f64;
    let ms = secs.map(|s| s * 1e3 / n);
    set.c_d1_ms = ms[0];
    set.c_d2_ms = ms[1];
    set.c_d2_threads_ms = ms[2];
    set.kornia_d1_ms = ms[3];
    set.kornia_d2_ms = ms[4];
    set.kornia_d2_threads_ms = ms[5];
    set.kornia_copy_ms /= n;
    set.time_ratio_d1 = secs[3] / secs[0].max(1e-12);
    set.time_ratio_d2 = secs[4] / secs[1].max(1e-12);
    set.time_ratio_d2_threads = secs[5] / secs[2].max(1e-12);
    set.found_by_size.retain(|b| b.frames > 0);
    Ok(set)
}

/// The reference detections of a photograph (tag36h11; format and parser in alight-vision).
pub fn parse_reference(text: &str) -> Result<Vec<Found>, String> {
    Ok(alight_vision::parse_reference_detections(text)?
        .into_iter()
        .map(|r| Found {
            family: TagFamily::Tag36h11,
            id: r.id,
            corners: r.corners,
        })
        .collect())
}

/// The references found in `found` (see [`PhotoRun`]; `ms` left 0).
pub fn match_reference(reference: &[Found], found: &[Found]) -> PhotoRun {
    let mut used = vec![false; found.len()];
    let mut run = PhotoRun::default();
    for r in reference {
        let side = (0..4)
            .map(|i| {
                let (a, b) = (r.corners[i], r.corners[(i + 1) % 4]);
                (a[0] - b[0]).hypot(a[1] - b[1])
            })
            .fold(f64::INFINITY, f64::min);
        let best = found
            .iter()
            .enumerate()
            .filter(|(i, t)| !used[*i] && t.id == r.id && t.family == r.family)
            .map(|(i, t)| (i, corner_gap(&r.corners, &t.corners)))
            .filter(|(_, g)| *g < PHOTO_MATCH_SIDE_SHARE * side)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((i, g)) = best {
            used[i] = true;
            run.found += 1;
            run.within_1px += usize::from(g < PHOTO_CLOSE_PX);
            run.corner_diff_px = run.corner_diff_px.max(g);
        }
    }
    run.extra = found.len() - run.found;
    run
}

/// The photo (its reference beside it, `.txt`) through both libraries at decimate 1 and 2,
/// one thread, every tag36h11 id.
pub fn photo_peer(
    photo: &Path,
    settings: &DetectorSettings,
    repeats: usize,
) -> Result<PhotoPeer, BenchError> {
    let reference_path = photo.with_extension("txt");
    let text = std::fs::read_to_string(&reference_path).map_err(|e| BenchError::Option {
        option: "photo",
        reason: format!("reference {}: {e}", reference_path.display()),
    })?;
    let reference = parse_reference(&text).map_err(|reason| BenchError::Option {
        option: "photo",
        reason: format!("reference {}: {reason}", reference_path.display()),
    })?;
    let frame = photo_frame(photo)?;
    let s = DetectorSettings {
        max_hamming: PHOTO_MAX_HAMMING,
        ..*settings
    };
    let image = kornia_image(&frame)?;
    let mut runs = Vec::new();
    for d in [1usize, 2] {
        let at = settings_at(&s, d as f32, 1);
        let mut detector = Detector::for_family(TagFamily::Tag36h11, &at)?;
        let pad = detector.pad().clone();
        let mut bare = Bare::new(&pad, &at)?;
        let c_s = best_of(repeats, || bare.detect(&frame))?.0;
        let c = c_found(&mut detector, &frame)?;
        let mut k = Kornia::new(&[TagFamily::Tag36h11], &s, d, 1, frame.width, frame.height)?;
        let (k_s, kf) = best_of(repeats, || k.detect(&image))?;
        runs.push(PhotoRun {
            ms: c_s * 1e3,
            ..match_reference(&reference, &c)
        });
        runs.push(PhotoRun {
            ms: k_s * 1e3,
            ..match_reference(&reference, &kf)
        });
    }
    let mut runs = runs.into_iter();
    let mut next = || runs.next().unwrap_or_default();
    let (c_d1, kornia_d1, c_d2, kornia_d2) = (next(), next(), next(), next());
    Ok(PhotoPeer {
        reference: reference.len(),
        c_d1,
        c_d2,
        kornia_d1,
        kornia_d2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use alight_config::Config;

    fn setup() -> Setup {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/alight.toml");
        Setup::from_config(&Config::load(&path).expect("config"))
    }

    #[test]
    fn corner_gap_ignores_corner_order() {
        let a = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let mut b = a;
        b.rotate_left(1);
        assert_eq!(corner_gap(&a, &b), 0.0);
        b[0][0] += 0.5;
        assert!((corner_gap(&a, &b) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn reference_lines_parse_and_match_once() {
        let r = parse_reference("0, (1 2), (3 4), (5 6), (7 8)\n\n3, (0 0), (9 0), (9 9), (0 9)\n")
            .expect("parse");
        assert_eq!(r.len(), 2);
        assert_eq!((r[1].id, r[1].corners[2]), (3, [9.0, 9.0]));
        let near = Found {
            corners: r[1].corners.map(|p| [p[0] + 0.2, p[1]]),
            ..r[1].clone()
        };
        // One detection finds one reference; a second copy of it is an extra.
        let run = match_reference(&r, &[near.clone(), near]);
        assert_eq!((run.found, run.within_1px, run.extra), (1, 1, 1));
        assert!((run.corner_diff_px - 0.2).abs() < 1e-9);
        // A detection of the id a tag's side away is another tag, not this one.
        let far = Found {
            corners: r[1].corners.map(|p| [p[0] + 9.0, p[1]]),
            ..r[1].clone()
        };
        assert_eq!(match_reference(&r, &[far]).found, 0);
        assert!(parse_reference("x").is_err());
    }

    /// A tag36h11 pad rendered by the simulator at a comfortable size: both libraries find it
    /// at decimate 1 and 2, with corners within 1 px of each other (timing not asserted). 80 px:
    /// kornia 0.2 at decimate 1 loses pads over ~100 px near the frame centre (module doc).
    #[test]
    fn kornia_and_c_find_a_rendered_tag36h11_pad_with_the_same_corners() {
        let setup = setup();
        let pad = setup
            .pads
            .get("passive-ir")
            .expect("passive-ir pad")
            .clone();
        let frames = ladder_frames(&setup, &pad.id, &[80.0]).expect("ladder");
        let set = run_set(&pad, &setup.detector, &frames, 1).expect("run");
        assert_eq!(set.frames, 1);
        let rung = &set.rungs[0];
        assert!(
            rung.c_d1 && rung.c_d2 && rung.kornia_d1 && rung.kornia_d2,
            "{rung:?}"
        );
        assert_eq!(set.corner_pairs, 2, "{set:?}");
        assert!(
            set.corner_diff_d1_px < 1.0 && set.corner_diff_d2_px < 1.0,
            "{set:?}"
        );
        assert_eq!(set.found_by_size.len(), 1);
        assert_eq!(set.found_by_size[0].min_side_px, 64.0);
    }
}
