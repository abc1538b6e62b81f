//! The daemon the demo starts for itself: a `mimicd` child process, or the
//! same control loop on a thread of this process when no binary is found.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use mimic_client::{Client, ClientError};
use mimic_config::{BackendKind, ClockKind, DaemonConfig};
use mimic_daemon::runtime::RunReport;

/// Longest wait for a started daemon to serve its prefix.
const START_TIMEOUT: Duration = Duration::from_secs(10);
/// Longest wait for a daemon to brake and exit after it was told to stop.
const STOP_TIMEOUT: Duration = Duration::from_secs(10);
/// Pause between checks of the Ctrl-C flag.
const INTERRUPT_POLL: Duration = Duration::from_millis(50);
/// Pause between connection attempts.
const CONNECT_POLL: Duration = Duration::from_millis(20);

/// Where the daemon runs.
#[derive(Debug)]
enum Running {
    /// A `mimicd` child process.
    Child { child: Child, path: PathBuf },
    /// `runtime::run` on a thread of this process.
    InProcess {
        stop: Arc<AtomicBool>,
        thread: JoinHandle<Result<RunReport, String>>,
    },
    /// Already shut down.
    Gone,
}

/// A daemon started by the demo; stopped on [`DemoDaemon::shutdown`] or, as
/// a last resort, on drop.
#[derive(Debug)]
pub struct DemoDaemon {
    running: Running,
}

/// How to start the daemon.
#[derive(Debug, Clone)]
pub enum Launch {
    /// Spawn this `mimicd`.
    Binary(PathBuf),
    /// Run the loop in-process.
    InProcess,
}

impl Launch {
    /// `--daemon-bin`, else `--in-process`, else `mimicd` next to this
    /// executable if it exists, else in-process.
    pub fn choose(daemon_bin: Option<&Path>, in_process: bool) -> anyhow::Result<Launch> {
        if let Some(path) = daemon_bin {
            if !path.is_file() {
                bail!("--daemon-bin {}: no such file", path.display());
            }
            return Ok(Launch::Binary(path.to_owned()));
        }
        if in_process {
            return Ok(Launch::InProcess);
        }
        let sibling = std::env::current_exe()
            .ok()
            .and_then(|exe| exe.parent().map(|dir| dir.join("mimicd")));
        Ok(match sibling {
            Some(path) if path.is_file() => Launch::Binary(path),
            Some(path) => match build_sibling(&path) {
                Ok(()) if path.is_file() => Launch::Binary(path),
                Ok(()) => Launch::InProcess,
                Err(why) => {
                    eprintln!("  .. could not build mimicd ({why}); running the loop in-process");
                    Launch::InProcess
                }
            },
            None => Launch::InProcess,
        })
    }
}

/// Under `cargo run` (which sets `CARGO` and `CARGO_MANIFEST_DIR`), builds
/// the `mimicd` binary next to this executable with the same profile, so that
/// the demo runs the daemon as its own process on a fresh checkout too. A
/// no-op outside cargo.
fn build_sibling(path: &Path) -> Result<(), String> {
    let (Some(cargo), Some(manifest)) = (
        std::env::var_os("CARGO"),
        std::env::var_os("CARGO_MANIFEST_DIR"),
    ) else {
        return Ok(());
    };
    let profile = path
        .parent()
        .and_then(|d| d.file_name())
        .and_then(|n| n.to_str())
        .unwrap_or("debug");
    let mut cmd = std::process::Command::new(cargo);
    cmd.args(["build", "-q", "-p", "mimic-daemon", "--bin", "mimicd"]);
    match profile {
        "debug" => {}
        "release" => {
            cmd.arg("--release");
        }
        other => {
            cmd.args(["--profile", other]);
        }
    }
    eprintln!("  .. building mimicd ({profile}) to run the daemon as its own process ...");
    let status = cmd
        .current_dir(Path::new(&manifest).join(".."))
        .stdin(std::process::Stdio::null())
        .status()
        .map_err(|e| format!("running cargo: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("cargo build exited with {status}"))
    }
}

impl DemoDaemon {
    /// Starts a simulated daemon with the virtual clock on `prefix` and
    /// connects to it.
    pub fn start(prefix: &str, launch: &Launch) -> anyhow::Result<(DemoDaemon, Client)> {
        if Client::connect(prefix).is_ok() {
            bail!(
                "a mimicd is already running with prefix '{prefix}'; the demo starts its own daemon: choose another --prefix"
            );
        }
        let running = match launch {
            Launch::Binary(path) => {
                let child = Command::new(path)
                    .args(["--backend", "sim", "--clock", "virtual", "--prefix", prefix])
                    .args(["--log-level", "warn"])
                    .stdin(Stdio::null())
                    .stdout(Stdio::null())
                    .stderr(Stdio::inherit())
                    .spawn()
                    .with_context(|| format!("starting {}", path.display()))?;
                Running::Child {
                    child,
                    path: path.clone(),
                }
            }
            Launch::InProcess => {
                let config = DaemonConfig {
                    prefix: prefix.to_owned(),
                    clock: ClockKind::Virtual,
                    backend: BackendKind::Sim,
                    ..DaemonConfig::default()
                };
                config.validate()?;
                let stop = Arc::new(AtomicBool::new(false));
                let flag = Arc::clone(&stop);
                // The loop's ports are created on its own thread (they are !Send).
                let thread = std::thread::Builder::new()
                    .name("mimicd-loop".into())
                    .spawn(move || {
                        mimic_daemon::runtime::run(&config, &flag).map_err(|e| e.to_string())
                    })
                    .context("starting the control-loop thread")?;
                Running::InProcess { stop, thread }
            }
        };
        let mut daemon = DemoDaemon { running };
        let client = daemon.connect(prefix)?;
        Ok((daemon, client))
    }

    /// One line on how the daemon runs.
    pub fn describe(&self) -> String {
        match &self.running {
            Running::Child { child, path } => {
                format!(
                    "mimicd child process (pid {}) from {}",
                    child.id(),
                    path.display()
                )
            }
            Running::InProcess { .. } => "in-process, same loop as mimicd".to_owned(),
            Running::Gone => "stopped".to_owned(),
        }
    }

    /// `child` or `in-process`.
    pub fn kind(&self) -> &'static str {
        match &self.running {
            Running::Child { .. } => "child",
            Running::InProcess { .. } | Running::Gone => "in-process",
        }
    }

    /// The binary, for a child daemon.
    pub fn binary(&self) -> Option<&Path> {
        match &self.running {
            Running::Child { path, .. } => Some(path),
            _ => None,
        }
    }

    /// Stops the daemon when `interrupted` becomes true (Ctrl-C), from a
    /// watcher thread, so that whatever waits on the daemon fails at once.
    /// The watcher ends when the returned guard is dropped, which
    /// [`DemoDaemon::shutdown`] needs first (it borrows the daemon).
    pub fn stop_on(&self, interrupted: Arc<AtomicBool>) -> anyhow::Result<InterruptWatch<'_>> {
        let target = match &self.running {
            Running::Child { child, .. } => Target::Pid(child.id()),
            Running::InProcess { stop, .. } => Target::Flag(Arc::clone(stop)),
            Running::Gone => Target::Nothing,
        };
        let done = Arc::new(AtomicBool::new(false));
        let finished = Arc::clone(&done);
        let thread = std::thread::Builder::new()
            .name("demo-interrupt".into())
            .spawn(move || {
                while !finished.load(Ordering::Relaxed) {
                    if interrupted.load(Ordering::Relaxed) {
                        match &target {
                            Target::Pid(pid) => terminate_pid(*pid),
                            Target::Flag(stop) => stop.store(true, Ordering::Relaxed),
                            Target::Nothing => {}
                        }
                        return;
                    }
                    std::thread::sleep(INTERRUPT_POLL);
                }
            })
            .context("starting the Ctrl-C watcher")?;
        Ok(InterruptWatch {
            done,
            thread: Some(thread),
            _daemon: std::marker::PhantomData,
        })
    }

    /// Waits until the daemon serves `prefix`.
    fn connect(&mut self, prefix: &str) -> anyhow::Result<Client> {
        let start = Instant::now();
        loop {
            match Client::connect(prefix) {
                Ok(client) => return Ok(client),
                Err(ClientError::NoDaemon { .. }) => {}
                Err(e) => return Err(e).context("connecting to the demo daemon"),
            }
            self.check_still_running()?;
            if start.elapsed() >= START_TIMEOUT {
                bail!(
                    "the demo daemon did not serve prefix '{prefix}' within {} s",
                    START_TIMEOUT.as_secs()
                );
            }
            std::thread::sleep(CONNECT_POLL);
        }
    }

    /// Fails if the daemon has already ended.
    fn check_still_running(&mut self) -> anyhow::Result<()> {
        match &mut self.running {
            Running::Child { child, .. } => {
                if let Some(status) = child.try_wait().context("checking the mimicd child")? {
                    self.running = Running::Gone;
                    bail!("mimicd exited early ({status}); its messages are above");
                }
            }
            Running::InProcess { thread, .. } => {
                if thread.is_finished() {
                    let Running::InProcess { thread, .. } =
                        std::mem::replace(&mut self.running, Running::Gone)
                    else {
                        bail!("the control loop ended early");
                    };
                    match thread.join() {
                        Ok(Err(e)) => bail!("the control loop failed: {e}"),
                        _ => bail!("the control loop ended early"),
                    }
                }
            }
            Running::Gone => bail!("the demo daemon is not running"),
        }
        Ok(())
    }

    /// Stops the daemon (it brakes the arm to rest first) and says how it ended.
    pub fn shutdown(mut self) -> anyhow::Result<String> {
        match std::mem::replace(&mut self.running, Running::Gone) {
            Running::Child { mut child, .. } => {
                let pid = child.id();
                terminate(&child);
                match wait_for(&mut child, STOP_TIMEOUT)? {
                    Some(status) if status.success() => {
                        Ok(format!("mimicd (pid {pid}) stopped cleanly"))
                    }
                    Some(status) => bail!("mimicd (pid {pid}) ended with {status}"),
                    None => {
                        let _ = child.kill();
                        let _ = child.wait();
                        bail!(
                            "mimicd (pid {pid}) did not stop within {} s of SIGTERM; killed it",
                            STOP_TIMEOUT.as_secs()
                        )
                    }
                }
            }
            Running::InProcess { stop, thread } => {
                stop.store(true, Ordering::Relaxed);
                match thread.join() {
                    Ok(Ok(report)) => Ok(format!(
                        "control loop stopped cleanly after {} cycles, {} deadline misses",
                        report.cycles, report.deadline_misses
                    )),
                    Ok(Err(e)) => bail!("the control loop failed: {e}"),
                    Err(_) => bail!("the control-loop thread panicked"),
                }
            }
            Running::Gone => Ok("already stopped".to_owned()),
        }
    }
}

impl Drop for DemoDaemon {
    /// Last resort on an error path: stop the daemon, never leave it running.
    fn drop(&mut self) {
        match std::mem::replace(&mut self.running, Running::Gone) {
            Running::Child { mut child, .. } => {
                terminate(&child);
                if !matches!(wait_for(&mut child, STOP_TIMEOUT), Ok(Some(_))) {
                    let _ = child.kill();
                    let _ = child.wait();
                }
            }
            Running::InProcess { stop, thread } => {
                stop.store(true, Ordering::Relaxed);
                let _ = thread.join();
            }
            Running::Gone => {}
        }
    }
}

/// What the Ctrl-C watcher stops.
#[derive(Debug)]
enum Target {
    /// The child's pid (not reaped while the watcher runs: the watcher
    /// borrows the daemon, and only `shutdown` and drop reap it).
    Pid(u32),
    /// The in-process loop's stop flag.
    Flag(Arc<AtomicBool>),
    Nothing,
}

/// The Ctrl-C watcher of [`DemoDaemon::stop_on`]; dropping it ends and joins
/// the watcher thread.
#[derive(Debug)]
pub struct InterruptWatch<'a> {
    done: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    _daemon: std::marker::PhantomData<&'a DemoDaemon>,
}

impl Drop for InterruptWatch<'_> {
    fn drop(&mut self) {
        self.done.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Sends SIGTERM to `child`.
fn terminate(child: &Child) {
    terminate_pid(child.id());
}

/// Sends SIGTERM to the child process `pid`.
fn terminate_pid(pid: u32) {
    if let Ok(pid) = libc::pid_t::try_from(pid) {
        // SAFETY: kill has no memory-safety preconditions; the pid is our own
        // child, not yet reaped, so it cannot have been reused.
        unsafe {
            libc::kill(pid, libc::SIGTERM);
        }
    }
}

/// Waits up to `timeout` for `child` to exit.
fn wait_for(
    child: &mut Child,
    timeout: Duration,
) -> anyhow::Result<Option<std::process::ExitStatus>> {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().context("waiting for mimicd")? {
            return Ok(Some(status));
        }
        if start.elapsed() >= timeout {
            return Ok(None);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}
