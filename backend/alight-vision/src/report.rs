//! `alight detect`'s work, as a library: detect every tag of one family in an image file and
//! report it as one JSON line or a short table.
//!
//! Coordinates in the report are the C library's (pixel `i` spans `[i, i + 1]`, so a pixel's
//! centre is at `i + 0.5`), and the corners come in the library's order, so the output
//! compares directly with the library's own tools and reference files. (alight's API, e.g.
//! [`TagDetection`], uses OpenCV's pixel-centre convention; see
//! [`crate::library_to_opencv_px`].)

use crate::detector::{opencv_to_library_px, Detector, TagDetection};
use crate::image::load_gray;
use crate::{mat_gray_view, VisionError};
use alight_core::{DetectorSettings, TagFamily};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use std::time::{Duration, Instant};

/// One image's detections, serialized as the CLI's JSON line.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImageReport {
    pub image: String,
    pub width: u32,
    pub height: u32,
    /// Detection time in milliseconds (decoding the file excluded).
    pub ms: f64,
    pub detections: Vec<DetectionReport>,
}

/// One tag, in the C library's coordinates and corner order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DetectionReport {
    pub id: u32,
    pub family: String,
    pub center: [f64; 2],
    pub corners: [[f64; 2]; 4],
    pub margin: f64,
    pub hamming: u32,
}

impl DetectionReport {
    pub fn from_tag(tag: &TagDetection) -> DetectionReport {
        DetectionReport {
            id: tag.id,
            family: tag.family.name().to_string(),
            center: opencv_to_library_px(tag.center_px),
            corners: tag.corners_px.map(opencv_to_library_px),
            margin: tag.margin,
            hamming: tag.hamming,
        }
    }
}

impl ImageReport {
    /// The JSON line (no trailing newline).
    pub fn to_json(&self) -> String {
        // Serializing plain numbers and strings cannot fail; NaN (never produced by the
        // library) would become `null`.
        serde_json::to_string(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// A short human-readable table.
    pub fn to_table(&self) -> String {
        let mut s = format!(
            "{}: {}x{}, {} tag(s) in {:.1} ms\n",
            self.image,
            self.width,
            self.height,
            self.detections.len(),
            self.ms
        );
        if !self.detections.is_empty() {
            let _ = writeln!(
                s,
                "  {:>5}  {:<16}  {:>18}  {:>7}  {:>7}",
                "id", "family", "center (u, v)", "margin", "hamming"
            );
        }
        for d in &self.detections {
            let _ = writeln!(
                s,
                "  {:>5}  {:<16}  {:>8.2}, {:>8.2}  {:>7.1}  {:>7}",
                d.id, d.family, d.center[0], d.center[1], d.margin, d.hamming
            );
        }
        s
    }
}

/// Detects every tag of one family in image files, one detector reused across images.
pub struct ImageDetector {
    detector: Detector,
    invert: bool,
}

impl ImageDetector {
    /// `invert`: detect on `255 - v` (a heated IR tag).
    pub fn new(
        family: TagFamily,
        settings: &DetectorSettings,
        invert: bool,
    ) -> Result<ImageDetector, VisionError> {
        Ok(ImageDetector {
            detector: Detector::for_family(family, settings)?,
            invert,
        })
    }

    /// Load `path` (JPEG, PNG, anything OpenCV decodes) and detect.
    pub fn detect_file(&mut self, path: &Path) -> Result<ImageReport, VisionError> {
        let gray = load_gray(path)?;
        let view = mat_gray_view(&gray)?;
        let start = Instant::now();
        let tags = self.detector.detect_tags(view, self.invert)?;
        let elapsed = start.elapsed();
        Ok(ImageReport {
            image: path.display().to_string(),
            width: view.width,
            height: view.height,
            ms: duration_ms(elapsed),
            detections: tags.iter().map(DetectionReport::from_tag).collect(),
        })
    }
}

fn duration_ms(d: Duration) -> f64 {
    (d.as_secs_f64() * 1e6).round() / 1e3
}

/// One line of a reference detection file (the AprilTag project's test photographs,
/// `tests/data/apriltag-photos`): a tag id and its four corners, in the library's pixel
/// convention.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceDetection {
    pub id: u32,
    pub corners: [[f64; 2]; 4],
}

/// Parse a reference detection file: `id, (u v), (u v), (u v), (u v)` per line, blank lines
/// skipped; the error names the line and what is wrong with it.
pub fn parse_reference_detections(text: &str) -> Result<Vec<ReferenceDetection>, String> {
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|line| {
            let (id, rest) = line.split_once(',').ok_or(format!("no id in `{line}`"))?;
            let nums = rest
                .split(|c: char| c == '(' || c == ')' || c == ',' || c.is_whitespace())
                .filter(|s| !s.is_empty())
                .map(|s| s.parse::<f64>().map_err(|e| format!("`{line}`: {e}")))
                .collect::<Result<Vec<f64>, String>>()?;
            let [a, b, c, d, e, f, g, h] = nums[..] else {
                return Err(format!("`{line}`: {} numbers, not 8", nums.len()));
            };
            Ok(ReferenceDetection {
                id: id.trim().parse().map_err(|e| format!("`{line}`: {e}"))?,
                corners: [[a, b], [c, d], [e, f], [g, h]],
            })
        })
        .collect()
}

#[cfg(test)]
mod reference_tests {
    use super::*;

    #[test]
    fn reference_lines_parse_and_bad_lines_are_named() {
        let r = parse_reference_detections(
            "3, (1 2), (3 4), (5 6), (7 8)\n\n12,(0 0),(1 0),(1 1),(0 1)\n",
        )
        .expect("parses");
        assert_eq!(r.len(), 2);
        assert_eq!((r[0].id, r[0].corners[3]), (3, [7.0, 8.0]));
        assert_eq!(r[1].corners[1], [1.0, 0.0]);
        let e = parse_reference_detections("4, (1 2), (3 4)").unwrap_err();
        assert!(e.contains("4 numbers"), "{e}");
        assert!(parse_reference_detections("x, (1 2), (3 4), (5 6), (7 8)").is_err());
    }
}
