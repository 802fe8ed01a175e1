//! Without the DJI Payload SDK in the build, `alight serve --vehicle psdk` and `alight psdk-probe`
//! refuse with a sentence on how to build one that can, and exit code 2, before they open the UART.

use std::process::{Command, Output};

/// Runs the binary from the repository root with `args` and extra environment `env`.
fn alight(args: &[&str], env: &[(&str, &str)]) -> Output {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    Command::new(env!("CARGO_BIN_EXE_alight"))
        .current_dir(root)
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("run alight")
}

/// Exit code 2 and a stderr that says how to build with the SDK.
#[cfg(not(feature = "psdk"))]
fn assert_needs_the_sdk(out: &Output) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(
        stderr.contains("--features psdk") && stderr.contains("PSDK_LIB_DIR"),
        "{stderr}"
    );
}

#[test]
#[cfg(not(feature = "psdk"))]
fn serve_psdk_without_the_feature_exits_2_with_how_to_build() {
    assert_needs_the_sdk(&alight(
        &["serve", "--vehicle", "psdk", "--listen", "127.0.0.1:0"],
        &[],
    ));
}

/// `alight psdk-probe` in a build without the SDK ends at once with how to build one that can:
/// never a hang or a signal.
#[test]
#[cfg(not(feature = "psdk"))]
fn psdk_probe_without_the_feature_exits_2_with_how_to_build() {
    assert_needs_the_sdk(&alight(
        &["psdk-probe", "--config", "config/psdk.example.toml"],
        &[
            ("ALIGHT_PSDK_APP_NAME", "alight"),
            ("ALIGHT_PSDK_APP_ID", "123456"),
            ("ALIGHT_PSDK_APP_KEY", "0123456789abcdef0123456789abcde"),
            ("ALIGHT_PSDK_APP_LICENSE", "license-text"),
            ("ALIGHT_PSDK_DEVELOPER_ACCOUNT", "pilot@example.com"),
        ],
    ));
}

#[test]
fn psdk_probe_with_a_missing_config_names_the_file() {
    let out = alight(&["psdk-probe", "--config", "config/no-such-psdk.toml"], &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(stderr.contains("no-such-psdk.toml"), "{stderr}");
}

/// `alight gen-cert` writes a pair `serve` accepts, the key open to its owner only, and never
/// replaces one unless told.
#[test]
fn gen_cert_writes_a_private_pair_and_keeps_an_existing_one() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tls");
    let out_s = out.to_str().unwrap();
    let made = alight(&["gen-cert", "--out", out_s, "--host", "127.0.0.1"], &[]);
    let stdout = String::from_utf8_lossy(&made.stdout);
    assert!(
        made.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&made.stderr)
    );
    assert!(stdout.contains("SHA-256 fingerprint: "), "{stdout}");
    let key = out.join("key.pem");
    let mode = std::fs::metadata(&key).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o600);
    let cert = std::fs::read_to_string(out.join("cert.pem")).unwrap();
    assert!(cert.starts_with("-----BEGIN CERTIFICATE-----"), "{cert}");

    let again = alight(&["gen-cert", "--out", out_s], &[]);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    assert_eq!(std::fs::read_to_string(out.join("cert.pem")).unwrap(), cert);
    let forced = alight(&["gen-cert", "--out", out_s, "--force"], &[]);
    assert!(forced.status.success());
    assert_ne!(std::fs::read_to_string(out.join("cert.pem")).unwrap(), cert);
}

/// Off loopback without TLS, `serve` refuses before it binds, saying what to set.
#[test]
fn serve_refuses_plain_http_on_a_public_address() {
    let out = alight(
        &["serve", "--listen", "0.0.0.0:0"],
        &[("ALIGHT_TOKEN", "a-long-enough-operator-token")],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert!(
        stderr.contains("plain HTTP") && stderr.contains("--tls-cert"),
        "{stderr}"
    );
}
