#!/usr/bin/env python3
"""Writes the NumPy fixtures of tests/check_lists.rs with NumPy itself, so that the .npy
reader is tested on files it did not write: 300 random points in f64 (C order), the same
points in f32 Fortran order, a CSV of them with extra columns in another order, and their
neighbour pairs within RADIUS found by brute force in f64 (d^2 <= h^2), as ordered int64 pairs
and as unordered uint32 pairs (i < j); and .npz archives: the points alone (numpy.savez) and
the lists as CSR offsets and ids (numpy.savez_compressed, deflated).

    python3 scripts/npy-fixtures.py tests/fixtures/npy
"""
import sys
from pathlib import Path

import numpy as np

RADIUS = 0.125


def main(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    points = np.random.default_rng(20261215).random((300, 3))
    np.save(folder / "points.npy", points)
    np.save(folder / "points-f4-fortran.npy", np.asfortranarray(points.astype(np.float32)))
    with open(folder / "points-extra-columns.csv", "w") as csv:
        csv.write("id,Z,density,X,Y\n")
        for i, (x, y, z) in enumerate(points):
            csv.write(f"{i},{float(z)!r},1000.0,{float(x)!r},{float(y)!r}\n")
    difference = points[:, None, :] - points[None, :, :]
    within = (difference ** 2).sum(axis=2) <= RADIUS * RADIUS
    np.fill_diagonal(within, False)
    i, j = np.nonzero(within)
    np.save(folder / "pairs-ordered.npy", np.stack([i, j], axis=1).astype(np.int64))
    upper = i < j
    np.save(folder / "pairs-unordered.npy", np.stack([i[upper], j[upper]], axis=1).astype(np.uint32))
    np.savez(folder / "points.npz", points=points)
    offsets = np.concatenate([[0], np.cumsum(within.sum(axis=1))]).astype(np.uint32)
    np.savez_compressed(folder / "lists-csr.npz", offsets=offsets, ids=j.astype(np.int32))
    print(f"{len(points)} points, {len(i)} ordered pairs within {RADIUS}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
