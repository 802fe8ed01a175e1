//! `alight calibrate`: measure a camera from views of a chessboard or an AprilTag grid
//! (OpenCV's calib3d, through `alight_vision::calibrate`) in images or video clips, print the
//! result, and optionally write it into a camera file's `[<sensor>.calibration]` table (on the
//! zoom sensor, the table of one zoom factor).

use alight_config::camera::{with_calibration, MeasuredCalibration};
use alight_core::Sensor;
use alight_vision::calibrate::{residual_plot, RejectedView};
use alight_vision::{
    AprilGrid, CalibrationFlags, CalibrationReport, Calibrator, Chessboard, Rejection, Target,
};
use clap::ValueEnum;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Image files a directory argument contributes (by extension, case-insensitive).
const IMAGE_EXTENSIONS: [&str; 9] = [
    "jpg", "jpeg", "png", "bmp", "tif", "tiff", "pgm", "ppm", "webp",
];
/// Video files (by extension), read with libavformat / libavcodec.
const VIDEO_EXTENSIONS: [&str; 8] = ["mp4", "mov", "mkv", "avi", "h264", "264", "h265", "hevc"];

/// Below this field of view across, deg, the views cannot place the principal point (the
/// simulator's zoom lens: within 3 std devs at 10 deg, 7 off at 5 deg, left at the start at 2.7).
const NARROW_DEG: f64 = 10.0;

/// Whether `path` names a video file (by its extension).
pub fn is_video(path: &Path) -> bool {
    has_extension(path, &VIDEO_EXTENSIONS)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SensorArg {
    Wide,
    Zoom,
    Ir,
}

impl From<SensorArg> for Sensor {
    fn from(s: SensorArg) -> Sensor {
        match s {
            SensorArg::Wide => Sensor::Wide,
            SensorArg::Zoom => Sensor::Zoom,
            SensorArg::Ir => Sensor::Ir,
        }
    }
}

/// Calibrate a camera from images of a chessboard or an AprilTag grid (OpenCV's
/// calibrateCamera). Prints the
/// intrinsics, the distortion (OpenCV's order: k1, k2, p1, p2, k3[, k4, k5, k6]), the RMS
/// reprojection error, each view's error and the views left out and why.
#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("target").required(true).args(["chessboard", "aprilgrid"])))]
pub struct Args {
    /// Image files, directories of them (read in name order), or video files (MP4, MKV, raw
    /// H.264 / H.265, ...: decoded with libavcodec, one picture per --every).
    #[arg(required = true, value_name = "IMAGE|DIR|VIDEO")]
    inputs: Vec<PathBuf>,
    /// From a video: the clip time between two pictures taken as views, s (a clip filmed
    /// while the target is moved slowly gives a view per second).
    #[arg(long, value_name = "S", default_value = "1", value_parser = parse_every)]
    every: std::time::Duration,
    /// A chessboard target: its INNER corners, COLSxROWS (a board of 10 x 7 squares is 9x6).
    #[arg(long, value_name = "COLSxROWS", value_parser = parse_pattern, requires = "square_m")]
    chessboard: Option<(u32, u32)>,
    /// Side of one chessboard square, m.
    #[arg(long, value_name = "M")]
    square_m: Option<f64>,
    /// An AprilTag grid target: COLSxROWS tags, ids from --first-id row by row from the top
    /// left, detected with libapriltag (one printed target for calibration and landing).
    #[arg(long, value_name = "COLSxROWS", value_parser = parse_pattern, requires = "tag_m")]
    aprilgrid: Option<(u32, u32)>,
    /// Side of one grid tag's black quad, m.
    #[arg(long, value_name = "M")]
    tag_m: Option<f64>,
    /// Gap between neighbouring grid tags' quads, in quad sides.
    #[arg(long, default_value_t = 0.25)]
    spacing: f64,
    /// The grid's tag family (tag36h11, tag25h9, tagStandard41h12, ...).
    #[arg(long, default_value = "tag36h11", value_parser = super::detect::parse_family)]
    family: alight_core::TagFamily,
    /// The id of the grid's top-left tag.
    #[arg(long, default_value_t = 0)]
    first_id: u32,
    /// Keep fx / fy at 1 (CALIB_FIX_ASPECT_RATIO).
    #[arg(long)]
    fix_aspect_ratio: bool,
    /// No tangential distortion: p1 = p2 = 0 (CALIB_ZERO_TANGENT_DIST).
    #[arg(long)]
    zero_tangent: bool,
    /// Eight distortion coefficients (CALIB_RATIONAL_MODEL); cannot be written into a camera
    /// file, whose model has five.
    #[arg(long)]
    rational: bool,
    /// k3 = 0 (CALIB_FIX_K3): for a narrow lens such as the H20T's IR sensor, whose views
    /// cannot tell k2 from k3.
    #[arg(long)]
    fix_k3: bool,
    /// Print one JSON object instead of a report.
    #[arg(long)]
    json: bool,
    /// Draw the reprojection residuals across the frame into this PNG.
    #[arg(long, value_name = "PNG")]
    plot: Option<PathBuf>,
    /// Write the result into this camera file's `[<sensor>.calibration]` table (comments and
    /// every other key are kept; the file is checked before it is replaced).
    #[arg(long, value_name = "CAMERA_TOML", requires = "sensor")]
    write: Option<PathBuf>,
    /// The sensor the images are from (with --write).
    #[arg(long, value_enum)]
    sensor: Option<SensorArg>,
    /// The zoom factor the images were taken at (zoom sensor, with --write). A camera file
    /// holds one calibration per factor; alight interpolates between them.
    #[arg(long)]
    zoom: Option<f64>,
}

fn parse_pattern(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("{s:?}: expected COLSxROWS of inner corners, e.g. 9x6");
    let (c, r) = s.split_once(['x', 'X']).ok_or_else(bad)?;
    Ok((
        c.trim().parse().map_err(|_| bad())?,
        r.trim().parse().map_err(|_| bad())?,
    ))
}

fn parse_every(s: &str) -> Result<std::time::Duration, String> {
    let bad = || format!("{s:?}: expected seconds, 0 or more (e.g. 0.5)");
    let v: f64 = s.trim().parse().map_err(|_| bad())?;
    std::time::Duration::try_from_secs_f64(v).map_err(|_| bad())
}

fn has_extension(path: &Path, list: &[&str]) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| list.iter().any(|x| x.eq_ignore_ascii_case(e)))
}

/// One input of the calibration: an image file, or a video whose pictures are views.
enum Input {
    Image(PathBuf),
    Video(PathBuf),
}

/// The inputs of the arguments: files as given, directories' images in name order.
fn expand(inputs: &[PathBuf]) -> Result<Vec<Input>, String> {
    let mut files = Vec::new();
    for input in inputs {
        if input.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(input)
                .map_err(|e| format!("{}: {e}", input.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && has_extension(p, &IMAGE_EXTENSIONS))
                .collect();
            if found.is_empty() {
                return Err(format!(
                    "{}: no image files in this directory",
                    input.display()
                ));
            }
            found.sort();
            files.extend(found.into_iter().map(Input::Image));
        } else if is_video(input) {
            if !input.is_file() {
                return Err(format!("{}: no such video file", input.display()));
            }
            files.push(Input::Video(input.clone()));
        } else {
            files.push(Input::Image(input.clone()));
        }
    }
    Ok(files)
}

pub fn run(args: Args) -> ExitCode {
    match calibrate(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Usage(e)) => {
            eprintln!("alight calibrate: {e}");
            ExitCode::from(2)
        }
        Err(Failure::Calibration(e)) => {
            eprintln!("alight calibrate: {e}");
            ExitCode::FAILURE
        }
    }
}

enum Failure {
    /// Bad arguments or files: nothing was measured.
    Usage(String),
    /// The views did not give a calibration, or it could not be written.
    Calibration(String),
}

fn calibrate(args: &Args) -> Result<(), Failure> {
    let usage = |e: alight_vision::VisionError| Failure::Usage(e.to_string());
    let target = match (args.chessboard, args.square_m, args.aprilgrid, args.tag_m) {
        (Some((cols, rows)), Some(square_m), None, _) => {
            Target::Chessboard(Chessboard::new(cols, rows, square_m).map_err(usage)?)
        }
        (None, _, Some(size), Some(tag_m)) => Target::AprilGrid(
            AprilGrid::new(args.family, size, tag_m, args.spacing, args.first_id).map_err(usage)?,
        ),
        _ => {
            return Err(Failure::Usage(
                "give --chessboard with --square-m, or --aprilgrid with --tag-m".into(),
            ))
        }
    };
    if args.write.is_some() && args.rational {
        return Err(Failure::Usage(
            "--rational gives eight distortion coefficients; a camera file holds five \
             (k1, k2, p1, p2, k3): calibrate without it to --write"
                .into(),
        ));
    }
    if args.zoom.is_some() && args.write.is_none() {
        return Err(Failure::Usage("--zoom only applies with --write".into()));
    }
    let files = expand(&args.inputs).map_err(Failure::Usage)?;
    let flags = CalibrationFlags {
        fix_aspect_ratio: args.fix_aspect_ratio,
        zero_tangent: args.zero_tangent,
        rational: args.rational,
        fix_k3: args.fix_k3,
    };
    let mut calibrator =
        Calibrator::new(target, flags).map_err(|e| Failure::Calibration(e.to_string()))?;
    let images = files
        .iter()
        .filter(|f| matches!(f, Input::Image(_)))
        .count();
    let mut examined = 0usize;
    let mut progress = |name: &str, outcome: alight_vision::ViewOutcome| {
        examined += 1;
        let at = if images == files.len() {
            format!("{examined}/{images}")
        } else {
            examined.to_string()
        };
        match outcome {
            alight_vision::ViewOutcome::Found { corners } => {
                eprintln!("[{at}] {name}: {corners} corners")
            }
            alight_vision::ViewOutcome::Rejected(why) => {
                eprintln!("[{at}] {name}: rejected: {why}")
            }
        }
    };
    let failed = |e: alight_vision::VisionError| Failure::Calibration(e.to_string());
    for input in &files {
        match input {
            Input::Image(path) => {
                let name = path.display().to_string();
                let outcome = match alight_vision::load_gray(path) {
                    Ok(gray) => calibrator.add_image(&name, &gray).map_err(failed)?,
                    Err(e) => calibrator.reject(
                        &name,
                        Rejection::Unreadable {
                            reason: e.to_string(),
                        },
                    ),
                };
                progress(&name, outcome);
            }
            Input::Video(path) => {
                let mut error = None;
                let read = alight_psdk::recording::read_luma(path, args.every, &mut |f| {
                    if error.is_some() {
                        return;
                    }
                    // Each kept picture is a view, named by the clip and its time in it.
                    let name = format!("{}@{:.2}s", path.display(), f.at.as_secs_f64());
                    let outcome = alight_vision::image::gray_from_bytes(f.width, f.height, &f.luma)
                        .and_then(|gray| calibrator.add_image(&name, &gray));
                    match outcome {
                        Ok(outcome) => progress(&name, outcome),
                        Err(e) => error = Some(e),
                    }
                });
                if let Some(e) = error {
                    return Err(failed(e));
                }
                match read {
                    Ok(summary) => eprintln!(
                        "{}: {} of {} pictures taken, one per {:.2} s",
                        path.display(),
                        summary.kept,
                        summary.decoded,
                        args.every.as_secs_f64()
                    ),
                    Err(e) => {
                        let name = path.display().to_string();
                        let outcome = calibrator.reject(
                            &name,
                            Rejection::Unreadable {
                                reason: e.to_string(),
                            },
                        );
                        progress(&name, outcome);
                    }
                }
            }
        }
    }
    let report = calibrator
        .solve()
        .map_err(|e| Failure::Calibration(e.to_string()))?;
    if args.json {
        let json = serde_json::to_string(&report)
            .map_err(|e| Failure::Calibration(format!("cannot encode the result: {e}")))?;
        println!("{json}");
    } else {
        print!("{}", table(&report));
    }
    if let Some(png) = &args.plot {
        let image =
            residual_plot(&report, 20.0, 1280).map_err(|e| Failure::Calibration(e.to_string()))?;
        alight_vision::image::write_png(png, &image)
            .map_err(|e| Failure::Calibration(e.to_string()))?;
        eprintln!("residual plot: {}", png.display());
    }
    if let (Some(file), Some(sensor)) = (&args.write, args.sensor) {
        write(file, sensor.into(), args.zoom, &report)?;
        let table = match args.zoom {
            Some(z) => format!("[[{}.calibration]] at zoom {z}", Sensor::from(sensor)),
            None => format!("[{}.calibration]", Sensor::from(sensor)),
        };
        eprintln!("wrote {table} into {}", file.display());
    }
    Ok(())
}

fn write(
    file: &Path,
    sensor: Sensor,
    zoom: Option<f64>,
    r: &CalibrationReport,
) -> Result<(), Failure> {
    let calibration = r.calibration().ok_or_else(|| {
        Failure::Calibration(format!(
            "{} distortion coefficients; a camera file holds five",
            r.distortion.len()
        ))
    })?;
    let text = std::fs::read_to_string(file)
        .map_err(|e| Failure::Usage(format!("{}: {e}", file.display())))?;
    let m = MeasuredCalibration {
        sensor,
        zoom,
        width_px: r.width_px,
        height_px: r.height_px,
        calibration,
    };
    let out = with_calibration(&text, file, &m).map_err(|e| Failure::Calibration(e.to_string()))?;
    // Replace the file in one step: a crash leaves the old file or the new, never half of one.
    let tmp = file.with_extension("toml.calibrate-tmp");
    std::fs::write(&tmp, out)
        .and_then(|()| std::fs::rename(&tmp, file))
        .map_err(|e| Failure::Calibration(format!("{}: {e}", file.display())))
}

fn table(r: &CalibrationReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "image      {} x {} px", r.width_px, r.height_px);
    let _ = writeln!(s, "fx, fy     {:.3}, {:.3} px", r.fx, r.fy);
    let _ = writeln!(s, "cx, cy     {:.3}, {:.3} px", r.cx, r.cy);
    let d: Vec<String> = r.distortion.iter().map(|k| format!("{k:.6}")).collect();
    let _ = writeln!(s, "distortion [{}]", d.join(", "));
    let sd = &r.std;
    let _ = writeln!(
        s,
        "std dev    fx {:.3}, fy {:.3}, cx {:.3}, cy {:.3} px: the axis within {:.3} deg",
        sd.fx,
        sd.fy,
        sd.cx,
        sd.cy,
        r.axis_std_deg()
    );
    let across_deg = 2.0 * (f64::from(r.width_px) / (2.0 * r.fx)).atan().to_degrees();
    if across_deg < NARROW_DEG {
        let _ = writeln!(
            s,
            "warning: a lens {across_deg:.1} deg across: views this narrow show the board with \
             too little perspective to place the principal point, and OpenCV's uncertainty for \
             it means nothing (it stays near its start, the frame's centre). The focal length \
             is measured; in angle a principal point 10 px off is {:.3} deg here.",
            (10.0 / r.fx).atan().to_degrees()
        );
    }
    let _ = writeln!(
        s,
        "RMS reprojection error {:.4} px over {} view(s)",
        r.rms_px, r.views_used
    );
    for v in &r.views {
        let _ = writeln!(s, "  {:8.4} px  {}", v.rms_px, v.file);
    }
    for RejectedView { file, reason } in &r.views_rejected {
        let _ = writeln!(s, "  rejected    {file}: {reason}");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_are_cols_by_rows() {
        assert_eq!(parse_pattern("9x6"), Ok((9, 6)));
        assert_eq!(parse_pattern("7X5"), Ok((7, 5)));
        assert!(parse_pattern("9").is_err());
        assert!(parse_pattern("9x").is_err());
        assert!(parse_pattern("ax6").is_err());
    }
}
