//! The simulator through the `Vehicle` trait, with the shipped pads and the real detector.

mod common;

use alight_core::geometry::{direction_deg, offset_angles};
use alight_core::{DetectorSettings, GimbalCommand, PadLayout, Sensor, Velocity, ZoomAction};
use alight_sim::{Hardware, Scenario, Sim};
use alight_vehicle::{FlightStatus, Vehicle, VehicleError, VehicleEvent};
use alight_vision::Detector;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn pads() -> BTreeMap<String, PadLayout> {
    let dir = repo().join("config/pads");
    alight_config::pad::load_pads_dir(&dir, &dir, "pads_dir").unwrap()
}

const DT: Duration = Duration::from_millis(50);

/// A scenario text with the given start and pad.
fn scenario(extra: &str, start: &str, pad: &str, camera: &str) -> Scenario {
    let text = format!(
        "name = \"t\"\nseed = 3\ntime_limit_s = 120\n{extra}\n[start]\n{start}\n[pad]\n{pad}\n[camera]\n{camera}\n"
    );
    Scenario::parse(&text, Path::new("test.toml")).unwrap()
}

fn sim(s: &Scenario) -> Sim {
    let layout = pads()[&s.pad.id].clone();
    Sim::new(s, Hardware::h20t(), layout).unwrap()
}

/// The next frame, advancing time until one is due, reading telemetry as a loop does (a
/// realistic live view stamps frames with the newest telemetry and has none without it).
fn next_frame(sim: &mut Sim) -> alight_vehicle::Frame {
    for _ in 0..200 {
        let _ = sim.telemetry();
        if let Some(f) = sim.latest_frame() {
            return f;
        }
        sim.advance(Duration::from_millis(10));
    }
    panic!("no frame in 2 s: {:?}", sim.take_render_error());
}

/// Detect the pad in a fresh frame; returns the measured (phi, theta) and the truth.
fn measure(sim: &mut Sim) -> Option<((f64, f64), (f64, f64))> {
    let frame = next_frame(sim);
    let mut det = Detector::new(sim.layout(), &DetectorSettings::default()).unwrap();
    let found = det.detect(&frame).unwrap();
    let pad = found.pad?;
    let model = sim.hardware().rig.sensor(frame.sensor).clone();
    let o = offset_angles(&model, frame.zoom, pad.center_px[0], pad.center_px[1]);
    let measured = direction_deg(frame.gimbal, o);
    let t = sim.truth();
    Some((measured, (t.phi_deg, t.theta_deg)))
}

/// Angle between two directions given as (phi, theta), degrees.
fn ray_separation_deg(a: (f64, f64), b: (f64, f64)) -> f64 {
    let v = |(phi, theta): (f64, f64)| {
        let (sp, cp) = phi.to_radians().sin_cos();
        let (st, ct) = theta.to_radians().sin_cos();
        [st * cp, st * sp, ct]
    };
    let (x, y) = (v(a), v(b));
    let dot: f64 = x.iter().zip(&y).map(|(p, q)| p * q).sum();
    dot.clamp(-1.0, 1.0).acos().to_degrees()
}

fn angle_diff(a: f64, b: f64) -> f64 {
    alight_core::angle::wrap_deg(a - b).abs()
}

#[test]
fn rendered_pads_are_detected_and_their_direction_matches_truth() {
    // (pad, ir look, sensor, zoom, distance, altitude, DJI pitch toward the pad)
    let cases = [
        ("visual", "none", "zoom", 2.0, 20.0, 10.0f64),
        ("visual", "none", "zoom", 8.0, 60.0, 40.0),
        ("visual", "none", "wide", 1.0, 3.0, 6.0),
        // Mip levels: about 60 px and about 850 px across on screen.
        ("visual", "none", "zoom", 2.0, 45.0, 30.0),
        ("visual", "none", "wide", 1.0, 0.05, 1.2),
        ("active-ir", "heated", "ir", 1.0, 15.0, 15.0),
        ("passive-ir", "passive", "ir", 1.0, 8.0, 12.0),
    ];
    for (pad, ir, sensor, zoom, dist, alt) in cases {
        let pitch = -(90.0 - (dist / alt).atan().to_degrees());
        let s = scenario(
            "",
            &format!(
                "distance_m = {dist}\naltitude_m = {alt}\nbearing_deg = 30\nheading_deg = 20\ngimbal_pitch_deg = {pitch}\ngimbal_yaw_deg = 8"
            ),
            &format!("id = \"{pad}\"\nside_m = 1.0\nyaw_deg = 40\nir = \"{ir}\""),
            &format!("sensor = \"{sensor}\"\nzoom = {zoom}"),
        );
        let mut sim = sim(&s);
        let ((phi, theta), (true_phi, true_theta)) =
            measure(&mut sim).unwrap_or_else(|| panic!("{pad} on {sensor} Z={zoom}: not detected"));
        // Near nadir pan is ill-conditioned (SPEC §5): compare it away from nadir, and the
        // angle between the two rays everywhere.
        let separation = ray_separation_deg((phi, theta), (true_phi, true_theta));
        assert!(
            separation < 0.2
                && (theta - true_theta).abs() < 0.2
                && (true_theta < 10.0 || angle_diff(phi, true_phi) < 0.2),
            "{pad} {sensor}: measured ({phi:.3}, {theta:.3}) truth ({true_phi:.3}, {true_theta:.3})"
        );
    }
}

#[test]
fn true_pad_corners_match_the_detected_corners() {
    // (sensor, zoom, distance, altitude): the pad from about 60 px to about 400 px across.
    for (sensor, zoom, dist, alt) in [
        ("zoom", 2.0, 45.0, 30.0f64),
        ("zoom", 6.0, 40.0, 25.0),
        ("wide", 1.0, 2.0, 3.0),
    ] {
        let pitch = -(90.0 - (dist / alt).atan().to_degrees());
        let s = scenario(
            "",
            &format!(
                "distance_m = {dist}\naltitude_m = {alt}\nbearing_deg = 30\nheading_deg = 20\ngimbal_pitch_deg = {pitch}\ngimbal_yaw_deg = 8"
            ),
            "id = \"visual\"\nside_m = 1.0\nyaw_deg = 40",
            &format!("sensor = \"{sensor}\"\nzoom = {zoom}"),
        );
        let mut sim = sim(&s);
        let frame = next_frame(&mut sim);
        let truth = sim.pad_corners_px().expect("pad in view");
        // Full resolution with refined edges: the detector's most accurate corners.
        let settings = DetectorSettings {
            quad_decimate: 1.0,
            refine_edges: true,
            ..DetectorSettings::default()
        };
        let mut det = Detector::new(sim.layout(), &settings).unwrap();
        let pad = det.detect(&frame).unwrap().pad.expect("detected");
        for c in pad.corners_px {
            let e = truth
                .iter()
                .map(|t| (c[0] - t[0]).hypot(c[1] - t[1]))
                .fold(f64::INFINITY, f64::min);
            assert!(
                e < 1.0,
                "{sensor} Z={zoom}: corner {c:?} is {e:.2} px from truth {truth:?}"
            );
        }
    }
}

#[test]
fn decoys_are_copies_of_the_pad_drawn_where_the_scenario_lays_them() {
    // Straight down from 8 m on the wide sensor: the pad, and a copy 2.5 m east of it turned
    // 30 deg. The outer tag is read twice: once at the true pad, once 2.5 m east.
    let s = scenario(
        "[[decoys]]\nnorth_m = 0.0\neast_m = 2.5\nyaw_deg = 70.0",
        "distance_m = 0\naltitude_m = 8\nbearing_deg = 0\nheading_deg = 0\ngimbal_pitch_deg = -90",
        "id = \"visual\"\nside_m = 1.0\nyaw_deg = 40",
        "sensor = \"wide\"",
    );
    assert_eq!(s.decoys.len(), 1);
    assert_eq!((s.decoys[0].side_m, s.decoys[0].yaw_deg), (1.0, 70.0));
    let mut sim = sim(&s);
    let frame = next_frame(&mut sim);
    let truth = sim.pad_corners_px().expect("pad in view");
    let centre = [0, 1].map(|k| truth.iter().map(|c| c[k]).sum::<f64>() / 4.0);
    let side_px = (truth[0][0] - truth[1][0]).hypot(truth[0][1] - truth[1][1]);
    let mut det = Detector::new(sim.layout(), &DetectorSettings::default()).unwrap();
    let found = det.detect_near(&frame, Some(centre)).unwrap();
    let pad = found.pad.expect("the pad");
    assert!(
        (pad.center_px[0] - centre[0]).hypot(pad.center_px[1] - centre[1]) < 2.0,
        "{:?} vs {centre:?}",
        pad.center_px
    );
    let outer: Vec<_> = found.foreign.iter().filter(|t| t.id == 0).collect();
    assert_eq!(
        outer.len(),
        1,
        "one copy of the outer tag besides the pad's"
    );
    // 2.5 m east, 2.5 pad sides away (the camera looks down with heading north: east is
    // right in the image).
    let apart = [
        outer[0].center_px[0] - centre[0],
        outer[0].center_px[1] - centre[1],
    ];
    assert!(
        (apart[0] / side_px - 2.5).abs() < 0.1 && (apart[1] / side_px).abs() < 0.1,
        "{apart:?} with the pad {side_px:.0} px across"
    );
    // Without a preference the larger copy (either: they are as large) is taken, and the
    // other is foreign: never mixed.
    let either = det.detect(&frame).unwrap();
    assert_eq!(
        either.pad.expect("a copy").tags.len(),
        pad.tags.len(),
        "one copy's tags"
    );
}

#[test]
fn decoys_must_not_overlap_the_pad_or_each_other() {
    let text = |decoys: &str| {
        format!(
            "name = \"t\"\ntime_limit_s = 10\n{decoys}\n[start]\ndistance_m = 5\naltitude_m = 5\nbearing_deg = 0\nheading_deg = 0\n[pad]\nid = \"visual\"\nside_m = 1.0\n[camera]\nsensor = \"wide\"\n"
        )
    };
    let err = |decoys: &str| {
        Scenario::parse(&text(decoys), Path::new("d.toml"))
            .expect_err("rejected")
            .to_string()
    };
    let e = err("[[decoys]]\nnorth_m = 0.5\neast_m = 0.0");
    assert!(
        e.contains("d.toml") && e.contains("decoys[0].north_m") && e.contains("overlaps the pad"),
        "{e}"
    );
    let e = err("[[decoys]]\nnorth_m = 5.0\neast_m = 0.0\n[[decoys]]\nnorth_m = 5.5\neast_m = 0.2");
    assert!(
        e.contains("decoys[1]") && e.contains("overlaps decoys[0]"),
        "{e}"
    );
    let e = err("[[decoys]]\nnorth_m = 5.0\neast_m = 0.0\nside_m = 0.0");
    assert!(e.contains("decoys[0].side_m"), "{e}");
    let e = err("[[decoys]]\nnorth_m = 5.0\neast_m = 0.0\ncolour = 3");
    assert!(e.contains("colour"), "{e}");
}

/// The pad's corners in the world (NED m), computed here from the truth record.
fn pad_corners_ned(t: &alight_sim::Truth, side_m: f64) -> Vec<nalgebra::Vector3<f64>> {
    let (s, c) = t.pad_yaw_deg.to_radians().sin_cos();
    let h = side_m / 2.0;
    [(1.0, -1.0), (1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0)]
        .iter()
        .map(|&(a, b)| {
            // a along the pad's heading, b to its right.
            nalgebra::Vector3::new(
                t.pad_north_m + h * (a * c - b * s),
                t.pad_east_m + h * (a * s + b * c),
                -t.pad_height_m,
            )
        })
        .collect()
}

fn nearest(c: [f64; 2], set: &[[f64; 2]]) -> f64 {
    set.iter()
        .map(|t| (c[0] - t[0]).hypot(c[1] - t[1]))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn detected_corners_follow_the_true_camera_not_alights_model() {
    // Realistic conditions: the world's lens is not alight's (focal length, principal point,
    // barrel distortion on wide and IR). (sensor, zoom, distance, altitude, gimbal pitch
    // offset from the pad so it sits off the axis, pad id, ir look). The wide pads stay some
    // 100 px inside the frame: nearer its edge the barrel bends the tag's edges enough that the
    // detector's straight-edge fit is off by about 1 px (the rendering itself is checked there
    // against OpenCV to 0.5 px in tests/render.rs).
    let cases = [
        ("wide", 1.0, 4.0f64, 8.0f64, 8.0f64, "visual", "none"),
        ("wide", 1.0, 3.0, 8.0, -9.0, "visual", "none"),
        ("zoom", 2.0, 45.0, 30.0, 2.0, "visual", "none"),
        ("zoom", 6.0, 40.0, 25.0, -0.8, "visual", "none"),
        ("ir", 1.0, 6.0, 9.0, 8.0, "active-ir", "heated"),
    ];
    for (sensor, zoom, dist, alt, off, pad_id, ir) in cases {
        let pitch = -(90.0 - (dist / alt).atan().to_degrees()) + off;
        // The lens alone: without the codec, whose effect on the corners has its own test
        // (tests/liveview.rs), and without the flight controller's wander (the truth read after
        // the frame would have moved since its capture).
        let s = scenario(
            "conditions = \"realistic\"\n[liveview]\nh264 = false\n[landing]\ndrift_speed_mps = 0.0",
            &format!(
                "distance_m = {dist}\naltitude_m = {alt}\nbearing_deg = 30\nheading_deg = 20\ngimbal_pitch_deg = {pitch}\ngimbal_yaw_deg = 8"
            ),
            &format!("id = \"{pad_id}\"\nside_m = 1.0\nyaw_deg = 40\nir = \"{ir}\""),
            &format!("sensor = \"{sensor}\"\nzoom = {zoom}"),
        );
        let mut sim = sim(&s);
        let frame = next_frame(&mut sim);
        let t = sim.truth();
        let pose = alight_sim::pose::CameraPose::new(
            nalgebra::Vector3::from(t.position_ned_m),
            t.heading_deg,
            t.gimbal,
        );
        let camera = sim.true_camera().sensor(frame.sensor).at(frame.zoom);
        let corners = pad_corners_ned(&t, 1.0);
        let truth = common::opencv_project(&pose, &camera, &corners);
        let nominal = alight_sim::optics::Intrinsics::of_model(
            sim.hardware().rig.sensor(frame.sensor),
            frame.zoom,
        );
        let believed = common::opencv_project(&pose, &nominal, &corners);
        // The simulator's own record agrees with OpenCV.
        for c in sim.pad_corners_px().expect("pad in view") {
            assert!(nearest(c, &truth) < 1e-6, "{sensor}: {c:?} vs {truth:?}");
        }
        let settings = DetectorSettings {
            quad_decimate: 1.0,
            refine_edges: true,
            ..DetectorSettings::default()
        };
        let mut det = Detector::new(sim.layout(), &settings).unwrap();
        let pad = det
            .detect(&frame)
            .unwrap()
            .pad
            .unwrap_or_else(|| panic!("{sensor} Z={zoom}: not detected"));
        let mut shift: f64 = 0.0;
        for c in pad.corners_px {
            let e = nearest(c, &truth);
            assert!(
                e < 1.0,
                "{sensor} Z={zoom}: corner {c:?} is {e:.2} px from the true projection {truth:?}"
            );
            shift = shift.max(nearest(c, &believed));
        }
        // alight's model would put the pad elsewhere: the difference shows.
        assert!(
            shift > 3.0,
            "{sensor} Z={zoom}: alight's model is only {shift:.2} px off"
        );
    }
}

#[test]
fn ideal_conditions_render_through_alights_pinhole() {
    // Ideal: the world's camera is alight's model, so the true corners are the pinhole
    // projection through alight's intrinsics, and the frame is the same for the same seed.
    let s = scenario(
        "",
        "distance_m = 20\naltitude_m = 10\nbearing_deg = 30\nheading_deg = 20\ngimbal_pitch_deg = -26.57",
        "id = \"visual\"\nside_m = 1.0\nyaw_deg = 40",
        "sensor = \"zoom\"\nzoom = 2.0",
    );
    let mut a = sim(&s);
    let fa = next_frame(&mut a);
    let t = a.truth();
    let pose = alight_sim::pose::CameraPose::new(
        nalgebra::Vector3::from(t.position_ned_m),
        t.heading_deg,
        t.gimbal,
    );
    let model = a.hardware().rig.sensor(fa.sensor).clone();
    let (fx, fy, cx, cy) = model.intrinsics_px(fa.zoom);
    assert_eq!(fx, fy, "square pixels");
    let corners = a.pad_corners_px().unwrap();
    for (c, p) in corners.iter().zip(pad_corners_ned(&t, 1.0)) {
        let q = pose.to_camera(&p);
        let pin = [cx + fx * q.x / q.z, cy + fy * q.y / q.z];
        assert!(nearest(pin, &corners) < 1e-9, "{c:?} {pin:?}");
    }
    let mut b = sim(&s);
    assert_eq!(fa.data, next_frame(&mut b).data, "same seed, same frame");
}

#[test]
fn passive_pad_is_hidden_by_the_drones_heat_when_low_and_centred() {
    let run = |alt: f64, heat: &str| {
        let s = scenario(
            heat,
            &format!("distance_m = 0.0\naltitude_m = {alt}\nbearing_deg = 0\nheading_deg = 0"),
            "id = \"passive-ir\"\nside_m = 1.0\nir = \"passive\"",
            "sensor = \"ir\"",
        );
        let mut sim = sim(&s);
        measure(&mut sim).is_some()
    };
    assert!(
        !run(4.0, ""),
        "low and centred: the reflection hides the tag"
    );
    assert!(
        run(4.0, "[drone]\nheat_radius_m = 0.0"),
        "a cold drone does not"
    );
    // The same pad seen from the side at the same height is read.
    let s = scenario(
        "",
        "distance_m = 2.0\naltitude_m = 4.0\nbearing_deg = 0\nheading_deg = 0\ngimbal_pitch_deg = -63.4",
        "id = \"passive-ir\"\nside_m = 1.0\nir = \"passive\"",
        "sensor = \"ir\"",
    );
    assert!(
        measure(&mut sim(&s)).is_some(),
        "off to the side: no reflection on the pad"
    );
}

#[test]
fn printed_pad_is_invisible_in_ir() {
    let s = scenario(
        "",
        "distance_m = 0.0\naltitude_m = 8.0\nbearing_deg = 0\nheading_deg = 0",
        "id = \"visual\"\nside_m = 1.0",
        "sensor = \"ir\"",
    );
    assert!(measure(&mut sim(&s)).is_none());
}

fn basic() -> Scenario {
    scenario(
        "[wind]\nmean_mps = 3\ndirection_deg = 90\ngust_max_mps = 2",
        "distance_m = 12.0\naltitude_m = 10.0\nbearing_deg = 0\nheading_deg = 0\ngimbal_pitch_deg = -40",
        "id = \"visual\"\nside_m = 1.0",
        "sensor = \"zoom\"",
    )
}

#[test]
fn same_seed_gives_identical_frames_and_trajectories() {
    let fly = |seed: u64| {
        let mut sim = sim(&basic().with_seed(seed));
        sim.obtain_authority().unwrap();
        let mut frames = Vec::new();
        for i in 0..60 {
            sim.send_velocity(Velocity {
                forward_mps: 1.0,
                right_mps: 0.2,
                up_mps: -0.1,
                yaw_rate_dps: 2.0,
            })
            .unwrap();
            if i % 20 == 0 {
                sim.gimbal(GimbalCommand::Speed {
                    pan_dps: 3.0,
                    tilt_dps: -2.0,
                })
                .unwrap();
            }
            sim.advance(DT);
            if let Some(f) = sim.latest_frame() {
                if i % 15 == 0 {
                    frames.push(f.data.clone());
                }
            }
        }
        (sim.truth(), frames)
    };
    let (ta, fa) = fly(5);
    let (tb, fb) = fly(5);
    assert_eq!(ta, tb);
    assert_eq!(fa.len(), fb.len());
    assert!(fa.iter().zip(&fb).all(|(a, b)| a == b), "frames differ");
    let (tc, _) = fly(6);
    assert_ne!(
        ta.position_ned_m, tc.position_ned_m,
        "another seed, other gusts"
    );
}

#[test]
fn velocity_needs_authority_and_the_drone_hovers_without_it() {
    let s = scenario(
        "",
        "distance_m = 10.0\naltitude_m = 10.0\nbearing_deg = 0\nheading_deg = 0",
        "id = \"visual\"\nside_m = 1.0",
        "sensor = \"zoom\"",
    );
    let mut sim = sim(&s);
    assert_eq!(
        sim.send_velocity(Velocity::ZERO),
        Err(VehicleError::NoAuthority)
    );
    assert_eq!(sim.start_landing(), Err(VehicleError::NoAuthority));
    let start = sim.truth().position_ned_m;
    for _ in 0..40 {
        sim.advance(DT);
    }
    assert_eq!(
        sim.truth().position_ned_m,
        start,
        "no wind, no authority: hovering"
    );
    sim.obtain_authority().unwrap();
    let fwd = Velocity {
        forward_mps: 2.0,
        ..Velocity::ZERO
    };
    for _ in 0..40 {
        sim.send_velocity(fwd).unwrap();
        sim.advance(DT);
    }
    let moved = sim.truth().position_ned_m[0] - start[0];
    assert!(moved > 2.5, "{moved}");
    // A command that is not refreshed expires: the drone comes to a hover.
    for _ in 0..60 {
        sim.advance(DT);
    }
    let v = sim.truth().velocity_ned_mps;
    assert!(v[0].abs() < 0.05, "{v:?}");
    sim.release_authority().unwrap();
    assert_eq!(sim.send_velocity(fwd), Err(VehicleError::NoAuthority));
}

#[test]
fn pilot_stick_override_takes_authority_away() {
    let s = scenario(
        "[[faults]]\nkind = \"stick_override\"\nfrom_s = 1.0\nto_s = 2.0\npitch = 0.5",
        "distance_m = 10.0\naltitude_m = 10.0\nbearing_deg = 0\nheading_deg = 90",
        "id = \"visual\"\nside_m = 1.0",
        "sensor = \"zoom\"",
    );
    let mut sim = sim(&s);
    sim.obtain_authority().unwrap();
    let start = sim.truth().position_ned_m;
    while sim.now() < Duration::from_millis(1500) {
        let _ = sim.send_velocity(Velocity::ZERO);
        sim.advance(DT);
    }
    assert_eq!(
        sim.poll_event(),
        Some(VehicleEvent::AuthorityLost {
            reason: "pilot stick override".into()
        })
    );
    assert!(!sim.telemetry().unwrap().authority);
    assert!(sim.telemetry().unwrap().sticks.pitch > 0.4);
    assert!(matches!(
        sim.obtain_authority(),
        Err(VehicleError::Rejected { .. })
    ));
    // The pilot flies it forward (heading 90: east).
    while sim.now() < Duration::from_secs(3) {
        sim.advance(DT);
    }
    assert!(sim.truth().position_ned_m[1] - start[1] > 2.0);
    sim.obtain_authority().unwrap();
}

#[test]
fn telemetry_dropout_fails_calls_and_reports_link_events() {
    let s = scenario(
        "[[faults]]\nkind = \"telemetry_dropout\"\nfrom_s = 1.0\nto_s = 2.0",
        "distance_m = 10.0\naltitude_m = 10.0\nbearing_deg = 0\nheading_deg = 0",
        "id = \"visual\"\nside_m = 1.0",
        "sensor = \"zoom\"",
    );
    let mut sim = sim(&s);
    assert!(sim.telemetry().is_ok());
    while sim.now() < Duration::from_millis(1100) {
        sim.advance(DT);
    }
    assert_eq!(sim.telemetry(), Err(VehicleError::LinkLost));
    assert_eq!(sim.zoom(ZoomAction::In), Err(VehicleError::LinkLost));
    assert!(sim.latest_frame().is_none());
    assert_eq!(sim.poll_event(), Some(VehicleEvent::LinkLost));
    while sim.now() < Duration::from_millis(2100) {
        sim.advance(DT);
    }
    assert_eq!(sim.poll_event(), Some(VehicleEvent::LinkRestored));
    let t = sim.telemetry().unwrap();
    assert_eq!(t.time, sim.now());
}

#[test]
fn frame_drops_gimbal_stuck_and_pad_faults_act_at_their_times() {
    let s = scenario(
        "[[faults]]\nkind = \"frame_drop\"\nfrom_s = 1.0\nto_s = 2.0\n\
         [[faults]]\nkind = \"gimbal_stuck\"\nfrom_s = 0.0\nto_s = 1.0\n\
         [[faults]]\nkind = \"pad_hidden\"\nfrom_s = 3.0\nto_s = 4.0\n\
         [[faults]]\nkind = \"pad_moved\"\nat_s = 3.5\nnorth_m = 2.0\neast_m = -1.0",
        "distance_m = 10.0\naltitude_m = 10.0\nbearing_deg = 0\nheading_deg = 0\ngimbal_pitch_deg = -45",
        "id = \"visual\"\nside_m = 1.0",
        "sensor = \"zoom\"",
    );
    let mut sim = sim(&s);
    sim.gimbal(GimbalCommand::Down).unwrap();
    let step = Duration::from_millis(10);
    let (mut before, mut during) = (0, 0);
    while sim.now() < Duration::from_secs(2) {
        if sim.now() < Duration::from_secs(1) {
            assert_eq!(sim.truth().gimbal.theta_g_deg, 45.0, "stuck");
        }
        if sim.latest_frame().is_some() {
            if sim.now() < Duration::from_secs(1) {
                before += 1;
            } else {
                during += 1;
            }
        }
        sim.advance(step);
    }
    assert!((29..=31).contains(&before), "{before}");
    assert_eq!(during, 0);
    assert!(sim.truth().gimbal.theta_g_deg < 45.0, "moving once unstuck");
    while sim.now() < Duration::from_millis(3200) {
        sim.advance(step);
    }
    let t = sim.truth();
    assert!(!t.pad_visible);
    assert_eq!((t.pad_north_m, t.pad_east_m), (10.0, 0.0));
    while sim.now() < Duration::from_millis(4000) {
        sim.advance(step);
    }
    let t = sim.truth();
    assert!(t.pad_visible);
    assert!((t.pad_north_m - 12.0).abs() < 1e-9 && (t.pad_east_m + 1.0).abs() < 1e-9);
}

#[test]
fn stream_switch_through_the_trait() {
    let mut sim = sim(&basic());
    assert_eq!(next_frame(&mut sim).sensor, Sensor::Zoom);
    sim.set_stream(Sensor::Wide).unwrap();
    let t0 = sim.now();
    let f = next_frame(&mut sim);
    assert_eq!((f.sensor, f.zoom, f.width), (Sensor::Wide, 1.0, 1920));
    assert!(
        f.captured_at - t0 >= Duration::from_millis(490),
        "{:?}",
        f.captured_at - t0
    );
    sim.set_stream(Sensor::Ir).unwrap();
    sim.advance(Duration::from_secs(1));
    let f = next_frame(&mut sim);
    assert_eq!((f.sensor, f.width, f.height), (Sensor::Ir, 640, 512));
    assert_eq!(f.data.len(), 640 * 512);
}

#[test]
fn landing_through_the_trait_touches_down_on_the_pad() {
    let s = scenario(
        "",
        "distance_m = 0.1\naltitude_m = 4.0\nbearing_deg = 0\nheading_deg = 0",
        "id = \"visual\"\nside_m = 1.0",
        "sensor = \"wide\"",
    );
    let mut sim = sim(&s);
    assert!(matches!(
        sim.confirm_landing(),
        Err(VehicleError::Rejected { .. })
    ));
    sim.obtain_authority().unwrap();
    sim.start_landing().unwrap();
    let mut confirmed = false;
    while sim.now() < Duration::from_secs(20) && !sim.truth().motors_stopped {
        sim.advance(DT);
        if let Some(VehicleEvent::LandingConfirmationNeeded) = sim.poll_event() {
            assert!(sim.truth().altitude_above_ground_m < 1.0);
            sim.confirm_landing().unwrap();
            confirmed = true;
        }
    }
    assert!(confirmed);
    assert_eq!(
        sim.telemetry().unwrap().flight_status,
        FlightStatus::Stopped
    );
    let td = sim.touchdown().unwrap();
    assert!(td.on_pad && td.error_m < 0.2, "{td:?}");
    assert!(td.vertical_speed_mps < 1.0);
}

#[test]
fn a_cancelled_landing_stops_descending_and_hovers() {
    let s = scenario(
        "",
        "distance_m = 0.1\naltitude_m = 8.0\nbearing_deg = 0\nheading_deg = 0",
        "id = \"visual\"\nside_m = 1.0",
        "sensor = \"wide\"",
    );
    let mut sim = sim(&s);
    sim.obtain_authority().unwrap();
    sim.start_landing().unwrap();
    let start = sim.truth().altitude_above_ground_m;
    while sim.now() < Duration::from_secs(3) {
        sim.advance(DT);
    }
    let descending = sim.truth().altitude_above_ground_m;
    assert!(
        descending < start - 0.5,
        "the flight controller lands: {descending}"
    );
    sim.cancel_landing().unwrap();
    // Braking settles within a second or two; from then on it holds its height.
    while sim.now() < Duration::from_secs(5) {
        sim.advance(DT);
    }
    let held = sim.truth().altitude_above_ground_m;
    while sim.now() < Duration::from_secs(10) {
        sim.advance(DT);
    }
    let later = sim.truth().altitude_above_ground_m;
    assert!((later - held).abs() < 0.05, "hovers: {held} then {later}");
    assert!(held > 1.0, "stopped well above the ground: {held}");
    assert_eq!(sim.telemetry().unwrap().flight_status, FlightStatus::InAir);
    assert!(sim.touchdown().is_none());
    assert!(
        sim.poll_event().is_none(),
        "no confirmation asked for a cancelled landing"
    );
    // On the ground there is nothing to cancel.
    sim.start_landing().unwrap();
    while sim.now() < Duration::from_secs(60) && !sim.truth().motors_stopped {
        sim.advance(DT);
        if let Some(VehicleEvent::LandingConfirmationNeeded) = sim.poll_event() {
            sim.confirm_landing().unwrap();
        }
    }
    assert!(matches!(
        sim.cancel_landing(),
        Err(VehicleError::Rejected { .. })
    ));
}

#[test]
fn rough_terrain_puts_the_pad_on_its_plateau() {
    let s = Scenario::load(&repo().join("config/scenarios/rough-terrain.toml")).unwrap();
    let sim = sim(&s);
    let t = sim.truth();
    assert_eq!(t.pad_height_m, 10.0);
    assert!((sim.ground_height(t.pad_north_m, t.pad_east_m) - 10.0).abs() < 1e-9);
    assert!((t.height_above_pad_m - 15.0).abs() < 1e-9);
    assert!((t.altitude_above_ground_m - 25.0).abs() < 1e-9, "{t:?}");
}

#[test]
fn every_preset_parses_and_builds() {
    let dir = repo().join("config/scenarios");
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|x| x == "toml") {
            let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
            let mut sim = sim(&s);
            assert!(next_frame(&mut sim).width > 0);
            names.push(s.name);
        }
    }
    names.sort();
    assert_eq!(
        names,
        [
            "active-ir-15m",
            "active-ir-15m-realistic",
            "antagonistic",
            "moving-boat-realistic",
            "moving-car-realistic",
            "moving-ir-crossing-realistic",
            "moving-stop-and-go-realistic",
            "moving-turn-realistic",
            "passive-ir-14m",
            "passive-ir-14m-realistic",
            "rough-terrain",
            "visual-168m",
            "visual-168m-realistic",
            "visual-300m",
            "visual-60m-wind9-realistic",
        ]
    );
}

#[test]
fn preset_starts_see_the_pad() {
    // Presets that start looking at the pad: the first frame already shows it.
    for name in [
        "visual-168m",
        "visual-300m",
        "active-ir-15m",
        "passive-ir-14m",
        "rough-terrain",
    ] {
        let s = Scenario::load(&repo().join(format!("config/scenarios/{name}.toml"))).unwrap();
        let mut sim = sim(&s);
        assert!(
            measure(&mut sim).is_some(),
            "{name}: pad not detected at the start"
        );
    }
}

#[test]
fn realistic_frames_repeat_with_the_seed_and_the_pad_is_still_read() {
    let make = |extra: &str| {
        scenario(
            extra,
            "distance_m = 20\naltitude_m = 10\nbearing_deg = 30\nheading_deg = 20\ngimbal_pitch_deg = -26.57",
            "id = \"visual\"\nside_m = 1.0\nyaw_deg = 40",
            "sensor = \"zoom\"\nzoom = 2.0",
        )
    };
    let realistic = make("conditions = \"realistic\"");
    let frame = next_frame(&mut sim(&realistic));
    assert_eq!(
        frame.data,
        next_frame(&mut sim(&realistic)).data,
        "same seed, same frame"
    );
    assert_ne!(
        frame.data,
        next_frame(&mut sim(&make(""))).data,
        "the realistic world is not the ideal one"
    );
    let mut det = Detector::new(&pads()["visual"], &DetectorSettings::default()).unwrap();
    assert!(det.detect(&frame).unwrap().pad.is_some());
}

/// The detected pad's centre and the truth's (the mean of their corners), pixels.
fn centres(found: &[[f64; 2]; 4], truth: &[[f64; 2]; 4]) -> ([f64; 2], [f64; 2]) {
    let mean = |c: &[[f64; 2]; 4]| {
        [
            c.iter().map(|p| p[0]).sum::<f64>() / 4.0,
            c.iter().map(|p| p[1]).sum::<f64>() / 4.0,
        ]
    };
    (mean(found), mean(truth))
}

#[test]
fn a_moving_pad_is_drawn_where_it_is_and_the_detector_finds_it_there() {
    // A 2 m pad below the hovering drone drives east at 2 m/s; the wide camera looks down.
    let s = scenario(
        "",
        "distance_m = 0.0\naltitude_m = 20.0\nbearing_deg = 0\nheading_deg = 0",
        "id = \"visual\"\nside_m = 2.0\n[pad.motion]\nkind = \"constant\"\nspeed_mps = 2.0\ncourse_deg = 90.0",
        "sensor = \"wide\"",
    );
    let mut sim = sim(&s);
    let mut det = Detector::new(sim.layout(), &DetectorSettings::default()).unwrap();
    let mut first: Option<[f64; 2]> = None;
    for _ in 0..3 {
        sim.advance(Duration::from_secs(1));
        let frame = next_frame(&mut sim);
        let pad = det.detect(&frame).unwrap().pad.expect("the pad is in view");
        let truth = sim.delivered_corners_px().expect("drawn");
        let (found, true_centre) = centres(&pad.corners_px, &truth);
        let off = (found[0] - true_centre[0]).hypot(found[1] - true_centre[1]);
        assert!(off < 1.5, "detected {found:?}, drawn at {true_centre:?}");
        first.get_or_insert(found);
        let t = sim.truth();
        let [vn, ve] = t.pad_velocity_ne_mps;
        assert!(vn.abs() < 1e-9 && (ve - 2.0).abs() < 1e-9, "{t:?}");
        assert!(
            (t.pad_east_m - 2.0 * sim.now().as_secs_f64()).abs() < 1e-6,
            "{t:?}"
        );
    }
    // Two seconds on, 4 m east of where it was: well over a hundred pixels to the right.
    let last = sim.pad_corners_px().unwrap();
    let moved = centres(&last, &last).0[0] - first.unwrap()[0];
    assert!(moved > 100.0, "{moved}");
}

#[test]
fn a_boat_deck_is_drawn_tilted_and_heaving_and_the_touchdown_is_scored_where_it_was() {
    // A deck rolling 10 deg and heaving 0.5 m at an 8 s period, 0.25 m/s ahead (north); the
    // drone 6 m above it descends straight down at 1 m/s without following it.
    let s = scenario(
        "",
        "distance_m = 0.0\naltitude_m = 6.0\nbearing_deg = 0\nheading_deg = 0",
        "id = \"visual\"\nside_m = 1.5\n[pad.motion]\nkind = \"boat\"\nspeed_mps = 0.25\ncourse_deg = 0.0\nperiod_s = 8.0\nheave_m = 0.5\nroll_deg = 10.0",
        "sensor = \"wide\"",
    );
    let mut sim = sim(&s);
    let mut det = Detector::new(sim.layout(), &DetectorSettings::default()).unwrap();
    // At 4 s the roll peaks (starboard down): the drawn pad is a trapezoid, and the detector
    // finds its corners where the tilted deck puts them.
    sim.advance(Duration::from_secs(4));
    let frame = next_frame(&mut sim);
    let pad = det.detect(&frame).unwrap().pad.expect("in view");
    let truth = sim.delivered_corners_px().unwrap();
    let (found, drawn) = centres(&pad.corners_px, &truth);
    assert!(
        (found[0] - drawn[0]).hypot(found[1] - drawn[1]) < 1.5,
        "{found:?} {drawn:?}"
    );
    let side = |c: &[[f64; 2]; 4], i: usize| {
        let (a, b) = (c[i], c[(i + 1) % 4]);
        (a[0] - b[0]).hypot(a[1] - b[1])
    };
    // The starboard (east, image right) edge lies lower, farther from the camera: shorter.
    let (left, right) = (side(&truth, 3), side(&truth, 1));
    assert!(right < left * 0.99, "left {left} right {right}");

    sim.obtain_authority().unwrap();
    let down = Velocity {
        up_mps: -1.0,
        ..Velocity::ZERO
    };
    while sim.touchdown().is_none() && sim.now() < Duration::from_secs(30) {
        sim.send_velocity(down).unwrap();
        sim.advance(DT);
    }
    let td = sim.touchdown().expect("touched the deck");
    // Scored where the pad was at contact: it had driven on since the drone left its start.
    let at_contact = td.time.as_secs_f64();
    assert!((td.pad_speed_mps - 0.25).abs() < 0.01, "{td:?}");
    assert!(td.error_m > 0.25 * 4.0, "{td:?}");
    // The deck's own rise adds to the descent, by at most the heave's peak rate.
    let peak_rise = 0.5 * std::f64::consts::TAU / 8.0;
    let rise = td.closing_speed_mps - td.vertical_speed_mps;
    assert!(rise.abs() <= peak_rise * 1.1 + 0.1, "{td:?}");
    assert_eq!(
        td.hard,
        td.closing_speed_mps > alight_sim::HARD_TOUCHDOWN_CLOSING_MPS
    );
    assert!(
        (td.relative_speed_mps - 0.25).abs() < 0.15,
        "slid across it: {td:?}"
    );
    // Later the pad has driven on with the drone on it; the touchdown stays what it was.
    let before = td;
    for _ in 0..40 {
        sim.advance(DT);
    }
    let later = sim.touchdown().unwrap();
    assert_eq!(later, before);
    let t = sim.truth();
    assert!(t.pad_north_m > 0.25 * (at_contact + 1.5), "{t:?}");
    let rode = (t.position_ned_m[0] - t.pad_north_m).abs();
    assert!(
        (rode - before.error_m).abs() < 0.3,
        "rides along: {rode} {before:?}"
    );
}
