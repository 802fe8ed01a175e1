//! `alight check-config`: load and validate the configuration, print a summary. Any
//! configuration error goes to stderr with its file, key and reason, and the exit code is 2.

use alight_config::{Config, TOKEN_ENV};
use alight_core::{CommitPoints, FocalLength, SensorModel};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

/// Exit code for an invalid configuration (1 stays for other failures, clap uses 2 for usage
/// errors too: both mean "fix what you gave me").
const EXIT_INVALID_CONFIG: u8 = 2;

#[derive(clap::Args)]
pub struct Args {
    /// The service configuration file.
    #[arg(long, default_value = "config/alight.toml")]
    pub config: PathBuf,
    /// Print the whole validated configuration as JSON instead of the summary (the token is
    /// never printed).
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> ExitCode {
    let config = match Config::load_with_env(&args.config) {
        Ok(c) => {
            tracing::debug!(config = %args.config.display(), "configuration loaded");
            c
        }
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_INVALID_CONFIG);
        }
    };
    if args.json {
        match serde_json::to_string_pretty(&config) {
            Ok(text) => println!("{text}"),
            Err(e) => {
                eprintln!("error: cannot serialize the configuration: {e}");
                return ExitCode::FAILURE;
            }
        }
    } else {
        print!("{}", summary(&config));
    }
    ExitCode::SUCCESS
}

/// A human-readable summary of a validated configuration.
fn summary(c: &Config) -> String {
    let mut out = String::new();
    // Writing to a String cannot fail; the results are ignored for that reason.
    let _ = writeln!(out, "configuration OK: {}", c.sources.service.display());
    let _ = writeln!(out, "  root          {}", show_dir(&c.root));
    let _ = writeln!(
        out,
        "  camera        {} ({})",
        c.camera.name,
        c.sources.camera.display()
    );
    for s in [&c.camera.wide, &c.camera.zoom, &c.camera.ir] {
        let _ = writeln!(out, "    {}", sensor_line(s));
    }
    let g = &c.gimbal;
    let _ = writeln!(
        out,
        "    gimbal pitch [{}, {}] deg, yaw [{}, {}] deg, max {} deg/s",
        g.pitch_min_deg, g.pitch_max_deg, g.yaw_min_deg, g.yaw_max_deg, g.max_rate_dps
    );
    let _ = writeln!(
        out,
        "  pads          {} ({})",
        c.pads.len(),
        c.sources.pads_dir.display()
    );
    for (id, pad) in &c.pads {
        let mark = if *id == c.selected_pad { "*" } else { " " };
        let tags: Vec<String> = pad
            .tags
            .iter()
            .map(|t| format!("{} {} x{}", t.family, t.id, t.scale))
            .collect();
        let _ = writeln!(
            out,
            "   {mark}{id:<12} {} sensor, {}",
            pad.sensor,
            tags.join(", ")
        );
    }
    let _ = writeln!(out, "  policy        {}", c.sources.policy.display());
    let p = &c.policy;
    let commit = CommitPoints::derive(&c.camera, &p.commit);
    let _ = writeln!(
        out,
        "    zoom band [{}, {}], commit below Z {} above S_p {} of the wide frame ({:.3} of the IR frame)",
        p.zoom.area_low,
        p.zoom.area_high,
        p.commit.zoom_below,
        p.commit.area_above,
        commit.ir_area_above
    );
    let s = &c.service;
    let _ = writeln!(
        out,
        "  control       {} Hz, stale after {} ms, pilot override above {} of stick range",
        s.control_rate_hz,
        s.staleness_limit.as_millis(),
        s.pilot_override_fraction
    );
    let d = &c.detector;
    let _ = writeln!(
        out,
        "  detector      decimate {}, sigma {}, refine edges {}, {} threads, max hamming {}",
        d.quad_decimate, d.quad_sigma, d.refine_edges, d.threads, d.max_hamming
    );
    let api = &s.api;
    let auth = match (&api.token, api.read_only_needs_auth) {
        (None, _) => format!(
            "commands need a token made for each run (set api.token or {TOKEN_ENV} to choose one)"
        ),
        (Some(_), false) => "token required for commands".to_string(),
        (Some(_), true) => "token required for every endpoint".to_string(),
    };
    let viewer = if api.viewer_token.is_some() {
        ", a viewer token"
    } else {
        ""
    };
    let transport = match (&api.tls, api.allow_plain_http) {
        (Some(tls), _) => format!("HTTPS with {}", tls.cert.display()),
        (None, false) => "plain HTTP on loopback only".to_string(),
        (None, true) => "plain HTTP on any address".to_string(),
    };
    let _ = writeln!(
        out,
        "  api           {}, {transport}, {auth}{viewer}",
        api.listen
    );
    let _ = writeln!(
        out,
        "  flight logs   {}, at most {} MB, keeping {} MB free",
        show_dir(&s.data_dir),
        s.recorder.max_total_bytes / 1_000_000,
        s.recorder.min_free_bytes / 1_000_000
    );
    out
}

fn sensor_line(s: &SensorModel) -> String {
    let (lo, hi) = s.zoom_range();
    let (u_lo, v_lo) = s.fov_deg(lo);
    let lens = match s.focal {
        FocalLength::Fixed { focal_mm } => format!("{focal_mm} mm"),
        FocalLength::Zoom { base_focal_mm, .. } => format!("{base_focal_mm} mm x Z {lo}..{hi}"),
    };
    let fov = if hi > lo {
        let (u_hi, v_hi) = s.fov_deg(hi);
        format!("FOV {u_lo:.1}x{v_lo:.1} .. {u_hi:.2}x{v_hi:.2} deg")
    } else {
        format!("FOV {u_lo:.1}x{v_lo:.1} deg")
    };
    let cal = if s.is_calibrated() {
        let at = |z: f64| match s.focal {
            FocalLength::Zoom { .. } => format!(" at Z {z}"),
            FocalLength::Fixed { .. } => String::new(),
        };
        let lines: Vec<String> = s
            .calibrations
            .iter()
            .map(|m| {
                let c = m.calibration;
                format!(
                    "\n          calibrated{}: fx {:.1} fy {:.1} cx {:.1} cy {:.1} px, k1 {:.4}",
                    at(m.zoom),
                    c.fx_px,
                    c.fy_px,
                    c.cx_px,
                    c.cy_px,
                    c.distortion[0],
                )
            })
            .collect();
        let between = match (s.focal, s.calibrations.len()) {
            (FocalLength::Fixed { .. }, _) => "",
            (FocalLength::Zoom { .. }, 1) => {
                "\n          (one factor: its focal lengths scaled by the zoom ratio at others)"
            }
            (FocalLength::Zoom { .. }, _) => {
                "\n          (interpolated between the factors; scaled by the zoom ratio beyond them)"
            }
        };
        format!("{}{between}", lines.concat())
    } else {
        "\n          not calibrated: the data sheet's model (square pixels, axis at the \
         centre, no distortion); see deploy/FLYING.md, \"Calibrating the camera\""
            .to_string()
    };
    format!(
        "{:<5} {}x{} px, {lens}, {fov}{cal}",
        s.sensor.as_str(),
        s.width_px,
        s.height_px
    )
}

/// A directory for display: the empty path (the working directory) shows as `.`.
fn show_dir(p: &std::path::Path) -> String {
    if p.as_os_str().is_empty() {
        ".".to_string()
    } else {
        p.display().to_string()
    }
}
