//! Files holding secrets (the Payload SDK's app key and licence, the API's TLS key): readable
//! by their owner only. One test of the file's mode for every such file; each caller words its
//! own refusal.

use std::path::Path;

/// The file's permission bits (`0o777` part) when its group or other users may open it,
/// `None` when only its owner may.
pub fn open_to_others(path: &Path) -> std::io::Result<Option<u32>> {
    use std::os::unix::fs::PermissionsExt;
    let mode = std::fs::metadata(path)?.permissions().mode();
    Ok((mode & 0o077 != 0).then_some(mode & 0o777))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    #[test]
    fn only_a_file_its_owner_alone_may_open_is_private() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("key.pem");
        std::fs::write(&path, "secret").unwrap();
        for (mode, open) in [
            (0o600, None),
            (0o400, None),
            (0o640, Some(0o640)),
            (0o604, Some(0o604)),
        ] {
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(mode)).unwrap();
            assert_eq!(open_to_others(&path).unwrap(), open, "mode {mode:o}");
        }
        assert!(open_to_others(&dir.path().join("none")).is_err());
    }
}
