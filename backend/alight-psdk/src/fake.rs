//! Controls of the recording fake Payload SDK (`fake/fake_psdk.c`), linked by this crate's unit
//! tests and by the `fake-psdk` feature. The fake records every SDK call with its arguments as
//! one line; these functions read the log and play the aircraft's part (topic values, the
//! authority callback, H.264 bytes, failures).

use crate::sys::*;
use std::ffi::{c_char, CString};

extern "C" {
    fn fake_psdk_log(buf: *mut c_char, cap: usize) -> usize;
    fn fake_psdk_reset();
    fn fake_psdk_clear_log();
    fn fake_psdk_fail(name: *const c_char, code: u64);
    fn fake_psdk_set_topic(topic: u32, data: *const u8, size: u16) -> i32;
    fn fake_psdk_set_zoom(current: f32, max: f32);
    fn fake_psdk_set_uart_reply(reply: *const c_char);
    fn fake_psdk_fire_authority_event(current: u32, event: u32) -> u64;
    fn fake_psdk_feed_h264(buf: *const u8, len: u32) -> i32;
    fn fake_psdk_sizeof(type_name: *const c_char) -> usize;
}

/// Every call recorded since the last [`reset`], one line each, in order.
pub fn log() -> Vec<String> {
    // SAFETY: a null buffer asks for the length only; then a buffer of that size (+ NUL).
    let text = unsafe {
        let len = fake_psdk_log(std::ptr::null_mut(), 0);
        let mut buf = vec![0u8; len + 1];
        fake_psdk_log(buf.as_mut_ptr().cast(), buf.len());
        buf.truncate(len);
        String::from_utf8_lossy(&buf).into_owned()
    };
    text.lines().map(str::to_string).collect()
}

/// Forgets the log, topic values, callbacks and armed failures.
pub fn reset() {
    // SAFETY: no arguments.
    unsafe { fake_psdk_reset() }
}

/// Forgets the log only (the aircraft's state stays).
pub fn reset_log_only() {
    // SAFETY: no arguments.
    unsafe { fake_psdk_clear_log() }
}

/// Makes the SDK function `name` return `code` until the next [`reset`].
pub fn fail(name: &str, code: u64) {
    let name = CString::new(name).unwrap_or_default();
    // SAFETY: valid C string.
    unsafe { fake_psdk_fail(name.as_ptr(), code) }
}

/// Publishes a topic sample (and runs the topic's callback, as the aircraft would).
pub fn set_topic<T: Copy>(topic: E_DjiFcSubscriptionTopic, value: &T) -> bool {
    let size = u16::try_from(std::mem::size_of::<T>()).unwrap_or(u16::MAX);
    // SAFETY: `value` is plain data of `size` bytes.
    unsafe { fake_psdk_set_topic(topic, (value as *const T).cast(), size) == 0 }
}

pub fn set_zoom(current: f32, max: f32) {
    // SAFETY: plain values.
    unsafe { fake_psdk_set_zoom(current, max) }
}

/// What the fake reads back on the UART during `DjiCore_Init`.
pub fn set_uart_reply(reply: &str) {
    let reply = CString::new(reply).unwrap_or_default();
    // SAFETY: valid C string.
    unsafe { fake_psdk_set_uart_reply(reply.as_ptr()) }
}

/// Fires the registered joystick-authority callback; returns its result (not-found if none).
pub fn fire_authority_event(current: u32, event: u32) -> u64 {
    // SAFETY: plain values.
    unsafe { fake_psdk_fire_authority_event(current, event) }
}

/// Feeds bytes to the live-view callback from another thread; `false` if no stream is running.
pub fn feed_h264(bytes: &[u8]) -> bool {
    let len = u32::try_from(bytes.len()).unwrap_or(u32::MAX);
    // SAFETY: `bytes` is readable for `len` bytes.
    unsafe { fake_psdk_feed_h264(bytes.as_ptr(), len) == 0 }
}

/// `sizeof` of a PSDK struct as the C compiler lays it out in the fake; 0 if unknown.
pub fn c_sizeof(type_name: &str) -> usize {
    let name = CString::new(type_name).unwrap_or_default();
    // SAFETY: valid C string.
    unsafe { fake_psdk_sizeof(name.as_ptr()) }
}
