//! The hyperparameters of a [`Dcs`](super::Dcs) and the errors of the module.
//!
//! No published DCS hyperparameters were found (`shared/notes/dcs.md`); the
//! defaults sit inside the Growing Neural Gas / Growing Cell Structures ranges
//! that the notes collect, and each field says which value was taken and why.

use serde::{Deserialize, Serialize};

/// Most units any network may have ([`DcsConfig::max_units`]): work per
/// [`Dcs::predict`](super::Dcs::predict) is linear in the number of units.
pub const MAX_UNITS: usize = 10_000;

/// Largest `k` of [`Support::Nearest`] (the support is kept on the stack).
pub const MAX_NEAREST: usize = 32;

/// Which units take part in the normalised RBF output (paper eq. 5) and in the
/// delta rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Support {
    /// The winner and the units it is connected to, `A_p(x)` of eq. 5 (the
    /// paper's choice, the default). The output jumps where the winner changes
    /// (the support changes with it); with constant outputs this limits the
    /// accuracy (see [`OutputMode`]).
    #[default]
    WinnerAndNeighbours,
    /// The `k` units nearest to the input (`1 <= k <=` [`MAX_NEAREST`]),
    /// independent of the graph: a blend rather than a switch when there are
    /// few units (`dcs.md`, "With few demonstrations"), and continuous in
    /// practice once the `k`-th unit's weight is negligible. Measured on the 2-D
    /// test mapping with constant outputs: `k` = 32, `width_factor` 1.5 reaches
    /// a held-out RMS of 0.023 with 75 units, where the winner and its
    /// neighbours give 0.095 with 60 (and no better with 200).
    Nearest {
        /// How many units.
        k: usize,
    },
}

/// What a unit's output is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputMode {
    /// A constant vector `o_i` per unit (eq. 5 as printed, the default). The
    /// output is a convex combination of unit outputs, so it never leaves their
    /// range; but a slope needs many units (each region is nearly flat).
    #[default]
    Constant,
    /// A local linear map per unit: near its centre `w_i` the unit's output is
    /// `o_i + A_i (x̃ - w_i)` (`x̃` the normalised input, `A_i` an
    /// `output_dim × input_dim` Jacobian); eq. 5 blends these local maps. `A_i`
    /// is learned by the delta rule during training and estimated by least
    /// squares from the connected units when a sample is inserted with
    /// [`Dcs::insert`](super::Dcs::insert). The most accurate mode per unit
    /// (measured: 2-D test mapping 0.018 held-out RMS with 15-22 units, 1-D
    /// 0.013 with 11-14, against 0.095 and 0.026 for constant outputs), and
    /// what the robot's memory of remembered solutions should use. Beyond the
    /// training data it extrapolates linearly.
    LocalLinear,
}

/// The error at which training stops growing the network: the root mean square
/// of `||y - F(x)||` (Euclidean norm of the output error) over samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum ErrorTarget {
    /// In output units, `>= 0`.
    Absolute(f64),
    /// As a fraction, `>= 0`, of the spread of the training outputs (the root
    /// mean square of `||y - mean(y)||`; online, a running estimate over every
    /// target seen). Scale-free, so the same default suits PCA coefficients and
    /// Q-values.
    Relative(f64),
}

impl ErrorTarget {
    /// The target in output units for outputs of the given spread.
    pub fn threshold(&self, output_spread: f64) -> f64 {
        match *self {
            ErrorTarget::Absolute(a) => a,
            ErrorTarget::Relative(r) => r * output_spread,
        }
    }

    fn value(&self) -> f64 {
        match *self {
            ErrorTarget::Absolute(a) | ErrorTarget::Relative(a) => a,
        }
    }
}

/// Every hyperparameter of a [`Dcs`](super::Dcs), named after `dcs.md`.
///
/// Distances and widths are in the normalised input space (see
/// [`InputScaling`](super::InputScaling)): after batch fitting each input
/// dimension of the training data spans [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DcsConfig {
    /// Upper bound on units, `2 <= max_units <=` [`MAX_UNITS`]. Default 200, the
    /// paper's bound for the Q-function (§3.2.3); the human model's fits should
    /// set their own (the paper grew 6-11 units for 100 samples).
    pub max_units: usize,
    /// Growth stops when the error falls to this ([`ErrorTarget`]); batch
    /// training then stops. Default `Relative(0.02)`, 2 % of the outputs'
    /// spread: on the noise-free test mappings it is reached by 11-23 units in
    /// 1-D and, with local linear maps, 12-22 in 2-D; noisy data (the paper's
    /// tracker) needs a target near the noise, chosen by
    /// [`choose_smoothing`](super::choose_smoothing).
    pub target_error: ErrorTarget,
    /// `eps_b`, the winner's step toward the input, in (0, 1]. Default 0.05,
    /// the low end of dcs.md's 0.05-0.1: the centres settle, and the output layer
    /// is refitted to them.
    pub eps_winner: f64,
    /// `eps_n`, each neighbour's step toward the input, in [0, `eps_winner`].
    /// Default 0.005, the middle of 0.002-0.01.
    pub eps_neighbour: f64,
    /// `alpha`, the factor by which every connection of the winner decays at each
    /// step, in (0, 1). Default 0.92 (range 0.9-0.95): with `edge_threshold` 0.02
    /// an edge the winner does not refresh dies after ln 0.02 / ln 0.92 ≈ 47 of
    /// its wins, like GNG's age limit of 50.
    pub edge_decay: f64,
    /// `theta`, the strength below which a connection is removed, in (0, 1).
    /// Default 0.02 (range 0.01-0.05). A connection whose removal would split the
    /// graph is kept at this strength instead (the graph stays connected).
    pub edge_threshold: f64,
    /// `lambda`, steps between resource-driven insertions, `>= 1`. Default 100
    /// (range 50-200): one insertion per epoch of the paper's 100 samples.
    pub insert_every: usize,
    /// `beta`, the fraction of every unit's resource that decays per step, in
    /// [0, 1). Default 0.005 (GNG's `d` = 0.995): a resource forgets over ~200
    /// steps, two insertion periods.
    pub resource_decay: f64,
    /// Factor, in (0, 1], applied to the resources of the two units between which
    /// a unit was inserted (GNG's `alpha`), so the next insertion goes elsewhere.
    /// Default 0.5.
    pub resource_split: f64,
    /// Smallest fraction `g`, in (0, 0.5], of the way from the unit of largest
    /// resource `q` to its neighbour `f` at which a unit is inserted. The new unit
    /// is placed at the resource-weighted mean `(tau_q w_q + tau_f w_f) /
    /// (tau_q + tau_f)`, i.e. `g = tau_f / (tau_q + tau_f) <= 0.5`, nearer the unit
    /// with more error (`dcs.md` writes the weight the other way round, which puts
    /// the new unit in the Voronoi cell of the unit with less error); `g` is
    /// clamped to at least this so the new unit never lands on top of `q`.
    /// Default 0.25. (Measured: the other orientation gives held-out errors
    /// within a few per cent of these on the test mappings, so the choice is
    /// not critical.)
    pub insert_fraction_min: f64,
    /// `eta`, the delta-rule learning rate of the outputs, in (0, 1]. Default 0.1
    /// (range 0.05-0.2).
    pub learning_rate: f64,
    /// Learning rate of the Jacobians in [`OutputMode::LocalLinear`], in [0, 1].
    /// The update is normalised by the unit's width squared, `A_i += rate · g_i e
    /// (x̃ - w_i)ᵀ / sigma_i²`, so that it moves the local map's value one width
    /// from the centre about as much as `learning_rate` moves `o_i`. Default 0.1,
    /// equal to `learning_rate` (measured: 0.02 and 0.05 learn markedly slower
    /// online, 0.2 is no better at `learning_rate` 0.1).
    pub jacobian_rate: f64,
    /// Width factor: `sigma_i = width_factor * distance from unit i to its
    /// nearest connected unit`, in (0, 100]. (dcs.md offers this or the mean
    /// length of the unit's connections; the nearest one was taken because the
    /// mean is inflated by a long connection kept to hold the graph together,
    /// and because it keeps the recall solve of [`Dcs::insert`](super::Dcs::insert)
    /// well conditioned.) Default 0.75: the nearest neighbour, 1/0.75 widths
    /// away, weighs `exp(-1 / (2 · 0.75²))` ≈ 0.41 of a unit at zero distance,
    /// enough overlap for a blend without washing out the winner.
    /// Measured on the test mappings (constant outputs: 0.5 and 1.5 worse on
    /// both; local linear maps: 1.0-1.5 somewhat better in 2-D) and on a memory
    /// of 5-15 remembered samples (1.0 lets the recall solve overshoot:
    /// interpolation RMS 0.19 against 0.14 at 0.75). Choose it per data set with
    /// [`choose_smoothing`](super::choose_smoothing).
    pub width_factor: f64,
    /// Floor of every width, normalised units, in (0, 1]. Default 1e-3 (a
    /// thousandth of the training range): keeps two nearly coincident units from
    /// making a zero width.
    pub min_width: f64,
    /// Which units blend in the output. Default [`Support::WinnerAndNeighbours`].
    pub support: Support,
    /// Constant outputs or local linear maps. Default [`OutputMode::Constant`].
    pub output: OutputMode,
    /// Batch training: most epochs of growth, `>= 1`. Default 300: with 100
    /// samples and one insertion per 100 steps, room to grow to the default
    /// 200 units and settle.
    pub max_epochs: usize,
    /// Batch training without `least_squares_outputs`: epochs of the delta rule
    /// alone (centres and graph frozen) after growth stopped at `max_units` or
    /// `max_epochs`, `<= 100000`. Default 10.
    pub settle_epochs: usize,
    /// Batch training solves the output layer (outputs, and Jacobians for local
    /// linear maps) by ridge least squares over the training samples after every
    /// epoch and at the end: the fixed point the delta rule converges to for the
    /// current centres and widths, so the error that gates growth and stopping is
    /// that of a converged output layer, not of a lagging one. Default true
    /// (measured on the 2-D test mapping with local linear maps: 0.013 held-out
    /// RMS with 25 units against 0.09 by the delta rule alone). Skipped when the
    /// output layer has more than
    /// [`MAX_SOLVE_UNKNOWNS`](super::network::MAX_SOLVE_UNKNOWNS) unknowns per
    /// output (units, times `1 + input_dim` for local linear maps).
    pub least_squares_outputs: bool,
    /// Ridge of that least-squares solve, relative to the mean diagonal of the
    /// normal equations, in [0, 1]; it pulls each unknown toward its current
    /// value (the delta rule's). Default 1e-3:
    /// measured on the test mappings, 1e-6 lets units that few samples reach
    /// take wild values (held-out RMS up to 20x worse), 1e-2 starts to bias.
    pub output_ridge: f64,
    /// Ridge of the recall solve of [`Dcs::insert`](super::Dcs::insert),
    /// relative to the mean diagonal of its normal equations, in [0, 1]; it pulls
    /// each remembered unit's output toward its remembered output. Default 1e-6:
    /// the system is square and, with widths that follow the spacing of the
    /// units, diagonally dominant, so recall is exact to about 1e-6 of the
    /// outputs; the ridge only guards against a singular system.
    pub recall_ridge: f64,
    /// Ridge of the least-squares Jacobian estimate of
    /// [`Dcs::insert`](super::Dcs::insert) in [`OutputMode::LocalLinear`],
    /// relative to the mean squared extent of the neighbours' displacements, in
    /// [0, 1]. With fewer (or more nearly collinear) neighbours than input
    /// dimensions, the estimate is then the smallest Jacobian that fits them
    /// instead of an arbitrarily steep one. Default 0.01: shrinks a well-spread
    /// neighbourhood's Jacobian by ~1 %; measured on memories of 5-15 samples of
    /// a smooth 2-D map, 1e-3 leaves worst-case errors twice as large, 0.1 is
    /// no better on average.
    pub jacobian_ridge: f64,
    /// [`Dcs::insert`](super::Dcs::insert) at a point this close (normalised
    /// units, in [0, 1]) to a unit updates that unit instead of adding one.
    /// Default 1e-6.
    pub merge_distance: f64,
}

impl Default for DcsConfig {
    fn default() -> Self {
        Self {
            max_units: 200,
            target_error: ErrorTarget::Relative(0.02),
            eps_winner: 0.05,
            eps_neighbour: 0.005,
            edge_decay: 0.92,
            edge_threshold: 0.02,
            insert_every: 100,
            resource_decay: 0.005,
            resource_split: 0.5,
            insert_fraction_min: 0.25,
            learning_rate: 0.1,
            jacobian_rate: 0.1,
            width_factor: 0.75,
            min_width: 1e-3,
            support: Support::WinnerAndNeighbours,
            output: OutputMode::Constant,
            max_epochs: 300,
            settle_epochs: 10,
            least_squares_outputs: true,
            output_ridge: 1e-3,
            recall_ridge: 1e-6,
            jacobian_ridge: 1e-2,
            merge_distance: 1e-6,
        }
    }
}

impl DcsConfig {
    /// Checks every field against the range its documentation gives.
    pub fn validate(&self) -> Result<(), DcsError> {
        let reals: [(&'static str, f64, bool, &'static str); 15] = [
            (
                "target_error",
                self.target_error.value(),
                self.target_error.value() >= 0.0,
                "[0, inf)",
            ),
            (
                "eps_winner",
                self.eps_winner,
                self.eps_winner > 0.0 && self.eps_winner <= 1.0,
                "(0, 1]",
            ),
            (
                "eps_neighbour",
                self.eps_neighbour,
                self.eps_neighbour >= 0.0 && self.eps_neighbour <= self.eps_winner,
                "[0, eps_winner]",
            ),
            (
                "edge_decay",
                self.edge_decay,
                self.edge_decay > 0.0 && self.edge_decay < 1.0,
                "(0, 1)",
            ),
            (
                "edge_threshold",
                self.edge_threshold,
                self.edge_threshold > 0.0 && self.edge_threshold < 1.0,
                "(0, 1)",
            ),
            (
                "resource_decay",
                self.resource_decay,
                self.resource_decay >= 0.0 && self.resource_decay < 1.0,
                "[0, 1)",
            ),
            (
                "resource_split",
                self.resource_split,
                self.resource_split > 0.0 && self.resource_split <= 1.0,
                "(0, 1]",
            ),
            (
                "insert_fraction_min",
                self.insert_fraction_min,
                self.insert_fraction_min > 0.0 && self.insert_fraction_min <= 0.5,
                "(0, 0.5]",
            ),
            (
                "learning_rate",
                self.learning_rate,
                self.learning_rate > 0.0 && self.learning_rate <= 1.0,
                "(0, 1]",
            ),
            (
                "jacobian_rate",
                self.jacobian_rate,
                self.jacobian_rate >= 0.0 && self.jacobian_rate <= 1.0,
                "[0, 1]",
            ),
            (
                "width_factor",
                self.width_factor,
                self.width_factor > 0.0 && self.width_factor <= 100.0,
                "(0, 100]",
            ),
            (
                "min_width",
                self.min_width,
                self.min_width > 0.0 && self.min_width <= 1.0,
                "(0, 1]",
            ),
            (
                "output_ridge",
                self.output_ridge,
                self.output_ridge >= 0.0 && self.output_ridge <= 1.0,
                "[0, 1]",
            ),
            (
                "recall_ridge",
                self.recall_ridge,
                self.recall_ridge >= 0.0 && self.recall_ridge <= 1.0,
                "[0, 1]",
            ),
            (
                "jacobian_ridge",
                self.jacobian_ridge,
                self.jacobian_ridge >= 0.0 && self.jacobian_ridge <= 1.0,
                "[0, 1]",
            ),
        ];
        for (field, value, ok, range) in reals {
            if !value.is_finite() {
                return Err(DcsError::NonFinite { field, value });
            }
            if !ok {
                return Err(DcsError::OutOfRange {
                    field,
                    value,
                    range,
                });
            }
        }
        let md = self.merge_distance;
        if !md.is_finite() {
            return Err(DcsError::NonFinite {
                field: "merge_distance",
                value: md,
            });
        }
        if !(0.0..=1.0).contains(&md) {
            return Err(DcsError::OutOfRange {
                field: "merge_distance",
                value: md,
                range: "[0, 1]",
            });
        }
        let k = match self.support {
            Support::WinnerAndNeighbours => 1,
            Support::Nearest { k } => k,
        };
        let counts: [(&'static str, usize, bool, &'static str); 4] = [
            (
                "max_units",
                self.max_units,
                (2..=MAX_UNITS).contains(&self.max_units),
                "[2, 10000]",
            ),
            (
                "insert_every",
                self.insert_every,
                self.insert_every >= 1,
                "[1, inf)",
            ),
            (
                "max_epochs",
                self.max_epochs,
                self.max_epochs >= 1,
                "[1, inf)",
            ),
            ("support.k", k, (1..=MAX_NEAREST).contains(&k), "[1, 32]"),
        ];
        for (field, value, ok, range) in counts {
            if !ok {
                return Err(DcsError::BadCount {
                    field,
                    value,
                    range,
                });
            }
        }
        if self.settle_epochs > 100_000 {
            return Err(DcsError::BadCount {
                field: "settle_epochs",
                value: self.settle_epochs,
                range: "[0, 100000]",
            });
        }
        Ok(())
    }
}

/// Everything that can go wrong with a [`Dcs`](super::Dcs).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DcsError {
    /// A configuration value is NaN or infinite.
    #[error("{field} is not finite ({value})")]
    NonFinite {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A configuration value is outside its range.
    #[error("{field} = {value} is outside {range}")]
    OutOfRange {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The accepted range, in interval notation.
        range: &'static str,
    },
    /// A count in the configuration is outside its range.
    #[error("{field} = {value} is outside {range}")]
    BadCount {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: usize,
        /// The accepted range, in interval notation.
        range: &'static str,
    },
    /// A network needs at least one input and one output dimension.
    #[error("{what} dimension must be at least 1, got 0")]
    ZeroDimension {
        /// `"input"` or `"output"`.
        what: &'static str,
    },
    /// A vector has the wrong length.
    #[error("{what} has {got} dimensions, expected {expected}")]
    DimensionMismatch {
        /// Which vector, e.g. `"input"`, `"output"`, `"input 17"`.
        what: String,
        /// The network's dimension.
        expected: usize,
        /// The vector's length.
        got: usize,
    },
    /// A vector holds NaN or an infinity.
    #[error("{what}[{dim}] is not finite ({value})")]
    NonFiniteValue {
        /// Which vector, e.g. `"input"`, `"output 3"`.
        what: String,
        /// The offending component.
        dim: usize,
        /// Its value.
        value: f64,
    },
    /// Inputs and outputs of a training set differ in number.
    #[error("{inputs} inputs but {outputs} outputs")]
    LengthMismatch {
        /// Number of inputs.
        inputs: usize,
        /// Number of outputs.
        outputs: usize,
    },
    /// Too few training samples.
    #[error("{what} needs at least {need} samples, got {got}")]
    TooFewSamples {
        /// Which operation.
        what: &'static str,
        /// Samples needed.
        need: usize,
        /// Samples given.
        got: usize,
    },
    /// A prediction was asked of a network without units.
    #[error("the network has no units yet")]
    Empty,
    /// [`Dcs::insert`](super::Dcs::insert) on a full network.
    #[error("the network is full ({max_units} units)")]
    Full {
        /// The unit bound.
        max_units: usize,
    },
    /// An input scaling with a non-positive or non-finite scale, or a non-finite
    /// offset.
    #[error(
        "input scaling: {field}[{dim}] = {value} (offsets must be finite, scales finite and > 0)"
    )]
    BadScaling {
        /// `"offset"` or `"scale"`.
        field: &'static str,
        /// The dimension.
        dim: usize,
        /// Its value.
        value: f64,
    },
    /// A stored network of another format version.
    #[error("DCS format version {found} is not supported (this build reads {supported})")]
    UnsupportedFormat {
        /// The stored version.
        found: u32,
        /// The version this build reads and writes.
        supported: u32,
    },
    /// A stored network is inconsistent (checked on deserialisation).
    #[error("invalid DCS network: {reason}")]
    Invalid {
        /// What is wrong, naming the unit and value.
        reason: String,
    },
    /// [`choose_smoothing`](super::choose_smoothing) without candidates.
    #[error("no smoothing candidates given")]
    NoCandidates,
}
