//! `alight gen-cert`: a self-signed certificate and key for the API's TLS, which the operator's
//! browser pins on first visit (compare the fingerprint it shows with the one printed here).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Directory to write `cert.pem` and `key.pem` into (made if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// A DNS name or IP address the operator browses to (repeat for several). Default:
    /// localhost, 127.0.0.1, ::1 and this computer's host name.
    #[arg(long = "host", value_name = "NAME")]
    pub hosts: Vec<String>,
    /// Replace an existing pair.
    #[arg(long)]
    pub force: bool,
}

pub fn run(args: Args) -> ExitCode {
    match generate(&args) {
        Ok(summary) => {
            println!("{summary}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("alight gen-cert: {e}");
            ExitCode::FAILURE
        }
    }
}

fn generate(args: &Args) -> Result<String, String> {
    let hosts = if args.hosts.is_empty() {
        default_hosts()
    } else {
        args.hosts.clone()
    };
    let cert_path = args.out.join("cert.pem");
    let key_path = args.out.join("key.pem");
    if !args.force {
        for p in [&cert_path, &key_path] {
            if p.exists() {
                return Err(format!(
                    "{} exists (pass --force to replace the pair)",
                    p.display()
                ));
            }
        }
    }
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot make {}: {e}", args.out.display()))?;
    let pair = alight_service::tls::self_signed(&hosts)?;
    write_file(&key_path, pair.key_pem.as_bytes(), 0o600)?;
    write_file(&cert_path, pair.cert_pem.as_bytes(), 0o644)?;
    Ok(format!(
        "wrote {cert} and {key} (mode 600) for {hosts}\n\
         SHA-256 fingerprint: {fp}\n\
         use: [api] tls_cert = \"{cert}\", tls_key = \"{key}\" in alight.toml, or\n\
         \x20    alight serve --tls-cert {cert} --tls-key {key}",
        cert = cert_path.display(),
        key = key_path.display(),
        hosts = hosts.join(", "),
        fp = pair.fingerprint,
    ))
}

/// Localhost by name and address, and this computer's host name (what a browser on the link
/// would type, with `.local` under mDNS).
fn default_hosts() -> Vec<String> {
    let mut hosts = vec!["localhost".to_string(), "127.0.0.1".into(), "::1".into()];
    if let Ok(name) = std::fs::read_to_string("/etc/hostname") {
        let name = name.trim();
        if !name.is_empty() && name != "localhost" {
            hosts.push(name.to_string());
            hosts.push(format!("{name}.local"));
        }
    }
    hosts
}

/// Write `bytes` to `path` created with `mode` (replacing it), so the key is never readable by
/// others, not even for a moment.
fn write_file(path: &Path, bytes: &[u8], mode: u32) -> Result<(), String> {
    use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
    let fail = |e: std::io::Error| format!("cannot write {}: {e}", path.display());
    let _ = std::fs::remove_file(path);
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(mode)
        .open(path)
        .map_err(fail)?;
    f.write_all(bytes).map_err(fail)?;
    // The umask may have narrowed the mode: set it as asked.
    f.set_permissions(std::fs::Permissions::from_mode(mode))
        .map_err(fail)?;
    f.sync_all().map_err(fail)
}
