// gpu-grid: a uniform grid of cells of size h on the GPU, the modern baseline of Green 2008
// and its successors (src/gpu/grid.rs drives it). `assign_cells` gives every particle the
// bucket of its cell, from lattice coordinates exactly as cpu-grid computes them; the
// counting sort (counting_sort.wgsl) orders particles by bucket, stably, and its scan marks
// where every bucket's run begins; `gather` moves positions, velocities and ids into that
// order (the grid's own re-ordering); `query` then tests, for each particle, the candidates of its 27 cells with the exact
// predicate of docs/design.md contract 1. Buckets are the cells of the bounding box, or cells
// folded onto fewer buckets when the box is large; a query visits each distinct bucket once,
// so folding adds candidates, never a duplicate or a miss. In an unfolded box the buckets of a
// query are distinct box indices, found with no modulo and no duplicate check; cells may there
// be h / 2 (`reach` 2), and a query walks the (2 reach + 1)² rows along x around its cell, each
// row of 2 reach + 1 cells one contiguous run of sorted slots: 9 runs per query with cells of
// h, 25 with cells of h / 2. What a neighbour
// does is chosen by the MODE override, as in quadtree_traverse.wgsl: count, fill CSR lists,
// density, forces.
// The count pass also keeps up to `scratch_capacity` neighbours of each query, so that the
// fill pass copies short lists instead of searching twice; the lists stay exact and have no
// capacity, since a query with more neighbours searches again. It notes those queries too, so
// that a fill of every query at once dispatches over them alone (`fill_unkept`).

struct GridParameters {
    // Buckets the cells fold onto.
    bucket_count: u32,
    // Lattice steps per cell: ceil(h / q).
    cell_width: u32,
    // Cells a query reaches on each side when every cell of the box has its own bucket (h
    // spans at most this many cells: 1 or 2); a query inside the box then indexes its buckets
    // directly, with no modulo and no duplicate check. 0 when the box is folded (cells of h,
    // 27 buckets through the fold).
    reach: u32,
    // Neighbours per query the count pass keeps in `scratch_slots` (0: none kept). A fill of a
    // query with at most this many copies them instead of testing its candidates again.
    scratch_capacity: u32,
    // The box's lowest cell (one below the lowest occupied); `w` unused.
    low_cell: vec4<u32>,
    // Cells of the box along x, y and z; `w` unused.
    box_cells: vec4<u32>,
    inverse_lattice_spacing: f32,
    // 1 when the fill copies the kept lists into the lists by slot (src/gpu/lists.rs).
    fill_copies_kept: u32,
    _padding1: u32,
    _padding2: u32,
}

@group(0) @binding(0) var<uniform> parameters: GridParameters;

fn cell_of(p: vec3<f32>) -> vec3<u32> {
    // `x * (1 / q)` is an exact integer: q is a power of two.
    return vec3<u32>(p * parameters.inverse_lattice_spacing) / parameters.cell_width;
}

// The bucket of a cell: its index in the box, folded onto the buckets (wrapping arithmetic,
// the same function for every cell, inside the box or not).
fn bucket_of(cell: vec3<u32>) -> u32 {
    let d = cell - parameters.low_cell.xyz;
    let index = (d.z * parameters.box_cells.y + d.y) * parameters.box_cells.x + d.x;
    return index % parameters.bucket_count;
}

// The offset of cell `r` of a cube of `cube` cells a side, x fastest.
fn cube_step(r: u32, cube: u32) -> vec3<u32> {
    return vec3<u32>(r % cube, (r / cube) % cube, r / (cube * cube));
}

// ---- assign_cells: positions by slot -> the bucket of each slot, the sort's keys.
@group(0) @binding(1) var<storage, read> assign_positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> sort_keys: array<u32>;

@compute @workgroup_size(WORKGROUP_SIZE)
fn assign_cells(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let i = invocation_index(id, groups);
    if i >= pass_parameters.particle_count {
        return;
    }
    sort_keys[i] = bucket_of(cell_of(assign_positions[i].xyz));
}

// ---- gather: sorted order -> moved particle data.
@group(0) @binding(5) var<storage, read> sorted_slots: array<u32>;
@group(0) @binding(6) var<storage, read> old_positions: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read> old_velocities: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> old_ids: array<u32>;
@group(0) @binding(9) var<storage, read_write> new_positions: array<vec4<f32>>;
@group(0) @binding(10) var<storage, read_write> new_velocities: array<vec4<f32>>;
@group(0) @binding(11) var<storage, read_write> new_ids: array<u32>;

// False in the gather of a neighbour search, whose passes never read velocities: only the
// positions and ids move (the next step's sort moves everything again from the state).
override GATHER_VELOCITIES: bool = true;

@compute @workgroup_size(WORKGROUP_SIZE)
fn gather(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let k = invocation_index(id, groups);
    if k >= pass_parameters.particle_count {
        return;
    }
    let source = sorted_slots[k];
    new_positions[k] = old_positions[source];
    if GATHER_VELOCITIES {
        new_velocities[k] = old_velocities[source];
    }
    new_ids[k] = old_ids[source];
}

// ---- query: the 27 cells of each particle, in sorted order, through the shared pass.
// Every bucket's first sorted slot (an empty bucket's run begins where the next one's does),
// then the particle count: bucket b's run is run_start(b)..run_start(b + 1). The counting
// sort's `bucket_start`, copied after the sort into a texture with a texel a bucket, read
// like the positions below.
@group(0) @binding(21) var run_start_texture: texture_storage_2d<r32uint, read>;
@group(0) @binding(22) var<storage, read_write> scratch_slots: array<u32>;
// The sorted positions again, copied after the gather into a texture with a texel a slot
// (src/gpu/slot_texture.rs), from which the candidates' positions are read: the same bits,
// in one vector gather on the software driver where a storage-buffer load is a loop over the
// lanes (the candidate loop ran 3× faster there), and a read-only storage texture, whose load
// llvmpipe writes in line (as a sampled texture, the count pass took 1.3-1.4 times as long).
@group(0) @binding(23) var sorted_position_texture: texture_storage_2d<rgba32float, read>;

// The queries whose lists the count pass could not keep (more than `scratch_capacity`
// neighbours): their number, then their slots, appended by the count pass (zeroed before). A
// fill over every query in one dispatch (src/gpu/grid.rs) runs only these, through
// `fill_unkept` and the indirect dispatch `plan_unkept_fill` writes, rather than start every
// query to find its list already kept.
@group(0) @binding(24) var<storage, read_write> unkept_queries: array<atomic<u32>>;
@group(0) @binding(25) var<storage, read_write> unkept_fill_dispatch: array<u32, 3>;

// Where bucket `b`'s run of sorted slots begins (b < bucket_count), or the particle count
// (b = bucket_count).
fn run_start(b: u32) -> u32 {
    return textureLoad(run_start_texture, slot_texel(b)).x;
}

// A candidate's position for the neighbour pass (neighbour_pass.wgsl).
fn candidate_position(slot: u32) -> vec3<f32> {
    return textureLoad(sorted_position_texture, slot_texel(slot)).xyz;
}

// Tests the candidates of the run of sorted slots `first..end` for query `i` (whose count
// pass keeps up to `capacity` neighbours) and does what the mode does with each neighbour.
fn scan_run(first: u32, end: u32, i: u32, capacity: u32) {
    if MODE == MODE_COUNT || MODE == MODE_LISTS {
        // The run in chunks of 32: every candidate of a chunk tested into a mask of hits,
        // then only the hits recorded, in order. A lane's stores then run once a
        // neighbour rather than once a candidate (on llvmpipe, each store at a
        // different index in each lane is a loop over the lanes).
        for (var chunk = first; chunk < end; chunk += 32u) {
            let size = min(end - chunk, 32u);
            var hits = 0u;
            for (var k = 0u; k < size; k++) {
                hits |= u32(is_neighbour(chunk + k)) << k;
            }
            while hits != 0u {
                let j = chunk + firstTrailingBit(hits);
                hits &= hits - 1u;
                if MODE == MODE_COUNT && found < capacity {
                    scratch_slots[i * capacity + found] = j;
                }
                record_neighbour(j);
            }
        }
    } else {
        for (var j = first; j < end; j++) {
            visit_candidate(j);
        }
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn query(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    run_query(batch_query(invocation_index(id, groups)));
}

// The fill of the queries the count pass could not keep, one invocation each.
@compute @workgroup_size(WORKGROUP_SIZE)
fn fill_unkept(@builtin(global_invocation_id) id: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>) {
    let index = invocation_index(id, groups);
    if index >= atomicLoad(&unkept_queries[0]) {
        return;
    }
    run_query(atomicLoad(&unkept_queries[1u + index]));
}

// The workgroups of `fill_unkept` as an indirect dispatch, split over x and y as the host
// splits a dispatch (src/gpu/context.rs, dispatch_groups); none when every list was kept.
@compute @workgroup_size(1)
fn plan_unkept_fill() {
    let groups = dispatch_over(atomicLoad(&unkept_queries[0]));
    unkept_fill_dispatch[0] = groups.x;
    unkept_fill_dispatch[1] = groups.y;
    unkept_fill_dispatch[2] = groups.z;
}

// Query `i` of the pass: its candidates, cell by cell, through the shared neighbour pass.
fn run_query(i: u32) {
    let capacity = parameters.scratch_capacity;
    // A list the count pass kept and the lists by id read where it lies: the fill has nothing
    // to do for it, not even start the query (its offsets and position are loads too).
    if MODE == MODE_LISTS && capacity != 0u && parameters.fill_copies_kept == 0u
        && i < pass_parameters.batch_end && neighbour_counts[i] <= capacity {
        return;
    }
    if !begin_query(i) {
        return;
    }
    if MODE == MODE_LISTS && capacity != 0u {
        // The count pass of this search kept every neighbour of a query with at most
        // `capacity`, in the order a search finds them: the lists by id read them there, and
        // they are copied only when the host maps the lists by slot itself (its visits stay
        // the count pass's). Longer lists search again below.
        let count = neighbour_counts[i];
        if count <= capacity {
            if parameters.fill_copies_kept != 0u {
                for (var k = 0u; k < count; k++) {
                    neighbour_slots[list_start + k] = scratch_slots[i * capacity + k];
                }
            }
            return;
        }
    }
    // Candidates in the runs, the query's own slot among them exactly once.
    var candidates = 0u;
    let centre = cell_of(query_position);
    // Unfolded, and every cell within reach inside the box (always, unless a particle left
    // the tank): the buckets are the box indices themselves, all distinct.
    let reach = parameters.reach;
    let d = centre - parameters.low_cell.xyz;
    let direct = reach != 0u && all(d >= vec3<u32>(reach))
        && all(d + vec3<u32>(reach) < parameters.box_cells.xyz);
    // The two ways are two loops, each under its own branch: a SIMD driver runs a branch's
    // body under a mask whether a lane takes it or not, but skips a loop no lane is in, so
    // the direct queries never pay for the fold's modulo, divisions and duplicate check.
    if direct {
        // The rows along x of the (2 reach + 1)² cells around the query's, one run each,
        // walked by row and slab with no division.
        let box_x = parameters.box_cells.x;
        let slab = parameters.box_cells.y * box_x;
        let side = 2u * reach + 1u;
        // The first row's first cell in box coordinates (no wrap: `d` is at least `reach`).
        let lowest = ((d.z - reach) * parameters.box_cells.y + d.y - reach) * box_x + d.x - reach;
        for (var dz = 0u; dz < side; dz++) {
            for (var dy = 0u; dy < side; dy++) {
                let row = lowest + dz * slab + dy * box_x;
                let first = run_start(row);
                let end = run_start(row + side);
                candidates += end - first;
                scan_run(first, end, i, capacity);
            }
        }
    } else {
        // A folded box, or a particle outside the box's inner cells: the query visits each
        // distinct bucket of the (2 around + 1)³ cells around its own once: 27 cells of h, or
        // 125 of h / 2.
        let around = max(reach, 1u);
        let cube = 2u * around + 1u;
        var seen: array<u32, 27>;
        var distinct = 0u;
        for (var r = 0u; r < cube * cube * cube; r++) {
            // centre + step − around, wrapping like the bucket function.
            let bucket = bucket_of(centre + cube_step(r, cube) - vec3<u32>(around));
            var repeated = false;
            if around == 1u {
                for (var e = 0u; e < distinct; e++) {
                    repeated = repeated || seen[e] == bucket;
                }
            } else {
                // 125 cells: the earlier cells' buckets are computed again rather than kept.
                for (var e = 0u; e < r; e++) {
                    repeated = repeated || bucket_of(centre + cube_step(e, cube) - vec3<u32>(around)) == bucket;
                }
            }
            if repeated {
                continue;
            }
            if around == 1u {
                seen[distinct] = bucket;
                distinct += 1u;
            }
            let first = run_start(bucket);
            let end = run_start(bucket + 1u);
            candidates += end - first;
            scan_run(first, end, i, capacity);
        }
    }
    // Visits are the candidates tested: every one but the query itself.
    end_query(candidates - 1u);
    if MODE == MODE_COUNT && capacity != 0u && found > capacity {
        atomicStore(&unkept_queries[1u + atomicAdd(&unkept_queries[0], 1u)], i);
    }
}
