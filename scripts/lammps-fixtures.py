#!/usr/bin/env python3
"""Writes the LAMMPS fixtures of tests/points.rs and tests/check_lists.rs with LAMMPS itself
(the `lammps` wheel from PyPI, which needs an MPI library: `pip install lammps mpich`), so
that the dump readers are tested on files they did not write.

400 atoms at random in a periodic 10³ box move 10 steps (LAMMPS sorts them in space, so its
dumps are not in id order), then one frame is written:

- atoms.dump: `dump custom` of id type x y z, full precision (%.17g);
- atoms-default.dump: the same atoms in LAMMPS's default format (6 significant digits);
- scaled.dump: `dump atom` (id type xs ys zs), full precision;
- pairs.dump: `dump local` of compute property/local patom1 patom2 (cutoff 1.5, the pair
  style's): each pair within the cutoff once, across the periodic boundaries too;
- triclinic-scaled.dump and triclinic-positions.dump: 200 atoms in a tilted box
  (xy = 2, xz = -1, yz = 1), as scaled and as plain positions;
- trajectory.dump: two frames, which the reader refuses;
- atoms.data: the 400 atoms as write_data writes them (atom style atomic, velocities after);
- full.data, sph.data and their -positions.dump: 100 atoms of atom styles full and sph (the
  SPH package's), whose positions lie in other columns.

    python3 scripts/lammps-fixtures.py tests/fixtures/lammps
"""
import sys
from pathlib import Path

from lammps import lammps

FULL = "modify format float %.17g"
# dump atom takes no float format, only a whole line's.
FULL_ATOM = 'modify format line "%d %d %.17g %.17g %.17g"'


def run(commands: str) -> None:
    engine = lammps(cmdargs=["-log", "none", "-screen", "none"])
    engine.commands_string(commands)
    engine.close()


def main(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    f = folder.resolve()
    run(f"""
units lj
atom_style atomic
boundary p p p
region box block 0 10 0 10 0 10
create_box 1 box
create_atoms 1 random 400 20261218 NULL
mass 1 1.0
velocity all create 1.0 4928459
pair_style zero 1.5
pair_coeff * *
neighbor 0.3 bin
fix move all nve
compute pairs all property/local patom1 patom2 cutoff type
run 10
dump pairs all local 1 {f}/pairs.dump c_pairs[1] c_pairs[2]
run 0
undump pairs
write_dump all custom {f}/atoms.dump id type x y z {FULL}
write_dump all custom {f}/atoms-default.dump id type x y z
write_dump all atom {f}/scaled.dump {FULL_ATOM}
write_data {f}/atoms.data
dump frames all custom 5 {f}/trajectory.dump id type x y z
run 5
""")
    run(f"""
units lj
atom_style atomic
boundary p p p
region box prism 0 10 0 10 0 10 2 -1 1
create_box 1 box
create_atoms 1 random 200 7 NULL
mass 1 1.0
write_dump all atom {f}/triclinic-scaled.dump {FULL_ATOM}
write_dump all custom {f}/triclinic-positions.dump id x y z {FULL}
""")


    for style in ["full", "sph"]:
        run(f"""
units lj
atom_style {style}
boundary p p p
region box block 0 10 0 10 0 10
create_box 1 box
create_atoms 1 random 100 11 NULL
mass 1 1.0
write_data {f}/{style}.data
write_dump all custom {f}/{style}-positions.dump id x y z {FULL}
""")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
