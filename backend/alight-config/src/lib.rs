//! alight's configuration, in two stages (STYLE.md): raw serde structs that mirror the TOML
//! files (`deny_unknown_fields`, so a typo is an error), then one validated [`Config`] built once
//! at start-up that checks every range and cross-reference and fails fast with a
//! [`ConfigError`] naming the file, the key and the reason.
//!
//! # Files
//! - `config/alight.toml`: the service (selected pad, control rate, staleness limit, pilot
//!   override, detector settings, API, flight-log directory) and the paths of the others.
//! - `config/cameras/<name>.toml`: the camera's sensors, timing and `[gimbal]` limits.
//! - `config/pads/<id>.toml`: one pad each; the pad's id is the file stem.
//! - `config/policy.toml`: every parameter of the landing policy (SPEC §5).
//!
//! # Relative paths
//! Relative paths in `alight.toml` (`camera`, `pads_dir`, `policy`, `data_dir`) resolve against
//! one root: the parent of the directory holding `alight.toml`, so `config/alight.toml` names
//! `config/policy.toml` and `data/flights` from the repository root wherever alight is started.
//! A config kept elsewhere (say `/etc/alight/alight.toml` with its files beside it) sets
//! `root = "."`; `root` itself is relative to the directory holding `alight.toml`.
//!
//! # Layout
//! - [`error`]: [`ConfigError`], [`ErrorKind`] and [`load_toml`], the reader every file goes
//!   through (also for other crates' TOML files).
//! - [`service`]: `alight.toml` -> [`ServiceConfig`], [`DetectorSettings`], file references.
//! - [`camera`]: a camera file -> [`CameraRig`], [`CameraTiming`], [`GimbalLimits`].
//! - [`gimbal`]: the gimbal limits type, [`GimbalLimits`].
//! - [`pad`]: a pad file -> [`PadLayout`]; a directory of them.
//! - [`policy`]: `policy.toml` -> [`PolicyParams`].
//! - [`secret`]: whether a file holding secrets is open to other users.
//! - `check`: the range checks and their wording.

pub mod camera;
pub mod check;
pub mod error;
pub mod gimbal;
pub mod pad;
pub mod policy;
pub mod secret;
pub mod service;

pub use camera::CameraTiming;
pub use check::Checker;
pub use error::{load_toml, parse_toml, ConfigError, ErrorKind};
pub use gimbal::GimbalLimits;
pub use service::{
    ApiConfig, RecorderConfig, ServiceConfig, TlsFiles, TOKEN_ENV, VIEWER_TOKEN_ENV,
};

use alight_core::{CameraRig, CommitPoints, DetectorSettings, PadLayout, PolicyParams};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Where each part of the configuration was read from.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sources {
    pub service: PathBuf,
    pub camera: PathBuf,
    pub pads_dir: PathBuf,
    pub policy: PathBuf,
}

/// The whole validated configuration, built once at start-up by [`Config::load`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Config {
    /// The directory relative paths resolved against.
    pub root: PathBuf,
    pub sources: Sources,
    pub service: ServiceConfig,
    pub camera: CameraRig,
    pub camera_timing: CameraTiming,
    pub gimbal: GimbalLimits,
    /// Every pad of the pads directory, by id (file stem).
    pub pads: BTreeMap<String, PadLayout>,
    /// The id of the pad to land on; a key of `pads`.
    pub selected_pad: String,
    pub policy: PolicyParams,
    pub detector: DetectorSettings,
}

impl Config {
    /// Loads and validates `alight.toml` and every file it names. Reads no environment: see
    /// [`Config::load_with_env`].
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        Config::load_with_token(path, None)
    }

    /// [`Config::load`], then the tokens from the environment, when set: `ALIGHT_TOKEN` replaces
    /// `api.token`, `ALIGHT_VIEWER_TOKEN` replaces `api.viewer_token`.
    pub fn load_with_env(path: &Path) -> Result<Config, ConfigError> {
        let mut config = Config::load_with_token(path, std::env::var(TOKEN_ENV).ok())?;
        if let Ok(viewer) = std::env::var(VIEWER_TOKEN_ENV) {
            config.set_viewer_token(viewer)?;
        }
        Ok(config)
    }

    /// Replace `api.viewer_token` with the value of `ALIGHT_VIEWER_TOKEN`; errors in it are
    /// reported as that key of `environment`.
    pub fn set_viewer_token(&mut self, viewer: String) -> Result<(), ConfigError> {
        let env = Path::new("environment");
        service::check_token(&viewer, env, VIEWER_TOKEN_ENV)?;
        let api = &mut self.service.api;
        if api.token.as_ref() == Some(&viewer) {
            return Err(ConfigError::new(
                ErrorKind::OutOfRange,
                env,
                VIEWER_TOKEN_ENV,
                "is the operator's token: a viewer token must differ, or it could command",
            ));
        }
        api.viewer_token = Some(viewer);
        api.viewer_token_from_environment = true;
        Ok(())
    }

    /// [`Config::load`] with `token_override` (when `Some`) replacing `api.token`; it is the value
    /// of `ALIGHT_TOKEN`, and errors in it are reported as key `ALIGHT_TOKEN` of `environment`.
    pub fn load_with_token(
        path: &Path,
        token_override: Option<String>,
    ) -> Result<Config, ConfigError> {
        let raw: service::RawService = load_toml(path)?;
        let mut sf = raw.validate(path)?;

        if let Some(token) = token_override {
            service::check_token(&token, Path::new("environment"), TOKEN_ENV)?;
            if sf.service.api.viewer_token.as_ref() == Some(&token) {
                return Err(ConfigError::new(
                    ErrorKind::OutOfRange,
                    Path::new("environment"),
                    TOKEN_ENV,
                    "is api.viewer_token: the operator's token must differ from the viewer token",
                ));
            }
            sf.service.api.token = Some(token);
            sf.service.api.token_from_environment = true;
        }
        if sf.service.api.read_only_needs_auth && sf.service.api.token.is_none() {
            return Err(ConfigError::new(
                ErrorKind::OutOfRange,
                path,
                "api.read_only_needs_auth",
                format!("is true but there is no token (set api.token or {TOKEN_ENV})"),
            ));
        }

        let camera_file = referenced_file(&sf.camera, path, "camera", "camera file")?;
        let raw_camera: camera::RawCamera = load_toml(&camera_file)?;
        let cam = raw_camera.validate(&camera_file)?;

        if !sf.pads_dir.is_dir() {
            return Err(ConfigError::new(
                ErrorKind::MissingReference,
                path,
                "pads_dir",
                format!("no pads directory {}", sf.pads_dir.display()),
            ));
        }
        let pads = pad::load_pads_dir(&sf.pads_dir, path, "pads_dir")?;
        if !pads.contains_key(&sf.pad) {
            let have: Vec<&str> = pads.keys().map(String::as_str).collect();
            return Err(ConfigError::new(
                ErrorKind::MissingReference,
                path,
                "pad",
                format!(
                    "no pad `{}` in {} (pads there: {})",
                    sf.pad,
                    sf.pads_dir.display(),
                    if have.is_empty() {
                        "none".to_string()
                    } else {
                        have.join(", ")
                    }
                ),
            ));
        }

        let policy_file = referenced_file(&sf.policy, path, "policy", "policy file")?;
        let policy = load_policy(&policy_file, &cam.gimbal, &cam.rig)?;

        Ok(Config {
            root: sf.root,
            sources: Sources {
                service: path.to_path_buf(),
                camera: camera_file,
                pads_dir: sf.pads_dir,
                policy: policy_file,
            },
            service: sf.service,
            camera: cam.rig,
            camera_timing: cam.timing,
            gimbal: cam.gimbal,
            pads,
            selected_pad: sf.pad,
            policy,
            detector: sf.detector,
        })
    }

    /// The pad to land on. `Some` for every `Config` built by [`Config::load`].
    pub fn selected(&self) -> Option<&PadLayout> {
        self.pads.get(&self.selected_pad)
    }
}

/// A policy file, checked for a camera with `gimbal`'s limits and `rig`'s sensors (as
/// [`Config::load`] checks the one the service names; `alight replay --policy` reads another).
pub fn load_policy(
    path: &Path,
    gimbal: &GimbalLimits,
    rig: &CameraRig,
) -> Result<PolicyParams, ConfigError> {
    let raw: policy::RawPolicy = load_toml(path)?;
    let policy = raw.validate(path, gimbal)?;
    check_commit_reachable(&policy, rig, path)?;
    Ok(policy)
}

/// `commit.area_above` is a fraction of the wide frame, carried to the other sensors by their
/// fields of view ([`CommitPoints`]): on a fixed-lens sensor (wide, IR) it must stay below the
/// largest fraction a square pad wholly in that frame can fill, or landing on it never commits.
fn check_commit_reachable(
    policy: &PolicyParams,
    rig: &CameraRig,
    policy_file: &Path,
) -> Result<(), ConfigError> {
    let points = CommitPoints::derive(rig, &policy.commit);
    for model in [&rig.wide, &rig.ir] {
        let side = f64::from(model.width_px.min(model.height_px));
        let largest = side * side / model.frame_area_px();
        let needed = points.area_above(model.sensor, 1.0);
        // Both finite: area_above is checked to lie in (0, 1) and the sensors' sizes positive.
        if needed >= largest {
            return Err(ConfigError::new(
                ErrorKind::OutOfRange,
                policy_file,
                "commit.area_above",
                format!(
                    "is {needed:.3} of the {} frame (the same pad size as {} of the wide \
                     frame), more than the {largest:.3} a pad wholly in that frame can fill: \
                     landing on the {} sensor would never commit",
                    model.sensor, policy.commit.area_above, model.sensor
                ),
            ));
        }
    }
    Ok(())
}

/// A file named by `key` of `referenced_by`; a missing one is a reference error there.
fn referenced_file(
    file: &Path,
    referenced_by: &Path,
    key: &str,
    what: &str,
) -> Result<PathBuf, ConfigError> {
    if file.is_file() {
        Ok(file.to_path_buf())
    } else {
        Err(ConfigError::new(
            ErrorKind::MissingReference,
            referenced_by,
            key,
            format!("no {what} {}", file.display()),
        ))
    }
}
