//! Rendering against geometry: the pad centre renders where `alight_core::geometry` says the
//! true offset angles land, on every sensor and at several gimbal angles.

use alight_core::geometry::pixel_of_offset;
use alight_core::{GimbalAngles, Sensor};
mod common;

use alight_sim::optics::{Intrinsics, RawTruth};
use alight_sim::pose::CameraPose;
use alight_sim::render::{PadView, Renderer, Scene};
use alight_sim::world::PadPose;
use alight_sim::{Conditions, Hardware, PadIr};
use nalgebra::Vector3;
use opencv::core::{Mat, Scalar, CV_8UC1};
use opencv::prelude::*;

/// White texture with a centred black disk of radius `frac` of the side: its centroid is the
/// pad centre by symmetry.
fn dot_texture(frac: f64) -> alight_sim::PadTextureFn {
    Box::new(move |side: u32| {
        let n = side as usize;
        let mut m =
            Mat::new_rows_cols_with_default(side as i32, side as i32, CV_8UC1, Scalar::all(255.0))
                .map_err(|e| e.to_string())?;
        let data = m.data_bytes_mut().map_err(|e| e.to_string())?;
        let c = (n as f64 - 1.0) / 2.0;
        let r = frac * n as f64;
        for j in 0..n {
            for i in 0..n {
                if (i as f64 - c).hypot(j as f64 - c) <= r {
                    data[j * n + i] = 0;
                }
            }
        }
        Ok(m)
    })
}

/// Weighted centroid of the marker within `half` px of `(u, v)`.
fn marker_centroid(frame: &Mat, u: f64, v: f64, half: i32, ir: bool) -> (f64, f64) {
    let (w, h) = (frame.cols(), frame.rows());
    let data = frame.data_bytes().unwrap();
    let (mut sw, mut su, mut sv) = (0.0, 0.0, 0.0);
    for y in (v.round() as i32 - half).max(0)..(v.round() as i32 + half).min(h) {
        for x in (u.round() as i32 - half).max(0)..(u.round() as i32 + half).min(w) {
            let g = f64::from(data[(y * w + x) as usize]);
            // Visible: the dot is dark on the white pad (225). IR heated: hot on ambient (105).
            let wgt = if ir {
                (g - 105.0).max(0.0)
            } else {
                (225.0 - g).max(0.0)
            };
            sw += wgt;
            su += wgt * f64::from(x);
            sv += wgt * f64::from(y);
        }
    }
    assert!(sw > 0.0, "no marker near ({u}, {v})");
    (su / sw, sv / sw)
}

#[test]
fn pad_centre_renders_at_the_geometric_pixel_on_every_sensor() {
    let hw = Hardware::h20t();
    let mut renderer = Renderer::new(dot_texture(0.02), 1).unwrap();
    let mut frame = Mat::default();
    // (sensor, zoom, gimbal phi_g, theta_g, heading, drone position, pad offset from the
    // look point).
    let cases = [
        (Sensor::Wide, 1.0, 0.0, 0.0, 0.0, 12.0),
        (Sensor::Wide, 1.0, 35.0, 30.0, 80.0, 20.0),
        (Sensor::Zoom, 2.0, -20.0, 45.0, 200.0, 30.0),
        (Sensor::Zoom, 6.5, 10.0, 60.0, -45.0, 25.0),
        (Sensor::Zoom, 23.0, 0.0, 75.0, 10.0, 15.0),
        (Sensor::Ir, 1.0, 0.0, 0.0, 33.0, 10.0),
        (Sensor::Ir, 1.0, -60.0, 50.0, 120.0, 12.0),
    ];
    for (sensor, zoom, phi_g, theta_g, heading, altitude) in cases {
        let model = hw.rig.sensor(sensor);
        let gimbal = GimbalAngles {
            phi_g_deg: phi_g,
            theta_g_deg: theta_g,
        };
        let pose = CameraPose::new(Vector3::new(5.0, -3.0, -altitude), heading, gimbal);
        // Put the pad a little off the optical axis, on the ground plane.
        let axis = pose.rotation.column(2).into_owned();
        let right = pose.rotation.column(0).into_owned();
        let t = altitude / axis.z;
        let hit = pose.position_ned + axis * t + right * (0.04 * t / zoom);
        let range = t;
        // Pad about 150 px across on screen.
        let (fx, ..) = model.intrinsics_px(zoom);
        let side_m = 150.0 * range / fx;
        let pad = PadPose {
            north_m: hit.x,
            east_m: hit.y,
            height_m: 0.0,
            yaw_deg: 17.0,
            side_m,
            slope_ne: [0.0, 0.0],
        };
        let scene = Scene {
            pose,
            camera: Intrinsics::of_model(model, zoom),
            ground_height_m: 0.0,
            pad: PadView {
                pose: pad,
                ir: PadIr::Heated,
                visible: true,
            },
            heat: None,
            max_range_m: 2000.0,
            blur_sigma_px: 0.0,
            noise_sigma: 0.0,
        };
        renderer.render(&scene, &mut frame).unwrap();
        assert_eq!(
            (frame.cols() as u32, frame.rows() as u32),
            (model.width_px, model.height_px)
        );
        let offset = pose.offset_of(&Vector3::new(hit.x, hit.y, 0.0)).unwrap();
        let (u, v) = pixel_of_offset(model, zoom, offset);
        let (cu, cv) = marker_centroid(&frame, u, v, 12, sensor == Sensor::Ir);
        let err = (cu - u).hypot(cv - v);
        assert!(
            err < 0.5,
            "{sensor} Z={zoom} gimbal=({phi_g},{theta_g}) heading={heading}: expected ({u:.2},{v:.2}) got ({cu:.2},{cv:.2}), {err:.2} px"
        );
    }
}

#[test]
fn horizon_view_shows_sky_above_and_ground_below() {
    let hw = Hardware::h20t();
    let mut renderer = Renderer::new(dot_texture(0.02), 1).unwrap();
    let mut frame = Mat::default();
    let model = &hw.rig.wide;
    // Camera level with the horizon: the upper half is sky (flat 205), the lower ground.
    let pose = CameraPose::new(
        Vector3::new(0.0, 0.0, -30.0),
        0.0,
        GimbalAngles {
            phi_g_deg: 0.0,
            theta_g_deg: 90.0,
        },
    );
    let scene = Scene {
        pose,
        camera: Intrinsics::of_model(model, 1.0),
        ground_height_m: 0.0,
        pad: PadView {
            pose: PadPose {
                north_m: -50.0,
                east_m: 0.0,
                height_m: 0.0,
                yaw_deg: 0.0,
                side_m: 1.0,
                slope_ne: [0.0, 0.0],
            },
            ir: PadIr::None,
            visible: true,
        },
        heat: None,
        max_range_m: 2000.0,
        blur_sigma_px: 0.0,
        noise_sigma: 0.0,
    };
    renderer.render(&scene, &mut frame).unwrap();
    let data = frame.data_bytes().unwrap();
    let row = |v: usize| &data[v * 1920..(v + 1) * 1920];
    assert!(row(100).iter().all(|&g| g == 205), "sky above the horizon");
    let low = row(1000);
    let distinct = low.iter().collect::<std::collections::BTreeSet<_>>().len();
    assert!(
        distinct > 5,
        "textured ground below: {distinct} gray levels"
    );
    // Straight up: all sky.
    let up = Scene {
        pose: CameraPose::new(
            Vector3::new(0.0, 0.0, -30.0),
            0.0,
            GimbalAngles {
                phi_g_deg: 0.0,
                theta_g_deg: 150.0,
            },
        ),
        ..scene
    };
    renderer.render(&up, &mut frame).unwrap();
    assert!(frame.data_bytes().unwrap().iter().all(|&g| g == 205));
}

#[test]
fn blur_and_noise_degrade_frames_as_configured() {
    let hw = Hardware::h20t();
    let model = &hw.rig.ir;
    let pose = CameraPose::new(Vector3::new(0.0, 0.0, -10.0), 0.0, GimbalAngles::DOWN);
    let scene = Scene {
        pose,
        camera: Intrinsics::of_model(model, 1.0),
        ground_height_m: 0.0,
        pad: PadView {
            pose: PadPose {
                north_m: 0.0,
                east_m: 0.0,
                height_m: 0.0,
                yaw_deg: 0.0,
                side_m: 2.0,
                slope_ne: [0.0, 0.0],
            },
            ir: PadIr::Heated,
            visible: true,
        },
        heat: None,
        max_range_m: 2000.0,
        blur_sigma_px: 0.0,
        noise_sigma: 0.0,
    };
    let render = |scene: &Scene, seed: u64| {
        let mut renderer = Renderer::new(dot_texture(0.2), seed).unwrap();
        let mut frame = Mat::default();
        renderer.render(scene, &mut frame).unwrap();
        frame.data_bytes().unwrap().to_vec()
    };
    let clean = render(&scene, 1);
    let noisy = render(
        &Scene {
            noise_sigma: 8.0,
            ..scene
        },
        1,
    );
    let diffs: Vec<f64> = clean
        .iter()
        .zip(&noisy)
        .map(|(&a, &b)| f64::from(b) - f64::from(a))
        .collect();
    let n = diffs.len() as f64;
    let mean = diffs.iter().sum::<f64>() / n;
    let sd = (diffs.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(
        mean.abs() < 0.5 && (sd - 8.0).abs() < 0.8,
        "mean {mean} sd {sd}"
    );
    assert_eq!(
        noisy,
        render(
            &Scene {
                noise_sigma: 8.0,
                ..scene
            },
            1
        ),
        "seeded noise"
    );
    // Blur smooths the hot disk's edge: fewer distinct steps, same mean brightness.
    let blurred = render(
        &Scene {
            blur_sigma_px: 3.0,
            ..scene
        },
        1,
    );
    let grad = |f: &[u8]| {
        f.windows(2)
            .map(|w| (i32::from(w[1]) - i32::from(w[0])).abs())
            .max()
            .unwrap_or(0)
    };
    assert!(
        grad(&blurred) < grad(&clean) / 2,
        "{} {}",
        grad(&blurred),
        grad(&clean)
    );
    let mean_of = |f: &[u8]| f.iter().map(|&v| f64::from(v)).sum::<f64>() / f.len() as f64;
    assert!((mean_of(&blurred) - mean_of(&clean)).abs() < 1.0);
}

/// The realistic conditions' true camera on the H20T.
fn realistic_camera(hw: &Hardware) -> alight_sim::optics::TrueCamera {
    RawTruth::default()
        .validate_in(std::path::Path::new("t.toml"), Conditions::Realistic)
        .unwrap()
        .resolve(&hw.rig)
        .unwrap()
}

#[test]
fn distorted_lens_renders_points_where_opencv_projects_them() {
    let hw = Hardware::h20t();
    let truth = realistic_camera(&hw);
    let mut renderer = Renderer::new(dot_texture(0.02), 1).unwrap();
    let mut frame = Mat::default();
    let altitude = 12.0;
    let pose = CameraPose::new(Vector3::new(2.0, 1.0, -altitude), 30.0, GimbalAngles::DOWN);
    // (sensor, target pixel): the centre, the corners (where the barrel is strongest) and an
    // edge.
    let cases = [
        (Sensor::Wide, 960.0, 540.0),
        (Sensor::Wide, 60.0, 50.0),
        (Sensor::Wide, 1860.0, 1030.0),
        (Sensor::Wide, 1500.0, 1040.0),
        (Sensor::Ir, 30.0, 25.0),
        (Sensor::Ir, 610.0, 490.0),
    ];
    for (sensor, u0, v0) in cases {
        let camera = truth.sensor(sensor).at(1.0);
        assert!(camera.is_distorted());
        // The ground point seen at (u0, v0), computed from the lens's own inverse.
        let (x, y) = camera.ray(u0, v0);
        let d = pose.rotation * Vector3::new(x, y, 1.0);
        let hit = pose.position_ned + d * (altitude / d.z);
        let side_m = 60.0 * altitude / camera.fx_px;
        let scene = Scene {
            pose,
            camera,
            ground_height_m: 0.0,
            pad: PadView {
                pose: PadPose {
                    north_m: hit.x,
                    east_m: hit.y,
                    height_m: 0.0,
                    yaw_deg: 10.0,
                    side_m,
                    slope_ne: [0.0, 0.0],
                },
                ir: PadIr::Heated,
                visible: true,
            },
            heat: None,
            max_range_m: 2000.0,
            blur_sigma_px: 0.0,
            noise_sigma: 0.0,
        };
        renderer.render(&scene, &mut frame).unwrap();
        let [[u, v]] =
            common::opencv_project(&pose, &camera, &[Vector3::new(hit.x, hit.y, 0.0)])[..]
        else {
            unreachable!()
        };
        assert!(
            (u - u0).hypot(v - v0) < 1e-6,
            "lens inverse {u0},{v0} vs OpenCV {u},{v}"
        );
        let (cu, cv) = marker_centroid(&frame, u, v, 6, sensor == Sensor::Ir);
        let err = (cu - u).hypot(cv - v);
        // The pinhole alight's model would place the same point at:
        let nominal = Intrinsics::of_model(hw.rig.sensor(sensor), 1.0);
        let (nu, nv) = nominal
            .project(&pose.to_camera(&Vector3::new(hit.x, hit.y, 0.0)))
            .unwrap();
        assert!(
            err < 0.5,
            "{sensor} at ({u0}, {v0}): OpenCV ({u:.2}, {v:.2}), rendered ({cu:.2}, {cv:.2}), {err:.2} px (nominal pinhole {nu:.1}, {nv:.1})"
        );
    }
}

#[test]
fn a_distorted_frame_covers_its_corners_and_repeats_with_the_seed() {
    let hw = Hardware::h20t();
    let camera = realistic_camera(&hw).wide.at(1.0);
    let pose = CameraPose::new(Vector3::new(0.0, 0.0, -20.0), 0.0, GimbalAngles::DOWN);
    let scene = Scene {
        pose,
        camera,
        ground_height_m: 0.0,
        pad: PadView {
            pose: PadPose {
                north_m: 3.0,
                east_m: 1.0,
                height_m: 0.0,
                yaw_deg: 0.0,
                side_m: 1.0,
                slope_ne: [0.0, 0.0],
            },
            ir: PadIr::None,
            visible: true,
        },
        heat: None,
        max_range_m: 2000.0,
        blur_sigma_px: 0.0,
        noise_sigma: 4.0,
    };
    let render = |seed, noise_sigma| {
        let mut renderer = Renderer::new(dot_texture(0.2), seed).unwrap();
        let mut frame = Mat::default();
        let scene = Scene {
            noise_sigma,
            ..scene
        };
        renderer.render(&scene, &mut frame).unwrap();
        renderer.render(&scene, &mut frame).unwrap();
        frame.data_bytes().unwrap().to_vec()
    };
    let a = render(5, 4.0);
    assert_eq!(a, render(5, 4.0), "same seed, same frames");
    assert_ne!(a, render(6, 4.0), "the noise follows the seed");
    // The ground texture reaches the corners: no flat border left by the remap (a replicated
    // canvas edge would make the corner rows constant).
    let clean = render(5, 0.0);
    for row in [0usize, 1079] {
        let r = &clean[row * 1920..row * 1920 + 40];
        let distinct = r.iter().collect::<std::collections::BTreeSet<_>>().len();
        assert!(distinct > 3, "row {row}: {distinct} levels");
    }
}
