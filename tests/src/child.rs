//! The test binary re-executed as a child process.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use crate::HarnessError;

/// The current test binary re-executed to run one `#[test]` function in
/// "child mode": the function returns at once unless the environment variable
/// it reads is set, and then prints a line starting with `READY` once it is
/// set up. SIGKILLed and reaped on drop.
#[derive(Debug)]
pub struct ChildProcess {
    child: Child,
    ready_line: String,
}

impl ChildProcess {
    /// Runs `current_exe --exact <test_fn> --nocapture --test-threads=1` with
    /// `env_var=value` and waits up to `timeout` for its `READY` line.
    pub fn spawn(
        test_fn: &str,
        env_var: &str,
        value: &str,
        timeout: Duration,
    ) -> Result<ChildProcess, HarnessError> {
        let exe = std::env::current_exe().map_err(|cause| HarnessError::Io {
            what: "finding the test executable".into(),
            cause,
        })?;
        let mut child = Command::new(&exe)
            .args(["--exact", test_fn, "--nocapture", "--test-threads=1"])
            .env(env_var, value)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|cause| HarnessError::Spawn {
                binary: exe.clone(),
                cause,
            })?;
        let (tx, rx) = mpsc::channel();
        if let Some(stdout) = child.stdout.take() {
            std::thread::spawn(move || {
                for line in BufReader::new(stdout).lines() {
                    let Ok(line) = line else { break };
                    // libtest may print its own text on the same line.
                    if let Some(at) = line.find("READY") {
                        let _ = tx.send(line[at..].to_owned());
                    }
                }
            });
        }
        let mut process = ChildProcess {
            child,
            ready_line: String::new(),
        };
        match rx.recv_timeout(timeout) {
            Ok(line) => {
                process.ready_line = line;
                Ok(process)
            }
            Err(_) => Err(HarnessError::Timeout {
                what: format!("child '{test_fn}' ({env_var}={value}) to print READY"),
                after: timeout,
            }),
        }
    }

    /// The `READY ...` line the child printed.
    pub fn ready_line(&self) -> &str {
        &self.ready_line
    }

    /// The child's process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// `kill -9` and reap.
    pub fn kill9(mut self) -> Result<ExitStatus, HarnessError> {
        self.child.kill().map_err(|cause| HarnessError::Io {
            what: "killing the child".into(),
            cause,
        })?;
        self.child.wait().map_err(|cause| HarnessError::Io {
            what: "reaping the child".into(),
            cause,
        })
    }
}

impl Drop for ChildProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
