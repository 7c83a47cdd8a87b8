//! Every `shaders/*.wgsl` parses and validates with naga, on the CPU, with no GPU needed.

use std::path::Path;

#[test]
fn every_shader_parses_and_validates() {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut checked = Vec::new();
    for entry in std::fs::read_dir(&folder).expect("shaders/ exists") {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "wgsl") {
            continue;
        }
        let source = std::fs::read_to_string(&path).unwrap();
        let module = naga::front::wgsl::parse_str(&source)
            .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&source)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}: {}", path.display(), e.emit_to_string(&source)));
        checked.push(path.file_name().unwrap().to_string_lossy().into_owned());
    }
    checked.sort();
    assert!(
        !checked.is_empty(),
        "no shader found in {}",
        folder.display()
    );
    assert_eq!(
        checked,
        [
            "mesh.wgsl",
            "quadtree_build.wgsl",
            "quadtree_traverse.wgsl",
            "reorder_bitonic.wgsl",
            "reorder_permute.wgsl",
            "reorder_random_swap.wgsl",
            "sph.wgsl"
        ],
        "the shaders the pipelines load"
    );
}
