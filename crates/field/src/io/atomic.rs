//! Writes that never leave a half-written file behind.

use std::io::{BufWriter, Write};
use std::path::Path;

use crate::FieldError;

/// Writes `path` through `write` into a temporary file beside it, then renames
/// it into place; on any error the temporary file is removed and `path` is untouched.
/// A new file gets the permissions `File::create` would give it, an overwritten
/// one keeps its own.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), FieldError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".cellmarch-").suffix(".tmp");
    // As `File::create` would: 0o666 less the umask (tempfile's own default is 0o600).
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let tmp = builder
        .tempfile_in(dir)
        .map_err(|e| FieldError::io(path, unwritable_folder(dir, e)))?;
    let mut out = BufWriter::new(tmp);
    write(&mut out)
        .and_then(|()| out.flush())
        .map_err(|e| FieldError::io(path, e))?;
    let tmp = out.into_inner().map_err(|e| FieldError::io(path, e.into_error()))?;
    // An overwritten file keeps its permissions, as it would when written in place.
    if let Ok(existing) = std::fs::metadata(path) {
        tmp.as_file()
            .set_permissions(existing.permissions())
            .map_err(|e| FieldError::io(path, e))?;
    }
    tmp.as_file().sync_all().map_err(|e| FieldError::io(path, e))?;
    tmp.persist(path).map_err(|e| FieldError::io(path, e.error))?;
    Ok(())
}

/// The reason a file cannot be created in `dir`, naming the folder (the
/// temporary file's own name would only confuse).
fn unwritable_folder(dir: &Path, e: std::io::Error) -> std::io::Error {
    let why = if !dir.is_dir() {
        format!("the folder {} does not exist", dir.display())
    } else {
        format!("cannot create a file in the folder {} ({})", dir.display(), e.kind())
    };
    std::io::Error::new(e.kind(), why)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_write_leaves_no_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        std::fs::write(&path, b"old").unwrap();
        // A full disk, as the operating system reports it (ENOSPC).
        let r = write_atomically(&path, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::from_raw_os_error(28))
        });
        let message = r.unwrap_err().to_string();
        assert!(
            message.contains("out.bin") && message.contains("No space left"),
            "{message}"
        );
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "temporary file removed"
        );
    }

    #[cfg(unix)]
    #[test]
    fn new_files_get_the_usual_permissions_and_overwritten_ones_keep_theirs() {
        use std::os::unix::fs::PermissionsExt;
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        let dir = tempfile::tempdir().unwrap();
        let (plain, atomic) = (dir.path().join("plain"), dir.path().join("atomic"));
        std::fs::File::create(&plain).unwrap();
        write_atomically(&atomic, |w| w.write_all(b"new")).unwrap();
        assert_eq!(mode(&atomic), mode(&plain), "as File::create, umask applied");
        for kept in [0o600, 0o640, 0o664] {
            std::fs::set_permissions(&atomic, std::fs::Permissions::from_mode(kept)).unwrap();
            write_atomically(&atomic, |w| w.write_all(b"again")).unwrap();
            assert_eq!(mode(&atomic), kept);
            assert_eq!(std::fs::read(&atomic).unwrap(), b"again");
        }
    }

    #[test]
    fn unwritable_directory_is_an_error_naming_the_file() {
        let err = write_atomically(Path::new("/nonexistent-dir/x.npy"), |_| Ok(())).unwrap_err();
        assert!(err.to_string().contains("/nonexistent-dir/x.npy"), "{err}");
    }
}
