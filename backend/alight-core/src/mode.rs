//! The policy's states by name (SPEC §5). The serde form is the wire name used by the API,
//! logs, the simulator's output and the dashboard.

use serde::{Deserialize, Serialize};

#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    Idle,
    StaticSearch,
    SearchDown,
    SearchUp,
    AimCamera,
    AimDrone,
    Approach,
    YawAlignment,
    HorizontalAlignment,
    Descent,
    Commit,
    Landed,
    #[serde(rename = "zoom_out_1")]
    ZoomOut1,
    #[serde(rename = "zoom_out_2")]
    ZoomOut2,
    Ascent,
    Aborted,
}

impl Mode {
    pub const ALL: [Mode; 16] = [
        Mode::Idle,
        Mode::StaticSearch,
        Mode::SearchDown,
        Mode::SearchUp,
        Mode::AimCamera,
        Mode::AimDrone,
        Mode::Approach,
        Mode::YawAlignment,
        Mode::HorizontalAlignment,
        Mode::Descent,
        Mode::Commit,
        Mode::Landed,
        Mode::ZoomOut1,
        Mode::ZoomOut2,
        Mode::Ascent,
        Mode::Aborted,
    ];

    /// The wire name (SPEC §5).
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Idle => "idle",
            Mode::StaticSearch => "static_search",
            Mode::SearchDown => "search_down",
            Mode::SearchUp => "search_up",
            Mode::AimCamera => "aim_camera",
            Mode::AimDrone => "aim_drone",
            Mode::Approach => "approach",
            Mode::YawAlignment => "yaw_alignment",
            Mode::HorizontalAlignment => "horizontal_alignment",
            Mode::Descent => "descent",
            Mode::Commit => "commit",
            Mode::Landed => "landed",
            Mode::ZoomOut1 => "zoom_out_1",
            Mode::ZoomOut2 => "zoom_out_2",
            Mode::Ascent => "ascent",
            Mode::Aborted => "aborted",
        }
    }

    /// True while the policy flies the aircraft (authority held).
    pub fn is_active(self) -> bool {
        !matches!(self, Mode::Idle | Mode::Landed | Mode::Aborted)
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::Mode;

    #[test]
    fn serde_uses_spec_wire_names() {
        for m in Mode::ALL {
            assert_eq!(
                serde_json::to_string(&m).unwrap(),
                format!("\"{}\"", m.as_str())
            );
            let back: Mode = serde_json::from_str(&format!("\"{}\"", m.as_str())).unwrap();
            assert_eq!(back, m);
        }
    }
}
