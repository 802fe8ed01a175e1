//! Typed errors of the vision crate.

use alight_core::TagFamily;

#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    #[error("libapriltag could not create the {0} family table (out of memory?)")]
    FamilyCreate(TagFamily),
    #[error("{family} has no tag id {id} (ids 0..{ncodes})")]
    UnknownId {
        family: TagFamily,
        id: u32,
        ncodes: u32,
    },
    #[error("libapriltag's {0} family table is inconsistent")]
    BadFamilyTable(TagFamily),
    #[error("render size {0} px is outside 1..=32768")]
    BadRenderSize(u32),
    #[error("pad {0:?} has no tags")]
    EmptyPad(String),
    #[error("setting {field}: {reason}")]
    BadSettings { field: &'static str, reason: String },
    #[error("libapriltag could not create a detector (out of memory?)")]
    DetectorCreate,
    #[error(
        "libapriltag could not allocate the {family} decode table for max_hamming \
         {max_hamming} (out of memory: lower max_hamming)"
    )]
    DecodeTable { family: TagFamily, max_hamming: u32 },
    #[error(
        "the {family} decode table for max_hamming {max_hamming} would take {mib} MiB, over the \
         1 GiB limit: lower max_hamming"
    )]
    DecodeTableTooLarge {
        family: TagFamily,
        max_hamming: u32,
        mib: u64,
    },
    #[error("cannot start a detector worker thread: {0}")]
    WorkerPool(String),
    #[error("libapriltag's detect returned no result list")]
    DetectFailed,
    #[error("cannot read image {path}: {reason}")]
    ImageRead { path: String, reason: String },
    #[error("cannot write image {path}: {reason}")]
    ImageWrite { path: String, reason: String },
    #[error("bad image: {0}")]
    BadImage(String),
    #[error("OpenCV: {0}")]
    OpenCv(#[from] opencv::Error),
}
