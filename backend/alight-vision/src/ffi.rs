//! Hand-written declarations for the few parts of Debian's libapriltag 3.3 alight uses
//! (`/usr/include/apriltag/apriltag.h`, `common/{zarray,matd,image_types}.h`, `tag*.h`).
//!
//! Struct layouts mirror the 3.3 headers field by field (`refine_edges` is `bool` there, `int`
//! in 3.2). Only prefixes that alight reads or writes are declared where the tail is
//! platform-dependent (`apriltag_detector` ends in a `pthread_mutex_t`): such structs are only
//! ever handled through pointers the library allocated, never by value. The layout tests in
//! this module check the declarations against the library's own defaults and family tables.
//!
//! `zarray.h` accessors are `static inline` in C, so they are not exported: [`zarray_size`] and
//! [`zarray_get_ptr`] reimplement the two alight needs from the struct layout.

use alight_core::TagFamily;
use std::os::raw::{c_char, c_float, c_int, c_void};

/// `struct apriltag_family` (apriltag.h).
#[repr(C)]
pub struct ApriltagFamily {
    pub ncodes: u32,
    pub codes: *mut u64,
    pub width_at_border: c_int,
    pub total_width: c_int,
    pub reversed_border: bool,
    pub nbits: u32,
    /// Bit positions relative to the border's outer corner; may be "negative" (wrapped) for
    /// families whose data bits sit outside the border.
    pub bit_x: *mut u32,
    pub bit_y: *mut u32,
    pub h: u32,
    pub name: *mut c_char,
    pub impl_: *mut c_void,
}

/// `struct apriltag_quad_thresh_params` (apriltag.h).
#[repr(C)]
pub struct QuadThreshParams {
    pub min_cluster_pixels: c_int,
    pub max_nmaxima: c_int,
    pub critical_rad: c_float,
    pub cos_critical_rad: c_float,
    pub max_line_fit_mse: c_float,
    pub min_white_black_diff: c_int,
    pub deglitch: c_int,
}

/// The leading fields of `struct apriltag_detector` (apriltag.h) up to `wp`; the trailing
/// `pthread_mutex_t` is never touched from Rust.
#[repr(C)]
pub struct ApriltagDetector {
    pub nthreads: c_int,
    pub quad_decimate: c_float,
    pub quad_sigma: c_float,
    pub refine_edges: bool,
    pub decode_sharpening: f64,
    pub debug: bool,
    pub qtp: QuadThreshParams,
    pub tp: *mut c_void,
    pub nedges: u32,
    pub nsegments: u32,
    pub nquads: u32,
    pub tag_families: *mut ZArray,
    pub wp: *mut c_void,
}

/// `struct apriltag_detection` (apriltag.h).
#[repr(C)]
pub struct ApriltagDetection {
    pub family: *mut ApriltagFamily,
    pub id: c_int,
    pub hamming: c_int,
    pub decision_margin: c_float,
    pub h: *mut Matd,
    pub c: [f64; 2],
    pub p: [[f64; 2]; 4],
}

/// `matd_t` (common/matd.h): row-major doubles follow the header (flexible array member).
#[repr(C)]
pub struct Matd {
    pub nrows: u32,
    pub ncols: u32,
    pub data: [f64; 0],
}

/// `struct zarray` (common/zarray.h).
#[repr(C)]
pub struct ZArray {
    pub el_sz: usize,
    pub size: c_int,
    pub alloc: c_int,
    pub data: *mut c_char,
}

/// `struct image_u8` (common/image_types.h). The library only reads the pixels during
/// detection (the `buf` pointer is non-const in C for historical reasons).
#[repr(C)]
pub struct ImageU8 {
    pub width: i32,
    pub height: i32,
    pub stride: i32,
    pub buf: *mut u8,
}

extern "C" {
    pub fn apriltag_detector_create() -> *mut ApriltagDetector;
    pub fn apriltag_detector_add_family_bits(
        td: *mut ApriltagDetector,
        fam: *mut ApriltagFamily,
        bits_corrected: c_int,
    );
    pub fn apriltag_detector_remove_family(td: *mut ApriltagDetector, fam: *mut ApriltagFamily);
    pub fn apriltag_detector_destroy(td: *mut ApriltagDetector);
    pub fn apriltag_detector_detect(td: *mut ApriltagDetector, im: *mut ImageU8) -> *mut ZArray;
    pub fn apriltag_detections_destroy(detections: *mut ZArray);

    fn tag36h11_create() -> *mut ApriltagFamily;
    fn tag36h11_destroy(tf: *mut ApriltagFamily);
    fn tag25h9_create() -> *mut ApriltagFamily;
    fn tag25h9_destroy(tf: *mut ApriltagFamily);
    fn tag16h5_create() -> *mut ApriltagFamily;
    fn tag16h5_destroy(tf: *mut ApriltagFamily);
    fn tagCircle21h7_create() -> *mut ApriltagFamily;
    fn tagCircle21h7_destroy(tf: *mut ApriltagFamily);
    fn tagCircle49h12_create() -> *mut ApriltagFamily;
    fn tagCircle49h12_destroy(tf: *mut ApriltagFamily);
    fn tagCustom48h12_create() -> *mut ApriltagFamily;
    fn tagCustom48h12_destroy(tf: *mut ApriltagFamily);
    fn tagStandard41h12_create() -> *mut ApriltagFamily;
    fn tagStandard41h12_destroy(tf: *mut ApriltagFamily);
    fn tagStandard52h13_create() -> *mut ApriltagFamily;
    fn tagStandard52h13_destroy(tf: *mut ApriltagFamily);
}

/// `zarray_size` (static inline in zarray.h).
///
/// # Safety
/// `za` must point to a live `zarray_t`.
pub unsafe fn zarray_size(za: *const ZArray) -> usize {
    usize::try_from((*za).size).unwrap_or(0)
}

/// The address of element `idx` (what `zarray_get` copies from).
///
/// # Safety
/// `za` must point to a live `zarray_t` and `idx < zarray_size(za)`.
pub unsafe fn zarray_get_ptr(za: *const ZArray, idx: usize) -> *const c_void {
    (*za).data.add(idx * (*za).el_sz) as *const c_void
}

/// An owned family table from the library (`tag36h11_create()` and friends), destroyed with
/// its matching destructor.
pub struct Family {
    pub family: TagFamily,
    ptr: *mut ApriltagFamily,
}

impl Family {
    /// Create the library's table for `family`. `None` if the library returned null (out of
    /// memory).
    pub fn create(family: TagFamily) -> Option<Family> {
        // SAFETY: the constructors take no arguments and return a heap table or null.
        let ptr = unsafe {
            match family {
                TagFamily::Tag36h11 => tag36h11_create(),
                TagFamily::Tag25h9 => tag25h9_create(),
                TagFamily::Tag16h5 => tag16h5_create(),
                TagFamily::TagCircle21h7 => tagCircle21h7_create(),
                TagFamily::TagCircle49h12 => tagCircle49h12_create(),
                TagFamily::TagCustom48h12 => tagCustom48h12_create(),
                TagFamily::TagStandard41h12 => tagStandard41h12_create(),
                TagFamily::TagStandard52h13 => tagStandard52h13_create(),
            }
        };
        if ptr.is_null() {
            None
        } else {
            Some(Family { family, ptr })
        }
    }

    pub fn as_ptr(&self) -> *mut ApriltagFamily {
        self.ptr
    }

    /// The table itself.
    pub fn table(&self) -> &ApriltagFamily {
        // SAFETY: `ptr` is non-null and owned by `self` until drop.
        unsafe { &*self.ptr }
    }

    /// The code words (`ncodes` of them).
    pub fn codes(&self) -> &[u64] {
        let t = self.table();
        // SAFETY: the library's table holds `ncodes` codes at `codes`.
        unsafe { std::slice::from_raw_parts(t.codes, t.ncodes as usize) }
    }

    /// Bit positions `(bit_x, bit_y)` as signed cell offsets from the border's outer corner.
    pub fn bit_positions(&self) -> Vec<(i32, i32)> {
        let t = self.table();
        let n = t.nbits as usize;
        // SAFETY: the table holds `nbits` entries in each of `bit_x` and `bit_y`.
        let (xs, ys) = unsafe {
            (
                std::slice::from_raw_parts(t.bit_x, n),
                std::slice::from_raw_parts(t.bit_y, n),
            )
        };
        // The C code stores small negative offsets in uint32_t and relies on wrap-around;
        // reinterpreting the bits as i32 recovers them.
        xs.iter()
            .zip(ys)
            .map(|(&x, &y)| (x as i32, y as i32))
            .collect()
    }

    /// The family's name as the library spells it.
    pub fn name(&self) -> String {
        let t = self.table();
        if t.name.is_null() {
            return String::new();
        }
        // SAFETY: `name` is a NUL-terminated static string in the library.
        unsafe { std::ffi::CStr::from_ptr(t.name) }
            .to_string_lossy()
            .into_owned()
    }
}

impl Drop for Family {
    fn drop(&mut self) {
        // SAFETY: `ptr` came from the matching constructor and is destroyed once.
        unsafe {
            match self.family {
                TagFamily::Tag36h11 => tag36h11_destroy(self.ptr),
                TagFamily::Tag25h9 => tag25h9_destroy(self.ptr),
                TagFamily::Tag16h5 => tag16h5_destroy(self.ptr),
                TagFamily::TagCircle21h7 => tagCircle21h7_destroy(self.ptr),
                TagFamily::TagCircle49h12 => tagCircle49h12_destroy(self.ptr),
                TagFamily::TagCustom48h12 => tagCustom48h12_destroy(self.ptr),
                TagFamily::TagStandard41h12 => tagStandard41h12_destroy(self.ptr),
                TagFamily::TagStandard52h13 => tagStandard52h13_destroy(self.ptr),
            }
        }
    }
}

// SAFETY: a family table is immutable after construction; moving its owner to another thread
// is sound. (Not Sync: the detector that uses it is not.)
unsafe impl Send for Family {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn family_tables_match_core_cells_and_names() {
        for f in TagFamily::ALL {
            let fam = Family::create(f).expect("family table");
            let t = fam.table();
            let (border, total) = f.cells();
            assert_eq!(t.width_at_border, border as c_int, "{f}");
            assert_eq!(t.total_width, total as c_int, "{f}");
            assert_eq!(fam.name(), f.name());
            // The family name encodes the bit count (tag36h11: 36 bits, h = 11).
            let digits: String = f
                .name()
                .chars()
                .skip_while(|c| !c.is_ascii_digit())
                .take_while(|c| c.is_ascii_digit())
                .collect();
            assert_eq!(t.nbits.to_string(), digits, "{f}");
            assert_eq!(fam.bit_positions().len(), t.nbits as usize);
            assert!(t.ncodes > 0 && fam.codes().len() == t.ncodes as usize);
            // Only the standard / custom / circle families put data outside the border.
            let expect_reversed = matches!(
                f,
                TagFamily::TagCircle21h7
                    | TagFamily::TagCircle49h12
                    | TagFamily::TagCustom48h12
                    | TagFamily::TagStandard41h12
                    | TagFamily::TagStandard52h13
            );
            assert_eq!(t.reversed_border, expect_reversed, "{f}");
        }
    }

    #[test]
    fn detector_layout_reads_library_defaults() {
        // apriltag_detector_create() in 3.3 sets these defaults; reading them back through our
        // declaration checks every offset up to the family list.
        // SAFETY: create/destroy pair; fields read while the detector is alive.
        unsafe {
            let td = apriltag_detector_create();
            assert!(!td.is_null());
            let d = &*td;
            assert_eq!(d.nthreads, 1);
            assert_eq!(d.quad_decimate, 2.0);
            assert_eq!(d.quad_sigma, 0.0);
            assert!(d.refine_edges);
            assert_eq!(d.decode_sharpening, 0.25);
            assert!(!d.debug);
            assert_eq!(d.qtp.min_cluster_pixels, 5);
            assert_eq!(d.qtp.max_nmaxima, 10);
            assert_eq!(d.qtp.max_line_fit_mse, 10.0);
            assert_eq!(d.qtp.min_white_black_diff, 5);
            assert_eq!(d.qtp.deglitch, 0);
            // 3.3 sets only the cosine (of 10 deg).
            assert!((d.qtp.cos_critical_rad - 10f32.to_radians().cos()).abs() < 1e-6);
            assert!(!d.tag_families.is_null());
            assert_eq!((*d.tag_families).el_sz, std::mem::size_of::<*mut c_void>());
            assert_eq!(zarray_size(d.tag_families), 0);
            let fam = Family::create(TagFamily::Tag16h5).expect("family");
            apriltag_detector_add_family_bits(td, fam.as_ptr(), 1);
            assert_eq!(zarray_size(d.tag_families), 1);
            let stored = *(zarray_get_ptr(d.tag_families, 0) as *const *mut ApriltagFamily);
            assert_eq!(stored, fam.as_ptr());
            apriltag_detector_remove_family(td, fam.as_ptr());
            assert_eq!(zarray_size(d.tag_families), 0);
            apriltag_detector_destroy(td);
        }
    }
}
