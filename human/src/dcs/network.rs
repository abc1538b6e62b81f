//! The network: its units and their lateral connections, its serialised form
//! and its invariants. Recall (the normalised RBF output, paper eq. 5) is in
//! `network/recall.rs`, online adaptation and insertion in
//! `network/train.rs`.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::config::{DcsConfig, DcsError, MAX_NEAREST, OutputMode, Support};
use super::report::FitReport;
use super::scaling::InputScaling;

mod recall;
mod train;

/// Version of the serialised form of a [`Dcs`]; a stored network of another
/// version is refused ([`DcsError::UnsupportedFormat`]).
pub const DCS_FORMAT_VERSION: u32 = 1;

/// Inputs of up to this many dimensions are normalised on the stack in
/// [`Dcs::predict_into`] (larger ones allocate one vector per call).
const STACK_DIM: usize = 64;

/// Most unknowns per output of a least-squares solve (the batch output layer,
/// the recall of remembered units): the normal equations take `8 · n²` bytes
/// (18 MB) and `n³ / 3` flops. Larger systems are not solved; the delta rule's
/// outputs (or the remembered outputs themselves) stand.
pub const MAX_SOLVE_UNKNOWNS: usize = 1500;

/// One end of a lateral connection, as stored in a [`Unit`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// Index of the connected unit.
    pub unit: usize,
    /// Connection strength `c_ij`, in (0, 1]; the same at both ends.
    pub strength: f64,
}

/// A lateral connection, listed once ([`Dcs::edges`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Edge {
    /// The lower unit index.
    pub a: usize,
    /// The higher unit index.
    pub b: usize,
    /// Connection strength, in (0, 1].
    pub strength: f64,
}

/// A unit (neuron) of the network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Unit {
    /// Centre `w_i` in the normalised input space (see [`InputScaling`];
    /// [`InputScaling::denormalise`] gives it in input units).
    pub centre: Vec<f64>,
    /// Output `o_i` (the unit's output at its centre).
    pub output: Vec<f64>,
    /// Jacobian `A_i`, `output_dim × input_dim`, row-major, with respect to the
    /// normalised input; empty unless [`OutputMode::LocalLinear`].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub jacobian: Vec<f64>,
    /// Width `sigma_i` of the unit's Gaussian, normalised units, `> 0`.
    pub width: f64,
    /// Resource `tau_i`: decaying accumulated output error, `>= 0`.
    pub resource: f64,
    /// For a unit added by [`Dcs::insert`]: the sample's output, which the
    /// network reproduces at the centre (the remembered solution). Such a unit's
    /// centre never moves.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub remembered: Option<Vec<f64>>,
    /// Lateral connections to other units (each also listed at the other end).
    pub links: Vec<Link>,
}

impl Unit {
    /// The unit's output at the normalised input `xn`: `o_i`, plus
    /// `A_i (xn - w_i)` for a local linear map, added into `out`, scaled by `g`.
    #[inline]
    fn add_value(&self, xn: &[f64], g: f64, out: &mut [f64]) {
        let n = self.centre.len();
        if self.jacobian.is_empty() {
            for (o, v) in out.iter_mut().zip(&self.output) {
                *o += g * v;
            }
        } else {
            for (r, (o, v)) in out.iter_mut().zip(&self.output).enumerate() {
                let row = &self.jacobian[r * n..(r + 1) * n];
                let lin: f64 = row
                    .iter()
                    .zip(xn.iter().zip(&self.centre))
                    .map(|(a, (x, w))| a * (x - w))
                    .sum();
                *o += g * (v + lin);
            }
        }
    }

    /// Squared distance from the centre to `xn`.
    #[inline]
    fn dist2(&self, xn: &[f64]) -> f64 {
        self.centre
            .iter()
            .zip(xn)
            .map(|(w, x)| (x - w) * (x - w))
            .sum()
    }
}

/// What [`Dcs::insert`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Inserted {
    /// A new unit with this index.
    Added(usize),
    /// The sample fell within [`DcsConfig::merge_distance`] of this unit, which
    /// now remembers the new output instead.
    Updated(usize),
}

impl Inserted {
    /// The index of the unit that holds the sample.
    pub fn unit(&self) -> usize {
        match *self {
            Inserted::Added(i) | Inserted::Updated(i) => i,
        }
    }
}

/// One unit's part in an output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Contribution {
    /// The unit.
    pub unit: usize,
    /// Its normalised weight `h_i / sum_j h_j`; the weights of a prediction sum
    /// to 1.
    pub weight: f64,
}

/// An output with what it was made of ([`Dcs::predict_with_support`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// The output, eq. 5.
    pub output: Vec<f64>,
    /// The units that contributed, the winner first.
    pub support: Vec<Contribution>,
    /// The unit nearest to the input.
    pub winner: usize,
    /// Distance from the normalised input to the winner's centre, normalised
    /// units (1 = the training range of a dimension after batch fitting).
    pub winner_distance: f64,
    /// The winner's width, normalised units.
    pub winner_width: f64,
}

impl Prediction {
    /// The winner's distance in units of its width. Inside the training data it
    /// is mostly below 1-2; an input much further out is outside what the
    /// network learned, and the output is that of the nearest units, unchanged
    /// (constant outputs) or extrapolated (local linear maps).
    pub fn distance_in_widths(&self) -> f64 {
        self.winner_distance / self.winner_width
    }
}

/// Running mean and spread of the targets (Welford), for
/// [`ErrorTarget::Relative`](super::ErrorTarget::Relative) online.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetStats {
    count: u64,
    mean: Vec<f64>,
    /// Sum of `||y - mean||²` (Welford's M2, summed over dimensions).
    m2: f64,
}

impl TargetStats {
    fn new(dim: usize) -> Self {
        Self {
            count: 0,
            mean: vec![0.0; dim],
            m2: 0.0,
        }
    }

    fn push(&mut self, y: &[f64]) {
        self.count += 1;
        // Precision loss only beyond 2^53 samples.
        #[allow(clippy::cast_precision_loss)]
        let n = self.count as f64;
        for (m, v) in self.mean.iter_mut().zip(y) {
            let d = v - *m;
            *m += d / n;
            self.m2 += d * (v - *m);
        }
    }

    fn spread(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            #[allow(clippy::cast_precision_loss)]
            let n = self.count as f64;
            (self.m2.max(0.0) / n).sqrt()
        }
    }
}

/// Which parts of a training step run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Phase {
    /// Everything: lateral update, adaptation, delta rule, resources, growth.
    Full,
    /// The delta rule only (centres, graph and resources frozen).
    OutputsOnly,
}

/// A Dynamic Cell Structure network (Bruske & Sommer 1995; paper §2.4): units
/// with centres, outputs and Gaussian widths on a graph of lateral connections,
/// grown where the output error is largest, answering with the normalised RBF
/// output of eq. 5. See the [module documentation](super) for the algorithm.
///
/// Built by [`fit`](super::fit()) (batch) or [`Dcs::new_online`] (online:
/// [`Dcs::train_one`], [`Dcs::insert`]). Serialises (serde) with its
/// configuration, input scaling and training state, so a stored network
/// predicts identically and can go on learning; deserialising checks every
/// invariant ([`Dcs::validate`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "DcsUnchecked")]
pub struct Dcs {
    format_version: u32,
    input_dim: usize,
    output_dim: usize,
    config: DcsConfig,
    scaling: InputScaling,
    units: Vec<Unit>,
    /// Training steps taken (all phases).
    steps: u64,
    /// Full steps since the last insertion opportunity.
    since_insert: usize,
    /// Exponential moving average of `||y - F(x)||²` over about
    /// `insert_every` steps.
    error_ema: Option<f64>,
    targets: TargetStats,
    fit_report: Option<FitReport>,
}

/// The serialised fields, before validation.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DcsUnchecked {
    format_version: u32,
    input_dim: usize,
    output_dim: usize,
    config: DcsConfig,
    scaling: InputScaling,
    units: Vec<Unit>,
    steps: u64,
    since_insert: usize,
    error_ema: Option<f64>,
    targets: TargetStats,
    fit_report: Option<FitReport>,
}

impl TryFrom<DcsUnchecked> for Dcs {
    type Error = DcsError;

    fn try_from(u: DcsUnchecked) -> Result<Self, DcsError> {
        let net = Dcs {
            format_version: u.format_version,
            input_dim: u.input_dim,
            output_dim: u.output_dim,
            config: u.config,
            scaling: u.scaling,
            units: u.units,
            steps: u.steps,
            since_insert: u.since_insert,
            error_ema: u.error_ema,
            targets: u.targets,
            fit_report: u.fit_report,
        };
        net.validate()?;
        Ok(net)
    }
}

/// Checks that `v` has `expected` finite components; `what` names it in errors.
pub(crate) fn check_vector(
    v: &[f64],
    expected: usize,
    what: &dyn Fn() -> String,
) -> Result<(), DcsError> {
    if v.len() != expected {
        return Err(DcsError::DimensionMismatch {
            what: what(),
            expected,
            got: v.len(),
        });
    }
    if let Some((dim, &value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(DcsError::NonFiniteValue {
            what: what(),
            dim,
            value,
        });
    }
    Ok(())
}

/// The `k` nearest units found by [`Dcs::nearest`], on the stack.
struct Nearest {
    idx: [usize; MAX_NEAREST],
    d2: [f64; MAX_NEAREST],
    len: usize,
}

impl Dcs {
    /// An empty network for online use with the identity input scaling: inputs
    /// are used as given, so they should already be of comparable ranges (or use
    /// [`Dcs::new_online_scaled`]).
    pub fn new_online(
        input_dim: usize,
        output_dim: usize,
        config: DcsConfig,
    ) -> Result<Self, DcsError> {
        Self::new_online_scaled(InputScaling::identity(input_dim), output_dim, config)
    }

    /// An empty network for online use with a given input scaling (its dimension
    /// is the input dimension).
    pub fn new_online_scaled(
        scaling: InputScaling,
        output_dim: usize,
        config: DcsConfig,
    ) -> Result<Self, DcsError> {
        config.validate()?;
        scaling.validate()?;
        let input_dim = scaling.dim();
        if input_dim == 0 {
            return Err(DcsError::ZeroDimension { what: "input" });
        }
        if output_dim == 0 {
            return Err(DcsError::ZeroDimension { what: "output" });
        }
        Ok(Self {
            format_version: DCS_FORMAT_VERSION,
            input_dim,
            output_dim,
            config,
            scaling,
            units: Vec::new(),
            steps: 0,
            since_insert: 0,
            error_ema: None,
            targets: TargetStats::new(output_dim),
            fit_report: None,
        })
    }

    /// Input dimension `n`.
    pub fn input_dim(&self) -> usize {
        self.input_dim
    }

    /// Output dimension `m`.
    pub fn output_dim(&self) -> usize {
        self.output_dim
    }

    /// The hyperparameters.
    pub fn config(&self) -> &DcsConfig {
        &self.config
    }

    /// The input normalisation.
    pub fn scaling(&self) -> &InputScaling {
        &self.scaling
    }

    /// The units (indices are stable: units are only ever added).
    pub fn units(&self) -> &[Unit] {
        &self.units
    }

    /// Number of units.
    pub fn len(&self) -> usize {
        self.units.len()
    }

    /// Whether there are no units yet.
    pub fn is_empty(&self) -> bool {
        self.units.is_empty()
    }

    /// Training steps taken so far ([`Dcs::train_one`] calls and batch steps).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The running root-mean-square training error over roughly the last
    /// [`DcsConfig::insert_every`] steps (`None` before the first step with two
    /// units), the quantity that gates growth.
    pub fn recent_error(&self) -> Option<f64> {
        self.error_ema.map(f64::sqrt)
    }

    /// The running spread of the targets seen (root mean square of
    /// `||y - mean||`), the scale of [`ErrorTarget::Relative`](super::ErrorTarget::Relative) online.
    pub fn target_spread(&self) -> f64 {
        self.targets.spread()
    }

    /// How batch training went, for a network made by [`fit`](super::fit()).
    pub fn fit_report(&self) -> Option<&FitReport> {
        self.fit_report.as_ref()
    }

    pub(crate) fn set_fit_report(&mut self, report: FitReport) {
        self.fit_report = Some(report);
    }

    /// Every lateral connection once, `a < b`, in order of `a` then of
    /// insertion.
    pub fn edges(&self) -> Vec<Edge> {
        let mut out = Vec::new();
        for (a, u) in self.units.iter().enumerate() {
            for l in &u.links {
                if l.unit > a {
                    out.push(Edge {
                        a,
                        b: l.unit,
                        strength: l.strength,
                    });
                }
            }
        }
        out
    }

    /// Whether every unit can be reached from every other along connections
    /// (true for zero or one unit). Training keeps it so: a connection whose
    /// pruning would split the graph is kept at [`DcsConfig::edge_threshold`].
    pub fn is_connected(&self) -> bool {
        if self.units.len() < 2 {
            return true;
        }
        let mut seen = vec![false; self.units.len()];
        let mut stack = vec![0usize];
        seen[0] = true;
        let mut count = 1;
        while let Some(i) = stack.pop() {
            for l in &self.units[i].links {
                if !seen[l.unit] {
                    seen[l.unit] = true;
                    count += 1;
                    stack.push(l.unit);
                }
            }
        }
        count == self.units.len()
    }

    // ----- invariants -------------------------------------------------------

    /// Checks every invariant: format version, configuration, dimensions, finite
    /// values, positive widths, non-negative resources, at most `max_units`
    /// units, connections symmetric, strengths in (0, 1], no self or duplicate
    /// connections, and a connected graph. Run on every deserialised network.
    pub fn validate(&self) -> Result<(), DcsError> {
        if self.format_version != DCS_FORMAT_VERSION {
            return Err(DcsError::UnsupportedFormat {
                found: self.format_version,
                supported: DCS_FORMAT_VERSION,
            });
        }
        self.config.validate()?;
        self.scaling.validate()?;
        let bad = |reason: String| Err(DcsError::Invalid { reason });
        let (n, m) = (self.input_dim, self.output_dim);
        if n == 0 || m == 0 {
            return bad(format!("dimensions {n} -> {m}"));
        }
        if self.scaling.dim() != n {
            return bad(format!(
                "scaling has {} dimensions, input {n}",
                self.scaling.dim()
            ));
        }
        if self.units.len() > self.config.max_units {
            return bad(format!(
                "{} units above max_units {}",
                self.units.len(),
                self.config.max_units
            ));
        }
        if self.targets.mean.len() != m || !self.targets.m2.is_finite() {
            return bad("target statistics".into());
        }
        if let Some(e) = self.error_ema
            && !(e.is_finite() && e >= 0.0)
        {
            return bad(format!("error_ema {e}"));
        }
        let jac_len = match self.config.output {
            OutputMode::Constant => 0,
            OutputMode::LocalLinear => n * m,
        };
        let count = self.units.len();
        for (i, u) in self.units.iter().enumerate() {
            check_vector(&u.centre, n, &|| format!("unit {i} centre"))?;
            check_vector(&u.output, m, &|| format!("unit {i} output"))?;
            check_vector(&u.jacobian, jac_len, &|| format!("unit {i} jacobian"))?;
            if let Some(r) = &u.remembered {
                check_vector(r, m, &|| format!("unit {i} remembered"))?;
            }
            if !(u.width.is_finite() && u.width > 0.0) {
                return bad(format!("unit {i} width {}", u.width));
            }
            if !(u.resource.is_finite() && u.resource >= 0.0) {
                return bad(format!("unit {i} resource {}", u.resource));
            }
            for (k, l) in u.links.iter().enumerate() {
                if l.unit >= count || l.unit == i {
                    return bad(format!("unit {i} links to unit {}", l.unit));
                }
                if !(l.strength > 0.0 && l.strength <= 1.0) {
                    return bad(format!(
                        "unit {i} link to {} has strength {}",
                        l.unit, l.strength
                    ));
                }
                if u.links[..k].iter().any(|o| o.unit == l.unit) {
                    return bad(format!("unit {i} links to {} twice", l.unit));
                }
                let mirror = self.units[l.unit].links.iter().find(|o| o.unit == i);
                if mirror.map(|o| o.strength) != Some(l.strength) {
                    return bad(format!("link {i}-{} is not symmetric", l.unit));
                }
            }
        }
        if !self.is_connected() {
            return bad("the graph is not connected".into());
        }
        Ok(())
    }
}
