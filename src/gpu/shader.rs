//! How every WGSL kernel is assembled from `shaders/`: a prelude generated from the Rust
//! constants the host also uses (the workgroup size, the end-of-walk link, the overlap
//! slack, the padding, the inactive sphere), then the libraries a kernel uses (the one
//! stackless walk of `shaders/tree_walk.wgsl`), then the kernel itself. So a constant is
//! written once, in Rust, and the host and the shaders cannot drift apart. Each kernel is
//! declared as a [`Shader`] beside the Rust file that drives it; [`super::KERNELS`] lists them all.

use crate::tree::{INACTIVE, OVERLAP_SLACK, RELATIVE_PADDING, TERMINAL};

/// Threads per workgroup in every neighbench shader.
pub const WORKGROUP_SIZE: u32 = 64;

/// The most storage buffers one neighbench entry point binds: the grid query's 10 (the
/// neighbour pass's eight: positions, velocities, visits, counts, lists, offsets, densities,
/// accelerations; and the lists its count pass keeps and the queries it could not keep). WebGPU's default limit is 8, so the context asks the adapter for its
/// own limit and refuses one that allows fewer, by name; a test holds this figure to the
/// bindings every kernel really uses.
pub const STORAGE_BUFFERS_PER_STAGE: u32 = 10;

/// Consecutive values each thread of the prefix sum (`shaders/scan.wgsl`) sums and writes.
/// 64 rather than 4: the workgroup scan between them, with its barriers, then runs a
/// sixteenth as often. On llvmpipe the two scans of a million-point search's lists took 170
/// ms with 4 and 70 with 16; with 64 the offsets phase (both scans and the scatter of counts
/// to ids) took 45-48 ms where it took 64 with 16 (`bench`, alternating builds). A block is
/// then 4,096 values: a million-value scan is 256 workgroups and one more level.
pub const SCAN_ELEMENTS_PER_THREAD: u32 = 64;

/// The most workgroups along one dispatch dimension (WebGPU's limit): the host splits a larger
/// dispatch over x and y ([`super::context::dispatch_groups`]), and so does the prelude's
/// `dispatch_over` for an indirect one.
pub const MAX_WORKGROUPS_PER_DIMENSION: u32 = 65_535;

/// Texels per row of a [`super::slot_texture::SlotTexture`], as a power of two: slot `s` is
/// texel `(s mod 2^k, s / 2^k)` with `k` this (4096 a row, so a device's 2D texture limit of
/// 8192 rows holds 33 million particles). The prelude's `slot_texel` computes it.
pub const SLOT_TEXTURE_ROW_BITS: u32 = 12;

/// What a neighbour search pass does with each neighbour it finds: the `MODE` override of
/// `shaders/neighbour_pass.wgsl`, which the quadtree traversal and the grid query run, whose
/// WGSL names (`MODE_LISTS`, …) the prelude
/// declares from these values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NeighbourPass {
    /// Write the neighbour's slot at the query's CSR offset (the fill pass).
    Lists = 0,
    /// Add the poly6 kernel to the density.
    Density = 1,
    /// Add the pressure and viscosity forces.
    Forces = 2,
    /// Count the neighbours only (the count pass).
    Count = 3,
}

impl NeighbourPass {
    /// Every pass, in the order of their values (pipelines are indexed by it).
    pub const ALL: [NeighbourPass; 4] = [
        NeighbourPass::Lists,
        NeighbourPass::Density,
        NeighbourPass::Forces,
        NeighbourPass::Count,
    ];

    /// The constant's name in WGSL.
    fn wgsl_name(self) -> &'static str {
        match self {
            NeighbourPass::Lists => "MODE_LISTS",
            NeighbourPass::Density => "MODE_DENSITY",
            NeighbourPass::Forces => "MODE_FORCES",
            NeighbourPass::Count => "MODE_COUNT",
        }
    }
}

/// One WGSL file of `shaders/` and the libraries it needs before it.
#[derive(Debug, Clone, Copy)]
pub struct Shader {
    /// The file name in `shaders/`.
    pub file: &'static str,
    /// Its text.
    pub body: &'static str,
    /// Library files whose functions it calls, in order.
    pub libraries: &'static [Shader],
}

impl Shader {
    /// The whole module text: prelude, libraries (each library's own before it, each file
    /// once), then this file.
    pub fn source(&self) -> String {
        let mut files = Vec::new();
        self.gather(&mut files);
        let mut source = prelude();
        for shader in files {
            source.push_str(&format!("// ---- {} ----\n", shader.file));
            source.push_str(shader.body);
        }
        source
    }

    /// This file after its libraries, depth first, leaving out files already in `files`.
    fn gather(&self, files: &mut Vec<Shader>) {
        for library in self.libraries {
            library.gather(files);
        }
        if !files.iter().any(|f| f.file == self.file) {
            files.push(*self);
        }
    }
}

/// The stackless walk by hit and miss links and the sphere-overlap test, shared by the
/// particle traversal and the mesh collision query (CPU twin: [`crate::tree::Links::walk`]).
pub const TREE_WALK: Shader = Shader {
    file: "tree_walk.wgsl",
    body: include_str!("../../shaders/tree_walk.wgsl"),
    libraries: &[],
};

/// The saturating scan of one value per thread across a workgroup, shared by the prefix sum
/// and the radix sort (CPU twin: [`super::scan::exclusive_scan_cpu`]).
pub const WORKGROUP_SCAN: Shader = Shader {
    file: "workgroup_scan.wgsl",
    body: include_str!("../../shaders/workgroup_scan.wgsl"),
    libraries: &[],
};

/// The pair terms of Müller et al.'s SPH (pressure, density and force terms), shared by the
/// quadtree traversal and the grid's cell loop (CPU twin: [`crate::sph`]).
pub const SPH_PAIR: Shader = Shader {
    file: "sph_pair.wgsl",
    body: include_str!("../../shaders/sph_pair.wgsl"),
    libraries: &[],
};

/// The per-neighbour pass every GPU neighbour structure runs over its candidates (begin,
/// visit a candidate, end; count, lists, density, forces), with its uniform and buffers; the
/// host side is [`super::neighbour_pass`] (CPU twins: each structure's list mode and
/// [`crate::sph`]).
pub const NEIGHBOUR_PASS: Shader = Shader {
    file: "neighbour_pass.wgsl",
    body: include_str!("../../shaders/neighbour_pass.wgsl"),
    libraries: &[SPH_PAIR],
};

/// The sorting networks of the lists by id, written by [`super::sorting_network::wgsl`]
/// (CPU twin: [`super::sorting_network::comparators`]).
pub const SORTING_NETWORKS: Shader = Shader {
    file: "sorting_networks.wgsl",
    body: include_str!("../../shaders/sorting_networks.wgsl"),
    libraries: &[],
};

/// Every library file (no entry points of its own).
pub const LIBRARIES: &[Shader] = &[
    TREE_WALK,
    WORKGROUP_SCAN,
    SPH_PAIR,
    NEIGHBOUR_PASS,
    SORTING_NETWORKS,
];

/// WGSL declarations of the constants that the host shares with every shader, the invocation
/// index of a dispatch split over x and y (see [`super::context::dispatch_size`]), and
/// `dispatch_over`: the workgroups of an indirect dispatch over `invocations`, split the same way.
pub fn prelude() -> String {
    let [x, y, z, radius] = INACTIVE;
    // Written as the exact f64 value of each f32, so that no parser can round it elsewhere.
    let (slack, padding) = (OVERLAP_SLACK as f64, RELATIVE_PADDING as f64);
    let passes: String = NeighbourPass::ALL
        .iter()
        .map(|&pass| format!("const {}: u32 = {}u;\n", pass.wgsl_name(), pass as u32))
        .collect();
    format!(
        "// ---- prelude: generated from the host's constants (src/gpu/shader.rs) ----\n\
         const WORKGROUP_SIZE: u32 = {WORKGROUP_SIZE}u;\n\
         const TERMINAL: u32 = {TERMINAL}u;\n\
         const OVERLAP_SLACK: f32 = {slack:e};\n\
         const RELATIVE_PADDING: f32 = {padding:e};\n\
         const INACTIVE: vec4<f32> = vec4<f32>({x:?}, {y:?}, {z:?}, {radius:?});\n\
         const SLOT_TEXTURE_ROW_BITS: u32 = {SLOT_TEXTURE_ROW_BITS}u;\n\
         const SCAN_ELEMENTS_PER_THREAD: u32 = {SCAN_ELEMENTS_PER_THREAD}u;\n\
         {passes}\
         fn invocation_index(id: vec3<u32>, groups: vec3<u32>) -> u32 {{\n    \
             return id.x + id.y * groups.x * WORKGROUP_SIZE;\n\
         }}\n\
         fn slot_texel(slot: u32) -> vec2<u32> {{\n    \
             return vec2<u32>(slot & ((1u << SLOT_TEXTURE_ROW_BITS) - 1u), slot >> SLOT_TEXTURE_ROW_BITS);\n\
         }}\n\
         fn dispatch_over(invocations: u32) -> vec3<u32> {{\n    \
             let groups = (invocations + WORKGROUP_SIZE - 1u) / WORKGROUP_SIZE;\n    \
             let rows = max((groups + {most}u - 1u) / {most}u, 1u);\n    \
             return vec3<u32>((groups + rows - 1u) / rows, rows, 1u);\n\
         }}\n",
        most = MAX_WORKGROUPS_PER_DIMENSION,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_prelude_states_the_host_constants_exactly() {
        let prelude = prelude();
        assert!(
            prelude.contains("const WORKGROUP_SIZE: u32 = 64u;"),
            "{prelude}"
        );
        assert!(
            prelude.contains("const TERMINAL: u32 = 4294967295u;"),
            "{prelude}"
        );
        assert!(
            prelude.contains("const SLOT_TEXTURE_ROW_BITS: u32 = 12u;"),
            "{prelude}"
        );
        assert!(
            prelude.contains("const SCAN_ELEMENTS_PER_THREAD: u32 = 64u;"),
            "{prelude}"
        );
        for pass in NeighbourPass::ALL {
            let line = format!("const {}: u32 = {}u;", pass.wgsl_name(), pass as u32);
            assert!(prelude.contains(&line), "{prelude}");
        }
        // Both paddings must read back as the same f32 bits.
        for (name, value) in [
            ("OVERLAP_SLACK", OVERLAP_SLACK),
            ("RELATIVE_PADDING", RELATIVE_PADDING),
        ] {
            let line = prelude
                .lines()
                .find(|l| l.contains(&format!("const {name}:")))
                .unwrap();
            let literal = line.split('=').nth(1).unwrap().trim().trim_end_matches(';');
            assert_eq!(
                (literal.parse::<f64>().unwrap() as f32).to_bits(),
                value.to_bits(),
                "{line}"
            );
        }
    }
}
