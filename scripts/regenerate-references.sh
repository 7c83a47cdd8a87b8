#!/usr/bin/env bash
# Regenerates every committed reference under results/ with one neighbench binary, so that all of
# them name one build commit and one machine (docs/reference-results.md lists what each shows).
# Run it from the top of a checkout, on a machine doing nothing else: the timings are part of the
# references. It takes about an hour on a 2-core machine with no GPU, where the GPU solvers run
# on Mesa's software driver.
#
#     cargo build --release          # at a clean commit: the binary embeds it
#     scripts/regenerate-references.sh target/release/neighbench
#
# Each step prints its wall time; a failing step stops the script.
set -euo pipefail

binary=$(realpath "${1:-target/release/neighbench}")
clouds=target/held-out-clouds

step() {
    local started=$SECONDS
    echo "== $*" >&2
    "$@"
    echo "== $(( SECONDS - started )) s" >&2
}

step "$binary" run bench-configs/default.json --out results/default
step "$binary" run bench-configs/paper-fig4-timing.json --finders cpu-grid,cpu-kdtree \
    --out results/paper-fig4-timing-cpu
step "$binary" run bench-configs/paper-fig4-timing.json --steps 10 --out results/paper-fig4-timing
step "$binary" run bench-configs/paper-fig4-dam.json --out results/paper-fig4-dam
step "$binary" run bench-configs/dam-obstacle.json --out results/dam-obstacle
step "$binary" run bench-configs/dam-paddle.json --out results/dam-paddle
step "$binary" run bench-configs/visits-every-step.json --particles 2048 --steps 3000 \
    --out results/visits-every-step
# The curve sort finished by median splits, alone with the same flags.
step "$binary" run bench-configs/visits-every-step.json --particles 2048 --steps 3000 \
    --finders gpu-quadtree-sort-split --out results/visits-every-step-sort-split
step "$binary" run bench-configs/paper-fig4-visits.json --particles 2048 --steps 4000 \
    --out results/paper-fig4-visits

# The CPU finders on the held-out clouds of issue 23: reports and the printed tables. The finders
# of each report are interleaved (one call of each a round), so that their ratios, and the
# thread scaling, come from the same minutes on a machine whose speed drifts.
step python3 scripts/held-out-clouds.py "$clouds"
mkdir -p results/bench-cpu
bench() {
    local cloud=$1 repeat=$2 report=$3
    shift 3
    (cd "$clouds" && "$binary" bench --points "$cloud.csv" --radius 0.0166 --repeat "$repeat" \
        --interleave --report "../../results/bench-cpu/$report.json" "$@") |
        tee "results/bench-cpu/$report.txt"
}
all=cpu-grid,cpu-octree,cpu-verlet,cpu-kdtree
for size in 65536 262144; do
    step bench "lattice-$size" 11 "lattice-$size" --finders "$all"
    step bench "shuffled-$size" 11 "shuffled-$size" --finders "$all"
done
step bench splash-262144 11 splash-262144 --finders "$all"
step bench lattice-1048576 7 lattice-1048576 --finders "$all"
step bench shuffled-1048576 7 shuffled-1048576 --finders "$all"
step bench lattice-1048576 7 lattice-1048576-threads --finders cpu-grid,cpu-octree --threads 1,2
# Issue 23's slope from 65,536 to 1,048,576 points and its two-thread ratio, from rounds of
# separate processes (each cloud's calls in a row), their medians over the rounds.
step python3 scripts/size-scaling.py --rounds 11 --out results/bench-cpu/scaling "$binary" "$clouds"
