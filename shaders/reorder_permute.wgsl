// Applies a permutation computed on the CPU (the PCA strategy): slot s takes the particle
// that was in slot order[s], with its velocity and id. The sources are copies of the image
// made just before. Paired with src/gpu/reorder/pca.rs.

struct PermuteParameters {
    particle_count: u32,
    _padding0: u32,
    _padding1: u32,
    _padding2: u32,
}

@group(0) @binding(0) var<uniform> parameters: PermuteParameters;
@group(0) @binding(1) var<storage, read> source_positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> source_velocities: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> source_ids: array<u32>;
@group(0) @binding(4) var<storage, read> order: array<u32>;
@group(0) @binding(5) var<storage, read_write> positions: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> velocities: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> ids: array<u32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn permute(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let s = invocation_index(id, groups);
    if s >= parameters.particle_count {
        return;
    }
    let old = order[s];
    positions[s] = source_positions[old];
    velocities[s] = source_velocities[old];
    ids[s] = source_ids[old];
}
