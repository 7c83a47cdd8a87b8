//! Where `gpu-grid`'s device time goes: each phase of one search recorded alone, submitted and
//! waited for (the sort by cell with its copies, the count pass, a density pass over the same
//! cell loop for comparison, and the list phases: offsets, fill, lists by id), the median of 5 wall times each, and the candidates tested
//! per query. Run with
//! `cargo run --release --example gpu_grid_phases -- POINTS RADIUS [CELL_DIVISIONS]`.
//! On a software driver (llvmpipe) the times are CPU work: a proxy for the work the kernels do,
//! never a GPU speed.

use neighbench::gpu::neighbour_pass::NeighbourPassParameters;
use std::path::Path;
use std::time::Instant;

use neighbench::gpu::GpuContext;
use neighbench::gpu::grid::{CellBox, Grid};
use neighbench::gpu::lists::ListPasses;
use neighbench::gpu::shader::NeighbourPass;
use neighbench::lattice::Lattice;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // SAFETY: first thing in `main`, while the process has one thread. Run from
    // `target/release/examples` rather than through cargo, the example has no runtime
    // directory, and the Vulkan loader's Wayland client would say so.
    #[cfg(unix)]
    unsafe {
        neighbench::gpu::context::quiet_display_runtime()
    };
    let arguments: Vec<String> = std::env::args().skip(1).collect();
    let [path, radius, rest @ ..] = arguments.as_slice() else {
        return Err("usage: gpu_grid_phases POINTS RADIUS [CELL_DIVISIONS]".into());
    };
    let support_radius: f32 = radius.parse()?;
    let divisions: u32 = rest.first().map_or(Ok(1), |d| d.parse())?;
    let points = neighbench::points::read_points(Path::new(path))?;
    let (lattice, positions) = Lattice::anchor_points(support_radius, &points, path)?;
    let spacing = lattice.spacing;
    let context = GpuContext::shared()?;
    println!("{}", context.adapter.summary());
    let cells = CellBox::around(&positions, support_radius, spacing, divisions);
    let n = positions.len() as u32;
    println!(
        "{n} points, {} buckets, reach {} (0: folded)",
        cells.bucket_count,
        cells.direct_reach()
    );
    let pass = NeighbourPassParameters::search(n, support_radius);
    let mut grid = Grid::new(context.clone(), "gpu-grid", cells, spacing, pass)?;
    let ids: Vec<u32> = (0..n).collect();
    grid.upload_positions(&positions, &ids);
    let time = |label: &str, record: &dyn Fn(&mut wgpu::CommandEncoder)| {
        let mut samples: Vec<f64> = (0..5)
            .map(|_| {
                let mut encoder = context.device.create_command_encoder(&Default::default());
                record(&mut encoder);
                let start = Instant::now();
                context.submit_and_wait("gpu_grid_phases", encoder).unwrap();
                start.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        samples.sort_by(f64::total_cmp);
        println!("{label:<40} {:>9.1} ms median", samples[2]);
    };
    time("sort by cell (assign .. gather)", &|e| {
        grid.encode_sort(e, false, None)
    });
    time("count pass (and its scratch lists)", &|e| {
        grid.encode_query(e, NeighbourPass::Count, None)
    });
    time("density pass, for comparison", &|e| {
        grid.encode_query(e, NeighbourPass::Density, None)
    });
    // The list phases, over the lists of one whole search (which makes their buffers).
    let lists = grid.neighbour_lists()?;
    println!("{} neighbour pairs", lists.ids.len());
    let buffers = grid.lists().expect("made by the search");
    time("offsets: copy, scan, scatter to ids, scan", &|e| {
        buffers.encode_offsets(e, grid.counts())
    });
    time("fill pass (lists by slot)", &|e| grid.encode_fill(e));
    time("lists by id, sorted", &|e| buffers.encode_by_id(e));
    time("count pass again", &|e| {
        grid.encode_query(e, NeighbourPass::Count, None)
    });
    let visits = grid.read_visits()?;
    let mean = visits.iter().map(|&v| v as f64).sum::<f64>() / visits.len().max(1) as f64;
    println!("candidates tested per query: {mean:.1}");
    Ok(())
}
