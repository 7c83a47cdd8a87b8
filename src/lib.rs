//! neighbench: a research benchmark harness for fixed-radius neighbour search in particle
//! fluids.
//!
//! The same SPH step (Müller, Charypar & Gross 2003) runs through interchangeable neighbour
//! finders; every finder must return exactly the same neighbour sets, which the exact lattice
//! of [`lattice`] makes a bit-for-bit promise. Data flows from a validated [`config::Config`]
//! to a [`scene::Scene`] on the lattice, through a [`neighbours::NeighbourFinder`] to CSR
//! [`neighbours::NeighbourLists`] by id, into the [`sph`] step; [`check`] compares finders;
//! [`harness`] times every solver, [`results`] stores the records and [`plot`] draws them.
//!
//! The modules form layers, each importing only from those below it (bottom to top):
//! [`error`], [`rng`], [`io`], [`interrupt`], [`lattice`], [`points`]; [`tree`]; [`neighbours`]; [`sph`]; [`mesh`];
//! [`gpu`]; [`solvers`]; [`config`], [`scene`]; [`bench`](mod@bench), [`check`], [`compare`](mod@compare), [`harness`], [`results`],
//! [`plot`], [`verify`](mod@verify), [`vtk`]. [`verify()`](fn@verify) is the oracle for other
//! codes' lists.
#![warn(missing_docs)]

pub mod analysis;
pub mod bench;
pub mod check;
pub mod compare;
pub mod config;
pub mod error;
pub mod gpu;
pub mod harness;
pub mod interrupt;
pub mod io;
pub mod lattice;
pub mod mesh;
pub mod neighbours;
pub mod plot;
pub mod points;
pub mod results;
pub mod rng;
pub mod scene;
pub mod solvers;
pub mod sph;
pub mod tree;
pub mod verify;
pub mod vtk;

pub use error::{Error, InputError, SimulationError};
pub use verify::verify;
