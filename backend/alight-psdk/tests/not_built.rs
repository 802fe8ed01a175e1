//! Without an SDK linked (the default build), `connect` refuses with a sentence that says how
//! to build with the Payload SDK, and never touches a device.

#![cfg(not(any(feature = "psdk", feature = "fake-psdk")))]

use alight_psdk::config::RawPsdkConfig;
use alight_psdk::PsdkError;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

#[test]
fn connect_without_the_sdk_says_how_to_build_with_it() {
    let text = include_str!("../../../config/psdk.example.toml");
    let raw: RawPsdkConfig =
        alight_config::parse_toml(text, Path::new("psdk.toml")).expect("example parses");
    let config = raw
        .validate(Path::new("psdk.toml"), |var| {
            Some(format!("value-of-{var}")[..14].to_string())
        })
        .expect("valid with credentials");
    let clock: alight_psdk::Clock = Arc::new(|| Duration::ZERO);
    let err = alight_psdk::connect(config, clock)
        .err()
        .expect("no SDK in this build");
    assert!(matches!(err, PsdkError::NotBuilt), "{err}");
    let text = err.to_string();
    assert!(text.contains("--features psdk"), "{text}");
    assert!(text.contains("PSDK_LIB_DIR"), "{text}");
    assert!(text.contains("aarch64-linux-gnu-gcc"), "{text}");
}
