//! The paper's learner as written (§3.2.3, Fig. 15; §3.3, Fig. 22; the
//! ε-greedy choice of the Fig. 13 paragraph in §2.5): Q-learning over a tree
//! of states with an online DCS for the Q-function, the QDCS (`--mode
//! paper`). The tuned variant (moves only to improving states, adaptive step
//! size, CMA-like covariance) is [`super::tree_es`], `--mode tree-es`.
//!
//! # The algorithm
//! Fig. 15:
//!
//! ```text
//! Initialize the Q network with the initial state Θ0.
//! Θ ← Θ0
//! Repeat
//!   choose an action ΔΘ, observe Θ' = Θ + ΔΘ and reward r
//!   update online QDCS(C, Θ, ΔΘ) by adding:
//!     α[r + γ max_ΔΘ' QDCS(C, Θ', ΔΘ') - QDCS(C, Θ, ΔΘ)]
//!   Θ ← Θ'
//!   Reset Θ to Θ0 with a probability ε
//! Until Θ converges to a good solution
//! ```
//!
//! with the text around it. Here:
//!
//! - **The tree.** "The Q learning has been modified from discrete to a
//!   continuous version by representing the Q-table as a graph. The nodes
//!   represent real valued states and the edges represent actions that
//!   connect states to other states. The edges store the q-value for the
//!   state action pair. [...] In order to avoid loops we constrain this graph
//!   to be a tree." The root is `Θ0`, the start [`Learner::search`] is given:
//!   the null trajectory, or the robot memory's guess. "Initialize the Q
//!   network with the initial state Θ0" is read as: the tree starts as the one
//!   node `Θ0`; the QDCS is not reset (it is kept across constraints, since
//!   its input includes the constraint `C`).
//! - **A step** from the current state `Θ`: "we select the next state by
//!   doing n random actions and choosing the best one that has the maximum
//!   reward". `n` ([`QLearnConfig::actions_per_step`]) actions `ΔΘ ~ N(0,
//!   σ² I)` ("Actions are simply random small increments to the state
//!   vector"), `σ` = [`QLearnConfig::step`] from the null trajectory and
//!   [`QLearnConfig::warm_step`] from any other start; fixed, no step-size or
//!   covariance adaptation. Each is one trial; each becomes a node, a child of
//!   `Θ` ("whenever we reach a new state, we create a node in the graph"), and
//!   its edge's Q-value is updated once by the rule with its observed reward.
//!   So the tree holds one node per trial.
//! - **The ancestors.** Then every edge from `Θ` back to the root is updated
//!   by the same rule, the lowest first, so a new value climbs the whole path
//!   in one sweep ("We also modified the algorithm to update the Q-value of
//!   the current edge of the state and simultaneously all the Q-values of the
//!   ancestor states in order to avoid too much resetting of the current
//!   state").
//! - **The move**, ε-greedy (§2.5: "The algorithm selects a random action
//!   about 10% of the time and the action of maximum Q value the rest of the
//!   time"): with probability [`QLearnConfig::random_action_probability`]
//!   along a random one of the `n` new edges, otherwise along the new edge of
//!   maximum Q; `Θ ← Θ'` whether or not the reward improved (Fig. 15 moves
//!   unconditionally). The current state is always a leaf when a step begins,
//!   so the new edges are all of its edges. A new edge's Q-value is led by its
//!   observed reward (below), so the greedy move is the paper's "choosing the
//!   best one that has the maximum reward" up to the QDCS's estimates.
//! - **Resets.** With probability `ε` ([`QLearnConfig::reset_probability`])
//!   per step, `Θ ← Θ0`: "The algorithm resets the current state to the start
//!   state periodically in order to update the Q-values at the edges and also
//!   to branch from existing states to new subtrees." Chosen: from the root
//!   the walk follows the edges of maximum Q down the tree, without trials
//!   (each state's reward is stored; a repeated trial would spend budget on a
//!   state already known), to a state not yet stepped from, and the next step
//!   branches there: a new subtree off an existing state. The edges the walk
//!   went down are updated by that step's sweep over the ancestors, which
//!   covers the whole path from the root ("to update the Q-values at the
//!   edges"). The walk is greedy, not ε-greedy: the tree is mostly leaves
//!   (`n - 1` unchosen children per step), so with a random edge at 10 % of
//!   the nodes a walk would leave the best path about ten nodes below the
//!   root, most likely into a leaf there: a restart near the null trajectory
//!   (reasoned, not measured).
//! - **Stop** ("Until Θ converges to a good solution"): at the first trial
//!   that passes the success test — its node is the last node of the tree and
//!   ends the path from the root, so the Fig. 22 plot ends at the solution —
//!   or when the budget is used up (a normal end); a robot error is returned.
//!
//! # The Q-values
//! - **`r`** is the eq. 10 reward of `Θ'` (`Score::reward`, 0 perfect,
//!   negative otherwise): Fig. 15 observes `Θ'` "and reward `r`", and §3.3
//!   says "the new trajectory is tried out and the reward function measures
//!   the similarity to the human curve". The alternative, the improvement of
//!   `Θ'`'s reward over `Θ`'s, was measured and is worse (see below).
//! - **An edge the tree holds** has the Q-value last written to it: the
//!   update computes `Q + α [r + γ max - Q]` with `Q` the edge's value, writes
//!   it to the edge (the node's `q`, plotted in Fig. 22) and trains the QDCS
//!   one online step ([`Dcs::train_one`]) towards it at `(C, Θ, ΔΘ)`. The
//!   edge's own value is used rather than the network's output there because
//!   the DCS's delta rule moves only a fraction of the way to a target per
//!   step: its output at a just-updated edge still shows its older guess, and
//!   would rank the `n` new edges by that instead of by what was observed.
//! - **The QDCS** stands in wherever the tree holds no value: `Q` of a new
//!   edge before its first update is `QDCS(C, Θ, ΔΘ)`, and `max_ΔΘ' Q(Θ',
//!   ΔΘ')` at a leaf `Θ'` (no edges yet) is the largest QDCS value over the
//!   `2 dim` probe actions `±σ e_k` (a step of the current size along each
//!   coefficient). At a state with edges, the max is over its edges' values.
//! - **Before the QDCS has two units, or with [`QLearnConfig::use_qdcs`]
//!   false** (the ablation: Q-values live only on the tree's edges), the
//!   tree's own value stands in for both: the value of staying at the state,
//!   `u / (1 - γ)` with `u` its eq. 10 reward (the return of a state whose
//!   small actions keep the reward about where it is; for a new edge, at its
//!   parent). Zero, the usual table initialisation, would not do with
//!   rewards that are all negative: every unexplored edge would look better
//!   than every explored one and a reset would go back to the root's
//!   children (reasoned, not measured).
//! - **The QDCS's input** is `(C, Θ, ΔΘ)`, every component divided by 0.1 m
//!   (all are metres: table positions and a radius, DCT coefficients), so
//!   that a change of a coefficient weighs the same whether it is between
//!   states or an action; with a step of millimetres the `n` actions from a
//!   state fall within one unit's reach and the QDCS tells states apart. It
//!   has at most [`QLearnConfig::max_q_units`] units and otherwise the
//!   default [`DcsConfig`] (eq. 5's constant outputs over the winner and its
//!   neighbours). It is built at the first update and kept across
//!   constraints (the paper's QDCS takes `C`, so it generalises over them).
//!
//! # Measured
//! The tuning run (ignored test
//! `obstacle_tests::tuning_first_and_warm_trials`): constraint 1 of the
//! built-in 10-constraint obstacle series from the null trajectory with the
//! scenario's reward and success test and 3000 trials, then constraint 2
//! from constraint 1's solution (a warm start near a solution) with the same
//! learner, tuning seeds 1-99. Trials to the first solved trial, median / 90th
//! percentile / maximum:
//!
//! | settings | first, null start | warm start | unsolved of 99 |
//! |---|---|---|---|
//! | defaults | 1050 / 1320 / 2697 | 17 / 126 / 448 | 0 |
//! | `use_qdcs = false` (Q-values on the tree only) | 1171 / 1577 / 2018 | 16 / 70 / 141 | 0 |
//! | `r` = improvement of the reward over `Θ` | 2002 / 3000 / 3000 | 17 / 60 / 274 | 18 |
//! | `step = 0.01` | 759 / 1083 / 1943 | 22 / 86 / 268 | 0 |
//! | `random_action_probability = 0` | 912 / 1035 / 1609 | 20 / 80 / 143 | 0 |
//!
//! The field docs of [`QLearnConfig`] give the rest. The paper: 300-1500
//! trials for the first movement in simulation (370 at best on the real
//! robot), 10-30 (mean 21.4) for later ones from the robot memory's guess.
//! With the improvement as `r` the searches are slower and 18 of 99 do not
//! solve: the paper's wording (the reward of `Θ'`) is also the faster.
//!
//! **The continual run is stricter.** `--mode paper`
//! ([`super::continual::run`]) tightens the endpoint tolerance of the
//! success test to `RewardConfig::endpoint_tolerance_m` (4 mm) through the
//! robot's own map: 0.64 px at the first obstacle, against the tuning run's
//! 3 px. A fixed step must be large enough to cross from the null trajectory
//! and small enough to land within that, and trades one for the other. Measured
//! (ignored test `paper_mode_continual_statistics`, seeds 1-99, first
//! constraint only): with the defaults 80 of 99 searches solve within 3000
//! trials, median 1830 including the 4 calibration moves; with `step =
//! 0.01`, 9 of 40. Over the 10 constraints (seeds 1-20), the later ones,
//! from the memory's guess, take a median of 50 trials (90th percentile
//! 1201, mean 399) and 94 % of all constraints are solved. The step of
//! 0.006 rather than the tuning run's faster 0.01 is that trade-off
//! ([`super::tree_es`] adapts its step instead).

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use mimic_human::dcs::{Dcs, DcsConfig, InputScaling};

use super::robot::{RobotError, TrialRobot};
use super::search::{Context, Evaluator, Learner, TreeNode, robot_error};

/// Settings of the paper's tree Q-learning (`[qlearn]` in a scenario file).
///
/// "Measured" below: the tuning run of the [module docs](self) (constraint 1
/// of the obstacle series from the null trajectory, then constraint 2 from
/// its solution; tuning seeds 1-99, 3000 trials), the other settings at
/// their defaults; trials as median / 90th percentile / maximum. The
/// defaults give 1050 / 1320 / 2697 from the null trajectory and 17 / 126 /
/// 448 from the warm start.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QLearnConfig {
    /// `n`, the random actions tried (one trial each) from the current state
    /// per step. Default 5 (measured: 4 gives 998 / 1277 / 2126, 6 gives
    /// 1118 / 1309 / 2903, 8 gives 1327 / 1560 / 2021; 4 and 5 are within
    /// the seeds' noise).
    pub actions_per_step: usize,
    /// Standard deviation of an action per DCT coefficient, metres, for a
    /// search from the null trajectory. Fixed: the paper's actions are "simply
    /// random small increments to the state vector". Default 0.006 (measured:
    /// 0.005 gives 1211 / 1468 / 2190, 0.008 gives 878 / 1198 / 1568, 0.01
    /// gives 759 / 1083 / 1943; but under the stricter endpoint test of the
    /// continual run, see the module docs, 0.01 solves the first constraint on
    /// 9 of 40 seeds and 0.006 on 80 of 99: a fixed step has to be small
    /// enough to land within 4 mm).
    pub step: f64,
    /// The same for a search from a warm start (a start that is not the null
    /// trajectory: the robot memory's guess, already near a solution), metres.
    /// Default 0.003 (measured, warm start: 0.0015 gives 30 / 365 / 1551,
    /// 0.003 gives 17 / 126 / 448, 0.005 gives 13 / 60 / 211; but in the
    /// continual run over the 10 constraints, seeds 1-20, whose endpoint test
    /// is stricter, the later constraints from the memory's guess take a
    /// median of 27.5 trials with 0.002, 50 with 0.003 and 176.5 with 0.005).
    pub warm_step: f64,
    /// Probability that a move goes along a random one of the `n` new edges
    /// instead of the one of maximum Q. Default 0.1, the paper's (the Fig. 13
    /// paragraph: "selects a random action about 10% of the time and the
    /// action of maximum Q value the rest of the time"); measured, 0 (always
    /// the maximum) gives 912 / 1035 / 1609, faster: the random moves are
    /// exploration the tree's branching already does.
    pub random_action_probability: f64,
    /// `ε` of Fig. 15, the probability per step of a reset of the current
    /// state to the start state. Default 0.05 (measured: 0 gives 1043 / 1265
    /// / 1593, 0.02 gives 1059 / 1445 / 3000 with one seed unsolved, 0.1
    /// gives 1052 / 1273 / 2481: little effect, since the greedy walk from
    /// the root mostly returns to the frontier of the best path).
    pub reset_probability: f64,
    /// `α`, the learning rate of the Q update, in (0, 1]. Default 0.8
    /// (measured: 1 gives 1042 / 1296 / 2322, α 0.5 with γ 0.9 gives 1286 /
    /// 1468 / 1732; a small α leaves more of the QDCS's first estimate in a
    /// new edge's value, which ranks the `n` new edges by the network's noise
    /// rather than their rewards).
    pub learning_rate: f64,
    /// `γ`, the discount, in [0, 0.999]. Default 0.8 (measured: 0.7 gives
    /// 1084 / 1480 / 3000 with one seed unsolved, 0.9 gives 1103 / 1320 /
    /// 1455).
    pub discount: f64,
    /// Upper bound on the QDCS's units. Default 200, the paper's (§2.5: "The
    /// QDCS was set to an upper bound of 200 neurons").
    pub max_q_units: usize,
    /// Whether the Q-function is the QDCS (the paper's). `false` is the
    /// ablation in which Q-values live only on the tree's edges (see the
    /// [module docs](self)); measured, it gives 1171 / 1577 / 2018 from the
    /// null trajectory and 16 / 70 / 141 from the warm start. Default true.
    pub use_qdcs: bool,
}

impl Default for QLearnConfig {
    fn default() -> Self {
        Self {
            actions_per_step: 5,
            step: 0.006,
            warm_step: 0.003,
            random_action_probability: 0.1,
            reset_probability: 0.05,
            learning_rate: 0.8,
            discount: 0.8,
            max_q_units: 200,
            use_qdcs: true,
        }
    }
}

impl QLearnConfig {
    /// Checks every value, naming the first bad one as `qlearn.<field>`.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=1000).contains(&self.actions_per_step) {
            return Err(format!(
                "qlearn.actions_per_step = {} is not in 1..=1000",
                self.actions_per_step
            ));
        }
        for (name, v) in [("step", self.step), ("warm_step", self.warm_step)] {
            if !(v.is_finite() && v > 0.0 && v <= 10.0) {
                return Err(format!("qlearn.{name} = {v} is not in (0, 10] m"));
            }
        }
        for (name, v) in [
            ("random_action_probability", self.random_action_probability),
            ("reset_probability", self.reset_probability),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("qlearn.{name} = {v} is not in [0, 1]"));
            }
        }
        if !(self.learning_rate > 0.0 && self.learning_rate <= 1.0) {
            return Err(format!(
                "qlearn.learning_rate = {} is not in (0, 1]",
                self.learning_rate
            ));
        }
        if !(0.0..=MAX_DISCOUNT).contains(&self.discount) {
            return Err(format!(
                "qlearn.discount = {} is not in [0, {MAX_DISCOUNT}]",
                self.discount
            ));
        }
        if !(2..=mimic_human::dcs::MAX_UNITS).contains(&self.max_q_units) {
            return Err(format!(
                "qlearn.max_q_units = {} is not in 2..={}",
                self.max_q_units,
                mimic_human::dcs::MAX_UNITS
            ));
        }
        Ok(())
    }
}

/// Largest discount: a leaf's value is estimated as `u / (1 - γ)` (see the
/// module docs), which must stay finite.
const MAX_DISCOUNT: f64 = 0.999;

/// Scale of every component of the QDCS input, metres: the constraint
/// vector (table positions and a radius), the state `Θ` and the action `ΔΘ`
/// (DCT coefficients) are all metres, and one scale keeps their distances
/// comparable (a change of a coefficient by 1 cm is as far whether it is a
/// difference of states or an action). 0.1 m: a search's states span a few
/// units, neighbouring constraints are a fraction of one apart, and the `n`
/// actions from a state (millimetres per coefficient) a small fraction of
/// one, so the QDCS generalises over nearby actions and tells states apart.
/// Measured (tuning run, seeds 1-20): scaling the action part by the step
/// instead (each action about one unit per coefficient) makes the QDCS
/// resolve the random actions rather than the states and leaves 17 of 20
/// first searches unsolved in 3000 trials; by 4x the step (0.024 m), median
/// 1324.5 trials from the null trajectory; by 0.1 m, 1059.5.
const INPUT_SCALE_M: f64 = 0.1;

/// Which immediate reward `r` the update uses. Not a setting: the paper's is
/// [`ImmediateReward::Eq10`]; the other is kept to measure against (module
/// docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ImmediateReward {
    /// `r` = the eq. 10 reward of `Θ'`.
    Eq10,
    /// `r` = the eq. 10 reward of `Θ'` minus that of `Θ` (measured in tests
    /// only).
    #[cfg_attr(not(test), allow(dead_code))]
    Improvement,
}

#[cfg(test)]
thread_local! {
    /// Tests' override of the immediate reward of learners made on this
    /// thread (to measure the alternative through the whole continual run).
    static TEST_IMMEDIATE: std::cell::Cell<Option<ImmediateReward>> =
        const { std::cell::Cell::new(None) };
}

/// The immediate reward of a new learner: the paper's, unless a test says
/// otherwise.
fn default_immediate() -> ImmediateReward {
    #[cfg(test)]
    if let Some(i) = TEST_IMMEDIATE.with(std::cell::Cell::get) {
        return i;
    }
    ImmediateReward::Eq10
}

#[derive(Debug, Clone)]
struct Node {
    theta: Vec<f64>,
    parent: Option<usize>,
    /// The action `ΔΘ` from the parent (zero for the root).
    action: Vec<f64>,
    /// The eq. 10 reward of the trial of `theta`.
    reward: f64,
    /// The Q-value of the edge from the parent into this node (0 for the
    /// root).
    q: f64,
    children: Vec<usize>,
}

/// The paper's tree Q-learning with a QDCS (see the [module docs](self)).
#[derive(Debug)]
pub struct TreeQLearner {
    config: QLearnConfig,
    constraint: Vec<f64>,
    /// The QDCS over `(C, Θ, ΔΘ)`; built at its first update (its input size
    /// depends on the constraint and parameter sizes) and kept across
    /// constraints, as the paper's Q network, whose input includes `C`, is.
    qdcs: Option<Dcs>,
    immediate: ImmediateReward,
}

impl TreeQLearner {
    /// A learner with these settings (check them with
    /// [`QLearnConfig::validate`]).
    pub fn new(config: QLearnConfig) -> Self {
        Self {
            config,
            constraint: Vec::new(),
            qdcs: None,
            immediate: default_immediate(),
        }
    }

    /// Units in the QDCS (0 before the first update or with `use_qdcs`
    /// false).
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

    /// The QDCS's value of `(C, theta, action)`, once it has two units.
    fn q_predict(&self, theta: &[f64], action: &[f64]) -> Option<f64> {
        if !self.config.use_qdcs {
            return None;
        }
        let net = self.qdcs.as_ref()?;
        if net.len() < 2 || net.input_dim() != self.constraint.len() + theta.len() + action.len() {
            return None;
        }
        net.predict(&self.q_input(theta, action))
            .ok()
            .and_then(|y| y.first().copied())
            .filter(|q| q.is_finite())
    }

    /// One online step of the QDCS towards `q` at `(C, theta, action)`.
    fn q_train(&mut self, theta: &[f64], action: &[f64], q: f64) {
        if !self.config.use_qdcs || !q.is_finite() {
            return;
        }
        let dim = self.constraint.len() + theta.len() + action.len();
        if self.qdcs.as_ref().is_none_or(|n| n.input_dim() != dim) {
            let scale = vec![INPUT_SCALE_M; dim];
            let config = DcsConfig {
                max_units: self.config.max_q_units,
                ..DcsConfig::default()
            };
            self.qdcs = InputScaling::new(vec![0.0; dim], scale)
                .and_then(|s| Dcs::new_online_scaled(s, 1, config))
                .ok();
        }
        let x = self.q_input(theta, action);
        if let Some(net) = self.qdcs.as_mut() {
            // A failed step (a non-finite input) leaves the network as it was.
            let _ = net.train_one(&x, &[q]);
        }
    }

    /// The immediate reward `u` of staying at a state of eq. 10 reward
    /// `reward`: the reward itself, or no improvement.
    fn stay_reward(&self, reward: f64) -> f64 {
        match self.immediate {
            ImmediateReward::Eq10 => reward,
            ImmediateReward::Improvement => 0.0,
        }
    }

    /// The value of staying at a state for ever, `u / (1 - γ)`: the tree's
    /// own estimate of a Q-value it holds no edge for.
    fn stay_value(&self, reward: f64) -> f64 {
        self.stay_reward(reward) / (1.0 - self.config.discount)
    }

    /// `r` of the edge into `child`.
    fn reward_of(&self, nodes: &[Node], child: usize) -> f64 {
        let r = nodes[child].reward;
        match (self.immediate, nodes[child].parent) {
            (ImmediateReward::Improvement, Some(p)) => r - nodes[p].reward,
            _ => r,
        }
    }

    /// `max_ΔΘ' Q(C, Θ', ΔΘ')` at node `i`: the best Q-value of its edges; at
    /// a leaf the QDCS's best value over the probe actions `±σ e_k`, or,
    /// without the QDCS (or before it has two units), the value of staying.
    fn max_next(&self, nodes: &[Node], i: usize, sigma: f64) -> f64 {
        let node = &nodes[i];
        if !node.children.is_empty() {
            return node
                .children
                .iter()
                .map(|&c| nodes[c].q)
                .fold(f64::NEG_INFINITY, f64::max);
        }
        let mut probe = vec![0.0; node.theta.len()];
        let mut best: Option<f64> = None;
        for k in 0..probe.len() {
            for s in [sigma, -sigma] {
                probe[k] = s;
                if let Some(q) = self.q_predict(&node.theta, &probe) {
                    best = Some(best.map_or(q, |b| b.max(q)));
                }
            }
            probe[k] = 0.0;
        }
        best.unwrap_or_else(|| self.stay_value(node.reward))
    }

    /// The Fig. 15 update of the edge into `child`:
    /// `Q += α [r + γ max Q(Θ', ·) - Q]`, written to the edge and, as one
    /// online step, to the QDCS. `fresh`: the edge has no value yet, so its
    /// `Q` before the update is the QDCS's (or the value of staying at the
    /// parent).
    fn update_edge(&mut self, nodes: &mut [Node], child: usize, fresh: bool, sigma: f64) {
        let Some(parent) = nodes[child].parent else {
            return;
        };
        let (alpha, gamma) = (self.config.learning_rate, self.config.discount);
        let q_old = if fresh {
            self.q_predict(&nodes[parent].theta, &nodes[child].action)
                .unwrap_or_else(|| self.stay_value(nodes[parent].reward))
        } else {
            nodes[child].q
        };
        let target = self.reward_of(nodes, child) + gamma * self.max_next(nodes, child, sigma);
        let q = q_old + alpha * (target - q_old);
        nodes[child].q = q;
        self.q_train(&nodes[parent].theta, &nodes[child].action, q);
    }

    /// The paper's modification: the edge into `node` and every edge above it
    /// to the root are updated, the lowest first.
    fn update_ancestors(&mut self, nodes: &mut [Node], node: usize, sigma: f64) {
        let mut i = node;
        while let Some(p) = nodes[i].parent {
            self.update_edge(nodes, i, false, sigma);
            i = p;
        }
    }

    /// After a reset to the start state: the walk down the tree along the
    /// edges of maximum Q to a state not yet stepped from.
    fn descend(nodes: &[Node]) -> usize {
        let mut i = 0;
        while let Some(best) = argmax(nodes[i].children.iter().map(|&c| nodes[c].q)) {
            i = nodes[i].children[best];
        }
        i
    }
}

/// The index of the largest value (the first of equals), `None` if empty.
fn argmax(values: impl Iterator<Item = f64>) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, v) in values.enumerate() {
        if best.is_none_or(|(_, b)| v.total_cmp(&b).is_gt()) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}

/// The ε-greedy choice among edges of Q-values `qs` (the Fig. 13 paragraph):
/// with probability `p_random` a uniformly random one, otherwise the one of
/// maximum Q. `None` if there are none.
fn choose_edge(qs: &[f64], p_random: f64, rng: &mut ChaCha8Rng) -> Option<usize> {
    if qs.is_empty() {
        return None;
    }
    if p_random > 0.0 && rng.random::<f64>() < p_random {
        return Some(rng.random_range(0..qs.len()));
    }
    argmax(qs.iter().copied())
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
        }];
        let warm = start.iter().any(|&x| x != 0.0);
        let sigma = if warm {
            self.config.warm_step
        } else {
            self.config.step
        };
        let mut current = 0;
        let result = 'search: loop {
            if eval.solved() {
                break Ok(());
            }
            // n random small actions from Θ, one trial each; each becomes an
            // edge of Θ and is updated with its observed reward.
            for _ in 0..self.config.actions_per_step {
                let action: Vec<f64> = (0..start.len())
                    .map(|_| sigma * mimic_human::synth::gauss(rng))
                    .collect();
                let theta: Vec<f64> = nodes[current]
                    .theta
                    .iter()
                    .zip(&action)
                    .map(|(a, b)| a + b)
                    .collect();
                let (reward, solved) = match eval.try_theta(&theta) {
                    Ok(t) => (t.score.reward, t.score.solved),
                    Err(stop) => break 'search robot_error(stop),
                };
                nodes.push(Node {
                    theta,
                    parent: Some(current),
                    action,
                    reward,
                    q: 0.0,
                    children: Vec::new(),
                });
                let child = nodes.len() - 1;
                nodes[current].children.push(child);
                self.update_edge(&mut nodes, child, true, sigma);
                if solved {
                    // The solution ends the path: Θ ← Θ' and stop.
                    self.update_ancestors(&mut nodes, current, sigma);
                    break 'search Ok(());
                }
            }
            self.update_ancestors(&mut nodes, current, sigma);
            // The move, ε-greedy over the new edges, whether or not it
            // improves the reward.
            let qs: Vec<f64> = nodes[current]
                .children
                .iter()
                .map(|&c| nodes[c].q)
                .collect();
            if let Some(k) = choose_edge(&qs, self.config.random_action_probability, rng) {
                current = nodes[current].children[k];
            }
            if rng.random::<f64>() < self.config.reset_probability {
                current = Self::descend(&nodes);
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

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::transfer::OfflineRobot;
    use crate::transfer::reward::{ImageTask, RewardConfig};
    use crate::transfer::robot::TrialOutcome;
    use crate::transfer::search::{SolveResult, solve};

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

    fn solve_reach(
        learner: &mut TreeQLearner,
        start: Option<&[f64]>,
        budget: usize,
        seed: u64,
    ) -> SolveResult {
        let task = task_of(&reach());
        let mut robot = OfflineRobot::with_defaults(None).expect("robot");
        let null = robot.spec().null();
        let start = start.map_or(null, <[f64]>::to_vec);
        let mut eval = Evaluator::new(&mut robot, &task, RewardConfig::default(), budget);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        solve(learner, &mut eval, &start, &mut rng)
            .expect("robot")
            .expect("trials")
    }

    /// The tree is a tree, root first, and a solved search ends its path at
    /// the solving trial: the last node.
    fn check_tree(result: &SolveResult) {
        let tree = &result.tree;
        assert!(tree[0].parent.is_none());
        for (i, n) in tree.iter().enumerate().skip(1) {
            let p = n.parent.expect("a parent");
            assert!(p < i, "node {i}'s parent {p}");
        }
        // One node per trial: the root and every action tried.
        assert_eq!(tree.len(), result.trials);
        if result.solved {
            assert_eq!(result.best_node, Some(tree.len() - 1));
            assert_eq!(tree[tree.len() - 1].theta, result.best.theta);
        }
    }

    #[test]
    fn tree_q_learning_solves_a_reach_from_the_null_trajectory() {
        let mut learner = TreeQLearner::default();
        let result = solve_reach(&mut learner, None, 3000, 3);
        assert!(
            result.solved,
            "best {:?} after {}",
            result.best.score, result.trials
        );
        eprintln!(
            "solved after {} trials, {} QDCS units",
            result.trials,
            learner.q_units()
        );
        check_tree(&result);
        assert!((2..=200).contains(&learner.q_units()));
    }

    #[test]
    fn without_the_qdcs_the_tree_alone_still_solves_the_reach() {
        let mut learner = TreeQLearner::new(QLearnConfig {
            use_qdcs: false,
            ..QLearnConfig::default()
        });
        let result = solve_reach(&mut learner, None, 3000, 3);
        assert!(
            result.solved,
            "best {:?} after {}",
            result.best.score, result.trials
        );
        eprintln!("tree only: solved after {} trials", result.trials);
        check_tree(&result);
        assert_eq!(learner.q_units(), 0);
    }

    #[test]
    fn a_warm_start_near_the_solution_is_solved_with_the_warm_step() {
        let near: Vec<f64> = reach()
            .iter()
            .enumerate()
            .map(|(k, v)| v + if k % 2 == 0 { 0.004 } else { -0.004 })
            .collect();
        let mut learner = TreeQLearner::default();
        let result = solve_reach(&mut learner, Some(&near), 3000, 8);
        assert!(result.solved, "best {:?}", result.best.score);
        check_tree(&result);
        // Every action is of the warm step's size.
        let spread = result
            .tree
            .iter()
            .skip(1)
            .flat_map(|n| {
                let p = &result.tree[n.parent.expect("parent")].theta;
                n.theta.iter().zip(p).map(|(a, b)| (a - b).abs())
            })
            .fold(0.0, f64::max);
        let warm = QLearnConfig::default().warm_step;
        assert!(spread < 6.0 * warm, "largest action component {spread}");
    }

    #[test]
    fn the_qdcs_keeps_to_its_unit_bound() {
        let mut learner = TreeQLearner::new(QLearnConfig {
            max_q_units: 5,
            ..QLearnConfig::default()
        });
        let _ = solve_reach(&mut learner, None, 600, 2);
        assert!(
            (2..=5).contains(&learner.q_units()),
            "{}",
            learner.q_units()
        );
    }

    #[test]
    fn the_same_seed_gives_the_same_search() {
        let run = |seed| solve_reach(&mut TreeQLearner::default(), None, 150, seed);
        assert_eq!(run(5), run(5));
        assert_ne!(run(5).best.theta, run(6).best.theta);
    }

    #[test]
    fn with_no_random_actions_the_move_takes_the_edge_of_maximum_q() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for trial in 0..500 {
            let n = 1 + trial % 7;
            let qs: Vec<f64> = (0..n).map(|_| rng.random_range(-10.0..10.0)).collect();
            let best = (0..n)
                .max_by(|&a, &b| qs[a].total_cmp(&qs[b]))
                .expect("non-empty");
            assert_eq!(choose_edge(&qs, 0.0, &mut rng), Some(best), "{qs:?}");
        }
        assert_eq!(choose_edge(&[], 0.0, &mut rng), None);
        // With p = 1 every edge is taken now and then; with p = 0.1 the
        // random choice is about 10 % of the moves (9/10 of them land
        // elsewhere than the best of 4).
        let qs = [0.0, 3.0, 1.0, 2.0];
        let mut seen = [0usize; 4];
        for _ in 0..4000 {
            seen[choose_edge(&qs, 1.0, &mut rng).expect("edge")] += 1;
        }
        assert!(seen.iter().all(|&s| s > 800), "{seen:?}");
        let other = (0..10_000)
            .filter(|_| choose_edge(&qs, 0.1, &mut rng) != Some(1))
            .count();
        assert!((550..950).contains(&other), "{other}");
    }

    #[test]
    fn the_walk_after_a_reset_follows_the_edges_of_maximum_q_to_a_leaf() {
        let node = |parent, q| Node {
            theta: vec![0.0],
            parent,
            action: vec![0.0],
            reward: 0.0,
            q,
            children: Vec::new(),
        };
        let mut nodes = vec![
            node(None, 0.0),
            node(Some(0), -5.0),
            node(Some(0), -2.0),
            node(Some(2), -9.0),
            node(Some(2), -1.0),
        ];
        nodes[0].children = vec![1, 2];
        nodes[2].children = vec![3, 4];
        assert_eq!(TreeQLearner::descend(&nodes), 4);
    }

    #[test]
    fn validate_names_the_bad_field() {
        assert_eq!(QLearnConfig::default().validate(), Ok(()));
        let bad = [
            (
                QLearnConfig {
                    actions_per_step: 0,
                    ..QLearnConfig::default()
                },
                "qlearn.actions_per_step",
            ),
            (
                QLearnConfig {
                    step: 0.0,
                    ..QLearnConfig::default()
                },
                "qlearn.step",
            ),
            (
                QLearnConfig {
                    warm_step: f64::NAN,
                    ..QLearnConfig::default()
                },
                "qlearn.warm_step",
            ),
            (
                QLearnConfig {
                    random_action_probability: 1.5,
                    ..QLearnConfig::default()
                },
                "qlearn.random_action_probability",
            ),
            (
                QLearnConfig {
                    reset_probability: -0.1,
                    ..QLearnConfig::default()
                },
                "qlearn.reset_probability",
            ),
            (
                QLearnConfig {
                    learning_rate: 0.0,
                    ..QLearnConfig::default()
                },
                "qlearn.learning_rate",
            ),
            (
                QLearnConfig {
                    discount: 1.0,
                    ..QLearnConfig::default()
                },
                "qlearn.discount",
            ),
            (
                QLearnConfig {
                    max_q_units: 1,
                    ..QLearnConfig::default()
                },
                "qlearn.max_q_units",
            ),
        ];
        for (config, field) in bad {
            let e = config.validate().expect_err(field);
            assert!(e.starts_with(&format!("{field} =")), "{e}");
        }
        // Unknown fields are refused; missing ones take their defaults.
        assert!(toml::from_str::<QLearnConfig>("min_step = 0.1").is_err());
        let c: QLearnConfig = toml::from_str("use_qdcs = false").expect("toml");
        assert!(!c.use_qdcs && c.step == QLearnConfig::default().step);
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

    /// Constraint `index` of the obstacle series, as the robot sees it.
    fn task(scenario: &Scenario, robot: &mut OfflineRobot, index: usize) -> (ImageTask, Context) {
        let ws = robot.scene_config().workspace;
        let map = calibrate(robot, &ws).expect("calibration");
        let c = &scenario.constraints[index];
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

    /// Solves constraint `index` of `scenario` from `start` (the null
    /// trajectory if `None`) with `learner`.
    fn search(
        scenario: &Scenario,
        learner: &mut TreeQLearner,
        index: usize,
        start: Option<&[f64]>,
        seed: u64,
    ) -> SolveResult {
        let mut robot = OfflineRobot::with_defaults(None).expect("robot");
        let (task, context) = task(scenario, &mut robot, index);
        let start = start.map_or_else(|| robot.spec().null(), <[f64]>::to_vec);
        let mut eval = Evaluator::new(&mut robot, &task, scenario.reward, scenario.max_trials);
        learner.prepare(&context);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        solve(learner, &mut eval, &start, &mut rng)
            .expect("robot")
            .expect("trials")
    }

    fn search_first(seed: u64) -> (SolveResult, usize) {
        let scenario = scenario(10);
        let mut learner = TreeQLearner::new(scenario.qlearn);
        let result = search(&scenario, &mut learner, 0, None, seed);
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
        assert!((2..=200).contains(&units), "{units} QDCS units");
        for (i, n) in result.tree.iter().enumerate() {
            assert!(n.parent.is_none_or(|p| p < i));
        }
        assert_eq!(result.best_node, Some(result.tree.len() - 1));
    }

    #[test]
    fn the_obstacle_search_is_deterministic_for_a_seed() {
        let (a, _) = search_first(4);
        let (b, _) = search_first(4);
        assert_eq!(a, b);
    }

    /// `QLEARN_REWARD=improvement` measures the other immediate reward: set
    /// for the learners this thread makes.
    fn immediate_from_env() -> ImmediateReward {
        let immediate = match std::env::var("QLEARN_REWARD").as_deref() {
            Ok("improvement") => ImmediateReward::Improvement,
            _ => ImmediateReward::Eq10,
        };
        TEST_IMMEDIATE.with(|c| c.set(Some(immediate)));
        immediate
    }

    /// Median, 90th percentile (nearest rank) and maximum.
    fn stats(values: &[usize]) -> (f64, usize, usize) {
        let mut v = values.to_vec();
        v.sort_unstable();
        if v.is_empty() {
            return (f64::NAN, 0, 0);
        }
        let n = v.len();
        let median = (v[(n - 1) / 2] + v[n / 2]) as f64 / 2.0;
        let p90 = v[((9 * n).div_ceil(10)).max(1) - 1];
        (median, p90, v[n - 1])
    }

    /// The tuning run: for each seed (tuning seeds only, 1-99), constraint 1
    /// of the obstacle series from the null trajectory, then constraint 2
    /// from constraint 1's solution (a warm start near a solution), the
    /// same learner (its QDCS kept). Settings from `QLEARN_TUNE` (TOML of
    /// `QLearnConfig` fields, default none), seeds from `QLEARN_SEEDS`
    /// (`first-last`, default 1-99), `QLEARN_REWARD=improvement` for the
    /// other immediate reward.
    #[test]
    #[ignore = "tuning statistics over seeds 1-99, minutes"]
    fn tuning_first_and_warm_trials() {
        let scenario = scenario(10);
        let config: QLearnConfig =
            toml::from_str(&std::env::var("QLEARN_TUNE").unwrap_or_default()).expect("QLEARN_TUNE");
        config.validate().expect("config");
        let seeds = std::env::var("QLEARN_SEEDS").unwrap_or_else(|_| "1-99".into());
        let (lo, hi) = seeds.split_once('-').expect("first-last");
        let (lo, hi): (u64, u64) = (lo.parse().expect("first"), hi.parse().expect("last"));
        assert!(hi < 1000, "tuning seeds are below 1000");
        let immediate = immediate_from_env();
        eprintln!("{config:?} {immediate:?} seeds {lo}-{hi}");
        let started = std::time::Instant::now();
        let (mut first, mut warm, mut unsolved) = (Vec::new(), Vec::new(), 0);
        for seed in lo..=hi {
            let mut learner = TreeQLearner::new(config);
            let a = search(&scenario, &mut learner, 0, None, seed);
            first.push(a.trials);
            let mut line = format!("seed {seed}: first {} {}", a.trials, a.solved);
            if a.solved {
                let b = search(&scenario, &mut learner, 1, Some(&a.best.theta), seed);
                warm.push(b.trials);
                line += &format!(", warm {} {}", b.trials, b.solved);
                unsolved += usize::from(!b.solved);
            } else {
                unsolved += 1;
            }
            eprintln!("{line}, {} units", learner.q_units());
        }
        let (m, p, x) = stats(&first);
        let (wm, wp, wx) = stats(&warm);
        eprintln!(
            "first: median {m} p90 {p} max {x}; warm: median {wm} p90 {wp} max {wx}; \
             unsolved {unsolved}; {:.0} s",
            started.elapsed().as_secs_f64()
        );
    }

    /// The continual run of `--mode paper` over the 10-constraint series (its
    /// first `QLEARN_COUNT`, default all): the later constraints start from
    /// the robot memory's guess. Seeds from `QLEARN_SEEDS`, default 1-20.
    #[test]
    #[ignore = "statistics over seeds, minutes"]
    fn paper_mode_continual_statistics() {
        let mut scenario = scenario(10);
        if let Ok(k) = std::env::var("QLEARN_COUNT") {
            scenario
                .constraints
                .truncate(k.parse().expect("QLEARN_COUNT"));
        }
        scenario.qlearn =
            toml::from_str(&std::env::var("QLEARN_TUNE").unwrap_or_default()).expect("QLEARN_TUNE");
        let seeds = std::env::var("QLEARN_SEEDS").unwrap_or_else(|_| "1-20".into());
        let (lo, hi) = seeds.split_once('-').expect("first-last");
        let (lo, hi): (u64, u64) = (lo.parse().expect("first"), hi.parse().expect("last"));
        assert!(hi < 1000, "tuning seeds are below 1000");
        let immediate = immediate_from_env();
        eprintln!("{:?} {immediate:?} seeds {lo}-{hi}", scenario.qlearn);
        let (mut firsts, mut later, mut solved) = (Vec::new(), Vec::new(), 0.0);
        for seed in lo..=hi {
            let mut robot = OfflineRobot::with_defaults(None).expect("robot");
            let ws = robot.scene_config().workspace;
            let options = RunOptions {
                mode: Mode::Paper,
                seed,
            };
            let out = run(&mut robot, &scenario, &ws, &options, None, &mut |_| {}).expect("run");
            let s = out.report.summary;
            let trials: Vec<usize> = out.report.constraints.iter().map(|c| c.trials).collect();
            eprintln!("seed {seed}: {trials:?}");
            firsts.push(s.first_trials);
            later.extend_from_slice(trials.get(1..).unwrap_or_default());
            solved += s.solved_fraction;
        }
        let (m, p, x) = stats(&firsts);
        let (lm, lp, lx) = stats(&later);
        let mean = later.iter().sum::<usize>() as f64 / later.len().max(1) as f64;
        eprintln!(
            "first (4 calibration moves included): median {m} p90 {p} max {x}; \
             later: median {lm} p90 {lp} max {lx} mean {mean:.1}; solved {:.3}",
            solved / (hi - lo + 1) as f64
        );
    }
}
