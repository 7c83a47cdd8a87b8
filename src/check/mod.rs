//! `neighbench check`: every selected finder against the reference, on given points or on the
//! states of a simulated scene, with a JSON report and a printed table.
//!
//! The reference finder (default [`crate::solvers::default_reference`]) produces the lists that
//! the others must match exactly; in config mode it also drives the CPU SPH simulation, and
//! the finders are compared on the states at the config's check steps. A finder that cannot
//! run here (no GPU adapter) is `skipped` when it came from the default list, and an error
//! when it was named explicitly or `NEIGHBENCH_REQUIRE_GPU=1` is set.

mod checker;
mod config;
mod points;
mod report;
mod search;

pub use checker::{Checker, Origin};
pub use config::check_config;
pub use points::check_points;
pub use report::{
    CandidateReport, CheckReport, FinderReport, FinderStatus, ListsCheck, SCHEMA_VERSION, StepCheck,
};
pub use search::{LoadedSearch, PointsFiles, SearchExtensions, parse_box};
