//! The library's layers (docs/architecture.md, "Layers"): each top-level module imports only from its own
//! layer or the ones below, and no `crate::` imports form a cycle. Read from the sources, unit
//! tests aside, so that a new import across the layers fails here rather than in review.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The layers, bottom to top, as docs/architecture.md lists them.
const LAYERS: &[&[&str]] = &[
    &["error", "rng", "io", "interrupt", "lattice", "points"],
    &["tree"],
    &["neighbours"],
    &["sph"],
    &["mesh"],
    &["gpu"],
    &["solvers"],
    &["config", "scene"],
    &[
        "bench", "check", "compare", "harness", "results", "plot", "verify", "vtk",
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

/// The top-level modules that `text` names through `crate::`, in paths and in
/// `use crate::{a, b::c}` groups, before its unit tests.
fn imports(text: &str) -> BTreeSet<String> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let code: String = code
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n");
    let identifier = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut found = BTreeSet::new();
    for (index, _) in code.match_indices("crate::") {
        let rest = &code[index + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            let group = &group[..group.find('}').unwrap_or(group.len())];
            for item in group.split(',') {
                let name = identifier(item.trim());
                if !name.is_empty() {
                    found.insert(name);
                }
            }
        } else {
            found.insert(identifier(rest));
        }
    }
    found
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

#[test]
fn no_imports_form_a_cycle() {
    let graph = graph();
    // Depth-first search with colours: 1 on the current path, 2 finished.
    fn visit(
        module: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        colour: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) {
        match colour.get(module) {
            Some(2) => return,
            Some(1) => panic!("import cycle: {} -> {module}", path.join(" -> ")),
            _ => {}
        }
        colour.insert(module.to_string(), 1);
        path.push(module.to_string());
        for next in graph.get(module).into_iter().flatten() {
            visit(next, graph, colour, path);
        }
        path.pop();
        colour.insert(module.to_string(), 2);
    }
    let mut colour = BTreeMap::new();
    for module in graph.keys() {
        visit(module, &graph, &mut colour, &mut Vec::new());
    }
}

#[test]
fn the_import_reader_sees_paths_and_groups() {
    let text = "use crate::error::Error;\nuse crate::{gpu, tree::Links};\n// crate::plot\nfn f() { crate::io::write(); }\n#[cfg(test)]\nuse crate::harness;";
    let found: Vec<String> = imports(text).into_iter().collect();
    assert_eq!(found, ["error", "gpu", "io", "tree"]);
}
