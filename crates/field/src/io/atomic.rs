//! Writes that never leave a half-written file behind.

use std::io::{BufWriter, Write};
use std::path::Path;

use crate::FieldError;

/// Writes `path` through `write` into a temporary file beside it, then renames
/// it into place; on any error the temporary file is removed and `path` is untouched.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), FieldError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let tmp = tempfile::Builder::new()
        .prefix(".cellmarch-")
        .suffix(".tmp")
        .tempfile_in(dir)
        .map_err(|e| FieldError::io(path, unwritable_folder(dir, e)))?;
    let mut out = BufWriter::new(tmp);
    write(&mut out)
        .and_then(|()| out.flush())
        .map_err(|e| FieldError::io(path, e))?;
    let tmp = out.into_inner().map_err(|e| FieldError::io(path, e.into_error()))?;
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
        let r = write_atomically(&path, |w| {
            w.write_all(b"partial")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(
            std::fs::read_dir(dir.path()).unwrap().count(),
            1,
            "temporary file removed"
        );
    }

    #[test]
    fn unwritable_directory_is_an_error_naming_the_file() {
        let err = write_atomically(Path::new("/nonexistent-dir/x.npy"), |_| Ok(())).unwrap_err();
        assert!(err.to_string().contains("/nonexistent-dir/x.npy"), "{err}");
    }
}
