//! Finding, and if need be building, the `mimicd` binary under test.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

use crate::{BUILD_TIMEOUT, HarnessError, log_tail, wait_child};

/// Where the target directory keeps `mimicd` for the profile this test
/// executable was built with, and the cargo arguments that build it there.
#[derive(Debug, Clone)]
struct BinaryLocation {
    path: PathBuf,
    cargo_args: Vec<String>,
}

/// `current_exe()` is `<target>/[<triple>/]<profile>/deps/<test>-<hash>`; the
/// binary is `<target>/[<triple>/]<profile>/mimicd`.
fn locate_binary(package: &str, bin: &str) -> Result<BinaryLocation, HarnessError> {
    let exe = std::env::current_exe().map_err(|cause| HarnessError::Io {
        what: "finding the test executable".into(),
        cause,
    })?;
    let unexpected = || {
        HarnessError::Binary(format!(
            "cannot derive the target directory from the test executable {} (expected <target>/<profile>/deps/<test>-<hash>)",
            exe.display()
        ))
    };
    let deps = exe.parent().ok_or_else(unexpected)?;
    let profile_dir = deps.parent().ok_or_else(unexpected)?;
    let profile_name = profile_dir
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(unexpected)?;
    let above = profile_dir.parent().ok_or_else(unexpected)?;
    let mut cargo_args: Vec<String> = vec![
        "build".into(),
        "-p".into(),
        package.into(),
        "--bin".into(),
        bin.into(),
    ];
    match profile_name {
        "debug" => {}
        "release" => cargo_args.push("--release".into()),
        other => {
            cargo_args.push("--profile".into());
            cargo_args.push(other.into());
        }
    }
    // A cross build puts the profile under `<target>/<triple>/`; cargo marks
    // the target directory itself with CACHEDIR.TAG.
    let target_dir = if !above.join("CACHEDIR.TAG").exists()
        && above
            .parent()
            .is_some_and(|t| t.join("CACHEDIR.TAG").exists())
    {
        let triple = above
            .file_name()
            .and_then(|n| n.to_str())
            .ok_or_else(unexpected)?;
        cargo_args.push("--target".into());
        cargo_args.push(triple.into());
        above.parent().ok_or_else(unexpected)?
    } else {
        above
    };
    cargo_args.push("--target-dir".into());
    cargo_args.push(target_dir.display().to_string());
    Ok(BinaryLocation {
        path: profile_dir.join(bin),
        cargo_args,
    })
}

/// Runs cargo to build `mimicd` (a no-op when it is up to date), with a timeout.
fn build_binary(location: &BinaryLocation) -> Result<(), String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| env!("CARGO").into());
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap_or(Path::new("."));
    let log = std::env::temp_dir().join(format!("mimic-tests-build-{}.log", std::process::id()));
    let log_file = File::create(&log).map_err(|e| format!("creating {}: {e}", log.display()))?;
    let mut child = Command::new(&cargo)
        .args(&location.cargo_args)
        .current_dir(workspace)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(log_file)
        .spawn()
        .map_err(|e| format!("running {}: {e}", Path::new(&cargo).display()))?;
    let status = match wait_child(&mut child, BUILD_TIMEOUT) {
        Ok(Some(status)) => status,
        Ok(None) => {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!(
                "cargo {} did not finish within {BUILD_TIMEOUT:?}",
                location.cargo_args.join(" ")
            ));
        }
        Err(e) => return Err(format!("waiting for cargo: {e}")),
    };
    if status.success() {
        let _ = std::fs::remove_file(&log);
        Ok(())
    } else {
        Err(format!(
            "`cargo {}` in {} failed ({status}):\n{}",
            location.cargo_args.join(" "),
            workspace.display(),
            log_tail(&log)
        ))
    }
}

/// The `mimicd` binary of this test executable's profile. If the binary is
/// newer than every workspace source, it is used as it is; otherwise the first
/// call in a process runs `cargo build -p mimic-daemon --bin mimicd` with the
/// same profile and target directory, so the daemon under test is never older
/// than its sources (cargo does nothing when it is up to date). If cargo
/// cannot run (no sources, no toolchain) an existing binary is used with a
/// warning; without one the error says how to build it.
pub fn mimicd_binary() -> Result<PathBuf, HarnessError> {
    static BINARY: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    BINARY
        .get_or_init(|| built("mimic-daemon", "mimicd"))
        .clone()
        .map_err(HarnessError::Binary)
}

/// The `mimic` CLI binary, built like [`mimicd_binary`].
pub fn mimic_binary() -> Result<PathBuf, HarnessError> {
    static BINARY: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    BINARY
        .get_or_init(|| built("mimic-tools", "mimic"))
        .clone()
        .map_err(HarnessError::Binary)
}

/// The `mimic-learner` binary, built like [`mimicd_binary`].
pub fn learner_binary() -> Result<PathBuf, HarnessError> {
    static BINARY: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    BINARY
        .get_or_init(|| built("mimic-learner", "mimic-learner"))
        .clone()
        .map_err(HarnessError::Binary)
}

/// Newest modification time of the workspace's sources and manifests (the
/// crates a binary can depend on), or `None` if one cannot be read.
fn newest_source() -> Option<std::time::SystemTime> {
    fn walk(dir: &Path, newest: &mut std::time::SystemTime) -> Option<()> {
        for entry in std::fs::read_dir(dir).ok()? {
            let entry = entry.ok()?;
            let path = entry.path();
            let meta = entry.metadata().ok()?;
            if meta.is_dir() {
                walk(&path, newest)?;
            } else if path.extension().is_some_and(|e| e == "rs" || e == "toml") {
                *newest = (*newest).max(meta.modified().ok()?);
            }
        }
        Some(())
    }
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR")).parent()?;
    let mut newest = std::time::SystemTime::UNIX_EPOCH;
    for file in ["Cargo.toml", "Cargo.lock"] {
        newest = newest.max(
            std::fs::metadata(workspace.join(file))
                .ok()?
                .modified()
                .ok()?,
        );
    }
    for krate in ["shm-types", "sim-backend", "daemon", "learner", "tools"] {
        let dir = workspace.join(krate);
        newest = newest.max(
            std::fs::metadata(dir.join("Cargo.toml"))
                .ok()?
                .modified()
                .ok()?,
        );
        walk(&dir.join("src"), &mut newest)?;
    }
    Some(newest)
}

/// Whether `binary` is newer than every source it could be built from. Then
/// the harness uses it as it is: `cargo test --workspace` has just built it
/// (for the integration tests of its own crate) with the workspace's unified
/// features, and a `cargo build -p` of one package would resolve features
/// differently and rebuild much of the dependency graph for nothing.
fn fresh(binary: &Path) -> bool {
    let Some(built) = std::fs::metadata(binary)
        .ok()
        .and_then(|m| m.modified().ok())
    else {
        return false;
    };
    newest_source().is_some_and(|newest| built >= newest)
}

fn built(package: &str, bin: &str) -> Result<PathBuf, String> {
    let location = locate_binary(package, bin).map_err(|e| e.to_string())?;
    if fresh(&location.path) {
        return Ok(location.path);
    }
    match build_binary(&location) {
        Ok(()) if location.path.is_file() => Ok(location.path),
        Ok(()) => Err(format!(
            "cargo built {package} but {} does not exist",
            location.path.display()
        )),
        Err(why) if location.path.is_file() => {
            eprintln!(
                "mimic-tests: warning: could not rebuild {bin}, using the existing {} (it may be stale): {why}",
                location.path.display()
            );
            Ok(location.path)
        }
        Err(why) => Err(format!(
            "{} does not exist and could not be built; build it with `cargo build -p {package} --bin {bin}` (same profile as the tests): {why}",
            location.path.display()
        )),
    }
}
