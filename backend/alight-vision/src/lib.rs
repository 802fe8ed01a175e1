//! alight's vision: finds the selected pad in camera frames with Debian's AprilTag library
//! (libapriltag 3.3, bound directly) and OpenCV 4.6 (through the `opencv` crate), and renders
//! tags and pads from the library's own code tables for tests and the simulator.
//!
//! # Layout
//! - [`ffi`]: hand-written declarations for the parts of libapriltag alight uses, checked
//!   against the library by layout tests.
//! - [`detector`]: [`Detector`] (libapriltag on the frame's buffer) and what it returns:
//!   [`FrameDetections`], [`PadObservation`], [`TagDetection`]; the +0.5 px convention.
//! - [`image`]: OpenCV helpers: loading, colour conversion, inversion, resizing, undistortion,
//!   the video view's overlay ([`annotate`]) and [`encode_jpeg`].
//! - [`render`]: [`tag_bitmap`] and [`render_pad`].
//! - `pool`: the worker pool libapriltag 3.3 runs a detection on, alight's own, because the
//!   library's can call a task from freed memory.
//! - [`tracking`]: [`Tracker`], detection in a region of interest around the pad's predicted
//!   position, mapped back to the full frame.
//! - [`report`]: `alight detect`'s work: every tag of a family in an image file, as a JSON
//!   line or a table ([`ImageDetector`], [`ImageReport`]).
//! - [`calibrate`]: camera calibration from chessboard views with OpenCV's calib3d
//!   ([`Calibrator`], [`CalibrationReport`]), for `alight calibrate`.
//! - [`error`]: the crate's typed error, [`VisionError`].

pub mod calibrate;
pub mod detector;
pub mod error;
pub mod ffi;
pub mod image;
mod pool;
pub mod render;
pub mod report;
pub mod tracking;

pub use calibrate::{
    AprilGrid, CalibrateError, CalibrationFlags, CalibrationReport, Calibrator, Chessboard,
    Rejection, Target, ViewOutcome,
};
pub use detector::{
    family_decode_table_bytes, library_to_opencv_px, mat_gray_view, opencv_to_library_px, Detector,
    FrameDetections, GrayView, PadObservation, TagDetection, MAX_DECODE_TABLE_BYTES,
};
pub use error::VisionError;
pub use image::{annotate, encode_jpeg, load_bgr, load_gray};
pub use render::{render_pad, tag_bitmap};
pub use report::{
    parse_reference_detections, DetectionReport, ImageDetector, ImageReport, ReferenceDetection,
};
pub use tracking::{Roi, Searched, Tracker, TrackerSettings};
