//! `alight check-config` as a process: the shipped config passes, a broken one exits with code 2
//! and names the file, the key and the reason on stderr.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn shipped_config_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config")
}

fn check_config(config: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_alight"))
        .arg("check-config")
        .arg("--config")
        .arg(config)
        .env_remove("ALIGHT_TOKEN")
        .output()
        .expect("run alight")
}

/// Copies the shipped `config/` (without scenarios) into `dst/config`.
fn copy_config(dst: &Path) {
    let src = shipped_config_dir();
    for sub in ["", "cameras", "pads"] {
        fs::create_dir_all(dst.join("config").join(sub)).expect("mkdir");
        for entry in fs::read_dir(src.join(sub)).expect("list") {
            let path = entry.expect("entry").path();
            if path.extension().is_some_and(|x| x == "toml") {
                let name = path.file_name().expect("name");
                fs::copy(&path, dst.join("config").join(sub).join(name)).expect("copy");
            }
        }
    }
}

#[test]
fn shipped_config_passes_and_prints_a_summary() {
    let out = check_config(&shipped_config_dir().join("alight.toml"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.starts_with("configuration OK"), "{stdout}");
    assert!(stdout.contains("*visual"), "selected pad marked: {stdout}");
    assert!(stdout.contains("20 Hz"), "{stdout}");
    // No sensor of the shipped camera file is calibrated yet, and the summary says so.
    assert_eq!(
        stdout
            .matches("not calibrated: the data sheet's model")
            .count(),
        3,
        "{stdout}"
    );
}

#[test]
fn broken_config_exits_2_naming_file_key_and_reason() {
    let dir = tempfile::tempdir().expect("temp dir");
    copy_config(dir.path());
    let policy = dir.path().join("config/policy.toml");
    let text = fs::read_to_string(&policy).expect("read");
    let broken = text.replacen("track_dps_per_deg = 5.0", "track_dps_per_deg = -1", 1);
    assert_ne!(text, broken, "the edit applies");
    fs::write(&policy, broken).expect("write");

    let out = check_config(&dir.path().join("config/alight.toml"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains(&policy.display().to_string()),
        "file: {stderr}"
    );
    assert!(
        stderr.contains("key `gains.track_dps_per_deg`"),
        "key: {stderr}"
    );
    assert!(stderr.contains("must be > 0, got -1"), "reason: {stderr}");
    assert!(out.stdout.is_empty(), "no summary for a broken config");
}

#[test]
fn missing_config_file_exits_2() {
    let dir = tempfile::tempdir().expect("temp dir");
    let missing = dir.path().join("alight.toml");
    let out = check_config(&missing);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(&missing.display().to_string()), "{stderr}");
    assert!(stderr.contains("cannot read file"), "{stderr}");
}
