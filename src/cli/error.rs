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

/// A library message in the command line's words: each of the library's names for an option
/// (`gridmap::wording`) becomes the flag that sets it. Applied once, where errors and notes
/// are printed.
pub fn flagged(text: &str) -> String {
    use gridmap::wording::*;
    let flags: [(&str, &str); 9] = [
        (CPU_BACKEND, "--backend cpu"),
        (GPU_BACKEND, "--backend gpu"),
        (ADAPTER_FILTER, "--adapter"),
        (FIELD_UNITS, "--field-units"),
        (FIELD_OUTSIDE, "--field-outside"),
        (CHANNEL_HEIGHT, "--height"),
        (SWITCHING, "switching edges (--switching)"),
        (QUICK, "--quick"),
        (SWEEP_PART, "a part written by `gridmap sweep --shard`"),
    ];
    flags
        .iter()
        .fold(text.to_string(), |t, (words, flag)| t.replace(words, flag))
}

#[cfg(test)]
mod tests {
    use super::flagged;

    #[test]
    fn every_library_word_becomes_a_flag() {
        for (name, words) in gridmap::wording::ALL {
            let text = format!("x {words} y");
            assert_ne!(flagged(&text), text, "{name} has no flag");
            assert!(flagged(&text).contains("--"), "{name}");
        }
        // Negative control: a message without the library's words is left as it is.
        assert_eq!(flagged("no adapter opens"), "no adapter opens");
    }
}
