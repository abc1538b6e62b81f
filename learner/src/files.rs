//! Writing files a reader must never see half-written.

use std::io::Write;
use std::path::Path;

/// Writes `contents` to `path` whole or not at all: into a temporary file in
/// the same folder (so the rename stays on one file system), flushed to disk,
/// then renamed over `path`. An existing file is replaced whole or left as it
/// was; no temporary file is left behind either way.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::NamedTempFile::new_in(dir)?;
    tmp.write_all(contents)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_is_written_replaced_whole_and_nothing_is_left_beside_it() {
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("model.json");
        write_atomic(&path, b"first, and longer").expect("write");
        write_atomic(&path, b"second").expect("replace");
        assert_eq!(std::fs::read(&path).expect("read"), b"second");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .expect("list")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(names, [std::ffi::OsString::from("model.json")]);
    }

    #[test]
    fn a_missing_folder_is_an_error_and_writes_nothing() {
        let dir = tempfile::tempdir().expect("dir");
        let path = dir.path().join("no-such-folder").join("model.json");
        assert!(write_atomic(&path, b"x").is_err());
        assert!(!path.exists());
    }
}
