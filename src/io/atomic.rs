//! Atomic file writes: write to a temporary file beside the target, then rename over it.
//!
//! An interrupted run never leaves a half-written file under the final name.

use crate::error::{DrapeError, Result};
use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Writes what `write` streams to `path` atomically, through a buffer (temporary file in the
/// same folder, then rename): large outputs (a 128x128 mesh, a checkpoint's state) are not
/// built in memory first.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .ok_or_else(|| DrapeError::format(path, None, "not a file path"))?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        write(&mut f)?;
        f.into_inner().map_err(|e| e.into_error())?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        DrapeError::io(path, e)
    })
}

/// Removes every file and folder (with its contents) of `paths`; the first failure is an error
/// naming its path.
pub fn remove_paths(paths: &[std::path::PathBuf]) -> Result<()> {
    for p in paths {
        let r = if p.is_dir() {
            std::fs::remove_dir_all(p)
        } else {
            std::fs::remove_file(p)
        };
        r.map_err(|e| DrapeError::io(p, e))?;
    }
    Ok(())
}
