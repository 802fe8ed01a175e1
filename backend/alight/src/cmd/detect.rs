//! `alight detect IMAGE...`: run the AprilTag detector on image files and print what it finds.

use alight_core::{DetectorSettings, TagFamily};
use alight_vision::ImageDetector;
use clap::ValueEnum;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

/// Detect AprilTags in images (JPEG, PNG, ...). Coordinates are the C library's: pixel i spans
/// [i, i + 1], corners in the library's order, so the output compares directly with
/// libapriltag's own tools.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Image files.
    #[arg(required = true)]
    images: Vec<PathBuf>,
    /// Tag family (tag36h11, tag25h9, tag16h5, tagCircle21h7, tagCircle49h12, tagCustom48h12,
    /// tagStandard41h12, tagStandard52h13).
    #[arg(long, default_value = "tag36h11", value_parser = parse_family)]
    family: TagFamily,
    /// Invert the image first (a heated tag in an IR frame is bright).
    #[arg(long)]
    invert: bool,
    /// quad_decimate: detect quads on an image decimated by this factor (>= 1).
    #[arg(long, default_value_t = 2.0)]
    decimate: f32,
    /// refine_edges: snap quad edges to strong gradients.
    #[arg(long, value_enum, default_value_t = OnOff::Off)]
    refine_edges: OnOff,
    /// Worker threads.
    #[arg(long, default_value_t = 1)]
    threads: u32,
    /// Most bits a decode may correct (0..=3). Default: 2 as in the library's own tools, or
    /// less where the family's decode table would exceed 1 GiB (tagCustom48h12: 1).
    #[arg(long)]
    max_hamming: Option<u32>,
    /// Print one JSON line per image instead of a table.
    #[arg(long)]
    json: bool,
}

pub fn parse_family(name: &str) -> Result<TagFamily, String> {
    TagFamily::from_name(name).ok_or_else(|| {
        let known: Vec<&str> = TagFamily::ALL.iter().map(|f| f.name()).collect();
        format!("unknown family {name:?}; one of {}", known.join(", "))
    })
}

/// The most bits (up to the library tools' 2) whose decode table fits the vision crate's limit.
fn default_max_hamming(family: TagFamily) -> u32 {
    (0..=2)
        .rev()
        .find(|&h| {
            alight_vision::family_decode_table_bytes(family, h)
                .is_ok_and(|b| b <= alight_vision::MAX_DECODE_TABLE_BYTES)
        })
        .unwrap_or(0)
}

pub fn run(args: Args) -> ExitCode {
    let settings = DetectorSettings {
        quad_decimate: args.decimate,
        refine_edges: args.refine_edges == OnOff::On,
        threads: args.threads,
        max_hamming: args
            .max_hamming
            .unwrap_or_else(|| default_max_hamming(args.family)),
        ..DetectorSettings::default()
    };
    let mut detector = match ImageDetector::new(args.family, &settings, args.invert) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("alight detect: {e}");
            return ExitCode::from(2);
        }
    };
    let mut failed = 0usize;
    for path in &args.images {
        match detector.detect_file(path) {
            Ok(report) if args.json => println!("{}", report.to_json()),
            Ok(report) => print!("{}", report.to_table()),
            Err(e) => {
                eprintln!("alight detect: {e}");
                failed += 1;
            }
        }
    }
    if failed > 0 {
        eprintln!(
            "alight detect: {failed} of {} image(s) failed",
            args.images.len()
        );
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
