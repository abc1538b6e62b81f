//! One `mimicd` process on its own prefix.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use mimic_client::Client;

use crate::binary::mimicd_binary;
use crate::{DROP_GRACE, EXIT_TIMEOUT, HarnessError, START_TIMEOUT, log_tail};

/// Process-wide counter that keeps prefixes and log names unique.
static COUNTER: AtomicU32 = AtomicU32::new(0);

/// A prefix unique on this machine: `hil-<name>-<pid>-<n>`, with characters a
/// prefix may not hold replaced by `_`.
pub fn unique_prefix(name: &str) -> String {
    let clean: String = name
        .chars()
        .take(60)
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    format!("hil-{clean}-{}-{n}", std::process::id())
}

/// One `mimicd --backend sim --clock virtual` process.
#[derive(Debug)]
pub struct Daemon {
    child: Child,
    prefix: String,
    log: PathBuf,
    exited: Option<ExitStatus>,
}

impl Daemon {
    /// Starts `mimicd` on a new unique prefix made from `name` (see
    /// [`unique_prefix`]) and waits up to [`START_TIMEOUT`] until a client
    /// can connect.
    pub fn start(name: &str) -> Result<Daemon, HarnessError> {
        Daemon::start_on(&unique_prefix(name))
    }

    /// Starts `mimicd` on `prefix` (e.g. the prefix of a daemon that was
    /// killed) and waits up to [`START_TIMEOUT`] until a client can connect.
    pub fn start_on(prefix: &str) -> Result<Daemon, HarnessError> {
        Daemon::start_with(prefix, None)
    }

    /// Starts `mimicd` on `prefix` with `config` (TOML text, written to a file
    /// beside the log and passed with `--config`; the flags still set backend,
    /// clock and prefix).
    pub fn start_configured(name: &str, config: &str) -> Result<Daemon, HarnessError> {
        Daemon::start_with(&unique_prefix(name), Some(config))
    }

    /// Starts `mimicd` on a new unique prefix made from `name` with `flags`
    /// in place of the default `--backend sim --clock virtual --log-level
    /// warn` (e.g. `--backend udp --robot ADDR:PORT --clock realtime`), and
    /// `config` (TOML text, as in [`Daemon::start_configured`]) if given.
    pub fn start_with_flags(
        name: &str,
        flags: &[String],
        config: Option<&str>,
    ) -> Result<Daemon, HarnessError> {
        Daemon::start_full(&unique_prefix(name), flags, config)
    }

    fn start_with(prefix: &str, config: Option<&str>) -> Result<Daemon, HarnessError> {
        let flags: Vec<String> = [
            "--backend",
            "sim",
            "--clock",
            "virtual",
            "--log-level",
            "warn",
        ]
        .into_iter()
        .map(str::to_owned)
        .collect();
        Daemon::start_full(prefix, &flags, config)
    }

    fn start_full(
        prefix: &str,
        flags: &[String],
        config: Option<&str>,
    ) -> Result<Daemon, HarnessError> {
        let binary = mimicd_binary()?;
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let log = std::env::temp_dir().join(format!("mimic-tests-{prefix}.{n}.log"));
        let mut config_args = Vec::new();
        if let Some(text) = config {
            let path = std::env::temp_dir().join(format!("mimic-tests-{prefix}.{n}.toml"));
            std::fs::write(&path, text).map_err(|cause| HarnessError::Io {
                what: format!("writing {}", path.display()),
                cause,
            })?;
            config_args.push("--config".to_owned());
            config_args.push(path.display().to_string());
        }
        let io = |what: String| move |cause| HarnessError::Io { what, cause };
        let stderr = File::create(&log).map_err(io(format!("creating {}", log.display())))?;
        let stdout = stderr
            .try_clone()
            .map_err(io(format!("opening {}", log.display())))?;
        let child = Command::new(&binary)
            .args(flags)
            .args(["--prefix", prefix])
            .args(&config_args)
            .stdin(Stdio::null())
            .stdout(stdout)
            .stderr(stderr)
            .spawn()
            .map_err(|cause| HarnessError::Spawn {
                binary: binary.clone(),
                cause,
            })?;
        let mut daemon = Daemon {
            child,
            prefix: prefix.to_owned(),
            log,
            exited: None,
        };
        daemon.wait_ready(START_TIMEOUT)?;
        Ok(daemon)
    }

    fn wait_ready(&mut self, timeout: Duration) -> Result<(), HarnessError> {
        let start = Instant::now();
        loop {
            if let Some(status) = self.try_wait()? {
                return Err(self.exited_error(status));
            }
            let last_error = match Client::connect(&self.prefix) {
                Ok(_) => return Ok(()),
                Err(e) => e.to_string(),
            };
            if start.elapsed() >= timeout {
                return Err(HarnessError::NotReady {
                    prefix: self.prefix.clone(),
                    log: self.log.clone(),
                    after: timeout,
                    last_error,
                });
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    fn exited_error(&self, status: ExitStatus) -> HarnessError {
        HarnessError::Exited {
            prefix: self.prefix.clone(),
            log: self.log.clone(),
            status,
            log_tail: log_tail(&self.log),
        }
    }

    /// The daemon's prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The daemon's process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The file that holds the daemon's stdout and stderr.
    pub fn log_path(&self) -> &Path {
        &self.log
    }

    /// The end of the daemon's log.
    pub fn log_tail(&self) -> String {
        log_tail(&self.log)
    }

    /// One line for assertion messages: pid, prefix and log file.
    pub fn describe(&self) -> String {
        format!(
            "mimicd pid {} on prefix '{}' (log: {})",
            self.pid(),
            self.prefix,
            self.log.display()
        )
    }

    /// A new client connected to this daemon.
    pub fn client(&self) -> Result<Client, HarnessError> {
        Ok(Client::connect(&self.prefix)?)
    }

    /// The exit status if the process has exited (it is reaped then).
    pub fn try_wait(&mut self) -> Result<Option<ExitStatus>, HarnessError> {
        if self.exited.is_some() {
            return Ok(self.exited);
        }
        let status = self.child.try_wait().map_err(|cause| HarnessError::Io {
            what: format!("waiting for {}", self.describe()),
            cause,
        })?;
        self.exited = status;
        Ok(status)
    }

    /// True while the process has not exited.
    pub fn is_running(&mut self) -> Result<bool, HarnessError> {
        Ok(self.try_wait()?.is_none())
    }

    /// Sends `signal` (e.g. `libc::SIGTERM`) to the process, unless it has
    /// already been reaped.
    pub fn signal(&mut self, signal: libc::c_int) -> Result<(), HarnessError> {
        if self.try_wait()?.is_some() {
            return Ok(());
        }
        let pid = libc::pid_t::try_from(self.child.id()).map_err(|_| HarnessError::Io {
            what: format!("pid of {}", self.describe()),
            cause: std::io::Error::from(std::io::ErrorKind::InvalidData),
        })?;
        // SAFETY: kill(2) has no memory-safety preconditions; the pid is our
        // own child, not yet reaped, so it cannot have been reused.
        let rc = unsafe { libc::kill(pid, signal) };
        if rc != 0 {
            return Err(HarnessError::Io {
                what: format!("sending signal {signal} to {}", self.describe()),
                cause: std::io::Error::last_os_error(),
            });
        }
        Ok(())
    }

    /// Waits up to `timeout` for the process to exit.
    pub fn wait_exit(&mut self, timeout: Duration) -> Result<ExitStatus, HarnessError> {
        let start = Instant::now();
        loop {
            if let Some(status) = self.try_wait()? {
                return Ok(status);
            }
            if start.elapsed() >= timeout {
                return Err(HarnessError::Timeout {
                    what: format!("{} to exit", self.describe()),
                    after: timeout,
                });
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// `kill -9`, then reaps the process.
    pub fn kill9(&mut self) -> Result<ExitStatus, HarnessError> {
        self.signal(libc::SIGKILL)?;
        self.wait_exit(EXIT_TIMEOUT)
    }

    /// SIGTERM, then waits up to [`EXIT_TIMEOUT`] for the exit.
    pub fn sigterm_and_wait(&mut self) -> Result<ExitStatus, HarnessError> {
        self.signal(libc::SIGTERM)?;
        self.wait_exit(EXIT_TIMEOUT)
    }
}

impl Drop for Daemon {
    /// SIGTERM, then SIGKILL after [`DROP_GRACE`]. The log file is removed
    /// unless the thread is panicking (a failing test), when its path is
    /// printed.
    fn drop(&mut self) {
        if self.exited.is_none() {
            let terminated =
                self.signal(libc::SIGTERM).is_ok() && self.wait_exit(DROP_GRACE).is_ok();
            if !terminated {
                let _ = self.child.kill();
                let _ = self.child.wait();
            }
        }
        if std::thread::panicking() {
            eprintln!("mimic-tests: kept the log of {}", self.describe());
        } else {
            let _ = std::fs::remove_file(&self.log);
        }
    }
}
