#!/usr/bin/env bash
# The GPU day: on a machine with a hardware GPU, checks that a hardware adapter is there and
# prints it, then times the GPU finders with `bench` (device and export times, beside cpu-grid)
# on the held-out lattices at 65,536 and 1,048,576 points, and runs the paper's Fig. 4 at paper
# size: time per step to 4,194,304 particles and node visits per step at 65,536. Everything
# lands in results/<adapter name>/. Sized for about 8 minutes on one H100 (not yet measured
# there). A software driver is refused (NEIGHBENCH_REQUIRE_GPU=hardware), never used silently.
#
#     cargo build --release
#     scripts/gpu-paper-size.sh [target/release/neighbench] [CLOUDS_FOLDER]
#
# CLOUDS_FOLDER holds lattice-65536.csv and lattice-1048576.csv from
# scripts/held-out-clouds.py; without it the script writes them, which needs python3 and numpy.
set -euo pipefail

binary=$(realpath "${1:-target/release/neighbench}")
clouds=${2:-target/held-out-clouds}
export NEIGHBENCH_REQUIRE_GPU=hardware

# A hardware adapter, or stop here: a tiny bench opens it and prints it (exit 2 on a software
# driver or none).
probe=$(mktemp -d)
trap 'rm -rf "$probe"' EXIT
printf 'x,y,z\n0,0,0\n0.5,0,0\n0,0.5,0\n0,0,0.5\n' > "$probe/points.csv"
"$binary" bench --points "$probe/points.csv" --radius 1 --finders gpu-grid --repeat 1 \
    --report "$probe/probe.json"
adapter=$(sed -n 's/.*"adapter": *"\([^"]*\)".*/\1/p' "$probe/probe.json" | head -n 1)
name=$(printf '%s' "$adapter" | tr '[:upper:]' '[:lower:]' | tr -c 'a-z0-9' '-' | tr -s '-' |
    sed 's/^-//; s/-$//')
out=results/${name:-gpu}
mkdir -p "$out"
echo "== adapter: $adapter; results in $out" >&2

if [ ! -f "$clouds/lattice-1048576.csv" ]; then
    python3 scripts/held-out-clouds.py "$clouds"
fi
for size in 65536 1048576; do
    "$binary" bench --points "$clouds/lattice-$size.csv" --radius 0.0166 \
        --finders 'cpu-grid,gpu-grid,gpu-grid(cell_divisions=2),gpu-quadtree,gpu-quadtree-sort' --repeat 11 \
        --report "$out/bench-lattice-$size.json" | tee "$out/bench-lattice-$size.txt"
done

"$binary" run bench-configs/paper-fig4-timing.json \
    --finders cpu-grid,gpu-grid,gpu-quadtree-swap,gpu-quadtree-pca \
    --particles 4096,16384,65536,262144,1048576,4194304 --out "$out/paper-fig4-timing"
"$binary" run bench-configs/paper-fig4-visits.json \
    --finders gpu-quadtree,gpu-quadtree-swap,gpu-quadtree-swap-extent,gpu-quadtree-bitonic,gpu-quadtree-bitonic-extent,gpu-quadtree-pca,gpu-grid \
    --steps 3000 --out "$out/paper-fig4-visits"
echo "== done: $out" >&2
