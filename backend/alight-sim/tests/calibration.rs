//! Calibrating the world's camera from rendered views of a chessboard (`alight_sim::target`)
//! with `alight calibrate`'s library (OpenCV's calibrateCamera) recovers the world's true lens
//! within 0.5 %, and a calibrated alight reads directions across the whole frame within 0.05 deg
//! on the wide sensor and 0.1 deg on IR, where the data sheet's model is off by 6 and 0.5 deg.
//! On the zoom lens, calibrations at several factors, interpolated, follow its drift over the
//! travel where one calibration scaled by the zoom ratio does not.

use alight_core::camera::{Calibration, ZoomCalibration};
use alight_core::geometry::offset_angles;
use alight_core::TagFamily;
use alight_core::{CameraRig, Sensor};
use alight_sim::optics::{Intrinsics, RawTruth, TrueCamera};
use alight_sim::target::{target_views, TargetDrawing};
use alight_sim::Conditions;
use alight_vision::{AprilGrid, CalibrationFlags, Calibrator, Chessboard, Target};
use std::path::Path;

fn realistic() -> TrueCamera {
    let raw: RawTruth = toml::from_str("").expect("empty truth");
    raw.validate_in(Path::new("realistic.toml"), Conditions::Realistic)
        .expect("valid")
        .resolve(&CameraRig::h20t())
        .expect("resolves")
}

/// Which printed target the views show.
#[derive(Clone, Copy, PartialEq)]
enum Print {
    Chessboard,
    AprilGrid,
}

fn calibrate(
    camera: &TrueCamera,
    sensor: Sensor,
    zoom: f64,
    print: Print,
) -> (Calibration, f64, usize) {
    let (drawing, target) = match print {
        Print::Chessboard => {
            let d = TargetDrawing::chessboard(9, 6, 1.2).expect("board");
            let board = Chessboard::new(9, 6, d.cell_m()).expect("board");
            (d, Target::Chessboard(board))
        }
        Print::AprilGrid => {
            // 5 x 4 tag36h11, ids 0..20: 10 cells a tag, quads 8 cells and 2 apart.
            let d = TargetDrawing::aprilgrid(TagFamily::Tag36h11, (5, 4), 0, 1.2).expect("grid");
            let grid = AprilGrid::new(TagFamily::Tag36h11, (5, 4), 8.0 * d.cell_m(), 0.25, 0)
                .expect("grid");
            (d, Target::AprilGrid(grid))
        }
    };
    let views = target_views(camera.sensor(sensor), zoom, &drawing).expect("rendered");
    // k3 fixed on the narrow IR and zoom lenses, as FLYING.md tells a user to.
    let flags = CalibrationFlags {
        fix_k3: sensor != Sensor::Wide,
        ..CalibrationFlags::default()
    };
    let mut c = Calibrator::new(target, flags).expect("calibrator");
    for (i, v) in views.iter().enumerate() {
        c.add_image(&format!("view{i:02}"), v).expect("examined");
    }
    let r = c.solve().expect("calibrated");
    // The reported uncertainty is honest: the principal point within three of its standard
    // deviations of the truth, on a lens 10 deg across or more. (Narrower, the views lose
    // their perspective and OpenCV's estimate means nothing: at Z 12, 1.8 px off with 0.27 px
    // reported; at Z 23 it leaves the point at its start, the frame's centre.)
    let truth = camera.sensor(sensor).at(zoom);
    let across_deg = 2.0
        * (f64::from(truth.width_px) / (2.0 * truth.fx_px))
            .atan()
            .to_degrees();
    for (key, got, sd, want) in [
        ("cx", r.cx, r.std.cx, truth.cx_px),
        ("cy", r.cy, r.std.cy, truth.cy_px),
    ] {
        assert!(
            across_deg < 10.0 || (got - want).abs() < 3.0 * sd,
            "{sensor} Z {zoom} {key}: {got} +- {sd} against the world's {want}"
        );
    }
    (
        r.calibration().expect("five coefficients"),
        r.rms_px,
        r.views_used,
    )
}

/// The largest angle, deg, between alight's direction and the world's true direction of a
/// pixel, over a grid across the frame.
fn worst_direction_error_deg(model: &alight_core::SensorModel, truth: &Intrinsics) -> f64 {
    worst_direction_error_at(model, 1.0, truth)
}

/// [`worst_direction_error_deg`] at zoom factor `zoom`.
fn worst_direction_error_at(
    model: &alight_core::SensorModel,
    zoom: f64,
    truth: &Intrinsics,
) -> f64 {
    let (w, h) = (f64::from(truth.width_px), f64::from(truth.height_px));
    let mut worst: f64 = 0.0;
    for i in 0..=16 {
        for j in 0..=12 {
            let (u, v) = (w * f64::from(i) / 16.0, h * f64::from(j) / 12.0);
            let (u, v) = (u.clamp(0.5, w - 0.5), v.clamp(0.5, h - 0.5));
            let a = offset_angles(model, zoom, u, v);
            let (x, y) = truth.ray(u, v);
            let (tu, tv) = (x.atan().to_degrees(), (-y).atan().to_degrees());
            worst = worst.max((a.phi_u_deg - tu).hypot(a.theta_v_deg - tv));
        }
    }
    worst
}

/// `within_deg`: the largest direction error the calibrated model may make across the frame.
fn recovers(sensor: Sensor, print: Print, within_deg: f64) {
    let camera = realistic();
    let truth = camera.sensor(sensor).at(1.0);
    let (cal, rms, used) = calibrate(&camera, sensor, 1.0, print);
    assert!(used >= 20, "{sensor}: {used} views used");
    assert!(rms < 0.3, "{sensor}: RMS {rms} px");
    for (key, got, want) in [
        ("fx", cal.fx_px, truth.fx_px),
        ("fy", cal.fy_px, truth.fy_px),
        ("cx", cal.cx_px, truth.cx_px),
        ("cy", cal.cy_px, truth.cy_px),
    ] {
        assert!(
            (got - want).abs() < 0.005 * want,
            "{sensor} {key} {got} against the world's {want}"
        );
    }
    let mut model = CameraRig::h20t().sensor(sensor).clone();
    let nominal = worst_direction_error_deg(&model, &truth);
    model.calibrations = vec![ZoomCalibration {
        zoom: 1.0,
        calibration: cal,
    }];
    let calibrated = worst_direction_error_deg(&model, &truth);
    eprintln!(
        "{sensor}: fx {:.2} (true {:.2}), cx {:.2} ({:.2}), cy {:.2} ({:.2}), k1 {:.4} ({:.4}), \
         RMS {rms:.3} px over {used} views; direction error across the frame: data sheet \
         {nominal:.3} deg, calibrated {calibrated:.4} deg",
        cal.fx_px,
        truth.fx_px,
        cal.cx_px,
        truth.cx_px,
        cal.cy_px,
        truth.cy_px,
        cal.distortion[0],
        truth.distortion[0]
    );
    assert!(
        calibrated < within_deg,
        "{sensor}: calibrated {calibrated} deg"
    );
    // The data sheet's model errs by the principal point's offset alone at the least.
    let (fx, _, cx, cy) = CameraRig::h20t().sensor(sensor).intrinsics_px(1.0);
    let offset_deg = ((truth.cx_px - cx).hypot(truth.cy_px - cy) / fx)
        .atan()
        .to_degrees();
    assert!(
        nominal > offset_deg,
        "{sensor}: data sheet {nominal} deg, offset {offset_deg}"
    );
}

#[test]
fn the_realistic_ir_camera_is_recovered_from_rendered_views() {
    // 0.08 deg measured: the principal point of a 32 deg lens is found within about 1 px from
    // these views (0.05 deg each axis), short of the 0.05 deg aimed for anywhere in the frame.
    recovers(Sensor::Ir, Print::Chessboard, 0.1);
}

#[test]
fn the_realistic_wide_camera_is_recovered_from_rendered_views() {
    recovers(Sensor::Wide, Print::Chessboard, 0.05);
}

#[test]
fn the_realistic_wide_camera_is_recovered_from_an_apriltag_grid() {
    recovers(Sensor::Wide, Print::AprilGrid, 0.05);
}

#[test]
fn calibrations_at_several_zoom_factors_follow_the_zoom_lens_across_its_travel() {
    // The world's zoom lens drifts over its travel (focal length 4 % short of the zoom ratio
    // at the long end, principal point 30 px away, both in the log of the factor; alight
    // interpolates linearly in the factor): one calibration at the lowest factor, scaled by
    // the zoom ratio, misses the drift; calibrations at 2, 6 and 23 interpolated follow it.
    // (At 23 the lens is 2.7 deg across: the views fix its focal length, not its principal
    // point, which OpenCV leaves near the frame's centre; 13 px off there is 0.02 deg.)
    let camera = realistic();
    let lens = camera.sensor(Sensor::Zoom);
    let measured: Vec<ZoomCalibration> = [2.0, 6.0, 23.0]
        .into_iter()
        .map(|zoom| {
            let (calibration, rms, used) =
                calibrate(&camera, Sensor::Zoom, zoom, Print::Chessboard);
            assert!(
                used >= 20 && rms < 0.3,
                "Z {zoom}: {used} views, RMS {rms} px"
            );
            ZoomCalibration { zoom, calibration }
        })
        .collect();
    let sheet = CameraRig::h20t().zoom;
    let one = alight_core::SensorModel {
        calibrations: measured[..1].to_vec(),
        ..sheet.clone()
    };
    let all = alight_core::SensorModel {
        calibrations: measured.clone(),
        ..sheet.clone()
    };
    for zoom in [3.5, 12.0] {
        let truth = lens.at(zoom);
        let [e_sheet, e_one, e_all] =
            [&sheet, &one, &all].map(|m| worst_direction_error_at(m, zoom, &truth));
        eprintln!(
            "zoom Z {zoom}: direction error across the frame: data sheet {e_sheet:.4} deg, one \
             calibration (Z 2) scaled {e_one:.4} deg, three interpolated {e_all:.4} deg"
        );
        // Measured: 0.063 and 0.012 deg interpolated; 0.106 and 0.132 deg scaled; the data
        // sheet 0.256 and 0.025 deg. Near Z 2 the interpolation inherits the Z 2
        // calibration's own error (0.085 deg: the principal point of a 30 deg lens within
        // 3.5 px); at long factors the data sheet's 3 % focal error matters less and less.
        assert!(e_all < 0.08, "Z {zoom}: interpolated {e_all} deg");
        assert!(
            e_one > 1.5 * e_all,
            "Z {zoom}: scaled {e_one}, interpolated {e_all}"
        );
        assert!(
            e_sheet > 1.5 * e_all,
            "Z {zoom}: data sheet {e_sheet}, interpolated {e_all}"
        );
    }
}
