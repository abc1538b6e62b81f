//! `tree-es`: the tree Q-learning of the paper (§3.2.3, Fig. 14-15, 22) as it
//! was tuned here into an evolution strategy. It keeps the paper's tree,
//! QDCS, `n` random actions per step and resets, but moves only to states that
//! improved the reward, adapts the step size and shapes the actions' covariance
//! from the trials already run (a CMA-ES-like rule). It is NOT the paper's
//! algorithm as written: that is [`super::qlearn`] (`--mode paper`); the two
//! are compared in EVALUATION.md.
//!
//! - Nodes are parameter vectors (states `Θ`); the start state is the null
//!   trajectory or the robot memory's guess. Edges are random increments `ΔΘ`
//!   (actions) carrying Q-values. The graph is a tree, so there are no loops.
//! - From the current state the learner tries `n` random actions (each a
//!   trial), takes the best, creates its node and moves there (`Θ ← Θ'`).
//! - The Q-value of the new edge, and then of every edge on the path back to
//!   the start state (the paper's modification "to avoid too much
//!   resetting"), is updated by `Q += α [r + γ max Q(Θ', ·) - Q]`.
//! - The Q-function is approximated by an online DCS over `(C, Θ, ΔΘ)`, the
//!   QDCS, with an upper bound on units (default 200, the paper's). It gives
//!   a new edge its first estimate and picks the edges to follow.
//! - With probability `ε` the learner resets to the start state and walks
//!   down the tree along the edges of highest Q (no trials: the states are
//!   known), branching anew where no edge promises an improvement.
//! - It stops at the first trial that passes the success test (reward above
//!   the tolerances and constraints satisfied) or when the budget is used.
//!
//! The immediate reward `r` of an edge is the improvement of the eq. 10
//! reward from its parent to its child (a potential-based shaping of the
//! eq. 10 reward: along any path the improvements sum to the reward gained,
//! so the greedy walk leads to the best state found). The step size of the
//! random actions adapts: it grows after a step that improved the reward and
//! shrinks after one that did not (the paper's "increasingly bigger
//! trajectories" from the null trajectory, and fine steps near a solution);
//! the actions' covariance slowly follows the better actions (see
//! `ActionShape`).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use mimic_human::dcs::{Dcs, DcsConfig};

use super::robot::{RobotError, TrialRobot};
use super::search::{Context, Evaluator, Learner, SearchStop, TreeNode, robot_error};

/// Settings of the tree Q-learning.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TreeEsConfig {
    /// `n`, random actions tried from a state per step. Default 5
    /// (measured over 40 seeds of the 10-constraint obstacle series, trials
    /// for the first constraint from the null trajectory: median 413 with 5,
    /// 458 with 6, 557 with 8; with 4 a search now and then stalls).
    pub actions_per_step: usize,
    /// Initial standard deviation of an action per coefficient, metres.
    /// Default 0.03.
    pub step: f64,
    /// Smallest step, metres. Default 0.0003.
    pub min_step: f64,
    /// Largest step, metres. Default 0.15.
    pub max_step: f64,
    /// Factor on the step after an improving move. Default 1.3.
    pub grow: f64,
    /// Factor on the step after a move that did not improve. Default 0.8:
    /// with `grow` 1.3 the step holds when 46 % of the steps improve
    /// (measured: 0.7 shrinks too fast after a few unlucky steps and a search
    /// now and then freezes at `min_step` in a narrow valley).
    pub shrink: f64,
    /// `α`, the learning rate of the Q update. Default 0.5.
    pub learning_rate: f64,
    /// `γ`, the discount. Default 0.9.
    pub discount: f64,
    /// `ε`, the probability of a reset to the start state per step.
    /// Default 0.02 (measured over 60 seeds: 0.05 costs a median 65 trials
    /// more for the first constraint and doubles the worst case, since each
    /// reset branches off below the best state with that node's step).
    pub reset_probability: f64,
    /// Upper bound on the QDCS's units. Default 200 (the paper's).
    pub max_q_units: usize,
    /// Initial step from a warm start (the robot memory's guess, already
    /// near a solution), metres. Default 0.005.
    pub warm_step: f64,
}

impl Default for TreeEsConfig {
    fn default() -> Self {
        Self {
            actions_per_step: 5,
            step: 0.03,
            min_step: 0.0003,
            max_step: 0.15,
            grow: 1.3,
            shrink: 0.8,
            learning_rate: 0.5,
            discount: 0.9,
            reset_probability: 0.02,
            max_q_units: 200,
            warm_step: 0.005,
        }
    }
}

impl TreeEsConfig {
    /// Checks every value, naming the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=1000).contains(&self.actions_per_step) {
            return Err(format!(
                "tree_es.actions_per_step = {} is not in 1..=1000",
                self.actions_per_step
            ));
        }
        let positive = [
            ("step", self.step),
            ("min_step", self.min_step),
            ("max_step", self.max_step),
            ("warm_step", self.warm_step),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0 && v <= 10.0) {
                return Err(format!("tree_es.{name} = {v} is not in (0, 10] m"));
            }
        }
        if self.min_step > self.max_step {
            return Err("tree_es.min_step is above tree_es.max_step".into());
        }
        if !((1.0..=10.0).contains(&self.grow) && self.shrink > 0.0 && self.shrink <= 1.0) {
            return Err("tree_es.grow must be in [1, 10] and tree_es.shrink in (0, 1]".into());
        }
        for (name, v) in [
            ("learning_rate", self.learning_rate),
            ("discount", self.discount),
            ("reset_probability", self.reset_probability),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("tree_es.{name} = {v} is not in [0, 1]"));
            }
        }
        if !(2..=mimic_human::dcs::MAX_UNITS).contains(&self.max_q_units) {
            return Err(format!(
                "tree_es.max_q_units = {} is not in 2..={}",
                self.max_q_units,
                mimic_human::dcs::MAX_UNITS
            ));
        }
        Ok(())
    }
}

#[derive(Debug, Clone)]
struct Node {
    theta: Vec<f64>,
    parent: Option<usize>,
    /// The action from the parent.
    action: Vec<f64>,
    reward: f64,
    /// Q of the edge from the parent into this node.
    q: f64,
    children: Vec<usize>,
    /// The action step size in force when the node was made.
    step: f64,
}

/// The paper's tree Q-learning with a QDCS (see the [module docs](self)).
#[derive(Debug)]
pub struct TreeEsLearner {
    config: TreeEsConfig,
    constraint: Vec<f64>,
    /// The QDCS over `(C, Θ, ΔΘ)`; built at the first search (its input size
    /// depends on the constraint and parameter sizes) and kept across
    /// constraints, as the paper's Q network is.
    qdcs: Option<Dcs>,
}

impl TreeEsLearner {
    /// A learner with these settings.
    pub fn new(config: TreeEsConfig) -> Self {
        Self {
            config,
            constraint: Vec::new(),
            qdcs: None,
        }
    }

    /// Units in the QDCS.
    pub fn q_units(&self) -> usize {
        self.qdcs.as_ref().map_or(0, Dcs::len)
    }

    fn q_input(&self, theta: &[f64], action: &[f64]) -> Vec<f64> {
        let mut x = Vec::with_capacity(self.constraint.len() + theta.len() + action.len());
        x.extend_from_slice(&self.constraint);
        x.extend_from_slice(theta);
        x.extend_from_slice(action);
        x
    }

    /// The QDCS's estimate of an edge, if it has learnt anything.
    fn q_estimate(&self, theta: &[f64], action: &[f64]) -> Option<f64> {
        let net = self.qdcs.as_ref()?;
        if net.len() < 2 {
            return None;
        }
        net.predict(&self.q_input(theta, action))
            .ok()
            .and_then(|y| y.first().copied())
            .filter(|q| q.is_finite())
    }

    fn q_train(&mut self, theta: &[f64], action: &[f64], q: f64) {
        let dim = self.constraint.len() + 2 * theta.len();
        if self.qdcs.as_ref().is_none_or(|n| n.input_dim() != dim) {
            let config = DcsConfig {
                max_units: self.config.max_q_units,
                insert_every: 10,
                ..DcsConfig::default()
            };
            self.qdcs = Dcs::new_online(dim, 1, config).ok();
        }
        let x = self.q_input(theta, action);
        if let Some(net) = self.qdcs.as_mut() {
            // A failed update leaves the tree's own Q-values in charge.
            let _ = net.train_one(&x, &[q]);
        }
    }

    /// The value of a node: the best Q of its outgoing edges (0 for a leaf:
    /// nothing gained beyond it yet).
    fn value(nodes: &[Node], i: usize) -> f64 {
        nodes[i]
            .children
            .iter()
            .map(|&c| nodes[c].q)
            .fold(0.0, f64::max)
    }

    /// Updates the edge into `leaf` and every edge above it.
    fn back_up(&mut self, nodes: &mut [Node], leaf: usize) {
        let (alpha, gamma) = (self.config.learning_rate, self.config.discount);
        let mut i = leaf;
        while let Some(p) = nodes[i].parent {
            let r = nodes[i].reward - nodes[p].reward;
            let target = r + gamma * Self::value(nodes, i);
            nodes[i].q += alpha * (target - nodes[i].q);
            let (theta, action, q) = (nodes[p].theta.clone(), nodes[i].action.clone(), nodes[i].q);
            self.q_train(&theta, &action, q);
            i = p;
        }
    }

    /// After a reset: from the start state, follows the edges of highest Q
    /// while one promises an improvement, then steps back up a few nodes
    /// (a geometric number, mean 1) to branch into a new subtree there.
    fn descend(&self, nodes: &[Node], rng: &mut ChaCha8Rng) -> usize {
        let mut i = 0;
        loop {
            let best = nodes[i]
                .children
                .iter()
                .map(|&c| {
                    let q = self
                        .q_estimate(&nodes[i].theta, &nodes[c].action)
                        .map_or(nodes[c].q, |e| 0.5 * (e + nodes[c].q));
                    (c, q)
                })
                .max_by(|a, b| a.1.total_cmp(&b.1));
            match best {
                Some((c, q)) if q > 0.0 => i = c,
                _ => break,
            }
        }
        while rng.random::<f64>() < 0.5 {
            match nodes[i].parent {
                Some(p) => i = p,
                None => break,
            }
        }
        i
    }
}

impl Default for TreeEsLearner {
    fn default() -> Self {
        Self::new(TreeEsConfig::default())
    }
}

impl Learner for TreeEsLearner {
    fn name(&self) -> &'static str {
        "tree-es"
    }

    fn prepare(&mut self, context: &Context) {
        self.constraint = context.constraint.clone();
    }

    fn search<R: TrialRobot + ?Sized>(
        &mut self,
        eval: &mut Evaluator<'_, R>,
        start: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<TreeNode>, RobotError> {
        let root_reward = match eval.try_theta(start) {
            Ok(t) => t.score.reward,
            Err(stop) => return robot_error(stop).map(|()| Vec::new()),
        };
        let mut nodes = vec![Node {
            theta: start.to_vec(),
            parent: None,
            action: vec![0.0; start.len()],
            reward: root_reward,
            q: 0.0,
            children: Vec::new(),
            step: self.config.step,
        }];
        let mut current = 0;
        let warm = start.iter().any(|&x| x != 0.0);
        let mut step = if warm {
            self.config.warm_step
        } else {
            self.config.step
        };
        nodes[0].step = step;
        let dim = start.len();
        let mut shape = ActionShape::new(dim);
        let result = loop {
            if eval.solved() {
                break Ok(());
            }
            // n random actions from the current state; the best becomes a node.
            let mut best: Option<(Vec<f64>, f64)> = None;
            let mut stop = None;
            let mut samples: Vec<(Vec<f64>, f64)> = Vec::new();
            for _ in 0..self.config.actions_per_step {
                let action = shape.sample(step, rng);
                let theta: Vec<f64> = nodes[current]
                    .theta
                    .iter()
                    .zip(&action)
                    .map(|(a, b)| a + b)
                    .collect();
                match eval.try_theta(&theta) {
                    Ok(t) => {
                        let r = t.score.reward;
                        let solved = t.score.solved;
                        samples.push((action.clone(), r));
                        // The solving action becomes the final state even if
                        // another of the n scored higher (the success test is
                        // not the reward), so the tree ends at the solution.
                        if solved || best.as_ref().is_none_or(|b| r > b.1) {
                            best = Some((action, r));
                        }
                        if solved {
                            break;
                        }
                    }
                    Err(e) => {
                        stop = Some(e);
                        break;
                    }
                }
            }
            if let Some((action, r)) = best {
                let parent = current;
                let theta: Vec<f64> = nodes[parent]
                    .theta
                    .iter()
                    .zip(&action)
                    .map(|(a, b)| a + b)
                    .collect();
                let improved = r > nodes[parent].reward;
                let q0 = self
                    .q_estimate(&nodes[parent].theta, &action)
                    .unwrap_or(r - nodes[parent].reward);
                nodes.push(Node {
                    theta,
                    parent: Some(parent),
                    action,
                    reward: r,
                    q: q0,
                    children: Vec::new(),
                    step,
                });
                let leaf = nodes.len() - 1;
                nodes[parent].children.push(leaf);
                self.back_up(&mut nodes, leaf);
                shape.learn_ranked(&mut samples, step);
                if improved {
                    shape.learn(&nodes[leaf].action, step);
                }
                step = if improved {
                    (step * self.config.grow).min(self.config.max_step)
                } else {
                    (step * self.config.shrink).max(self.config.min_step)
                };
                // Θ ← Θ' when the step improved; a step that did not stays in
                // the tree as a branch (its Q-value says not to follow it).
                if improved {
                    current = leaf;
                }
            }
            if let Some(e) = stop {
                break robot_error_or_budget(e);
            }
            if rng.random::<f64>() < self.config.reset_probability {
                current = self.descend(&nodes, rng);
                step = nodes[current].step;
            }
        };
        result?;
        Ok(nodes
            .into_iter()
            .map(|n| TreeNode {
                theta: n.theta,
                parent: n.parent,
                reward: n.reward,
                q: n.q,
            })
            .collect())
    }
}

/// The distribution of the random actions: `ΔΘ = step · A z`, `z` standard
/// normal, `C = A Aᵀ` adapted as in CMA-ES: a rank-one update from an
/// evolution path of the actions that improved, and a rank-μ update from the
/// better half of each step's `n` actions. The landscape of eq. 10 is
/// anisotropic (the camera foreshortens one table axis, the start and end
/// terms couple the coefficients); increments shaped by the better ones
/// follow its valleys. The adaptation is kept slow (rates 0.03): measured
/// over 60 seeds, isotropic increments are as fast in the median but stall
/// now and then, and a fast rank-one adaptation (0.15) chases the last few
/// lucky steps and is slower than both.
#[derive(Debug, Clone)]
struct ActionShape {
    c: nalgebra::DMatrix<f64>,
    a: nalgebra::DMatrix<f64>,
    path: nalgebra::DVector<f64>,
}

impl ActionShape {
    /// Rate of the evolution path of the improving actions.
    const PATH_RATE: f64 = 0.3;
    /// Rate of the rank-one update from the evolution path. 0.03 (measured,
    /// 20-60 seeds of the 10-constraint obstacle series: at 0.15 the shape
    /// follows the last few lucky steps and the first constraint took a
    /// median 880 trials; at 0.03 with the rank-μ update 430).
    const COV_RATE: f64 = 0.03;
    /// Rate of the rank-μ update from the better half of each step's `n`
    /// actions. 0.03 (measured: it halves the worst case against the
    /// rank-one update alone; 0.1 or more over-fits a step's few samples).
    const RANK_MU_RATE: f64 = 0.03;

    fn new(dim: usize) -> Self {
        Self {
            c: nalgebra::DMatrix::identity(dim, dim),
            a: nalgebra::DMatrix::identity(dim, dim),
            path: nalgebra::DVector::zeros(dim),
        }
    }

    fn sample(&self, step: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let z = nalgebra::DVector::from_fn(self.c.nrows(), |_, _| mimic_human::synth::gauss(rng));
        (&self.a * z).iter().map(|v| step * v).collect()
    }

    /// The rank-μ update: `C` moves towards the shapes of the better half of
    /// the `n` actions just tried (log-rank weights), whether or not the best
    /// of them improved on the parent.
    fn learn_ranked(&mut self, samples: &mut [(Vec<f64>, f64)], step: f64) {
        if samples.is_empty() {
            return;
        }
        samples.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mu = (samples.len() / 2).max(1);
        let dim = self.c.nrows();
        let mut acc = nalgebra::DMatrix::zeros(dim, dim);
        let mut wsum = 0.0;
        for (i, (a, _)) in samples.iter().take(mu).enumerate() {
            let w = (mu as f64 + 0.5).ln() - ((i + 1) as f64).ln();
            let y = nalgebra::DVector::from_iterator(a.len(), a.iter().map(|v| v / step));
            acc += &y * y.transpose() * w;
            wsum += w;
        }
        if wsum <= 0.0 || !wsum.is_finite() {
            return;
        }
        acc /= wsum;
        let rate = Self::RANK_MU_RATE;
        let next = &self.c * (1.0 - rate) + acc * rate;
        self.set(next);
    }

    /// Takes `next` as the covariance, normalised to mean variance 1 (the
    /// step size says how far) with a ridge bounding its conditioning.
    fn set(&mut self, mut next: nalgebra::DMatrix<f64>) {
        let trace = next.trace() / next.nrows() as f64;
        if trace > 0.0 && trace.is_finite() {
            next /= trace;
        }
        for i in 0..next.nrows() {
            next[(i, i)] += 1e-3;
        }
        if let Some(chol) = next.clone().cholesky() {
            self.a = chol.l();
            self.c = next;
        }
    }

    fn learn(&mut self, action: &[f64], step: f64) {
        let y = nalgebra::DVector::from_iterator(action.len(), action.iter().map(|v| v / step));
        let cp = Self::PATH_RATE;
        self.path = &self.path * (1.0 - cp) + y * (cp * (2.0 - cp)).sqrt();
        let c1 = Self::COV_RATE;
        let next = &self.c * (1.0 - c1) + &self.path * self.path.transpose() * c1;
        self.set(next);
    }
}

fn robot_error_or_budget(stop: SearchStop) -> Result<(), RobotError> {
    robot_error(stop)
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::transfer::OfflineRobot;
    use crate::transfer::reward::{ImageTask, RewardConfig};
    use crate::transfer::robot::TrialOutcome;
    use crate::transfer::search::solve;

    /// A task the robot can solve exactly: what it saw doing `theta`.
    fn task_of(theta: &[f64]) -> ImageTask {
        let mut robot = OfflineRobot::with_defaults(None).expect("robot");
        let TrialOutcome::Executed(obs) = robot.try_trajectory(theta).expect("trial") else {
            panic!("refused");
        };
        let human: Vec<[f64; 2]> = obs.image.iter().map(|p| p.expect("seen")).collect();
        ImageTask {
            start: human[0],
            end: human[human.len() - 1],
            human,
            obstacle: None,
            keep_out: None,
        }
    }

    fn reach() -> Vec<f64> {
        let spec = *OfflineRobot::with_defaults(None).expect("robot").spec();
        let pts: Vec<[f64; 2]> = (0..spec.waypoints)
            .map(|i| {
                let s = i as f64 / (spec.waypoints - 1) as f64;
                let bow = 0.05 * (std::f64::consts::PI * s).sin();
                [0.5 + 0.2 * s + bow, -0.2 + 0.35 * s]
            })
            .collect();
        spec.encode(&pts)
    }

    #[test]
    fn tree_q_learning_solves_a_reach_from_the_null_trajectory() {
        let target = reach();
        let task = task_of(&target);
        let mut robot = OfflineRobot::with_defaults(None).expect("robot");
        let null = robot.spec().null();
        let mut eval = Evaluator::new(&mut robot, &task, RewardConfig::default(), 3000);
        let mut learner = TreeEsLearner::default();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let result = solve(&mut learner, &mut eval, &null, &mut rng)
            .expect("robot")
            .expect("trials");
        assert!(
            result.solved,
            "best {:?} after {}",
            result.best.score, result.trials
        );
        eprintln!(
            "solved after {} trials, {} nodes",
            result.trials,
            result.tree.len()
        );
        assert!(result.tree.len() > 10);
        assert!(learner.q_units() <= 200);
        // The tree is a tree: every parent comes before its child.
        for (i, n) in result.tree.iter().enumerate() {
            assert!(n.parent.is_none_or(|p| p < i));
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_search() {
        let task = task_of(&reach());
        let run = |seed| {
            let mut robot = OfflineRobot::with_defaults(None).expect("robot");
            let null = robot.spec().null();
            let mut eval = Evaluator::new(&mut robot, &task, RewardConfig::default(), 150);
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            solve(&mut TreeEsLearner::default(), &mut eval, &null, &mut rng)
                .expect("robot")
                .expect("trials")
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5).best.theta, run(6).best.theta);
    }
}

#[cfg(test)]
mod obstacle_tests {
    use rand::SeedableRng;

    use super::*;
    use crate::transfer::OfflineRobot;
    use crate::transfer::continual::{Mode, RunOptions, calibrate, image_task, run};
    use crate::transfer::human_task::{ImageFitOptions, synthetic_image_model};
    use crate::transfer::reward::ImageTask;
    use crate::transfer::scenario::{Scenario, obstacle_series};
    use crate::transfer::search::{SolveResult, solve};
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

    /// The first constraint of the obstacle series, as the robot sees it.
    fn first_task(scenario: &Scenario, robot: &mut OfflineRobot) -> (ImageTask, Context) {
        let ws = robot.scene_config().workspace;
        let map = calibrate(robot, &ws).expect("calibration");
        let c = &scenario.constraints[0];
        robot
            .set_obstacles(c.obstacle.as_slice())
            .expect("obstacle");
        let task = image_task(scenario, c, &map, robot.spec().waypoints).expect("task");
        let context = Context {
            constraint: c.vector(),
            map,
            hint: None,
        };
        (task, context)
    }

    fn search_first(seed: u64) -> (SolveResult, usize) {
        let scenario = scenario(10);
        let mut robot = OfflineRobot::with_defaults(None).expect("robot");
        let (task, context) = first_task(&scenario, &mut robot);
        let null = robot.spec().null();
        let mut eval = Evaluator::new(&mut robot, &task, scenario.reward, scenario.max_trials);
        let mut learner = TreeEsLearner::new(scenario.tree_es);
        learner.prepare(&context);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let result = solve(&mut learner, &mut eval, &null, &mut rng)
            .expect("robot")
            .expect("trials");
        (result, learner.q_units())
    }

    #[test]
    fn the_paper_learner_passes_the_first_obstacle_from_the_null_trajectory() {
        let (result, units) = search_first(1);
        eprintln!("solved {} after {} trials", result.solved, result.trials);
        assert!(
            result.solved,
            "best {:?} after {}",
            result.best.score, result.trials
        );
        assert!(result.trials <= 3000);
        assert!(result.best.score.clearance_px >= 0.0);
        assert!((1..=200).contains(&units), "{units} QDCS units");
        for (i, n) in result.tree.iter().enumerate() {
            assert!(n.parent.is_none_or(|p| p < i));
        }
    }

    #[test]
    fn the_obstacle_search_is_deterministic_for_a_seed() {
        let (a, _) = search_first(4);
        let (b, _) = search_first(4);
        assert_eq!(a, b);
    }

    /// The 20-seed statistics of the paper learner on the 10-constraint
    /// obstacle series (run with `--ignored --nocapture`).
    #[test]
    #[ignore = "statistics over 20 seeds, a few seconds in release"]
    fn paper_mode_statistics_over_20_seeds() {
        let scenario = scenario(10);
        let mut rows = Vec::new();
        for seed in 0..20 {
            let mut robot = OfflineRobot::with_defaults(None).expect("robot");
            let ws = robot.scene_config().workspace;
            let options = RunOptions {
                mode: Mode::TreeEs,
                seed,
            };
            let out = run(&mut robot, &scenario, &ws, &options, None, &mut |_| {}).expect("run");
            let s = out.report.summary;
            let trials: Vec<usize> = out.report.constraints.iter().map(|c| c.trials).collect();
            eprintln!("seed {seed}: {trials:?}");
            rows.push((
                s.first_trials,
                s.later_trials_mean.unwrap_or(0.0),
                s.solved_fraction,
            ));
        }
        let mut firsts: Vec<usize> = rows.iter().map(|r| r.0).collect();
        firsts.sort_unstable();
        let n = firsts.len();
        let median = (firsts[(n - 1) / 2] + firsts[n / 2]) as f64 / 2.0;
        let later = rows.iter().map(|r| r.1).sum::<f64>() / n as f64;
        let solved = rows.iter().map(|r| r.2).sum::<f64>() / n as f64;
        eprintln!(
            "first: median {median} min {} max {}; later mean {later:.1}; solved {solved:.3}",
            firsts[0],
            firsts[n - 1]
        );
        assert!(median < 600.0 && later < 150.0 && solved == 1.0);
    }
}
