//! The default learner: it also uses *what it saw*. Every trial shows the
//! marker's image path, not just a reward, so the learner keeps a local linear
//! model of how the coefficients move the image path, the image Jacobian
//! `J = ∂v/∂θ` (`2N x 2m`), and proposes near-solutions by a damped
//! Gauss-Newton step on the task; the tree search refines around the best
//! when a proposal does not improve.
//!
//! - The first Jacobian comes from the robot's own four-corner map (fitted to
//!   its calibration moves): `∂v_i/∂θ = ∂H/∂p (p_i) · B_i` with `B` the DCT
//!   basis. Without a start guess, the first proposal is the least-squares fit
//!   of the human path mapped into the table by that map.
//! - After every trial the Jacobian is corrected by Broyden's update from the
//!   observed change of the image path, so lens distortion and anything else
//!   the map misses are learnt from the robot's own observations.
//! - The first trial is the start the continual loop chose among its
//!   candidates (this learner's own map proposal, the robot memory's guess,
//!   remembered neighbours placed on the new endpoints, a Gauss-Newton step
//!   from a nearby remembered solution: [`hint_proposal`]), each scored by the
//!   map's predicted reward before any trial. When it came from a nearby
//!   remembered solution, that solution's learnt Jacobian ([`Hint`]) is the
//!   first Jacobian.
//! - The step minimises the time-aligned distance to the human path, with the
//!   start and end points weighted up and the obstacle circle as a linearised
//!   hinge, plus a Levenberg-Marquardt damping that grows when a step fails.

use nalgebra::{DMatrix, DVector};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::perception::FourCornerMap;

use super::TrajectorySpec;
use super::reward::{self, ImageTask, ShapeMeasure};
use super::robot::{RobotError, TrialRobot};
use super::search::{Context, Evaluator, Hint, Learner, TreeNode, robot_error};

/// Settings of the default learner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EngineeredConfig {
    /// Weight of the start and end point residuals against one way point's.
    /// Default 10.
    pub endpoint_weight: f64,
    /// Weight of the obstacle hinge rows. Default 10.
    pub obstacle_weight: f64,
    /// Pixels beyond the obstacle circle the proposals aim to keep. Default 4.
    pub obstacle_margin_px: f64,
    /// Initial Levenberg-Marquardt damping, relative to the mean diagonal of
    /// `JᵀJ`. Default 1e-4.
    pub damping: f64,
    /// Proposals that fail in a row before random refinement. Default 3.
    pub failures_before_random: usize,
    /// Standard deviation of a random refinement, relative to the step the
    /// remaining error needs, per coefficient. Default 0.3.
    pub random_scale: f64,
}

impl Default for EngineeredConfig {
    fn default() -> Self {
        Self {
            endpoint_weight: 10.0,
            obstacle_weight: 10.0,
            obstacle_margin_px: 4.0,
            damping: 1e-4,
            failures_before_random: 3,
            random_scale: 0.3,
        }
    }
}

/// The default learner (see the [module docs](self)).
#[derive(Debug, Default)]
pub struct JacobianLearner {
    config: EngineeredConfig,
    map: Option<FourCornerMap>,
    hint: Option<Hint>,
    /// The Jacobian at the end of the last search, for the robot memory.
    last_jacobian: Option<DMatrix<f64>>,
}

impl JacobianLearner {
    /// A learner with these settings.
    pub fn new(config: EngineeredConfig) -> Self {
        Self {
            config,
            ..Self::default()
        }
    }

    /// The image Jacobian at the end of the last search, row-major (see
    /// [`Hint::jacobian`]).
    pub fn last_jacobian(&self) -> Option<Vec<f64>> {
        self.last_jacobian.as_ref().map(row_major)
    }
}

/// `m` row-major.
pub fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let mut out = Vec::with_capacity(m.len());
    for r in 0..m.nrows() {
        for c in 0..m.ncols() {
            out.push(m[(r, c)]);
        }
    }
    out
}

/// The derivative of `map` at table point `p`, pixels per metre, by central
/// differences: `d[r][c]` is `∂(u, v)[r] / ∂(x, y)[c]` (`None` where a nearby
/// point does not map).
pub fn map_derivative(map: &FourCornerMap, p: [f64; 2]) -> Option<[[f64; 2]; 2]> {
    let h = 1e-4;
    let at = |dx: f64, dy: f64| map.to_image([p[0] + dx, p[1] + dy]);
    let (xp, xm, yp, ym) = (at(h, 0.0)?, at(-h, 0.0)?, at(0.0, h)?, at(0.0, -h)?);
    Some([
        [(xp[0] - xm[0]) / (2.0 * h), (yp[0] - ym[0]) / (2.0 * h)],
        [(xp[1] - xm[1]) / (2.0 * h), (yp[1] - ym[1]) / (2.0 * h)],
    ])
}

/// The image Jacobian the four-corner map predicts at `theta`.
pub fn map_jacobian(spec: &TrajectorySpec, map: &FourCornerMap, theta: &[f64]) -> DMatrix<f64> {
    let (m, n) = (spec.coefficients, spec.waypoints);
    let basis = spec.basis();
    let points = spec.decode(theta);
    let mut j = DMatrix::zeros(2 * n, 2 * m);
    for (i, p) in points.iter().enumerate() {
        let Some(d) = map_derivative(map, *p) else {
            continue;
        };
        for k in 0..m {
            let b = basis[i][k];
            j[(2 * i, k)] = d[0][0] * b;
            j[(2 * i, m + k)] = d[0][1] * b;
            j[(2 * i + 1, k)] = d[1][0] * b;
            j[(2 * i + 1, m + k)] = d[1][1] * b;
        }
    }
    j
}

/// The image path the four-corner map predicts for `theta` (`None` where a
/// point does not map).
pub fn map_image(
    spec: &TrajectorySpec,
    map: &FourCornerMap,
    theta: &[f64],
) -> Vec<Option<[f64; 2]>> {
    spec.decode(theta)
        .into_iter()
        .map(|p| map.to_image(p))
        .collect()
}

/// One damped Gauss-Newton step from `theta`, whose image path is `v` (`None`:
/// unseen, predicted as missing), toward `task` under the linear model `j`.
fn gauss_newton_step(
    config: &EngineeredConfig,
    task: &ImageTask,
    v: &[Option<[f64; 2]>],
    j: &DMatrix<f64>,
    lambda: f64,
    retime: bool,
) -> Option<DVector<f64>> {
    let n = task.human.len();
    let dim = j.ncols();
    let mut rows: Vec<(Vec<f64>, f64, f64)> = Vec::new(); // (row, residual, weight)
    let row = |r: usize| (0..dim).map(|c| j[(r, c)]).collect::<Vec<f64>>();
    // Under the timing-free shape similarity the targets are the human
    // path's points at the robot path's own fractions of length.
    let seen: Option<Vec<[f64; 2]>> = v.iter().copied().collect();
    let targets = match (retime, seen) {
        (true, Some(seen)) => reward::at_arc_fractions(&task.human, &reward::arc_fractions(&seen)),
        _ => task.human.clone(),
    };
    for (i, (vi, ui)) in v.iter().zip(&targets).enumerate() {
        let Some(vi) = vi else { continue };
        let mut w = 1.0;
        let mut target = *ui;
        if i == 0 || i == n - 1 {
            // The endpoint constraints, weighted up, blended with the shape.
            w += config.endpoint_weight;
            let c = if i == 0 { task.start } else { task.end };
            let k = config.endpoint_weight / w;
            target = [ui[0] + k * (c[0] - ui[0]), ui[1] + k * (c[1] - ui[1])];
        }
        rows.push((row(2 * i), target[0] - vi[0], w));
        rows.push((row(2 * i + 1), target[1] - vi[1], w));
        if let (Some(c), Some(d)) = (task.obstacle, task.obstacle_distance_px(*vi)) {
            let (dx, dy) = (vi[0] - c.center[0], vi[1] - c.center[1]);
            let want = c.radius + config.obstacle_margin_px;
            let r = dx.hypot(dy);
            if d < want + 2.0 * config.obstacle_margin_px && r > 1e-9 {
                // Push outward along the radial direction when inside the
                // margin: n · (v + J Δ) >= want.
                let (nx, ny) = (dx / r, dy / r);
                let jr: Vec<f64> = (0..dim)
                    .map(|c| nx * j[(2 * i, c)] + ny * j[(2 * i + 1, c)])
                    .collect();
                if d < want {
                    rows.push((jr, want - d, config.obstacle_weight));
                }
            }
        }
    }
    if rows.len() < dim {
        return None;
    }
    let mut a = DMatrix::zeros(dim, dim);
    let mut b = DVector::zeros(dim);
    for (r, res, w) in &rows {
        for p in 0..dim {
            b[p] += w * r[p] * res;
            for q in 0..dim {
                a[(p, q)] += w * r[p] * r[q];
            }
        }
    }
    let mean_diag = (0..dim).map(|i| a[(i, i)]).sum::<f64>() / dim as f64;
    for i in 0..dim {
        a[(i, i)] += lambda * mean_diag.max(1e-12);
    }
    let delta: DVector<f64> = a.cholesky()?.solve(&b);
    delta.iter().all(|x: &f64| x.is_finite()).then_some(delta)
}

/// Broyden's rank-one correction of `j` from an observed change.
fn broyden(
    j: &mut DMatrix<f64>,
    dtheta: &[f64],
    from: &[Option<[f64; 2]>],
    to: &[Option<[f64; 2]>],
) {
    let dt = DVector::from_column_slice(dtheta);
    let norm2 = dt.norm_squared();
    if norm2 < 1e-18 {
        return;
    }
    let predicted = &*j * &dt;
    for (i, (a, b)) in from.iter().zip(to).enumerate() {
        let (Some(a), Some(b)) = (a, b) else { continue };
        for axis in 0..2 {
            let r = 2 * i + axis;
            let err = (b[axis] - a[axis]) - predicted[r];
            for c in 0..dt.len() {
                j[(r, c)] += err * dt[c] / norm2;
            }
        }
    }
}

/// Fits `theta` to the task under the map alone (no trials): a few
/// Gauss-Newton steps on the map's prediction from the least-squares fit of
/// the human path mapped into the table.
pub fn map_proposal(
    config: &EngineeredConfig,
    spec: &TrajectorySpec,
    map: &FourCornerMap,
    task: &ImageTask,
) -> Option<Vec<f64>> {
    let table: Option<Vec<[f64; 2]>> = task.human.iter().map(|&u| map.to_table(u)).collect();
    let mut theta = spec.encode(&table?);
    for _ in 0..5 {
        let v = map_image(spec, map, &theta);
        let j = map_jacobian(spec, map, &theta);
        let delta = gauss_newton_step(config, task, &v, &j, 1e-9, false)?;
        for (t, d) in theta.iter_mut().zip(delta.iter()) {
            *t += d;
        }
        if delta.norm() < 1e-7 {
            break;
        }
    }
    Some(theta)
}

/// The proposal from a remembered solution: one Gauss-Newton step from it
/// toward `task` under its stored Jacobian (iterated on the linear model).
pub fn hint_proposal(config: &EngineeredConfig, task: &ImageTask, hint: &Hint) -> Option<Vec<f64>> {
    let dim = hint.theta.len();
    let rows = hint.image.len() * 2;
    if hint.jacobian.len() != rows * dim || hint.image.len() != task.human.len() {
        return None;
    }
    let j = DMatrix::from_row_slice(rows, dim, &hint.jacobian);
    let mut theta = DVector::from_column_slice(&hint.theta);
    let base = DVector::from_column_slice(&hint.theta);
    for _ in 0..5 {
        let shift = &j * (&theta - &base);
        let v: Vec<Option<[f64; 2]>> = hint
            .image
            .iter()
            .enumerate()
            .map(|(i, p)| Some([p[0] + shift[2 * i], p[1] + shift[2 * i + 1]]))
            .collect();
        let delta = gauss_newton_step(config, task, &v, &j, 1e-9, false)?;
        theta += &delta;
        if delta.norm() < 1e-7 {
            break;
        }
    }
    Some(theta.iter().copied().collect())
}

impl Learner for JacobianLearner {
    fn name(&self) -> &'static str {
        "default"
    }

    fn prepare(&mut self, context: &Context) {
        self.map = Some(context.map);
        self.hint = context.hint.clone();
    }

    fn search<R: TrialRobot + ?Sized>(
        &mut self,
        eval: &mut Evaluator<'_, R>,
        start: &[f64],
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<TreeNode>, RobotError> {
        let spec = eval.spec();
        let task = eval.task().clone();
        let config = self.config;
        // The first proposal and the first Jacobian.
        let (first, mut j) = match (&self.hint, &self.map) {
            // The start was chosen from this remembered solution (a step from
            // it, or it placed here): its learnt Jacobian is the better model.
            (Some(h), _) if h.jacobian.len() == 4 * spec.waypoints * spec.coefficients => (
                start.to_vec(),
                DMatrix::from_row_slice(2 * spec.waypoints, spec.dim(), &h.jacobian),
            ),
            (_, Some(map)) => {
                let proposal = if start.iter().all(|&x| x == 0.0) {
                    map_proposal(&config, &spec, map, &task).unwrap_or_else(|| start.to_vec())
                } else {
                    start.to_vec()
                };
                let j = map_jacobian(&spec, map, &proposal);
                (proposal, j)
            }
            (_, None) => {
                return Err(RobotError::Other(
                    "the default learner needs the four-corner map from the calibration moves"
                        .into(),
                ));
            }
        };
        let mut tree = Vec::new();
        let mut best_node;
        let (mut best_theta, mut best_image, mut best_reward) = match eval.try_theta(&first) {
            Ok(t) => (t.theta.clone(), t.image.clone(), t.score.reward),
            Err(stop) => return robot_error(stop).map(|()| tree),
        };
        tree.push(TreeNode {
            theta: best_theta.clone(),
            parent: None,
            reward: best_reward,
            q: 0.0,
        });
        best_node = 0;
        let mut lambda = config.damping;
        let mut failures = 0;
        while !eval.solved() {
            let usable = best_image.len() == spec.waypoints;
            let step = if usable && failures < config.failures_before_random {
                gauss_newton_step(
                    &config,
                    &task,
                    &best_image,
                    &j,
                    lambda,
                    eval.config().similarity == ShapeMeasure::Shape,
                )
            } else {
                None
            };
            let theta: Vec<f64> = match step {
                Some(delta) => best_theta
                    .iter()
                    .zip(delta.iter())
                    .map(|(t, d)| t + d)
                    .collect(),
                None => {
                    // Random refinement about the best, scaled to the error left.
                    let scale = (-best_reward).max(1.0) / 300.0 * config.random_scale;
                    best_theta
                        .iter()
                        .map(|t| t + scale * mimic_human::synth::gauss(rng))
                        .collect()
                }
            };
            let (image, reward) = match eval.try_theta(&theta) {
                Ok(t) => (t.image.clone(), t.score.reward),
                Err(stop) => {
                    robot_error(stop)?;
                    break;
                }
            };
            tree.push(TreeNode {
                theta: theta.clone(),
                parent: Some(best_node),
                reward,
                q: reward - best_reward,
            });
            if image.len() == spec.waypoints && best_image.len() == spec.waypoints {
                let dtheta: Vec<f64> = theta.iter().zip(&best_theta).map(|(a, b)| a - b).collect();
                broyden(&mut j, &dtheta, &best_image, &image);
            }
            if reward > best_reward {
                best_theta = theta;
                best_image = image;
                best_reward = reward;
                best_node = tree.len() - 1;
                lambda = (lambda / 3.0).max(1e-9);
                failures = 0;
            } else {
                lambda *= 10.0;
                failures += 1;
                if failures > 2 * config.failures_before_random {
                    failures = 0;
                    lambda = config.damping;
                }
            }
        }
        self.last_jacobian = Some(j);
        Ok(tree)
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;
    use crate::transfer::OfflineRobot;
    use crate::transfer::reward::RewardConfig;
    use crate::transfer::robot::TrialOutcome;
    use crate::transfer::search::solve;

    fn calibrate(robot: &mut OfflineRobot) -> FourCornerMap {
        let corners = robot.scene_config().workspace.corners;
        let mut image = [[0.0; 2]; 4];
        for (i, c) in corners.iter().enumerate() {
            image[i] = robot.visit(*c).expect("visit").expect("seen");
        }
        FourCornerMap::new(corners, image).expect("map")
    }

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

    #[test]
    fn the_default_learner_solves_a_reach_in_a_handful_of_trials() {
        let spec = *OfflineRobot::with_defaults(None).expect("robot").spec();
        let pts: Vec<[f64; 2]> = (0..spec.waypoints)
            .map(|i| {
                let s = i as f64 / (spec.waypoints - 1) as f64;
                [
                    0.5 + 0.2 * s + 0.05 * (std::f64::consts::PI * s).sin(),
                    -0.2 + 0.35 * s,
                ]
            })
            .collect();
        let task = task_of(&spec.encode(&pts));
        let mut robot = OfflineRobot::with_defaults(None).expect("robot");
        let map = calibrate(&mut robot);
        let mut learner = JacobianLearner::default();
        learner.prepare(&Context {
            constraint: vec![],
            map,
            hint: None,
        });
        let null = spec.null();
        let mut eval = Evaluator::new(&mut robot, &task, RewardConfig::default(), 100);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let result = solve(&mut learner, &mut eval, &null, &mut rng)
            .expect("robot")
            .expect("trials");
        eprintln!(
            "solved {} after {} trials: {:?}",
            result.solved, result.trials, result.best.score
        );
        assert!(result.solved);
        assert!(result.trials <= 10, "{}", result.trials);
        assert!(learner.last_jacobian().is_some());
    }
}
