//! Reading input files within bounds, writing output files safely. Entry points:
//! [`read_text`] (a text file, refused over its kind's size before it is read),
//! [`write_atomic`], [`write_json_or_csv`].
//!
//! Every file cage writes (plans, grasp sets, experiment summaries and identities,
//! pictures) goes through [`write_atomic`]: the bytes go to a temporary file beside the
//! target, which is then renamed over it, so a crash or a full disk never leaves half a
//! file where a good one was. (Experiment records are appended line by line instead, and
//! flushed per record: see `crate::experiment::RecordStore`.)

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// The largest scene (TOML) or URDF file cage reads, in bytes.
pub const MAX_MODEL_FILE_BYTES: u64 = 64 << 20;
/// The largest grasp, plan, trajectory or records file cage reads, in bytes (a grasp set
/// of a million grasps takes about 200 MB).
pub const MAX_DATA_FILE_BYTES: u64 = 1 << 30;

/// Reads a UTF-8 text file, refusing one larger than `max` bytes before reading it (so a
/// file that claims a billion grasps costs nothing but the check).
pub fn read_text(path: &Path, max: u64) -> Result<String> {
    let len = std::fs::metadata(path)
        .map_err(|e| Error::io(path, e))?
        .len();
    if len > max {
        return Err(Error::Invalid {
            what: path.display().to_string(),
            message: format!("{len} bytes, over the {max} cage reads for this kind of file"),
        });
    }
    std::fs::read_to_string(path).map_err(|e| Error::io(path, e))
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let write = || -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    };
    write().map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// Writes `csv()` when `path` ends in `.csv` (any case), else `json()`, atomically: the one
/// choice of format by file name (plans, tasks, trajectories).
pub fn write_json_or_csv(
    path: &Path,
    json: impl FnOnce() -> String,
    csv: impl FnOnce() -> String,
) -> Result<()> {
    let is_csv = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"));
    let text = if is_csv { csv() } else { json() };
    write_atomic(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_whole_file_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("cage-io-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.txt");
        write_atomic(&p, b"first version, long").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "second");
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(left.len(), 1, "a temporary file was left behind");
        // A folder that does not exist: an error naming the target, nothing created.
        let bad = dir.join("missing").join("b.txt");
        let e = write_atomic(&bad, b"x").unwrap_err().to_string();
        assert!(e.contains("b.txt"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
