//! `mimic`, the operator CLI: see `mimic --help` and [`cli`].

mod camera;
mod cli;
mod demo;
mod json;
mod link;
mod motion;
mod output;
mod record;
mod replay;
mod scene;
mod status;
mod track;
mod watch;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;
use mimic_shm_types::CommandKind;

use crate::cli::{CameraCommand, Cli, Command, PlotArgs, SceneCommand};
use crate::output::Exit;

fn main() -> ExitCode {
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    tracing_subscriber::fmt()
        .with_max_level(tracing::Level::WARN)
        .with_writer(std::io::stderr)
        .init();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // --help and --version exit 0; a usage error exits 1, not clap's 2,
        // which this CLI reserves for rejected commands.
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 1 } else { 0 });
        }
    };
    match run(&cli) {
        Ok(exit) => exit.code(),
        // The reader closed stdout (`mimic watch | head`): a normal end.
        Err(e) if output::is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            // Nothing sensible is left to do if stderr is closed too.
            let _ = writeln!(std::io::stderr(), "mimic: error: {e:#}");
            ExitCode::from(1)
        }
    }
}

fn run(cli: &Cli) -> anyhow::Result<Exit> {
    let prefix = cli.prefix();
    match &cli.command {
        Command::Status(args) => status::run(prefix, args),
        Command::Watch(args) => watch::run(prefix, args),
        Command::Move(args) => motion::run_move(prefix, args),
        Command::Stop(args) => motion::run_simple(prefix, CommandKind::Stop, args),
        Command::Estop(args) => motion::run_simple(prefix, CommandKind::Estop, args),
        Command::Reset(args) => motion::run_simple(prefix, CommandKind::Reset, args),
        Command::Demo(args) => demo::run(cli.prefix.as_deref(), args),
        Command::Record(args) => record::run(prefix, args),
        Command::Replay(args) => replay::run(args),
        Command::Plot(args) => plot(args),
        Command::Camera(args) => match &args.command {
            CameraCommand::Snapshot(a) => camera::run_snapshot(prefix, a),
        },
        Command::Track(args) => track::run(prefix, args),
        Command::Scene(args) => match &args.command {
            SceneCommand::List(a) => scene::run_list(prefix, a),
            SceneCommand::AddObstacle(a) => scene::run_add(prefix, a),
            SceneCommand::RemoveObstacle(a) => scene::run_remove(prefix, a),
        },
    }
}

/// Runs `plot`.
fn plot(args: &PlotArgs) -> anyhow::Result<Exit> {
    let rec = replay::read(&args.file)?;
    mimic_tools::plot::plot(&rec, &args.out, args.width, args.height)?;
    let mut out = output::Out::new();
    out.line(&format!(
        "drew {} ({} x {} px) from {}: {} states, {} marker observations, {} scene revisions",
        args.out.display(),
        args.width,
        args.height,
        args.file.display(),
        rec.states.len(),
        rec.markers.len(),
        rec.scenes.len()
    ))?;
    out.flush()?;
    Ok(Exit::Success)
}
