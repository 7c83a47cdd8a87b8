//! The project documents itself without dangling references: every relative link in README.md
//! and docs/ points at a file or folder that exists, and every "contract N" that the sources
//! cite is a section of docs/design.md.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// README.md and every Markdown file under docs/.
fn documents() -> Vec<PathBuf> {
    let mut found = vec![root().join("README.md")];
    let mut pending = vec![root().join("docs")];
    while let Some(folder) = pending.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                pending.push(path);
            } else if path.extension().is_some_and(|e| e == "md") {
                found.push(path);
            }
        }
    }
    found
}

/// The targets of the inline Markdown links `[text](target)` in `text`, outside code blocks.
fn link_targets(text: &str) -> Vec<String> {
    let mut targets = Vec::new();
    let mut in_code_block = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            in_code_block = !in_code_block;
            continue;
        }
        if in_code_block {
            continue;
        }
        let mut rest = line;
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let Some(end) = after.find(')') else {
                break;
            };
            targets.push(after[..end].trim().to_string());
            rest = &after[end..];
        }
    }
    targets
}

/// The relative links in `document` whose file does not exist.
fn dangling_links(document: &Path, text: &str) -> Vec<String> {
    let folder = document.parent().unwrap();
    link_targets(text)
        .into_iter()
        .filter(|target| !target.contains("://") && !target.starts_with('#'))
        .filter(|target| !target.starts_with("mailto:"))
        .filter(|target| {
            let path = target.split('#').next().unwrap();
            !path.is_empty() && !folder.join(path).exists()
        })
        .collect()
}

#[test]
fn every_relative_link_in_the_docs_points_somewhere() {
    let documents = documents();
    assert!(
        documents.len() > 1,
        "docs/ holds the project's documents: {documents:?}"
    );
    let mut links = 0;
    for document in &documents {
        let text = std::fs::read_to_string(document).unwrap();
        links += link_targets(&text).len();
        let dangling = dangling_links(document, &text);
        assert!(
            dangling.is_empty(),
            "{} links to what does not exist: {dangling:?}",
            document.display()
        );
    }
    assert!(links > 0, "the README links its docs");
}

#[test]
fn a_dangling_link_is_caught() {
    let readme = root().join("README.md");
    let text = "See [design](docs/design.md), [gone](docs/no-such-page.md#part), \
                [web](https://example.org) and [here](#top).\n```\n[code](nowhere.md)\n```\n";
    assert_eq!(dangling_links(&readme, text), ["docs/no-such-page.md#part"]);
}

#[test]
fn every_cited_contract_is_a_section_of_the_design() {
    let design = std::fs::read_to_string(root().join("docs").join("design.md")).unwrap();
    let mut cited = 0;
    let mut pending = vec![root().join("src"), root().join("shaders")];
    while let Some(folder) = pending.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                pending.push(path);
                continue;
            }
            let Ok(text) = std::fs::read_to_string(&path) else {
                continue;
            };
            let flat = text.split_whitespace().collect::<Vec<_>>().join(" ");
            for (at, _) in flat.match_indices("contract ") {
                let number: String = flat[at + "contract ".len()..]
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric())
                    .collect();
                if number.is_empty() || !number.starts_with(|c: char| c.is_ascii_digit()) {
                    continue;
                }
                cited += 1;
                assert!(
                    design.contains(&format!("## Contract {number}:")),
                    "{} cites contract {number}, which docs/design.md does not define",
                    path.display()
                );
            }
        }
    }
    assert!(
        cited >= 10,
        "the sources cite the contracts ({cited} found)"
    );
}
