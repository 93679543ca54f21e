//! The checks of a command's output files, made before it does any work.

use std::path::Path;

use crate::cli::failure::Failure;

/// An output file's directory must exist: refuse before doing any work.
pub fn check_output_path(path: &Path) -> Result<(), Failure> {
    let directory = match path.parent() {
        Some(parent) if !parent.as_os_str().is_empty() => parent,
        _ => Path::new("."),
    };
    if directory.is_dir() {
        Ok(())
    } else {
        Err(Failure::BadInput(format!("cannot write {}: directory {} does not exist", path.display(), directory.display())))
    }
}
