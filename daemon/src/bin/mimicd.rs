//! `mimicd`: the mimic control daemon.
//!
//! ```text
//! mimicd [--config FILE] [--prefix P] [--backend sim|udp] [--robot HOST:PORT]
//!        [--clock realtime|virtual|arm] [--rate-hz HZ] [--print-config] [--log-level LEVEL]
//! ```
//! Flags override the file; the file overrides the defaults. SIGINT and
//! SIGTERM stop the arm and exit 0.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use clap::Parser;
use mimic_config::{BackendKind, ClockKind, DaemonConfig};

#[derive(Debug, Parser)]
#[command(
    name = "mimicd",
    version,
    about = "mimic's deterministic fixed-rate control daemon"
)]
struct Args {
    /// TOML configuration file (see `--print-config` for every key).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Service-name prefix.
    #[arg(long)]
    prefix: Option<String>,
    /// Backend to drive.
    #[arg(long, value_enum)]
    backend: Option<BackendKind>,
    /// The arm controller (or `mimic-hw-emulator`) to drive with
    /// `--backend udp`, HOST:PORT.
    #[arg(long, value_name = "HOST:PORT")]
    robot: Option<String>,
    /// Clock that paces the loop: `arm` (with `--backend udp`) starts each
    /// cycle when the arm's state packet arrives.
    #[arg(long, value_enum)]
    clock: Option<ClockKind>,
    /// Control rate, Hz.
    #[arg(long)]
    rate_hz: Option<f64>,
    /// Print the effective configuration as TOML and exit.
    #[arg(long)]
    print_config: bool,
    /// Log level: error, warn, info, debug, trace.
    #[arg(long, default_value = "info")]
    log_level: tracing::Level,
}

fn load(args: &Args) -> anyhow::Result<DaemonConfig> {
    let mut config = match &args.config {
        Some(path) => DaemonConfig::from_file(path)?,
        None => DaemonConfig::default(),
    };
    if let Some(p) = &args.prefix {
        config.prefix = p.clone();
    }
    if let Some(b) = args.backend {
        config.backend = b;
    }
    if let Some(r) = &args.robot {
        config.udp.robot = Some(r.clone());
    }
    if let Some(c) = args.clock {
        config.clock = c;
    }
    if let Some(r) = args.rate_hz {
        config.rate_hz = r;
    }
    config.validate()?;
    Ok(config)
}

fn main() -> ExitCode {
    let args = Args::parse();
    tracing_subscriber::fmt()
        .with_max_level(args.log_level)
        .with_writer(std::io::stderr)
        .init();
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    let config = match load(&args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("mimicd: error: {e:#}");
            return ExitCode::from(1);
        }
    };
    if args.print_config {
        print!("{}", config.to_toml());
        return ExitCode::SUCCESS;
    }
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        if let Err(e) = signal_hook::flag::register(signal, Arc::clone(&stop)) {
            eprintln!("mimicd: error: cannot install the handler for signal {signal}: {e}");
            return ExitCode::from(1);
        }
    }
    match mimic_daemon::runtime::run(&config, &stop) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mimicd: error: {e}");
            ExitCode::from(1)
        }
    }
}
