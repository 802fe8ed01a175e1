//! AprilTag detector settings (SPEC §6), shared by the config, the vision crate and the
//! simulator. Plain values: the detector itself lives in `alight-vision`.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DetectorSettings {
    /// Detect quads on an image decimated by this factor, >= 1 (flight-tested: 2).
    pub quad_decimate: f32,
    /// Gaussian blur sigma applied before quad detection, >= 0 (flight-tested: 0).
    pub quad_sigma: f32,
    /// Snap quad edges to strong gradients (flight-tested: off).
    pub refine_edges: bool,
    /// Sharpening of decoded images, >= 0 (library default 0.25).
    pub decode_sharpening: f64,
    /// Worker threads, >= 1 (flight-tested: 4).
    pub threads: u32,
    /// Reject tags decoded with more than this many corrected bits (0..=3).
    pub max_hamming: u32,
}

impl Default for DetectorSettings {
    fn default() -> Self {
        DetectorSettings {
            quad_decimate: 2.0,
            quad_sigma: 0.0,
            refine_edges: false,
            decode_sharpening: 0.25,
            threads: 4,
            max_hamming: 1,
        }
    }
}
