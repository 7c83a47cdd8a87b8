//! The library's layers (docs/architecture.md, "Layers"): each top-level module imports only from its own
//! layer or the ones below, no `crate::` imports form a cycle, and inside every folder of
//! `src/` no two sibling modules import each other, directly or round a loop. Read from the sources, unit
//! tests aside, so that a new import across the layers fails here rather than in review.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The layers, bottom to top, as docs/architecture.md lists them.
const LAYERS: &[&[&str]] = &[
    &["error", "rng", "io", "interrupt", "lattice", "points"],
    &["tree"],
    &["neighbours"],
    &["timing"],
    &["sph"],
    &["mesh"],
    &["gpu"],
    &["solvers"],
    &["config", "scene"],
    &["results"],
    &["analysis"],
    &[
        "bench", "check", "compare", "harness", "plot", "verify", "vtk",
    ],
];

/// Every `.rs` file under `path` (a file or a folder), recursively.
fn sources(path: &Path) -> Vec<String> {
    if path.is_file() {
        return vec![std::fs::read_to_string(path).unwrap()];
    }
    let mut texts = Vec::new();
    for entry in std::fs::read_dir(path).unwrap() {
        let entry = entry.unwrap().path();
        if entry.is_dir() || entry.extension().is_some_and(|e| e == "rs") {
            texts.extend(sources(&entry));
        }
    }
    texts
}

/// The code of `text` before its unit tests, comment lines left out.
fn code_of(text: &str) -> String {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    code.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The names that `code` reaches through `prefix` (`crate::`, `super::`, `crate::gpu::`), in
/// paths and in `prefix{a, b::c}` groups.
fn names_after(code: &str, prefix: &str) -> BTreeSet<String> {
    let identifier = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut found = BTreeSet::new();
    for (index, _) in code.match_indices(prefix) {
        // `crate::gpu::` must not be read inside `other_crate::gpu::`, nor `super::` inside
        // `super::super::`.
        let before = code[..index].chars().next_back();
        if before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        let rest = &code[index + prefix.len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let group = &group[..group.find('}').unwrap_or(group.len())];
            for item in group.split(',') {
                let name = identifier(item.trim());
                if !name.is_empty() {
                    found.insert(name);
                }
            }
        } else {
            let name = identifier(rest);
            if !name.is_empty() {
                found.insert(name);
            }
        }
    }
    found
}

/// The top-level modules that `text` names through `crate::`, before its unit tests.
fn imports(text: &str) -> BTreeSet<String> {
    names_after(&code_of(text), "crate::")
}

/// Top-level module → the top-level modules it imports.
fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut graph = BTreeMap::new();
    for entry in std::fs::read_dir(&src).unwrap() {
        let path = entry.unwrap().path();
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        let is_module = path.is_dir() || path.extension().is_some_and(|e| e == "rs");
        if !is_module || stem == "lib" || stem == "main" {
            continue;
        }
        let mut named = BTreeSet::new();
        for text in sources(&path) {
            named.extend(imports(&text));
        }
        named.remove(&stem);
        graph.insert(stem, named);
    }
    graph
}

fn layer_of(module: &str) -> usize {
    LAYERS
        .iter()
        .position(|layer| layer.contains(&module))
        .unwrap_or_else(|| {
            panic!("module {module} is in no layer: add it to LAYERS and docs/architecture.md")
        })
}

#[test]
fn every_module_imports_only_from_its_layer_or_below() {
    let graph = graph();
    assert!(graph.len() >= 15, "found only {:?}", graph.keys());
    for (module, named) in &graph {
        for other in named {
            assert!(
                layer_of(other) <= layer_of(module),
                "{module} (layer {}) imports {other} (layer {}), which sits above it",
                layer_of(module),
                layer_of(other)
            );
        }
    }
}

/// The first cycle of `graph`, as the path that closes it, if there is one.
fn find_cycle(graph: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    // Depth-first search with colours: 1 on the current path, 2 finished.
    fn visit(
        module: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        colour: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        match colour.get(module) {
            Some(2) => return None,
            Some(1) => {
                let mut cycle = path.clone();
                cycle.push(module.to_string());
                return Some(cycle);
            }
            _ => {}
        }
        colour.insert(module.to_string(), 1);
        path.push(module.to_string());
        for next in graph.get(module).into_iter().flatten() {
            if let Some(cycle) = visit(next, graph, colour, path) {
                return Some(cycle);
            }
        }
        path.pop();
        colour.insert(module.to_string(), 2);
        None
    }
    let mut colour = BTreeMap::new();
    graph
        .keys()
        .find_map(|module| visit(module, graph, &mut colour, &mut Vec::new()))
}

/// The modules inside the folder `folder` of `src/` (its path from `src`, `gpu/reorder`) →
/// the siblings each imports, through `crate::gpu::reorder::x`, or `super::x` from one of its
/// files directly inside the folder, or `super::super::x` from a file one folder deeper. The
/// folder's own `mod.rs` is its hub and takes no part: it declares and re-exports them.
fn folder_graph(
    sources: &BTreeMap<String, Vec<(usize, String)>>,
    folder: &str,
) -> BTreeMap<String, BTreeSet<String>> {
    let crate_prefix = format!("crate::{}::", folder.replace('/', "::"));
    let siblings: BTreeSet<String> = sources.keys().cloned().collect();
    let mut graph = BTreeMap::new();
    for (module, files) in sources {
        let mut named = BTreeSet::new();
        for (depth, text) in files {
            let code = code_of(text);
            named.extend(names_after(&code, &crate_prefix));
            let relative = vec!["super::"; *depth].concat();
            named.extend(names_after(&code, &relative));
        }
        named.retain(|name| name != module && siblings.contains(name));
        graph.insert(module.clone(), named);
    }
    graph
}

/// The child modules of `src/<folder>` and their sources, each with how many folders below
/// `folder` it lies (1 for a file directly inside, 2 one folder deeper).
fn folder_sources(folder: &Path) -> BTreeMap<String, Vec<(usize, String)>> {
    fn collect(path: &Path, depth: usize, out: &mut Vec<(usize, String)>) {
        if path.is_file() {
            // A folder module's own mod.rs sits at the folder's depth.
            let depth = if path.file_name().is_some_and(|n| n == "mod.rs") {
                depth - 1
            } else {
                depth
            };
            out.push((depth, std::fs::read_to_string(path).unwrap()));
            return;
        }
        for entry in std::fs::read_dir(path).unwrap() {
            let entry = entry.unwrap().path();
            if entry.is_dir() || entry.extension().is_some_and(|e| e == "rs") {
                collect(&entry, depth + 1, out);
            }
        }
    }
    let mut modules = BTreeMap::new();
    for entry in std::fs::read_dir(folder).unwrap() {
        let path = entry.unwrap().path();
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        if stem == "mod" || !(path.is_dir() || path.extension().is_some_and(|e| e == "rs")) {
            continue;
        }
        let mut files = Vec::new();
        collect(&path, 1, &mut files);
        modules.insert(stem, files);
    }
    modules
}

/// Every folder under `src/`, by its path from `src` (`gpu`, `gpu/reorder`).
fn folders() -> Vec<String> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut found = Vec::new();
    let mut pending = vec![src.clone()];
    while let Some(folder) = pending.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                let relative = path
                    .strip_prefix(&src)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                found.push(relative);
                pending.push(path);
            }
        }
    }
    found.sort();
    found
}

#[test]
fn no_imports_inside_any_folder_form_a_cycle() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let folders = folders();
    assert!(folders.iter().any(|f| f == "gpu"), "found {folders:?}");
    for folder in folders {
        let graph = folder_graph(&folder_sources(&src.join(&folder)), &folder);
        if let Some(cycle) = find_cycle(&graph) {
            panic!("import cycle inside src/{folder}: {}", cycle.join(" -> "));
        }
    }
}

#[test]
fn a_planted_cycle_inside_gpu_is_found() {
    let mut sources = BTreeMap::new();
    sources.insert(
        "context".to_string(),
        vec![(1, "use super::shader::Shader;\nfn f() {}".to_string())],
    );
    sources.insert(
        "shader".to_string(),
        vec![(
            1,
            "pub const K: &[u8] = &[crate::gpu::grid::X];".to_string(),
        )],
    );
    sources.insert(
        "grid".to_string(),
        vec![
            (1, "use crate::gpu::{lists, scan};".to_string()),
            (2, "use super::super::context::GpuContext;".to_string()),
        ],
    );
    sources.insert(
        "lists".to_string(),
        vec![(1, "use crate::error::Error;".to_string())],
    );
    sources.insert(
        "scan".to_string(),
        vec![(
            1,
            "// use super::grid;\n#[cfg(test)]\nuse super::grid;".to_string(),
        )],
    );
    let graph = folder_graph(&sources, "gpu");
    assert_eq!(
        graph["grid"],
        ["context", "lists", "scan"].map(String::from).into(),
        "groups, crate paths and super::super:: from a subfolder"
    );
    assert!(
        graph["scan"].is_empty(),
        "comments and tests are not imports"
    );
    let cycle = find_cycle(&graph).expect("the planted cycle is found");
    assert_eq!(cycle.first(), cycle.last());
    assert!(cycle.contains(&"shader".to_string()) && cycle.contains(&"grid".to_string()));
    sources.insert("context".to_string(), vec![(1, "fn f() {}".to_string())]);
    assert_eq!(find_cycle(&folder_graph(&sources, "gpu")), None);
}

#[test]
fn no_imports_form_a_cycle() {
    let graph = graph();
    if let Some(cycle) = find_cycle(&graph) {
        panic!("import cycle: {}", cycle.join(" -> "));
    }
}

#[test]
fn the_import_reader_sees_paths_and_groups() {
    let text = "use crate::error::Error;\nuse crate::{gpu, tree::Links};\n// crate::plot\nfn f() { crate::io::write(); }\n#[cfg(test)]\nuse crate::harness;";
    let found: Vec<String> = imports(text).into_iter().collect();
    assert_eq!(found, ["error", "gpu", "io", "tree"]);
}
