//! File-system helpers: atomic replacement of a file.

use crate::{IoError, IoResult};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Write `bytes` to `path` atomically: the data go to a temporary file in the same directory,
/// which is flushed to disk and then renamed over `path`.
///
/// A reader (ParaView, a plotting script, a crash) therefore sees either the old file or the
/// complete new one, never a half-written one. Errors name the file concerned.
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> IoResult<()> {
    let path = path.as_ref();
    let tmp = temp_path(path)?;
    let result = (|| {
        let mut f = std::fs::File::create(&tmp).map_err(|e| IoError::io(&tmp, e))?;
        f.write_all(bytes).map_err(|e| IoError::io(&tmp, e))?;
        f.sync_all().map_err(|e| IoError::io(&tmp, e))?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(|e| IoError::io(path, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// `dir/.name.tmp` beside `path`.
fn temp_path(path: &Path) -> IoResult<PathBuf> {
    let name = path.file_name().ok_or_else(|| IoError::Invalid {
        path: path.to_path_buf(),
        what: "path".into(),
        reason: "has no file name".into(),
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(".tmp");
    Ok(path.with_file_name(tmp_name))
}

/// Create `dir` and its parents if missing.
pub(crate) fn create_dir(dir: &Path) -> IoResult<()> {
    std::fs::create_dir_all(dir).map_err(|e| IoError::io(dir, e))
}

/// Read a whole file as UTF-8 text.
pub(crate) fn read_text(path: &Path) -> IoResult<String> {
    let bytes = std::fs::read(path).map_err(|e| IoError::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        let upto = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = 1 + upto.iter().filter(|b| **b == b'\n').count();
        IoError::parse(path, line, "not valid UTF-8 text")
    })
}
