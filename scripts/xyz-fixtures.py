#!/usr/bin/env python3
"""Writes the XYZ fixtures of tests/points.rs with ASE itself, so that the XYZ reader is
tested on files it did not write: 200 random points in a 3 nm cube as a plain XYZ file
(`ase.io.write(format="xyz")`), as extended XYZ with a periodic cell and velocities beside the
positions (`format="extxyz"`, 8 decimals), as a two-frame extended XYZ trajectory, which the
reader refuses, and as a CSV of the same points.

    python3 scripts/xyz-fixtures.py tests/fixtures/xyz
"""
import sys
from pathlib import Path

import numpy as np
from ase import Atoms
from ase.io import write


def main(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(20261218)
    points = rng.random((200, 3)) * 30.0
    atoms = Atoms("H100O100", positions=points)
    write(folder / "plain.xyz", atoms, format="xyz")
    atoms.set_cell([30.0, 30.0, 30.0])
    atoms.pbc = True
    atoms.arrays["vel"] = rng.random((200, 3))
    write(folder / "extended.xyz", atoms, format="extxyz")
    write(folder / "trajectory.xyz", [atoms, atoms], format="extxyz")
    np.savetxt(folder / "points.csv", atoms.positions, delimiter=",", header="x,y,z",
               comments="", fmt="%.17g")
    print(f"{len(points)} points")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
