//! `alight calibrate` as a process, on OpenCV's own sample chessboard photographs
//! (`tests/data/opencv-chessboard`): it reproduces OpenCV's reference calibration of them, and
//! bad input (too few views, no target, a calibration that does not fit the camera file) gets
//! a clear error and changes nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/opencv-chessboard")
}

fn views() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(data())
        .expect("tests/data/opencv-chessboard")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "jpg"))
        .collect();
    v.sort();
    v
}

fn calibrate(extra: &[&str], inputs: &[PathBuf]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_alight"))
        .args(["calibrate", "--chessboard", "9x6", "--square-m", "0.025"])
        .args(extra)
        .args(inputs)
        .output()
        .expect("run alight")
}

/// The numbers of a `!!opencv-matrix` entry `name` of OpenCV's YAML, or a scalar `name: v`.
fn yaml_numbers(text: &str, name: &str) -> Vec<f64> {
    let start = text
        .find(&format!("\n{name}:"))
        .unwrap_or_else(|| panic!("{name} in yml"))
        + 1;
    let rest = &text[start + name.len() + 1..];
    let first_line = rest.lines().next().expect("value");
    let body = if first_line.contains("!!opencv-matrix") {
        let b = &rest[rest.find("data: [").expect("data") + 7..];
        &b[..b.find(']').expect("]")]
    } else {
        first_line
    };
    body.split(',')
        .map(|s| {
            s.trim()
                .parse::<f64>()
                .unwrap_or_else(|e| panic!("{name}: {s:?}: {e}"))
        })
        .collect()
}

#[test]
fn reproduces_opencvs_reference_calibration_of_its_sample_chessboards() {
    let out = calibrate(&["--fix-aspect-ratio", "--json"], &[data()]);
    assert!(out.status.success(), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    // A progress line per image.
    assert_eq!(stderr.matches(" 54 corners").count(), 13, "{stderr}");
    let json: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("one JSON object on stdout");
    let reference = std::fs::read_to_string(data().join("left_intrinsics.yml")).expect("yml");
    let k = yaml_numbers(&reference, "camera_matrix");
    let (fx, cx, cy) = (k[0], k[2], k[5]);
    let rms = yaml_numbers(&reference, "avg_reprojection_error")[0];
    let got = |key: &str| {
        json[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key} in {json}"))
    };
    let within = |key: &str, want: f64, share: f64| {
        let v = got(key);
        assert!(
            (v - want).abs() <= share * want.abs(),
            "{key}: {v} against OpenCV's {want} (allowed {share})"
        );
    };
    within("fx", fx, 0.005);
    within("fy", fx, 0.005);
    within("cx", cx, 0.005);
    within("cy", cy, 0.005);
    assert_eq!(got("fx"), got("fy"), "fixed aspect ratio 1");
    assert!(
        (got("rms_px") - rms).abs() <= 0.05,
        "RMS {} px against OpenCV's {rms}",
        got("rms_px")
    );
    assert_eq!(json["views_used"], 13);
    // OpenCV's standard deviations: the principal point of 13 views of a 0.4 px RMS within a
    // pixel or two, and OpenCV's own reference inside three of them.
    let sd = |k: &str| {
        json["std"][k]
            .as_f64()
            .unwrap_or_else(|| panic!("std.{k}: {json}"))
    };
    for (k, want) in [("cx", cx), ("cy", cy)] {
        assert!(sd(k) > 0.1 && sd(k) < 3.0, "std.{k} {}", sd(k));
        assert!(
            (got(k) - want).abs() < 3.0 * sd(k),
            "{k} {} +- {}",
            got(k),
            sd(k)
        );
    }
    assert_eq!(json["views"].as_array().map(Vec::len), Some(13));
    assert_eq!(json["views_rejected"].as_array().map(Vec::len), Some(0));
    let d = json["distortion"].as_array().expect("distortion");
    assert_eq!(d.len(), 5, "k1 k2 p1 p2 k3");
    let want_d = yaml_numbers(&reference, "distortion_coefficients");
    // k1, OpenCV's order: the barrel distortion of this lens.
    let k1 = d[0].as_f64().expect("k1");
    assert!(
        (k1 - want_d[0]).abs() < 0.01,
        "k1 {k1} against {}",
        want_d[0]
    );
    // The worst view is OpenCV's worst too (left02, 1.18 px in its reference), and is kept.
    let worst = json["views"]
        .as_array()
        .expect("views")
        .iter()
        .max_by(|a, b| {
            let r = |v: &serde_json::Value| v["rms_px"].as_f64().unwrap_or(f64::NAN);
            r(a).total_cmp(&r(b))
        })
        .expect("a view");
    assert!(
        worst["file"]
            .as_str()
            .is_some_and(|f| f.ends_with("left02.jpg")),
        "{worst}"
    );
}

#[test]
fn the_rational_model_gives_eight_coefficients_and_zero_tangent_none_tangential() {
    let out = calibrate(&["--json", "--rational", "--zero-tangent"], &views());
    assert!(out.status.success(), "{out:?}");
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let d: Vec<f64> = json["distortion"]
        .as_array()
        .expect("distortion")
        .iter()
        .map(|v| v.as_f64().expect("number"))
        .collect();
    assert_eq!(d.len(), 8, "k1 k2 p1 p2 k3 k4 k5 k6: {d:?}");
    assert_eq!((d[2], d[3]), (0.0, 0.0), "p1, p2 held at zero: {d:?}");
    assert_eq!(json["flags"]["rational"], true);
}

#[test]
fn too_few_views_and_images_without_the_target_are_refused() {
    let three = &views()[..3];
    let out = calibrate(&[], three);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("only 3 view(s)"), "{stderr}");
    // The AprilTag photo has no chessboard; a missing file is unreadable. Both are rejected,
    // said per image, and nothing calibrates.
    let photo = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/apriltag-photos/34085369442_304b6bafd9_c.jpg");
    let out = calibrate(&[], &[photo, PathBuf::from("/nonexistent/x.png")]);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("rejected: no target found"), "{stderr}");
    assert!(stderr.contains("x.png: rejected: unreadable"), "{stderr}");
    assert!(stderr.contains("no view shows the target"), "{stderr}");
    // Bad arguments, exit 2 before any image is read: exactly one target, each with its size,
    // valid sizes and family, and files that exist.
    for bad in [
        "--chessboard 9x6 a.png",
        "--aprilgrid 6x6 a.png",
        "--chessboard 9x6 --square-m 0.02 --aprilgrid 6x6 --tag-m 0.05 a.png",
        "--aprilgrid 1x6 --tag-m 0.05 a.png",
        "--aprilgrid 6x6 --tag-m 0.05 --family tag99 a.png",
        "a.png",
        "--chessboard 9 --square-m 0.025 a.png",
        "--chessboard 9x6 --square-m -1 a.png",
        "--chessboard 9x6 --square-m 0.025 clip.mp4",
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_alight"))
            .arg("calibrate")
            .args(bad.split_whitespace())
            .output()
            .expect("run alight");
        assert_eq!(out.status.code(), Some(2), "{bad}: {out:?}");
    }
}

fn camera_copy(dir: &Path) -> PathBuf {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../config/cameras/h20t.toml");
    let dst = dir.join("h20t.toml");
    std::fs::copy(src, &dst).expect("copy camera file");
    dst
}

#[test]
fn a_calibration_of_other_sized_images_is_not_written_and_the_file_is_unchanged() {
    let dir = tempfile::tempdir().expect("tempdir");
    let camera = camera_copy(dir.path());
    let before = std::fs::read(&camera).expect("read");
    let arg = camera.to_str().expect("utf-8").to_string();
    let out = calibrate(&["--write", &arg, "--sensor", "ir"], &[data()]);
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("ir.calibration")
            && stderr.contains("640x480")
            && stderr.contains("640x512"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(&camera).expect("read"), before, "unchanged");
    // --rational cannot be written: refused before reading any image.
    let out = calibrate(
        &["--write", &arg, "--sensor", "ir", "--rational"],
        &[data()],
    );
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    assert_eq!(std::fs::read(&camera).expect("read"), before, "unchanged");
}

#[test]
fn the_simulated_ir_camera_is_calibrated_from_a_clip_the_way_a_real_one_is() {
    // Record the realistic world's IR views of a heated chessboard as an MP4 clip (H.264, each
    // view held for a second), then calibrate with the command a user runs on a clip filmed
    // on the ground: one picture per second of the clip.
    let repo = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = tempfile::tempdir().expect("tempdir");
    let clip = dir.path().join("ir.mp4");
    let out = Command::new(env!("CARGO_BIN_EXE_alight"))
        .current_dir(&repo)
        .args(["sim", "--conditions", "realistic", "--sensor", "ir"])
        .arg("--calibration-views")
        .arg(&clip)
        .output()
        .expect("run alight sim");
    assert!(out.status.success(), "{out:?}");
    let out = calibrate(&["--fix-k3", "--json"], std::slice::from_ref(&clip));
    assert!(out.status.success(), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    // Five pictures a view, one taken per view; each view named by the clip and its time.
    let taken = stderr
        .lines()
        .find(|l| l.contains("pictures taken, one per 1.00 s"))
        .unwrap_or_else(|| panic!("{stderr}"));
    let counts: Vec<usize> = taken
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    assert!(
        counts.len() >= 2 && counts[1] == 5 * counts[0] && counts[0] >= 30,
        "{taken}"
    );
    assert!(stderr.contains("ir.mp4@1.00s:"), "{stderr}");
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    // The world's own truth, from the simulator's library (not from alight's camera file).
    let raw: alight_sim::optics::RawTruth = toml::from_str("").expect("empty truth");
    let truth = raw
        .validate_in(
            Path::new("realistic.toml"),
            alight_sim::Conditions::Realistic,
        )
        .expect("valid")
        .resolve(&alight_core::CameraRig::h20t())
        .expect("resolves")
        .ir
        .at(1.0);
    let got = |k: &str| json[k].as_f64().unwrap_or_else(|| panic!("{k}: {json}"));
    for (k, want) in [
        ("fx", truth.fx_px),
        ("fy", truth.fy_px),
        ("cx", truth.cx_px),
        ("cy", truth.cy_px),
    ] {
        assert!(
            (got(k) - want).abs() < 0.005 * want,
            "{k}: {} against the world's {want}",
            got(k)
        );
    }
    assert!(got("rms_px") < 0.1, "{json}");
    assert!(
        json["views_used"].as_u64().is_some_and(|n| n >= 30),
        "{json}"
    );
}
