"""Writes the held-out clouds that `neighbench bench` is measured on (docs/reference-results.md):
jittered lattices at SPH spacing (about 19 neighbours within h = 0.0166 m at spacing 0.01 m),
with ids coherent and shuffled, at 65,536, 262,144 and 1,048,576 points, and a splash: a dense
pool of 200,000 points at about 95 neighbours under a sparse spray of 62,144.

    pip install numpy
    python3 scripts/held-out-clouds.py FOLDER
    neighbench bench --points FOLDER/lattice-65536.csv --radius 0.0166
"""

import os
import sys

import numpy as np

RADIUS = 0.0166
SPACING = 0.01


def lattice(rng, shape):
    """A lattice of `shape` points at SPACING, each jittered by up to a tenth of it."""
    axes = [np.arange(count) for count in shape]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3) * SPACING
    return grid + rng.uniform(-0.1 * SPACING, 0.1 * SPACING, grid.shape)


def splash(rng, total=262_144, pool=200_000, neighbours=96):
    """A cube of `pool` uniform points at `neighbours` per h-ball, and the rest sparse above."""
    ball = 4.0 / 3.0 * np.pi * RADIUS**3
    side = (pool * ball / neighbours) ** (1.0 / 3.0)
    dense = rng.uniform(0.0, side, (pool, 3))
    spray = rng.uniform([0.0, side, 0.0], [4 * side, 5 * side, 4 * side], (total - pool, 3))
    return np.concatenate([dense, spray])


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: held-out-clouds.py FOLDER")
    folder = sys.argv[1]
    os.makedirs(folder, exist_ok=True)
    rng = np.random.default_rng(5)

    def save(name, points):
        path = os.path.join(folder, f"{name}.csv")
        np.savetxt(path, points, delimiter=",", header="x,y,z", comments="", fmt="%.7f")
        print(path)

    for count, shape in [(65_536, (64, 32, 32)), (262_144, (64, 64, 64)), (1_048_576, (128, 128, 64))]:
        points = lattice(rng, shape)
        save(f"lattice-{count}", points)
        save(f"shuffled-{count}", points[rng.permutation(len(points))])
    save("splash-262144", splash(rng))


if __name__ == "__main__":
    main()
