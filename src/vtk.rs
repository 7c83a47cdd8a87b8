//! ParaView output: one legacy-format VTK file per written state, particles as vertices with
//! position, velocity, density, pressure and id, in world coordinates. `neighbench run --vtk N`
//! writes them every N steps under `<out>/vtk/`.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::Error;
use crate::sph::{ParticleState, SphParameters};

/// Writes `state` (with densities by id) as an ASCII legacy VTK poly-data file.
pub fn write_state(
    path: &Path,
    state: &ParticleState,
    density: &[f32],
    parameters: &SphParameters,
) -> Result<(), Error> {
    let n = state.len();
    let mut text = String::with_capacity(n * 96 + 256);
    let _ = writeln!(
        text,
        "# vtk DataFile Version 3.0\nneighbench particles\nASCII\nDATASET POLYDATA"
    );
    let _ = writeln!(text, "POINTS {n} double");
    for p in &state.positions {
        let w = state.lattice.to_world(*p);
        let _ = writeln!(text, "{} {} {}", w[0], w[1], w[2]);
    }
    let _ = writeln!(text, "VERTICES {n} {}", 2 * n);
    for i in 0..n {
        let _ = writeln!(text, "1 {i}");
    }
    let _ = writeln!(text, "POINT_DATA {n}\nVECTORS velocity float");
    for v in &state.velocities {
        let _ = writeln!(text, "{} {} {}", v[0], v[1], v[2]);
    }
    let _ = writeln!(text, "SCALARS density float 1\nLOOKUP_TABLE default");
    for &rho in density {
        let _ = writeln!(text, "{rho}");
    }
    let _ = writeln!(text, "SCALARS pressure float 1\nLOOKUP_TABLE default");
    for &rho in density {
        let _ = writeln!(text, "{}", parameters.pressure(rho));
    }
    let _ = writeln!(text, "SCALARS id int 1\nLOOKUP_TABLE default");
    for i in 0..n {
        let _ = writeln!(text, "{i}");
    }
    crate::io::write_atomically(path, text.as_bytes())
}
