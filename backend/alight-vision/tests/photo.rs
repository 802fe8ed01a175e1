//! The real photograph from the AprilTag project's own test suite: alight reproduces every
//! reference detection of the C library with corner error under 1 px, and nothing else. The
//! reference is in the library's coordinates, so alight's OpenCV-convention corners are
//! converted back before comparing.

use alight_core::{DetectorSettings, Inversion, PadLayout, PadTag, Sensor, TagFamily};
use alight_vision::{
    load_gray, mat_gray_view, opencv_to_library_px, parse_reference_detections, Detector,
    ReferenceDetection as Reference, TagDetection,
};
use std::path::PathBuf;
use std::time::Duration;

const PHOTO: &str = "34085369442_304b6bafd9_c";

fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/apriltag-photos")
}

/// The C library's reference detections of the photo.
fn parse_reference(text: &str) -> Vec<Reference> {
    parse_reference_detections(text).expect("reference file")
}

/// A "pad" holding every tag36h11 id: the photo test exercises the detector, not the filter.
fn all_ids_pad() -> PadLayout {
    PadLayout {
        id: "all".into(),
        name: "all tag36h11 ids".into(),
        tags: (0..587)
            .map(|id| PadTag {
                id,
                family: TagFamily::Tag36h11,
                scale: 1.0,
                offset: [0.0, 0.0],
            })
            .collect(),
        invert: Inversion::default(),
        sensor: Sensor::Zoom,
        yaw_offset_deg: 0.0,
    }
}

fn max_corner_error_px(reference: &Reference, tag: &TagDetection) -> f64 {
    reference
        .corners
        .iter()
        .zip(tag.corners_px.map(opencv_to_library_px))
        .map(|(r, c)| (r[0] - c[0]).hypot(r[1] - c[1]))
        .fold(0.0, f64::max)
}

#[test]
fn photo_reproduces_every_reference_detection_and_no_other() {
    let dir = data_dir();
    let text = std::fs::read_to_string(dir.join(format!("{PHOTO}.txt"))).expect("reference");
    let reference = parse_reference(&text);
    assert!(!reference.is_empty());
    let gray = load_gray(&dir.join(format!("{PHOTO}.jpg"))).expect("photo");
    let settings = DetectorSettings {
        quad_decimate: 1.0,
        quad_sigma: 0.0,
        refine_edges: false,
        threads: 1,
        // The reference was made with the library's `apriltag_detector_add_family`, which
        // corrects up to 2 bits; one of its tags decodes with hamming 2.
        max_hamming: 2,
        ..DetectorSettings::default()
    };
    let mut det = Detector::new(&all_ids_pad(), &settings).expect("detector");
    let out = det
        .detect_gray(
            mat_gray_view(&gray).expect("view"),
            Sensor::Zoom,
            Duration::ZERO,
        )
        .expect("detect");
    let mut found: Vec<TagDetection> = out.pad.map(|p| p.tags).unwrap_or_default();
    found.extend(out.foreign);
    let mut errors = Vec::new();
    for r in &reference {
        let best = found
            .iter()
            .filter(|t| t.id == r.id)
            .map(|t| (max_corner_error_px(r, t), t))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        let (err, _) = best.unwrap_or_else(|| panic!("reference {r:?} not detected"));
        assert!(err < 1.0, "reference {r:?}: corner error {err:.3} px");
        errors.push(err);
    }
    // Like with like: the library's coordinates on both sides agree to a few hundredths of a
    // pixel; forgetting the +0.5 px conversion would put every corner 0.71 px off.
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    assert!(mean < 0.1, "mean corner error {mean:.3} px");
    assert_eq!(
        found.len(),
        reference.len(),
        "extra detections: {:?}",
        found
            .iter()
            .map(|t| (t.id, t.corners_px))
            .collect::<Vec<_>>()
    );
}

/// `alight detect`'s library side on the photo: the JSON line carries the library's
/// coordinates and order, matching the reference file directly.
#[test]
fn image_report_json_matches_reference_in_library_coordinates() {
    let dir = data_dir();
    let text = std::fs::read_to_string(dir.join(format!("{PHOTO}.txt"))).expect("reference");
    let reference = parse_reference(&text);
    let settings = DetectorSettings {
        quad_decimate: 1.0,
        refine_edges: false,
        threads: 2,
        max_hamming: 2,
        ..DetectorSettings::default()
    };
    let mut det =
        alight_vision::ImageDetector::new(TagFamily::Tag36h11, &settings, false).expect("detector");
    let path = dir.join(format!("{PHOTO}.jpg"));
    let report = det.detect_file(&path).expect("report");
    assert_eq!((report.width, report.height), (799, 533));
    let json: serde_json::Value = serde_json::from_str(&report.to_json()).expect("json");
    let dets = json["detections"].as_array().expect("detections");
    assert_eq!(dets.len(), reference.len());
    for r in &reference {
        let close = dets.iter().any(|d| {
            d["id"].as_u64() == Some(u64::from(r.id))
                && d["family"] == "tag36h11"
                && (0..4).all(|i| {
                    let u = d["corners"][i][0].as_f64().unwrap_or(f64::NAN);
                    let v = d["corners"][i][1].as_f64().unwrap_or(f64::NAN);
                    (u - r.corners[i][0]).hypot(v - r.corners[i][1]) < 1.0
                })
        });
        assert!(close, "{r:?} not in the report");
    }
    for key in ["image", "width", "height", "ms"] {
        assert!(json.get(key).is_some(), "{key}");
    }
    let table = report.to_table();
    assert!(
        table.contains("25 tag(s)") && table.contains("tag36h11"),
        "{table}"
    );
    // Inverted, the dark-on-light tags are not tags any more.
    let mut inverted =
        alight_vision::ImageDetector::new(TagFamily::Tag36h11, &settings, true).expect("detector");
    assert!(inverted
        .detect_file(&path)
        .expect("report")
        .detections
        .is_empty());
}

/// The photo through alight's worker pool (`src/pool.rs`) at 1 to 8 threads, each count on
/// fresh detectors, with a retune between counts: the same tags at the same corners every
/// time. libapriltag 3.3's own pool crashes now and then exactly here, when a detector's first
/// detection starts the workers (see the pool's documentation); a pool that lost a wake-up
/// would hang, so the work runs against a deadline.
#[test]
fn every_thread_count_detects_the_photo_alike_on_fresh_and_retuned_detectors() {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let gray = load_gray(&data_dir().join(format!("{PHOTO}.jpg"))).expect("photo");
        let view = mat_gray_view(&gray).expect("view");
        let settings = |threads| DetectorSettings {
            quad_decimate: 1.0,
            refine_edges: false,
            threads,
            max_hamming: 2,
            ..DetectorSettings::default()
        };
        let corners = |det: &mut Detector| {
            let out = det
                .detect_gray(view, Sensor::Zoom, Duration::ZERO)
                .expect("detect");
            let mut tags: Vec<(u32, [[f64; 2]; 4])> = out
                .pad
                .map(|p| p.tags)
                .unwrap_or_default()
                .into_iter()
                .chain(out.foreign)
                .map(|t| (t.id, t.corners_px))
                .collect();
            tags.sort_by(|a, b| a.partial_cmp(b).expect("finite corners"));
            tags
        };
        let pad = all_ids_pad();
        let mut one = Detector::new(&pad, &settings(1)).expect("detector");
        let reference = corners(&mut one);
        assert_eq!(reference.len(), 25);
        for threads in [2, 3, 4, 8] {
            for _ in 0..3 {
                let mut det = Detector::new(&pad, &settings(threads)).expect("detector");
                assert_eq!(corners(&mut det), reference, "{threads} threads");
            }
            one.retune(&settings(threads)).expect("retune");
            assert_eq!(corners(&mut one), reference, "retuned to {threads} threads");
        }
        let _ = tx.send(());
    });
    rx.recv_timeout(Duration::from_secs(300))
        .expect("the detections finished before the deadline");
}
