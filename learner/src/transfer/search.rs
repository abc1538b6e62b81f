//! What every learner shares: trials scored against one task, the record of
//! them, and the interface a learner implements so that the paper's tree
//! Q-learning, the default learner and the baselines run through the same
//! robots, rewards, budgets and benchmark.

use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::perception::FourCornerMap;

use super::reward::{self, ImageTask, RewardConfig, Score};
use super::robot::{RobotError, TrialOutcome, TrialRobot, Truth};

/// One tried trajectory and how it scored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// The parameter vector.
    pub theta: Vec<f64>,
    /// What the camera saw at each way point (empty when refused).
    pub image: Vec<Option<[f64; 2]>>,
    /// Why the robot refused it, if it did.
    pub refused: Option<String>,
    /// Its score.
    pub score: Score,
    /// What really happened, where the robot knows it ([`TrialRobot::truth`]);
    /// taken only for a trial that became the best so far. Never used by a
    /// learner.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<Truth>,
}

/// Runs trials on a robot for one task, scores them and keeps the best.
#[derive(Debug)]
pub struct Evaluator<'a, R: TrialRobot + ?Sized> {
    robot: &'a mut R,
    task: &'a ImageTask,
    config: RewardConfig,
    budget: usize,
    used: usize,
    best: Option<Trial>,
    first_solved: Option<usize>,
    /// The robot's map, to predict hidden way points ([`Evaluator::with_map`]).
    map: Option<FourCornerMap>,
    /// The map and threshold of [`Evaluator::watch_calibration`].
    watch: Option<(FourCornerMap, f64)>,
    /// The rest residual that ended the search early, pixels.
    suspect: Option<f64>,
    /// Trials the robot executed (not refused).
    executed: usize,
    /// Every trial, in order (kept for plots and tests).
    pub history: Vec<Trial>,
}

/// The budget ran out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutOfBudget;

/// Why a search step ended.
#[derive(Debug)]
pub enum SearchStop {
    /// The budget is used up.
    Budget,
    /// The robot cannot go on.
    Robot(RobotError),
}

impl From<RobotError> for SearchStop {
    fn from(e: RobotError) -> Self {
        SearchStop::Robot(e)
    }
}

impl<'a, R: TrialRobot + ?Sized> Evaluator<'a, R> {
    /// An evaluator of at most `budget` trials.
    pub fn new(robot: &'a mut R, task: &'a ImageTask, config: RewardConfig, budget: usize) -> Self {
        Self {
            robot,
            task,
            config,
            budget,
            used: 0,
            best: None,
            first_solved: None,
            map: None,
            watch: None,
            suspect: None,
            executed: 0,
            history: Vec::new(),
        }
    }

    /// Way points the camera does not see (hidden behind an obstacle) are
    /// predicted through `map` ([`reward::predict_hidden`]) before scoring.
    pub fn with_map(mut self, map: FourCornerMap) -> Self {
        self.map = Some(map);
        self
    }

    /// Ends the search early, as if its budget were used up, when the camera
    /// no longer agrees with `map` where the arm rests: after 3, 6, 12, 24,
    /// ... executed trials without a solution, the median [`rest_residual`]
    /// is compared with `threshold_px` ([`Evaluator::suspect`] then says
    /// so). A moved camera is so noticed within a few trials instead of
    /// after a whole budget spent on targets that are no longer where the
    /// map puts them.
    pub fn watch_calibration(&mut self, map: FourCornerMap, threshold_px: f64) {
        self.watch = Some((map, threshold_px));
    }

    /// The rest residual, pixels, that ended the search early (see
    /// [`Evaluator::watch_calibration`]).
    pub fn suspect(&self) -> Option<f64> {
        self.suspect
    }

    /// The task.
    pub fn task(&self) -> &ImageTask {
        self.task
    }

    /// The reward configuration.
    pub fn config(&self) -> &RewardConfig {
        &self.config
    }

    /// The robot's trajectory specification.
    pub fn spec(&self) -> super::TrajectorySpec {
        *self.robot.spec()
    }

    /// Trials used so far.
    pub fn used(&self) -> usize {
        self.used
    }

    /// Trials left.
    pub fn remaining(&self) -> usize {
        self.budget - self.used
    }

    /// The best trial so far.
    pub fn best(&self) -> Option<&Trial> {
        self.best.as_ref()
    }

    /// Whether a trial has passed the success test.
    pub fn solved(&self) -> bool {
        self.first_solved.is_some()
    }

    /// Trials used when the task was first solved.
    pub fn solved_after(&self) -> Option<usize> {
        self.first_solved
    }

    /// Tries `theta`, scores it, records it. Errors when the budget is used up
    /// or the robot fails.
    pub fn try_theta(&mut self, theta: &[f64]) -> Result<&Trial, SearchStop> {
        if self.used >= self.budget || self.suspect.is_some() {
            return Err(SearchStop::Budget);
        }
        self.used += 1;
        let n = self.task.human.len();
        let trial = match self.robot.try_trajectory(theta)? {
            TrialOutcome::Executed(obs) => {
                let commanded = self.robot.spec().decode(theta);
                let (seen, predicted) = match &self.map {
                    Some(map) if obs.image.iter().any(Option::is_none) => {
                        reward::predict_hidden(&obs.image, &commanded, map)
                    }
                    _ => (obs.image.clone(), 0),
                };
                let mut score = reward::score_commanded(self.task, &seen, &commanded, &self.config);
                if predicted > 0 {
                    score.predicted = predicted;
                    score.solved &=
                        predicted as f64 <= self.config.max_predicted_fraction * n as f64;
                }
                Trial {
                    theta: theta.to_vec(),
                    image: obs.image,
                    refused: None,
                    score,
                    truth: None,
                }
            }
            TrialOutcome::Refused { reason, .. } => Trial {
                theta: theta.to_vec(),
                image: Vec::new(),
                refused: Some(reason),
                score: Score::refused(&self.config, n),
                truth: None,
            },
        };
        if trial.score.solved && self.first_solved.is_none() {
            self.first_solved = Some(self.used);
        }
        let better = match &self.best {
            None => true,
            // A solved trial beats an unsolved one; then the reward decides.
            Some(b) => (trial.score.solved, trial.score.reward) > (b.score.solved, b.score.reward),
        };
        let mut trial = trial;
        if better {
            if trial.refused.is_none() {
                trial.truth = self.robot.truth();
            }
            self.best = Some(trial.clone());
        }
        self.executed += usize::from(trial.refused.is_none());
        self.history.push(trial);
        if let Some((map, threshold)) = &self.watch
            && self.first_solved.is_none()
        {
            let executed = self.executed;
            let due =
                executed >= 3 && executed.is_multiple_of(3) && (executed / 3).is_power_of_two();
            if due
                && let Some(r) = rest_residual(self.robot.spec(), map, &self.history)
                && r > *threshold
            {
                self.suspect = Some(r);
            }
        }
        Ok(&self.history[self.history.len() - 1])
    }
}

/// The median, over `trials`, of the distance between where the camera saw
/// the marker at the first way point (the arm at rest there after the
/// approach) and where `map` puts the commanded point: how well the robot's
/// calibration still fits (`None` without such a trial).
pub fn rest_residual(
    spec: &super::TrajectorySpec,
    map: &FourCornerMap,
    trials: &[Trial],
) -> Option<f64> {
    let mut d: Vec<f64> = trials
        .iter()
        .filter(|t| t.refused.is_none())
        .filter_map(|t| {
            let seen = t.image.first().copied().flatten()?;
            let at = map.to_image(*spec.decode(&t.theta).first()?)?;
            Some((seen[0] - at[0]).hypot(seen[1] - at[1]))
        })
        .collect();
    if d.is_empty() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

/// A node of a search tree, for the Fig. 22 plot: a tried state and the state
/// it was reached from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TreeNode {
    /// The parameter vector.
    pub theta: Vec<f64>,
    /// Index of the parent node (`None` for the start state).
    pub parent: Option<usize>,
    /// Its reward.
    pub reward: f64,
    /// The Q-value of the edge into it (0 for the root).
    pub q: f64,
}

/// What a learner hands back for one constraint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveResult {
    /// The best trial (a solved one if any).
    pub best: Trial,
    /// Trials used until the first solved trial, or all used when unsolved.
    pub trials: usize,
    /// Whether a trial passed the success test.
    pub solved: bool,
    /// The search tree, if the learner keeps one (start state first).
    pub tree: Vec<TreeNode>,
    /// Index of the best node in `tree`.
    pub best_node: Option<usize>,
}

/// What a learner may know about the constraint before it searches.
#[derive(Debug, Clone, PartialEq)]
pub struct Context {
    /// The constraint vector in robot space (see
    /// [`Constraint::vector`](super::scenario::Constraint::vector)).
    pub constraint: Vec<f64>,
    /// The robot's own four-corner map, from its calibration moves.
    pub map: FourCornerMap,
    /// The remembered solution the start guess came from, with its image path
    /// and image Jacobian, when the robot memory had one.
    pub hint: Option<Hint>,
}

/// A remembered solution's local linear model of the image path:
/// `v(θ) ≈ image + jacobian · (θ - theta)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hint {
    /// The remembered parameter vector.
    pub theta: Vec<f64>,
    /// Its observed image path, `N` points, pixels.
    pub image: Vec<[f64; 2]>,
    /// `∂v/∂θ`, `2N x 2m`, row-major (row `2i` is u of way point `i`, `2i + 1` its v).
    pub jacobian: Vec<f64>,
}

/// A learner: searches for a trajectory that solves the evaluator's task,
/// starting from `start` (the null trajectory or the robot memory's guess),
/// stopping at the first solved trial or when the budget is used.
pub trait Learner {
    /// Short name, for reports ("paper", "default", "cmaes", "random").
    fn name(&self) -> &'static str;

    /// Called once before each constraint's search. The default ignores it.
    fn prepare(&mut self, context: &Context) {
        let _ = context;
    }

    /// Runs the search. Returns the tree it built (may be empty).
    /// `Err` only when the robot fails; a used-up budget is a normal end.
    fn search<R: TrialRobot + ?Sized>(
        &mut self,
        eval: &mut Evaluator<'_, R>,
        start: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<TreeNode>, RobotError>;
}

/// Runs `learner` on `eval` from `start` and packages the result.
pub fn solve<L: Learner + ?Sized, R: TrialRobot + ?Sized>(
    learner: &mut L,
    eval: &mut Evaluator<'_, R>,
    start: &[f64],
    rng: &mut ChaCha8Rng,
) -> Result<Option<SolveResult>, RobotError> {
    let tree = learner.search(eval, start, rng)?;
    let Some(best) = eval.best().cloned() else {
        return Ok(None);
    };
    let best_node = tree
        .iter()
        .enumerate()
        .filter(|(_, n)| n.theta == best.theta)
        .map(|(i, _)| i)
        .next();
    Ok(Some(SolveResult {
        solved: eval.solved(),
        trials: eval.solved_after().unwrap_or(eval.used()),
        best,
        tree,
        best_node,
    }))
}

/// Maps a search error to the robot error, if any (a used-up budget is fine).
pub fn robot_error(stop: SearchStop) -> Result<(), RobotError> {
    match stop {
        SearchStop::Budget => Ok(()),
        SearchStop::Robot(e) => Err(e),
    }
}
