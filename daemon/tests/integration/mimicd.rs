//! A `mimicd` child process for the tests that drive the real binary (the
//! UDP link's counters, the arm clock): its stderr (and config file, if any)
//! in the temporary folder, killed and cleaned up on drop.

// Helpers outside `#[test]` functions unwrap too; clippy.toml's
// `allow-unwrap-in-tests` covers only the test functions themselves.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use mimic_client::Client;

/// How long `connect` and `wait_exit` wait before the test fails.
const PATIENCE: Duration = Duration::from_secs(20);

pub struct Mimicd {
    child: Child,
    prefix: String,
    log: PathBuf,
    config: Option<PathBuf>,
}

impl Mimicd {
    /// Starts `mimicd --prefix <prefix> --log-level info <args>`, with
    /// `--config <file>` holding `config` if given.
    pub fn spawn(prefix: String, args: &[String], config: Option<&str>) -> Mimicd {
        let dir = std::env::temp_dir();
        let log = dir.join(format!("mimic-{prefix}.log"));
        let config = config.map(|text| {
            let path = dir.join(format!("mimic-{prefix}.toml"));
            std::fs::write(&path, text).unwrap();
            path
        });
        let mut command = Command::new(env!("CARGO_BIN_EXE_mimicd"));
        if let Some(path) = &config {
            command.arg("--config").arg(path);
        }
        let child = command
            .args(["--prefix", &prefix, "--log-level", "info"])
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap();
        Mimicd {
            child,
            prefix,
            log,
            config,
        }
    }

    /// What the daemon has logged so far.
    pub fn log(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }

    /// A client of the daemon once it serves its prefix (fails if it exits
    /// or is not ready in 20 s).
    pub fn connect(&mut self) -> Client {
        let start = Instant::now();
        loop {
            if let Ok(Some(status)) = self.child.try_wait() {
                panic!("mimicd exited with {status}:\n{}", self.log());
            }
            match Client::connect(&self.prefix) {
                Ok(c) => return c,
                Err(e) if start.elapsed() > PATIENCE => {
                    let _ = self.child.kill();
                    panic!("mimicd not ready: {e}\n{}", self.log());
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        }
    }

    /// Waits for the child to exit on its own (a hang fails after 20 s).
    pub fn wait_exit(&mut self) -> ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status;
            }
            if start.elapsed() > PATIENCE {
                let _ = self.child.kill();
                panic!("mimicd did not exit:\n{}", self.log());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// SIGTERM, then the exit status.
    pub fn terminate(&mut self) -> ExitStatus {
        let pid = libc::pid_t::try_from(self.child.id()).unwrap();
        // SAFETY: kill with a valid pid and signal has no memory-safety preconditions.
        assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
        self.wait_exit()
    }
}

impl Drop for Mimicd {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_file(&self.log);
        if let Some(path) = &self.config {
            let _ = std::fs::remove_file(path);
        }
    }
}
