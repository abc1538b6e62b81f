//! The paper's learner (§3.2.3, Fig. 14-15, 22): continuous Q-learning over a
//! tree of states.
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
//! trajectories" from the null trajectory, and fine steps near a solution).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::dcs::{Dcs, DcsConfig};

use super::robot::{RobotError, TrialRobot};
use super::search::{Context, Evaluator, Learner, SearchStop, TreeNode, robot_error};

/// Settings of the tree Q-learning.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QLearnConfig {
    /// `n`, random actions tried from a state per step. Default 8.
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
    /// Factor on the step after a move that did not improve. Default 0.75.
    pub shrink: f64,
    /// `α`, the learning rate of the Q update. Default 0.5.
    pub learning_rate: f64,
    /// `γ`, the discount. Default 0.9.
    pub discount: f64,
    /// `ε`, the probability of a reset to the start state per step.
    /// Default 0.05.
    pub reset_probability: f64,
    /// Upper bound on the QDCS's units. Default 200 (the paper's).
    pub max_q_units: usize,
    /// Initial step from a warm start (the robot memory's guess, already
    /// near a solution), metres. Default 0.005.
    pub warm_step: f64,
}

impl Default for QLearnConfig {
    fn default() -> Self {
        Self {
            actions_per_step: 8,
            step: 0.03,
            min_step: 0.0003,
            max_step: 0.15,
            grow: 1.3,
            shrink: 0.75,
            learning_rate: 0.5,
            discount: 0.9,
            reset_probability: 0.05,
            max_q_units: 200,
            warm_step: 0.005,
        }
    }
}

impl QLearnConfig {
    /// Checks every value, naming the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=1000).contains(&self.actions_per_step) {
            return Err(format!(
                "qlearn.actions_per_step = {} is not in 1..=1000",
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
                return Err(format!("qlearn.{name} = {v} is not in (0, 10] m"));
            }
        }
        if self.min_step > self.max_step {
            return Err("qlearn.min_step is above qlearn.max_step".into());
        }
        if !((1.0..=10.0).contains(&self.grow) && self.shrink > 0.0 && self.shrink <= 1.0) {
            return Err("qlearn.grow must be in [1, 10] and qlearn.shrink in (0, 1]".into());
        }
        for (name, v) in [
            ("learning_rate", self.learning_rate),
            ("discount", self.discount),
            ("reset_probability", self.reset_probability),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("qlearn.{name} = {v} is not in [0, 1]"));
            }
        }
        if !(2..=crate::dcs::MAX_UNITS).contains(&self.max_q_units) {
            return Err(format!(
                "qlearn.max_q_units = {} is not in 2..={}",
                self.max_q_units,
                crate::dcs::MAX_UNITS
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
pub struct TreeQLearner {
    config: QLearnConfig,
    constraint: Vec<f64>,
    /// The QDCS over `(C, Θ, ΔΘ)`; built at the first search (its input size
    /// depends on the constraint and parameter sizes) and kept across
    /// constraints, as the paper's Q network is.
    qdcs: Option<Dcs>,
}

impl TreeQLearner {
    /// A learner with these settings.
    pub fn new(config: QLearnConfig) -> Self {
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

impl Default for TreeQLearner {
    fn default() -> Self {
        Self::new(QLearnConfig::default())
    }
}

impl Learner for TreeQLearner {
    fn name(&self) -> &'static str {
        "paper"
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
                        if best.as_ref().is_none_or(|b| r > b.1) {
                            best = Some((action, r));
                        }
                        if t.score.solved {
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
/// normal, `C = A Aᵀ` following the actions that improved (a rank-one update
/// of an evolution path, as in CMA-ES). The landscape of eq. 10 is
/// anisotropic (the camera foreshortens one table axis, the start and end
/// terms couple the coefficients), and isotropic increments stall in its
/// valleys; increments shaped by the successful ones follow them.
#[derive(Debug, Clone)]
struct ActionShape {
    c: nalgebra::DMatrix<f64>,
    a: nalgebra::DMatrix<f64>,
    path: nalgebra::DVector<f64>,
}

impl ActionShape {
    const PATH_RATE: f64 = 0.3;
    const COV_RATE: f64 = 0.15;

    fn new(dim: usize) -> Self {
        Self {
            c: nalgebra::DMatrix::identity(dim, dim),
            a: nalgebra::DMatrix::identity(dim, dim),
            path: nalgebra::DVector::zeros(dim),
        }
    }

    fn sample(&self, step: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
        let z = nalgebra::DVector::from_fn(self.c.nrows(), |_, _| crate::synth::gauss(rng));
        (&self.a * z).iter().map(|v| step * v).collect()
    }

    fn learn(&mut self, action: &[f64], step: f64) {
        let y = nalgebra::DVector::from_iterator(action.len(), action.iter().map(|v| v / step));
        let cp = Self::PATH_RATE;
        self.path = &self.path * (1.0 - cp) + y * (cp * (2.0 - cp)).sqrt();
        let c1 = Self::COV_RATE;
        let mut next = &self.c * (1.0 - c1) + &self.path * self.path.transpose() * c1;
        // Keep the overall scale (the step size says how far) and the
        // conditioning bounded.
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
        let mut learner = TreeQLearner::default();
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
            solve(&mut TreeQLearner::default(), &mut eval, &null, &mut rng)
                .expect("robot")
                .expect("trials")
        };
        assert_eq!(run(5), run(5));
        assert_ne!(run(5).best.theta, run(6).best.theta);
    }
}

#[cfg(test)]
mod probe {
    use super::*;
    use crate::synth::table::TableObstacleOptions;
    use crate::transfer::OfflineRobot;
    use crate::transfer::continual::*;
    use crate::transfer::human::{ImageFitOptions, synthetic_image_model};
    use crate::transfer::scenario::Scenario;
    use crate::transfer::scenario::obstacle_series;
    use crate::transfer::search::{self, Context, Evaluator, Learner};
    use rand::SeedableRng;

    #[test]
    fn probe_paper_first() {
        let camera = mimic_sim::Camera::new(&mimic_sim::CameraConfig::default()).expect("camera");
        let plane_z = mimic_sim::EePlane::DEFAULT.z() + mimic_sim::Marker::default().offset;
        let model = synthetic_image_model(
            &camera,
            plane_z,
            &TableObstacleOptions::default(),
            &ImageFitOptions::default(),
        )
        .expect("model");
        let mut scenario = Scenario::with_model(model, obstacle_series(8));
        scenario.reward.constraint_weight = std::env::var("CW")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(scenario.reward.constraint_weight);
        scenario.reward.obstacle_weight = std::env::var("OW")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(scenario.reward.obstacle_weight);
        scenario.reward.smoothing_px = std::env::var("RS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(scenario.reward.smoothing_px);
        let mut cam = mimic_sim::CameraConfig::default();
        if std::env::var("NONOISE").is_ok() {
            cam.point_noise_std_px = 0.0;
        }
        let scene = mimic_sim::SceneConfig::default();
        let mut robot = OfflineRobot::new(
            crate::transfer::TrajectorySpec::new(scene.workspace.centre()),
            &mimic_sim::SimConfig::default(),
            &scene,
            &cam,
        )
        .expect("robot");
        let ws = robot.scene_config().workspace;
        let map = calibrate(&mut robot, &ws).expect("cal");
        let mut task = image_task(&scenario, &scenario.constraints[0], &map, 20).expect("task");
        if std::env::var("NOOBS").is_ok() {
            task.obstacle = None;
        }
        eprintln!("human {:?}", task.human);
        eprintln!(
            "obstacle {:?} start {:?} end {:?}",
            task.obstacle, task.start, task.end
        );
        for seed in 0..4 {
            let mut eval = Evaluator::new(&mut robot, &task, scenario.reward, 3000);
            let mut cfg = crate::transfer::qlearn::QLearnConfig::default();
            let env = |k: &str, d: f64| {
                std::env::var(k)
                    .ok()
                    .and_then(|v| v.parse().ok())
                    .unwrap_or(d)
            };
            cfg.actions_per_step = env("QN", cfg.actions_per_step as f64) as usize;
            cfg.shrink = env("QS", cfg.shrink);
            cfg.grow = env("QG", cfg.grow);
            cfg.reset_probability = env("QE", cfg.reset_probability);
            cfg.step = env("QSTEP", cfg.step);
            let mut l = TreeQLearner::new(cfg);
            l.prepare(&Context {
                constraint: scenario.constraints[0].vector(),
                map,
                hint: None,
            });
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let r = search::solve(&mut l, &mut eval, &[0.0; 10], &mut rng)
                .expect("ok")
                .expect("some");
            eprintln!(
                "seed {seed}: solved {} trials {} best {:?}",
                r.solved, r.trials, r.best.score
            );
            let refused: Vec<&str> = eval
                .history
                .iter()
                .filter_map(|t| t.refused.as_deref())
                .collect();
            eprintln!(
                "refused {} e.g. {:?}; unseen trials {}",
                refused.len(),
                refused.first(),
                eval.history.iter().filter(|t| t.score.unseen > 0).count()
            );
            eprintln!(
                "v {:?}",
                r.best
                    .image
                    .iter()
                    .map(|p| p.map(|p| [p[0].round(), p[1].round()]))
                    .collect::<Vec<_>>()
            );
            for k in (0..eval.history.len()).step_by(300) {
                let best = eval.history[..=k]
                    .iter()
                    .map(|t| t.score.reward)
                    .fold(f64::NEG_INFINITY, f64::max);
                let b = eval.history[..=k]
                    .iter()
                    .max_by(|a, b| a.score.reward.total_cmp(&b.score.reward))
                    .expect("x");
                eprint!(
                    "{k}:{best:.1} H{:.1} s{:.1} e{:.1} c{:.1} | ",
                    b.score.hausdorff_px,
                    b.score.start_error_px,
                    b.score.end_error_px,
                    b.score.clearance_px
                );
            }
            eprintln!();
        }
    }
}
