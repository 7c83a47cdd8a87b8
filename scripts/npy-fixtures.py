#!/usr/bin/env python3
"""Writes the NumPy fixtures of tests/check_lists.rs with NumPy itself, so that the .npy
reader is tested on files it did not write: 300 random points in f64 (C order), the same
points in f32 Fortran order, a CSV of them with extra columns in another order, and their
neighbour pairs within RADIUS found by brute force in f64 (d^2 <= h^2), as ordered int64 pairs
and as unordered uint32 pairs (i < j); and .npz archives: the points alone (numpy.savez) and
the lists as CSR offsets and ids (numpy.savez_compressed, deflated), the points as arrays x, y
and z beside an id (numpy.savez) and as float32 `positions` beside velocities and masses
(numpy.savez_compressed), and the points and the unordered pairs as text through gzip
(numpy.savetxt), and the points as numpy.savetxt writes them by default (no header). Record
arrays too: the
points as fields x, y (big-endian), z among others (an int64 id, text, a flag, a half float,
padding of an aligned dtype), and as a float32 3-vector field `pos` beside `vel` and `mass`;
and the ordered pairs as fields i, j, which a pairs reader refuses.

    python3 scripts/npy-fixtures.py tests/fixtures/npy
"""
import gzip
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
    # As simulation codes save their state: coordinates as three arrays, or the points named
    # `positions` in float32 beside other arrays.
    np.savez(folder / "points-xyz.npz", id=np.arange(len(points)), x=points[:, 0],
             y=points[:, 1], z=points[:, 2])
    np.savez_compressed(folder / "points-positions.npz", velocities=np.zeros((len(points), 3)),
                        positions=points.astype(np.float32), masses=np.ones(len(points)))
    offsets = np.concatenate([[0], np.cumsum(within.sum(axis=1))]).astype(np.uint32)
    np.savez_compressed(folder / "lists-csr.npz", offsets=offsets, ids=j.astype(np.int32))
    mixed = np.dtype(
        [("id", "<i8"), ("flag", "?"), ("x", "<f8"), ("name", "<U5"), ("y", ">f8"),
         ("h", "<f2"), ("z", "<f8")],
        align=True,
    )
    records = np.zeros(len(points), dtype=mixed)
    records["id"] = np.arange(len(points))
    records["name"] = "water"
    records["x"], records["y"], records["z"] = points.T
    np.save(folder / "points-records.npy", records)
    vectors = np.zeros(len(points), dtype=[("pos", "<f4", (3,)), ("vel", "<f4", (3,)), ("mass", "<f8")])
    vectors["pos"] = points
    vectors["mass"] = 1.0
    np.save(folder / "points-records-pos.npy", vectors)
    pair_records = np.zeros(len(i), dtype=[("i", "<i8"), ("j", "<i8")])
    pair_records["i"], pair_records["j"] = i, j
    np.save(folder / "pairs-records.npy", pair_records)
    # Gzip, as numpy.savetxt writes a name ending in .gz (here into a gzip stream of fixed
    # time, so that the file is the same at every run).
    with gzip.GzipFile(folder / "points.csv.gz", "wb", mtime=0) as stream:
        np.savetxt(stream, points, delimiter=",", header="x,y,z", comments="")
    with gzip.GzipFile(folder / "pairs-unordered.csv.gz", "wb", mtime=0) as stream:
        np.savetxt(stream, np.stack([i[upper], j[upper]], axis=1), fmt="%d")
    # numpy.savetxt at its defaults: no header, spaces, %.18e.
    np.savetxt(folder / "points-savetxt.txt", points)
    print(f"{len(points)} points, {len(i)} ordered pairs within {RADIUS}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
