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

fn load(text: &str, file: &Path) -> alight_config::camera::CameraFile {
    let raw: RawCamera = alight_config::parse_toml(text, file).expect("parses");
    raw.validate(file).expect("valid")
}

#[test]
fn the_ir_calibration_is_written_and_read_back_with_the_comments_kept() {
    let (text, file) = camera();
    assert!(load(&text, &file).rig.ir.calibration.is_none());
    let m = measured(Sensor::Ir, None, 640, 512);
    let out = with_calibration(&text, &file, &m).expect("written");
    let rig = load(&out, &file).rig;
    assert_eq!(rig.ir.calibration, Some(m.calibration));
    assert_eq!(rig.ir.intrinsics_px(1.0), (1141.5, 1139.25, 326.0, 252.0));
    assert!(rig.wide.calibration.is_none() && rig.zoom.calibration.is_none());
    // Every comment line of the original is still there.
    for line in text.lines().filter(|l| l.trim_start().starts_with('#')) {
        assert!(out.contains(line), "lost comment {line:?}");
    }
    // Written again, it replaces the table rather than adding one.
    let again = with_calibration(&out, &file, &m).expect("rewritten");
    assert_eq!(again.matches("[ir.calibration]").count(), 1, "{again}");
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
    // The zoom sensor is calibrated at its lowest factor only.
    let zoom = |z| {
        let mut m = measured(Sensor::Zoom, z, 1920, 1080);
        m.calibration.cx_px = 960.0;
        m.calibration.cy_px = 540.0;
        m
    };
    refused(zoom(Some(4.0)), &["lowest factor 2"]);
    refused(zoom(None), &["lowest factor 2", "none"]);
    let out = with_calibration(&text, &file, &zoom(Some(2.0))).expect("at the lowest factor");
    assert!(load(&out, &file).rig.zoom.calibration.is_some());
    // A principal point outside the frame fails the camera file's own check.
    let mut bad = measured(Sensor::Ir, None, 640, 512);
    bad.calibration.cx_px = 700.0;
    let e = with_calibration(&text, &file, &bad).expect_err("refused");
    assert_eq!(e.key, "ir.calibration.cx_px", "{e}");
}
