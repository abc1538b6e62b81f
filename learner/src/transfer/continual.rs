//! Continual learning over a scenario's constraints (§3.2.3, Fig. 14): the
//! robot calibrates its four-corner map by visiting the workspace corners,
//! then for each constraint in order builds the task in image space, starts
//! from its memory's guess (the null trajectory for the first), searches
//! until the success test passes, and remembers the solution.
//!
//! Every executed trajectory is a trial, calibration moves included (they
//! count toward the first constraint).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use mimic_sim::Workspace;

use crate::perception::FourCornerMap;

use super::baselines::{CmaEs, RandomSearch};
use super::engineered::{
    EngineeredConfig, JacobianLearner, hint_proposal, map_derivative, map_image, map_proposal,
};
use super::human_task::HumanTaskError;
use super::memory::{RobotModel, Solution};
use super::qlearn::TreeQLearner;
use super::reward::{self, ImageCircle, ImageTask, RewardConfig, TableKeepOut, dist};
use super::robot::{RobotError, TableObstacle, TrialRobot};
use super::scenario::{Constraint, Scenario, ScenarioError};
use super::search::{self, Context, Evaluator, Hint, Learner, TreeNode, Trial};
use super::tree_es::TreeEsLearner;

/// Which learner runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// The default learner ([`JacobianLearner`]).
    #[default]
    Default,
    /// The paper's tree Q-learning as written ([`TreeQLearner`]).
    Paper,
    /// The tree search tuned into an evolution strategy ([`TreeEsLearner`]).
    TreeEs,
    /// CMA-ES (baseline).
    Cmaes,
    /// Random search about the start (baseline).
    Random,
}

impl Mode {
    /// The name used in reports and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::Default => "default",
            Self::Paper => "paper",
            Self::TreeEs => "tree-es",
            Self::Cmaes => "cmaes",
            Self::Random => "random",
        }
    }
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "default" => Ok(Self::Default),
            "paper" => Ok(Self::Paper),
            "tree-es" => Ok(Self::TreeEs),
            "cmaes" => Ok(Self::Cmaes),
            "random" => Ok(Self::Random),
            other => Err(format!(
                "unknown mode `{other}` (default, paper, tree-es, cmaes or random)"
            )),
        }
    }
}

/// Why a transfer run stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TransferError {
    /// The robot failed (gone, faulted, timed out).
    #[error(transparent)]
    Robot(#[from] RobotError),
    /// The scenario is unusable.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A human trajectory could not be made.
    #[error("constraint {constraint}: {source}")]
    Human {
        /// The constraint's name.
        constraint: String,
        /// The cause.
        source: HumanTaskError,
    },
    /// The calibration moves did not give a usable four-corner map.
    #[error("calibration: {0}")]
    Calibration(String),
    /// The robot model does not fit this run.
    #[error("robot model: {0}")]
    Model(String),
}

/// Any of the learners, so one run loop serves all.
#[derive(Debug)]
pub enum AnyLearner {
    /// See [`Mode::Default`].
    Default(JacobianLearner),
    /// See [`Mode::Paper`].
    Paper(TreeQLearner),
    /// See [`Mode::TreeEs`].
    TreeEs(TreeEsLearner),
    /// See [`Mode::Cmaes`].
    Cmaes(CmaEs),
    /// See [`Mode::Random`].
    Random(RandomSearch),
}

impl AnyLearner {
    /// The learner of `mode` with the scenario's settings.
    pub fn new(mode: Mode, scenario: &Scenario) -> Self {
        match mode {
            Mode::Default => Self::Default(JacobianLearner::new(scenario.engineered)),
            Mode::Paper => Self::Paper(TreeQLearner::new(scenario.qlearn)),
            Mode::TreeEs => Self::TreeEs(TreeEsLearner::new(scenario.tree_es)),
            Mode::Cmaes => Self::Cmaes(CmaEs::default()),
            Mode::Random => Self::Random(RandomSearch::default()),
        }
    }
}

impl Learner for AnyLearner {
    fn name(&self) -> &'static str {
        match self {
            Self::Default(l) => l.name(),
            Self::Paper(l) => l.name(),
            Self::TreeEs(l) => l.name(),
            Self::Cmaes(l) => l.name(),
            Self::Random(l) => l.name(),
        }
    }

    fn prepare(&mut self, context: &Context) {
        match self {
            Self::Default(l) => l.prepare(context),
            Self::Paper(l) => l.prepare(context),
            Self::TreeEs(l) => l.prepare(context),
            Self::Cmaes(l) => l.prepare(context),
            Self::Random(l) => l.prepare(context),
        }
    }

    fn search<R: TrialRobot + ?Sized>(
        &mut self,
        eval: &mut Evaluator<'_, R>,
        start: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<TreeNode>, RobotError> {
        match self {
            Self::Default(l) => l.search(eval, start, rng),
            Self::Paper(l) => l.search(eval, start, rng),
            Self::TreeEs(l) => l.search(eval, start, rng),
            Self::Cmaes(l) => l.search(eval, start, rng),
            Self::Random(l) => l.search(eval, start, rng),
        }
    }
}

/// The outcome of one constraint, as reported (`--json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConstraintReport {
    /// The constraint's name.
    pub name: String,
    /// The constraint's start, end and obstacle (table metres), as placed.
    #[serde(default)]
    pub start_m: [f64; 2],
    /// See `start_m`.
    #[serde(default)]
    pub end_m: [f64; 2],
    /// See `start_m`.
    #[serde(default)]
    pub obstacle: Option<TableObstacle>,
    /// Trials used (to the first solved one; all used when unsolved), the
    /// calibration moves included for the first constraint.
    pub trials: usize,
    /// Reward of the best trial (eq. 10; 0 is perfect).
    pub reward: f64,
    /// Hausdorff distance of the best trial to the human path, pixels.
    pub hausdorff_px: f64,
    /// Start point error, metres in the table plane (the observed start mapped
    /// back through the robot's four-corner map).
    pub start_error_m: f64,
    /// End point error, metres, likewise.
    pub end_error_m: f64,
    /// Smallest distance of the observed path from the obstacle, metres
    /// (negative: it entered it); `null` without an obstacle.
    pub obstacle_clearance_m: Option<f64>,
    /// Whether the success test passed.
    pub solved: bool,
    /// Whether the search started from the memory's guess.
    pub warm_start: bool,
    /// Start and end errors, pixels.
    pub start_error_px: f64,
    /// See `start_error_px`.
    pub end_error_px: f64,
    /// Clearance from the obstacle circle in the image, pixels (`null` without one).
    pub clearance_px: Option<f64>,
    /// Way points of the best trial the camera did not see and the robot
    /// predicted (hidden behind an obstacle; [`reward::predict_hidden`]).
    #[serde(default)]
    pub hidden_waypoints: usize,
    /// Set when the image start and end were refined from the robot's rest
    /// views ([`TargetRefinement`]).
    #[serde(default)]
    pub refined_targets: Option<TargetRefinement>,
    /// The human path's own clearance from the same region, pixels (`null`
    /// without an obstacle): below 0, the human model's path for this
    /// constraint enters the region it was asked to go round, and imitating
    /// it closely and keeping clear pull apart.
    #[serde(default)]
    pub human_clearance_px: Option<f64>,
    /// Where the search started and why ([`StartChoice`]).
    pub start: StartChoice,
    /// The truth of the best trial, from the simulator (`null` where the
    /// robot cannot know it, e.g. a real arm).
    pub truth: Option<TruthReport>,
    /// Set when the robot found that its calibration no longer fits and
    /// calibrated again during this constraint (its trials include the 4
    /// calibration moves and the search before them).
    pub recalibration: Option<Recalibration>,
}

/// The robot noticed that its four-corner map no longer fits what the camera
/// shows, and calibrated again.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Recalibration {
    /// The median distance, over the constraint's trials, between where the
    /// camera saw the marker with the arm at rest at the first way point and
    /// where the old map put that point, pixels.
    pub residual_px: f64,
    /// How far the workspace corners moved in the image between the old and
    /// the new calibration, pixels (small: the map's own error, the old map
    /// is kept; large: the camera moved, the new one is used).
    pub corners_moved_px: f64,
    /// Trials of this constraint before the recalibration.
    pub after_trials: usize,
}

/// A candidate start of a constraint's search, scored before any trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartCandidate {
    /// Where it came from: `null` (the null trajectory), `proposal` (the
    /// learner's own fit of the human path through its four-corner map),
    /// `memory` (the robot DCS's guess placed on this constraint's start and
    /// end), `neighbour <name>` (a remembered solution placed here), `step
    /// from <name>` (a Gauss-Newton step from a nearby remembered solution
    /// under its learnt Jacobian).
    pub source: String,
    /// The eq. 10 reward the robot's four-corner map predicts for it (no
    /// trial spent), 0 best.
    pub predicted_reward: f64,
}

/// Which candidate start a search used, and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartChoice {
    /// The candidate used ([`StartCandidate::source`]).
    pub used: String,
    /// Why, in words.
    pub why: String,
    /// Every candidate scored, in the order they were made.
    pub candidates: Vec<StartCandidate>,
}

/// The truth of a constraint's best trial, judged on what the simulator
/// knows (the flange's true path, the tool against the obstacle in 3-D).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthReport {
    /// Distance of the flange's true start from the constraint's start, metres.
    pub start_error_m: f64,
    /// Distance of its true end from the constraint's end, metres.
    pub end_error_m: f64,
    /// Smallest 3-D distance between the tool and the obstacle over the
    /// executed motion, metres (negative: contact); `null` without one.
    pub clearance_m: Option<f64>,
    /// The same over the learnt trajectory only, the approach to its start
    /// left out (`null` without an obstacle).
    #[serde(default)]
    pub path_clearance_m: Option<f64>,
    /// Hausdorff distance between the flange's true path and the human path
    /// placed on the table by the true camera, metres (`null` when the human
    /// path cannot be placed).
    pub hausdorff_m: Option<f64>,
    /// Hausdorff distance between the human path and the true marker path
    /// projected by the true camera without noise, pixels.
    pub hausdorff_px: f64,
    /// The truth test: start and end within
    /// [`RewardConfig::truth_endpoint_tolerance_m`](super::RewardConfig::truth_endpoint_tolerance_m),
    /// no contact, shape (`hausdorff_px`) within the Hausdorff tolerance.
    pub solved: bool,
}

/// The run's summary (`--json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The learner.
    pub mode: String,
    /// The seed.
    pub seed: u64,
    /// Trials for the first constraint (calibration included).
    pub first_trials: usize,
    /// Mean trials of the later constraints (`null` with one constraint).
    pub later_trials_mean: Option<f64>,
    /// `first_trials / later_trials_mean`.
    pub speedup: Option<f64>,
    /// Solved constraints / constraints.
    pub solved_fraction: f64,
    /// Calibration moves (counted in `first_trials`).
    pub calibration_trials: usize,
    /// Every trial of the run.
    pub total_trials: u64,
    /// Units in the robot's DCS at the end.
    pub robot_units: usize,
    /// Constraints that pass the truth test / constraints (`null` where the
    /// robot cannot know the truth).
    pub truth_solved_fraction: Option<f64>,
    /// How the robot observed the marker ([`TrialRobot::observation`]:
    /// `"image"` or `"fast"`).
    #[serde(default)]
    pub observation: String,
}

/// The report: `{"constraints": [...], "summary": {...}}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// One entry per constraint, in order.
    pub constraints: Vec<ConstraintReport>,
    /// The summary.
    pub summary: Summary,
}

/// What a constraint's search looked like, for plots.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintDetail {
    /// The task in image space.
    pub task: ImageTask,
    /// The best trial.
    pub best: Trial,
    /// The search tree (start state first).
    pub tree: Vec<TreeNode>,
    /// The best node.
    pub best_node: Option<usize>,
}

/// A progress event.
#[derive(Debug, Clone, PartialEq)]
pub enum Progress<'a> {
    /// The four-corner map is fitted.
    Calibrated {
        /// The corners seen, pixels.
        image_corners: [[f64; 2]; 4],
    },
    /// A constraint's search begins.
    Begin {
        /// Its index.
        index: usize,
        /// Its name.
        name: &'a str,
        /// Constraints in all.
        of: usize,
    },
    /// The calibration no longer fitted and the robot calibrated again.
    Recalibrated {
        /// The constraint's index.
        index: usize,
        /// What was found.
        recalibration: &'a Recalibration,
    },
    /// A constraint is done.
    Done {
        /// Its index.
        index: usize,
        /// Its report.
        report: &'a ConstraintReport,
    },
}

/// Options of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// The learner.
    pub mode: Mode,
    /// Seed of the learner's random choices.
    pub seed: u64,
}

/// The result of a run.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The report.
    pub report: Report,
    /// The robot model, with every solved constraint remembered.
    pub model: RobotModel,
    /// Per constraint, what the search did.
    pub details: Vec<ConstraintDetail>,
}

/// Visits the four workspace corners and fits the four-corner map to where
/// the camera saw the marker (4 trials).
pub fn calibrate<R: TrialRobot + ?Sized>(
    robot: &mut R,
    workspace: &Workspace,
) -> Result<FourCornerMap, TransferError> {
    let mut image = [[0.0; 2]; 4];
    for (i, c) in workspace.corners.iter().enumerate() {
        image[i] = robot.visit(*c)?.ok_or_else(|| {
            TransferError::Calibration(format!(
                "the camera did not see the marker at workspace corner {i} ({:.3}, {:.3}) m; \
                 check the camera's pose and that nothing hides the corner",
                c[0], c[1]
            ))
        })?;
    }
    FourCornerMap::new(workspace.corners, image)
        .map_err(|e| TransferError::Calibration(format!("the corners seen give no map: {e}")))
}

/// The obstacle's circle in the image, through the four-corner map: the
/// centre mapped, the radius the mean distance of mapped rim points.
pub fn obstacle_circle(map: &FourCornerMap, center: [f64; 2], radius: f64) -> Option<ImageCircle> {
    let c = map.to_image(center)?;
    let rim = 16;
    let mut sum = 0.0;
    for k in 0..rim {
        let a = std::f64::consts::TAU * k as f64 / rim as f64;
        let p = map.to_image([center[0] + radius * a.cos(), center[1] + radius * a.sin()])?;
        sum += (p[0] - c[0]).hypot(p[1] - c[1]);
    }
    Some(ImageCircle {
        center: c,
        radius: sum / rim as f64,
    })
}

/// The region the marker must keep out of for `obstacle`: the obstacle
/// grown by `inflation_m` (the tool), placed by `map`.
pub fn keep_out(map: &FourCornerMap, obstacle: TableObstacle, inflation_m: f64) -> TableKeepOut {
    TableKeepOut {
        map: *map,
        center_m: obstacle.center,
        radius_m: obstacle.radius + inflation_m,
    }
}

/// The task in image space for `constraint`, its start and end placed by
/// the four-corner map.
pub fn image_task(
    scenario: &Scenario,
    constraint: &Constraint,
    map: &FourCornerMap,
    waypoints: usize,
) -> Result<ImageTask, TransferError> {
    image_task_at(scenario, constraint, map, waypoints, None)
}

/// [`image_task`] with the image start and end given (`targets`, pixels:
/// where the robot has seen its marker at rest there, see
/// [`RestViews::seen_at`]) instead of mapped.
fn image_task_at(
    scenario: &Scenario,
    constraint: &Constraint,
    map: &FourCornerMap,
    waypoints: usize,
    targets: Option<[[f64; 2]; 2]>,
) -> Result<ImageTask, TransferError> {
    let unmappable = |what: &str| {
        TransferError::Calibration(format!(
            "constraint {}: the {what} does not map into the image",
            constraint.name
        ))
    };
    let start = match targets {
        Some([s, _]) => s,
        None => map
            .to_image(constraint.start)
            .ok_or_else(|| unmappable("start"))?,
    };
    let end = match targets {
        Some([_, e]) => e,
        None => map
            .to_image(constraint.end)
            .ok_or_else(|| unmappable("end"))?,
    };
    let circle = |o: TableObstacle, grow: f64| {
        let k = keep_out(map, o, grow);
        obstacle_circle(map, k.center_m, k.radius_m)
            .map(|c| (c, k))
            .ok_or_else(|| unmappable("obstacle"))
    };
    let human = |obstacle: Option<ImageCircle>| {
        scenario.sources[constraint.source]
            .task(constraint.demo, start, end, obstacle, map, waypoints)
            .map_err(|source| TransferError::Human {
                constraint: constraint.name.clone(),
                source,
            })
    };
    let Some(o) = constraint.obstacle else {
        return human(None);
    };
    // The robot's marker is on the flange with the tool round it, so the
    // region its path must keep out of is the obstacle grown by the tool
    // (its configuration-space obstacle), tested exactly in the table. The
    // person is asked to go round the obstacle itself (a hand keeps its own
    // room); where the human model's path would bring the tool into the
    // obstacle, it is asked again for the obstacle grown by half the tool,
    // then by the whole tool, and the first path that keeps the tool clear
    // is taken (else the one that comes nearest to it).
    let grow = scenario.reward.obstacle_inflation_m;
    let (region, k) = circle(o, grow)?;
    let asked = |step: f64| -> Result<(f64, ImageTask), TransferError> {
        let mut task = human(Some(circle(o, step * grow)?.0))?;
        task.obstacle = Some(region);
        task.keep_out = Some(k);
        let seen: Vec<Option<[f64; 2]>> = task.human.iter().map(|&p| Some(p)).collect();
        Ok((
            reward::score(&task, &seen, &scenario.reward).clearance_px,
            task,
        ))
    };
    let mut best = asked(0.0)?;
    for step in [0.5, 1.0] {
        if best.0 >= 0.0 || grow == 0.0 {
            break;
        }
        let next = asked(step)?;
        if next.0 > best.0 {
            best = next;
        }
    }
    Ok(best.1)
}

/// Searches run again on refined targets per constraint, at most.
const MAX_REFINEMENTS: usize = 3;

/// The report of one constraint from its best trial.
#[allow(clippy::too_many_arguments)]
fn constraint_report(
    constraint: &Constraint,
    map: &FourCornerMap,
    best: &Trial,
    trials: usize,
    solved: bool,
    warm_start: bool,
    start: StartChoice,
    truth: Option<TruthReport>,
) -> ConstraintReport {
    let table: Vec<[f64; 2]> = best
        .image
        .iter()
        .flatten()
        .filter_map(|&p| map.to_table(p))
        .collect();
    let first = best
        .image
        .first()
        .copied()
        .flatten()
        .and_then(|p| map.to_table(p));
    let last = best
        .image
        .last()
        .copied()
        .flatten()
        .and_then(|p| map.to_table(p));
    let s = &best.score;
    ConstraintReport {
        name: constraint.name.clone(),
        start_m: constraint.start,
        end_m: constraint.end,
        obstacle: constraint.obstacle,
        trials,
        reward: s.reward,
        hausdorff_px: s.hausdorff_px,
        start_error_m: first.map_or(f64::INFINITY, |p| dist(p, constraint.start)),
        end_error_m: last.map_or(f64::INFINITY, |p| dist(p, constraint.end)),
        obstacle_clearance_m: constraint
            .obstacle
            .map(|o| reward::point_polyline_distance(o.center, &table) - o.radius),
        solved,
        warm_start,
        start_error_px: s.start_error_px,
        end_error_px: s.end_error_px,
        clearance_px: constraint.obstacle.map(|_| s.clearance_px),
        start,
        truth,
        recalibration: None,
        hidden_waypoints: s.predicted,
        refined_targets: None,
        human_clearance_px: None,
    }
}

/// Where the robot has seen its marker with the arm at rest: each executed
/// trial's first and last way point (the arm rests there after the approach
/// and at the trajectory's end), the commanded table point and the pixel.
/// Through them the robot learns where its targets really are in the image
/// where its four-corner map is off (a lens the homography cannot follow).
#[derive(Debug, Clone, Default)]
pub struct RestViews {
    views: Vec<([f64; 2], [f64; 2])>,
}

impl RestViews {
    /// Radius round a table point within which views count, metres.
    pub const RADIUS_M: f64 = 0.01;

    /// Adds the rest views of `trials`.
    pub fn add(&mut self, spec: &super::TrajectorySpec, trials: &[Trial]) {
        for t in trials.iter().filter(|t| t.refused.is_none()) {
            let points = spec.decode(&t.theta);
            for i in [0, points.len().saturating_sub(1)] {
                if let (Some(p), Some(Some(v))) = (points.get(i), t.image.get(i)) {
                    self.views.push((*p, *v));
                }
            }
        }
    }

    /// Where the camera shows the marker at rest at table point `p`: `map`'s
    /// point moved by the mean offset, from their mapped points, of the views
    /// within [`RestViews::RADIUS_M`] of `p` (`None` without one).
    pub fn seen_at(&self, map: &FourCornerMap, p: [f64; 2]) -> Option<[f64; 2]> {
        let at = map.to_image(p)?;
        let (mut sum, mut n) = ([0.0; 2], 0_usize);
        for (q, v) in &self.views {
            if (q[0] - p[0]).hypot(q[1] - p[1]) > Self::RADIUS_M {
                continue;
            }
            let Some(m) = map.to_image(*q) else { continue };
            sum = [sum[0] + v[0] - m[0], sum[1] + v[1] - m[1]];
            n += 1;
        }
        (n > 0).then(|| [at[0] + sum[0] / n as f64, at[1] + sum[1] / n as f64])
    }

    /// Forgets every view (after the camera moved).
    pub fn clear(&mut self) {
        self.views.clear();
    }
}

/// How a constraint's image start and end were refined from the robot's rest
/// views ([`RestViews`]): the map's targets were off by more than
/// [`RewardConfig::refine_targets_above_px`](super::RewardConfig::refine_targets_above_px).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TargetRefinement {
    /// Searches run again with refined targets.
    pub times: usize,
    /// How far the last refinement moved the start target, pixels.
    pub start_moved_px: f64,
    /// How far it moved the end target, pixels.
    pub end_moved_px: f64,
}

/// The success test of `constraint` for the learner: `config` with the
/// endpoint pixel tolerance tightened to what
/// [`RewardConfig::endpoint_tolerance_m`] spans in the image at the start and
/// the end, by the robot's own four-corner map (its smallest local scale).
pub fn local_reward(
    config: &RewardConfig,
    map: &FourCornerMap,
    constraint: &Constraint,
) -> RewardConfig {
    let mut out = *config;
    let scale = [constraint.start, constraint.end]
        .iter()
        .filter_map(|&p| smallest_scale(map, p))
        .fold(f64::INFINITY, f64::min);
    if scale.is_finite() && scale > 0.0 {
        out.endpoint_tolerance_px = config
            .endpoint_tolerance_px
            .min(config.endpoint_tolerance_m * scale);
    }
    out
}

/// The smallest local scale of `map` at table point `p`, pixels per metre
/// (the smallest singular value of its 2x2 derivative).
fn smallest_scale(map: &FourCornerMap, p: [f64; 2]) -> Option<f64> {
    let d = map_derivative(map, p)?;
    let j = nalgebra::Matrix2::new(d[0][0], d[0][1], d[1][0], d[1][1]);
    let s = j.singular_values();
    let min = s[0].min(s[1]);
    min.is_finite().then_some(min)
}

/// The robot's prediction, through its four-corner map, of the reward of
/// `theta` (no trial).
fn predicted_reward(
    spec: &super::TrajectorySpec,
    map: &FourCornerMap,
    task: &ImageTask,
    config: &RewardConfig,
    theta: &[f64],
) -> f64 {
    let image = map_image(spec, map, theta);
    let r = reward::score(task, &image, config).reward;
    if r.is_finite() { r } else { f64::NEG_INFINITY }
}

/// Endpoints within this of a remembered solution's (metres, each) make its
/// learnt Jacobian a model of this constraint's image region.
const NEAR_ENDPOINTS_M: f64 = 0.02;
/// Remembered neighbours offered as candidate starts.
const NEIGHBOUR_CANDIDATES: usize = 3;

/// Scores every candidate start before a trial is spent and picks the one of
/// best predicted reward (the four-corner map's prediction of eq. 10), so
/// that a warm start is never worse, by the robot's own estimate, than a
/// cold one. The paper's searches (`paper`, `tree-es`) and the baselines
/// start from the null trajectory (the paper's Θ0 of the first constraint),
/// the memory's guess or a neighbour; the default learner from its own
/// proposal, the memory's guess, a neighbour or a step from a nearby one.
/// Returns the start, the choice for the report, and the hint (the
/// remembered solution's local linear model) when the start came from a
/// nearby solution that kept one.
#[allow(clippy::too_many_arguments)]
pub fn choose_start(
    mode: Mode,
    engineered: &EngineeredConfig,
    spec: &super::TrajectorySpec,
    map: &FourCornerMap,
    task: &ImageTask,
    config: &RewardConfig,
    model: &RobotModel,
    constraint: &Constraint,
) -> (Vec<f64>, StartChoice, Option<Hint>) {
    let mut list: Vec<(String, Vec<f64>, Option<Hint>)> = Vec::new();
    match mode {
        Mode::Default => {
            if let Some(t) = map_proposal(engineered, spec, map, task) {
                list.push(("proposal".into(), t, None));
            }
        }
        _ => list.push(("null".into(), spec.null(), None)),
    }
    if let Some(t) = model.guess(constraint) {
        list.push(("memory".into(), t, None));
    }
    for (s, _) in model.neighbours(constraint, NEIGHBOUR_CANDIDATES) {
        let near = (s.start[0] - constraint.start[0]).hypot(s.start[1] - constraint.start[1])
            <= NEAR_ENDPOINTS_M
            && (s.end[0] - constraint.end[0]).hypot(s.end[1] - constraint.end[1])
                <= NEAR_ENDPOINTS_M;
        let hint = if near && mode == Mode::Default {
            RobotModel::hint_of(s)
        } else {
            None
        };
        if let Some(t) = model.place(s, constraint) {
            list.push((format!("neighbour {}", s.name), t, hint.clone()));
        }
        if let Some(h) = hint
            && let Some(t) = hint_proposal(engineered, task, &h)
        {
            list.push((format!("step from {}", s.name), t, Some(h)));
        }
    }
    if list.is_empty() {
        list.push(("null".into(), spec.null(), None));
    }
    let scored: Vec<(String, Vec<f64>, Option<Hint>, f64)> = list
        .into_iter()
        .map(|(n, t, h)| {
            let r = predicted_reward(spec, map, task, config, &t);
            (n, t, h, r)
        })
        .collect();
    let mut best = 0;
    for (i, c) in scored.iter().enumerate() {
        if c.3 > scored[best].3 {
            best = i;
        }
    }
    let candidates: Vec<StartCandidate> = scored
        .iter()
        .map(|c| StartCandidate {
            source: c.0.clone(),
            predicted_reward: c.3,
        })
        .collect();
    let why = if scored.len() == 1 {
        "the only candidate".to_owned()
    } else {
        let second = scored
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != best)
            .map(|(_, c)| c.3)
            .fold(f64::NEG_INFINITY, f64::max);
        format!(
            "best predicted reward through the four-corner map ({:.2}; next best {:.2})",
            scored[best].3, second
        )
    };
    let (used, theta, hint, _) = scored
        .into_iter()
        .nth(best)
        .unwrap_or_else(|| ("null".into(), spec.null(), None, f64::NEG_INFINITY));
    (
        theta,
        StartChoice {
            used,
            why,
            candidates,
        },
        hint,
    )
}

/// The truth of `best`, where the robot knows it.
fn truth_report<R: TrialRobot + ?Sized>(
    robot: &R,
    constraint: &Constraint,
    task: &ImageTask,
    best: &Trial,
    config: &RewardConfig,
) -> Option<TruthReport> {
    let truth = best.truth.as_ref()?;
    let (first, last) = (truth.path_m.first()?, truth.path_m.last()?);
    let human_m: Option<Vec<[f64; 2]>> = task
        .human
        .iter()
        .map(|&p| robot.true_table_point(p))
        .collect();
    let seen_px: Vec<[f64; 2]> = truth.waypoints_px.iter().flatten().copied().collect();
    let hausdorff_px = if seen_px.len() == truth.waypoints_px.len() {
        reward::hausdorff(&task.human, &seen_px)
    } else {
        f64::INFINITY
    };
    let start_error_m = dist(*first, constraint.start);
    let end_error_m = dist(*last, constraint.end);
    let clearance_m = match constraint.obstacle {
        Some(_) => Some(truth.clearance_m.unwrap_or(f64::INFINITY)),
        None => truth.clearance_m,
    };
    let solved = start_error_m <= config.truth_endpoint_tolerance_m
        && end_error_m <= config.truth_endpoint_tolerance_m
        && clearance_m.is_none_or(|c| c >= 0.0)
        && hausdorff_px <= config.hausdorff_tolerance_px;
    Some(TruthReport {
        start_error_m,
        end_error_m,
        clearance_m,
        path_clearance_m: truth.path_clearance_m,
        hausdorff_m: human_m.map(|h| reward::hausdorff(&truth.path_m, &h)),
        hausdorff_px,
        solved,
    })
}

/// Runs continual learning over `scenario` on `robot`.
///
/// `model`: a robot model to continue from (its map is reused and no
/// calibration moves are made), or `None` to start from nothing.
/// `workspace`: the robot's workspace (the corners it calibrates on).
pub fn run<R: TrialRobot + ?Sized>(
    robot: &mut R,
    scenario: &Scenario,
    workspace: &Workspace,
    options: &RunOptions,
    model: Option<RobotModel>,
    progress: &mut dyn FnMut(Progress<'_>),
) -> Result<Outcome, TransferError> {
    scenario.check_workspace(workspace)?;
    let spec = *robot.spec();
    let trials_before = robot.trials();
    let (mut model, calibration_trials) = match model {
        Some(m) => {
            if m.spec != spec {
                return Err(TransferError::Model(format!(
                    "it was trained with {:?}, this robot uses {:?}",
                    m.spec, spec
                )));
            }
            (m, 0)
        }
        None => {
            let map = calibrate(robot, workspace)?;
            progress(Progress::Calibrated {
                image_corners: *map.image_corners(),
            });
            (
                RobotModel::new(options.mode.name(), spec, map, scenario.reward),
                4,
            )
        }
    };
    let mut learner = AnyLearner::new(options.mode, scenario);
    let mut rest = RestViews::default();
    let mut map_misfit_px = 0.0_f64;
    let mut rng = ChaCha8Rng::seed_from_u64(options.seed);
    let mut reports = Vec::with_capacity(scenario.constraints.len());
    let mut details = Vec::with_capacity(scenario.constraints.len());
    for (index, constraint) in scenario.constraints.iter().enumerate() {
        progress(Progress::Begin {
            index,
            name: &constraint.name,
            of: scenario.constraints.len(),
        });
        // The arm goes to the new start before the new obstacle is placed:
        // where the last constraint left it may be where this one's
        // obstacle stands.
        robot.set_obstacles(&[])?;
        robot.transit(constraint.start)?;
        robot.set_obstacles(constraint.obstacle.as_slice())?;
        let c = constraint.vector();
        let mut spent = 0_usize;
        let mut recalibration: Option<Recalibration> = None;
        let mut targets: Option<[[f64; 2]; 2]> = None;
        let mut refined: Option<TargetRefinement> = None;
        let mut previous: Option<(Vec<f64>, StartChoice, bool)> = None;
        let (task, config, choice, warm_start, result) = loop {
            let map = model.map;
            let task = image_task_at(scenario, constraint, &map, spec.waypoints, targets)?;
            let config = local_reward(&scenario.reward, &map, constraint);
            let (start, choice, hint) = match previous.take() {
                // Refined targets: on from the best of the search before.
                Some((theta, choice, _)) => (theta, choice, None),
                None => choose_start(
                    options.mode,
                    &scenario.engineered,
                    &spec,
                    &map,
                    &task,
                    &config,
                    &model,
                    constraint,
                ),
            };
            let warm_start = !matches!(choice.used.as_str(), "null" | "proposal");
            learner.prepare(&Context {
                constraint: c.clone(),
                map,
                hint,
            });
            let budget = scenario.max_trials.saturating_sub(spent).max(1);
            // Once a recalibration has shown the map's own error (the
            // corners unmoved), only a residual well beyond it means a moved
            // camera.
            let threshold = scenario
                .reward
                .recalibrate_above_px
                .max(2.0 * map_misfit_px);
            let mut eval = Evaluator::new(&mut *robot, &task, config, budget).with_map(map);
            if recalibration.is_none() {
                eval.watch_calibration(map, threshold);
            }
            let result = search::solve(&mut learner, &mut eval, &start, &mut rng)?;
            let residual = eval
                .suspect()
                .or_else(|| search::rest_residual(&spec, &map, &eval.history));
            rest.add(&spec, &eval.history);
            let used = eval.used();
            let Some(result) = result else {
                return Err(TransferError::Robot(RobotError::Other(format!(
                    "constraint {}: no trial could be made (max_trials = {})",
                    constraint.name, scenario.max_trials
                ))));
            };
            // The map no longer fits what the camera shows where the arm is
            // at rest: recalibrate once and search again with the new map.
            if recalibration.is_none()
                && residual.is_some_and(|r| r > threshold)
                && spent + used + 4 < scenario.max_trials
            {
                let old = model.map;
                let new = calibrate(robot, workspace)?;
                let moved = old
                    .image_corners()
                    .iter()
                    .zip(new.image_corners())
                    .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
                    .fold(0.0, f64::max);
                let event = Recalibration {
                    residual_px: residual.unwrap_or(f64::NAN),
                    corners_moved_px: moved,
                    after_trials: spent + used,
                };
                progress(Progress::Recalibrated {
                    index,
                    recalibration: &event,
                });
                recalibration = Some(event);
                if moved > scenario.reward.recalibrate_above_px / 2.0 {
                    // The camera moved: search again with the new map, this
                    // search's trials and the 4 visits counted.
                    spent += used + 4;
                    model.recalibrated(new);
                    rest.clear();
                    targets = None;
                    continue;
                }
                // The corners are where they were: the map's own error, not
                // a moved camera; keep this search's result (its trials are
                // in it), count the 4 visits, and refine the targets below.
                map_misfit_px = map_misfit_px.max(residual.unwrap_or(0.0));
                spent += 4;
                if !result.solved && spent + used < scenario.max_trials {
                    // The search was stopped to recalibrate: on from its best.
                    spent += used;
                    previous = Some((result.best.theta.clone(), choice, warm_start));
                    continue;
                }
            }
            // Where the robot has seen its marker at rest at the start and
            // the end differs from where the map puts them: search on
            // towards what the camera really shows there.
            let seen = [constraint.start, constraint.end].map(|p| rest.seen_at(&map, p));
            if let ([Some(s), Some(e)], true) = (seen, result.solved) {
                let moved = [dist(s, task.start), dist(e, task.end)];
                let times = refined.map_or(0, |r| r.times);
                if moved[0].max(moved[1]) > scenario.reward.refine_targets_above_px
                    && times < MAX_REFINEMENTS
                    && spent + used < scenario.max_trials
                {
                    refined = Some(TargetRefinement {
                        times: times + 1,
                        start_moved_px: moved[0],
                        end_moved_px: moved[1],
                    });
                    targets = Some([s, e]);
                    spent += used;
                    previous = Some((result.best.theta.clone(), choice, warm_start));
                    continue;
                }
            }
            break (task, config, choice, warm_start, result);
        };
        let map = model.map;
        let extra = if index == 0 { calibration_trials } else { 0 };
        let truth = truth_report(&*robot, constraint, &task, &result.best, &config);
        let mut report = constraint_report(
            constraint,
            &map,
            &result.best,
            result.trials + extra + spent,
            result.solved,
            warm_start,
            choice,
            truth,
        );
        report.recalibration = recalibration;
        report.refined_targets = refined;
        report.human_clearance_px = task.obstacle.map(|_| {
            let human: Vec<Option<[f64; 2]>> = task.human.iter().map(|&p| Some(p)).collect();
            reward::score(&task, &human, &config).clearance_px
        });
        if result.solved {
            let jacobian = match &learner {
                AnyLearner::Default(l) => l.last_jacobian(),
                _ => None,
            };
            model
                .remember(Solution {
                    name: constraint.name.clone(),
                    constraint: c,
                    start: constraint.start,
                    end: constraint.end,
                    theta: result.best.theta.clone(),
                    image: result
                        .best
                        .image
                        .iter()
                        .map(|p| p.unwrap_or([f64::NAN; 2]))
                        .collect(),
                    human: task.human.clone(),
                    jacobian,
                })
                .map_err(TransferError::Model)?;
        }
        progress(Progress::Done {
            index,
            report: &report,
        });
        reports.push(report);
        details.push(ConstraintDetail {
            task,
            best: result.best,
            tree: result.tree,
            best_node: result.best_node,
        });
    }
    robot.set_obstacles(&[])?;
    let mut summary = summarise(
        &reports,
        options,
        calibration_trials,
        robot.trials() - trials_before,
        model.units(),
    );
    summary.observation = robot.observation().to_owned();
    Ok(Outcome {
        report: Report {
            constraints: reports,
            summary,
        },
        model,
        details,
    })
}

fn summarise(
    reports: &[ConstraintReport],
    options: &RunOptions,
    calibration_trials: usize,
    total_trials: u64,
    robot_units: usize,
) -> Summary {
    let first_trials = reports.first().map_or(0, |r| r.trials);
    let later: Vec<f64> = reports.iter().skip(1).map(|r| r.trials as f64).collect();
    let later_trials_mean =
        (!later.is_empty()).then(|| later.iter().sum::<f64>() / later.len() as f64);
    let solved = reports.iter().filter(|r| r.solved).count();
    let truths: Vec<bool> = reports
        .iter()
        .filter_map(|r| r.truth.map(|t| t.solved))
        .collect();
    let truth_solved_fraction = (!reports.is_empty() && !truths.is_empty())
        .then(|| truths.iter().filter(|&&t| t).count() as f64 / reports.len() as f64);
    Summary {
        mode: options.mode.name().to_owned(),
        seed: options.seed,
        first_trials,
        later_trials_mean,
        speedup: later_trials_mean
            .filter(|&m| m > 0.0)
            .map(|m| first_trials as f64 / m),
        solved_fraction: if reports.is_empty() {
            0.0
        } else {
            solved as f64 / reports.len() as f64
        },
        calibration_trials,
        total_trials,
        robot_units,
        truth_solved_fraction,
        observation: String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transfer::OfflineRobot;
    use crate::transfer::human_task::{ImageFitOptions, synthetic_image_model};
    use crate::transfer::scenario::obstacle_series;
    use mimic_human::synth::table::TableObstacleOptions;

    fn scenario(count: usize) -> Scenario {
        let camera = mimic_sim::Camera::new(&mimic_sim::CameraConfig::default()).expect("camera");
        let plane_z = mimic_sim::EePlane::DEFAULT.z() + mimic_sim::Marker::default().offset;
        let model = synthetic_image_model(
            &camera,
            plane_z,
            &TableObstacleOptions::default(),
            &ImageFitOptions::default(),
        )
        .expect("model");
        Scenario::with_model(model, obstacle_series(count))
    }

    fn run_series(scenario: &Scenario, mode: Mode, seed: u64) -> Outcome {
        let mut robot = OfflineRobot::with_defaults(None).expect("robot");
        let ws = robot.scene_config().workspace;
        run(
            &mut robot,
            scenario,
            &ws,
            &RunOptions { mode, seed },
            None,
            &mut |_| {},
        )
        .expect("run")
    }

    #[test]
    fn the_default_learner_solves_the_obstacle_series_in_a_handful_of_trials() {
        let scenario = scenario(8);
        for seed in 0..3 {
            let out = run_series(&scenario, Mode::Default, seed);
            let s = &out.report.summary;
            assert_eq!(s.solved_fraction, 1.0, "{:?}", out.report);
            assert!(s.first_trials <= 25, "{s:?}");
            assert!(s.later_trials_mean.expect("later") < 2.0, "{s:?}");
            assert_eq!(s.calibration_trials, 4);
            assert_eq!(
                s.total_trials as usize,
                out.report
                    .constraints
                    .iter()
                    .map(|c| c.trials)
                    .sum::<usize>()
            );
            for c in &out.report.constraints {
                assert!(
                    c.hausdorff_px <= 8.0 && c.obstacle_clearance_m.expect("obstacle") > 0.0,
                    "{c:?}"
                );
                assert!(c.start_error_m < 0.01 && c.end_error_m < 0.01, "{c:?}");
            }
            assert_eq!(out.model.solutions.len(), 8);
            assert!(out.model.solutions.iter().all(|s| s.jacobian.is_some()));
        }
    }

    #[test]
    fn every_later_constraint_starts_from_the_memory_and_cmaes_solves_the_series() {
        let scenario = scenario(4);
        let out = run_series(&scenario, Mode::Cmaes, 1);
        assert_eq!(
            out.report.summary.solved_fraction, 1.0,
            "{:?}",
            out.report.summary
        );
        let warm: Vec<bool> = out
            .report
            .constraints
            .iter()
            .map(|c| c.warm_start)
            .collect();
        assert_eq!(warm, [false, true, true, true]);
        assert_eq!(out.model.units(), 4);
    }

    /// A human model of spread endpoints (300 SYNTHETIC demos), fitted once.
    fn spread_model() -> &'static mimic_human::model::HumanModel {
        static MODEL: std::sync::OnceLock<mimic_human::model::HumanModel> =
            std::sync::OnceLock::new();
        MODEL.get_or_init(|| {
            let camera =
                mimic_sim::Camera::new(&mimic_sim::CameraConfig::default()).expect("camera");
            let plane_z = mimic_sim::EePlane::DEFAULT.z() + mimic_sim::Marker::default().offset;
            let table = TableObstacleOptions {
                count: 300,
                ..crate::transfer::human_task::spread_table_options()
            };
            synthetic_image_model(&camera, plane_z, &table, &ImageFitOptions::default())
                .expect("model")
        })
    }

    /// `count` constraints drawn from tuning `seed`.
    fn spread_scenario(seed: u64, count: usize) -> Scenario {
        let ws = mimic_sim::SceneConfig::default().workspace;
        let constraints = crate::transfer::scenes::draw_scene_set(
            seed,
            &ws,
            &crate::transfer::scenes::SceneSetOptions {
                constraints: count,
                ..Default::default()
            },
        )
        .expect("scenes");
        Scenario::with_model(spread_model().clone(), constraints)
    }

    /// The default learner on `scenario` in a cell with `conditions` and
    /// `camera`.
    fn run_in_cell(
        scenario: &Scenario,
        camera: &mimic_sim::CameraConfig,
        conditions: crate::transfer::offline::CellConditions,
    ) -> Outcome {
        let scene = mimic_sim::SceneConfig::default();
        let spec = crate::transfer::TrajectorySpec::new(scene.workspace.centre());
        let mut robot = OfflineRobot::with_conditions(
            spec,
            &mimic_sim::SimConfig::default(),
            &scene,
            camera,
            conditions,
        )
        .expect("robot");
        run(
            &mut robot,
            scenario,
            &scene.workspace,
            &RunOptions {
                mode: Mode::Default,
                seed: 1,
            },
            None,
            &mut |_| {},
        )
        .expect("run")
    }

    #[test]
    fn rest_views_give_the_offset_the_camera_shows_near_a_point_only() {
        let camera = mimic_sim::Camera::new(&mimic_sim::CameraConfig::default()).expect("camera");
        let ws = mimic_sim::SceneConfig::default().workspace;
        let z = mimic_sim::EePlane::DEFAULT.z() + mimic_sim::Marker::default().offset;
        let px = |p: [f64; 2]| camera.project([p[0], p[1], z]).expect("in view");
        let map = FourCornerMap::new(ws.corners, ws.corners.map(px)).expect("map");
        let spec = crate::transfer::TrajectorySpec::new(ws.centre());
        let (a, b) = ([0.55, -0.1], [0.7, 0.2]);
        let theta = spec.encode(
            &(0..spec.waypoints)
                .map(|i| {
                    let t = i as f64 / (spec.waypoints - 1) as f64;
                    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
                })
                .collect::<Vec<_>>(),
        );
        let points = spec.decode(&theta);
        let shift = [3.0, -2.0];
        let image: Vec<Option<[f64; 2]>> = points
            .iter()
            .map(|&p| map.to_image(p).map(|v| [v[0] + shift[0], v[1] + shift[1]]))
            .collect();
        let trial = Trial {
            theta,
            image,
            refused: None,
            score: reward::Score::refused(&RewardConfig::default(), spec.waypoints),
            truth: None,
        };
        let mut rest = RestViews::default();
        assert_eq!(rest.seen_at(&map, points[0]), None);
        rest.add(&spec, &[trial]);
        for p in [points[0], *points.last().expect("points")] {
            let seen = rest.seen_at(&map, p).expect("a view there");
            let at = map.to_image(p).expect("maps");
            assert!(dist(seen, [at[0] + shift[0], at[1] + shift[1]]) < 1e-9);
        }
        // Between the ends, 0.1 m from either: no view.
        assert_eq!(rest.seen_at(&map, [0.625, 0.05]), None);
        rest.clear();
        assert_eq!(rest.seen_at(&map, points[0]), None);
    }

    /// A camera bumped right after the calibration: the robot notices within
    /// a few trials (not after a whole budget), calibrates again, and the
    /// arm's true path passes.
    #[test]
    fn a_camera_bumped_after_calibration_is_noticed_early_and_recalibrated() {
        let conditions = crate::transfer::offline::CellConditions {
            camera_nudge: Some(crate::transfer::offline::CameraNudge::bump(4)),
            ..Default::default()
        };
        let out = run_in_cell(
            &spread_scenario(5, 3),
            &mimic_sim::CameraConfig::default(),
            conditions,
        );
        let first = &out.report.constraints[0];
        let r = first.recalibration.expect("noticed");
        assert!(r.corners_moved_px > 3.0, "{r:?}");
        assert!(r.after_trials <= 6, "{r:?}");
        assert!(first.trials <= 20, "{first:?}");
        for c in &out.report.constraints {
            assert!(c.solved && c.truth.expect("truth").solved, "{c:?}");
        }
    }

    /// A lens the four-corner homography cannot follow: the robot moves its
    /// start and end targets to where it has seen its marker at rest there,
    /// and the true endpoints land within the truth test's 5 mm.
    #[test]
    fn a_strong_lens_is_met_by_targets_refined_from_the_robots_rest_views() {
        let camera = mimic_sim::CameraConfig::default().with_strong_distortion();
        let out = run_in_cell(&spread_scenario(6, 3), &camera, Default::default());
        assert!(
            out.report
                .constraints
                .iter()
                .any(|c| c.refined_targets.is_some()),
            "{:?}",
            out.report
        );
        for c in &out.report.constraints {
            let t = c.truth.expect("truth");
            assert!(c.solved, "{c:?}");
            assert!(t.start_error_m <= 0.005 && t.end_error_m <= 0.005, "{c:?}");
        }
    }

    /// Obstacles tall enough to hide the marker for part of a path: the
    /// hidden way points are predicted from the commanded ones, and the
    /// truth (the flange's path, projected without occlusion) passes.
    #[test]
    fn way_points_hidden_behind_a_tall_obstacle_are_predicted_and_the_truth_passes() {
        let conditions = crate::transfer::offline::CellConditions {
            obstacle_height_m: 0.5,
            ..Default::default()
        };
        let out = run_in_cell(
            &spread_scenario(2, 4),
            &mimic_sim::CameraConfig::default(),
            conditions,
        );
        let mut hidden = 0;
        for c in &out.report.constraints {
            assert!(c.solved && c.truth.expect("truth").solved, "{c:?}");
            hidden += c.hidden_waypoints;
        }
        assert!(hidden > 0, "no way point was hidden: {:?}", out.report);
    }

    /// Seeded scenes with spread endpoints (tuning seeds): the default
    /// learner passes the truth test on each constraint: the simulator's
    /// tool never touches the obstacle in 3-D, the approach moves included.
    #[test]
    fn the_default_learner_keeps_the_tool_clear_of_obstacles_it_was_never_shown() {
        for seed in [3, 8] {
            let out = run_series(&spread_scenario(seed, 4), Mode::Default, seed);
            for c in &out.report.constraints {
                let t = c.truth.expect("the simulator knows the truth");
                assert!(t.clearance_m.expect("an obstacle") >= 0.0, "{c:?}");
                assert!(t.solved, "{c:?}");
                assert!(
                    t.path_clearance_m.expect("an obstacle") >= t.clearance_m.expect("obstacle")
                );
            }
        }
    }

    #[test]
    fn a_run_is_deterministic_for_a_seed() {
        let scenario = scenario(3);
        let a = run_series(&scenario, Mode::Cmaes, 7);
        let b = run_series(&scenario, Mode::Cmaes, 7);
        assert_eq!(a.report, b.report);
    }
}
