//! Pad layouts (SPEC §4): a pad is a set of tags placed in pad units. Only ratios inside the
//! layout are known, never metres.
//!
//! Pad units: the pad is the square `[-0.5, 0.5]²`, `x` to the right and `y` downward as the pad
//! is drawn. A tag's `scale` is its total width (border included) as a fraction of the pad side,
//! and its `offset` the position of its centre. Tag coordinates are the AprilTag library's
//! `[-1, 1]²` square spanned by the detected quad (the outer edge of the tag's black/white
//! border, `width_at_border` of `total_width` cells), `x` right and `y` down as drawn.

use crate::camera::Sensor;
use serde::{Deserialize, Serialize};

/// The tag families shipped with libapriltag 3.
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TagFamily {
    #[serde(rename = "tag36h11")]
    Tag36h11,
    #[serde(rename = "tag25h9")]
    Tag25h9,
    #[serde(rename = "tag16h5")]
    Tag16h5,
    #[serde(rename = "tagCircle21h7")]
    TagCircle21h7,
    #[serde(rename = "tagCircle49h12")]
    TagCircle49h12,
    #[serde(rename = "tagCustom48h12")]
    TagCustom48h12,
    #[serde(rename = "tagStandard41h12")]
    TagStandard41h12,
    #[serde(rename = "tagStandard52h13")]
    TagStandard52h13,
}

impl TagFamily {
    pub const ALL: [TagFamily; 8] = [
        TagFamily::Tag36h11,
        TagFamily::Tag25h9,
        TagFamily::Tag16h5,
        TagFamily::TagCircle21h7,
        TagFamily::TagCircle49h12,
        TagFamily::TagCustom48h12,
        TagFamily::TagStandard41h12,
        TagFamily::TagStandard52h13,
    ];

    /// The library's name for the family.
    pub fn name(self) -> &'static str {
        match self {
            TagFamily::Tag36h11 => "tag36h11",
            TagFamily::Tag25h9 => "tag25h9",
            TagFamily::Tag16h5 => "tag16h5",
            TagFamily::TagCircle21h7 => "tagCircle21h7",
            TagFamily::TagCircle49h12 => "tagCircle49h12",
            TagFamily::TagCustom48h12 => "tagCustom48h12",
            TagFamily::TagStandard41h12 => "tagStandard41h12",
            TagFamily::TagStandard52h13 => "tagStandard52h13",
        }
    }

    pub fn from_name(name: &str) -> Option<TagFamily> {
        TagFamily::ALL.into_iter().find(|f| f.name() == name)
    }

    /// `(width_at_border, total_width)` in cells, as in the library's family tables.
    pub fn cells(self) -> (u32, u32) {
        match self {
            TagFamily::Tag36h11 => (8, 10),
            TagFamily::Tag25h9 => (7, 9),
            TagFamily::Tag16h5 => (6, 8),
            TagFamily::TagCircle21h7 => (5, 9),
            TagFamily::TagCircle49h12 => (5, 11),
            TagFamily::TagCustom48h12 => (6, 10),
            TagFamily::TagStandard41h12 => (5, 9),
            TagFamily::TagStandard52h13 => (6, 10),
        }
    }

    /// The detected quad's side as a fraction of the tag's total width.
    pub fn quad_fraction(self) -> f64 {
        let (border, total) = self.cells();
        f64::from(border) / f64::from(total)
    }
}

impl std::fmt::Display for TagFamily {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One tag of a pad.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PadTag {
    pub id: u32,
    pub family: TagFamily,
    /// Total tag width over pad side (0, 1].
    pub scale: f64,
    /// Tag centre in pad units.
    pub offset: [f64; 2],
}

impl PadTag {
    /// Side of the detected quad in pad units.
    pub fn quad_side(&self) -> f64 {
        self.scale * self.family.quad_fraction()
    }

    /// Tag coordinates (`[-1, 1]²`) to pad units.
    pub fn tag_to_pad(&self, t: [f64; 2]) -> [f64; 2] {
        let half = self.quad_side() / 2.0;
        [self.offset[0] + t[0] * half, self.offset[1] + t[1] * half]
    }

    /// Pad units to tag coordinates.
    pub fn pad_to_tag(&self, p: [f64; 2]) -> [f64; 2] {
        let half = self.quad_side() / 2.0;
        [
            (p[0] - self.offset[0]) / half,
            (p[1] - self.offset[1]) / half,
        ]
    }

    /// Factor from this tag's quad area to the whole pad's area: `S_pad = S_quad * factor`.
    pub fn pad_area_factor(&self) -> f64 {
        1.0 / (self.quad_side() * self.quad_side())
    }
}

/// Which sensors see the pad inverted (a heated tag is bright in IR: invert before detection).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Inversion {
    pub wide: bool,
    pub zoom: bool,
    pub ir: bool,
}

impl Inversion {
    pub fn for_sensor(&self, sensor: Sensor) -> bool {
        match sensor {
            Sensor::Wide => self.wide,
            Sensor::Zoom => self.zoom,
            Sensor::Ir => self.ir,
        }
    }
}

/// A validated pad: at least one tag, unique `(family, id)` pairs, every tag inside the pad.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PadLayout {
    /// Short identifier used in the API and config (`visual`, `active-ir`, ...).
    pub id: String,
    /// Human-readable name.
    pub name: String,
    pub tags: Vec<PadTag>,
    pub invert: Inversion,
    /// The sensor to land with: zoom/wide for visual pads, IR for IR pads.
    pub sensor: Sensor,
    /// Added to the measured `psi`, degrees (a pad whose tags are rotated on it).
    pub yaw_offset_deg: f64,
}

impl PadLayout {
    /// The pad's corners in pad units, in the drawing's order: top-left, top-right,
    /// bottom-right, bottom-left.
    pub const CORNERS: [[f64; 2]; 4] = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]];

    /// SPEC §4's visual pad, as shipped in `config/pads/visual.toml` (a config test holds
    /// the two equal): three nested tagCustom48h12 tags, ids 0, 1, 2, each 1/5 of the one
    /// outside it, landed on with the zoom camera. For tests and benchmarks.
    pub fn nested_visual() -> PadLayout {
        let tag = |id, scale| PadTag {
            id,
            family: TagFamily::TagCustom48h12,
            scale,
            offset: [0.0, 0.0],
        };
        PadLayout {
            id: "visual".into(),
            name: "Visual: three nested tagCustom48h12".into(),
            tags: vec![tag(0, 1.0), tag(1, 0.2), tag(2, 0.04)],
            invert: Inversion::default(),
            sensor: Sensor::Zoom,
            yaw_offset_deg: 0.0,
        }
    }

    /// The tag with `family` and `id`, if it belongs to this pad.
    pub fn tag(&self, family: TagFamily, id: u32) -> Option<&PadTag> {
        self.tags.iter().find(|t| t.family == family && t.id == id)
    }

    /// Whether the pad mirrors the drone's own heat (SPEC §4's passive IR pad). An IR pad that
    /// is not inverted on IR is unheated polished metal: dark because it mirrors the cold sky,
    /// and the same mirror shows the drone's warm body under the drone, hiding the tag when the
    /// drone is low and centred above it. (A heated pad glows and is inverted; a printed pad is
    /// landed on in visible light.)
    pub fn reflects_drone_heat(&self) -> bool {
        self.sensor == Sensor::Ir && !self.invert.ir
    }

    /// The families this pad uses, each once.
    pub fn families(&self) -> Vec<TagFamily> {
        let mut out: Vec<TagFamily> = Vec::new();
        for t in &self.tags {
            if !out.contains(&t.family) {
                out.push(t.family);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nested_area_factors_differ_by_25_per_level() {
        let pad = PadLayout::nested_visual();
        let f: Vec<f64> = pad.tags.iter().map(PadTag::pad_area_factor).collect();
        // Outer quad is 6/10 of the pad: factor 1 / 0.36.
        assert!((f[0] - 1.0 / 0.36).abs() < 1e-12);
        assert!((f[1] / f[0] - 25.0).abs() < 1e-9);
        assert!((f[2] / f[1] - 25.0).abs() < 1e-9);
    }

    #[test]
    fn tag_and_pad_coordinates_round_trip() {
        let t = PadTag {
            id: 564,
            family: TagFamily::Tag36h11,
            scale: 0.5,
            offset: [0.1, -0.2],
        };
        assert_eq!(t.quad_side(), 0.4);
        let p = t.tag_to_pad([1.0, -1.0]);
        assert!((p[0] - 0.3).abs() < 1e-12 && (p[1] + 0.4).abs() < 1e-12);
        let back = t.pad_to_tag(p);
        assert!((back[0] - 1.0).abs() < 1e-12 && (back[1] + 1.0).abs() < 1e-12);
    }

    #[test]
    fn family_names_round_trip() {
        for f in TagFamily::ALL {
            assert_eq!(TagFamily::from_name(f.name()), Some(f));
            let json = serde_json::to_string(&f).unwrap();
            assert_eq!(json, format!("\"{}\"", f.name()));
        }
        assert_eq!(TagFamily::from_name("tag99h1"), None);
    }
}
