//! The failures odolab tells apart, each with its exit code (DESIGN.md: 0 success, 2 bad input,
//! 3 simulator unreachable or protocol failure, 130 interrupted).

/// The error a failure was made from: a message for the user, or the original error itself
/// (kept, so its type and its own sources stay reachable through the chain).
pub type Cause = Box<dyn std::error::Error + Send + Sync>;

/// A failure with a known exit code; anything else exits 1.
#[derive(Debug, thiserror::Error)]
pub enum Failure {
    /// Bad flags, config or scene, or an output that cannot be opened: the message names what
    /// was wrong and what is accepted.
    #[error(transparent)]
    BadInput(Cause),
    /// The simulator cannot be reached or spoke something we do not understand.
    #[error(transparent)]
    Simulator(Cause),
}

impl Failure {
    /// What the failure was made from (downcast it to reach the original error's type).
    pub fn cause(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        match self {
            Failure::BadInput(c) | Failure::Simulator(c) => c.as_ref(),
        }
    }

    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::BadInput(_) => 2,
            Failure::Simulator(_) => 3,
        }
    }
}

/// Exit code after a clean flush following Ctrl-C.
pub const EXIT_INTERRUPTED: u8 = 130;

/// A bad-input error from a message, or from the error that says what was wrong.
pub fn bad_input(cause: impl Into<Cause>) -> anyhow::Error {
    Failure::BadInput(cause.into()).into()
}

/// A simulator failure from a message, or from the error that made it.
pub fn simulator_failure(cause: impl Into<Cause>) -> anyhow::Error {
    Failure::Simulator(cause.into()).into()
}

/// The exit code for any error: the [`Failure`] inside the chain, else 1.
pub fn exit_code_of(err: &anyhow::Error) -> u8 {
    err.chain()
        .find_map(|e| e.downcast_ref::<Failure>())
        .map_or(1, Failure::exit_code)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("the cause")]
    struct Original;

    #[test]
    fn failures_keep_their_cause_and_its_exit_code() {
        let err = simulator_failure(Original);
        assert_eq!(exit_code_of(&err), 3);
        assert_eq!(format!("{err:#}"), "the cause");
        let failure = err.downcast_ref::<Failure>().expect("a Failure");
        assert!(failure.cause().downcast_ref::<Original>().is_some());
        let err = bad_input(format!("--tx {}: not finite", f64::NAN));
        assert_eq!(exit_code_of(&err), 2);
        assert_eq!(err.to_string(), "--tx NaN: not finite");
        assert_eq!(exit_code_of(&anyhow::anyhow!("other")), 1);
    }
}
