//! Every `shaders/*.wgsl` parses and validates with naga as the pipelines load it (the shared
//! prelude and libraries first), and every `#[repr(C)]` host mirror of a WGSL struct matches
//! it member by member, offsets and sizes from naga's layouter. On the CPU, no GPU needed.

use std::path::Path;

use neighbench::gpu::KERNELS;
use neighbench::gpu::counting_sort::CountingParameters;
use neighbench::gpu::grid::GridParameters;
use neighbench::gpu::lists::ByIdParameters;
use neighbench::gpu::mesh::MeshParameters;
use neighbench::gpu::neighbour_pass::NeighbourPassParameters;
use neighbench::gpu::quadtree::build::BuildParameters;
use neighbench::gpu::quadtree::traverse::TraverseParameters;
use neighbench::gpu::radix_sort::SortParameters;
use neighbench::gpu::reorder::bitonic::BitonicParameters;
use neighbench::gpu::reorder::extent::ExtentParameters;
use neighbench::gpu::reorder::pca::PermuteParameters;
use neighbench::gpu::reorder::random_swap::SwapParameters;
use neighbench::gpu::reorder::sort::SortKeyParameters;
use neighbench::gpu::scan::ScanParameters;
use neighbench::gpu::shader::{LIBRARIES, STORAGE_BUFFERS_PER_STAGE, Shader};
use neighbench::gpu::sph::IntegrateParameters;

/// Parses and validates one kernel as the host compiles it.
fn module_of(shader: &Shader) -> naga::Module {
    module_and_info(shader).0
}

/// [`module_of`], with what the validator learned: which globals each entry point uses.
fn module_and_info(shader: &Shader) -> (naga::Module, naga::valid::ModuleInfo) {
    let source = shader.source();
    let module = naga::front::wgsl::parse_str(&source)
        .unwrap_or_else(|e| panic!("{}: {}", shader.file, e.emit_to_string(&source)));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{}: {}", shader.file, e.emit_to_string(&source)));
    (module, info)
}

/// How many of the globals that `counts` selects each entry point of `shader` uses, by name.
fn globals_used(
    shader: &Shader,
    counts: impl Fn(&naga::Module, &naga::GlobalVariable) -> bool,
) -> Vec<(String, u32)> {
    let (module, info) = module_and_info(shader);
    module
        .entry_points
        .iter()
        .enumerate()
        .map(|(index, entry)| {
            let uses = info.get_entry_point(index);
            let used = module
                .global_variables
                .iter()
                .filter(|(handle, global)| counts(&module, global) && !uses[*handle].is_empty())
                .count();
            (format!("{} {}", shader.file, entry.name), used as u32)
        })
        .collect()
}

/// The storage buffers each entry point of `shader` uses, by name.
fn storage_buffers_used(shader: &Shader) -> Vec<(String, u32)> {
    globals_used(shader, |_, global| {
        matches!(global.space, naga::AddressSpace::Storage { .. })
    })
}

#[test]
fn no_entry_point_binds_more_storage_buffers_than_the_context_asks_for() {
    let used: Vec<(String, u32)> = KERNELS.iter().flat_map(storage_buffers_used).collect();
    let (widest, most) = used.iter().max_by_key(|(_, count)| *count).unwrap();
    // Exact, so that the figure the context checks and the docs quote stays the real one.
    assert_eq!(
        *most, STORAGE_BUFFERS_PER_STAGE,
        "the widest entry point is {widest}: {used:?}"
    );
}

/// The storage textures each entry point of `shader` uses, by name.
fn storage_textures_used(shader: &Shader) -> Vec<(String, u32)> {
    globals_used(shader, |module, global| {
        matches!(
            module.types[global.ty].inner,
            naga::TypeInner::Image {
                class: naga::ImageClass::Storage { .. },
                ..
            }
        )
    })
}

#[test]
fn no_entry_point_binds_more_storage_textures_than_webgpu_allows_by_default() {
    // The context asks for no more than WebGPU's default `max_storage_textures_per_shader_stage`
    // for the kernels that read slot textures (src/gpu/slot_texture.rs).
    const WEBGPU_DEFAULT: u32 = 4;
    let used: Vec<(String, u32)> = KERNELS.iter().flat_map(storage_textures_used).collect();
    let (widest, most) = used.iter().max_by_key(|(_, count)| *count).unwrap();
    assert!(
        (1..=WEBGPU_DEFAULT).contains(most),
        "the widest entry point is {widest}: {used:?}"
    );
}

#[test]
fn every_shader_parses_and_validates() {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let mut on_disk = Vec::new();
    for entry in std::fs::read_dir(&folder).expect("shaders/ exists") {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "wgsl") {
            on_disk.push(path.file_name().unwrap().to_string_lossy().into_owned());
        }
    }
    on_disk.sort();
    assert!(
        !on_disk.is_empty(),
        "no shader found in {}",
        folder.display()
    );
    let mut declared: Vec<String> = KERNELS
        .iter()
        .chain(LIBRARIES)
        .map(|s| s.file.to_string())
        .collect();
    declared.sort();
    assert_eq!(
        on_disk, declared,
        "every file in shaders/ is a kernel the pipelines load or a library they include"
    );
    for kernel in KERNELS {
        let text = std::fs::read_to_string(folder.join(kernel.file)).unwrap();
        assert_eq!(text, kernel.body, "{} is the file on disk", kernel.file);
        let module = module_of(kernel);
        assert!(
            !module.entry_points.is_empty(),
            "{} has no entry point",
            kernel.file
        );
    }
}

/// One host struct as Rust lays it out: name, size and `(field, offset, size)` in order.
struct HostLayout {
    name: &'static str,
    size: usize,
    fields: Vec<(&'static str, usize, usize)>,
}

/// The layout of a `#[repr(C)]` mirror, from the compiler: every field must be listed.
macro_rules! host_layout {
    ($type:ident { $($field:ident),* $(,)? }) => {{
        let value: $type = bytemuck::Zeroable::zeroed();
        HostLayout {
            name: stringify!($type),
            size: size_of::<$type>(),
            fields: vec![$((
                stringify!($field),
                std::mem::offset_of!($type, $field),
                size_of_val(&value.$field),
            )),*],
        }
    }};
}

/// What differs between a host layout and the WGSL struct of the same name in `module`.
fn differences(host: &HostLayout, module: &naga::Module) -> Vec<String> {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).unwrap();
    let Some((handle, ty)) = module
        .types
        .iter()
        .find(|(_, ty)| ty.name.as_deref() == Some(host.name))
    else {
        return vec![format!("no WGSL struct named {}", host.name)];
    };
    let naga::TypeInner::Struct { members, .. } = &ty.inner else {
        return vec![format!("{} is not a struct in WGSL", host.name)];
    };
    let mut problems = Vec::new();
    let wgsl_size = layouter[handle].size as usize;
    if wgsl_size != host.size {
        problems.push(format!("size {} in WGSL, {} in Rust", wgsl_size, host.size));
    }
    let wgsl: Vec<(String, usize, usize)> = members
        .iter()
        .map(|m| {
            (
                m.name.clone().unwrap_or_default(),
                m.offset as usize,
                layouter[m.ty].size as usize,
            )
        })
        .collect();
    if wgsl.len() != host.fields.len() {
        problems.push(format!(
            "{} members in WGSL, {} fields in Rust",
            wgsl.len(),
            host.fields.len()
        ));
    }
    for (name, offset, size) in &wgsl {
        match host.fields.iter().find(|(field, _, _)| field == name) {
            None => problems.push(format!("WGSL member {name} has no Rust field")),
            Some((_, host_offset, host_size)) => {
                if (host_offset, host_size) != (offset, size) {
                    problems.push(format!(
                        "{name}: offset {offset}, size {size} in WGSL; offset {host_offset}, size {host_size} in Rust"
                    ));
                }
            }
        }
    }
    problems
}

fn mirrors() -> Vec<(&'static Shader, HostLayout)> {
    use neighbench::gpu::{
        counting_sort, grid, lists, mesh, quadtree, radix_sort, reorder, scan, sph,
    };
    vec![
        (
            &quadtree::build::SHADER,
            host_layout!(BuildParameters {
                particle_count,
                slot_count,
                child_base,
                parent_base,
                parent_count,
                _padding,
                absolute_padding,
                relative_padding,
            }),
        ),
        (
            &quadtree::traverse::SHADER,
            host_layout!(TraverseParameters {
                leaf_base,
                reach_padding,
                kept_capacity,
                fill_skips_kept,
            }),
        ),
        (
            // The shared neighbour pass, as the grid's kernel includes it (each structure
            // defines the pass's `candidate_position`, so the library alone is no module).
            &grid::SHADER,
            host_layout!(NeighbourPassParameters {
                particle_count,
                batch_first,
                batch_end,
                list_base,
                clamp_negative_pressure,
                walls,
                _padding0,
                _padding1,
                support_radius,
                radius_squared,
                particle_mass,
                poly6,
                spiky_gradient,
                viscosity_laplacian,
                viscosity,
                rest_density,
                gas_stiffness,
                _padding2,
                _padding3,
                _padding4,
                gravity,
                tank_min,
                tank_max,
            }),
        ),
        (
            &sph::SHADER,
            host_layout!(IntegrateParameters {
                particle_count,
                step,
                bed_bins_x,
                bed_bins_z,
                time_step,
                lattice_spacing,
                wall_restitution,
                inverse_lattice_spacing,
                tank_min,
                tank_max,
                bed_friction_viscosity,
                bed_layer,
                bed_inverse_layer,
                _padding0,
            }),
        ),
        (
            &mesh::SHADER,
            host_layout!(MeshParameters {
                particle_count,
                leaf_base,
                rows,
                columns,
                slot_count,
                accumulate,
                _padding0,
                inverse_lattice_spacing,
                padding,
                push,
                restitution,
                lattice_spacing,
                carry,
                centre_before,
                centre_after,
                velocity,
                angular_velocity,
                tank_min,
                tank_max,
            }),
        ),
        (
            &reorder::random_swap::SHADER,
            host_layout!(SwapParameters {
                particle_count,
                half_size,
                axis,
                offset,
            }),
        ),
        (
            &reorder::bitonic::SHADER,
            host_layout!(BitonicParameters {
                particle_count,
                region_size,
                block,
                distance,
                axis,
                _padding0,
                _padding1,
                _padding2,
            }),
        ),
        (
            &reorder::pca::SHADER,
            host_layout!(PermuteParameters {
                particle_count,
                _padding0,
                _padding1,
                _padding2,
            }),
        ),
        (
            &scan::SHADER,
            host_layout!(ScanParameters {
                count,
                has_parent,
                _padding0,
                _padding1,
            }),
        ),
        (
            &radix_sort::SHADER,
            host_layout!(SortParameters {
                count,
                shift,
                tiles,
                _padding0,
            }),
        ),
        (
            &counting_sort::SHADER,
            host_layout!(CountingParameters {
                count,
                bucket_count,
                _padding0,
                _padding1,
            }),
        ),
        (
            &lists::SHADER,
            host_layout!(ByIdParameters {
                queries,
                kept_capacity,
                _padding1,
                _padding2,
            }),
        ),
        (
            &grid::SHADER,
            host_layout!(GridParameters {
                bucket_count,
                cell_width,
                reach,
                scratch_capacity,
                low_cell,
                box_cells,
                inverse_lattice_spacing,
                fill_copies_kept,
                _padding1,
                _padding2,
            }),
        ),
        (
            &reorder::extent::SHADER,
            host_layout!(ExtentParameters {
                region_size,
                regions,
                _padding0,
                _padding1,
            }),
        ),
        (
            &reorder::sort::SHADER,
            host_layout!(SortKeyParameters {
                particle_count,
                _padding0,
                _padding1,
                inverse_lattice_spacing,
            }),
        ),
    ]
}

#[test]
fn every_host_mirror_matches_its_wgsl_struct_member_by_member() {
    let mirrors = mirrors();
    for kernel in KERNELS {
        let mirrored = mirrors.iter().any(|(shader, _)| shader.file == kernel.file);
        assert!(
            mirrored,
            "{} has no host mirror of its uniform",
            kernel.file
        );
    }
    for (shader, host) in &mirrors {
        let problems = differences(host, &module_of(shader));
        assert!(
            problems.is_empty(),
            "{} in {}: {problems:#?}",
            host.name,
            shader.file
        );
    }
}

#[test]
fn the_mirror_check_fails_when_two_fields_are_swapped() {
    let (shader, mut host) = mirrors().swap_remove(0);
    let module = module_of(shader);
    assert!(differences(&host, &module).is_empty());
    // `child_base` and `parent_base` swapped in the Rust struct: same sizes, other offsets.
    let (a, b) = (host.fields[2].1, host.fields[3].1);
    host.fields[2].1 = b;
    host.fields[3].1 = a;
    let problems = differences(&host, &module);
    assert_eq!(problems.len(), 2, "{problems:#?}");
    assert!(problems[0].starts_with("child_base"), "{problems:#?}");
}
