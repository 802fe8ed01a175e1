//! Writing a measured calibration into a camera file (`alight calibrate --write`): the table is
//! set, every comment and other key is kept, the result loads as the calibrated model; a
//! calibration that does not fit the sensor is refused with the file, key and reason.

use alight_config::camera::{with_calibration, MeasuredCalibration, RawCamera};
use alight_config::ErrorKind;
use alight_core::camera::Calibration;
use alight_core::Sensor;
use std::path::{Path, PathBuf};

fn camera() -> (String, PathBuf) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config/cameras/h20t.toml");
    (std::fs::read_to_string(&path).expect("camera file"), path)
}

fn measured(sensor: Sensor, zoom: Option<f64>, w: u32, h: u32) -> MeasuredCalibration {
    MeasuredCalibration {
        sensor,
        zoom,
        width_px: w,
        height_px: h,
        calibration: Calibration {
            fx_px: 1141.5,
            fy_px: 1139.25,
            cx_px: 326.0,
            cy_px: 252.0,
            distortion: [-0.12, 0.03, 0.0005, -0.0002, 0.0],
        },
    }
}

/// A zoom-sensor calibration at factor `zoom` with focal length `fx` and principal point `cx`.
fn zoomed(zoom: Option<f64>, fx: f64, cx: f64) -> MeasuredCalibration {
    let mut m = measured(Sensor::Zoom, zoom, 1920, 1080);
    m.calibration.fx_px = fx;
    m.calibration.fy_px = fx;
    m.calibration.cx_px = cx;
    m.calibration.cy_px = 540.0;
    m
}

fn load(text: &str, file: &Path) -> alight_config::camera::CameraFile {
    let raw: RawCamera = alight_config::parse_toml(text, file).expect("parses");
    raw.validate(file).expect("valid")
}

#[test]
fn the_ir_calibration_is_written_and_read_back_with_the_comments_kept() {
    let (text, file) = camera();
    assert!(!load(&text, &file).rig.ir.is_calibrated());
    let m = measured(Sensor::Ir, None, 640, 512);
    let out = with_calibration(&text, &file, &m).expect("written");
    let rig = load(&out, &file).rig;
    assert_eq!(rig.ir.calibration(1.0), Some(m.calibration));
    assert_eq!(rig.ir.intrinsics_px(1.0), (1141.5, 1139.25, 326.0, 252.0));
    assert!(!rig.wide.is_calibrated() && !rig.zoom.is_calibrated());
    // Every comment line of the original is still there.
    for line in text.lines().filter(|l| l.trim_start().starts_with('#')) {
        assert!(out.contains(line), "lost comment {line:?}");
    }
    // Written again, it replaces the table rather than adding one.
    let again = with_calibration(&out, &file, &m).expect("rewritten");
    let headers = again.lines().filter(|l| *l == "[ir.calibration]").count();
    assert_eq!(headers, 1, "{again}");
}

#[test]
fn a_calibration_that_does_not_fit_the_sensor_is_refused() {
    let (text, file) = camera();
    let refused = |m: MeasuredCalibration, words: &[&str]| {
        let e = with_calibration(&text, &file, &m).expect_err("refused");
        assert_eq!(e.kind, ErrorKind::OutOfRange, "{e}");
        assert_eq!(e.file, file);
        assert_eq!(e.key, format!("{}.calibration", m.sensor), "{e}");
        for w in words {
            assert!(e.to_string().contains(w), "{e} lacks {w:?}");
        }
    };
    // Images of another size than the stream.
    refused(
        measured(Sensor::Ir, None, 640, 480),
        &["640x480", "640x512"],
    );
    // A fixed lens has no zoom factor.
    refused(
        measured(Sensor::Wide, Some(2.0), 1920, 1080),
        &["fixed lens"],
    );
    // The zoom sensor's calibration names its factor, within the zoom range.
    refused(zoomed(None, 3600.0, 960.0), &["2 to 23", "none"]);
    refused(zoomed(Some(30.0), 3600.0, 960.0), &["2 to 23", "30"]);
    // A principal point outside the frame fails the camera file's own check.
    let mut bad = measured(Sensor::Ir, None, 640, 512);
    bad.calibration.cx_px = 700.0;
    let e = with_calibration(&text, &file, &bad).expect_err("refused");
    assert_eq!(e.key, "ir.calibration.cx_px", "{e}");
}

#[test]
fn zoom_calibrations_are_kept_one_per_factor_in_increasing_factor() {
    let (text, file) = camera();
    let at8 = zoomed(Some(8.0), 14_000.0, 990.0);
    let at2 = zoomed(Some(2.0), 3_600.0, 950.0);
    let out = with_calibration(&text, &file, &at8).expect("at 8");
    let out = with_calibration(&out, &file, &at2).expect("at 2");
    let zoom = load(&out, &file).rig.zoom;
    let factors: Vec<f64> = zoom.calibrations.iter().map(|c| c.zoom).collect();
    assert_eq!(factors, [2.0, 8.0]);
    assert_eq!(zoom.calibration(8.0), Some(at8.calibration));
    // Between them: fx / Z from 1800 to 1750, cx from 950 to 990.
    let (fx, _, cx, _) = zoom.intrinsics_px(5.0);
    assert!(
        (fx - 5.0 * 1775.0).abs() < 1e-9 && (cx - 970.0).abs() < 1e-9,
        "{fx} {cx}"
    );
    // A second measurement at a factor replaces the first; the tables stay in order.
    let again = zoomed(Some(8.0), 14_100.0, 985.0);
    let out = with_calibration(&out, &file, &again).expect("at 8 again");
    let headers = out.lines().filter(|l| *l == "[[zoom.calibration]]").count();
    assert_eq!(headers, 2, "{out}");
    assert!(out.find("zoom = 2.0") < out.find("zoom = 8.0"), "{out}");
    let zoom = load(&out, &file).rig.zoom;
    assert_eq!(zoom.calibration(8.0), Some(again.calibration));
    assert_eq!(zoom.calibration(2.0), Some(at2.calibration));
}
