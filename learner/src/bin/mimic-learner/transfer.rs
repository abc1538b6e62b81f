//! `transfer`, `feed`, `image-model` and `transfer-eval`: the transfer learner
//! (paper §3) on the command line.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::anyhow;
use clap::Args;
use mimic_human::synth::table::TableObstacleOptions;
use mimic_learner::transfer::continual::{self, Mode, Progress, Report, RunOptions, TransferError};
use mimic_learner::transfer::human_task::{CsvUnit, HumanSource};
use mimic_learner::transfer::human_task::{
    ImageFitOptions, spread_table_options, synthetic_image_model,
};
use mimic_learner::transfer::memory::RobotModel;
use mimic_learner::transfer::offline::{CameraNudge, CellConditions};
use mimic_learner::transfer::online::OnlineOptions;
use mimic_learner::transfer::reward::{self, ImageTask, ShapeMeasure};
use mimic_learner::transfer::scenario::{Scenario, obstacle_series};
use mimic_learner::transfer::scenes::{SceneSetOptions, draw_scene_set, shape_set};
use mimic_learner::transfer::{
    OfflineRobot, OnlineRobot, TableObstacle, TrajectorySpec, TrialOutcome, TrialRobot,
};
use mimic_sim::{CameraConfig, SceneConfig, SimConfig, Workspace};
use serde::Serialize;

use crate::failure::{Code, Failure, INPUT, MODEL, OUTPUT, ROBOT, Result, UNSOLVED, usage};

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
    /// Number of synthetic demonstrations (start and end spread over the
    /// workspace, the obstacle on either side of the line).
    #[arg(long, value_name = "N", default_value_t = 800)]
    pub count: usize,
}

/// `transfer-eval`.
#[derive(Debug, Args)]
pub struct TransferEvalArgs {
    /// The seeds, `A..B` (B excluded) or `A..=B`: each draws its own scene set
    /// (with `--scenes spread`), camera noise and learner choices. Choose
    /// settings on 1..100 and report on 1000..1020 (EVALUATION.md).
    #[arg(long, value_name = "A..B", default_value = "1000..1020", value_parser = parse_seeds)]
    pub seeds: SeedRange,
    /// Learners to compare, comma-separated.
    #[arg(
        long,
        value_name = "MODES",
        default_value = "default,paper,tree-es,cmaes,random",
        value_delimiter = ','
    )]
    pub modes: Vec<Mode>,
    /// `spread`: scene sets drawn from each seed (start and end anywhere in
    /// the workspace, at least `--min-length` apart, the obstacle on either
    /// side, radius `--radius`); `series`: the built-in series of obstacles
    /// between one start and one end; `shapes`: handwriting-like human paths
    /// (8 shapes) between start and end drawn from each seed, start and end
    /// constraints only (the paper's Fig. 13).
    #[arg(long, value_name = "KIND", default_value = "spread", value_parser = parse_scenes)]
    pub scenes: SceneKind,
    /// Constraints per scene set.
    #[arg(long, value_name = "K", default_value_t = 8)]
    pub constraints: usize,
    /// Smallest start-end distance of a spread scene, metres.
    #[arg(long, value_name = "M", default_value_t = 0.22)]
    pub min_length: f64,
    /// Obstacle radius range of a spread scene, metres.
    #[arg(long, value_name = "LO,HI", default_value = "0.02,0.05", value_parser = parse_xy)]
    pub radius: [f64; 2],
    /// Seed of the human model's SYNTHETIC demonstrations and of its fit.
    #[arg(long, value_name = "S", default_value_t = 1)]
    pub human_seed: u64,
    /// Base seed of the camera's noise (each scene seed adds its own).
    #[arg(long, value_name = "S", default_value_t = 0x5EED_CA3E_0000_0001)]
    pub camera_seed: u64,
    /// Trial budget per constraint.
    #[arg(long, value_name = "N", default_value_t = 3000)]
    pub max_trials: usize,
    /// The shape similarity the search uses: `aligned` (default) or
    /// `hausdorff` (the paper's f1).
    #[arg(long, value_name = "S", default_value = "shape", value_parser = parse_similarity)]
    pub similarity: ShapeMeasure,
    /// Worker threads (seeds run in parallel).
    #[arg(long, value_name = "T", default_value_t = 2)]
    pub threads: usize,
    /// A real cell's servo lag: the robot observes the executed path, not the
    /// commanded way points.
    #[arg(long)]
    pub servo_lag: bool,
    /// Stronger lens distortion than the default camera's
    /// (`CameraConfig::with_strong_distortion`).
    #[arg(long)]
    pub strong_distortion: bool,
    /// Height of the obstacles, metres (the default 0.12; tall ones, e.g.
    /// 0.5, hide the marker behind them for part of a path).
    #[arg(long, value_name = "M")]
    pub obstacle_height: Option<f64>,
    /// The camera is bumped (5 mm and 0.3°: the marker seen 7-8 px away)
    /// after this many trials of each run; 4 is right after the calibration.
    #[arg(long, value_name = "N")]
    pub camera_nudge_after: Option<u64>,
    /// The paper learner's `n` (random actions per step), for the ablation.
    #[arg(long, value_name = "N")]
    pub paper_actions: Option<usize>,
    /// The paper learner's reset probability ε, for the ablation.
    #[arg(long, value_name = "P")]
    pub paper_epsilon: Option<f64>,
    /// The paper learner without its QDCS (Q-values on the tree's edges
    /// only), for the ablation.
    #[arg(long)]
    pub paper_no_qdcs: bool,
    /// Grow the obstacle circle the robot must keep its path out of by this,
    /// metres (`reward.obstacle_inflation_m`; the human path is still
    /// generated for the obstacle itself).
    #[arg(long, value_name = "M")]
    pub obstacle_inflation: Option<f64>,
    /// Also write every seed's full report (each constraint's trials, start,
    /// truth) to this file, one JSON object per line: `{"mode", "seed",
    /// "report"}`.
    #[arg(long, value_name = "FILE.jsonl")]
    pub reports: Option<PathBuf>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// A range of seeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SeedRange {
    /// First seed.
    pub first: u64,
    /// One past the last.
    pub end: u64,
}

fn parse_seeds(s: &str) -> std::result::Result<SeedRange, String> {
    let bad = || format!("`{s}` is not a seed range A..B or A..=B (e.g. 1000..1020)");
    let (a, b, inclusive) = if let Some((a, b)) = s.split_once("..=") {
        (a, b, true)
    } else if let Some((a, b)) = s.split_once("..") {
        (a, b, false)
    } else {
        return Err(bad());
    };
    let first: u64 = a.trim().parse().map_err(|_| bad())?;
    let last: u64 = b.trim().parse().map_err(|_| bad())?;
    let end = if inclusive {
        last.checked_add(1).ok_or_else(bad)?
    } else {
        last
    };
    if end <= first {
        return Err(format!("the seed range `{s}` is empty"));
    }
    Ok(SeedRange { first, end })
}

/// Which scenes `transfer-eval` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SceneKind {
    /// Drawn from each seed.
    Spread,
    /// Handwriting-like human paths between start and end drawn from each
    /// seed, start and end constraints only (the paper's Fig. 13).
    Shapes,
    /// The built-in obstacle series.
    Series,
}

fn parse_scenes(s: &str) -> std::result::Result<SceneKind, String> {
    match s {
        "spread" => Ok(SceneKind::Spread),
        "series" => Ok(SceneKind::Series),
        "shapes" => Ok(SceneKind::Shapes),
        other => Err(format!(
            "unknown scenes `{other}` (spread, series or shapes)"
        )),
    }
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

fn parse_similarity(s: &str) -> std::result::Result<ShapeMeasure, String> {
    match s {
        "aligned" => Ok(ShapeMeasure::Aligned),
        "hausdorff" => Ok(ShapeMeasure::Hausdorff),
        "shape" => Ok(ShapeMeasure::Shape),
        other => Err(format!(
            "unknown similarity `{other}` (aligned, hausdorff or shape)"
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
        Progress::Recalibrated {
            index,
            recalibration: r,
        } => writeln!(
            err,
            "[{}] the calibration no longer fits (the marker at rest is seen {:.1} px from where the map puts it, median): calibrated again; the corners moved {:.1} px{}",
            index + 1,
            r.residual_px,
            r.corners_moved_px,
            if r.corners_moved_px > 0.0 && r.residual_px > 2.0 * r.corners_moved_px {
                " (the old map is kept: its own error, not a moved camera)"
            } else {
                ""
            }
        ),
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
         speed-up {}, solved {:.0} %, {} trials in all, robot DCS {} units, marker observed by the {} camera",
        s.mode,
        s.first_trials,
        s.calibration_trials,
        s.later_trials_mean
            .map_or("-".into(), |m| format!("{m:.1}")),
        s.speedup.map_or("-".into(), |x| format!("{x:.1}x")),
        100.0 * s.solved_fraction,
        s.total_trials,
        s.robot_units,
        s.observation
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
    // To the start first, then the obstacle (where the arm is may be where
    // the obstacle goes).
    robot
        .set_obstacles(&[])
        .and_then(|()| robot.transit(a.start))
        .and_then(|()| robot.set_obstacles(obstacle.as_slice()))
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
        obstacle: obstacle.and_then(|o| {
            let k = continual::keep_out(&map, o, model.reward.obstacle_inflation_m);
            continual::obstacle_circle(&map, k.center_m, k.radius_m)
        }),
        keep_out: obstacle.map(|o| continual::keep_out(&map, o, model.reward.obstacle_inflation_m)),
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
        ..spread_table_options()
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
    mimic_learner::files::write_atomic(path, text.as_bytes())
        .map_err(|e| anyhow!("cannot write {}: {e}", path.display()))
        .code(OUTPUT)
}

/// Median, 90th percentile, worst and mean of some values.
#[derive(Debug, Clone, Serialize)]
struct Spread {
    n: usize,
    median: f64,
    p90: f64,
    max: f64,
    min: f64,
    mean: f64,
}

impl Spread {
    fn of(values: &[f64]) -> Spread {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        // Linear interpolation between order statistics.
        let q = |p: f64| {
            if n == 0 {
                return f64::NAN;
            }
            let x = p * (n - 1) as f64;
            let (i, f) = (x.floor() as usize, x - x.floor());
            if i + 1 < n {
                v[i] + f * (v[i + 1] - v[i])
            } else {
                v[n - 1]
            }
        };
        Spread {
            n,
            median: q(0.5),
            p90: q(0.9),
            max: v.last().copied().unwrap_or(f64::NAN),
            min: v.first().copied().unwrap_or(f64::NAN),
            mean: if n == 0 {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / n as f64
            },
        }
    }
}

#[derive(Debug, Serialize)]
struct ModeStats {
    mode: String,
    seeds: SeedRange,
    /// Trials of the first constraint of each seed (calibration included).
    first_trials: Spread,
    /// Trials of every later constraint of every seed, pooled.
    later_trials: Spread,
    /// Each seed's mean over its later constraints.
    later_trials_mean: Spread,
    /// Each seed's first / later mean.
    speedup: Spread,
    /// Constraints the learner judged solved (pixels, its own test) / all.
    solved_fraction: f64,
    /// Constraints that pass the truth test / all.
    truth_solved_fraction: Option<f64>,
    /// Of the constraints the learner judged solved: the true start and end
    /// errors, metres.
    truth_endpoint_error_m: Spread,
    /// Constraints whose tool touched the obstacle in 3-D.
    contacts: usize,
    /// How often each candidate start was used (`proposal`, `memory`, ...).
    starts_used: std::collections::BTreeMap<String, usize>,
    /// Constraints during which the robot calibrated again.
    recalibrations: usize,
    trials: u64,
    seconds: f64,
    trials_per_second: f64,
}

/// `mimic-learner transfer-eval`.
pub fn eval(a: &TransferEvalArgs) -> Result<()> {
    if a.constraints < 2 || a.threads == 0 || a.max_trials == 0 {
        return Err(usage(
            "--threads and --max-trials must be >= 1 and --constraints >= 2",
        ));
    }
    let camera = mimic_sim::Camera::new(&CameraConfig::default()).code(MODEL)?;
    let plane_z = mimic_sim::EePlane::DEFAULT.z() + SceneConfig::default().marker.offset;
    let table = TableObstacleOptions {
        seed: a.human_seed,
        ..spread_table_options()
    };
    let fit = ImageFitOptions {
        seed: a.human_seed,
        ..ImageFitOptions::default()
    };
    let model = synthetic_image_model(&camera, plane_z, &table, &fit).code(MODEL)?;
    let workspace = SceneConfig::default().workspace;
    let options = SceneSetOptions {
        constraints: a.constraints,
        min_length_m: a.min_length,
        radius_m: a.radius,
        ..SceneSetOptions::default()
    };
    options
        .validate()
        .map_err(|e| usage(format!("--min-length / --radius: {e}")))?;
    let scenario_of = |seed: u64| -> std::result::Result<Scenario, String> {
        let mut scenario = match a.scenes {
            SceneKind::Spread => Scenario::with_model(
                model.clone(),
                draw_scene_set(seed, &workspace, &options).map_err(|e| e.to_string())?,
            ),
            SceneKind::Series => {
                Scenario::with_model(model.clone(), obstacle_series(a.constraints))
            }
            SceneKind::Shapes => {
                let (constraints, demos) = shape_set(seed, &workspace, a.constraints, a.min_length)
                    .map_err(|e| e.to_string())?;
                let sources = demos
                    .into_iter()
                    .map(|d| HumanSource::Csv {
                        file: format!("(built-in {})", d.id),
                        demos: vec![d],
                        unit: CsvUnit::Metres,
                    })
                    .collect();
                Scenario::with_sources(sources, constraints)
            }
        };
        scenario.max_trials = a.max_trials;
        scenario.reward.similarity = a.similarity;
        if let Some(n) = a.paper_actions {
            scenario.qlearn.actions_per_step = n;
        }
        if let Some(e) = a.paper_epsilon {
            scenario.qlearn.reset_probability = e;
        }
        if a.paper_no_qdcs {
            scenario.qlearn.use_qdcs = false;
        }
        if let Some(m) = a.obstacle_inflation {
            scenario.reward.obstacle_inflation_m = m;
        }
        scenario.qlearn.validate()?;
        scenario.reward.validate()?;
        Ok(scenario)
    };
    let seeds: Vec<u64> = (a.seeds.first..a.seeds.end).collect();
    let mut all = Vec::new();
    let mut report_lines = String::new();
    for &mode in &a.modes {
        let started = Instant::now();
        let next = std::sync::atomic::AtomicUsize::new(0);
        let results = std::sync::Mutex::new(Vec::new());
        std::thread::scope(|s| {
            for _ in 0..a.threads.min(seeds.len()) {
                s.spawn(|| {
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(&seed) = seeds.get(i) else { break };
                        let r = scenario_of(seed).and_then(|scenario| {
                            let mut camera = CameraConfig {
                                seed: a.camera_seed.wrapping_add(seed),
                                ..CameraConfig::default()
                            };
                            if a.strong_distortion {
                                camera = camera.with_strong_distortion();
                            }
                            let scene = SceneConfig::default();
                            let spec = TrajectorySpec::new(scene.workspace.centre());
                            let conditions = CellConditions {
                                servo_lag: a.servo_lag,
                                obstacle_height_m: a
                                    .obstacle_height
                                    .unwrap_or(CellConditions::IDEAL.obstacle_height_m),
                                camera_nudge: a.camera_nudge_after.map(CameraNudge::bump),
                            };
                            let mut robot = OfflineRobot::with_conditions(
                                spec,
                                &SimConfig::default(),
                                &scene,
                                &camera,
                                conditions,
                            )
                            .map_err(|e| e.to_string())?;
                            continual::run(
                                &mut robot,
                                &scenario,
                                &scene.workspace,
                                &RunOptions { mode, seed },
                                None,
                                &mut |_| {},
                            )
                            .map(|o| o.report)
                            .map_err(|e| format!("seed {seed}: {e}"))
                        });
                        if !a.json
                            && let Ok(report) = &r
                        {
                            let s = &report.summary;
                            eprintln!(
                                "{:>8} seed {seed}: trials {:?}, solved {:.0} %, truth {}",
                                mode.name(),
                                report
                                    .constraints
                                    .iter()
                                    .map(|c| c.trials)
                                    .collect::<Vec<_>>(),
                                100.0 * s.solved_fraction,
                                s.truth_solved_fraction
                                    .map_or("-".into(), |f| format!("{:.0} %", 100.0 * f))
                            );
                        }
                        if let Ok(mut v) = results.lock() {
                            v.push((i, r));
                        }
                    }
                });
            }
        });
        let mut results = results.into_inner().unwrap_or_default();
        results.sort_by_key(|(i, _)| *i);
        let reports: Vec<Report> = results
            .into_iter()
            .map(|(_, r)| r)
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| anyhow!("{e}"))
            .code(MODEL)?;
        let seconds = started.elapsed().as_secs_f64();
        if let Some(path) = &a.reports {
            for (seed, report) in seeds.iter().zip(&reports) {
                let line = serde_json::json!({"mode": mode.name(), "seed": seed, "report": report});
                report_lines.push_str(&line.to_string());
                report_lines.push('\n');
            }
            write_atomic(path, &report_lines)?;
        }
        let pick = |f: &dyn Fn(&Report) -> Option<f64>| {
            Spread::of(&reports.iter().filter_map(f).collect::<Vec<_>>())
        };
        let every: Vec<&continual::ConstraintReport> =
            reports.iter().flat_map(|r| &r.constraints).collect();
        let later: Vec<f64> = reports
            .iter()
            .flat_map(|r| r.constraints.iter().skip(1).map(|c| c.trials as f64))
            .collect();
        let truths: Vec<bool> = every
            .iter()
            .filter_map(|c| c.truth.map(|t| t.solved))
            .collect();
        let mut starts_used = std::collections::BTreeMap::new();
        for c in &every {
            let key = c
                .start
                .used
                .split_whitespace()
                .next()
                .unwrap_or("")
                .to_owned();
            *starts_used.entry(key).or_insert(0) += 1;
        }
        let trials: u64 = reports.iter().map(|r| r.summary.total_trials).sum();
        let stats = ModeStats {
            mode: mode.name().into(),
            seeds: a.seeds,
            first_trials: pick(&|r| Some(r.summary.first_trials as f64)),
            later_trials: Spread::of(&later),
            later_trials_mean: pick(&|r| r.summary.later_trials_mean),
            speedup: pick(&|r| r.summary.speedup),
            solved_fraction: every.iter().filter(|c| c.solved).count() as f64
                / every.len().max(1) as f64,
            truth_solved_fraction: (!truths.is_empty() && !every.is_empty())
                .then(|| truths.iter().filter(|&&t| t).count() as f64 / every.len() as f64),
            truth_endpoint_error_m: Spread::of(
                &every
                    .iter()
                    .filter(|c| c.solved)
                    .filter_map(|c| c.truth.map(|t| t.start_error_m.max(t.end_error_m)))
                    .collect::<Vec<_>>(),
            ),
            contacts: every
                .iter()
                .filter(|c| c.truth.and_then(|t| t.clearance_m).is_some_and(|m| m < 0.0))
                .count(),
            starts_used,
            recalibrations: every.iter().filter(|c| c.recalibration.is_some()).count(),
            trials,
            seconds,
            trials_per_second: trials as f64 / seconds.max(1e-9),
        };
        if !a.json {
            let f = &stats.first_trials;
            let l = &stats.later_trials;
            eprintln!(
                "{:>8}: first {:.0} median, {:.0} p90, {:.0} max (mean {:.1}); later {:.1} median, {:.1} p90, {:.0} max (mean {:.2}); solved {:.1} %, truth {}; worst true endpoint error of a solved one {:.1} mm; {} contacts; {} recalibrations; starts {:?}; {} trials in {:.1} s",
                stats.mode,
                f.median,
                f.p90,
                f.max,
                f.mean,
                l.median,
                l.p90,
                l.max,
                l.mean,
                100.0 * stats.solved_fraction,
                stats
                    .truth_solved_fraction
                    .map_or("-".into(), |t| format!("{:.1} %", 100.0 * t)),
                1000.0 * stats.truth_endpoint_error_m.max,
                stats.contacts,
                stats.recalibrations,
                stats.starts_used,
                stats.trials,
                stats.seconds,
            );
        }
        all.push(stats);
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&all).code(OUTPUT)?);
    }
    Ok(())
}
