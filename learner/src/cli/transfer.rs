//! `transfer`, `feed`, `image-model` and `transfer-eval`: the transfer learner
//! (paper §3) on the command line.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use clap::Args;
use mimic_learner::synth::table::TableObstacleOptions;
use mimic_learner::transfer::continual::{self, Mode, Progress, Report, RunOptions, TransferError};
use mimic_learner::transfer::human::{ImageFitOptions, synthetic_image_model};
use mimic_learner::transfer::memory::RobotModel;
use mimic_learner::transfer::online::OnlineOptions;
use mimic_learner::transfer::reward::{self, ImageTask, Similarity};
use mimic_learner::transfer::scenario::{Scenario, obstacle_series};
use mimic_learner::transfer::{
    OfflineRobot, OnlineRobot, TableObstacle, TrajectorySpec, TrialOutcome, TrialRobot,
};
use mimic_sim::{CameraConfig, SceneConfig, SimConfig, Workspace};
use serde::Serialize;

use crate::run::{Code, Failure, INPUT, MODEL, OUTPUT, ROBOT, UNSOLVED, usage};

type Result<T> = std::result::Result<T, Failure>;

/// Like [`Code`], for errors whose message already includes their cause
/// (the library's `thiserror` messages name the file and the cause): only
/// the message is kept, so the cause is not printed twice.
trait Flat<T> {
    fn flat(self, code: u8) -> Result<T>;
}

impl<T, E: std::fmt::Display> Flat<T> for std::result::Result<T, E> {
    fn flat(self, code: u8) -> Result<T> {
        self.map_err(|e| Failure {
            code,
            error: anyhow!("{e}"),
        })
    }
}

/// `transfer`.
#[derive(Debug, Args)]
pub struct TransferArgs {
    /// The scenario (TOML; see the module docs of
    /// `mimic_learner::transfer::scenario`).
    #[arg(long, value_name = "FILE.toml")]
    pub scenario: PathBuf,
    /// Learn on the simulator in this process (fast camera, no daemon).
    #[arg(long, conflicts_with = "prefix", required_unless_present = "prefix")]
    pub offline: bool,
    /// Learn on the running mimicd with this service prefix (online, through
    /// its camera).
    #[arg(long, value_name = "P")]
    pub prefix: Option<String>,
    /// Seed of the learner's random choices.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// The learner: `default` (uses the pixel paths it observes), `paper`
    /// (the paper's tree Q-learning), or the baselines `cmaes`, `random`.
    #[arg(long, value_name = "MODE", default_value = "default")]
    pub mode: Mode,
    /// Print the report as one JSON object: {"constraints": [...], "summary": {...}}.
    #[arg(long)]
    pub json: bool,
    /// Where to write the robot model (JSON). Written only when the run
    /// completes; an existing file is replaced whole or left as it was.
    #[arg(long, value_name = "ROBOT_MODEL.json")]
    pub out: PathBuf,
}

/// `feed`.
#[derive(Debug, Args)]
pub struct FeedArgs {
    /// The robot model (from `transfer`).
    #[arg(long, value_name = "ROBOT_MODEL.json")]
    pub robot_model: PathBuf,
    /// Service prefix of the running mimicd.
    #[arg(long, value_name = "P")]
    pub prefix: String,
    /// Start point in the table plane, metres.
    #[arg(long, value_name = "X,Y", value_parser = parse_xy)]
    pub start: [f64; 2],
    /// End point in the table plane, metres.
    #[arg(long, value_name = "X,Y", value_parser = parse_xy)]
    pub end: [f64; 2],
    /// An obstacle: centre and radius, metres.
    #[arg(long, value_name = "X,Y,R", value_parser = parse_xyr)]
    pub obstacle: Option<[f64; 3]>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// `image-model`.
#[derive(Debug, Args)]
pub struct ImageModelArgs {
    /// Where to write the human model (JSON).
    #[arg(long, value_name = "FILE.json")]
    pub out: PathBuf,
    /// Seed of the synthetic demonstrations and of the fit.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub seed: u64,
    /// Number of synthetic demonstrations.
    #[arg(long, value_name = "N", default_value_t = 50)]
    pub count: usize,
}

/// `transfer-eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Seeds per learner (0..N).
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub seeds: u64,
    /// Learners to compare, comma-separated.
    #[arg(
        long,
        value_name = "MODES",
        default_value = "default,paper,cmaes,random",
        value_delimiter = ','
    )]
    pub modes: Vec<Mode>,
    /// Constraints of the built-in obstacle series.
    #[arg(long, value_name = "K", default_value_t = 10)]
    pub constraints: usize,
    /// Trial budget per constraint.
    #[arg(long, value_name = "N", default_value_t = 3000)]
    pub max_trials: usize,
    /// The shape similarity the search uses: `aligned` (default) or
    /// `hausdorff` (the paper's f1).
    #[arg(long, value_name = "S", default_value = "aligned", value_parser = parse_similarity)]
    pub similarity: Similarity,
    /// Worker threads (seeds run in parallel).
    #[arg(long, value_name = "T", default_value_t = 2)]
    pub threads: usize,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn parse_numbers<const K: usize>(s: &str) -> std::result::Result<[f64; K], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != K {
        return Err(format!("`{s}` needs {K} comma-separated numbers"));
    }
    let mut out = [0.0; K];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("`{p}` in `{s}` is not a finite number"))?;
    }
    Ok(out)
}

fn parse_similarity(s: &str) -> std::result::Result<Similarity, String> {
    match s {
        "aligned" => Ok(Similarity::Aligned),
        "hausdorff" => Ok(Similarity::Hausdorff),
        other => Err(format!(
            "unknown similarity `{other}` (aligned or hausdorff)"
        )),
    }
}

fn parse_xy(s: &str) -> std::result::Result<[f64; 2], String> {
    parse_numbers::<2>(s)
}

fn parse_xyr(s: &str) -> std::result::Result<[f64; 3], String> {
    let v = parse_numbers::<3>(s)?;
    if !(v[2] > 0.0 && v[2] <= 0.5) {
        return Err(format!("obstacle radius {} is not in (0, 0.5] m", v[2]));
    }
    Ok(v)
}

fn spec_for(scenario: &Scenario, workspace: &Workspace) -> Result<TrajectorySpec> {
    let mut spec = TrajectorySpec::new(workspace.centre());
    let t = scenario.trajectory;
    spec.coefficients = t.coefficients.unwrap_or(spec.coefficients);
    spec.waypoints = t.waypoints.unwrap_or(spec.waypoints);
    spec.duration_s = t.duration_s.unwrap_or(spec.duration_s);
    spec.validate()
        .map_err(|e| anyhow!("scenario {} [trajectory]: {e}", scenario.file))
        .code(INPUT)?;
    Ok(spec)
}

fn transfer_failure(e: TransferError) -> Failure {
    let code = match &e {
        TransferError::Robot(_) | TransferError::Calibration(_) => ROBOT,
        TransferError::Scenario(_) | TransferError::Human { .. } => INPUT,
        TransferError::Model(_) => MODEL,
        _ => MODEL,
    };
    Failure {
        code,
        error: anyhow!("{e}").context("transfer stopped; the robot model file was not written"),
    }
}

fn progress_line(event: Progress<'_>) {
    let mut err = std::io::stderr().lock();
    let _ = match event {
        Progress::Calibrated { image_corners } => writeln!(
            err,
            "calibrated: workspace corners seen at {}",
            image_corners
                .iter()
                .map(|c| format!("({:.1}, {:.1})", c[0], c[1]))
                .collect::<Vec<_>>()
                .join(" ")
        ),
        Progress::Begin { index, name, of } => writeln!(err, "[{}/{of}] {name} ...", index + 1),
        Progress::Done { index, report } => writeln!(
            err,
            "[{}] {} after {} trials (reward {:.2}, Hausdorff {:.1} px)",
            index + 1,
            if report.solved {
                "solved"
            } else {
                "NOT solved"
            },
            report.trials,
            report.reward,
            report.hausdorff_px
        ),
    };
}

/// Prints the report as a table.
pub fn print_table(report: &Report) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "{:<44} {:>6} {:>8} {:>8} {:>9} {:>9} {:>6}",
        "constraint", "trials", "reward", "haus px", "end mm", "clear mm", "solved"
    );
    for c in &report.constraints {
        let _ = writeln!(
            out,
            "{:<44} {:>6} {:>8.2} {:>8.1} {:>9.1} {:>9} {:>6}",
            c.name,
            c.trials,
            c.reward,
            c.hausdorff_px,
            1000.0 * c.start_error_m.max(c.end_error_m),
            c.obstacle_clearance_m
                .map_or("-".into(), |m| format!("{:.1}", 1000.0 * m)),
            if c.solved { "yes" } else { "NO" }
        );
    }
    let s = &report.summary;
    let _ = writeln!(
        out,
        "mode {}: first constraint {} trials ({} calibration moves included), later {} on average, \
         speed-up {}, solved {:.0} %, {} trials in all, robot DCS {} units",
        s.mode,
        s.first_trials,
        s.calibration_trials,
        s.later_trials_mean
            .map_or("-".into(), |m| format!("{m:.1}")),
        s.speedup.map_or("-".into(), |x| format!("{x:.1}x")),
        100.0 * s.solved_fraction,
        s.total_trials,
        s.robot_units
    );
}

/// `mimic-learner transfer`.
pub fn transfer(a: &TransferArgs) -> Result<()> {
    let scenario = Scenario::load(&a.scenario).flat(INPUT)?;
    let options = RunOptions {
        mode: a.mode,
        seed: a.seed,
    };
    let started = Instant::now();
    let outcome = match &a.prefix {
        None => {
            let scene = scenario.scene.clone().unwrap_or_default();
            let camera = scenario.camera.unwrap_or_default();
            let workspace = scene.workspace;
            let spec = spec_for(&scenario, &workspace)?;
            let mut robot = OfflineRobot::new(spec, &SimConfig::default(), &scene, &camera)
                .map_err(|e| anyhow!("offline robot: {e}"))
                .code(INPUT)?;
            continual::run(&mut robot, &scenario, &workspace, &options, None, &mut progress_line)
        }
        Some(prefix) => {
            if scenario.scene.is_some() || scenario.camera.is_some() {
                tracing::warn!(
                    "the scenario's [scene] and [camera] are for offline runs; online, the daemon's own are used"
                );
            }
            let mut robot = OnlineRobot::connect(prefix, None, OnlineOptions::default())
                .map_err(|e| anyhow!(e))
                .code(ROBOT)?;
            let workspace = robot.daemon_config().scene.workspace;
            let spec = spec_for(&scenario, &workspace)?;
            if spec != *robot.spec() {
                robot = OnlineRobot::connect(prefix, Some(spec), OnlineOptions::default())
                    .map_err(|e| anyhow!(e))
                    .code(ROBOT)?;
            }
            continual::run(&mut robot, &scenario, &workspace, &options, None, &mut progress_line)
        }
    }
    .map_err(transfer_failure)?;
    let elapsed = started.elapsed().as_secs_f64();
    outcome.model.save(&a.out).flat(OUTPUT)?;
    let report = &outcome.report;
    if a.json {
        let text = serde_json::to_string_pretty(report).code(OUTPUT)?;
        println!("{text}");
    } else {
        print_table(report);
        println!(
            "{:.1} s, {:.1} trials/s; robot model written to {}",
            elapsed,
            report.summary.total_trials as f64 / elapsed.max(1e-9),
            a.out.display()
        );
    }
    if report.summary.solved_fraction < 1.0 {
        return Err(Failure {
            code: UNSOLVED,
            error: anyhow!(
                "{} of {} constraints were not solved within max_trials = {} (the robot model holds the solved ones)",
                report.constraints.iter().filter(|c| !c.solved).count(),
                report.constraints.len(),
                scenario.max_trials
            ),
        });
    }
    Ok(())
}

#[derive(Debug, Serialize)]
struct FeedReport {
    theta: Vec<f64>,
    waypoints_m: Vec<[f64; 2]>,
    observed_px: Vec<Option<[f64; 2]>>,
    start_error_px: f64,
    end_error_px: f64,
    start_error_m: f64,
    end_error_m: f64,
    obstacle_clearance_m: Option<f64>,
    clearance_px: Option<f64>,
    constraints_met: bool,
    nearest_solution: Option<String>,
    /// The memory's distance to the nearest remembered solution: the
    /// relative constraints' distance plus the endpoints' over the line's length.
    distance_to_nearest: Option<f64>,
}

/// `mimic-learner feed`.
pub fn feed(a: &FeedArgs) -> Result<()> {
    let model = RobotModel::load(&a.robot_model).flat(INPUT)?;
    let obstacle = a.obstacle.map(|o| TableObstacle {
        center: [o[0], o[1]],
        radius: o[2],
    });
    let constraint = mimic_learner::transfer::scenario::Constraint {
        name: "feed".into(),
        start: a.start,
        end: a.end,
        obstacle,
        source: 0,
        demo: None,
    };
    let theta = model.guess(&constraint).ok_or_else(|| Failure {
        code: MODEL,
        error: anyhow!(
            "the robot model {} has no solutions yet",
            a.robot_model.display()
        ),
    })?;
    let neighbour = model.neighbours(&constraint, 1).into_iter().next();
    let nearest = neighbour.map(|(s, _)| s);
    let distance = neighbour.map(|(_, d)| d);
    if distance.is_some_and(|d| d > 0.2) {
        tracing::warn!(
            "the constraint is {:.2} (relative obstacle and endpoint distance over the line's length) from the nearest one the robot learnt; the guess may be poor",
            distance.unwrap_or(0.0)
        );
    }
    let mut robot = OnlineRobot::connect(&a.prefix, Some(model.spec), OnlineOptions::default())
        .map_err(|e| anyhow!(e))
        .code(ROBOT)?;
    let workspace = robot.daemon_config().scene.workspace;
    for (what, p) in [("--start", a.start), ("--end", a.end)] {
        if !workspace.contains(p[0], p[1]) {
            return Err(usage(format!(
                "{what} ({}, {}) m is outside the robot's workspace {:?}",
                p[0], p[1], workspace.corners
            )));
        }
    }
    robot
        .set_obstacles(obstacle.as_slice())
        .map_err(|e| anyhow!(e))
        .code(ROBOT)?;
    let outcome = robot
        .try_trajectory(&theta)
        .map_err(|e| anyhow!(e))
        .code(ROBOT)?;
    let image = match outcome {
        TrialOutcome::Executed(obs) => obs.image,
        TrialOutcome::Refused { reason, .. } => {
            return Err(Failure {
                code: ROBOT,
                error: anyhow!("mimicd refused the proposed trajectory: {reason}"),
            });
        }
    };
    let map = model.map;
    let to_image = |p: [f64; 2]| map.to_image(p).unwrap_or([f64::NAN; 2]);
    let task = ImageTask {
        human: image.iter().map(|p| p.unwrap_or([f64::NAN; 2])).collect(),
        start: to_image(a.start),
        end: to_image(a.end),
        obstacle: obstacle.and_then(|o| continual::obstacle_circle(&map, o.center, o.radius)),
    };
    let score = reward::score(&task, &image, &model.reward);
    let table: Vec<[f64; 2]> = image
        .iter()
        .flatten()
        .filter_map(|&p| map.to_table(p))
        .collect();
    let dist = |p: Option<[f64; 2]>, q: [f64; 2]| {
        p.map_or(f64::INFINITY, |p| (p[0] - q[0]).hypot(p[1] - q[1]))
    };
    let report = FeedReport {
        waypoints_m: model.spec.decode(&theta),
        theta,
        start_error_px: score.start_error_px,
        end_error_px: score.end_error_px,
        start_error_m: dist(table.first().copied(), a.start),
        end_error_m: dist(table.last().copied(), a.end),
        obstacle_clearance_m: obstacle
            .map(|o| reward::point_polyline_distance(o.center, &table) - o.radius),
        clearance_px: obstacle.map(|_| score.clearance_px),
        constraints_met: score.unseen == 0
            && score.start_error_px <= model.reward.endpoint_tolerance_px
            && score.end_error_px <= model.reward.endpoint_tolerance_px
            && score.clearance_px >= 0.0,
        nearest_solution: nearest.map(|s| s.name.clone()),
        distance_to_nearest: distance,
        observed_px: image,
    };
    robot
        .set_obstacles(&[])
        .map_err(|e| anyhow!(e))
        .code(ROBOT)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report).code(OUTPUT)?);
    } else {
        println!(
            "streamed the robot DCS's trajectory to mimicd; the camera saw it start {:.1} px ({:.1} mm) and end {:.1} px ({:.1} mm) from the constraint{}; constraints {}",
            report.start_error_px,
            1000.0 * report.start_error_m,
            report.end_error_px,
            1000.0 * report.end_error_m,
            report
                .obstacle_clearance_m
                .map_or(String::new(), |m| format!(
                    ", {:.1} mm clear of the obstacle",
                    1000.0 * m
                )),
            if report.constraints_met {
                "met"
            } else {
                "NOT met"
            }
        );
    }
    if !report.constraints_met {
        return Err(Failure {
            code: UNSOLVED,
            error: anyhow!("the proposed trajectory did not meet the constraint"),
        });
    }
    Ok(())
}

/// `mimic-learner image-model`.
pub fn image_model(a: &ImageModelArgs) -> Result<()> {
    let camera = mimic_sim::Camera::new(&CameraConfig::default()).code(MODEL)?;
    let plane_z = mimic_sim::EePlane::DEFAULT.z() + SceneConfig::default().marker.offset;
    let table = TableObstacleOptions {
        count: a.count,
        seed: a.seed,
        ..TableObstacleOptions::default()
    };
    let fit = ImageFitOptions {
        seed: a.seed,
        ..ImageFitOptions::default()
    };
    let model = synthetic_image_model(&camera, plane_z, &table, &fit).flat(MODEL)?;
    write_atomic(&a.out, &model.to_json().code(MODEL)?)?;
    eprintln!(
        "wrote a human model of {} SYNTHETIC obstacle-avoidance demos filmed by the simulator's default camera to {}",
        a.count,
        a.out.display()
    );
    Ok(())
}

fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))
        .code(OUTPUT)
}

#[derive(Debug, Clone, Serialize)]
struct Spread {
    median: f64,
    min: f64,
    max: f64,
    mean: f64,
}

impl Spread {
    fn of(values: &[f64]) -> Spread {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len().max(1);
        let median = if v.is_empty() {
            f64::NAN
        } else if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Spread {
            median,
            min: v.first().copied().unwrap_or(f64::NAN),
            max: v.last().copied().unwrap_or(f64::NAN),
            mean: v.iter().sum::<f64>() / n as f64,
        }
    }
}

#[derive(Debug, Serialize)]
struct ModeStats {
    mode: String,
    seeds: u64,
    first_trials: Spread,
    later_trials_mean: Spread,
    speedup: Spread,
    solved_fraction: Spread,
    trials: u64,
    seconds: f64,
    trials_per_second: f64,
}

/// `mimic-learner transfer-eval`.
pub fn eval(a: &EvalArgs) -> Result<()> {
    if a.seeds == 0 || a.constraints < 2 || a.threads == 0 || a.max_trials == 0 {
        return Err(usage(
            "--seeds, --threads and --max-trials must be >= 1 and --constraints >= 2",
        ));
    }
    let camera = mimic_sim::Camera::new(&CameraConfig::default()).code(MODEL)?;
    let plane_z = mimic_sim::EePlane::DEFAULT.z() + SceneConfig::default().marker.offset;
    let model = synthetic_image_model(
        &camera,
        plane_z,
        &TableObstacleOptions::default(),
        &ImageFitOptions::default(),
    )
    .code(MODEL)?;
    let mut scenario = Scenario::with_model(model, obstacle_series(a.constraints));
    scenario.max_trials = a.max_trials;
    scenario.reward.similarity = a.similarity;
    let mut all = Vec::new();
    for &mode in &a.modes {
        let started = Instant::now();
        let seeds: Vec<u64> = (0..a.seeds).collect();
        let chunk = seeds.len().div_ceil(a.threads);
        let results: Vec<std::result::Result<Report, String>> = std::thread::scope(|s| {
            let handles: Vec<_> = seeds
                .chunks(chunk)
                .map(|part| {
                    let scenario = &scenario;
                    s.spawn(move || {
                        part.iter()
                            .map(|&seed| {
                                let mut robot =
                                    OfflineRobot::with_defaults(None).map_err(|e| e.to_string())?;
                                let ws = robot.scene_config().workspace;
                                continual::run(
                                    &mut robot,
                                    scenario,
                                    &ws,
                                    &RunOptions { mode, seed },
                                    None,
                                    &mut |_| {},
                                )
                                .map(|o| o.report)
                                .map_err(|e| e.to_string())
                            })
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            handles
                .into_iter()
                .flat_map(|h| {
                    h.join()
                        .unwrap_or_else(|_| vec![Err("a worker panicked".into())])
                })
                .collect()
        });
        let reports: Vec<Report> = results
            .into_iter()
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| anyhow!("{e}"))
            .code(MODEL)?;
        let seconds = started.elapsed().as_secs_f64();
        let pick = |f: &dyn Fn(&Report) -> Option<f64>| {
            Spread::of(&reports.iter().filter_map(f).collect::<Vec<_>>())
        };
        let trials: u64 = reports.iter().map(|r| r.summary.total_trials).sum();
        let stats = ModeStats {
            mode: mode.name().into(),
            seeds: a.seeds,
            first_trials: pick(&|r| Some(r.summary.first_trials as f64)),
            later_trials_mean: pick(&|r| r.summary.later_trials_mean),
            speedup: pick(&|r| r.summary.speedup),
            solved_fraction: pick(&|r| Some(r.summary.solved_fraction)),
            trials,
            seconds,
            trials_per_second: trials as f64 / seconds.max(1e-9),
        };
        if !a.json {
            eprintln!(
                "{:>8}: first {:.0} (median; {:.0}-{:.0}), later {:.1} (median of per-seed means; {:.1}-{:.1}), speed-up {:.1}x, solved {:.0} % (worst seed {:.0} %), {} trials in {:.1} s = {:.0} trials/s",
                stats.mode,
                stats.first_trials.median,
                stats.first_trials.min,
                stats.first_trials.max,
                stats.later_trials_mean.median,
                stats.later_trials_mean.min,
                stats.later_trials_mean.max,
                stats.speedup.median,
                100.0 * stats.solved_fraction.mean,
                100.0 * stats.solved_fraction.min,
                stats.trials,
                stats.seconds,
                stats.trials_per_second
            );
        }
        all.push(stats);
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&all).code(OUTPUT)?);
    }
    Ok(())
}
