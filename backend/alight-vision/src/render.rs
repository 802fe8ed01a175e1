//! Tag bitmaps from the library's own code tables, and pads rendered at any resolution.
//!
//! Orientation: a bitmap is indexed `[row][column]`, row 0 at the top, column 0 at the left:
//! cell `(x, y)` of the drawing is `bitmap[y][x]`, `x` right and `y` down, the same frame the
//! library's homography maps from (tag coordinates `(-1, -1)` is the top-left corner of the
//! detected border; tested in `tests/detector.rs`).

use crate::ffi::Family;
use crate::VisionError;
use alight_core::{PadLayout, TagFamily};
use opencv::core::{Mat, Scalar, CV_8UC1};
use opencv::prelude::*;

/// Black and white cell values.
const BLACK: u8 = 0;
const WHITE: u8 = 255;

/// A tag as `total_width x total_width` cells, 0 black and 255 white, generated from the
/// library's code table (`codes`, `bit_x`, `bit_y`, `reversed_border`) the way the library's
/// own `apriltag_to_image` lays it out.
pub fn tag_bitmap(family: TagFamily, id: u32) -> Result<Vec<Vec<u8>>, VisionError> {
    let fam = Family::create(family).ok_or(VisionError::FamilyCreate(family))?;
    bitmap_of(&fam, id)
}

pub(crate) fn bitmap_of(fam: &Family, id: u32) -> Result<Vec<Vec<u8>>, VisionError> {
    let table = fam.table();
    let code = *fam.codes().get(id as usize).ok_or(VisionError::UnknownId {
        family: fam.family,
        id,
        ncodes: table.ncodes,
    })?;
    let total = table.total_width;
    let border = table.width_at_border;
    let n = usize::try_from(total).map_err(|_| VisionError::BadFamilyTable(fam.family))?;
    let mut cells = vec![vec![BLACK; n]; n];
    let mut set = |x: i32, y: i32, v: u8| -> Result<(), VisionError> {
        let row = usize::try_from(y)
            .ok()
            .and_then(|y| cells.get_mut(y))
            .ok_or(VisionError::BadFamilyTable(fam.family))?;
        let cell = usize::try_from(x)
            .ok()
            .and_then(|x| row.get_mut(x))
            .ok_or(VisionError::BadFamilyTable(fam.family))?;
        *cell = v;
        Ok(())
    };

    // The white ring: just outside the black border for classic families, just inside it for
    // families with the data bits around the border (`reversed_border`).
    let white_width = border + if table.reversed_border { 0 } else { 2 };
    let ws = (total - white_width) / 2;
    let we = ws + white_width - 1;
    for i in ws..=we {
        set(i, ws, WHITE)?;
        set(i, we, WHITE)?;
        set(ws, i, WHITE)?;
        set(we, i, WHITE)?;
    }

    // Data bits, most significant first, at their positions relative to the border's corner.
    let start = (total - border) / 2;
    let nbits = table.nbits;
    for (i, (bx, by)) in fam.bit_positions().into_iter().enumerate() {
        let bit = nbits - 1 - i as u32;
        let v = if (code >> bit) & 1 == 1 { WHITE } else { BLACK };
        set(start + bx, start + by, v)?;
    }
    Ok(cells)
}

/// The pad drawn on a `side_px x side_px` `CV_8UC1` image, white outside the tags. Each tag is
/// drawn at its offset and scale (pad units: the image is the square `[-0.5, 0.5]²`, `x` right,
/// `y` down), larger tags first so that a nested tag lands in the hole of the one outside it.
/// A pixel takes the value of the cell under its centre.
pub fn render_pad(pad: &PadLayout, side_px: u32) -> Result<Mat, VisionError> {
    if side_px == 0 || side_px > 32_768 {
        return Err(VisionError::BadRenderSize(side_px));
    }
    let side = side_px as usize;
    let mut pixels = vec![WHITE; side * side];
    let mut tags: Vec<_> = pad.tags.iter().collect();
    tags.sort_by(|a, b| b.scale.total_cmp(&a.scale));
    let mut families: Vec<Family> = Vec::new();
    for tag in tags {
        if !families.iter().any(|f| f.family == tag.family) {
            families.push(Family::create(tag.family).ok_or(VisionError::FamilyCreate(tag.family))?);
        }
        let fam = families
            .iter()
            .find(|f| f.family == tag.family)
            .ok_or(VisionError::FamilyCreate(tag.family))?;
        let cells = bitmap_of(fam, tag.id)?;
        paint_tag(&mut pixels, side, &cells, tag.offset, tag.scale);
    }
    let rows = i32::try_from(side_px).map_err(|_| VisionError::BadRenderSize(side_px))?;
    let mut mat = Mat::new_rows_cols_with_default(rows, rows, CV_8UC1, Scalar::all(255.0))?;
    mat.data_bytes_mut()?.copy_from_slice(&pixels);
    Ok(mat)
}

/// Paint `cells` (n x n) centred at `offset` with total width `scale`, both in pad units.
fn paint_tag(pixels: &mut [u8], side: usize, cells: &[Vec<u8>], offset: [f64; 2], scale: f64) {
    let n = cells.len();
    if n == 0 || scale <= 0.0 {
        return;
    }
    let s = side as f64;
    // Tag's left/top edge in pixel-edge coordinates (pixel i spans [i, i + 1]).
    let x0 = (offset[0] - scale / 2.0 + 0.5) * s;
    let y0 = (offset[1] - scale / 2.0 + 0.5) * s;
    let cell = scale * s / n as f64;
    let range = |start: f64| {
        let lo = (start - 0.5).ceil().max(0.0) as usize;
        let hi = ((start + scale * s - 0.5).ceil().max(0.0) as usize).min(side);
        lo..hi
    };
    for py in range(y0) {
        let cy = ((py as f64 + 0.5 - y0) / cell).floor();
        let Some(row) = (cy >= 0.0).then(|| cells.get(cy as usize)).flatten() else {
            continue;
        };
        for px in range(x0) {
            let cx = ((px as f64 + 0.5 - x0) / cell).floor();
            if let Some(&v) = (cx >= 0.0).then(|| row.get(cx as usize)).flatten() {
                pixels[py * side + px] = v;
            }
        }
    }
}

#[cfg(test)]
// Ring checks index rows and columns symmetrically; iterators would hide that.
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use alight_core::{Inversion, PadTag, Sensor};

    #[test]
    fn classic_bitmap_has_white_ring_and_black_border() {
        let b = tag_bitmap(TagFamily::Tag36h11, 0).expect("bitmap");
        assert_eq!(b.len(), 10);
        for i in 0..10 {
            assert_eq!((b[0][i], b[9][i], b[i][0], b[i][9]), (255, 255, 255, 255));
        }
        for i in 1..9 {
            assert_eq!((b[1][i], b[8][i], b[i][1], b[i][8]), (0, 0, 0, 0));
        }
    }

    #[test]
    fn reversed_border_bitmap_has_white_ring_inside() {
        // tagCustom48h12: 10 cells, border 6 wide, white ring at cells 2 and 7, the 2x2 hole in
        // the middle left black for a nested tag.
        let b = tag_bitmap(TagFamily::TagCustom48h12, 0).expect("bitmap");
        assert_eq!(b.len(), 10);
        for i in 2..8 {
            assert_eq!((b[2][i], b[7][i], b[i][2], b[i][7]), (255, 255, 255, 255));
        }
        for (x, y) in [(4, 4), (4, 5), (5, 4), (5, 5)] {
            assert_eq!(b[y][x], 0);
        }
    }

    #[test]
    fn distinct_ids_give_distinct_bitmaps_and_bad_ids_are_errors() {
        for f in TagFamily::ALL {
            assert_ne!(
                tag_bitmap(f, 0).expect("0"),
                tag_bitmap(f, 1).expect("1"),
                "{f}"
            );
            assert!(matches!(
                tag_bitmap(f, 100_000),
                Err(VisionError::UnknownId { .. })
            ));
        }
    }

    #[test]
    fn render_pad_places_cells_at_scale() {
        let pad = PadLayout {
            id: "t".into(),
            name: "t".into(),
            tags: vec![PadTag {
                id: 3,
                family: TagFamily::Tag36h11,
                scale: 0.5,
                offset: [0.0, 0.0],
            }],
            invert: Inversion::default(),
            sensor: Sensor::Wide,
            yaw_offset_deg: 0.0,
        };
        let img = render_pad(&pad, 200).expect("render");
        assert_eq!((img.rows(), img.cols(), img.typ()), (200, 200, CV_8UC1));
        let bytes = img.data_bytes().expect("bytes");
        let bits = tag_bitmap(TagFamily::Tag36h11, 3).expect("bitmap");
        // The tag covers pixels 50..150, 10 px per cell; outside it is white.
        for y in 0..200usize {
            for x in 0..200usize {
                let expect = if (50..150).contains(&x) && (50..150).contains(&y) {
                    bits[(y - 50) / 10][(x - 50) / 10]
                } else {
                    255
                };
                assert_eq!(bytes[y * 200 + x], expect, "({x}, {y})");
            }
        }
        assert!(matches!(
            render_pad(&pad, 0),
            Err(VisionError::BadRenderSize(0))
        ));
    }
}
