//! `mimic-learner`: fit, use and evaluate the human movement model (paper
//! §2, `mimic-human`), and teach the robot by trial and error through its
//! camera (paper §3, the transfer learner). See `mimic-learner --help`.

mod args;
mod failure;
mod modes;
mod run;
mod transfer;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    // iceoryx2 (online transfer and feed) would print a warning about its
    // missing config file on every run; its errors still show.
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = match args::Cli::try_parse() {
        Ok(cli) => cli,
        // --help and --version exit 0; a usage error exits 1 (clap's own 2 is
        // reserved here for bad input data).
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 1 } else { 0 });
        }
    };
    match run::run(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            // Nothing sensible is left to do if stderr is closed too.
            let _ = writeln!(std::io::stderr(), "mimic-learner: error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}
