//! A pad file (`config/pads/<id>.toml`) -> [`PadLayout`], the pad's id being the file stem.
//!
//! Pad units (see `alight_core::pad`): the pad is the square `[-0.5, 0.5]²`; a tag's `scale` is
//! its total width over the pad side and its `offset` its centre. Only ratios are known, never
//! metres (SPEC §1).

use crate::check::Checker;
use crate::error::{ConfigError, ErrorKind};
use alight_core::{Inversion, PadLayout, PadTag, Sensor, TagFamily};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// The file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPad {
    pub name: String,
    /// The sensor to land with.
    pub sensor: Sensor,
    /// Added to the measured `psi`, degrees; absent means 0.
    #[serde(default)]
    pub yaw_offset_deg: f64,
    /// Sensors that see the pad inverted; absent means none.
    #[serde(default)]
    pub invert: RawInversion,
    pub tags: Vec<RawTag>,
}

#[derive(Debug, Clone, Copy, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawInversion {
    #[serde(default)]
    pub wide: bool,
    #[serde(default)]
    pub zoom: bool,
    #[serde(default)]
    pub ir: bool,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTag {
    pub id: u32,
    /// The libapriltag family name (`tag36h11`, `tagCustom48h12`, ...).
    pub family: String,
    pub scale: f64,
    pub offset: [f64; 2],
}

/// Slack for "inside the pad" so a tag of scale 1 at the centre passes despite rounding.
const INSIDE_EPS: f64 = 1e-9;

impl RawPad {
    /// Validates the pad; `id` is the file stem.
    pub fn validate(self, id: &str, file: &Path) -> Result<PadLayout, ConfigError> {
        let c = Checker::new(file);
        let id_ok = !id.is_empty()
            && id
                .chars()
                .all(|ch| ch.is_ascii_lowercase() || ch.is_ascii_digit() || ch == '-' || ch == '_');
        if !id_ok {
            return Err(ConfigError::new(
                ErrorKind::OutOfRange,
                file,
                "",
                format!(
                    "the file name gives the pad id, which must be non-empty lowercase letters, \
                     digits, `-` or `_`; got `{id}`"
                ),
            ));
        }
        if self.name.trim().is_empty() {
            return Err(c.out_of_range("name", "must not be empty"));
        }
        c.in_range_open_closed("yaw_offset_deg", self.yaw_offset_deg, -180.0, 180.0)?;
        if self.tags.is_empty() {
            return Err(c.out_of_range("tags", "a pad needs at least one tag"));
        }
        let mut tags: Vec<PadTag> = Vec::with_capacity(self.tags.len());
        for (i, raw) in self.tags.into_iter().enumerate() {
            let key = |k: &str| format!("tags[{i}].{k}");
            let family = TagFamily::from_name(&raw.family).ok_or_else(|| {
                let known: Vec<&str> = TagFamily::ALL.iter().map(|f| f.name()).collect();
                c.out_of_range(
                    key("family"),
                    format!(
                        "unknown tag family `{}`; known: {}",
                        raw.family,
                        known.join(", ")
                    ),
                )
            })?;
            c.in_range_open_closed(&key("scale"), raw.scale, 0.0, 1.0)?;
            for (axis, o) in raw.offset.iter().enumerate() {
                c.finite(&format!("tags[{i}].offset[{axis}]"), *o)?;
            }
            let reach = raw.offset[0].abs().max(raw.offset[1].abs()) + raw.scale / 2.0;
            if reach > 0.5 + INSIDE_EPS {
                return Err(c.out_of_range(
                    format!("tags[{i}]"),
                    format!(
                        "the tag reaches {reach} from the pad centre, outside the pad's 0.5 \
                         (scale {}, offset [{}, {}])",
                        raw.scale, raw.offset[0], raw.offset[1]
                    ),
                ));
            }
            if let Some(j) = tags
                .iter()
                .position(|t| t.family == family && t.id == raw.id)
            {
                return Err(c.out_of_range(
                    key("id"),
                    format!("{family} id {} is already used by tags[{j}]", raw.id),
                ));
            }
            tags.push(PadTag {
                id: raw.id,
                family,
                scale: raw.scale,
                offset: raw.offset,
            });
        }
        Ok(PadLayout {
            id: id.to_string(),
            name: self.name,
            tags,
            invert: Inversion {
                wide: self.invert.wide,
                zoom: self.invert.zoom,
                ir: self.invert.ir,
            },
            sensor: self.sensor,
            yaw_offset_deg: self.yaw_offset_deg,
        })
    }
}

/// Loads every `*.toml` file of `dir` as a pad, keyed by file stem. `referenced_by` and `key`
/// name the setting that pointed at the directory, for the error when it cannot be listed.
pub fn load_pads_dir(
    dir: &Path,
    referenced_by: &Path,
    key: &str,
) -> Result<BTreeMap<String, PadLayout>, ConfigError> {
    let entries = std::fs::read_dir(dir).map_err(|e| {
        ConfigError::new(
            ErrorKind::MissingReference,
            referenced_by,
            key,
            format!("cannot list pads directory {}: {e}", dir.display()),
        )
    })?;
    let mut files = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| {
            ConfigError::new(
                ErrorKind::Unreadable,
                dir,
                "",
                format!("cannot list directory: {e}"),
            )
        })?;
        let path = entry.path();
        if path.extension().is_some_and(|x| x == "toml") && path.is_file() {
            files.push(path);
        }
    }
    files.sort();
    let mut pads = BTreeMap::new();
    for path in files {
        let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
            return Err(ConfigError::new(
                ErrorKind::OutOfRange,
                &path,
                "",
                "the pad file name is not valid UTF-8",
            ));
        };
        let stem = stem.to_string();
        let raw: RawPad = crate::error::load_toml(&path)?;
        let pad = raw.validate(&stem, &path)?;
        pads.insert(stem, pad);
    }
    Ok(pads)
}
