//! Detector tests on rendered frames with exact ground truth: the selected pad only, the nested
//! pad's inner tags, IR pads with and without inversion, and the tag and pad renderer.

mod common;

use alight_core::{DetectorSettings, PadLayout, PadTag, Sensor, TagFamily};
use alight_vehicle::{Frame, PixelFormat};
use alight_vision::{
    library_to_opencv_px, mat_gray_view, opencv_to_library_px, render_pad, tag_bitmap, Detector,
    FrameDetections, GrayView, VisionError,
};
use common::*;
use opencv::core::{Mat, Rect, Scalar};
use opencv::imgproc;
use opencv::prelude::*;
use std::sync::Arc;
use std::time::Duration;

fn detect(det: &mut Detector, frame: &Mat, sensor: Sensor) -> FrameDetections {
    let view = mat_gray_view(frame).expect("view");
    det.detect_gray(view, sensor, Duration::from_millis(40))
        .expect("detect")
}

#[test]
fn tag_frame_matches_bitmap_orientation_and_corner_order() {
    // A tag36h11 drawn upright, 20 px per cell, its 10-cell image starting at pixel (300, 100):
    // the detected border (cells 1..9) spans pixel edges 320..480 and 120..280.
    let pad = single_tag_pad("t", TagFamily::Tag36h11, 42);
    let img = render_pad(&pad, 200).expect("render");
    let mut frame = blank(800, 500, 255);
    let mut roi = Mat::roi_mut(&mut frame, Rect::new(300, 100, 200, 200)).expect("roi");
    img.copy_to(&mut roi).expect("paste");
    let mut det = Detector::new(&pad, &settings()).expect("detector");
    let out = detect(&mut det, &frame, Sensor::Zoom);
    let pad_obs = out.pad.expect("pad seen");
    let tag = &pad_obs.tags[0];
    assert_eq!((tag.family, tag.id), (TagFamily::Tag36h11, 42));
    // Pixel edges at 320 and 480 are -0.5 px in OpenCV's convention (pixel centres at integers).
    let (l, r, t, b) = (319.5, 479.5, 119.5, 279.5);
    let h = &tag.homography;
    let at = |p: [f64; 2]| alight_core::geometry::project(h, p);
    // Tag coordinates x right, y down as drawn: (-1, -1) is the top-left of the border.
    for (tc, px) in [
        ([-1.0, -1.0], [l, t]),
        ([1.0, -1.0], [r, t]),
        ([1.0, 1.0], [r, b]),
        ([-1.0, 1.0], [l, b]),
    ] {
        assert!(
            dist(at(tc), px) < 0.3,
            "{tc:?} -> {:?}, want {px:?}",
            at(tc)
        );
    }
    // The library's corner order: (-1, 1), (1, 1), (1, -1), (-1, -1).
    let want = [[l, b], [r, b], [r, t], [l, t]];
    for (c, w) in tag.corners_px.iter().zip(want) {
        assert!(dist(*c, w) < 0.3, "{:?} vs {want:?}", tag.corners_px);
    }
    assert!(dist(tag.center_px, [399.5, 199.5]) < 0.3);
    // Upright: psi 0; the pad (whole 10-cell tag image) spans pixel edges 300..500.
    assert!(pad_obs.psi_deg.abs() < 0.2, "{}", pad_obs.psi_deg);
    assert!(dist(pad_obs.corners_px[0], [299.5, 99.5]) < 0.4);
    assert!(dist(pad_obs.corners_px[2], [499.5, 299.5]) < 0.4);
    let s_p = 200.0 * 200.0 / (800.0 * 500.0);
    assert!((pad_obs.area_fraction / s_p - 1.0).abs() < 0.01);
}

#[test]
fn library_corners_are_half_a_pixel_from_opencv_convention() {
    // The border's top-left corner is pixel edge (320, 120): the library reports it there
    // (pixel i spans [i, i + 1]); alight reports (319.5, 119.5), OpenCV's pixel-centre frame.
    let pad = single_tag_pad("t", TagFamily::Tag36h11, 7);
    let img = render_pad(&pad, 200).expect("render");
    let mut frame = blank(640, 480, 255);
    let mut roi = Mat::roi_mut(&mut frame, Rect::new(300, 100, 200, 200)).expect("roi");
    img.copy_to(&mut roi).expect("paste");
    let mut det = Detector::new(&pad, &settings()).expect("detector");
    let out = detect(&mut det, &frame, Sensor::Wide);
    let tag = &out.pad.expect("pad").tags[0];
    let top_left = tag.corners_px[3];
    assert!(dist(top_left, [319.5, 119.5]) < 0.2, "{top_left:?}");
    assert!(dist(opencv_to_library_px(top_left), [320.0, 120.0]) < 0.2);
    assert_eq!(library_to_opencv_px([320.0, 120.0]), [319.5, 119.5]);
}

#[test]
fn rotated_pad_gives_psi_centre_and_area() {
    let pad = single_tag_pad("t", TagFamily::Tag36h11, 564);
    let mut det = Detector::new(&pad, &settings()).expect("detector");
    for angle in [-150.0, -90.0, -30.0, 0.0, 17.0, 45.0, 90.0, 135.0, 179.0] {
        let at = Placement {
            center: [700.0, 420.0],
            side_px: 300.0,
            angle_deg: angle,
        };
        let mut frame = blank(1280, 800, 128);
        place_pad(&mut frame, &pad, at, |v| v);
        let obs = detect(&mut det, &frame, Sensor::Zoom)
            .pad
            .unwrap_or_else(|| panic!("pad at {angle} deg"));
        let dpsi = alight_core::angle::wrap_deg(obs.psi_deg - angle);
        assert!(dpsi.abs() < 0.3, "angle {angle}: psi {}", obs.psi_deg);
        assert!(dist(obs.center_px, at.center) < 0.5, "{:?}", obs.center_px);
        for (c, p) in obs.corners_px.iter().zip(PadLayout::CORNERS) {
            assert!(
                dist(*c, at.to_px(p)) < 1.0,
                "corner {c:?} vs {:?}",
                at.to_px(p)
            );
        }
        let s_p = 300.0 * 300.0 / (1280.0 * 800.0);
        assert!(
            (obs.area_fraction / s_p - 1.0).abs() < 0.01,
            "{}",
            obs.area_fraction
        );
    }
}

#[test]
fn yaw_offset_is_added_and_wrapped() {
    let mut pad = single_tag_pad("t", TagFamily::Tag36h11, 3);
    pad.yaw_offset_deg = 90.0;
    let mut det = Detector::new(&pad, &settings()).expect("detector");
    let at = Placement {
        center: [400.0, 300.0],
        side_px: 200.0,
        angle_deg: 120.0,
    };
    let mut frame = blank(800, 600, 128);
    place_pad(&mut frame, &pad, at, |v| v);
    let obs = detect(&mut det, &frame, Sensor::Zoom).pad.expect("pad");
    // 120 + 90 = 210 -> -150.
    assert!((obs.psi_deg + 150.0).abs() < 0.3, "{}", obs.psi_deg);
}

#[test]
fn every_family_renders_to_tags_that_decode_to_their_id() {
    for family in TagFamily::ALL {
        let ncodes = match tag_bitmap(family, 100_000) {
            Err(VisionError::UnknownId { ncodes, .. }) => ncodes,
            other => panic!("{family}: {other:?}"),
        };
        for id in [0, 1, ncodes / 2, ncodes - 1] {
            let pad = single_tag_pad("t", family, id);
            let mut det = Detector::new(&pad, &settings()).expect("detector");
            let mut frame = blank(400, 400, 255);
            let at = Placement {
                center: [200.0, 200.0],
                side_px: 220.0,
                angle_deg: 10.0,
            };
            place_pad(&mut frame, &pad, at, |v| v);
            let out = detect(&mut det, &frame, Sensor::Zoom);
            let obs = out
                .pad
                .unwrap_or_else(|| panic!("{family} id {id} not decoded"));
            assert_eq!(obs.tags.len(), 1, "{family} {id}");
            assert_eq!((obs.tags[0].family, obs.tags[0].id), (family, id));
            assert_eq!(obs.tags[0].hamming, 0, "{family} {id}");
            assert!(out.foreign.is_empty(), "{family} {id}: {:?}", out.foreign);
            assert!(dist(obs.center_px, at.center) < 0.5, "{family} {id}");
        }
    }
}

/// Two pads in one frame; the detector for each follows only its own, whichever id is higher
/// (the flight-tested code followed the highest id in view).
#[test]
fn selected_pad_is_followed_whatever_the_ids_order() {
    let low = single_tag_pad("low", TagFamily::Tag36h11, 3);
    let high = single_tag_pad("high", TagFamily::Tag36h11, 500);
    let at_low = Placement {
        center: [400.0, 400.0],
        side_px: 250.0,
        angle_deg: 0.0,
    };
    let at_high = Placement {
        center: [1300.0, 600.0],
        side_px: 350.0,
        angle_deg: 30.0,
    };
    let mut frame = blank(1920, 1080, 128);
    place_pad(&mut frame, &low, at_low, |v| v);
    place_pad(&mut frame, &high, at_high, |v| v);
    for (pad, at, other_id) in [(&low, at_low, 500), (&high, at_high, 3)] {
        // Both pads use tag36h11, so the other pad's tag is decoded, and reported as foreign.
        let mut det = Detector::new(pad, &settings()).expect("detector");
        let out = detect(&mut det, &frame, Sensor::Zoom);
        let obs = out.pad.expect("selected pad");
        assert_eq!(obs.tags.len(), 1);
        assert_eq!(obs.tags[0].id, pad.tags[0].id);
        assert!(dist(obs.center_px, at.center) < 0.5, "{}", pad.id);
        assert_eq!(out.foreign.len(), 1);
        assert_eq!(out.foreign[0].id, other_id);
    }
    // A pad that is not in view is not found, though other tags are.
    let absent = single_tag_pad("absent", TagFamily::Tag36h11, 77);
    let mut det = Detector::new(&absent, &settings()).expect("detector");
    let out = detect(&mut det, &frame, Sensor::Zoom);
    assert!(out.pad.is_none());
    assert_eq!(out.foreign.len(), 2);
}

#[test]
fn second_copy_of_the_pad_is_reported_foreign_not_merged() {
    let pad = single_tag_pad("p", TagFamily::Tag36h11, 9);
    let big = Placement {
        center: [500.0, 400.0],
        side_px: 300.0,
        angle_deg: 0.0,
    };
    let small = Placement {
        center: [1300.0, 400.0],
        side_px: 150.0,
        angle_deg: 0.0,
    };
    let mut frame = blank(1600, 800, 128);
    place_pad(&mut frame, &pad, small, |v| v);
    place_pad(&mut frame, &pad, big, |v| v);
    let mut det = Detector::new(&pad, &settings()).expect("detector");
    let out = detect(&mut det, &frame, Sensor::Zoom);
    let obs = out.pad.expect("pad");
    assert!(dist(obs.center_px, big.center) < 0.5);
    assert_eq!(out.foreign.len(), 1);
    assert!(dist(out.foreign[0].center_px, small.center) < 0.5);
}

#[test]
fn the_copy_nearest_the_preferred_place_is_the_pad_and_copies_are_never_mixed() {
    // Two copies of the nested pad: the big one's outer tag is the largest in view, the small
    // one is whole. Without a preference the big copy is the pad; preferring a point near the
    // small one makes it the pad, with its own three tags only, and the big copy's tags foreign.
    let pad = PadLayout::nested_visual();
    let big = Placement {
        center: [500.0, 400.0],
        side_px: 500.0,
        angle_deg: 10.0,
    };
    let small = Placement {
        center: [1300.0, 450.0],
        side_px: 320.0,
        angle_deg: -30.0,
    };
    let mut frame = blank(1600, 800, 128);
    place_pad(&mut frame, &pad, big, |v| v);
    place_pad(&mut frame, &pad, small, |v| v);
    let mut det = Detector::new(&pad, &settings()).expect("detector");
    let view = mat_gray_view(&frame).expect("view");
    let at = Duration::from_millis(40);
    let largest = det.detect_gray(view, Sensor::Zoom, at).expect("detect");
    let big_obs = largest.pad.as_ref().expect("pad");
    assert!(
        dist(big_obs.center_px, big.center) < 1.0,
        "{:?}",
        big_obs.center_px
    );
    let near = det
        .detect_gray_near(view, Sensor::Zoom, at, Some([1250.0, 500.0]))
        .expect("detect");
    let obs = near.pad.expect("pad");
    assert!(
        dist(obs.center_px, small.center) < 1.0,
        "{:?}",
        obs.center_px
    );
    assert!(
        obs.tags
            .iter()
            .all(|t| dist(t.center_px, small.center) < 2.0),
        "only the small copy's tags: {:?}",
        obs.tags.iter().map(|t| t.center_px).collect::<Vec<_>>()
    );
    assert!((obs.psi_deg - big_obs.psi_deg).abs() > 20.0);
    assert!(!near.foreign.is_empty());
    assert!(near
        .foreign
        .iter()
        .all(|t| dist(t.center_px, big.center) < 2.0));
    assert_eq!(
        near.foreign.len() + obs.tags.len(),
        largest.foreign.len() + big_obs.tags.len()
    );
}

/// The nested visual pad: with the outer tag's data covered, only the inner tags are read, and
/// the pad centre and `S_p` agree with the outer tag's on the same view within 5 %.
#[test]
fn nested_pad_inner_tag_gives_same_centre_and_area_as_outer() {
    let pad = PadLayout::nested_visual();
    let at = Placement {
        center: [960.0, 540.0],
        side_px: 1000.0,
        angle_deg: 20.0,
    };
    let mut full = blank(1920, 1080, 128);
    place_pad(&mut full, &pad, at, |v| v);
    let mut det = Detector::new(&pad, &settings()).expect("detector");
    let outer = detect(&mut det, &full, Sensor::Zoom).pad.expect("full pad");
    let ids: Vec<u32> = outer.tags.iter().map(|t| t.id).collect();
    assert!(ids.contains(&0) && ids.contains(&1), "{ids:?}");

    // Cover everything but the outer tag's 2x2-cell hole (pad units [-0.1, 0.1]²): the outer
    // tag becomes unreadable and the inner one is the largest seen.
    let inner_only_pad = PadLayout {
        tags: vec![pad.tags[1].clone(), pad.tags[2].clone()],
        ..pad.clone()
    };
    let hole = Placement {
        side_px: at.side_px * 0.2,
        ..at
    };
    let mut covered = blank(1920, 1080, 128);
    let inner_as_pad = PadLayout {
        tags: inner_only_pad
            .tags
            .iter()
            .map(|t| PadTag {
                scale: t.scale / 0.2,
                ..t.clone()
            })
            .collect(),
        ..inner_only_pad
    };
    place_pad(&mut covered, &inner_as_pad, hole, |v| v);
    let inner = detect(&mut det, &covered, Sensor::Zoom)
        .pad
        .expect("inner tag seen");
    assert!(inner.tags.iter().all(|t| t.id != 0), "{:?}", inner.tags);
    assert!(inner.tags.iter().any(|t| t.id == 1));
    let centre_error = dist(inner.center_px, outer.center_px);
    assert!(centre_error < 0.05 * at.side_px * 0.2, "{centre_error} px");
    let ratio = inner.area_fraction / outer.area_fraction;
    assert!(
        (ratio - 1.0).abs() < 0.05,
        "S_p inner {} outer {}",
        inner.area_fraction,
        outer.area_fraction
    );
    assert!((inner.psi_deg - outer.psi_deg).abs() < 1.0);
    let want = 1000.0 * 1000.0 / (1920.0 * 1080.0);
    assert!((outer.area_fraction / want - 1.0).abs() < 0.01);
}

/// A rendered IR frame: warm ground, the tag's metal either heated (bright) or reflecting the
/// cold sky (dark).
fn ir_frame(pad: &PadLayout, heated: bool) -> Mat {
    let mut frame = blank(640, 512, 120);
    let at = Placement {
        center: [330.0, 250.0],
        side_px: 200.0,
        angle_deg: -12.0,
    };
    // Rendered black cells are the metal.
    let map = move |v: u8| match (v < 128, heated) {
        (true, true) => 235,
        (true, false) => 35,
        (false, _) => 120,
    };
    place_pad(&mut frame, pad, at, map);
    frame
}

#[test]
fn heated_ir_pad_is_found_only_after_inversion() {
    let mut heated = single_tag_pad("active-ir", TagFamily::Tag36h11, 564);
    heated.sensor = Sensor::Ir;
    heated.invert.ir = true;
    let frame = ir_frame(&heated, true);
    let mut det = Detector::new(&heated, &settings()).expect("detector");
    let out = detect(&mut det, &frame, Sensor::Ir);
    assert_eq!(out.pad.expect("heated pad after inversion").tags[0].id, 564);
    // The same frame on a sensor where the pad is not inverted: nothing.
    let out = detect(&mut det, &frame, Sensor::Zoom);
    assert!(out.pad.is_none() && out.foreign.is_empty());
    let mut plain = heated.clone();
    plain.invert.ir = false;
    let mut det = Detector::new(&plain, &settings()).expect("detector");
    assert!(detect(&mut det, &frame, Sensor::Ir).pad.is_none());
}

#[test]
fn passive_ir_pad_is_found_without_inversion_only() {
    let mut passive = single_tag_pad("passive-ir", TagFamily::Tag36h11, 564);
    passive.sensor = Sensor::Ir;
    let frame = ir_frame(&passive, false);
    let mut det = Detector::new(&passive, &settings()).expect("detector");
    assert_eq!(
        detect(&mut det, &frame, Sensor::Ir)
            .pad
            .expect("passive")
            .tags[0]
            .id,
        564
    );
    let mut inverted = passive.clone();
    inverted.invert.ir = true;
    let mut det = Detector::new(&inverted, &settings()).expect("detector");
    assert!(detect(&mut det, &frame, Sensor::Ir).pad.is_none());
}

fn frame_of(gray: &Mat, format: PixelFormat) -> Frame {
    let (w, h) = (gray.cols() as usize, gray.rows() as usize);
    let bytes = gray.data_bytes().expect("bytes");
    let (stride, data) = match format {
        PixelFormat::Gray8 => (w, bytes.to_vec()),
        PixelFormat::I420 => {
            // A padded Y plane (stride > width) followed by the chroma planes.
            let stride = w + 64;
            let mut data = vec![0u8; stride * h + 2 * (stride / 2) * (h / 2)];
            for y in 0..h {
                data[y * stride..y * stride + w].copy_from_slice(&bytes[y * w..(y + 1) * w]);
            }
            (stride, data)
        }
        PixelFormat::Bgr8 => {
            let mut bgr = Mat::default();
            imgproc::cvt_color_def(gray, &mut bgr, imgproc::COLOR_GRAY2BGR).expect("bgr");
            (3 * w, bgr.data_bytes().expect("bgr bytes").to_vec())
        }
    };
    Frame {
        captured_at: Duration::from_millis(1234),
        stamp: alight_vehicle::FrameStamp::Capture,
        sensor: Sensor::Wide,
        zoom: 1.0,
        gimbal: alight_core::GimbalAngles::DOWN,
        width: w as u32,
        height: h as u32,
        stride,
        format,
        data: Arc::new(data),
    }
}

#[test]
fn gray_i420_and_bgr_frames_give_the_same_detections() {
    let pad = single_tag_pad("t", TagFamily::Tag36h11, 100);
    let at = Placement {
        center: [321.0, 239.0],
        side_px: 180.0,
        angle_deg: 33.0,
    };
    let mut gray = blank(640, 480, 128);
    place_pad(&mut gray, &pad, at, |v| v);
    let mut det = Detector::new(&pad, &settings()).expect("detector");
    let mut results = Vec::new();
    for format in [PixelFormat::Gray8, PixelFormat::I420, PixelFormat::Bgr8] {
        let out = det.detect(&frame_of(&gray, format)).expect("detect");
        assert_eq!(out.captured_at, Duration::from_millis(1234));
        assert_eq!(
            (out.width, out.height, out.sensor),
            (640, 480, Sensor::Wide)
        );
        results.push(out.pad.expect("pad").center_px);
    }
    for c in &results {
        assert!(dist(*c, at.center) < 0.5, "{results:?}");
        assert!(dist(*c, results[0]) < 0.05, "{results:?}");
    }
}

#[test]
fn malformed_frames_and_pads_are_typed_errors() {
    let pad = single_tag_pad("t", TagFamily::Tag36h11, 1);
    let mut det = Detector::new(&pad, &settings()).expect("detector");
    let gray = blank(64, 48, 0);
    let mut frame = frame_of(&gray, PixelFormat::Gray8);
    frame.height = 100;
    assert!(matches!(det.detect(&frame), Err(VisionError::BadImage(_))));
    let mut frame = frame_of(&gray, PixelFormat::Bgr8);
    frame.stride = 10;
    assert!(matches!(det.detect(&frame), Err(VisionError::BadImage(_))));
    let data = [0u8; 4];
    let view = GrayView {
        width: 4,
        height: 2,
        stride: 4,
        data: &data,
    };
    assert!(matches!(
        det.detect_gray(view, Sensor::Zoom, Duration::ZERO),
        Err(VisionError::BadImage(_))
    ));
    // Tiny images crash libapriltag 3.3: rejected before the call. The smallest accepted one
    // holds no tag.
    let pixels = [7u8; 100 * 8];
    for (w, h) in [(1, 1), (100, 2), (2, 100), (100, 7)] {
        let view = GrayView {
            width: w,
            height: h,
            stride: w as usize,
            data: &pixels[..(w * h) as usize],
        };
        assert!(
            matches!(
                det.detect_gray(view, Sensor::Zoom, Duration::ZERO),
                Err(VisionError::BadImage(_))
            ),
            "{w}x{h}"
        );
    }
    let view = GrayView {
        width: 100,
        height: 8,
        stride: 100,
        data: &pixels,
    };
    let out = det
        .detect_gray(view, Sensor::Zoom, Duration::ZERO)
        .expect("8 rows");
    assert!(out.pad.is_none());
    let mut coarse = Detector::new(
        &pad,
        &DetectorSettings {
            quad_decimate: 4.0,
            ..settings()
        },
    )
    .expect("detector");
    let view = GrayView {
        width: 12,
        height: 12,
        stride: 12,
        data: &pixels[..144],
    };
    assert!(coarse
        .detect_gray(view, Sensor::Zoom, Duration::ZERO)
        .is_err());

    let bad_id = single_tag_pad("t", TagFamily::Tag16h5, 30);
    assert!(matches!(
        Detector::new(&bad_id, &settings()),
        Err(VisionError::UnknownId { id: 30, .. })
    ));
    let empty = PadLayout {
        tags: vec![],
        ..pad.clone()
    };
    assert!(matches!(
        Detector::new(&empty, &settings()),
        Err(VisionError::EmptyPad(_))
    ));
}

#[test]
fn empty_scene_has_no_pad_and_no_foreign_tags() {
    let pad = PadLayout::nested_visual();
    let mut det = Detector::new(&pad, &settings()).expect("detector");
    let mut frame = blank(320, 240, 90);
    imgproc::rectangle(
        &mut frame,
        Rect::new(50, 50, 100, 80),
        Scalar::all(230.0),
        -1,
        imgproc::LINE_8,
        0,
    )
    .expect("rect");
    let out = detect(&mut det, &frame, Sensor::Zoom);
    assert!(out.pad.is_none() && out.foreign.is_empty());
}

#[test]
fn a_retuned_detector_detects_as_a_new_one_with_those_settings() {
    // A rotated, blurred tag, so decimation and edge refinement move the corners.
    let pad = single_tag_pad("t", TagFamily::Tag36h11, 564);
    let at = Placement {
        center: [700.0, 420.0],
        side_px: 260.0,
        angle_deg: 23.0,
    };
    let mut sharp = blank(1280, 800, 128);
    place_pad(&mut sharp, &pad, at, |v| v);
    let mut frame = Mat::default();
    imgproc::gaussian_blur_def(&sharp, &mut frame, opencv::core::Size::new(5, 5), 1.2)
        .expect("blur");
    let configured = DetectorSettings {
        threads: 2,
        ..settings()
    };
    let region = DetectorSettings {
        quad_decimate: 4.0,
        refine_edges: true,
        threads: 1,
        ..configured
    };
    let corners = |det: &mut Detector| {
        detect(det, &frame, Sensor::Zoom)
            .pad
            .expect("pad")
            .corners_px
    };
    let want_configured = corners(&mut Detector::new(&pad, &configured).expect("detector"));
    let want_region = corners(&mut Detector::new(&pad, &region).expect("detector"));
    assert_ne!(want_configured, want_region, "the settings matter here");

    let mut det = Detector::new(&pad, &configured).expect("detector");
    for (s, want) in [
        (region, want_region),
        (configured, want_configured),
        (region, want_region),
    ] {
        det.retune(&s).expect("retune");
        assert_eq!(*det.settings(), s);
        assert_eq!(corners(&mut det), want);
    }
    // The decode tables were built for one max_hamming: another is refused, nothing changes.
    let other = DetectorSettings {
        max_hamming: configured.max_hamming + 1,
        ..configured
    };
    assert!(matches!(
        det.retune(&other),
        Err(VisionError::BadSettings {
            field: "max_hamming",
            ..
        })
    ));
    let bad = DetectorSettings {
        quad_decimate: 0.0,
        ..configured
    };
    assert!(det.retune(&bad).is_err());
    assert_eq!(*det.settings(), region);
    assert_eq!(corners(&mut det), want_region);
}
