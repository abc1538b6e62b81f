//! `mimic demo`: the learning demo (Al-Zubi & Sommer 2007, §3). Starts a
//! simulated daemon, trains the human model on SYNTHETIC obstacle-avoidance
//! demonstrations filmed by the daemon's camera, lets the robot learn the
//! movement online through the daemon over a scene set drawn from the seed
//! ([`draw_scene_set`]: start and end anywhere in the workspace, the obstacle
//! on either side of the line, the scenes the evaluation measures; continual
//! transfer), runs the paper's tree Q-learning offline on the first scene of
//! the same set for its Q-tree, prints the results (the robot's own measures
//! and the simulator's truth), writes the figures and the robot model, and
//! shuts the daemon down.
//!
//! Everything is seeded and the daemon runs on the virtual clock, so a run
//! with the same seed draws the same scenes and learns the same way; only
//! wall times vary.

mod daemon;
mod figures;
mod report;

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use mimic_client::Client;
use mimic_config::DaemonConfig;
use mimic_human::model::HumanModel;
use mimic_learner::transfer::continual::{self, Mode, Outcome, Progress, RunOptions};
use mimic_learner::transfer::human_task::{
    ImageFitOptions, spread_table_options, synthetic_image_model,
};
use mimic_learner::transfer::online::OnlineOptions;
use mimic_learner::transfer::scenario::{Constraint, Scenario};
use mimic_learner::transfer::scenes::{SceneSetOptions, draw_scene_set};
use mimic_learner::transfer::{OfflineRobot, OnlineRobot, RewardConfig, TrajectorySpec};
use mimic_sim::Camera;

use crate::cli::DemoArgs;
use crate::output::{Exit, Out};
use crate::watch::interrupt_flag;

use self::daemon::{DemoDaemon, Launch};

/// Longest wait for the daemon's configuration.
const CONFIG_TIMEOUT: Duration = Duration::from_secs(5);

/// The human model and how it was made.
#[derive(Debug)]
pub struct Human {
    /// The model, in image pixels.
    pub model: HumanModel,
    /// Its synthetic label.
    pub label: String,
    /// Demonstrations it was trained on.
    pub demos: usize,
    /// Wall time of the training.
    pub train_time: Duration,
}

/// The online transfer through the daemon.
#[derive(Debug)]
pub struct Online {
    /// The daemon's effective configuration.
    pub config: DaemonConfig,
    /// The human model.
    pub human: Human,
    /// The scenes learned, in order (drawn from the seed).
    pub scenes: Vec<Constraint>,
    /// How they were drawn.
    pub scene_options: SceneSetOptions,
    /// The scenario's reward and success tests.
    pub reward: RewardConfig,
    /// What the robot learned.
    pub outcome: Outcome,
    /// Wall time of the transfer (calibration included).
    pub wall: Duration,
}

/// The paper learner's offline run on the first constraint.
#[derive(Debug)]
pub struct PaperRun {
    /// Its outcome (one constraint).
    pub outcome: Outcome,
    /// Wall time.
    pub wall: Duration,
}

/// Where the files went.
#[derive(Debug, Default)]
pub struct Files {
    /// The files written, in order.
    pub written: Vec<PathBuf>,
}

/// Runs `demo`.
pub fn run(prefix: Option<&str>, args: &DemoArgs) -> anyhow::Result<Exit> {
    let wall = Instant::now();
    let interrupted = interrupt_flag()?;
    let prefix = prefix.map_or_else(|| format!("demo-{}", std::process::id()), str::to_owned);
    let launch = Launch::choose(args.daemon_bin.as_deref(), args.in_process)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating the output directory {}", args.out.display()))?;
    let mut out = Out::new();
    let text = !args.json;
    if text {
        report::header(&mut out)?;
    }
    let (daemon, client) = DemoDaemon::start(&prefix, &launch)?;
    if text {
        report::daemon_line(&mut out, &daemon.describe(), &prefix)?;
    }
    let online = {
        let _watch = daemon.stop_on(Arc::clone(&interrupted))?;
        learn_online(client, &prefix, args, &mut out)
    };
    // Stop the daemon whatever happened; report the first failure.
    let kind = daemon.kind();
    let binary = daemon.binary().map(|p| p.display().to_string());
    let stopped = daemon.shutdown();
    if interrupted.load(Ordering::Relaxed) {
        return Err(anyhow!(
            "interrupted (Ctrl-C); the demo daemon was stopped ({})",
            match &stopped {
                Ok(how) => how.clone(),
                Err(e) => format!("{e:#}"),
            }
        ));
    }
    let online = online?;
    let stopped = stopped?;
    progress_line(&format!("daemon: {stopped}"));

    if interrupted.load(Ordering::Relaxed) {
        return Err(anyhow!("interrupted (Ctrl-C); the demo daemon was stopped"));
    }
    let paper = paper_offline(&online, args.seed)?;
    let files = figures::write_all(&args.out, &online, &paper)?;
    let wall = wall.elapsed();
    // Fails when a scene is left unsolved by the robot's own test or by the
    // truth (the simulator's: start and end within 5 mm, the tool clear of
    // the obstacle in 3-D, the shape within 8 px).
    let solved = online
        .outcome
        .report
        .constraints
        .iter()
        .all(|c| c.solved && c.truth.is_none_or(|t| t.solved));
    if args.json {
        let daemon = report::DaemonInfo {
            prefix: &prefix,
            kind,
            binary: binary.as_deref(),
            stopped: &stopped,
        };
        out.json_pretty(&report::json(&daemon, &online, &paper, &files, wall)?)?;
    } else {
        report::text(&mut out, &online, &paper, &files, &stopped, wall)?;
    }
    out.flush()?;
    Ok(if solved { Exit::Success } else { Exit::Failed })
}

/// A progress line on stderr (stdout carries the report).
fn progress_line(text: &str) {
    eprintln!("  .. {text}");
}

/// Trains the human model and runs the continual transfer through the daemon.
fn learn_online(
    mut client: Client,
    prefix: &str,
    args: &DemoArgs,
    out: &mut Out,
) -> anyhow::Result<Online> {
    let text = client
        .config_text(CONFIG_TIMEOUT)
        .context("reading the demo daemon's configuration")?;
    let config = DaemonConfig::from_toml(&text)
        .map_err(|e| anyhow!("the demo daemon's configuration cannot be read: {e}"))?;
    drop(client);

    progress_line("training the human model on SYNTHETIC demonstrations ...");
    let camera = Camera::new(&config.camera)
        .map_err(|e| anyhow!("the daemon's camera configuration: {e}"))?;
    let plane_z = config.sim.plane.z() + config.scene.marker.offset;
    // Start and end spread over the workspace, like the scenes.
    let table = spread_table_options();
    let started = Instant::now();
    let model = synthetic_image_model(&camera, plane_z, &table, &ImageFitOptions::default())
        .map_err(|e| anyhow!("training the human model: {e}"))?;
    let human = Human {
        label: model
            .synthetic
            .clone()
            .unwrap_or_else(|| "synthetic".to_owned()),
        demos: table.count,
        train_time: started.elapsed(),
        model,
    };
    if !args.json {
        report::human_line(out, &human, &config)?;
    }

    let workspace = config.scene.workspace;
    let scene_options = SceneSetOptions {
        constraints: usize::from(args.constraints),
        ..SceneSetOptions::default()
    };
    let scenes = draw_scene_set(args.seed, &workspace, &scene_options)
        .map_err(|e| anyhow!("drawing the demo's scenes: {e}"))?;
    let count = scenes.len();
    let scenario = Scenario::with_model(human.model.clone(), scenes.clone());
    let reward = scenario.reward;
    if !args.json {
        report::scenario_line(out, &scenes, &scene_options, args.seed)?;
    }
    let mut robot = OnlineRobot::connect(prefix, None, OnlineOptions::default())
        .map_err(|e| anyhow!("connecting the learner to the demo daemon: {e}"))?;
    progress_line("calibrating: the robot visits the 4 workspace corners ...");
    let started = Instant::now();
    let mut progress = |event: Progress<'_>| match event {
        Progress::Calibrated { image_corners } => {
            let c = image_corners
                .iter()
                .map(|p| format!("({:.0}, {:.0})", p[0], p[1]))
                .collect::<Vec<_>>()
                .join(" ");
            progress_line(&format!(
                "calibrated: corners seen at {c} px  [{:.1} s]",
                started.elapsed().as_secs_f64()
            ));
        }
        Progress::Begin { index, name, of } => {
            progress_line(&format!("[{}/{of}] {name}: learning ...", index + 1));
        }
        Progress::Recalibrated {
            index,
            recalibration: r,
        } => {
            progress_line(&format!(
                "[{}/{count}] the map no longer fitted ({:.1} px off after {} trials): \
                 recalibrated, corners moved {:.1} px",
                index + 1,
                r.residual_px,
                r.after_trials,
                r.corners_moved_px
            ));
        }
        Progress::Done { index, report } => {
            let truth = match &report.truth {
                Some(t) if t.solved => ", truth: solved",
                Some(_) => ", truth: NOT solved",
                None => "",
            };
            progress_line(&format!(
                "[{}/{count}] {}: {} in {} trials, reward {:.3}, Hausdorff {:.1} px{truth}  [{:.1} s]",
                index + 1,
                report.name,
                if report.solved {
                    "solved"
                } else {
                    "NOT solved"
                },
                report.trials,
                report.reward,
                report.hausdorff_px,
                started.elapsed().as_secs_f64()
            ));
        }
    };
    let outcome = continual::run(
        &mut robot,
        &scenario,
        &workspace,
        &RunOptions {
            mode: Mode::Default,
            seed: args.seed,
        },
        None,
        &mut progress,
    )
    .map_err(|e| anyhow!("online transfer: {e}"))?;
    let wall = started.elapsed();
    Ok(Online {
        config,
        human,
        scenes,
        scene_options,
        reward,
        outcome,
        wall,
    })
}

/// The paper's tree Q-learning, offline (in-process simulator with the
/// daemon's sim, scene and camera), on the first scene of the online run's
/// set only.
fn paper_offline(online: &Online, seed: u64) -> anyhow::Result<PaperRun> {
    let config = &online.config;
    let workspace = config.scene.workspace;
    let first = online
        .scenes
        .first()
        .cloned()
        .ok_or_else(|| anyhow!("the scene set is empty"))?;
    progress_line(&format!(
        "paper learner (tree Q-learning), offline, on {} ...",
        first.name
    ));
    let scenario = Scenario::with_model(online.human.model.clone(), vec![first]);
    let mut robot = OfflineRobot::new(
        TrajectorySpec::new(workspace.centre()),
        &config.sim,
        &config.scene,
        &config.camera,
    )
    .map_err(|e| anyhow!("the offline robot: {e}"))?;
    let started = Instant::now();
    let outcome = continual::run(
        &mut robot,
        &scenario,
        &workspace,
        &RunOptions {
            mode: Mode::Paper,
            seed,
        },
        None,
        &mut |_| {},
    )
    .map_err(|e| anyhow!("the paper learner, offline: {e}"))?;
    let wall = started.elapsed();
    if let Some(c) = outcome.report.constraints.first() {
        progress_line(&format!(
            "paper learner, offline: {} in {} trials  [{:.1} s]",
            if c.solved { "solved" } else { "NOT solved" },
            c.trials,
            wall.as_secs_f64()
        ));
    }
    Ok(PaperRun { outcome, wall })
}
