//! The documents link only within the repository, and every link resolves: each inline
//! link and image (`[text](target)`, the only kind these pages use) in `README.md`,
//! `ARCHITECTURE.md` and `docs/` names a file that exists, and each
//! `#anchor` a heading of the page it points at (GitHub's anchors: the heading lowercased,
//! punctuation but `-` and `_` dropped, spaces as `-`, a repeated one numbered `-1`, `-2`).

use std::collections::HashSet;
use std::path::{Component, Path, PathBuf};

fn repository() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ sits in the repository").to_path_buf()
}

fn documents() -> Vec<PathBuf> {
    let root = repository();
    let mut pages = vec![root.join("README.md"), root.join("ARCHITECTURE.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/ exists")
        .map(|entry| entry.unwrap().path())
        .filter(|path| path.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    pages.extend(docs);
    pages
}

/// The text outside fenced code blocks and inline code spans.
fn prose(markdown: &str) -> String {
    let mut out = String::new();
    let mut fenced = false;
    for line in markdown.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if !fenced {
            let spans: Vec<&str> = line.split('`').collect();
            out.extend(spans.iter().step_by(2).copied());
            out.push('\n');
        }
    }
    out
}

/// The anchors GitHub gives the headings of `markdown`.
fn anchors(markdown: &str) -> HashSet<String> {
    let mut seen: Vec<String> = Vec::new();
    let mut anchors = HashSet::new();
    let mut fenced = false;
    for line in markdown.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        }
        let heading = line.trim_start_matches('#');
        if fenced || heading.len() == line.len() || line.len() - heading.len() > 6 || !heading.starts_with(' ') {
            continue;
        }
        let text = heading.trim().to_lowercase();
        let anchor: String =
            text.chars().filter(|c| c.is_alphanumeric() || matches!(c, '-' | '_' | ' ')).map(|c| if c == ' ' { '-' } else { c }).collect();
        let repeats = seen.iter().filter(|a| **a == anchor).count();
        anchors.insert(if repeats == 0 { anchor.clone() } else { format!("{anchor}-{repeats}") });
        seen.push(anchor);
    }
    anchors
}

/// The targets of the inline links and images of `markdown` (`[text](target)`).
fn link_targets(markdown: &str) -> Vec<String> {
    let text = prose(markdown);
    text.match_indices("](")
        .filter_map(|(at, _)| {
            let rest = &text[at + 2..];
            let end = rest.find(|c: char| c == ')' || c.is_whitespace())?;
            Some(rest[..end].to_string())
        })
        .collect()
}

/// `path` without `.` and `..`, or `None` where it climbs above its start.
fn normalised(path: &Path) -> Option<PathBuf> {
    let mut out = PathBuf::new();
    for part in path.components() {
        match part {
            Component::ParentDir => {
                if !out.pop() {
                    return None;
                }
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    Some(out)
}

/// What is wrong with one link of `page`, if anything.
fn broken(root: &Path, page: &Path, target: &str) -> Option<String> {
    if target.contains("://") || target.starts_with("mailto:") {
        return Some("links outside the repository".into());
    }
    let (path, anchor) = target.split_once('#').unwrap_or((target, ""));
    let relative_dir = page.parent().unwrap().strip_prefix(root).unwrap();
    let destination = if path.is_empty() {
        page.strip_prefix(root).unwrap().to_path_buf()
    } else {
        match normalised(&relative_dir.join(path)) {
            Some(inside) if !path.starts_with('/') => inside,
            _ => return Some("leaves the repository's tree".into()),
        }
    };
    let file = root.join(&destination);
    if !file.exists() {
        return Some(format!("{} does not exist", destination.display()));
    }
    let is_page = file.extension().is_some_and(|e| e == "md");
    if !anchor.is_empty() && is_page && !anchors(&std::fs::read_to_string(&file).unwrap()).contains(anchor) {
        return Some(format!("{} has no heading #{anchor}", destination.display()));
    }
    None
}

#[test]
fn every_link_in_the_documents_resolves_within_the_repository() {
    let root = repository();
    let mut problems = Vec::new();
    let mut links = 0;
    for page in documents() {
        let text = std::fs::read_to_string(&page).unwrap();
        for target in link_targets(&text) {
            links += 1;
            if let Some(why) = broken(&root, &page, &target) {
                problems.push(format!("{}: ({target}) {why}", page.strip_prefix(&root).unwrap().display()));
            }
        }
    }
    assert!(problems.is_empty(), "{} of {links} links broken:\n{}", problems.len(), problems.join("\n"));
    assert!(links > 20, "only {links} links: the front page links its docs");
}

#[test]
fn anchors_follow_githubs_rules_and_a_bad_link_is_named() {
    let page = "# Faults and healing\n## Healing within a cycle, measured: `hexapod sweep --fault`\n## Log\n## Log\n";
    let found = anchors(page);
    for anchor in ["faults-and-healing", "healing-within-a-cycle-measured-hexapod-sweep---fault", "log", "log-1"] {
        assert!(found.contains(anchor), "{anchor} in {found:?}");
    }
    assert_eq!(link_targets("see [a](docs/a.md#x) and `[b](c)` and ![i](p.png)"), ["docs/a.md#x", "p.png"]);
    let root = repository();
    let readme = root.join("README.md");
    assert!(broken(&root, &readme, "../shared/DESIGN.md").unwrap().contains("leaves"));
    assert!(broken(&root, &readme, "https://example.org").unwrap().contains("outside"));
    assert!(broken(&root, &readme, "docs/no-such-page.md").unwrap().contains("does not exist"));
    assert!(broken(&root, &readme, "#no-such-heading").unwrap().contains("no heading"));
    assert_eq!(broken(&root, &readme, "ARCHITECTURE.md"), None);
}
