//! The process's heap: large buffers from their own mappings, so that memory freed in flight
//! goes back to the system.
//!
//! glibc's malloc serves a request above `M_MMAP_THRESHOLD` with a mapping of its own, which
//! `free` unmaps. Left alone, the threshold is dynamic: the first such block freed raises it to
//! that block's size (up to 32 MiB), so afterwards every camera frame, rendered view, BGR copy
//! and JPEG buffer (0.3-6 MB each) comes from the heap of whichever thread asked: the loop, the
//! detector's workers, the blocking pool that encodes the MJPEG view. Each thread's arena keeps
//! what was freed in it, fragmented between live blocks, and the resident size stepped up by
//! 2-18 MB whenever a long search switched streams and sizes, while the live heap stayed flat
//! (heaptrack over a soak: 100.7 MB from the first landing to the last). A fixed threshold
//! keeps those buffers out of the arenas (BENCHMARKS.md, "Soak"). The cost is a fresh mapping,
//! and its page faults, per frame-sized buffer.

/// Requests from this size up get a mapping of their own: a full-HD gray frame (2 MB) and its
/// copies do, a 640x512 IR frame (320 KiB) stays in the heap, where the next one reuses its
/// place. The value the soak was measured with.
pub const MMAP_THRESHOLD_BYTES: usize = 512 * 1024;

/// What [`configure`] did.
#[derive(Debug, PartialEq, Eq)]
pub enum HeapSetting {
    /// `M_MMAP_THRESHOLD` set to this many bytes.
    Set(usize),
    /// `GLIBC_TUNABLES` sets the threshold already: the operator's choice stands.
    Tunable,
    /// Not glibc, or glibc refused the value.
    Unchanged,
}

/// Sets the heap's mapping threshold, unless `GLIBC_TUNABLES` sets it. Call before the
/// process starts threads.
pub fn configure() -> HeapSetting {
    let tunables = std::env::var("GLIBC_TUNABLES").unwrap_or_default();
    if tunables.contains("malloc.mmap_threshold") {
        return HeapSetting::Tunable;
    }
    set_threshold(MMAP_THRESHOLD_BYTES)
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn set_threshold(bytes: usize) -> HeapSetting {
    let Ok(value) = libc::c_int::try_from(bytes) else {
        return HeapSetting::Unchanged;
    };
    // SAFETY: mallopt takes a parameter number and a value and touches only malloc's own
    // settings, under its own lock; M_MMAP_THRESHOLD accepts 0..=32 MiB, larger is refused (0).
    match unsafe { libc::mallopt(libc::M_MMAP_THRESHOLD, value) } {
        1 => HeapSetting::Set(bytes),
        _ => HeapSetting::Unchanged,
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn set_threshold(_bytes: usize) -> HeapSetting {
    HeapSetting::Unchanged
}

#[cfg(all(test, target_os = "linux", target_env = "gnu"))]
mod tests {
    use super::*;

    /// Blocks malloc holds in mappings of their own (`mallinfo2().hblks`).
    fn mapped_blocks() -> usize {
        // SAFETY: mallinfo2 only reads malloc's statistics, under its lock.
        unsafe { libc::mallinfo2() }.hblks
    }

    #[test]
    fn a_frame_sized_buffer_gets_a_mapping_even_after_a_larger_one_was_freed() {
        assert_eq!(
            set_threshold(MMAP_THRESHOLD_BYTES),
            HeapSetting::Set(MMAP_THRESHOLD_BYTES)
        );
        // Left dynamic, freeing this would raise the threshold past the frame below.
        drop(std::hint::black_box(vec![1u8; 8 << 20]));
        let before = mapped_blocks();
        let frame = std::hint::black_box(vec![1u8; 1920 * 1080]);
        let during = mapped_blocks();
        drop(frame);
        assert!(during > before, "{before} -> {during} mapped blocks");
    }
}
