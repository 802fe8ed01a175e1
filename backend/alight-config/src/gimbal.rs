//! The gimbal's mechanical facts, from the `[gimbal]` table of the camera file.

use crate::check::Checker;
use crate::error::ConfigError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Controllable range and speed of the gimbal, in DJI's convention (pitch -90 = straight down,
/// yaw relative to the aircraft, positive clockwise).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GimbalLimits {
    /// Lowest and highest pitch, degrees (H20T: [`alight_core::GimbalRange::H20T`]).
    pub pitch_min_deg: f64,
    pub pitch_max_deg: f64,
    /// Most negative (anticlockwise) and most positive (clockwise) yaw relative to the
    /// aircraft, degrees.
    pub yaw_min_deg: f64,
    pub yaw_max_deg: f64,
    /// Highest commanded angular rate on any axis, deg/s (H20T: 180).
    pub max_rate_dps: f64,
}

impl GimbalLimits {
    /// The pitch range as `theta_g` (camera axis from straight down, SPEC §3):
    /// `theta_g = 90 + pitch`.
    pub fn theta_g_range_deg(&self) -> (f64, f64) {
        (90.0 + self.pitch_min_deg, 90.0 + self.pitch_max_deg)
    }

    pub(crate) fn validate(self, file: &Path) -> Result<Self, ConfigError> {
        let c = Checker::new(file);
        c.in_range_closed("gimbal.pitch_min_deg", self.pitch_min_deg, -180.0, 90.0)?;
        c.in_range_closed("gimbal.pitch_max_deg", self.pitch_max_deg, -90.0, 90.0)?;
        // The method needs nadir (pitch -90) for alignment and descent.
        c.at_most("gimbal.pitch_min_deg", self.pitch_min_deg, -90.0)?;
        c.ordered(
            "gimbal",
            "pitch_min_deg",
            self.pitch_min_deg,
            "pitch_max_deg",
            self.pitch_max_deg,
        )?;
        c.in_range_closed("gimbal.yaw_min_deg", self.yaw_min_deg, -360.0, 0.0)?;
        c.in_range_closed("gimbal.yaw_max_deg", self.yaw_max_deg, 0.0, 360.0)?;
        c.ordered(
            "gimbal",
            "yaw_min_deg",
            self.yaw_min_deg,
            "yaw_max_deg",
            self.yaw_max_deg,
        )?;
        c.in_range_open_closed("gimbal.max_rate_dps", self.max_rate_dps, 0.0, 1000.0)?;
        Ok(self)
    }
}
