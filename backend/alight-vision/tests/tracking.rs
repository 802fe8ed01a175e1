//! Region-of-interest tracking on rendered 1920x1080 frames: the region's result equals the
//! full frame's, S_p stays relative to the full frame, an empty region falls back to the full
//! frame, and a far pad missed by full-frame decimate 2 is found at decimate 1 in the region.

mod common;

use alight_core::{DetectorSettings, GimbalAngles, PadLayout, Sensor};
use alight_vehicle::{Frame, PixelFormat};
use alight_vision::{Detector, FrameDetections, Searched, Tracker, TrackerSettings};
use common::{blank, place_pad, Placement};
use opencv::prelude::*;
use std::sync::Arc;
use std::time::Duration;

const W: i32 = 1920;
const H: i32 = 1080;

fn frame_with(pad: &PadLayout, at: Placement) -> Frame {
    let mut img = blank(W, H, 128);
    place_pad(&mut img, pad, at, |v| v);
    Frame {
        captured_at: Duration::ZERO,
        stamp: alight_vehicle::FrameStamp::Capture,
        sensor: Sensor::Zoom,
        zoom: 2.0,
        gimbal: GimbalAngles::DOWN,
        width: W as u32,
        height: H as u32,
        stride: W as usize,
        format: PixelFormat::Gray8,
        data: Arc::new(img.data_bytes().expect("bytes").to_vec()),
    }
}

fn settings(quad_decimate: f32) -> DetectorSettings {
    DetectorSettings {
        quad_decimate,
        threads: 1,
        ..DetectorSettings::default()
    }
}

fn max_corner_error(a: &FrameDetections, b: &FrameDetections) -> f64 {
    let (pa, pb) = (
        a.pad.as_ref().expect("pad a"),
        b.pad.as_ref().expect("pad b"),
    );
    let mut err: f64 = 0.0;
    for (x, y) in pa.corners_px.iter().zip(pb.corners_px.iter()) {
        err = err.max((x[0] - y[0]).hypot(x[1] - y[1]));
    }
    for t in &pa.tags {
        let u = pb.tags.iter().find(|u| u.id == t.id).expect("same tags");
        for (x, y) in t.corners_px.iter().zip(u.corners_px.iter()) {
            err = err.max((x[0] - y[0]).hypot(x[1] - y[1]));
        }
    }
    err
}

fn at(center: [f64; 2], side_px: f64, angle_deg: f64) -> Placement {
    Placement {
        center,
        side_px,
        angle_deg,
    }
}

fn box_side_px(c: &[[f64; 2]; 4]) -> f64 {
    let span = |k: usize| {
        let v = c.map(|p| p[k]);
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().copied().fold(f64::INFINITY, f64::min)
    };
    span(0).max(span(1))
}

#[test]
fn roi_result_equals_full_frame_within_half_a_pixel_and_keeps_s_p() {
    let pad = PadLayout::nested_visual();
    // Large and mid-size pads (regions decimated by 4 and 2), moved a little between the
    // first and second frame, under full-frame decimations 2 and 1.
    for (side, decimate) in [(400.0, 2.0), (240.0, 2.0), (120.0, 1.0)] {
        let mut tracker =
            Tracker::new(&pad, &settings(decimate), TrackerSettings::default(), None).expect("t");
        let mut full = Detector::new(&pad, &settings(decimate)).expect("d");
        let first = frame_with(&pad, at([900.0, 500.0], side, 10.0));
        let d0 = tracker.detect(&first).expect("first");
        assert!(d0.pad.is_some(), "side {side}: first frame");
        assert!(matches!(
            tracker.last_searched(),
            Some(Searched::FullFrame {
                after_empty_roi: false
            })
        ));
        let second = frame_with(&pad, at([930.5, 480.25], side, 13.0));
        let tracked = tracker.detect(&second).expect("tracked");
        let Some(Searched::Roi { roi, quad_decimate }) = tracker.last_searched() else {
            panic!("side {side}: not tracked: {:?}", tracker.last_searched());
        };
        assert!(roi.width < W as u32 && roi.height < H as u32);
        // Decimated so the pad stays about the same size in decimated pixels.
        let box_side = box_side_px(&d0.pad.as_ref().expect("pad").corners_px);
        let expected_decimate = TrackerSettings::default().roi_decimate(box_side);
        assert_eq!(quad_decimate, expected_decimate, "side {side}");
        assert!(quad_decimate > 1.0, "side {side}: decimated");
        // The same search over the whole frame: the region's settings, at its decimation.
        let mut reference = Detector::new(
            &pad,
            &DetectorSettings {
                refine_edges: true,
                threads: 1,
                ..settings(quad_decimate)
            },
        )
        .expect("d");
        let whole = reference.detect(&second).expect("whole");
        let err = max_corner_error(&tracked, &whole);
        assert!(err < 0.5, "side {side}: corner error {err} px");
        let (pt, pw) = (tracked.pad.expect("pad"), whole.pad.expect("pad"));
        assert_eq!((tracked.width, tracked.height), (W as u32, H as u32));
        // S_p over the full frame: about side² / (W H), equal to the full-frame figure.
        let expected = side * side / f64::from(W * H);
        assert!(
            (pt.area_fraction / pw.area_fraction - 1.0).abs() < 0.01,
            "side {side}: {} vs {}",
            pt.area_fraction,
            pw.area_fraction
        );
        assert!(
            (pt.area_fraction / expected - 1.0).abs() < 0.05,
            "side {side}: S_p {} expected {expected}",
            pt.area_fraction
        );
        assert!(
            (pt.psi_deg - pw.psi_deg).abs() < 0.5,
            "side {side}: psi {} vs {}",
            pt.psi_deg,
            pw.psi_deg
        );
        // The homographies map pad centre to the same pixel.
        let c = |d: &alight_vision::PadObservation| d.center_px;
        assert!((c(&pt)[0] - c(&pw)[0]).hypot(c(&pt)[1] - c(&pw)[1]) < 0.5);
        // And against the configured decimation's full frame (the figure the loop saw before).
        let whole_cfg = full.detect(&second).expect("whole cfg");
        assert!(whole_cfg.pad.is_some());
    }
}

#[test]
fn pad_moved_out_of_the_roi_falls_back_to_the_full_frame() {
    let pad = PadLayout::nested_visual();
    let mut tracker =
        Tracker::new(&pad, &settings(2.0), TrackerSettings::default(), None).expect("t");
    tracker
        .detect(&frame_with(&pad, at([400.0, 300.0], 200.0, 0.0)))
        .expect("first");
    let jumped = frame_with(&pad, at([1500.0, 800.0], 200.0, 0.0));
    let d = tracker.detect(&jumped).expect("jumped");
    assert_eq!(
        tracker.last_searched(),
        Some(Searched::FullFrame {
            after_empty_roi: true
        })
    );
    let p = d.pad.expect("found in the full frame");
    assert!((p.center_px[0] - 1500.0).abs() < 2.0 && (p.center_px[1] - 800.0).abs() < 2.0);
    // Tracked again from the new place.
    tracker.detect(&jumped).expect("again");
    assert!(matches!(
        tracker.last_searched(),
        Some(Searched::Roi { .. })
    ));
    // Pad gone: the region is empty, the full frame too, and the track is dropped.
    let empty = frame_with(&pad, at([-5000.0, -5000.0], 10.0, 0.0));
    assert!(tracker.detect(&empty).expect("empty").pad.is_none());
    tracker.detect(&empty).expect("empty");
    assert_eq!(
        tracker.last_searched(),
        Some(Searched::FullFrame {
            after_empty_roi: false
        })
    );
}

/// A frame with two copies of `pad`.
fn frame_with_two(pad: &PadLayout, a: Placement, b: Placement) -> Frame {
    let mut img = blank(W, H, 128);
    place_pad(&mut img, pad, a, |v| v);
    place_pad(&mut img, pad, b, |v| v);
    Frame {
        data: Arc::new(img.data_bytes().expect("bytes").to_vec()),
        ..frame_with(pad, a)
    }
}

#[test]
fn the_followed_copy_is_kept_when_a_larger_one_comes_into_view_and_after_a_loss() {
    let pad = PadLayout::nested_visual();
    let mut tracker =
        Tracker::new(&pad, &settings(2.0), TrackerSettings::default(), None).expect("t");
    let followed = at([500.0, 500.0], 180.0, 0.0);
    let decoy = at([1400.0, 500.0], 400.0, 20.0);
    let near = |d: &FrameDetections, p: [f64; 2]| {
        let c = d.pad.as_ref().expect("pad").center_px;
        (c[0] - p[0]).hypot(c[1] - p[1]) < 2.0
    };
    let d = tracker.detect(&frame_with(&pad, followed)).expect("first");
    assert!(near(&d, followed.center));
    // A larger copy appears: the region keeps the followed one.
    let both = frame_with_two(&pad, followed, decoy);
    assert!(near(&tracker.detect(&both).expect("both"), followed.center));
    // The followed copy moves out of its region (1.1 sides: the drone moved): the whole frame
    // is searched, and the copy nearest the followed one's place is taken, not the largest.
    let moved = at([700.0, 500.0], 180.0, 0.0);
    let d = tracker
        .detect(&frame_with_two(&pad, moved, decoy))
        .expect("moved");
    assert_eq!(
        tracker.last_searched(),
        Some(Searched::FullFrame {
            after_empty_roi: true
        })
    );
    assert!(near(&d, moved.center));
    // Neither copy in view for a frame (the track is dropped), then both again: the pad's last
    // place still picks it, not the larger copy.
    let empty = frame_with(&pad, at([-5000.0, -5000.0], 10.0, 0.0));
    assert!(tracker.detect(&empty).expect("empty").pad.is_none());
    let back = frame_with_two(&pad, moved, decoy);
    assert!(near(&tracker.detect(&back).expect("back"), moved.center));
    // Forgetting everything takes the largest copy.
    tracker.reset();
    assert!(near(&tracker.detect(&both).expect("reset"), decoy.center));
}

#[test]
fn zoom_change_moves_the_predicted_region() {
    let pad = PadLayout::nested_visual();
    let mut tracker =
        Tracker::new(&pad, &settings(2.0), TrackerSettings::default(), None).expect("t");
    // Pad 300 px right of centre at zoom 2; at zoom 4 it is twice as far out and twice as big.
    let cx = (f64::from(W) - 1.0) / 2.0;
    let cy = (f64::from(H) - 1.0) / 2.0;
    tracker
        .detect(&frame_with(&pad, at([cx + 300.0, cy], 100.0, 0.0)))
        .expect("first");
    let mut zoomed = frame_with(&pad, at([cx + 600.0, cy], 200.0, 0.0));
    zoomed.zoom = 4.0;
    let d = tracker.detect(&zoomed).expect("zoomed");
    assert!(d.pad.is_some());
    let Some(Searched::Roi { roi, .. }) = tracker.last_searched() else {
        panic!("not tracked: {:?}", tracker.last_searched());
    };
    // The region is centred on the predicted place (600 px right), not the old one.
    let roi_cx = f64::from(roi.x) + f64::from(roi.width) / 2.0;
    assert!((roi_cx - (cx + 600.0)).abs() < 5.0, "{roi:?}");
}

#[test]
fn far_pad_found_by_tracking_at_decimate_1_that_full_frame_decimate_2_misses() {
    let pad = PadLayout::nested_visual();
    let mut full = Detector::new(&pad, &settings(2.0)).expect("d");
    let mut tracker =
        Tracker::new(&pad, &settings(2.0), TrackerSettings::default(), None).expect("t");
    // Shrink the pad from a size decimate 2 finds down to one it misses, tracking all along.
    let mut side = 60.0;
    let mut found_by_tracking_only = None;
    let mut tracked = false;
    while side > 8.0 {
        let f = frame_with(&pad, at([1000.0, 600.0], side, 5.0));
        let by_tracker = tracker.detect(&f).expect("tracker");
        let by_full = full.detect(&f).expect("full");
        if by_tracker.pad.is_none() {
            break;
        }
        tracked |= matches!(
            tracker.last_searched(),
            Some(Searched::Roi {
                quad_decimate: 1.0,
                ..
            })
        );
        if by_full.pad.is_none() {
            found_by_tracking_only = Some(side);
            break;
        }
        side *= 0.9;
    }
    assert!(tracked, "never tracked at decimate 1");
    let side = found_by_tracking_only.expect("full-frame decimate 2 never missed the pad");
    assert!(side > 8.0, "{side}");
}

#[test]
fn with_the_camera_model_the_region_follows_a_gimbal_move() {
    use alight_core::geometry::offset_angles;
    use alight_core::CameraRig;
    let pad = PadLayout::nested_visual();
    let rig = CameraRig::h20t();
    let model = rig.sensor(Sensor::Zoom).clone();
    let cx = (f64::from(W) - 1.0) / 2.0;
    let cy = (f64::from(H) - 1.0) / 2.0;
    // The pad 500 px right of centre with the gimbal 45 deg from nadir; then the gimbal pans
    // onto it (Aim Camera's angle move) and the pad is at the centre.
    let tilted = GimbalAngles {
        phi_g_deg: 0.0,
        theta_g_deg: 45.0,
    };
    let before = Frame {
        gimbal: tilted,
        ..frame_with(&pad, at([cx + 500.0, cy], 150.0, 0.0))
    };
    let pan = offset_angles(&model, before.zoom, cx + 500.0, cy).phi_u_deg;
    let after = Frame {
        gimbal: GimbalAngles {
            phi_g_deg: pan,
            ..tilted
        },
        ..frame_with(&pad, at([cx, cy], 150.0, 0.0))
    };
    let mut with_rig = Tracker::new(
        &pad,
        &settings(2.0),
        TrackerSettings::default(),
        Some(rig.clone()),
    )
    .expect("t");
    let mut without =
        Tracker::new(&pad, &settings(2.0), TrackerSettings::default(), None).expect("t");
    for t in [&mut with_rig, &mut without] {
        assert!(t.detect(&before).expect("before").pad.is_some());
        assert!(t.detect(&after).expect("after").pad.is_some());
    }
    // The model moved the region onto the pad; without it the region stayed where the pad
    // was and came up empty.
    let Some(Searched::Roi { roi, .. }) = with_rig.last_searched() else {
        panic!("not tracked: {:?}", with_rig.last_searched());
    };
    let roi_cx = f64::from(roi.x) + f64::from(roi.width) / 2.0;
    assert!((roi_cx - cx).abs() < 10.0, "{roi:?}");
    assert_eq!(
        without.last_searched(),
        Some(Searched::FullFrame {
            after_empty_roi: true
        })
    );
}
