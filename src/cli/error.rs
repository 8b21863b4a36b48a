//! The command line's failures and their exit codes: usage errors exit 2, failed work 1.
//! Library errors get their flag where the options are validated (`options`), once.

/// A failure, with the exit code it calls for.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// Bad input: exit 2.
    #[error("{0}")]
    Usage(String),
    /// The work failed: exit 1.
    #[error("{0}")]
    Failed(String),
    /// Standard output could not be written: exit 1, or quietly 0 for a closed pipe (as
    /// Unix tools do under `| head`).
    #[error("writing to standard output failed: {0}")]
    Stdout(std::io::Error),
}

impl AppError {
    pub fn code(&self) -> i32 {
        match self {
            AppError::Usage(_) => 2,
            AppError::Failed(_) | AppError::Stdout(_) => 1,
        }
    }
}

/// `FLAG VALUE: WHY`, the one shape of every usage error.
pub fn usage(flag: &str, value: impl std::fmt::Display, why: impl std::fmt::Display) -> AppError {
    AppError::Usage(format!("{flag} {value}: {why}"))
}

/// A failure of the work itself (a GPU run, a write), as one line.
pub fn failed(why: impl std::fmt::Display) -> AppError {
    AppError::Failed(why.to_string())
}
