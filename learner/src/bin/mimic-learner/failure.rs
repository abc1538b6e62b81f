//! How a command of `mimic-learner` fails: the error and the exit code it
//! maps to (see `EXIT_CODES` in `args.rs`), shared by every command module.

use std::fmt::Display;

use anyhow::anyhow;

/// An error and the exit code it maps to.
#[derive(Debug)]
pub struct Failure {
    /// The exit code (see `EXIT_CODES`).
    pub code: u8,
    /// What went wrong.
    pub error: anyhow::Error,
}

/// A command's result.
pub(crate) type Result<T> = std::result::Result<T, Failure>;

/// Attaches an exit code to an error.
pub(crate) trait Code<T> {
    fn code(self, code: u8) -> Result<T>;
}

impl<T, E: Into<anyhow::Error>> Code<T> for std::result::Result<T, E> {
    fn code(self, code: u8) -> Result<T> {
        self.map_err(|e| Failure {
            code,
            error: e.into(),
        })
    }
}

pub(crate) const USAGE: u8 = 1;
pub(crate) const INPUT: u8 = 2;
pub(crate) const MODEL: u8 = 3;
pub(crate) const OUTPUT: u8 = 4;
pub(crate) const ROBOT: u8 = 5;
pub(crate) const UNSOLVED: u8 = 6;

pub(crate) fn usage(msg: impl Display) -> Failure {
    Failure {
        code: USAGE,
        error: anyhow!("{msg}"),
    }
}
