//! Writing to stdout without panicking when the reader goes away, and the
//! exit status of a command.

use std::io::{self, BufWriter, Write};
use std::process::ExitCode;

/// How a command ended (errors are `anyhow::Error`s and exit 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// Accepted, finished, or simply done: 0.
    Success,
    /// The command was rejected: 2.
    Rejected,
    /// The motion was aborted: 3.
    Aborted,
    /// A check failed (`replay --verify` diverged); the report is printed: 1.
    Failed,
    /// A recording lost data: 4.
    DataLost,
}

impl Exit {
    /// The process exit code.
    pub fn code(self) -> ExitCode {
        ExitCode::from(match self {
            Exit::Success => 0,
            Exit::Rejected => 2,
            Exit::Aborted => 3,
            Exit::Failed => 1,
            Exit::DataLost => 4,
        })
    }
}

/// Buffered stdout. A closed pipe surfaces as an `io::Error` of kind
/// `BrokenPipe`, which `main` turns into a quiet exit 0 (see [`is_broken_pipe`]).
#[derive(Debug)]
pub struct Out {
    inner: BufWriter<io::Stdout>,
}

impl Default for Out {
    fn default() -> Self {
        Out::new()
    }
}

impl Out {
    /// Stdout, buffered.
    pub fn new() -> Self {
        Out {
            inner: BufWriter::with_capacity(64 * 1024, io::stdout()),
        }
    }

    /// Writes one line (the newline is added).
    pub fn line(&mut self, text: &str) -> io::Result<()> {
        self.inner.write_all(text.as_bytes())?;
        self.inner.write_all(b"\n")
    }

    /// Writes one JSON value as a line.
    pub fn json(&mut self, value: &serde_json::Value) -> io::Result<()> {
        serde_json::to_writer(&mut self.inner, value).map_err(io::Error::from)?;
        self.inner.write_all(b"\n")
    }

    /// Writes a JSON value pretty-printed.
    pub fn json_pretty(&mut self, value: &serde_json::Value) -> io::Result<()> {
        serde_json::to_writer_pretty(&mut self.inner, value).map_err(io::Error::from)?;
        self.inner.write_all(b"\n")
    }

    /// Pushes what is buffered to the reader.
    pub fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl Drop for Out {
    fn drop(&mut self) {
        // Errors (a closed pipe) are reported by the explicit flushes.
        let _ = self.inner.flush();
    }
}

/// True if `error` (or its cause) is a closed stdout.
pub fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause
            .downcast_ref::<io::Error>()
            .is_some_and(|e| e.kind() == io::ErrorKind::BrokenPipe)
    })
}
