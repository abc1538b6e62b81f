//! The human movement model of the paper (§2.3-2.4), end to end: demos →
//! [`ShapeModel`] (alignment and PCA, eq. 1-4) → a [`Dcs`] mapping constraints to
//! the PCA coefficients `b` (eq. 5) → generation: `b` → shape (eq. 3) → fitted
//! to a requested start and end by rotation and scale (§2.4, last paragraph).
//!
//! - [`HumanModel`]: the trained model (serde, [`MODEL_FORMAT_VERSION`]);
//!   [`HumanModel::fit`], [`HumanModel::generate`], and the two baselines
//!   [`HumanModel::mean_fit`] (the PCA mean shape, no DCS) and
//!   [`HumanModel::nearest`] (the nearest training demo in constraint space),
//!   both placed on the requested start and end the same way.
//! - [`eval`]: error measures (chains: degrees, eq. 1-2; points: the data's
//!   unit), [`evaluate`](eval::evaluate) of a model on test demos and
//!   [`cross_validate`](eval::cross_validate) with the report the CLI prints.
//!
//! # Constraint spaces
//! The DCS input is a vector of named constraints:
//! - the columns of a constraints table (`demo,<name>…`: `p` for obstacle
//!   avoidance, `object_size_px, object_orientation_deg` for grasping, any
//!   others);
//! - with [`Endpoints::Auto`] and no table, or [`Endpoints::Always`]: the start
//!   and end positions of the movement, `start_x, start_y[, start_z], end_x,
//!   end_y[, end_z]` (points: the point itself; chains: the last joint relative
//!   to the first, the base, in 3 coordinates). This is free movement's
//!   constraint space.
//!
//! Constraints whose names are these endpoint names (a table's or derived) are
//! *endpoint-bound*: at generation their values come from the requested start
//! and end unless the request names them explicitly.
//!
//! # Choices (documented, measured in EVALUATION.md)
//! - **DCS smoothing** is chosen on the training demos only (dcs.md, last
//!   paragraph): every candidate of [`FitOptions::candidates`] is scored by
//!   `inner_folds`-fold cross-validation *within the training set* (RMS error
//!   of the held-out `b`, which by the orthonormality of the PCA equals the
//!   error of the reconstructed features), and the best is refitted on all
//!   training demos. Test folds are never seen.
//! - **The number of PCA components** is chosen on the training demos by
//!   explained variance ([`ShapeOptions::components`], default 95 %, the
//!   paper's rule, eq. 3); in cross-validation each fold chooses its own.
//! - **Chains** are generated from full start and end poses (one position per
//!   joint): the direction representation has no base translation (the paper's
//!   representation), so a chain model places the base at the requested start
//!   base and keeps it there; or from the **end effector** alone (the last
//!   joint, e.g. the wrist: one start and one end point, the issue's
//!   `--start X,Y,Z`). Then the base stays where the training demos had it
//!   ([`HumanModel::base`], their mean first-frame base), the endpoint
//!   constraints are the requested points relative to it (as in training),
//!   and the generated shape, built out from the base with the mean link
//!   lengths, is rotated (and, if the alignment scales, scaled in arc length)
//!   about the base so that its end effector passes through the requested
//!   points as closely as possible in the least-squares sense (see
//!   [`HumanModel::place_effector`]). A point farther from the base than the
//!   chain reaches is answered with a warning and the closest placement.
//! - **Nearest** uses the neighbour's PCA reconstruction (its `q` kept
//!   components), not its raw noisy samples.

// `!(a <= b)` is used on purpose: it is true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod eval;

#[cfg(test)]
mod tests;

use std::collections::BTreeMap;

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::dcs::{self, Dcs, DcsConfig, DcsError, ErrorTarget, InputScaling, OutputMode, Support};
use crate::demos::{ChainDemo, ConstraintTable, DemoError, DemoSet, PointDemo};
use crate::human::{
    DirectionPath, HumanError, Links, RotationFreedom, Shape, ShapeKind, ShapeModel, ShapeOptions,
    Similarity, resample_frames, resample_points,
};

/// Version of the [`HumanModel`] file format. Readers refuse other versions.
pub const MODEL_FORMAT_VERSION: u32 = 1;

/// The joints of the synthetic hand (`synth`, grasp class), whose tree is used
/// when a chain file with exactly these joints is fitted without a chain spec.
const SYNTH_HAND: [&str; 9] = [
    "wrist", "thumb1", "thumb2", "thumb3", "thumb4", "index1", "index2", "index3", "index4",
];

/// Everything that can go wrong with a [`HumanModel`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ModelError {
    /// The shape model (alignment, PCA, placement) failed.
    #[error(transparent)]
    Human(#[from] HumanError),
    /// The DCS failed.
    #[error("DCS: {0}")]
    Dcs(#[from] DcsError),
    /// Demonstrations or constraint tables are inconsistent.
    #[error(transparent)]
    Demo(Box<DemoError>),
    /// Too few demos to fit.
    #[error("{got} demonstrations given, at least {need} needed to fit a model")]
    TooFew {
        /// Demos given.
        got: usize,
        /// Demos needed.
        need: usize,
    },
    /// No constraints: nothing for the DCS to map.
    #[error(
        "the model has no constraints: give a constraints table (--constraints) or keep the start/end constraints (endpoints auto or always)"
    )]
    NoConstraints,
    /// A request names a constraint the model does not know.
    #[error("unknown constraint `{name}` (the model knows: {known})")]
    UnknownConstraint {
        /// The name given.
        name: String,
        /// The model's constraint names.
        known: String,
    },
    /// A request lacks a constraint the model needs.
    #[error("constraint `{name}` is needed (give it as NAME=VALUE; the model needs: {known})")]
    MissingConstraint {
        /// The missing name.
        name: String,
        /// The model's constraint names.
        known: String,
    },
    /// A request value is not finite.
    #[error("{what} = {value} is not a finite number")]
    NotFinite {
        /// What it was.
        what: String,
        /// Its value.
        value: f64,
    },
    /// The start or end of a request does not fit the model.
    #[error("{problem}")]
    BadRequest {
        /// What is wrong, and what the model wants.
        problem: String,
    },
    /// The chain specification does not fit the demos.
    #[error("chain {spec}: {problem}")]
    BadChain {
        /// The specification, as given.
        spec: String,
        /// What is wrong.
        problem: String,
    },
    /// A stored model is inconsistent or of another version.
    #[error("model file is not usable: {problem}")]
    BadModel {
        /// What is wrong.
        problem: String,
    },
    /// An option is out of range.
    #[error("{field} = {value} is not in {allowed}")]
    BadOption {
        /// Which option.
        field: &'static str,
        /// Its value.
        value: String,
        /// The allowed range.
        allowed: &'static str,
    },
}

impl From<DemoError> for ModelError {
    fn from(e: DemoError) -> Self {
        Self::Demo(Box::new(e))
    }
}

/// Points or chains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DemoKind {
    /// One point moving in 2D or 3D.
    Points,
    /// A kinematic chain (or tree) of named joints.
    Chain,
}

/// Whether the start and end positions are constraints (see the
/// [module documentation](self)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Endpoints {
    /// When no constraints table is given (free movement). The default.
    #[default]
    Auto,
    /// Always, besides a table's columns.
    Always,
    /// Never: the table's columns only.
    Never,
}

/// One DCS setting tried by the training-only search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Candidate {
    /// Constant outputs (eq. 5 as printed) or local linear maps.
    pub output: OutputMode,
    /// [`DcsConfig::width_factor`].
    pub width_factor: f64,
    /// [`DcsConfig::support`].
    pub support: Support,
    /// [`DcsConfig::max_units`].
    pub max_units: usize,
    /// [`DcsConfig::target_error`].
    pub target_error: ErrorTarget,
}

impl Candidate {
    /// `base` with these settings.
    pub fn apply(&self, base: &DcsConfig) -> DcsConfig {
        DcsConfig {
            output: self.output,
            width_factor: self.width_factor,
            support: self.support,
            max_units: self.max_units,
            target_error: self.target_error,
            ..*base
        }
    }

    /// The default search: the paper's eq. 5 (constant outputs over the winner
    /// and its neighbours, a small unit bound as the paper's 6-11 units) and
    /// smoother variants (a blend over the 8 nearest units, local linear maps),
    /// each with a tight and a loose stopping error (noisy demos need a target
    /// near the noise).
    pub fn default_grid() -> Vec<Candidate> {
        let mut out = Vec::new();
        for output in [OutputMode::Constant, OutputMode::LocalLinear] {
            for (support, width_factor, max_units) in [
                (Support::WinnerAndNeighbours, 0.75, 12),
                (Support::Nearest { k: 8 }, 1.5, 40),
            ] {
                for target in [0.05, 0.3] {
                    out.push(Candidate {
                        output,
                        width_factor,
                        support,
                        max_units,
                        target_error: ErrorTarget::Relative(target),
                    });
                }
            }
        }
        out
    }
}

/// Settings of [`HumanModel::fit`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitOptions {
    /// Samples, alignment and PCA components of the shape model.
    pub shape: ShapeOptions,
    /// The chain: branches of joint names, each from a parent outwards (e.g.
    /// `[["shoulder", "elbow", "wrist"]]`; a tree shares joints between
    /// branches). Empty: all the demos' joints in their order as one chain (or
    /// the synthetic hand's tree for its nine markers). Ignored for points.
    pub chain: Vec<Vec<String>>,
    /// Whether the start and end positions are constraints.
    pub endpoints: Endpoints,
    /// The DCS configuration the candidates modify.
    pub dcs: DcsConfig,
    /// The DCS settings searched on the training demos (empty: `dcs` as is).
    pub candidates: Vec<Candidate>,
    /// Folds of the training-only search, ≥ 2. Default 5.
    pub inner_folds: usize,
    /// The label of synthetic data (e.g. its first comment line); `None` for
    /// recordings. Kept in the model and in every report.
    pub synthetic: Option<String>,
    /// The unit of positions (e.g. `m`, `px`); reported for point errors.
    pub unit: String,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            shape: ShapeOptions::default(),
            chain: Vec::new(),
            endpoints: Endpoints::Auto,
            dcs: DcsConfig::default(),
            candidates: Candidate::default_grid(),
            inner_folds: 5,
            synthetic: None,
            unit: "units".to_owned(),
        }
    }
}

/// A constraint of the model and its range over the training demos.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintRange {
    /// Its name.
    pub name: String,
    /// Smallest training value.
    pub min: f64,
    /// Largest training value.
    pub max: f64,
}

/// One training demo as the model remembers it (for the nearest baseline).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingRecord {
    /// The demo's id.
    pub id: String,
    /// Its constraint vector (model order).
    pub constraints: Vec<f64>,
    /// Its PCA coefficients `b`.
    pub coefficients: Vec<f64>,
}

/// A candidate's training-only score.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CandidateScore {
    /// The candidate.
    pub candidate: Candidate,
    /// RMS error of held-out `b` in the inner folds.
    pub inner_rms: f64,
}

/// The trained human movement model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HumanModel {
    /// [`MODEL_FORMAT_VERSION`].
    pub format_version: u32,
    /// Points or chains.
    pub kind: DemoKind,
    /// Chains: the joints, in the order of the shape model's links; points:
    /// empty.
    pub joints: Vec<String>,
    /// Points: 2 or 3; chains: 3.
    pub dim: usize,
    /// The intrinsic features: alignment, mean, PCA.
    pub shape: ShapeModel,
    /// The constraints (DCS inputs), in order, with their training ranges.
    pub constraints: Vec<ConstraintRange>,
    /// The input normalisation (a copy of the DCS's).
    pub input_scaling: InputScaling,
    /// Constraints → PCA coefficients.
    pub dcs: Dcs,
    /// The chosen DCS settings and every candidate's score.
    pub smoothing: Vec<CandidateScore>,
    /// The training demos' constraints and coefficients.
    pub training: Vec<TrainingRecord>,
    /// Mean duration of the training demos, s (generated times span it).
    pub duration_s: f64,
    /// The synthetic label, if trained on synthetic data.
    pub synthetic: Option<String>,
    /// The seed of the fit.
    pub seed: u64,
    /// The options of the fit.
    pub options: FitOptions,
    /// Chains: the mean base (first joint) position of the training demos'
    /// first frames, where end-effector requests keep the base; points, and
    /// chain models written before it was stored: `None` (such a chain model
    /// generates from full poses only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<[f64; 3]>,
}

/// What to generate.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GenerateRequest {
    /// The start: one point (points); chains: one position per joint in
    /// [`HumanModel::joints`] order (the full pose), or one point, the end
    /// effector (the last joint; see the [module documentation](self)).
    pub start: Vec<Vector3<f64>>,
    /// The end, likewise.
    pub end: Vec<Vector3<f64>>,
    /// Named constraint values (not needed for endpoint-bound constraints).
    pub constraints: BTreeMap<String, f64>,
    /// Samples of the output; `None`: the model's.
    pub samples: Option<usize>,
}

/// A generated movement.
#[derive(Debug, Clone, PartialEq)]
pub enum Trajectory {
    /// A point trajectory (id `generated`).
    Points(PointDemo),
    /// A chain trajectory (id `generated`).
    Chain(ChainDemo),
}

/// The answer to a [`GenerateRequest`].
#[derive(Debug, Clone, PartialEq)]
pub struct Generated {
    /// The movement, at the requested number of samples.
    pub demo: Trajectory,
    /// Notes on the request, e.g. a constraint outside the training range.
    pub warnings: Vec<String>,
    /// The constraint vector used (model order).
    pub inputs: Vec<f64>,
    /// The PCA coefficients used.
    pub coefficients: Vec<f64>,
}

/// How `b` is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The DCS (the model).
    Dcs,
    /// `b = 0`: the mean shape.
    MeanFit,
    /// The nearest training demo's `b`.
    Nearest,
}

/// The start and end constraint names of a `dim`-dimensional endpoint.
fn endpoint_names(dim: usize) -> Vec<String> {
    let axes = ["x", "y", "z"];
    ["start", "end"]
        .iter()
        .flat_map(|w| axes[..dim].iter().map(move |a| format!("{w}_{a}")))
        .collect()
}

/// Which coordinate of start (`false`) or end (`true`) an endpoint-bound name is.
fn endpoint_binding(name: &str) -> Option<(bool, usize)> {
    let (end, axis) = name
        .strip_prefix("start_")
        .map(|a| (false, a))
        .or_else(|| name.strip_prefix("end_").map(|a| (true, a)))?;
    let k = ["x", "y", "z"].iter().position(|a| *a == axis)?;
    Some((end, k))
}

/// The joint order and links of a chain spec over demos with joints `have`.
fn chain_links(spec: &[Vec<String>], have: &[String]) -> Result<(Vec<String>, Links), ModelError> {
    let text = spec
        .iter()
        .map(|b| b.join(","))
        .collect::<Vec<_>>()
        .join("/");
    let bad = |problem: String| ModelError::BadChain {
        spec: text.clone(),
        problem,
    };
    let branches: Vec<Vec<String>> = if spec.is_empty() {
        if have.len() == SYNTH_HAND.len() && have.iter().zip(SYNTH_HAND).all(|(a, b)| a == b) {
            vec![
                SYNTH_HAND[..5].iter().map(|s| (*s).to_owned()).collect(),
                [SYNTH_HAND[0]]
                    .iter()
                    .chain(&SYNTH_HAND[5..])
                    .map(|s| (*s).to_owned())
                    .collect(),
            ]
        } else {
            vec![have.to_vec()]
        }
    } else {
        spec.to_vec()
    };
    let mut joints: Vec<String> = Vec::new();
    let mut pairs = Vec::new();
    for b in &branches {
        if b.len() < 2 {
            return Err(bad(format!(
                "branch `{}` needs at least 2 joints",
                b.join(",")
            )));
        }
        let mut prev: Option<usize> = None;
        for j in b {
            if !have.contains(j) {
                return Err(bad(format!(
                    "joint `{j}` is not in the demos (they have {})",
                    have.join(",")
                )));
            }
            let idx = match joints.iter().position(|k| k == j) {
                Some(i) => i,
                None => {
                    joints.push(j.clone());
                    joints.len() - 1
                }
            };
            if let Some(p) = prev
                && !pairs.contains(&(p, idx))
            {
                pairs.push((p, idx));
            }
            prev = Some(idx);
        }
    }
    let links = Links::new(joints.len(), &pairs).map_err(|e| bad(e.to_string()))?;
    Ok((joints, links))
}

/// A demo's endpoint constraints: points: the first and last point; chains:
/// the last joint relative to the first at the first and last frame.
fn demo_endpoints(
    start: &[Vector3<f64>],
    end: &[Vector3<f64>],
    kind: DemoKind,
    dim: usize,
) -> Vec<f64> {
    let pick = |f: &[Vector3<f64>]| match kind {
        DemoKind::Points => f[0],
        DemoKind::Chain => f[f.len() - 1] - f[0],
    };
    let (s, e) = (pick(start), pick(end));
    s.iter()
        .take(dim)
        .chain(e.iter().take(dim))
        .copied()
        .collect()
}

/// Mean (and population) RMS of the difference of two vectors of vectors.
fn sq_err(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// The DCS settings of smallest training-only `folds`-fold error.
fn choose_dcs(
    inputs: &[Vec<f64>],
    outputs: &[Vec<f64>],
    opts: &FitOptions,
    seed: u64,
) -> Result<(DcsConfig, Vec<CandidateScore>), ModelError> {
    let n = inputs.len();
    if opts.candidates.is_empty() {
        return Ok((opts.dcs, Vec::new()));
    }
    let folds = opts.inner_folds.min(n);
    if folds < 2 || opts.candidates.len() == 1 {
        let c = opts.candidates[0];
        return Ok((
            c.apply(&opts.dcs),
            vec![CandidateScore {
                candidate: c,
                inner_rms: f64::NAN,
            }],
        ));
    }
    // Deterministic interleaved folds of the (already shuffled or given) order.
    let mut scores = Vec::with_capacity(opts.candidates.len());
    for c in &opts.candidates {
        let cfg = c.apply(&opts.dcs);
        cfg.validate()?;
        let mut sse = 0.0;
        for f in 0..folds {
            let (mut xs, mut ys) = (Vec::new(), Vec::new());
            for i in (0..n).filter(|i| i % folds != f) {
                xs.push(inputs[i].as_slice());
                ys.push(outputs[i].as_slice());
            }
            let net = dcs::fit(&xs, &ys, &cfg, seed)?;
            for i in (0..n).filter(|i| i % folds == f) {
                sse += sq_err(&net.predict(&inputs[i])?, &outputs[i]);
            }
        }
        scores.push(CandidateScore {
            candidate: *c,
            inner_rms: (sse / n as f64).sqrt(),
        });
    }
    let best = scores.iter().enumerate().fold(0, |b, (i, s)| {
        if s.inner_rms < scores[b].inner_rms {
            i
        } else {
            b
        }
    });
    scores.swap(0, best);
    Ok((scores[0].candidate.apply(&opts.dcs), scores))
}

impl HumanModel {
    /// Fits the model: the shape model on `demos`, the constraint vectors from
    /// `constraints` (and the endpoints, see [`Endpoints`]), the DCS settings by
    /// the training-only search, the DCS on all of `demos`. Deterministic for a
    /// given `seed`.
    pub fn fit(
        demos: &DemoSet,
        constraints: Option<&ConstraintTable>,
        opts: &FitOptions,
        seed: u64,
    ) -> Result<Self, ModelError> {
        if demos.len() < 3 {
            return Err(ModelError::TooFew {
                got: demos.len(),
                need: 3,
            });
        }
        if !(2..=1000).contains(&opts.inner_folds) {
            return Err(ModelError::BadOption {
                field: "inner_folds",
                value: opts.inner_folds.to_string(),
                allowed: "2..=1000",
            });
        }
        let ShapeFit {
            kind,
            joints,
            dim,
            shape,
            training,
            ends,
            durations,
            base,
        } = fit_shape(demos, opts)?;
        let use_ends = match opts.endpoints {
            Endpoints::Auto => constraints.is_none(),
            Endpoints::Always => true,
            Endpoints::Never => false,
        };
        let mut names: Vec<String> = Vec::new();
        let ids: Vec<&str> = demos.ids();
        let table_rows = match constraints {
            Some(t) => {
                names.extend(t.names.iter().cloned());
                t.for_demos(&ids)?
            }
            None => vec![Vec::new(); ids.len()],
        };
        let mut inputs: Vec<Vec<f64>> = table_rows;
        if use_ends {
            for (n, k) in endpoint_names(dim).into_iter().zip(0..) {
                if names.contains(&n) {
                    continue;
                }
                names.push(n);
                for (row, e) in inputs.iter_mut().zip(&ends) {
                    row.push(e[k]);
                }
            }
        }
        if names.is_empty() {
            return Err(ModelError::NoConstraints);
        }
        let outputs: Vec<Vec<f64>> = training.iter().map(|t| t.coefficients.clone()).collect();
        let ranges = names
            .iter()
            .enumerate()
            .map(|(c, n)| ConstraintRange {
                name: n.clone(),
                min: inputs.iter().map(|r| r[c]).fold(f64::INFINITY, f64::min),
                max: inputs
                    .iter()
                    .map(|r| r[c])
                    .fold(f64::NEG_INFINITY, f64::max),
            })
            .collect();
        let (config, smoothing) = choose_dcs(&inputs, &outputs, opts, seed)?;
        let net = dcs::fit(&inputs, &outputs, &config, seed)?;
        tracing::info!(
            units = net.len(),
            components = shape.pca.len(),
            constraints = names.len(),
            "fitted the human model"
        );
        let training = training
            .into_iter()
            .zip(inputs)
            .map(|(t, x)| TrainingRecord {
                id: t.id,
                constraints: x,
                coefficients: t.coefficients,
            })
            .collect();
        Ok(Self {
            format_version: MODEL_FORMAT_VERSION,
            kind,
            joints,
            dim,
            shape,
            constraints: ranges,
            input_scaling: net.scaling().clone(),
            dcs: net,
            smoothing,
            training,
            duration_s: durations.iter().sum::<f64>() / durations.len() as f64,
            synthetic: opts.synthetic.clone(),
            seed,
            options: opts.clone(),
            base,
        })
    }

    /// The kind and the PCA of a shape model fitted to all of `demos` (what
    /// cross-validation reports as `components` and `explained`).
    pub fn fit_shape_only(
        demos: &DemoSet,
        opts: &FitOptions,
    ) -> Result<(DemoKind, crate::human::Pca), ModelError> {
        let f = fit_shape(demos, opts)?;
        Ok((f.kind, f.shape.pca))
    }

    /// Checks a deserialised model: version, shape model, dimensions.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |problem: String| Err(ModelError::BadModel { problem });
        if self.format_version != MODEL_FORMAT_VERSION {
            return bad(format!(
                "format_version {} is not {MODEL_FORMAT_VERSION}; refit the model with this mimic-learner",
                self.format_version
            ));
        }
        self.shape.validate()?;
        self.dcs.validate()?;
        if self.dcs.input_dim() != self.constraints.len() {
            return bad(format!(
                "DCS takes {} inputs for {} constraints",
                self.dcs.input_dim(),
                self.constraints.len()
            ));
        }
        if self.dcs.output_dim() != self.shape.pca.len() {
            return bad(format!(
                "DCS gives {} outputs for {} PCA components",
                self.dcs.output_dim(),
                self.shape.pca.len()
            ));
        }
        match (&self.kind, &self.shape.kind) {
            (DemoKind::Chain, ShapeKind::Chain { links })
                if links.joints() == self.joints.len() => {}
            (DemoKind::Points, ShapeKind::Points { dim }) if *dim == self.dim => {}
            _ => return bad("kind, joints and shape model disagree".into()),
        }
        if !(self.duration_s > 0.0 && self.duration_s.is_finite()) {
            return bad(format!("duration_s = {} is not positive", self.duration_s));
        }
        Ok(())
    }

    /// Reads a model from JSON text and validates it.
    pub fn from_json(text: &str) -> Result<Self, ModelError> {
        let m: Self = serde_json::from_str(text).map_err(|e| ModelError::BadModel {
            problem: e.to_string(),
        })?;
        m.validate()?;
        Ok(m)
    }

    /// The model as pretty JSON.
    pub fn to_json(&self) -> Result<String, ModelError> {
        serde_json::to_string_pretty(self).map_err(|e| ModelError::BadModel {
            problem: e.to_string(),
        })
    }

    /// The constraint names, in order.
    pub fn constraint_names(&self) -> Vec<&str> {
        self.constraints.iter().map(|c| c.name.as_str()).collect()
    }

    /// The unit of errors: `deg` for chains, the data's unit for points.
    pub fn unit(&self) -> &str {
        match self.kind {
            DemoKind::Chain => "deg",
            DemoKind::Points => &self.options.unit,
        }
    }

    /// Whether `start` and `end` ask a chain model for its end effector only
    /// (one point each) rather than full poses.
    pub fn is_effector_request(&self, start: &[Vector3<f64>], end: &[Vector3<f64>]) -> bool {
        self.kind == DemoKind::Chain && self.joints.len() > 1 && start.len() == 1 && end.len() == 1
    }

    /// The base position end-effector requests keep (chains), or an error
    /// asking to refit a model written before it was stored.
    pub fn base_position(&self) -> Result<Vector3<f64>, ModelError> {
        match (self.kind, self.base) {
            (DemoKind::Chain, Some([x, y, z])) if [x, y, z].iter().all(|v| v.is_finite()) => {
                Ok(Vector3::new(x, y, z))
            }
            (DemoKind::Chain, _) => Err(ModelError::BadRequest {
                problem: format!(
                    "this chain model has no stored base position (it was written by an older mimic-learner): refit it to generate from end-effector points, or give full start and end poses, one X,Y,Z per joint ({}) separated by `;`",
                    self.joints.join(";")
                ),
            }),
            (DemoKind::Points, _) => Err(ModelError::BadRequest {
                problem: "a point model has no chain base".into(),
            }),
        }
    }

    /// Chains: how far the end effector (the last joint) can be from the base
    /// with the model's mean link lengths (the sum along the path of links
    /// from the base to it).
    pub fn reach(&self) -> Option<f64> {
        let ShapeKind::Chain { links } = &self.shape.kind else {
            return None;
        };
        let mut j = links.joints().checked_sub(1)?;
        let mut total = 0.0;
        // Each joint but the base is the child of exactly one link; walk up.
        for _ in 0..links.len() {
            let Some(k) = links.pairs().iter().position(|&(_, c)| c == j) else {
                break;
            };
            total += self.shape.lengths.get(k).copied().unwrap_or(0.0);
            j = links.pairs()[k].0;
        }
        Some(total)
    }

    fn check_ends(&self, req: &GenerateRequest) -> Result<(), ModelError> {
        let want = match self.kind {
            DemoKind::Points => 1,
            DemoKind::Chain if self.is_effector_request(&req.start, &req.end) => 1,
            DemoKind::Chain => self.joints.len(),
        };
        for (what, v) in [("start", &req.start), ("end", &req.end)] {
            if v.len() != want {
                let need = match self.kind {
                    DemoKind::Points => format!("one {}D point", self.dim),
                    DemoKind::Chain => format!(
                        "either one position per joint ({}), {} in all, for both start and end, or one end-effector ({}) position for both",
                        self.joints.join(";"),
                        self.joints.len(),
                        self.joints.last().map_or("last joint", String::as_str)
                    ),
                };
                return Err(ModelError::BadRequest {
                    problem: format!(
                        "the {what} has {} positions; this model needs {need}",
                        v.len()
                    ),
                });
            }
            if let Some(p) = v.iter().flat_map(|p| p.iter()).find(|x| !x.is_finite()) {
                return Err(ModelError::NotFinite {
                    what: what.to_owned(),
                    value: *p,
                });
            }
        }
        Ok(())
    }

    /// The constraint vector of a request, with warnings for values outside the
    /// training range.
    pub fn inputs(&self, req: &GenerateRequest) -> Result<(Vec<f64>, Vec<String>), ModelError> {
        self.check_ends(req)?;
        let known = self.constraint_names().join(",");
        if let Some(name) = req
            .constraints
            .keys()
            .find(|n| self.constraints.iter().all(|c| &c.name != *n))
        {
            return Err(ModelError::UnknownConstraint {
                name: name.clone(),
                known,
            });
        }
        let mut warnings = Vec::new();
        let ends = if self.is_effector_request(&req.start, &req.end) {
            let base = self.base_position()?;
            let reach = self.reach().unwrap_or(f64::INFINITY);
            let effector = self.joints.last().map_or("end effector", String::as_str);
            let mut ends = Vec::with_capacity(6);
            for (what, p) in [("start", req.start[0]), ("end", req.end[0])] {
                let rel = p - base;
                if rel.norm() > reach {
                    warnings.push(format!(
                        "the {what} {effector} ({}, {}, {}) is {:.4} from the base ({}, {}, {}), farther than the chain reaches ({reach:.4}): generated with the closest placement",
                        p.x,
                        p.y,
                        p.z,
                        rel.norm(),
                        base.x,
                        base.y,
                        base.z
                    ));
                }
                ends.extend(rel.iter().copied());
            }
            ends
        } else {
            demo_endpoints(&req.start, &req.end, self.kind, 3)
        };
        let mut out = Vec::with_capacity(self.constraints.len());
        for c in &self.constraints {
            let v = match (req.constraints.get(&c.name), endpoint_binding(&c.name)) {
                (Some(v), _) => *v,
                (None, Some((end, k))) if k < self.dim => ends[usize::from(end) * 3 + k],
                _ => {
                    return Err(ModelError::MissingConstraint {
                        name: c.name.clone(),
                        known,
                    });
                }
            };
            if !v.is_finite() {
                return Err(ModelError::NotFinite {
                    what: c.name.clone(),
                    value: v,
                });
            }
            if v < c.min || v > c.max {
                warnings.push(format!(
                    "{} = {v} is outside the training range [{}, {}]: the model extrapolates",
                    c.name, c.min, c.max
                ));
            }
            out.push(v);
        }
        Ok((out, warnings))
    }

    /// Generates a movement for `req` by the DCS (the model).
    pub fn generate(&self, req: &GenerateRequest) -> Result<Generated, ModelError> {
        self.generate_with(Method::Dcs, req)
    }

    /// Baseline: the PCA mean shape placed on the request's start and end.
    pub fn mean_fit(&self, req: &GenerateRequest) -> Result<Generated, ModelError> {
        self.generate_with(Method::MeanFit, req)
    }

    /// Baseline: the nearest training demo in (normalised) constraint space,
    /// its shape placed on the request's start and end.
    pub fn nearest(&self, req: &GenerateRequest) -> Result<Generated, ModelError> {
        self.generate_with(Method::Nearest, req)
    }

    /// The coefficients `b` for constraint vector `x` by `method`.
    pub fn coefficients(&self, method: Method, x: &[f64]) -> Result<Vec<f64>, ModelError> {
        Ok(match method {
            Method::Dcs => self.dcs.predict(x)?,
            Method::MeanFit => vec![0.0; self.shape.pca.len()],
            Method::Nearest => {
                let xn = self.input_scaling.normalise(x);
                let best = self
                    .training
                    .iter()
                    .map(|t| sq_err(&self.input_scaling.normalise(&t.constraints), &xn))
                    .enumerate()
                    .fold(
                        (0, f64::INFINITY),
                        |b, (i, d)| if d < b.1 { (i, d) } else { b },
                    )
                    .0;
                self.training
                    .get(best)
                    .map(|t| t.coefficients.clone())
                    .ok_or_else(|| ModelError::BadModel {
                        problem: "no training records for the nearest baseline".into(),
                    })?
            }
        })
    }

    /// Generates by `method`: constraints → `b` → shape (eq. 3) → placed on
    /// the start and end by rotation and scale (§2.4).
    pub fn generate_with(
        &self,
        method: Method,
        req: &GenerateRequest,
    ) -> Result<Generated, ModelError> {
        let (inputs, warnings) = self.inputs(req)?;
        let b = self.coefficients(method, &inputs)?;
        let demo = self.place(&b, &req.start, &req.end, req.samples)?;
        Ok(Generated {
            demo,
            warnings,
            inputs,
            coefficients: b,
        })
    }

    /// The shape of `b` placed on `start` and `end`, at `samples` samples
    /// (chains: full poses, or end-effector points, see
    /// [`HumanModel::place_effector`]).
    pub fn place(
        &self,
        b: &[f64],
        start: &[Vector3<f64>],
        end: &[Vector3<f64>],
        samples: Option<usize>,
    ) -> Result<Trajectory, ModelError> {
        let n = self.shape.samples;
        let t: Vec<f64> = (0..n)
            .map(|i| self.duration_s * i as f64 / (n - 1) as f64)
            .collect();
        let want = samples.unwrap_or(n);
        if want < 2 {
            return Err(ModelError::BadOption {
                field: "samples",
                value: want.to_string(),
                allowed: "2 or more",
            });
        }
        let t_out: Vec<f64> = (0..want)
            .map(|i| self.duration_s * i as f64 / (want - 1) as f64)
            .collect();
        match self.shape.shape(b)? {
            Shape::Directions(d) => {
                let mut frames = if self.is_effector_request(start, end) {
                    self.place_effector(&d, &start[0], &end[0])?
                } else {
                    self.shape.place_chain(&d, start, end)?
                };
                if want != n {
                    frames = resample_frames(&t, &frames, want)?;
                }
                Ok(Trajectory::Chain(ChainDemo {
                    id: "generated".into(),
                    joints: self.joints.clone(),
                    t: t_out,
                    frames,
                }))
            }
            Shape::Points(p) => {
                let (Some(s), Some(e)) = (start.first(), end.first()) else {
                    return Err(ModelError::BadRequest {
                        problem: "no start or end point".into(),
                    });
                };
                let mut points = self.shape.place_points(&p, s, e)?;
                if want != n {
                    points = resample_points(&t, &points, want)?;
                }
                if self.dim == 2 {
                    points.iter_mut().for_each(|p| p.z = 0.0);
                }
                Ok(Trajectory::Points(PointDemo {
                    id: "generated".into(),
                    dim: self.dim,
                    t: t_out,
                    points,
                }))
            }
        }
    }

    /// A canonical chain shape placed for end-effector points `start` and `end`:
    /// built out from the stored base ([`HumanModel::base_position`]) with the
    /// mean link lengths, then rotated about the base (and, if the model's
    /// alignment scales, scaled in arc length about the first sample as in
    /// [`Similarity::apply_directions`]) to minimise
    /// `|e₀ − start|² + |e₁ − end|²`, `e₀, e₁` the end effector at the first
    /// and last sample (a least-squares two-vector rotation for each scale,
    /// the scale searched on a log grid and refined by golden section). The
    /// base stays at the stored position in every sample. Returns the joint
    /// positions of every sample.
    pub fn place_effector(
        &self,
        canonical: &DirectionPath,
        start: &Vector3<f64>,
        end: &Vector3<f64>,
    ) -> Result<Vec<Vec<Vector3<f64>>>, ModelError> {
        let ShapeKind::Chain { links } = &self.shape.kind else {
            return Err(ModelError::BadModel {
                problem: "an end-effector placement needs a chain model".into(),
            });
        };
        let base = self.base_position()?;
        let (ps, pe) = (start - base, end - base);
        let last = links.joints() - 1;
        let ends = canonical.select_samples(&[0, canonical.samples() - 1])?;
        let lengths = &self.shape.lengths;
        let freedom = self.shape.align.rotation;
        let fit = |scale: f64| -> Result<(Rotation3<f64>, f64), ModelError> {
            let scaled = Similarity {
                angles: [0.0; 3],
                scale,
            }
            .apply_directions(&ends);
            let f = scaled.to_frames(links, Vector3::zeros(), lengths)?;
            let (e0, e1) = (f[0][last], f[1][last]);
            let r = crate::human::align::best_rotation([(e0, ps), (e1, pe)].into_iter(), freedom);
            let cost = (r * e0 - ps).norm_squared() + (r * e1 - pe).norm_squared();
            Ok((r, cost))
        };
        let scale = if self.shape.align.scale {
            // Log grid over [1/4, 4], then golden section between the best
            // point's neighbours.
            let steps = 32;
            let (lo, hi) = (0.25f64.ln(), 4.0f64.ln());
            let at = |k: usize| lo + (hi - lo) * k as f64 / steps as f64;
            let mut best = (0, f64::INFINITY);
            for k in 0..=steps {
                let c = fit(at(k).exp())?.1;
                if c < best.1 {
                    best = (k, c);
                }
            }
            let (mut a, mut b) = (at(best.0.saturating_sub(1)), at((best.0 + 1).min(steps)));
            let g = (5f64.sqrt() - 1.0) / 2.0;
            let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
            let (mut f1, mut f2) = (fit(x1.exp())?.1, fit(x2.exp())?.1);
            for _ in 0..40 {
                if f1 < f2 {
                    b = x2;
                    (x2, f2) = (x1, f1);
                    x1 = b - g * (b - a);
                    f1 = fit(x1.exp())?.1;
                } else {
                    a = x1;
                    (x1, f1) = (x2, f2);
                    x2 = a + g * (b - a);
                    f2 = fit(x2.exp())?.1;
                }
            }
            let mid = (0.5 * (a + b)).exp();
            if fit(mid)?.1 <= best.1 {
                mid
            } else {
                at(best.0).exp()
            }
        } else {
            1.0
        };
        let (r, _) = fit(scale)?;
        let r_scaled = Similarity {
            angles: [0.0; 3],
            scale,
        }
        .apply_directions(canonical);
        let placed = r_scaled.map(|_, _, u| r * u);
        Ok(placed.to_frames(links, base, lengths)?)
    }

    /// The canonical (unplaced) shape of `b` as joint or point tracks, for
    /// plots: chains built from the origin with the mean link lengths.
    pub fn canonical_tracks(&self, b: &[f64]) -> Result<Vec<Vec<Vector3<f64>>>, ModelError> {
        Ok(match (self.shape.shape(b)?, &self.shape.kind) {
            (Shape::Directions(d), ShapeKind::Chain { links }) => {
                let frames = d.to_frames(links, Vector3::zeros(), &self.shape.lengths)?;
                (0..links.joints())
                    .map(|j| frames.iter().map(|f| f[j]).collect())
                    .collect()
            }
            (Shape::Points(p), _) => vec![p],
            _ => {
                return Err(ModelError::BadModel {
                    problem: "shape and kind disagree".into(),
                });
            }
        })
    }

    /// A test demo's request: its own first and last frame (or point) and its
    /// constraints (`table` row, when the model has table constraints).
    pub fn request_for(
        &self,
        demo: &DemoRef<'_>,
        table: Option<&ConstraintTable>,
    ) -> Result<GenerateRequest, ModelError> {
        let (start, end) = match demo {
            DemoRef::Points(d) => (vec![d.points[0]], vec![d.points[d.points.len() - 1]]),
            DemoRef::Chain(d) => (d.frames[0].clone(), d.frames[d.len() - 1].clone()),
        };
        let mut constraints = BTreeMap::new();
        if let Some(t) = table {
            let id = demo.id();
            let row = t.get(id).ok_or_else(|| DemoError::MissingConstraints {
                demo: id.to_owned(),
                file: t.source.clone(),
            })?;
            for (n, v) in t.names.iter().zip(row) {
                if self.constraints.iter().any(|c| &c.name == n) {
                    constraints.insert(n.clone(), *v);
                }
            }
        }
        Ok(GenerateRequest {
            start,
            end,
            constraints,
            samples: None,
        })
    }
}

/// One demo of either kind, borrowed (chains already in the model's joint
/// order).
#[derive(Debug, Clone)]
pub enum DemoRef<'a> {
    /// A point demo.
    Points(&'a PointDemo),
    /// A chain demo.
    Chain(ChainDemo),
}

impl DemoRef<'_> {
    /// The demo's id.
    pub fn id(&self) -> &str {
        match self {
            Self::Points(d) => &d.id,
            Self::Chain(d) => &d.id,
        }
    }
}

/// The shape side of a fit.
struct ShapeFit {
    kind: DemoKind,
    joints: Vec<String>,
    dim: usize,
    shape: ShapeModel,
    training: Vec<crate::human::TrainingShape>,
    ends: Vec<Vec<f64>>,
    durations: Vec<f64>,
    base: Option<[f64; 3]>,
}

fn fit_shape(demos: &DemoSet, opts: &FitOptions) -> Result<ShapeFit, ModelError> {
    let mut shape_opts = opts.shape;
    let mut base = None;
    let (kind, joints, dim, shape, training, ends, durations) = match demos {
        DemoSet::Points(d) => {
            let dim = d.first().map_or(3, |d| d.dim);
            let (shape, training) = ShapeModel::fit_points(d, &shape_opts)?;
            let ends: Vec<Vec<f64>> = d
                .iter()
                .map(|d| {
                    demo_endpoints(
                        &d.points[..1],
                        &d.points[d.points.len() - 1..],
                        DemoKind::Points,
                        dim,
                    )
                })
                .collect();
            let durations: Vec<f64> = d.iter().map(|d| duration(&d.t)).collect();
            (
                DemoKind::Points,
                Vec::new(),
                dim,
                shape,
                training,
                ends,
                durations,
            )
        }
        DemoSet::Chains(d) => {
            let have = d.first().map(|d| d.joints.clone()).unwrap_or_default();
            let (joints, links) = chain_links(&opts.chain, &have)?;
            let names: Vec<&str> = joints.iter().map(String::as_str).collect();
            let selected = d
                .iter()
                .map(|d| d.select(&names).map_err(ModelError::from))
                .collect::<Result<Vec<_>, _>>()?;
            if selected
                .iter()
                .all(|d| d.frames.iter().flatten().all(|p| p.z == 0.0))
            {
                shape_opts.align.rotation = RotationFreedom::AboutZ;
            }
            let (shape, training) = ShapeModel::fit_chains(&selected, &links, &shape_opts)?;
            let ends = selected
                .iter()
                .map(|d| demo_endpoints(&d.frames[0], &d.frames[d.len() - 1], DemoKind::Chain, 3))
                .collect();
            let durations = selected.iter().map(|d| duration(&d.t)).collect();
            let mean_base = selected
                .iter()
                .map(|d| d.frames[0][0])
                .sum::<Vector3<f64>>()
                / selected.len().max(1) as f64;
            base = Some([mean_base.x, mean_base.y, mean_base.z]);
            (DemoKind::Chain, joints, 3, shape, training, ends, durations)
        }
    };
    Ok(ShapeFit {
        kind,
        joints,
        dim,
        shape,
        training,
        ends,
        durations,
        base,
    })
}

/// The duration of a demo (last time minus first; 0 for one sample).
fn duration(t: &[f64]) -> f64 {
    match (t.first(), t.last()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    }
}

/// The direction path of chain frames under `links` (for error measures).
pub(crate) fn frames_directions(
    frames: &[Vec<Vector3<f64>>],
    links: &Links,
) -> Result<DirectionPath, ModelError> {
    Ok(DirectionPath::from_frames(frames, links)?)
}
