//! The baselines the learners are compared against, over the same parameter
//! vectors, reward, success test and trial budget:
//!
//! - [`CmaEs`] ("cmaes"): CMA-ES (the `cmaes` crate) minimising the negated
//!   reward, started at the start state, restarted around the best trial when
//!   it converges before the budget is used.
//! - [`RandomSearch`] ("random"): pure random sampling around the start state,
//!   the floor any learner should beat.
//!
//! Both try the start state itself first (trial 1), so their best is never
//! worse than the start, and both stop at the first solved trial or when the
//! budget is used. Every evaluation is a trial through
//! [`Evaluator::try_theta`].
//!
//! The tree both return is flat: node 0 is the start state (`parent: None`),
//! every later trial is a node whose parent is the start (`Some(0)`), in the
//! order tried, with its reward and `q = 0`. Neither keeps a search tree; the
//! flat list lets the Fig. 22 plot and [`solve`](super::search::solve) treat
//! them like the tree learners.

use cmaes::{CMAESOptions, DVector};
use rand::{Rng, RngCore};
use rand_chacha::ChaCha8Rng;

use super::robot::{RobotError, TrialRobot};
use super::search::{Evaluator, Learner, SearchStop, TreeNode};

/// Default initial step size of both baselines, metres in coefficient units
/// (a coefficient change of `δ` moves the path by about `0.32 δ`).
pub const DEFAULT_SIGMA: f64 = 0.03;

/// CMA-ES over the parameter vector, maximising the reward.
#[derive(Debug, Clone, PartialEq)]
pub struct CmaEs {
    /// Initial step size `σ0`, metres in coefficient units. Default
    /// [`DEFAULT_SIGMA`].
    pub sigma: f64,
    /// Population size `λ`; `None` is the library's default,
    /// `4 + floor(3 ln n)` (10 for `n = 10`). At least 2.
    pub population: Option<usize>,
    /// When CMA-ES terminates by its own criteria (converged, stagnated, a
    /// degenerate covariance) before the budget is used, start it again with
    /// step `sigma` around the best trial so far, with a fresh seed. When
    /// `false` the search ends there. Default `true`.
    pub restart: bool,
}

impl Default for CmaEs {
    fn default() -> Self {
        Self {
            sigma: DEFAULT_SIGMA,
            population: None,
            restart: true,
        }
    }
}

/// Pure random search: every trial is the start plus independent
/// `N(0, sigma²)` noise on each coefficient (not a hill climb); the evaluator
/// keeps the best.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomSearch {
    /// Standard deviation of the perturbation of each coefficient, metres.
    /// Default [`DEFAULT_SIGMA`].
    pub sigma: f64,
}

impl Default for RandomSearch {
    fn default() -> Self {
        Self {
            sigma: DEFAULT_SIGMA,
        }
    }
}

fn check_sigma(who: &str, sigma: f64) -> Result<(), RobotError> {
    if sigma.is_finite() && sigma > 0.0 {
        Ok(())
    } else {
        Err(RobotError::Other(format!(
            "{who}: sigma = {sigma} must be finite and positive"
        )))
    }
}

/// The trials of one search, as a flat tree, and why it stopped.
struct Record<'e, 'a, R: TrialRobot + ?Sized> {
    eval: &'e mut Evaluator<'a, R>,
    nodes: Vec<TreeNode>,
    stop: Option<SearchStop>,
}

impl<'e, 'a, R: TrialRobot + ?Sized> Record<'e, 'a, R> {
    fn new(eval: &'e mut Evaluator<'a, R>) -> Self {
        Self {
            eval,
            nodes: Vec::new(),
            stop: None,
        }
    }

    /// Whether the search must end: solved, out of budget or the robot failed.
    fn done(&self) -> bool {
        self.stop.is_some() || self.eval.solved()
    }

    /// Tries `theta` (unless done); its reward, or `None` when done.
    fn trial(&mut self, theta: &[f64]) -> Option<f64> {
        if self.done() {
            return None;
        }
        match self.eval.try_theta(theta) {
            Ok(t) => {
                let reward = t.score.reward;
                let parent = if self.nodes.is_empty() { None } else { Some(0) };
                self.nodes.push(TreeNode {
                    theta: theta.to_vec(),
                    parent,
                    reward,
                    q: 0.0,
                });
                Some(reward)
            }
            Err(stop) => {
                self.stop = Some(stop);
                None
            }
        }
    }

    /// The tree, or the robot's error.
    fn finish(self) -> Result<Vec<TreeNode>, RobotError> {
        match self.stop {
            Some(SearchStop::Robot(e)) => Err(e),
            Some(SearchStop::Budget) | None => Ok(self.nodes),
        }
    }
}

impl Learner for CmaEs {
    fn name(&self) -> &'static str {
        "cmaes"
    }

    fn search<R: TrialRobot + ?Sized>(
        &mut self,
        eval: &mut Evaluator<'_, R>,
        start: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<TreeNode>, RobotError> {
        check_sigma("cmaes", self.sigma)?;
        if self.population.is_some_and(|p| p < 2) {
            return Err(RobotError::Other(format!(
                "cmaes: population = {:?} must be at least 2",
                self.population
            )));
        }
        let mut record = Record::new(eval);
        record.trial(start);
        let mut mean = start.to_vec();
        while !record.done() {
            let used_before = record.eval.used();
            let mut options = CMAESOptions::new(mean.clone(), self.sigma).seed(rng.next_u64());
            if let Some(p) = self.population {
                options = options.population_size(p);
            }
            // CMA-ES minimises: the cost is the negated reward. A NaN aborts
            // the generation and ends the run, which is how a solved trial, a
            // used-up budget or a robot failure stops it mid-generation.
            let objective = |x: &DVector<f64>| match record.trial(x.as_slice()) {
                Some(r) if r.is_finite() => -r,
                Some(_) => f64::MAX,
                None => f64::NAN,
            };
            let mut cmaes = options
                .build(objective)
                .map_err(|e| RobotError::Other(format!("cmaes options: {e:?}")))?;
            while cmaes.next().is_none() {}
            drop(cmaes);
            if !self.restart || record.eval.used() == used_before {
                break;
            }
            if let Some(best) = record.eval.best() {
                mean.clone_from(&best.theta);
            }
        }
        record.finish()
    }
}

/// A standard normal sample (Box–Muller).
fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl Learner for RandomSearch {
    fn name(&self) -> &'static str {
        "random"
    }

    fn search<R: TrialRobot + ?Sized>(
        &mut self,
        eval: &mut Evaluator<'_, R>,
        start: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<TreeNode>, RobotError> {
        check_sigma("random", self.sigma)?;
        let mut record = Record::new(eval);
        record.trial(start);
        let mut theta = start.to_vec();
        while !record.done() {
            for (t, s) in theta.iter_mut().zip(start) {
                *t = s + self.sigma * gauss(rng);
            }
            record.trial(&theta);
        }
        record.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::super::reward::{ImageTask, RewardConfig};
    use super::super::robot::{TrialOutcome, TrialRobot};
    use super::super::search::{Evaluator, Learner, solve};
    use super::super::{OfflineRobot, TrajectorySpec};
    use super::*;
    use rand::SeedableRng;

    /// A reach across the workspace, as coefficients.
    fn reach(spec: &TrajectorySpec) -> Vec<f64> {
        let pts: Vec<[f64; 2]> = (0..spec.waypoints)
            .map(|i| {
                let s = i as f64 / (spec.waypoints - 1) as f64;
                let s = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
                [
                    spec.origin[0] - 0.1 + 0.2 * s,
                    spec.origin[1] - 0.15 + 0.3 * s,
                ]
            })
            .collect();
        spec.encode(&pts)
    }

    /// The task of looking like `theta_star` does on a second robot, and θ*.
    fn task_of_reach() -> (ImageTask, Vec<f64>) {
        let mut human_robot = OfflineRobot::with_defaults(None).expect("robot");
        let spec = *human_robot.spec();
        let theta_star = reach(&spec);
        let TrialOutcome::Executed(obs) = human_robot.try_trajectory(&theta_star).expect("trial")
        else {
            panic!("the reach was refused");
        };
        let human: Vec<[f64; 2]> = obs.image.iter().map(|p| p.expect("seen")).collect();
        let task = ImageTask {
            start: human[0],
            end: human[human.len() - 1],
            human,
            obstacle: None,
            keep_out: None,
        };
        (task, theta_star)
    }

    /// θ* with every coefficient moved by `offset`, alternating in sign.
    fn near_start(theta_star: &[f64], offset: f64) -> Vec<f64> {
        theta_star
            .iter()
            .enumerate()
            .map(|(i, v)| v + if i % 2 == 0 { offset } else { -offset })
            .collect()
    }

    fn run<L: Learner>(
        learner: &mut L,
        task: &ImageTask,
        start: &[f64],
        budget: usize,
        seed: u64,
    ) -> (Vec<Vec<f64>>, usize, bool, f64, Vec<TreeNode>) {
        let mut robot = OfflineRobot::with_defaults(None).expect("robot");
        let mut eval = Evaluator::new(&mut robot, task, RewardConfig::default(), budget);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let result = solve(learner, &mut eval, start, &mut rng)
            .expect("no robot error")
            .expect("a trial");
        let thetas = eval.history.iter().map(|t| t.theta.clone()).collect();
        assert!(eval.used() <= budget);
        assert_eq!(result.tree.len(), eval.used(), "one node per trial");
        assert_eq!(
            result.best_node.map(|i| result.tree[i].reward),
            Some(result.best.score.reward)
        );
        (
            thetas,
            eval.used(),
            result.solved,
            result.best.score.reward,
            result.tree,
        )
    }

    #[test]
    fn both_are_deterministic_for_a_seed() {
        let (task, theta_star) = task_of_reach();
        let start = near_start(&theta_star, 0.01);
        let a = run(&mut CmaEs::default(), &task, &start, 60, 7);
        let b = run(&mut CmaEs::default(), &task, &start, 60, 7);
        assert_eq!(a.0, b.0);
        let c = run(&mut CmaEs::default(), &task, &start, 60, 8);
        assert_ne!(a.0, c.0, "another seed, other trials");
        let a = run(&mut RandomSearch::default(), &task, &start, 60, 7);
        let b = run(&mut RandomSearch::default(), &task, &start, 60, 7);
        assert_eq!(a.0, b.0);
    }

    #[test]
    fn an_impossible_task_uses_the_budget_exactly() {
        let (mut task, theta_star) = task_of_reach();
        // The human path far outside the image: never solved.
        for p in &mut task.human {
            p[0] += 5000.0;
        }
        task.start[0] += 5000.0;
        task.end[0] += 5000.0;
        for budget in [1, 37] {
            let (thetas, used, solved, _, tree) =
                run(&mut CmaEs::default(), &task, &theta_star, budget, 1);
            assert_eq!((used, thetas.len(), solved), (budget, budget, false));
            assert_eq!(tree[0].parent, None);
            assert!(tree[1..].iter().all(|n| n.parent == Some(0)));
            let (_, used, solved, _, _) =
                run(&mut RandomSearch::default(), &task, &theta_star, budget, 1);
            assert_eq!((used, solved), (budget, false));
        }
    }

    #[test]
    fn a_small_population_without_restarts_ends_early_but_within_budget() {
        let (task, theta_star) = task_of_reach();
        let mut cmaes = CmaEs {
            population: Some(4),
            restart: false,
            ..CmaEs::default()
        };
        let (_, used, _, _, _) = run(&mut cmaes, &task, &near_start(&theta_star, 0.01), 300, 3);
        assert!(used <= 300);
        let mut bad = CmaEs {
            population: Some(1),
            ..CmaEs::default()
        };
        let mut robot = OfflineRobot::with_defaults(None).expect("robot");
        let mut eval = Evaluator::new(&mut robot, &task, RewardConfig::default(), 10);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        assert!(bad.search(&mut eval, &theta_star, &mut rng).is_err());
        assert_eq!(eval.used(), 0);
    }

    #[test]
    fn cmaes_closes_in_on_a_near_task() {
        let (task, theta_star) = task_of_reach();
        // About 25 px from the human path (Hausdorff), the tolerance is 8 px.
        let start = near_start(&theta_star, 0.03);
        let mut robot = OfflineRobot::with_defaults(None).expect("robot");
        let mut eval = Evaluator::new(&mut robot, &task, RewardConfig::default(), 1);
        eval.try_theta(&start).expect("trial");
        let start_reward = eval.history[0].score.reward;
        for seed in 0..5 {
            let (_, used, solved, best, _) = run(&mut CmaEs::default(), &task, &start, 300, seed);
            eprintln!(
                "cmaes seed {seed}: {used} trials, solved {solved}, reward {best:.3} (start {start_reward:.3})"
            );
            // It stops at the first solved trial, not at the best reward.
            assert!(best > start_reward, "{best} vs start {start_reward}");
            assert!(solved, "seed {seed}: not solved in {used} trials");
        }
    }

    #[test]
    fn random_search_samples_around_the_start_and_keeps_its_best() {
        let (task, theta_star) = task_of_reach();
        let start = near_start(&theta_star, 0.01);
        let mut random = RandomSearch { sigma: 0.01 };
        let (thetas, used, solved, best, tree) = run(&mut random, &task, &start, 100, 5);
        assert_eq!(thetas[0], start, "the start first");
        assert!(used == 100 || solved);
        let most = tree
            .iter()
            .map(|n| n.reward)
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(best, most);
        for theta in &thetas {
            let d = theta
                .iter()
                .zip(&start)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(d < 0.01 * 6.0, "{d} from the start");
        }
    }
}
