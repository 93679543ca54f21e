//! The checks of a command's output files and directories, made before it does any work:
//! an output that cannot be written is bad input (exit 2), refused before anything starts,
//! and the check leaves nothing behind.

use std::fs::OpenOptions;
use std::path::Path;

use crate::cli::failure::Failure;

/// An output file must be writable: its directory exists, and the file can be created (it
/// is created and removed again) or, if it exists, opened for writing (it is not truncated).
pub fn check_output_path(path: &Path) -> Result<(), Failure> {
    let directory = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    if !directory.is_dir() {
        return Err(Failure::BadInput(format!("cannot write {}: directory {} does not exist", path.display(), directory.display())));
    }
    if path.is_dir() {
        return Err(Failure::BadInput(format!("cannot write {}: it is a directory", path.display())));
    }
    let existed = path.exists();
    match OpenOptions::new().write(true).create(true).truncate(false).open(path) {
        Ok(_) if existed => Ok(()),
        Ok(_) => std::fs::remove_file(path).map_err(|e| Failure::BadInput(format!("cannot write {}: {e}", path.display()))),
        Err(e) => Err(Failure::BadInput(format!("cannot write {}: {e}", path.display()))),
    }
}

/// An output directory must be a directory or creatable: its nearest existing ancestor is a
/// directory this process can write in (checked with a temporary file that is removed).
pub fn check_output_dir(dir: &Path) -> Result<(), Failure> {
    let refuse = |why: String| Failure::BadInput(format!("cannot write into {}: {why}", dir.display()));
    let mut existing = dir;
    while !existing.exists() {
        existing = match existing.parent() {
            Some(parent) if !parent.as_os_str().is_empty() => parent,
            _ => Path::new("."),
        };
    }
    if !existing.is_dir() {
        return Err(refuse(format!("{} exists and is not a directory", existing.display())));
    }
    tempfile::tempfile_in(existing).map(drop).map_err(|e| refuse(format!("{}: {e}", existing.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_in_a_place_nobody_may_write_is_refused_and_a_new_one_is_not_left_behind() {
        assert!(check_output_path(Path::new("/proc/x.json")).is_err());
        assert!(check_output_dir(Path::new("/proc/report")).is_err());
        let dir = tempfile::tempdir().unwrap();
        let new = dir.path().join("summary.json");
        assert!(check_output_path(&new).is_ok());
        assert!(!new.exists(), "the check created and removed it");
        std::fs::write(&new, "kept").unwrap();
        assert!(check_output_path(&new).is_ok());
        assert_eq!(std::fs::read_to_string(&new).unwrap(), "kept", "an existing file is not truncated by the check");
        assert!(check_output_path(dir.path()).is_err(), "a directory is no output file");
        assert!(check_output_dir(&dir.path().join("a/b")).is_ok());
        assert!(!dir.path().join("a").exists());
    }
}
