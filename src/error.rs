//! The failures odolab tells apart, each with its exit code (DESIGN.md: 0 success, 2 bad input,
//! 3 simulator unreachable or protocol failure, 130 interrupted).

/// A failure with a known exit code; anything else exits 1.
#[derive(Debug, thiserror::Error)]
pub enum Failure {
    /// Bad flags, config or scene: the message names what was wrong and what is accepted.
    #[error("{0}")]
    BadInput(String),
    /// The simulator cannot be reached or spoke something we do not understand.
    #[error("{0}")]
    Simulator(String),
    /// Ctrl-C (or SIGTERM) ended a wait before the run began: nothing was acquired.
    #[error("{0}")]
    Interrupted(String),
}

impl Failure {
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::BadInput(_) => 2,
            Failure::Simulator(_) => 3,
            Failure::Interrupted(_) => EXIT_INTERRUPTED,
        }
    }
}

/// Exit code after a clean flush following Ctrl-C.
pub const EXIT_INTERRUPTED: u8 = 130;

/// Shorthand for a bad-input error.
pub fn bad_input(message: impl Into<String>) -> anyhow::Error {
    Failure::BadInput(message.into()).into()
}

/// The exit code for any error: the [`Failure`] inside the chain, else 1.
pub fn exit_code_of(err: &anyhow::Error) -> u8 {
    err.chain()
        .find_map(|e| e.downcast_ref::<Failure>())
        .map_or(1, Failure::exit_code)
}
