//! `Config::load` on the shipped files and on broken copies of them: one test per kind of
//! error, each checking the file, the key and the reason it names.

use alight_config::{Config, ConfigError, ErrorKind, GimbalLimits};
use alight_core::camera::{Calibration, ZoomCalibration};
use alight_core::{CameraRig, DetectorSettings, GimbalRange, PolicyParams, Sensor};
use alight_core::{Inversion, PadLayout, TagFamily};
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn shipped_config_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config")
}

/// A copy of the shipped `config/` (without scenarios) under a temporary root.
struct Tree {
    dir: tempfile::TempDir,
}

impl Tree {
    fn new() -> Tree {
        let dir = tempfile::tempdir().expect("temp dir");
        let src = shipped_config_dir();
        let dst = dir.path().join("config");
        for sub in ["", "cameras", "pads"] {
            fs::create_dir_all(dst.join(sub)).expect("mkdir");
            for entry in fs::read_dir(src.join(sub)).expect("list shipped config") {
                let path = entry.expect("entry").path();
                if path.extension().is_some_and(|x| x == "toml") {
                    let name = path.file_name().expect("file name");
                    fs::copy(&path, dst.join(sub).join(name)).expect("copy");
                }
            }
        }
        Tree { dir }
    }

    fn path(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }

    fn main(&self) -> PathBuf {
        self.path("config/alight.toml")
    }

    /// Replaces the one occurrence of `from` in `rel` by `to`.
    fn edit(&self, rel: &str, from: &str, to: &str) {
        let path = self.path(rel);
        let text = fs::read_to_string(&path).expect("read");
        assert_eq!(text.matches(from).count(), 1, "`{from}` in {rel}");
        fs::write(&path, text.replacen(from, to, 1)).expect("write");
    }

    fn write(&self, rel: &str, text: &str) {
        fs::write(self.path(rel), text).expect("write");
    }

    fn load_err(&self) -> ConfigError {
        Config::load(&self.main()).expect_err("config should be rejected")
    }
}

#[track_caller]
fn assert_error(e: &ConfigError, kind: ErrorKind, file: &Path, key: &str, reason_part: &str) {
    assert_eq!(e.kind, kind, "{e}");
    assert_eq!(e.file, file, "{e}");
    assert_eq!(e.key, key, "{e}");
    assert!(
        e.reason.contains(reason_part),
        "reason of `{e}` lacks `{reason_part}`"
    );
    let shown = e.to_string();
    assert!(shown.starts_with(&file.display().to_string()), "{shown}");
    if !key.is_empty() {
        assert!(shown.contains(&format!("key `{key}`")), "{shown}");
    }
}

#[test]
fn shipped_config_loads_and_equals_spec_defaults() {
    let path = shipped_config_dir().join("alight.toml");
    let config = Config::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(config.policy, PolicyParams::default());
    assert_eq!(config.detector, DetectorSettings::default());
    assert_eq!(config.camera, CameraRig::h20t());
    assert_eq!(
        config.gimbal,
        GimbalLimits {
            pitch_min_deg: GimbalRange::H20T.pitch_min_deg,
            pitch_max_deg: GimbalRange::H20T.pitch_max_deg,
            yaw_min_deg: GimbalRange::H20T.yaw_min_deg,
            yaw_max_deg: GimbalRange::H20T.yaw_max_deg,
            max_rate_dps: 180.0,
        }
    );
    assert_eq!(config.camera_timing.frame_rate_hz, 30.0);

    let s = &config.service;
    assert_eq!(s.control_rate_hz, 20.0);
    assert_eq!(s.control_period(), Duration::from_millis(50));
    assert_eq!(s.staleness_limit, Duration::from_millis(500));
    assert_eq!(s.pilot_override_fraction, 0.10);
    assert_eq!(s.api.listen.to_string(), "127.0.0.1:8080");
    assert_eq!(s.api.token, None);
    assert!(!s.api.read_only_needs_auth);
    assert!(!s.api.hover_on_client_loss);
    assert_eq!(s.data_dir, config.root.join("data/flights"));
    assert_eq!(s.recorder.max_total_bytes, 2_000_000_000);
    assert_eq!(s.recorder.min_free_bytes, 500_000_000);
    assert_eq!(
        fs::canonicalize(&config.root).expect("root exists"),
        fs::canonicalize(shipped_config_dir().join("..")).expect("repo root")
    );

    let ids: Vec<&str> = config.pads.keys().map(String::as_str).collect();
    assert_eq!(ids, ["active-ir", "passive-ir", "visual"]);
    assert_eq!(config.selected_pad, "visual");
    let visual = config.selected().expect("selected pad");
    assert_eq!(visual.sensor, Sensor::Zoom);
    assert_eq!(visual.invert, Inversion::default());
    let scales: Vec<(u32, f64)> = visual.tags.iter().map(|t| (t.id, t.scale)).collect();
    assert_eq!(scales, [(0, 1.0), (1, 0.2), (2, 0.04)]);
    assert_eq!(
        *visual,
        PadLayout::nested_visual(),
        "core's copy of the shipped pad"
    );
    assert!(visual
        .tags
        .iter()
        .all(|t| t.family == TagFamily::TagCustom48h12 && t.offset == [0.0, 0.0]));
    for (id, inverted) in [("active-ir", true), ("passive-ir", false)] {
        let pad = &config.pads[id];
        assert_eq!(pad.id, id);
        assert_eq!(pad.sensor, Sensor::Ir);
        assert_eq!(pad.invert.ir, inverted, "{id}");
        assert!(!pad.invert.wide && !pad.invert.zoom);
        assert_eq!(pad.tags.len(), 1);
        assert_eq!(
            (pad.tags[0].family, pad.tags[0].id),
            (TagFamily::Tag36h11, 564)
        );
    }
}

#[test]
fn copied_tree_loads_with_paths_under_its_own_root() {
    let t = Tree::new();
    let config = Config::load(&t.main()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(config.root, t.dir.path());
    assert_eq!(config.sources.policy, t.path("config/policy.toml"));
    assert_eq!(config.service.data_dir, t.path("data/flights"));
}

#[test]
fn out_of_range_value_names_file_key_and_reason() {
    let t = Tree::new();
    t.edit(
        "config/policy.toml",
        "track_dps_per_deg = 5.0",
        "track_dps_per_deg = -1",
    );
    let e = t.load_err();
    let file = t.path("config/policy.toml");
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        &file,
        "gains.track_dps_per_deg",
        "",
    );
    assert_eq!(
        e.to_string(),
        format!(
            "{}: key `gains.track_dps_per_deg`: must be > 0, got -1",
            file.display()
        )
    );
}

#[test]
fn unreadable_file_is_reported() {
    let t = Tree::new();
    fs::remove_file(t.main()).expect("rm");
    let e = t.load_err();
    assert_error(&e, ErrorKind::Unreadable, &t.main(), "", "cannot read file");
}

#[test]
fn toml_syntax_error_names_the_line() {
    let t = Tree::new();
    t.edit("config/policy.toml", "[gains]", "[gains");
    let e = t.load_err();
    let file = t.path("config/policy.toml");
    let line = fs::read_to_string(&file)
        .expect("read")
        .lines()
        .position(|l| l.starts_with("[gains"))
        .expect("line")
        + 1;
    assert_error(&e, ErrorKind::Syntax, &file, "", &format!("line {line}"));
}

#[test]
fn unknown_key_is_rejected_with_its_path() {
    let t = Tree::new();
    t.edit(
        "config/policy.toml",
        "track_dps_per_deg =",
        "track_dps_per_degree =",
    );
    let e = t.load_err();
    let file = t.path("config/policy.toml");
    assert_error(
        &e,
        ErrorKind::UnknownKey,
        &file,
        "gains.track_dps_per_degree",
        "unknown field",
    );
}

#[test]
fn unknown_key_in_the_service_file_is_rejected() {
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "[control]\n",
        "[control]\nrate = 20\n",
    );
    let e = t.load_err();
    assert_error(
        &e,
        ErrorKind::UnknownKey,
        &t.main(),
        "control.rate",
        "unknown field",
    );
}

#[test]
fn missing_key_is_named() {
    let t = Tree::new();
    t.edit("config/policy.toml", "yaw_deg = 1.0\n", "");
    let e = t.load_err();
    let file = t.path("config/policy.toml");
    assert_error(
        &e,
        ErrorKind::MissingKey,
        &file,
        "thresholds.yaw_deg",
        "missing field",
    );
}

#[test]
fn wrong_type_names_the_key_and_line() {
    let t = Tree::new();
    t.edit(
        "config/policy.toml",
        "\ndescent_mps = 0.5",
        "\ndescent_mps = \"slow\"",
    );
    let e = t.load_err();
    let file = t.path("config/policy.toml");
    let line = fs::read_to_string(&file)
        .expect("read")
        .lines()
        .position(|l| l.starts_with("descent_mps"))
        .expect("line")
        + 1;
    assert_error(
        &e,
        ErrorKind::WrongType,
        &file,
        "gains.descent_mps",
        &format!("line {line}"),
    );
}

#[test]
fn selected_pad_must_exist() {
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "pad = \"visual\"",
        "pad = \"heliport\"",
    );
    let e = t.load_err();
    assert_error(
        &e,
        ErrorKind::MissingReference,
        &t.main(),
        "pad",
        "no pad `heliport`",
    );
    assert!(e.reason.contains("active-ir, passive-ir, visual"), "{e}");
}

#[test]
fn camera_file_must_exist() {
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "cameras/h20t.toml",
        "cameras/h30t.toml",
    );
    let e = t.load_err();
    assert_error(
        &e,
        ErrorKind::MissingReference,
        &t.main(),
        "camera",
        "h30t.toml",
    );
}

#[test]
fn policy_file_and_pads_dir_must_exist() {
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "\"config/policy.toml\"",
        "\"config/policies.toml\"",
    );
    assert_error(
        &t.load_err(),
        ErrorKind::MissingReference,
        &t.main(),
        "policy",
        "",
    );
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "\"config/pads\"",
        "\"config/landing-pads\"",
    );
    assert_error(
        &t.load_err(),
        ErrorKind::MissingReference,
        &t.main(),
        "pads_dir",
        "",
    );
}

#[test]
fn pad_with_unknown_family_is_rejected() {
    let t = Tree::new();
    t.edit("config/pads/active-ir.toml", "\"tag36h11\"", "\"tag36h12\"");
    let e = t.load_err();
    let file = t.path("config/pads/active-ir.toml");
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        &file,
        "tags[0].family",
        "unknown tag family",
    );
    assert!(
        e.reason.contains("tagCustom48h12"),
        "lists known families: {e}"
    );
}

#[test]
fn pad_tags_must_be_unique() {
    let t = Tree::new();
    t.edit("config/pads/visual.toml", "id = 2\n", "id = 0\n");
    let e = t.load_err();
    let file = t.path("config/pads/visual.toml");
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        &file,
        "tags[2].id",
        "already used by tags[0]",
    );
}

#[test]
fn pad_tag_scale_must_be_in_zero_one() {
    for bad in ["0.0", "1.5", "-0.2"] {
        let t = Tree::new();
        t.edit(
            "config/pads/visual.toml",
            "scale = 0.2\n",
            &format!("scale = {bad}\n"),
        );
        let e = t.load_err();
        let file = t.path("config/pads/visual.toml");
        assert_error(
            &e,
            ErrorKind::OutOfRange,
            &file,
            "tags[1].scale",
            "must be in (0, 1]",
        );
    }
}

#[test]
fn pad_tag_must_lie_inside_the_pad() {
    let t = Tree::new();
    let from = "scale = 0.2\noffset = [0.0, 0.0]";
    t.edit(
        "config/pads/visual.toml",
        from,
        "scale = 0.2\noffset = [0.45, 0.0]",
    );
    let e = t.load_err();
    let file = t.path("config/pads/visual.toml");
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        &file,
        "tags[1]",
        "outside the pad",
    );
}

#[test]
fn pad_needs_a_tag() {
    let t = Tree::new();
    let file = t.path("config/pads/bare.toml");
    t.write(
        "config/pads/bare.toml",
        "name = \"bare\"\nsensor = \"zoom\"\ntags = []\n",
    );
    let e = t.load_err();
    assert_error(&e, ErrorKind::OutOfRange, &file, "tags", "at least one tag");
}

#[test]
fn pad_sensor_must_be_known() {
    let t = Tree::new();
    t.edit(
        "config/pads/passive-ir.toml",
        "sensor = \"ir\"",
        "sensor = \"thermal\"",
    );
    let e = t.load_err();
    let file = t.path("config/pads/passive-ir.toml");
    assert_error(&e, ErrorKind::WrongType, &file, "sensor", "thermal");
}

#[test]
fn clamp_min_must_be_below_max_and_contain_hover() {
    let t = Tree::new();
    t.edit(
        "config/policy.toml",
        "{ min = -0.5, max = 1.0 }",
        "{ min = 1.0, max = -0.5 }",
    );
    let file = t.path("config/policy.toml");
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &file,
        "clamps.up_mps",
        "min must be < max",
    );
    let t = Tree::new();
    t.edit(
        "config/policy.toml",
        "{ min = -0.5, max = 1.0 }",
        "{ min = 0.2, max = 1.0 }",
    );
    let file = t.path("config/policy.toml");
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &file,
        "clamps.up_mps",
        "must contain 0",
    );
}

#[test]
fn zoom_band_must_be_ordered_inside_zero_one() {
    // (shipped text, edited text, key named, reason)
    for (from, to, key, reason) in [
        (
            "area_low = 0.002",
            "area_low = 0.05",
            "zoom",
            "area_low must be <",
        ),
        (
            "switch_margin = 0.5",
            "switch_margin = 1.0",
            "zoom.switch_margin",
            "(0, 1)",
        ),
        (
            "zoom_in_within = 0.5",
            "zoom_in_within = 0.9",
            "zoom",
            "zoom_in_within must be < zoom_out_beyond",
        ),
        (
            "zoom_out_beyond = 0.8",
            "zoom_out_beyond = 1.5",
            "zoom.zoom_out_beyond",
            "(0, 1]",
        ),
    ] {
        let t = Tree::new();
        t.edit("config/policy.toml", from, to);
        let file = t.path("config/policy.toml");
        assert_error(&t.load_err(), ErrorKind::OutOfRange, &file, key, reason);
    }
}

#[test]
fn estimator_noise_must_be_positive_and_its_gate_not_too_tight() {
    // (shipped text, edited text, key named, reason)
    for (from, to, key, reason) in [
        (
            "center_sigma_px = 1.0",
            "center_sigma_px = 0.0",
            "estimator.center_sigma_px",
            "> 0",
        ),
        (
            "velocity_sigma_mps = 0.1",
            "velocity_sigma_mps = -0.1",
            "estimator.velocity_sigma_mps",
            "> 0",
        ),
        (
            "gate_sigma = 5.0",
            "gate_sigma = 2.0",
            "estimator.gate_sigma",
            "[3, 100]",
        ),
        (
            "reset_after_s = 2.0",
            "reset_after_s = 0.0",
            "estimator.reset_after_s",
            "(0, 600]",
        ),
        (
            "pad_speed_sigma_mps = 3.0",
            "pad_speed_sigma_mps = -1.0",
            "estimator.pad_speed_sigma_mps",
            "[0, 30]",
        ),
        (
            "pad_accel_sigma_mps2 = 0.1",
            "pad_accel_sigma_mps2 = 11.0",
            "estimator.pad_accel_sigma_mps2",
            "[0, 10]",
        ),
    ] {
        let t = Tree::new();
        t.edit("config/policy.toml", from, to);
        let file = t.path("config/policy.toml");
        assert_error(&t.load_err(), ErrorKind::OutOfRange, &file, key, reason);
    }
}

#[test]
fn ground_gains_must_be_positive_and_at_most_two() {
    for (line, key) in [
        ("commit_ground_mps_per_m = 1.0", "commit_ground_mps_per_m"),
        ("ground_mps_per_m = 0.5", "ground_mps_per_m"),
    ] {
        for (to, reason) in [("0.0", "> 0"), ("2.5", "<= 2")] {
            let t = Tree::new();
            t.edit("config/policy.toml", line, &format!("{key} = {to}"));
            let file = t.path("config/policy.toml");
            assert_error(
                &t.load_err(),
                ErrorKind::OutOfRange,
                &file,
                &format!("gains.{key}"),
                reason,
            );
        }
    }
}

#[test]
fn the_most_ground_gain_is_between_the_least_and_two() {
    // The least is ground_mps_per_m (0.5 in the shipped file).
    for to in ["0.4", "2.5"] {
        let t = Tree::new();
        t.edit(
            "config/policy.toml",
            "max_ground_mps_per_m = 1.0",
            &format!("max_ground_mps_per_m = {to}"),
        );
        let file = t.path("config/policy.toml");
        assert_error(
            &t.load_err(),
            ErrorKind::OutOfRange,
            &file,
            "gains.max_ground_mps_per_m",
            "[0.5, 2]",
        );
    }
}

#[test]
fn reflecting_standoff_is_between_zero_and_two_pad_sides() {
    let t = Tree::new();
    t.edit(
        "config/policy.toml",
        "reflecting_standoff_sides = 0.8",
        "reflecting_standoff_sides = -0.1",
    );
    let file = t.path("config/policy.toml");
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &file,
        "thresholds.reflecting_standoff_sides",
        "[0, 2]",
    );
    // 0 is SPEC's hold at nadir.
    let t = Tree::new();
    t.edit(
        "config/policy.toml",
        "reflecting_standoff_sides = 0.8",
        "reflecting_standoff_sides = 0",
    );
    let config = Config::load(&t.main()).expect("0 is valid");
    assert_eq!(config.policy.thresholds.reflecting_standoff_sides, 0.0);
}

#[test]
fn timeouts_must_be_positive() {
    let t = Tree::new();
    t.edit(
        "config/policy.toml",
        "zoom_out_2_s = 5.0",
        "zoom_out_2_s = 0.0",
    );
    let file = t.path("config/policy.toml");
    let e = t.load_err();
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        &file,
        "timeouts.zoom_out_2_s",
        "got 0",
    );
}

#[test]
fn search_sweep_must_fit_the_gimbal() {
    let t = Tree::new();
    t.edit(
        "config/cameras/h20t.toml",
        "pitch_max_deg = 30.0",
        "pitch_max_deg = -10.0",
    );
    let file = t.path("config/policy.toml");
    let e = t.load_err();
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        &file,
        "search.max_theta_g_deg",
        "[-30, 80]",
    );
}

#[test]
fn commit_zoom_must_exceed_one() {
    let t = Tree::new();
    t.edit("config/policy.toml", "zoom_below = 2.0", "zoom_below = 1.0");
    let file = t.path("config/policy.toml");
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &file,
        "commit.zoom_below",
        "> 1",
    );
}

#[test]
fn only_the_passive_pad_mirrors_the_drone() {
    let config = Config::load(&shipped_config_dir().join("alight.toml")).expect("loads");
    let mirrors: Vec<(&str, bool)> = config
        .pads
        .iter()
        .map(|(id, pad)| (id.as_str(), pad.reflects_drone_heat()))
        .collect();
    assert_eq!(
        mirrors,
        [
            ("active-ir", false),
            ("passive-ir", true),
            ("visual", false)
        ]
    );
}

#[test]
fn commit_area_must_be_reachable_on_every_fixed_lens_sensor() {
    let t = Tree::new();
    // 0.3 of the wide frame is the pad size of 1.27 of the IR frame (footprints 1.099, 0.259).
    t.edit(
        "config/policy.toml",
        "area_above = 0.0325",
        "area_above = 0.3",
    );
    let file = t.path("config/policy.toml");
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &file,
        "commit.area_above",
        "ir sensor would never commit",
    );
}

#[test]
fn zoom_sensor_needs_a_zoom_range() {
    let t = Tree::new();
    let file = t.path("config/cameras/h20t.toml");
    t.edit(
        "config/cameras/h20t.toml",
        "base_focal_mm = 6.83\nmin_zoom = 2.0\nmax_zoom = 23.0",
        "focal_mm = 6.83",
    );
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &file,
        "zoom",
        "zoom sensor needs",
    );
}

#[test]
fn sensor_with_two_lens_forms_is_rejected() {
    let t = Tree::new();
    let file = t.path("config/cameras/h20t.toml");
    t.edit(
        "config/cameras/h20t.toml",
        "focal_mm = 13.5",
        "focal_mm = 13.5\nmin_zoom = 1.0",
    );
    assert_error(
        &t.load_err(),
        ErrorKind::MissingKey,
        &file,
        "ir",
        "either focal_mm",
    );
}

#[test]
fn zoom_range_must_be_ordered() {
    let t = Tree::new();
    let file = t.path("config/cameras/h20t.toml");
    t.edit(
        "config/cameras/h20t.toml",
        "max_zoom = 23.0",
        "max_zoom = 1.5",
    );
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &file,
        "zoom",
        "min_zoom must be <",
    );
}

#[test]
fn calibration_is_read_and_checked() {
    let t = Tree::new();
    let calibration = "\n[ir.calibration]\nfx_px = 1120.0\nfy_px = 1121.0\ncx_px = 321.5\n\
                       cy_px = 255.0\ndistortion = [-0.1, 0.01, 0.0, 0.0, 0.0]\n";
    t.edit(
        "config/cameras/h20t.toml",
        "\n[timing]",
        &format!("{calibration}\n[timing]"),
    );
    let config = Config::load(&t.main()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        config.camera.ir.calibrations,
        [ZoomCalibration {
            zoom: 1.0,
            calibration: Calibration {
                fx_px: 1120.0,
                fy_px: 1121.0,
                cx_px: 321.5,
                cy_px: 255.0,
                distortion: [-0.1, 0.01, 0.0, 0.0, 0.0],
            }
        }]
    );
    t.edit("config/cameras/h20t.toml", "cx_px = 321.5", "cx_px = 700.0");
    let file = t.path("config/cameras/h20t.toml");
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &file,
        "ir.calibration.cx_px",
        "(0, 640)",
    );
}

#[test]
fn zoom_calibrations_name_their_factor_once_each_within_the_range() {
    let table = |zoom: &str| {
        format!(
            "\n[[zoom.calibration]]\n{zoom}fx_px = 3600.0\nfy_px = 3600.0\ncx_px = 955.0\n\
             cy_px = 545.0\ndistortion = [0.0, 0.0, 0.0, 0.0, 0.0]\n"
        )
    };
    let with = |tables: &[String]| {
        let t = Tree::new();
        t.edit(
            "config/cameras/h20t.toml",
            "\n[timing]",
            &format!("{}\n[timing]", tables.concat()),
        );
        t
    };
    let t = with(&[table("zoom = 8\n"), table("zoom = 2.0\n")]);
    let config = Config::load(&t.main()).unwrap_or_else(|e| panic!("{e}"));
    let factors: Vec<f64> = config
        .camera
        .zoom
        .calibrations
        .iter()
        .map(|c| c.zoom)
        .collect();
    assert_eq!(factors, [2.0, 8.0], "sorted");
    for (tables, kind, key, words) in [
        (
            vec![table("")],
            ErrorKind::MissingKey,
            "zoom.calibration[0].zoom",
            "which zoom factor",
        ),
        (
            vec![table("zoom = 4.0\n"), table("zoom = 4.0\n")],
            ErrorKind::OutOfRange,
            "zoom.calibration[1].zoom",
            "a second calibration at zoom factor 4",
        ),
        (
            vec![table("zoom = 30.0\n")],
            ErrorKind::OutOfRange,
            "zoom.calibration[0].zoom",
            "[2, 23]",
        ),
    ] {
        let t = with(&tables);
        let file = t.path("config/cameras/h20t.toml");
        assert_error(&t.load_err(), kind, &file, key, words);
    }
    // A fixed lens has one calibration, at no zoom factor.
    let t = Tree::new();
    t.edit(
        "config/cameras/h20t.toml",
        "\n[timing]",
        "\n[wide.calibration]\nzoom = 1.0\nfx_px = 1380.0\nfy_px = 1380.0\ncx_px = 955.0\n\
         cy_px = 545.0\ndistortion = [0.0, 0.0, 0.0, 0.0, 0.0]\n\n[timing]",
    );
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &t.path("config/cameras/h20t.toml"),
        "wide.calibration.zoom",
        "fixed lens",
    );
}

#[test]
fn staleness_limit_must_exceed_a_control_period() {
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "staleness_limit_ms = 500",
        "staleness_limit_ms = 20",
    );
    let e = t.load_err();
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        &t.main(),
        "control.staleness_limit_ms",
        "[50, ",
    );
}

#[test]
fn detector_settings_are_checked() {
    let t = Tree::new();
    t.edit("config/alight.toml", "max_hamming = 1", "max_hamming = 4");
    let e = t.load_err();
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        &t.main(),
        "detector.max_hamming",
        "[0, 3]",
    );
}

#[test]
fn listen_address_must_parse() {
    let t = Tree::new();
    t.edit("config/alight.toml", "\"127.0.0.1:8080\"", "\"localhost\"");
    let e = t.load_err();
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        &t.main(),
        "api.listen",
        "`localhost`",
    );
}

#[test]
fn token_override_replaces_the_file_token() {
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "# token = \"change-me\"",
        "token = \"from-file\"",
    );
    let c = Config::load(&t.main()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.service.api.token.as_deref(), Some("from-file"));
    let c = Config::load_with_token(&t.main(), Some("from-env".into()))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.service.api.token.as_deref(), Some("from-env"));
    let e = Config::load_with_token(&t.main(), Some("has space".into())).expect_err("bad token");
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        Path::new("environment"),
        "ALIGHT_TOKEN",
        "printable ASCII",
    );
    let shown = api_as_toml(&c);
    assert!(
        !shown.contains("from-env"),
        "the token is never serialized: {shown}"
    );
}

/// The API settings as TOML, to show what a serialized config contains.
fn api_as_toml(c: &Config) -> String {
    toml::to_string(&c.service.api).expect("serialize api")
}

#[test]
fn read_only_auth_needs_a_token() {
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "read_only_needs_auth = false",
        "read_only_needs_auth = true",
    );
    let e = t.load_err();
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        &t.main(),
        "api.read_only_needs_auth",
        "no token",
    );
    assert!(Config::load_with_token(&t.main(), Some("tok".into())).is_ok());
}

#[test]
fn tls_needs_both_files_resolved_against_the_root() {
    for (cert, key, missing) in [(true, false, "api.tls_key"), (false, true, "api.tls_cert")] {
        let t = Tree::new();
        if cert {
            t.edit(
                "config/alight.toml",
                "# tls_cert = \"/etc/alight/tls/cert.pem\"",
                "tls_cert = \"tls/cert.pem\"",
            );
        }
        if key {
            t.edit(
                "config/alight.toml",
                "# tls_key = \"/etc/alight/tls/key.pem\"",
                "tls_key = \"tls/key.pem\"",
            );
        }
        let e = t.load_err();
        assert_error(&e, ErrorKind::OutOfRange, &t.main(), missing, "is missing");
    }
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "# tls_cert = \"/etc/alight/tls/cert.pem\"",
        "tls_cert = \"tls/cert.pem\"",
    );
    t.edit(
        "config/alight.toml",
        "# tls_key = \"/etc/alight/tls/key.pem\"",
        "tls_key = \"/abs/key.pem\"",
    );
    let c = Config::load(&t.main()).unwrap_or_else(|e| panic!("{e}"));
    let tls = c.service.api.tls.expect("TLS files");
    assert_eq!(tls.cert, c.root.join("tls/cert.pem"));
    assert_eq!(tls.key, std::path::PathBuf::from("/abs/key.pem"));
}

#[test]
fn a_viewer_token_must_differ_from_the_operators() {
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "# token = \"change-me\"",
        "token = \"same-token-0123456789\"",
    );
    t.edit(
        "config/alight.toml",
        "# viewer_token = \"change-me-too\"",
        "viewer_token = \"same-token-0123456789\"",
    );
    let e = t.load_err();
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        &t.main(),
        "api.viewer_token",
        "operator's token",
    );
    // The same from the environment.
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "# viewer_token = \"change-me-too\"",
        "viewer_token = \"same-token-0123456789\"",
    );
    let e = Config::load_with_token(&t.main(), Some("same-token-0123456789".into())).unwrap_err();
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        std::path::Path::new("environment"),
        "ALIGHT_TOKEN",
        "viewer token",
    );
    let mut c = Config::load_with_token(&t.main(), Some("env-operator-0123456789".into()))
        .expect("a different operator token from the environment");
    let e = c
        .set_viewer_token("env-operator-0123456789".into())
        .unwrap_err();
    assert_error(
        &e,
        ErrorKind::OutOfRange,
        std::path::Path::new("environment"),
        "ALIGHT_VIEWER_TOKEN",
        "operator's token",
    );
    c.set_viewer_token("env-viewer-0123456789".into())
        .expect("a viewer token");
    assert!(c.service.api.viewer_token_from_environment);
    assert!(!api_as_toml(&c).contains("env-viewer"), "never serialized");
}

#[test]
fn root_key_moves_the_base_of_relative_paths() {
    // A flat layout: alight.toml beside its files, as under /etc/alight.
    let t = Tree::new();
    let flat = t.path("flat");
    fs::rename(t.path("config"), &flat).expect("mv");
    let main = flat.join("alight.toml");
    let text = fs::read_to_string(&main)
        .expect("read")
        .replace("\"config/", "\"");
    fs::write(&main, text.replace("# root = \".\"", "root = \".\"")).expect("write");
    let c = Config::load(&main).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(c.sources.policy, flat.join("./policy.toml"));
    assert_eq!(c.service.data_dir, flat.join("./data/flights"));
}

#[test]
fn wrong_type_inside_an_array_of_tables_names_the_index() {
    let t = Tree::new();
    t.edit(
        "config/pads/visual.toml",
        "scale = 0.2\n",
        "scale = \"small\"\n",
    );
    let e = t.load_err();
    let file = t.path("config/pads/visual.toml");
    assert_error(
        &e,
        ErrorKind::WrongType,
        &file,
        "tags[1].scale",
        "invalid type",
    );
}

#[test]
fn a_stream_taller_than_its_sensor_is_refused() {
    // Square pixels: the 1920x1080 wide stream is 6.29 x 1080 / 1920 = 3.538 mm high on the
    // sensor, so a 3.0 mm sensor cannot hold it.
    let t = Tree::new();
    let file = t.path("config/cameras/h20t.toml");
    t.edit(
        "config/cameras/h20t.toml",
        "sensor_height_mm = 4.71",
        "sensor_height_mm = 3.0",
    );
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &file,
        "wide.sensor_height_mm",
        "3.538 mm",
    );
}

#[test]
fn the_recorder_budget_is_checked_and_required() {
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "max_total_mb = 2000",
        "max_total_mb = 0",
    );
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &t.main(),
        "recorder.max_total_mb",
        "[1, 1000000000]",
    );
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "min_free_mb = 500",
        "min_free_mb = -1",
    );
    let e = t.load_err();
    assert_eq!(e.file, t.main());
    assert!(e.to_string().contains("min_free_mb"), "{e}");
    let t = Tree::new();
    t.edit("config/alight.toml", "min_free_mb = 500\n", "");
    let e = t.load_err();
    assert_eq!(e.file, t.main());
    assert!(e.to_string().contains("min_free_mb"), "{e}");
}

#[test]
fn the_live_view_latency_and_the_detection_ages_are_checked() {
    let t = Tree::new();
    t.edit(
        "config/alight.toml",
        "liveview_latency_ms = 250",
        "liveview_latency_ms = 2500",
    );
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &t.main(),
        "control.liveview_latency_ms",
        "[0, 2000]",
    );

    let t = Tree::new();
    t.edit(
        "config/policy.toml",
        "detection_max_age_s = 2.0",
        "detection_max_age_s = 0.5",
    );
    let policy = t.path("config/policy.toml");
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &policy,
        "timeouts.detection_max_age_s",
        "[1, 600]",
    );
}

#[test]
fn the_descent_cone_is_wider_than_the_alignment_cone() {
    let t = Tree::new();
    t.edit(
        "config/policy.toml",
        "descent_cone_deg = 8.0",
        "descent_cone_deg = 2.0",
    );
    let policy = t.path("config/policy.toml");
    assert_error(
        &t.load_err(),
        ErrorKind::OutOfRange,
        &policy,
        "thresholds.descent_cone_deg",
        "(2, 90)",
    );
}
