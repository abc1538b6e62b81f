//! How a batch fit went: the report a [`Dcs`](super::Dcs) made by
//! [`fit()`](super::fit()) keeps.

use serde::{Deserialize, Serialize};

/// Why batch training stopped growing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The training RMS error reached [`DcsConfig::target_error`](super::DcsConfig::target_error).
    TargetReached,
    /// The network reached [`DcsConfig::max_units`](super::DcsConfig::max_units), or as many units as
    /// there are samples.
    UnitCap,
    /// [`DcsConfig::max_epochs`](super::DcsConfig::max_epochs) epochs passed.
    EpochLimit,
}

/// How a batch fit went ([`Dcs::fit_report`](super::Dcs::fit_report)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitReport {
    /// Training samples.
    pub samples: usize,
    /// Epochs of growth (full adaptation steps).
    pub epochs: usize,
    /// Epochs of output-only training after growth stopped.
    pub settle_epochs: usize,
    /// Training steps (one per sample per epoch).
    pub steps: u64,
    /// Units at the end.
    pub units: usize,
    /// Final root-mean-square of `||y - F(x)||` over the training samples, output
    /// units.
    pub train_rms: f64,
    /// The error target in output units.
    pub target_rms: f64,
    /// Spread of the training outputs (root mean square of `||y - mean||`).
    pub output_spread: f64,
    /// Why growth stopped.
    pub stop: StopReason,
    /// Whether the output layer was solved by least squares at the end
    /// ([`DcsConfig::least_squares_outputs`](super::DcsConfig::least_squares_outputs); false also when the solve failed).
    pub least_squares: bool,
}
