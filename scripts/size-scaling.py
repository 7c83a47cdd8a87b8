#!/usr/bin/env python3
"""Issue 23's two scaling figures, from rounds of separate `neighbench bench` processes: the
log-log slope of a finder's time from the 65,536-point lattice to the 1,048,576-point one
(target: at most 1.02), and how much faster two threads run than one at 1,048,576 (target: at
least 1.8x). Standard library only.

    python3 scripts/size-scaling.py [--rounds 9] [--finder cpu-grid] [--out PREFIX] \
        BINARY CLOUDS_FOLDER

CLOUDS_FOLDER holds lattice-65536.csv and lattice-1048576.csv (scripts/held-out-clouds.py).
Each round runs two processes, in the opposite order every other round:
- the small lattice on 2 threads, its calls in a row (`--threads 2 --repeat 21`), as a
  simulation calls a finder every step: its lists and particles stay in the cache between calls;
- the large lattice at 1 and 2 threads in the same rounds (`--threads 1,2 --interleave
  --repeat 7`), so that the thread ratio comes from the same seconds.
A round's slope compares two processes seconds apart. The machines this runs on drift by more
than that within minutes, so the figures are the medians over the rounds, with every round
printed. Two clouds interleaved in one process would instead empty the small cloud's cache
before each of its calls. With --out, the rounds and medians are also written to PREFIX.json
and the printed table to PREFIX.txt.
"""

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile

SMALL, LARGE = 65536, 1048576
RADIUS = "0.0166"


def bench(binary, cloud, finder, extra):
    """Runs one bench process; returns its report."""
    with tempfile.TemporaryDirectory() as folder:
        report = os.path.join(folder, "report.json")
        command = [binary, "bench", "--points", cloud, "--radius", RADIUS, "--finders", finder,
                   "--report", report, *extra]
        done = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              text=True)
        if done.returncode != 0:
            sys.exit(f"{' '.join(command)}: exit {done.returncode}\n{done.stderr}")
        with open(report) as f:
            return json.load(f)


def median_of(report, name):
    """The median ms of the finder named `name` in `report`."""
    for timing in report["finders"]:
        if timing["name"] == name:
            return timing["median_ms"], timing["pairs"]
    sys.exit(f"{name} is not in the report: {[t['name'] for t in report['finders']]}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("binary")
    parser.add_argument("clouds")
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--finder", default="cpu-grid")
    parser.add_argument("--out", help="writes PREFIX.json and PREFIX.txt")
    arguments = parser.parse_args()
    if arguments.rounds < 1:
        sys.exit("--rounds must be at least 1")
    binary = os.path.realpath(arguments.binary)
    small_cloud = os.path.join(arguments.clouds, f"lattice-{SMALL}.csv")
    large_cloud = os.path.join(arguments.clouds, f"lattice-{LARGE}.csv")
    for cloud in (small_cloud, large_cloud):
        if not os.path.isfile(cloud):
            sys.exit(f"{cloud} is missing: run scripts/held-out-clouds.py {arguments.clouds}")
    finder = arguments.finder
    lines = []

    def say(line):
        print(line, flush=True)
        lines.append(line)

    say(f"{finder}: lattice {SMALL} (2 threads, calls in a row) against lattice {LARGE} "
        f"(1 and 2 threads interleaved), {arguments.rounds} rounds")
    say(f"{'round':>5} {'small ms':>9} {'large ms':>9} {'1 thread':>9} {'slope':>6} "
        f"{'2t/1t':>6}")
    rounds, machine, commit = [], None, None
    for number in range(arguments.rounds):
        order = ["small", "large"] if number % 2 == 0 else ["large", "small"]
        reports = {}
        for which in order:
            if which == "small":
                reports[which] = bench(binary, small_cloud, finder,
                                       ["--repeat", "21", "--threads", "2"])
            else:
                reports[which] = bench(binary, large_cloud, finder,
                                       ["--repeat", "7", "--threads", "1,2", "--interleave"])
        small, small_pairs = median_of(reports["small"], finder)
        large, large_pairs = median_of(reports["large"], f"{finder} (2 threads)")
        one_thread, _ = median_of(reports["large"], f"{finder} (1 thread)")
        machine = reports["large"]["machine"]
        commit = reports["large"]["provenance"]["build_commit"]
        slope = math.log(large / small) / math.log(LARGE / SMALL)
        rounds.append({
            "order": order,
            "small_ms": small,
            "large_ms": large,
            "large_one_thread_ms": one_thread,
            "slope": slope,
            "thread_speedup": one_thread / large,
            "small_pairs": small_pairs,
            "large_pairs": large_pairs,
            "date": machine["date"],
        })
        say(f"{number:>5} {small:>9.2f} {large:>9.2f} {one_thread:>9.2f} {slope:>6.3f} "
            f"{one_thread / large:>6.2f}")
    median = {key: statistics.median(r[key] for r in rounds)
              for key in ("small_ms", "large_ms", "large_one_thread_ms", "slope",
                          "thread_speedup")}
    slope_of_medians = math.log(median["large_ms"] / median["small_ms"]) / math.log(LARGE / SMALL)
    pairs_slope = math.log(rounds[0]["large_pairs"] / rounds[0]["small_pairs"]) / math.log(
        LARGE / SMALL)
    say(f"medians: small {median['small_ms']:.2f} ms, large {median['large_ms']:.2f} ms "
        f"(1 thread {median['large_one_thread_ms']:.2f}); slope: median {median['slope']:.3f}, "
        f"of the medians {slope_of_medians:.3f} (the pairs found alone: {pairs_slope:.3f}); "
        f"2 threads against 1: median {median['thread_speedup']:.2f}x")
    say(f"binary at commit {commit}, {machine['cpu_model']}, {machine['cores']} cores")
    if arguments.out:
        with open(arguments.out + ".json", "w") as f:
            json.dump({
                "finder": finder,
                "build_commit": commit,
                "machine": machine,
                "small_points": SMALL,
                "large_points": LARGE,
                "rounds": rounds,
                "medians": median,
                "slope_of_medians": slope_of_medians,
                "pairs_slope": pairs_slope,
            }, f, indent=2)
            f.write("\n")
        with open(arguments.out + ".txt", "w") as f:
            f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
