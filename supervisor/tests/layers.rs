//! The supervisor's library is layered (see `src/lib.rs`): each top-level module imports only
//! modules of lower layers (and itself), so nothing that runs a robot depends on what
//! observes or analyses it, and there is no import circle between the layers.

use std::path::Path;

/// Top-level modules, lowest layer first; modules on one line are of the same layer and
/// do not import each other.
const LAYERS: [&[&str]; 5] = [&["tick", "plot"], &["run"], &["observe"], &["analyse"], &["sweep", "bench"]];

fn layer_of(module: &str) -> usize {
    LAYERS.iter().position(|layer| layer.contains(&module)).unwrap_or_else(|| panic!("module {module} is in no layer of LAYERS"))
}

/// Every `crate::MODULE` a source file names.
fn imported_modules(source: &str) -> Vec<String> {
    source
        .match_indices("crate::")
        .map(|(at, _)| source[at + 7..].chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect())
        .collect()
}

fn rust_files(dir: &Path, found: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, found);
        } else if path.extension().is_some_and(|e| e == "rs") {
            found.push(path);
        }
    }
}

#[test]
fn every_library_module_imports_only_lower_layers() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut violations = Vec::new();
    for module in LAYERS.iter().flat_map(|layer| layer.iter()) {
        let mut files = Vec::new();
        let dir = src.join(module);
        if dir.is_dir() {
            rust_files(&dir, &mut files);
        } else {
            files.push(src.join(format!("{module}.rs")));
        }
        for file in files {
            for imported in imported_modules(&std::fs::read_to_string(&file).unwrap()) {
                if imported != *module && layer_of(&imported) >= layer_of(module) {
                    violations.push(format!("{} imports crate::{imported}", file.strip_prefix(&src).unwrap().display()));
                }
            }
        }
    }
    assert!(violations.is_empty(), "imports against the layering:\n{}", violations.join("\n"));
}

#[test]
fn lib_rs_declares_exactly_the_layered_modules() {
    let lib = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).unwrap();
    let mut declared: Vec<&str> = lib.lines().filter_map(|l| l.strip_prefix("pub mod ")).map(|m| m.trim_end_matches(';')).collect();
    let mut layered: Vec<&str> = LAYERS.iter().flat_map(|layer| layer.iter().copied()).collect();
    declared.sort_unstable();
    layered.sort_unstable();
    assert_eq!(declared, layered);
}

/// The modules a crate's `lib.rs` declares (`pub mod NAME;`), as their source files.
fn library_files(krate: &Path) -> Vec<std::path::PathBuf> {
    let src = krate.join("src");
    let lib = std::fs::read_to_string(src.join("lib.rs")).unwrap();
    let mut files = vec![src.join("lib.rs")];
    for module in lib.lines().filter_map(|l| l.strip_prefix("pub mod ")).map(|m| m.trim_end_matches(';')) {
        let dir = src.join(module);
        if dir.is_dir() {
            rust_files(&dir, &mut files);
        } else {
            files.push(src.join(format!("{module}.rs")));
        }
    }
    files
}

#[test]
fn the_agents_libraries_use_only_the_contract() {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let mut violations = Vec::new();
    for krate in ["leg-agent", "body-agent", "physics-agent"] {
        for file in library_files(&workspace.join(krate)) {
            let source = std::fs::read_to_string(&file).unwrap();
            for runtime in ["runtime::", "iceoryx2::"] {
                if source.contains(runtime) {
                    violations.push(format!("{} uses {runtime}", file.strip_prefix(workspace).unwrap().display()));
                }
            }
        }
    }
    assert!(violations.is_empty(), "the agents' pure libraries reach past the contract:\n{}", violations.join("\n"));
}
