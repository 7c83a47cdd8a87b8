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

#[cfg(feature = "full")]
pub mod analysis;
#[cfg(feature = "full")]
pub mod bench;
#[cfg(feature = "full")]
pub mod check;
#[cfg(feature = "full")]
pub mod compare;
#[cfg(feature = "full")]
pub mod config;
pub mod error;
#[cfg(feature = "full")]
pub mod gpu;
#[cfg(feature = "full")]
pub mod harness;
pub mod interrupt;
pub mod io;
pub mod lattice;
#[cfg(feature = "full")]
pub mod mesh;
pub mod neighbours;
#[cfg(feature = "full")]
pub mod plot;
pub mod points;
#[cfg(feature = "full")]
pub mod results;
pub mod rng;
#[cfg(feature = "full")]
pub mod scene;
#[cfg(feature = "full")]
pub mod solvers;
#[cfg(feature = "full")]
pub mod sph;
pub mod timing;
pub mod tree;
pub mod verify;
#[cfg(feature = "full")]
pub mod vtk;

pub use error::{Error, InputError, SimulationError};
pub use verify::verify;
