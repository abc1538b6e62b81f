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
//! - **What generates** is chosen on the training demos only, by
//!   [`FitOptions::selection`]: [`Selection::Guarded`] (the default, see
//!   `select.rs`) scores the DCS variants and the baselines by held-out
//!   generated movements and bounds the DCS; [`Selection::Paper`] and
//!   [`Selection::Search`] keep the DCS, choosing its smoothing as below.
//! - **DCS smoothing** (paper and search selections) is chosen on the training
//!   demos only (dcs.md, last paragraph): every candidate of
//!   [`FitOptions::candidates`] is scored by `inner_folds`-fold
//!   cross-validation *within the training set* (RMS error of the held-out
//!   `b`, which by the orthonormality of the PCA equals the error of the
//!   reconstructed features), and the best is refitted on all training demos.
//!   Test folds are never seen.
//! - **Bodies** (chains, [`FitOptions::body`]): each demo can be taken into its
//!   person's body frame first ([`body`]), so that a model of one person
//!   generates for another.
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

pub mod body;
pub mod eval;
mod fit;
mod generate;
mod select;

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
    /// The settings of `config` that a candidate varies (the inverse of
    /// [`Candidate::apply`]).
    pub fn of(config: &DcsConfig) -> Self {
        Self {
            output: config.output,
            width_factor: config.width_factor,
            support: config.support,
            max_units: config.max_units,
            target_error: config.target_error,
        }
    }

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

/// How [`HumanModel::fit`] decides what generates (compared side by side in
/// EVALUATION.md, "Selection modes").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Selection {
    /// The paper as written (§2.3-2.4): PCA components by explained variance,
    /// the DCS of eq. 5 (constant outputs over the winner and its neighbours;
    /// the candidates of [`FitOptions::candidates`] of that kind, only their
    /// stopping error chosen by the inner folds on `b`), generation by the DCS
    /// wherever it is asked, inside the training constraints or not.
    Paper,
    /// Every candidate of [`FitOptions::candidates`] scored by the inner folds
    /// on `b` (RMS of the held-out coefficients), q by explained variance,
    /// generation by the DCS, unbounded: the model before guarded selection.
    Search,
    /// The default. Held-out folds of the training demos (leave-one-out with
    /// up to [`LOO_MAX_DEMOS`]) score, by the error of the generated movement
    /// against the held-out one (the measure of `cv`), the two baselines, the
    /// nearest demo shrunk towards the mean ([`SHRINK_WEIGHTS`]) and every DCS
    /// candidate at several explained-variance levels ([`GUARD_LEVELS`] up to
    /// the option's); the simplest variant within one standard error of the
    /// best generates (with few demos the choosing itself is checked by nested
    /// leave-one-out; details in `select.rs`). The DCS's output is bounded
    /// ([`Guard`]): its coefficients are clamped to the training range grown
    /// by [`GUARD_MARGIN`], and for constraints farther from every training
    /// demo than the median spacing of the training demos it is blended
    /// towards the nearest training demo's shape, reaching it at twice that
    /// distance. Chains placed on full poses turn no link by more than
    /// [`PLACEMENT_MAX_TURN`].
    #[default]
    Guarded,
}

/// Up to this many demos, [`Selection::Guarded`] scores by leave-one-out;
/// above it by [`FitOptions::inner_folds`] folds.
pub const LOO_MAX_DEMOS: usize = 20;

/// The explained-variance levels [`Selection::Guarded`] tries below the
/// option's own ([`ShapeOptions::components`]).
pub const GUARD_LEVELS: [f64; 3] = [0.5, 0.8, 0.9];

/// A guarded chain model places a shape on full start and end poses so that
/// no link turns more than this from its first direction (150°, beyond the
/// range of any human joint in one movement): the paper's placement (§2.4)
/// scales a shape's turning to meet the requested start and end, and a shape
/// that turns little, asked to turn much, is stretched until its links wrap
/// round.
pub const PLACEMENT_MAX_TURN: f64 = 150.0 * std::f64::consts::PI / 180.0;

/// The weights of the shrunk nearest demo [`Selection::Guarded`] tries.
pub const SHRINK_WEIGHTS: [f64; 3] = [0.25, 0.5, 0.75];

/// How far beyond the training coefficients' range (as a fraction of it, per
/// component) a guarded DCS may go.
pub const GUARD_MARGIN: f64 = 0.25;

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
    /// How the fit decides what generates.
    pub selection: Selection,
    /// Chains: normalise every demo into its person's body frame first
    /// ([`body`]); `None`: the recording's coordinates.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body: Option<body::BodyOptions>,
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
            selection: Selection::default(),
            body: None,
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
    /// `None` when nothing was scored (one candidate, too few demos, or the
    /// guarded selection, whose scores are in [`Guard::scores`]); models
    /// written before it was optional hold NaN there, which reads as `None`.
    pub inner_rms: Option<f64>,
}

/// One variant [`Selection::Guarded`] scored, and its held-out errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariantScore {
    /// The DCS or a baseline.
    pub method: Method,
    /// The explained-variance level (DCS variants; `None`: the option's
    /// components rule was not a level, or a baseline).
    pub explained: Option<f64>,
    /// The DCS settings (DCS variants).
    pub candidate: Option<Candidate>,
    /// The weight of a shrunk nearest demo.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shrink: Option<f64>,
    /// The standard error of the mean paired difference of its held-out
    /// errors from the better baseline's.
    #[serde(default)]
    pub paired_se: f64,
    /// Mean error of the held-out demos (the unit of [`HumanModel::unit`]).
    pub mean_error: f64,
    /// The worst held-out demo's error.
    pub max_error: f64,
}

/// What [`Selection::Guarded`] chose, and the bounds of the DCS.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Guard {
    /// What generates.
    pub method: Method,
    /// The PCA components the DCS predicts (the first ones; the rest are 0).
    pub components: usize,
    /// The explained-variance level of the chosen DCS variant, if it was one.
    pub explained: Option<f64>,
    /// The weight `w` of [`Method::ShrunkNearest`], in [0, 1].
    #[serde(default)]
    pub shrink: f64,
    /// The median distance of a training demo to its nearest other one, in
    /// the normalised constraint space: the DCS is used as is within it of a
    /// training demo and blended into the nearest demo's shape beyond.
    pub spacing: f64,
    /// Lower bound of each coefficient of the DCS's output.
    pub lower: Vec<f64>,
    /// Upper bound of each coefficient.
    pub upper: Vec<f64>,
    /// Held-out folds of the scoring (the number of demos: leave-one-out).
    pub folds: usize,
    /// Every variant scored; the chosen one first.
    pub scores: Vec<VariantScore>,
    /// Why, in one sentence (printed by `fit`).
    pub reason: String,
}

/// The training demo nearest to a request's constraints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NearestTraining {
    /// Its id.
    pub demo: String,
    /// The distance in the normalised constraint space (every constraint
    /// scaled so that its training values span [0, 1]).
    pub distance: f64,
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
    /// What [`Selection::Guarded`] chose, and the DCS's bounds; `None` for the
    /// other selections and for models written before it existed (they
    /// generate by the unbounded DCS).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guard: Option<Guard>,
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
    /// What generated it.
    pub method: Method,
    /// The training demo nearest to the request's constraints.
    pub nearest: NearestTraining,
    /// How far a guarded DCS was blended into the nearest demo's shape, in
    /// [0, 1] (0: the DCS as is).
    pub blend: f64,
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
    /// The nearest training demo's `b` shrunk towards the mean shape:
    /// `w·b`, `w` = [`Guard::shrink`] (guarded models only).
    ShrunkNearest,
}

impl Method {
    /// Its name in reports and on the command line's `--method`: `dcs`,
    /// `mean_fit`, `nearest`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dcs => "dcs",
            Self::MeanFit => "mean_fit",
            Self::Nearest => "nearest",
            Self::ShrunkNearest => "shrunk_nearest",
        }
    }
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

impl HumanModel {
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
        let predicted = self
            .guard
            .as_ref()
            .map_or(self.shape.pca.len(), |g| g.components);
        if self.dcs.output_dim() != predicted || predicted > self.shape.pca.len() {
            return bad(format!(
                "DCS gives {} outputs for {predicted} of {} PCA components",
                self.dcs.output_dim(),
                self.shape.pca.len()
            ));
        }
        if let Some(g) = &self.guard {
            let q = self.shape.pca.len();
            if g.lower.len() != q
                || g.upper.len() != q
                || g.lower.iter().zip(&g.upper).any(|(l, u)| !(l <= u))
                || !(g.spacing >= 0.0 && g.spacing.is_finite())
            {
                return bad("the guard's bounds do not fit the PCA components".into());
            }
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

/// The direction path of chain frames under `links` (for error measures).
pub(crate) fn frames_directions(
    frames: &[Vec<Vector3<f64>>],
    links: &Links,
) -> Result<DirectionPath, ModelError> {
    Ok(DirectionPath::from_frames(frames, links)?)
}
