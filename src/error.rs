//! Errors and the exit codes they map to (docs/design.md contract 5).
//!
//! Bad input is an [`InputError`] that names its source (a file, or a command-line option),
//! the field and what is allowed; it maps to exit code 2. A simulation that blows up is a
//! [`SimulationError`] with the step at which it happened. [`Error`] gathers them for the
//! command line, which prints one line and exits with [`Error::exit_code`].

use std::fmt;

/// Bad input: a config, a points file or a command-line value that is out of range.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputError {
    /// Where the value came from: a file path, or an option such as `--radius`.
    pub source: String,
    /// The field, column or line that is wrong.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl InputError {
    /// An input error about `field` of `source`.
    pub fn new(
        source: impl Into<String>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self {
            source: source.into(),
            field: field.into(),
            message: message.into(),
        }
    }

    /// The same error attributed to another source (a file that held the value).
    pub fn with_source(mut self, source: impl Into<String>) -> Self {
        self.source = source.into();
        self
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.source, self.message)
        } else {
            write!(f, "{}: {}: {}", self.source, self.field, self.message)
        }
    }
}

impl std::error::Error for InputError {}

/// A simulation that produced a non-finite value or lost a particle from the tank.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("simulation blew up at step {step}: {reason}")]
pub struct SimulationError {
    /// The step (counted from 1) whose result was bad.
    pub step: usize,
    /// What went wrong, naming the particle.
    pub reason: String,
}

/// Everything a neighbench command can fail with.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input; exit code 2.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A finder that was explicitly required could not run (no device, say); exit code 2.
    #[error("{0}")]
    Unavailable(String),
    /// A finder failed while running (capacity overflow it could not recover from, device lost).
    #[error("finder {finder} failed: {reason}")]
    Finder {
        /// The finder's registry name.
        finder: String,
        /// What went wrong.
        reason: String,
    },
    /// The simulation blew up; exit code 3.
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    /// Some cases of a run failed while running; every result was written; exit code 3.
    #[error("{0}")]
    Failed(String),
    /// SIGINT or SIGTERM stopped the work after the step in progress; every finished result
    /// was written; exit code 128 + the signal.
    #[error("interrupted by {}", crate::interrupt::signal_name(*.0))]
    Interrupted(i32),
    /// Writing results failed; exit code 3.
    #[error("{path}: {source}")]
    Io {
        /// The file being written.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
}

impl Error {
    /// The process exit code for this error: 2 for bad input or a required finder that cannot
    /// run, 3 for a failure while running, 128 + the signal for an interrupt.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) | Error::Unavailable(_) => 2,
            Error::Finder { .. } | Error::Simulation(_) | Error::Failed(_) | Error::Io { .. } => 3,
            Error::Interrupted(signal) => 128 + signal,
        }
    }

    /// True for a failure of one finder's own (a finder error, a device it cannot have, a
    /// simulation that blew up), after which a bench or check goes on with the others.
    pub fn fails_one_finder(&self) -> bool {
        matches!(
            self,
            Error::Finder { .. } | Error::Unavailable(_) | Error::Simulation(_)
        )
    }
}
