//! The reference runs of `tests/reference-digests.toml`, each run again and held against
//! the message digest checked in beside its command line. The digest folds in every field
//! of every message (`supervisor/src/analyse/digest.rs`): a change that moves one moved the
//! robot. Such a change edits the file in the same commit and says why in its message.

mod support;

use std::collections::HashSet;

use support::{run_summary, scratch};

#[derive(Debug, serde::Deserialize)]
struct ReferenceFile {
    run: Vec<ReferenceRun>,
}

#[derive(Debug, serde::Deserialize)]
struct ReferenceRun {
    name: String,
    /// `hexapod` arguments, from `run` on.
    args: Vec<String>,
    /// `in-process`, `multi-process`: each must give the digest.
    modes: Vec<String>,
    digest: String,
}

fn reference_runs() -> Vec<ReferenceRun> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/reference-digests.toml");
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    toml::from_str::<ReferenceFile>(&text).unwrap_or_else(|e| panic!("{path}: {e}")).run
}

#[test]
fn the_reference_file_names_each_run_once_with_a_digest_and_known_modes() {
    let runs = reference_runs();
    let names: HashSet<&str> = runs.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names.len(), runs.len(), "a name stands twice");
    for run in &runs {
        assert_eq!(run.args.first().map(String::as_str), Some("run"), "{}: args start with `run`", run.name);
        assert!(run.digest.len() == 16 && run.digest.chars().all(|c| c.is_ascii_hexdigit()), "{}: digest {:?}", run.name, run.digest);
        assert!(
            !run.modes.is_empty() && run.modes.iter().all(|m| m == "in-process" || m == "multi-process"),
            "{}: {:?}",
            run.name,
            run.modes
        );
    }
    assert!(runs.iter().any(|r| r.modes.contains(&"multi-process".to_string())), "the multi-process run is held against it too");
}

#[test]
fn every_reference_run_gives_its_checked_in_digest() {
    let dir = scratch();
    let reference = reference_runs();
    let runs: Vec<(usize, &ReferenceRun, &String)> =
        reference.iter().enumerate().flat_map(|(i, run)| run.modes.iter().map(move |mode| (i, run, mode))).collect::<Vec<_>>();
    // Two at a time, one a core: each run is one process, or nine that take turns.
    let moved: Vec<String> = std::thread::scope(|scope| {
        let halves: Vec<_> = runs
            .chunks(runs.len().div_ceil(2))
            .map(|half| scope.spawn(|| half.iter().filter_map(|&(i, run, mode)| moved(&dir, i, run, mode)).collect::<Vec<_>>()))
            .collect();
        halves.into_iter().flat_map(|half| half.join().unwrap()).collect()
    });
    assert!(moved.is_empty(), "digests moved (update tests/reference-digests.toml in the same commit, saying why):\n{}", moved.join("\n"));
}

/// How `run`'s digest in `mode` moved from the checked-in one, if it did.
fn moved(dir: &tempfile::TempDir, i: usize, run: &ReferenceRun, mode: &str) -> Option<String> {
    let mut args: Vec<&str> = run.args.iter().map(String::as_str).collect();
    if mode == "in-process" {
        args.push("--in-process");
    }
    let (_, summary) = run_summary(&args, dir, &format!("{i}-{mode}.json"));
    let digest = summary["message_digest"].as_str().unwrap();
    (digest != run.digest).then(|| format!("{} ({mode}, hexapod {}): {digest}, checked in {}", run.name, run.args.join(" "), run.digest))
}
