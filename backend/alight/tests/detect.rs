//! `alight detect` as a process: the real photo gives its 25 reference tags as JSON lines in
//! the library's coordinates; a missing file is reported and fails the run after the others.

use std::path::PathBuf;
use std::process::Command;

fn photo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/data/apriltag-photos/34085369442_304b6bafd9_c.jpg")
}

#[test]
fn detect_prints_json_per_image_and_fails_after_a_missing_file() {
    let missing = PathBuf::from("/nonexistent/no-such-image.png");
    let out = Command::new(env!("CARGO_BIN_EXE_alight"))
        .args([
            "detect",
            "--json",
            "--decimate",
            "1",
            "--refine-edges",
            "off",
        ])
        .arg(&missing)
        .arg(photo())
        .output()
        .expect("run alight");
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("no-such-image.png"), "{stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 1, "{stdout}");
    let json: serde_json::Value = serde_json::from_str(lines[0]).expect("json line");
    assert_eq!(json["width"], 799);
    assert_eq!(json["height"], 533);
    assert!(json["image"].as_str().is_some_and(|s| s.ends_with(".jpg")));
    assert!(json["ms"].as_f64().is_some());
    let dets = json["detections"].as_array().expect("detections");
    assert_eq!(dets.len(), 25);
    // The reference's first line: id 0, first corner (7.1998, 367.7382), library coordinates.
    let first = dets.iter().any(|d| {
        d["id"] == 0
            && d["family"] == "tag36h11"
            && d["hamming"].as_u64().is_some()
            && d["margin"].as_f64().is_some()
            && d["corners"].as_array().is_some_and(|c| c.len() == 4)
            && (d["corners"][0][0].as_f64().unwrap_or(0.0) - 7.1998).abs() < 0.05
            && (d["corners"][0][1].as_f64().unwrap_or(0.0) - 367.7382).abs() < 0.05
    });
    assert!(first, "{stdout}");
}

#[test]
fn detect_table_and_bad_family() {
    let out = Command::new(env!("CARGO_BIN_EXE_alight"))
        .args(["detect", "--decimate", "1"])
        .arg(photo())
        .output()
        .expect("run alight");
    assert!(out.status.success(), "{out:?}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("799x533") && stdout.contains("tag36h11"),
        "{stdout}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_alight"))
        .args(["detect", "--family", "tag99h1"])
        .arg(photo())
        .output()
        .expect("run alight");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("tag99h1"));
}
