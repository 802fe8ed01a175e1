//! `alight serve --vehicle psdk` in a build without the DJI Payload SDK refuses with a sentence
//! on how to build one that can, and exit code 2, before it reads anything or opens the UART.

use std::process::Command;

#[test]
#[cfg(not(feature = "psdk"))]
fn serve_psdk_without_the_feature_exits_2_with_how_to_build() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let out = Command::new(env!("CARGO_BIN_EXE_alight"))
        .current_dir(root)
        .args(["serve", "--vehicle", "psdk", "--listen", "127.0.0.1:0"])
        .output()
        .expect("run alight");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(
        stderr.contains("--features psdk") && stderr.contains("PSDK_LIB_DIR"),
        "{stderr}"
    );
}
