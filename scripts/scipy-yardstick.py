#!/usr/bin/env python3
"""How fast this machine is now, by a yardstick issue 23 also timed: scipy's cKDTree, built and
queried for every pair (`query_pairs(h, output_type="ndarray")`) on the 65,536-point held-out
lattice, which took 68-73 ms on the day TreeNSearch's figures of that issue were taken. In
rounds, each the median of a few scipy calls and then a `neighbench bench` process of a finder
on the same cloud, so that the finder's time and the yardstick come from the same minutes: where
scipy takes what it took then, the issue's TreeNSearch figures are a fair comparison for the
finder's. scipy's query runs on one core: the yardstick says nothing of a second core, whose
share of the machine swings most (`cpu-grid` on 2 threads took 3.78 ms in one set of rounds and
5.34 in another minutes later, beside the same 68 ms of scipy). Needs numpy and scipy.

    python3 scripts/scipy-yardstick.py [--rounds 8] [--finder cpu-grid] BINARY CLOUDS_FOLDER
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.spatial import cKDTree

POINTS = 65536
RADIUS = 0.0166


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("binary")
    parser.add_argument("clouds")
    parser.add_argument("--rounds", type=int, default=8)
    parser.add_argument("--finder", default="cpu-grid")
    arguments = parser.parse_args()
    cloud = os.path.join(arguments.clouds, f"lattice-{POINTS}.csv")
    if not os.path.isfile(cloud):
        sys.exit(f"{cloud} is missing: run scripts/held-out-clouds.py {arguments.clouds}")
    points = np.loadtxt(cloud, delimiter=",", skiprows=1)
    scipy_ms, finder_ms = [], []
    for number in range(arguments.rounds):
        calls = []
        for _ in range(7):
            started = time.perf_counter()
            pairs = cKDTree(points).query_pairs(RADIUS, output_type="ndarray")
            calls.append((time.perf_counter() - started) * 1000)
        scipy_ms.append(statistics.median(calls))
        with tempfile.TemporaryDirectory() as folder:
            report = os.path.join(folder, "report.json")
            command = [os.path.realpath(arguments.binary), "bench", "--points", cloud,
                       "--radius", str(RADIUS), "--finders", arguments.finder,
                       "--repeat", "21", "--report", report]
            done = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                  text=True)
            if done.returncode != 0:
                sys.exit(f"{' '.join(command)}: exit {done.returncode}\n{done.stderr}")
            with open(report) as f:
                finder_ms.append(json.load(f)["finders"][0]["median_ms"])
        print(f"round {number}: scipy {scipy_ms[-1]:.1f} ms ({len(pairs)} pairs), "
              f"{arguments.finder} {finder_ms[-1]:.2f} ms", flush=True)
    print(f"medians: scipy {statistics.median(scipy_ms):.1f} ms (68-73 on issue 23's day), "
          f"{arguments.finder} {statistics.median(finder_ms):.2f} ms")


if __name__ == "__main__":
    main()
