//! Error measures, evaluation on test demos, and k-fold cross-validation.
//!
//! - Chains: the mean angle between corresponding link directions of the
//!   generated and the test movement, both sampled at the model's samples
//!   (eq. 1-2), in degrees, averaged over samples and links.
//! - Points: the mean distance between corresponding points after the same
//!   resampling, in the data's unit.
//!
//! Every test demo is generated for its own start, end and constraints by the
//! model (DCS) and by both baselines ([`Method::MeanFit`], [`Method::Nearest`]);
//! `mean_error` and `std_error` are the mean and the (population) standard
//! deviation of the per-demo errors over every test demo of every fold and
//! repeat. With noise-free truth (synthetic data) the same generations are also
//! compared with the truth of each test demo (`truth_error`).
//!
//! Grasp measures (paper §2.5, hand grasping), computed when the model's joints
//! include the synthetic hand's `wrist`, `index1`, `index3`, `index4` and
//! `thumb4` (the `synth --class grasp` names): at each of the model's samples,
//! - the tip distance `|thumb4 − index4|` of the generated hand minus that of
//!   the test demo, in the data's unit (px for the synthetic hand, 1 px = 1 mm);
//! - the direction of the index tip (`index3 → index4`) relative to the arm
//!   direction, for which the hand has no forearm marker and the wrist →
//!   `index1` axis (rigid with the hand in the synthetic model) stands in: the
//!   signed angle in the image plane (x, y), generated minus actual, wrapped to
//!   ±180°, in degrees.
//!
//! Both are root-mean-square errors over every sample of every test demo
//! ([`GraspReport`]); with the truth also against it, and the noisy test demos
//! against their truth (the noise floor).

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::{
    DemoKind, DemoRef, FitOptions, HumanModel, Method, ModelError, Trajectory, frames_directions,
};
use crate::demos::{ChainDemo, ConstraintTable, DemoSet, PointDemo};
use crate::human::{ShapeKind, path_distance};
use nalgebra::Vector3;

/// Mean, spread and quantiles of per-demo errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    /// Mean of the per-demo errors.
    pub mean_error: f64,
    /// Population standard deviation of the per-demo errors.
    pub std_error: f64,
    /// Median of the per-demo errors.
    #[serde(default = "nan")]
    pub median_error: f64,
    /// 90th percentile (nearest rank) of the per-demo errors.
    #[serde(default = "nan")]
    pub p90_error: f64,
    /// The worst test demo's error (with leave-one-out, the worst fold).
    #[serde(default = "nan")]
    pub max_error: f64,
}

fn nan() -> f64 {
    f64::NAN
}

/// The `p`-quantile of sorted `v` by nearest rank (NaN for none).
fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = (p * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

impl ErrorStats {
    /// The statistics of `errors` (NaN for none).
    pub fn of(errors: &[f64]) -> Self {
        let n = errors.len() as f64;
        let mean = errors.iter().sum::<f64>() / n;
        let var = errors.iter().map(|e| (e - mean) * (e - mean)).sum::<f64>() / n;
        let mut sorted = errors.to_vec();
        sorted.sort_by(f64::total_cmp);
        let median = match sorted.len() {
            0 => f64::NAN,
            k if k % 2 == 1 => sorted[k / 2],
            k => 0.5 * (sorted[k / 2 - 1] + sorted[k / 2]),
        };
        Self {
            mean_error: mean,
            std_error: var.sqrt(),
            median_error: median,
            p90_error: quantile(&sorted, 0.9),
            max_error: sorted.last().copied().unwrap_or(f64::NAN),
        }
    }
}

/// The two baselines, on the same test demos.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Baselines {
    /// The PCA mean fitted to start/end.
    pub mean_fit: ErrorStats,
    /// The nearest training demo fitted to start/end.
    pub nearest: ErrorStats,
}

/// Errors against the noise-free truth (synthetic data).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthError {
    /// The model's errors against the truth: mean, spread, quantiles, worst.
    pub model: ErrorStats,
    /// The model's mean error against the truth.
    pub mean_error: f64,
    /// Its standard deviation.
    pub std_error: f64,
    /// The baselines against the truth.
    pub baselines: Baselines,
    /// The noisy test demos against their own truth (the noise floor).
    pub noise: ErrorStats,
}

/// `{mean, min, max}` of a count over folds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Range {
    /// Mean.
    pub mean: f64,
    /// Smallest.
    pub min: usize,
    /// Largest.
    pub max: usize,
}

impl Range {
    fn of(v: &[usize]) -> Self {
        Self {
            mean: v.iter().sum::<usize>() as f64 / v.len().max(1) as f64,
            min: v.iter().copied().min().unwrap_or(0),
            max: v.iter().copied().max().unwrap_or(0),
        }
    }
}

/// The report of [`evaluate`] and [`cross_validate`] (the CLI's `--json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvReport {
    /// The model's mean per-demo error.
    pub mean_error: f64,
    /// Its standard deviation.
    pub std_error: f64,
    /// The model's per-demo errors: mean, spread, median, 90th percentile,
    /// worst.
    pub model: ErrorStats,
    /// What generated as "the model" in each fold: folds by method
    /// (`dcs`, `mean_fit`, `nearest`).
    pub methods: std::collections::BTreeMap<String, usize>,
    /// `deg` for chains, the data's unit for points.
    pub unit: String,
    /// DCS units over the folds' models.
    pub neurons: Range,
    /// PCA components kept by the model fitted on all demos (cv) or by the
    /// model (eval).
    pub components: usize,
    /// PCA components kept over the folds' models.
    pub fold_components: Range,
    /// Explained variance fraction per kept component (of the model on all
    /// demos, or the evaluated model).
    pub explained: Vec<f64>,
    /// The baselines on the same folds.
    pub baselines: Baselines,
    /// Against the noise-free truth, when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth_error: Option<TruthError>,
    /// `eval` of a guarded model: the model's held-out error on its own
    /// training demos (the within-person error, when they are one person's)
    /// and this evaluation's mean error over it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub within: Option<Within>,
    /// The paper's grasp measures, for the synthetic hand only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp: Option<GraspReport>,
    /// Folds (1 for eval).
    pub folds: usize,
    /// Repeats (1 for eval).
    pub repeats: usize,
    /// Test generations per method.
    pub tests: usize,
    /// Demos in the data.
    pub demos: usize,
    /// The constraint names.
    pub constraints: Vec<String>,
    /// The synthetic label, if the data is synthetic.
    pub synthetic: Option<String>,
    /// The seed.
    pub seed: u64,
}

/// An evaluation against the model's own held-out error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Within {
    /// The chosen variant's mean held-out error on the training demos
    /// ([`Guard::scores`](super::Guard::scores)).
    pub held_out_error: f64,
    /// This evaluation's mean error over it.
    pub ratio: f64,
}

/// Per-demo errors of the model and the baselines (and against the truth).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Errors {
    /// Model, mean_fit, nearest, against the test demos.
    pub data: [Vec<f64>; 3],
    /// The same against the truth.
    pub truth: [Vec<f64>; 3],
    /// Test demos against their truth.
    pub noise: Vec<f64>,
    /// Grasp measures per test demo, model / mean_fit / nearest: the mean
    /// squared tip-distance error and the mean squared index-direction error
    /// over the samples (empty unless the model is of the synthetic hand).
    pub grasp: [Vec<(f64, f64)>; 3],
    /// The same against the truth.
    pub grasp_truth: [Vec<(f64, f64)>; 3],
    /// Grasp measures of the test demos against their truth.
    pub grasp_noise: Vec<(f64, f64)>,
}

impl Errors {
    fn extend(&mut self, o: Errors) {
        for (a, b) in self.data.iter_mut().zip(o.data) {
            a.extend(b);
        }
        for (a, b) in self.truth.iter_mut().zip(o.truth) {
            a.extend(b);
        }
        self.noise.extend(o.noise);
        for (a, b) in self.grasp.iter_mut().zip(o.grasp) {
            a.extend(b);
        }
        for (a, b) in self.grasp_truth.iter_mut().zip(o.grasp_truth) {
            a.extend(b);
        }
        self.grasp_noise.extend(o.grasp_noise);
    }
}

/// Root-mean-square grasp errors of one method (see the
/// [module documentation](self)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspErrors {
    /// RMSE of the thumb-tip to index-tip distance, in the data's unit (px).
    pub tip_distance_rmse_px: f64,
    /// RMSE of the index-tip direction relative to the arm (hand) axis, degrees.
    pub index_direction_rmse_deg: f64,
}

impl GraspErrors {
    fn of(per_demo: &[(f64, f64)]) -> Self {
        let n = per_demo.len() as f64;
        let (d, a) = per_demo
            .iter()
            .fold((0.0, 0.0), |(d, a), (x, y)| (d + x, a + y));
        Self {
            tip_distance_rmse_px: (d / n).sqrt(),
            index_direction_rmse_deg: (a / n).sqrt(),
        }
    }
}

/// The grasp measures of the model and the baselines (present only for the
/// synthetic hand).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspReport {
    /// The model's tip-distance RMSE, px.
    pub tip_distance_rmse_px: f64,
    /// The model's index-direction RMSE, degrees.
    pub index_direction_rmse_deg: f64,
    /// The baselines on the same test demos.
    pub baselines: GraspBaselines,
    /// Against the noise-free truth, when given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<GraspTruth>,
}

/// The grasp measures against the noise-free truth (synthetic data).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspTruth {
    /// The model.
    pub model: GraspErrors,
    /// The baselines.
    pub baselines: GraspBaselines,
    /// The noisy test demos against their own truth (the noise floor).
    pub noise: GraspErrors,
}

/// [`GraspErrors`] of the two baselines.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspBaselines {
    /// The PCA mean fitted to start/end.
    pub mean_fit: GraspErrors,
    /// The nearest training demo fitted to start/end.
    pub nearest: GraspErrors,
}

/// Indices of `wrist`, `index1`, `index3`, `index4`, `thumb4` in `joints`.
fn grasp_joints(joints: &[String]) -> Option<[usize; 5]> {
    let at = |n: &str| joints.iter().position(|j| j == n);
    Some([
        at("wrist")?,
        at("index1")?,
        at("index3")?,
        at("index4")?,
        at("thumb4")?,
    ])
}

/// Tip distance and index direction (degrees, relative to wrist → index1, in
/// the x-y plane) of one frame; `j` from [`grasp_joints`].
fn grasp_pose(frame: &[Vector3<f64>], j: [usize; 5]) -> (f64, f64) {
    let [wrist, i1, i3, i4, t4] = j;
    let arm = frame[i1] - frame[wrist];
    let tip = frame[i4] - frame[i3];
    let angle = (arm.x * tip.y - arm.y * tip.x).atan2(arm.x * tip.x + arm.y * tip.y);
    ((frame[t4] - frame[i4]).norm(), angle.to_degrees())
}

/// Mean squared tip-distance and index-direction errors of `generated` against
/// `actual` (frames at the same samples, joints in the same order).
pub fn grasp_errors(
    generated: &[Vec<Vector3<f64>>],
    actual: &[Vec<Vector3<f64>>],
    joints: &[String],
) -> Option<(f64, f64)> {
    let j = grasp_joints(joints)?;
    if generated.len() != actual.len() || generated.is_empty() {
        return None;
    }
    let (mut d2, mut a2) = (0.0, 0.0);
    for (g, a) in generated.iter().zip(actual) {
        let (gd, ga) = grasp_pose(g, j);
        let (ad, aa) = grasp_pose(a, j);
        let mut da = ga - aa;
        da -= 360.0 * (da / 360.0).round();
        d2 += (gd - ad) * (gd - ad);
        a2 += da * da;
    }
    let n = generated.len() as f64;
    Some((d2 / n, a2 / n))
}

fn chain_refs(model: &HumanModel, d: &[ChainDemo]) -> Result<Vec<DemoRef<'static>>, ModelError> {
    let names: Vec<&str> = model.joints.iter().map(String::as_str).collect();
    d.iter()
        .map(|d| Ok(DemoRef::Chain(d.select(&names)?)))
        .collect()
}

pub(super) fn refs<'a>(
    model: &HumanModel,
    set: &'a DemoSet,
) -> Result<Vec<DemoRef<'a>>, ModelError> {
    match (set, model.kind) {
        (DemoSet::Points(d), DemoKind::Points) => Ok(d.iter().map(DemoRef::Points).collect()),
        (DemoSet::Chains(d), DemoKind::Chain) => chain_refs(model, d),
        _ => Err(ModelError::BadRequest {
            problem: format!(
                "the demos are {} but the model is of {}",
                if matches!(set, DemoSet::Points(_)) {
                    "points"
                } else {
                    "chains"
                },
                if model.kind == DemoKind::Points {
                    "points"
                } else {
                    "chains"
                }
            ),
        }),
    }
}

/// The error between a generated trajectory and a demo (see the
/// [module documentation](self)).
pub fn trajectory_error(
    model: &HumanModel,
    generated: &Trajectory,
    demo: &DemoRef<'_>,
) -> Result<f64, ModelError> {
    match (generated, demo, &model.shape.kind) {
        (Trajectory::Chain(g), DemoRef::Chain(d), ShapeKind::Chain { links }) => {
            let a = frames_directions(&g.frames, links)?;
            let b = model.shape.prepare_chain(d)?;
            path_distance(&a, &b)
                .map(f64::to_degrees)
                .ok_or_else(|| ModelError::BadRequest {
                    problem: "generated and test paths differ in size".into(),
                })
        }
        (Trajectory::Points(g), DemoRef::Points(d), _) => {
            let b = model.shape.prepare_points(d)?;
            if g.points.len() != b.len() {
                return Err(ModelError::BadRequest {
                    problem: "generated and test paths differ in size".into(),
                });
            }
            Ok(g.points
                .iter()
                .zip(&b)
                .map(|(p, q)| (p - q).norm())
                .sum::<f64>()
                / b.len() as f64)
        }
        _ => Err(ModelError::BadRequest {
            problem: "generated trajectory and demo are of different kinds".into(),
        }),
    }
}

/// The error between two demos as the model samples them (noise floor).
fn demo_error(model: &HumanModel, a: &DemoRef<'_>, b: &DemoRef<'_>) -> Result<f64, ModelError> {
    let g = match a {
        DemoRef::Chain(d) => {
            let ShapeKind::Chain { .. } = &model.shape.kind else {
                return Err(ModelError::BadRequest {
                    problem: "kind".into(),
                });
            };
            let frames = crate::human::resample_frames(&d.t, &d.frames, model.shape.samples)?;
            Trajectory::Chain(ChainDemo {
                frames,
                ..d.clone()
            })
        }
        DemoRef::Points(d) => Trajectory::Points(PointDemo {
            points: model.shape.prepare_points(d)?,
            ..(*d).clone()
        }),
    };
    trajectory_error(model, &g, b)
}

/// Per-demo errors of `model` (and the baselines) on `demos`.
pub fn evaluate_errors(
    model: &HumanModel,
    demos: &DemoSet,
    constraints: Option<&ConstraintTable>,
    truth: Option<&DemoSet>,
) -> Result<Errors, ModelError> {
    // Test demos (and their truth) in the body frame the model was fitted in.
    let (normalised, normalised_truth);
    let (demos, truth) = match &model.options.body {
        Some(body) => {
            let chain = super::fit::body_chain(&model.options, demos);
            normalised = body.normalise_set(demos, &chain)?;
            normalised_truth = match truth {
                Some(t) => Some(body.normalise_set(t, &chain)?),
                None => None,
            };
            (&normalised, normalised_truth.as_ref())
        }
        None => (demos, truth),
    };
    let tests = refs(model, demos)?;
    let truths = match truth {
        Some(t) => Some(refs(model, t)?),
        None => None,
    };
    let mut out = Errors::default();
    for d in &tests {
        let req = model.request_for(d, constraints)?;
        let (inputs, _) = model.inputs(&req)?;
        let truth_demo = match &truths {
            Some(ts) => Some(ts.iter().find(|t| t.id() == d.id()).ok_or_else(|| {
                ModelError::BadRequest {
                    problem: format!("no truth for demo `{}`", d.id()),
                }
            })?),
            None => None,
        };
        // The test demo and its truth at the model's samples, for the grasp
        // measures (the synthetic hand only).
        let mut grasp_frames = [None, None];
        if grasp_joints(&model.joints).is_some() {
            for (slot, demo) in grasp_frames.iter_mut().zip([Some(d), truth_demo]) {
                if let Some(DemoRef::Chain(c)) = demo {
                    *slot = Some(crate::human::resample_frames(
                        &c.t,
                        &c.frames,
                        model.shape.samples,
                    )?);
                }
            }
            if let [Some(a), Some(t)] = &grasp_frames
                && let Some(e) = grasp_errors(a, t, &model.joints)
            {
                out.grasp_noise.push(e);
            }
        }
        for (k, m) in [model.method(), Method::MeanFit, Method::Nearest]
            .iter()
            .enumerate()
        {
            let b = model.coefficients(*m, &inputs)?;
            let g = model.place(&b, &req.start, &req.end, None)?;
            out.data[k].push(trajectory_error(model, &g, d)?);
            if let (Trajectory::Chain(gc), Some(actual)) = (&g, &grasp_frames[0]) {
                if let Some(e) = grasp_errors(&gc.frames, actual, &model.joints) {
                    out.grasp[k].push(e);
                }
                if let Some(e) = grasp_frames[1]
                    .as_ref()
                    .and_then(|t| grasp_errors(&gc.frames, t, &model.joints))
                {
                    out.grasp_truth[k].push(e);
                }
            }
            if let Some(t) = truth_demo {
                out.truth[k].push(trajectory_error(model, &g, t)?);
            }
        }
        if let Some(t) = truth_demo {
            out.noise.push(demo_error(model, d, t)?);
        }
    }
    Ok(out)
}

/// What each fold's model was: DCS units, PCA components, what generated.
struct FoldModels<'a> {
    neurons: &'a [usize],
    components: &'a [usize],
    methods: &'a [Method],
}

fn report(
    errors: &Errors,
    unit: String,
    folds_of: FoldModels<'_>,
    components: usize,
    explained: Vec<f64>,
    meta: (usize, usize, usize, Vec<String>, Option<String>, u64),
) -> CvReport {
    let FoldModels {
        neurons,
        components: fold_components,
        methods,
    } = folds_of;
    let mut by_method = std::collections::BTreeMap::new();
    for m in methods {
        *by_method.entry(m.name().to_owned()).or_insert(0) += 1;
    }
    let m = ErrorStats::of(&errors.data[0]);
    let truth_error = (!errors.truth[0].is_empty()).then(|| {
        let t = ErrorStats::of(&errors.truth[0]);
        TruthError {
            model: t,
            mean_error: t.mean_error,
            std_error: t.std_error,
            baselines: Baselines {
                mean_fit: ErrorStats::of(&errors.truth[1]),
                nearest: ErrorStats::of(&errors.truth[2]),
            },
            noise: ErrorStats::of(&errors.noise),
        }
    });
    let grasp = (!errors.grasp[0].is_empty()).then(|| {
        let m = GraspErrors::of(&errors.grasp[0]);
        GraspReport {
            tip_distance_rmse_px: m.tip_distance_rmse_px,
            index_direction_rmse_deg: m.index_direction_rmse_deg,
            baselines: GraspBaselines {
                mean_fit: GraspErrors::of(&errors.grasp[1]),
                nearest: GraspErrors::of(&errors.grasp[2]),
            },
            truth: (!errors.grasp_truth[0].is_empty()).then(|| GraspTruth {
                model: GraspErrors::of(&errors.grasp_truth[0]),
                baselines: GraspBaselines {
                    mean_fit: GraspErrors::of(&errors.grasp_truth[1]),
                    nearest: GraspErrors::of(&errors.grasp_truth[2]),
                },
                noise: GraspErrors::of(&errors.grasp_noise),
            }),
        }
    });
    let (folds, repeats, demos, constraints, synthetic, seed) = meta;
    CvReport {
        mean_error: m.mean_error,
        std_error: m.std_error,
        model: m,
        methods: by_method,
        unit,
        neurons: Range::of(neurons),
        components,
        fold_components: Range::of(fold_components),
        explained,
        baselines: Baselines {
            mean_fit: ErrorStats::of(&errors.data[1]),
            nearest: ErrorStats::of(&errors.data[2]),
        },
        truth_error,
        within: None,
        grasp,
        folds,
        repeats,
        tests: errors.data[0].len(),
        demos,
        constraints,
        synthetic,
        seed,
    }
}

/// Evaluates a model on test demos (e.g. another person's): each generated for
/// its own start, end and constraints, by the model and both baselines.
pub fn evaluate(
    model: &HumanModel,
    demos: &DemoSet,
    constraints: Option<&ConstraintTable>,
    truth: Option<&DemoSet>,
) -> Result<CvReport, ModelError> {
    let e = evaluate_errors(model, demos, constraints, truth)?;
    let q = model.shape.pca.len();
    let mut r = report(
        &e,
        model.unit().to_owned(),
        FoldModels {
            neurons: &[model.dcs.len()],
            components: &[q],
            methods: &[model.method()],
        },
        q,
        model.shape.pca.explained.clone(),
        (
            1,
            1,
            demos.len(),
            model
                .constraint_names()
                .iter()
                .map(|s| (*s).to_owned())
                .collect(),
            model.synthetic.clone(),
            model.seed,
        ),
    );
    r.within = model
        .guard
        .as_ref()
        .and_then(|g| g.scores.first())
        .filter(|s| s.mean_error > 0.0)
        .map(|s| Within {
            held_out_error: s.mean_error,
            ratio: r.mean_error / s.mean_error,
        });
    Ok(r)
}

use super::fit::subset;

/// `k` demos of `set` drawn without replacement by `seed`, in file order.
pub fn draw(set: &DemoSet, k: usize, seed: u64) -> DemoSet {
    let mut idx: Vec<usize> = (0..set.len()).collect();
    idx.shuffle(&mut ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_5b5e7));
    idx.truncate(k);
    idx.sort_unstable();
    subset(set, &idx)
}

/// Progress of a cross-validation: `(done, total)` folds.
pub type Progress<'a> = &'a mut dyn FnMut(usize, usize);

/// `folds`-fold cross-validation repeated `repeats` times (each repeat a new
/// seeded shuffle): every fold fits a [`HumanModel`] on the other folds (its
/// DCS settings and PCA components chosen on those alone, see the
/// [module documentation](super)) and tests the model and both baselines on
/// the fold. `truth`: the noise-free demos of synthetic data (same ids).
#[allow(clippy::too_many_arguments)]
pub fn cross_validate(
    demos: &DemoSet,
    constraints: Option<&ConstraintTable>,
    truth: Option<&DemoSet>,
    opts: &FitOptions,
    folds: usize,
    repeats: usize,
    seed: u64,
    progress: Progress<'_>,
) -> Result<CvReport, ModelError> {
    let n = demos.len();
    if folds < 2 || folds > n {
        return Err(ModelError::BadOption {
            field: "folds",
            value: folds.to_string(),
            allowed: "2..=number of demos",
        });
    }
    if repeats == 0 {
        return Err(ModelError::BadOption {
            field: "repeats",
            value: "0".into(),
            allowed: "1 or more",
        });
    }
    let full = HumanModel::fit_shape_only(demos, opts)?;
    let mut errors = Errors::default();
    let (mut neurons, mut comps, mut methods) = (Vec::new(), Vec::new(), Vec::new());
    let mut constraint_names = Vec::new();
    let total = folds * repeats;
    for r in 0..repeats {
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed.wrapping_add(r as u64)));
        for f in 0..folds {
            let test: Vec<usize> = order.iter().copied().skip(f).step_by(folds).collect();
            let train: Vec<usize> = order
                .iter()
                .enumerate()
                .filter(|(k, _)| k % folds != f)
                .map(|(_, i)| *i)
                .collect();
            let model = HumanModel::fit(&subset(demos, &train), constraints, opts, seed)?;
            neurons.push(model.dcs.len());
            comps.push(model.shape.pca.len());
            methods.push(model.method());
            if constraint_names.is_empty() {
                constraint_names = model
                    .constraint_names()
                    .iter()
                    .map(|s| (*s).to_owned())
                    .collect();
            }
            let e = evaluate_errors(&model, &subset(demos, &test), constraints, truth)?;
            errors.extend(e);
            progress(r * folds + f + 1, total);
        }
    }
    Ok(report(
        &errors,
        match full.0 {
            DemoKind::Chain => "deg".to_owned(),
            DemoKind::Points => opts.unit.clone(),
        },
        FoldModels {
            neurons: &neurons,
            components: &comps,
            methods: &methods,
        },
        full.1.len(),
        full.1.explained.clone(),
        (
            folds,
            repeats,
            n,
            constraint_names,
            opts.synthetic.clone(),
            seed,
        ),
    ))
}
