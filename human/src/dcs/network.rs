//! The network: units, lateral connections, online adaptation, insertion and the
//! normalised RBF output (paper eq. 5).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::config::{DcsConfig, DcsError, MAX_NEAREST, OutputMode, Support};
use super::report::FitReport;
use super::scaling::InputScaling;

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

    // ----- prediction -------------------------------------------------------

    fn check_input(&self, x: &[f64]) -> Result<(), DcsError> {
        check_vector(x, self.input_dim, &|| "input".to_string())
    }

    fn check_output(&self, y: &[f64]) -> Result<(), DcsError> {
        check_vector(y, self.output_dim, &|| "output".to_string())
    }

    /// Runs `f` on the normalised `x`, on the stack when it is small.
    fn with_normalised<R>(&self, x: &[f64], f: impl FnOnce(&[f64]) -> R) -> R {
        if self.input_dim <= STACK_DIM {
            let mut buf = [0.0; STACK_DIM];
            for (d, (b, v)) in buf.iter_mut().zip(x).enumerate() {
                *b = self.scaling.normalise_dim(d, *v);
            }
            f(&buf[..self.input_dim])
        } else {
            f(&self.scaling.normalise(x))
        }
    }

    /// The `k` (at most [`MAX_NEAREST`]) units nearest to `xn`, nearest first;
    /// ties go to the lower index.
    fn nearest(&self, xn: &[f64], k: usize) -> Nearest {
        let k = k.clamp(1, MAX_NEAREST);
        let mut n = Nearest {
            idx: [0; MAX_NEAREST],
            d2: [f64::INFINITY; MAX_NEAREST],
            len: 0,
        };
        for (i, u) in self.units.iter().enumerate() {
            let d = u.dist2(xn);
            if n.len == k && d >= n.d2[k - 1] {
                continue;
            }
            let mut pos = n.len.min(k - 1);
            if n.len < k {
                n.len += 1;
            }
            while pos > 0 && d < n.d2[pos - 1] {
                n.idx[pos] = n.idx[pos - 1];
                n.d2[pos] = n.d2[pos - 1];
                pos -= 1;
            }
            n.idx[pos] = i;
            n.d2[pos] = d;
        }
        n
    }

    /// Calls `f` for every unit of the support of the input whose nearest units
    /// are `near` (eq. 5's `A_p(x)` or the `k` nearest), the winner first.
    #[inline]
    fn for_support(&self, near: &Nearest, mut f: impl FnMut(usize)) {
        match self.config.support {
            Support::WinnerAndNeighbours => {
                let b = near.idx[0];
                f(b);
                for l in &self.units[b].links {
                    f(l.unit);
                }
            }
            Support::Nearest { .. } => {
                for &i in &near.idx[..near.len] {
                    f(i);
                }
            }
        }
    }

    fn support_k(&self) -> usize {
        match self.config.support {
            Support::WinnerAndNeighbours => 1,
            Support::Nearest { k } => k,
        }
    }

    /// Eq. 5 at the normalised input `xn` (the network must not be empty): writes
    /// the output into `out` and calls `visit(unit, weight)` for every unit of
    /// the support. Returns the nearest units.
    ///
    /// The Gaussians `h_i = exp(-||xn - w_i||² / (2 sigma_i²))` are scaled by
    /// `exp(z_min)` (`z_min` the smallest exponent) before normalising, which
    /// cancels in the ratio and keeps the sum from underflowing far from every
    /// unit: there the output tends to that of the unit with the smallest
    /// `distance / width`, never 0/0.
    fn blend(&self, xn: &[f64], out: &mut [f64], mut visit: impl FnMut(usize, f64)) -> Nearest {
        let near = self.nearest(xn, self.support_k());
        let z = |i: usize| {
            let u = &self.units[i];
            u.dist2(xn) / (2.0 * u.width * u.width)
        };
        let mut z_min = f64::INFINITY;
        self.for_support(&near, |i| z_min = z_min.min(z(i)));
        let mut sum = 0.0;
        self.for_support(&near, |i| sum += (z_min - z(i)).exp());
        out.fill(0.0);
        // sum >= 1: the term with z = z_min contributes exactly 1.
        self.for_support(&near, |i| {
            let g = (z_min - z(i)).exp() / sum;
            self.units[i].add_value(xn, g, out);
            visit(i, g);
        });
        near
    }

    /// The network's output for `x` (eq. 5). Work is bounded by the number of
    /// units times the input and output dimensions.
    pub fn predict(&self, x: &[f64]) -> Result<Vec<f64>, DcsError> {
        let mut out = vec![0.0; self.output_dim];
        self.predict_into(x, &mut out)?;
        Ok(out)
    }

    /// [`Dcs::predict`] into a caller's buffer of [`Dcs::output_dim`] values;
    /// allocates nothing for inputs of up to 64 dimensions.
    pub fn predict_into(&self, x: &[f64], out: &mut [f64]) -> Result<(), DcsError> {
        self.check_input(x)?;
        if out.len() != self.output_dim {
            return Err(DcsError::DimensionMismatch {
                what: "output buffer".into(),
                expected: self.output_dim,
                got: out.len(),
            });
        }
        if self.units.is_empty() {
            return Err(DcsError::Empty);
        }
        self.with_normalised(x, |xn| {
            self.blend(xn, out, |_, _| {});
        });
        Ok(())
    }

    /// The output with the units that made it and the distance to the winner
    /// (normalised units), so a caller can tell an input outside the training
    /// range ([`Prediction::distance_in_widths`]).
    pub fn predict_with_support(&self, x: &[f64]) -> Result<Prediction, DcsError> {
        self.check_input(x)?;
        if self.units.is_empty() {
            return Err(DcsError::Empty);
        }
        let mut output = vec![0.0; self.output_dim];
        let mut support = Vec::new();
        let near = self.with_normalised(x, |xn| {
            self.blend(xn, &mut output, |unit, weight| {
                support.push(Contribution { unit, weight });
            })
        });
        let winner = near.idx[0];
        Ok(Prediction {
            output,
            support,
            winner,
            winner_distance: near.d2[0].sqrt(),
            winner_width: self.units[winner].width,
        })
    }

    // ----- online training --------------------------------------------------

    /// One adaptation step on the sample `(x, y)` (dcs.md steps 1-7): winner and
    /// second winner, competitive Hebbian update, Kohonen adaptation, delta rule
    /// on the outputs, resources, and every [`DcsConfig::insert_every`] steps an
    /// insertion while there is room and [`Dcs::recent_error`] is above the
    /// target. The first two distinct samples of an empty network become its
    /// first two units. Remembered units ([`Dcs::insert`]) keep their centres,
    /// but the delta rule adapts their outputs like any other's.
    pub fn train_one(&mut self, x: &[f64], y: &[f64]) -> Result<(), DcsError> {
        self.check_input(x)?;
        self.check_output(y)?;
        let xn = self.scaling.normalise(x);
        self.step(&xn, y, Phase::Full, self.config.max_units);
        Ok(())
    }

    /// One training step at the normalised input (checked by the caller);
    /// growth stops at `cap` (at most `max_units`) units.
    pub(crate) fn step(&mut self, xn: &[f64], y: &[f64], phase: Phase, cap: usize) {
        self.steps += 1;
        if phase == Phase::Full {
            self.targets.push(y);
        }
        match self.units.len() {
            0 => {
                if phase == Phase::Full {
                    self.push_unit(xn, y, None);
                }
                return;
            }
            1 if phase == Phase::Full
                && self.units[0].dist2(xn).sqrt() > self.config.merge_distance =>
            {
                let r = self.push_unit(xn, y, None);
                self.set_link(0, r, 1.0);
                self.refresh_width(0);
                self.refresh_width(r);
                return;
            }
            _ => {}
        }
        let near = self.nearest(xn, 2);
        let b = near.idx[0];
        if phase == Phase::Full && near.len >= 2 {
            self.hebbian(b, near.idx[1]);
            self.adapt_centres(b, xn);
            self.refresh_widths_around(b);
        }
        let err = self.delta_rule(xn, y);
        if phase == Phase::Full {
            let keep = 1.0 - self.config.resource_decay;
            for u in &mut self.units {
                u.resource *= keep;
            }
            self.units[b].resource += err;
            // Precision loss only for absurd insert_every.
            #[allow(clippy::cast_precision_loss)]
            let a = 1.0 / self.config.insert_every as f64;
            let e2 = err * err;
            self.error_ema = Some(match self.error_ema {
                None => e2,
                Some(m) => m + a * (e2 - m),
            });
            self.since_insert += 1;
            if self.since_insert >= self.config.insert_every {
                self.since_insert = 0;
                if self.units.len() < cap.min(self.config.max_units) && self.above_target() {
                    self.insert_by_resource();
                }
            }
        }
    }

    /// Whether the running error is above [`DcsConfig::target_error`].
    fn above_target(&self) -> bool {
        let threshold = self.config.target_error.threshold(self.targets.spread());
        self.recent_error().is_none_or(|e| e > threshold)
    }

    /// Appends a unit at the normalised `xn` with output `y`, no links.
    fn push_unit(&mut self, xn: &[f64], y: &[f64], remembered: Option<Vec<f64>>) -> usize {
        let jacobian = match self.config.output {
            OutputMode::Constant => Vec::new(),
            OutputMode::LocalLinear => vec![0.0; self.output_dim * self.input_dim],
        };
        self.units.push(Unit {
            centre: xn.to_vec(),
            output: y.to_vec(),
            jacobian,
            width: self.lone_width(),
            resource: 0.0,
            remembered,
            links: Vec::new(),
        });
        self.units.len() - 1
    }

    fn lone_width(&self) -> f64 {
        self.config.width_factor.max(self.config.min_width)
    }

    /// Step 2, the competitive Hebbian update: the winner's connections decay by
    /// `alpha` and are pruned below `theta` (unless that splits the graph), then
    /// `c_bs = 1`.
    fn hebbian(&mut self, b: usize, s: usize) {
        let alpha = self.config.edge_decay;
        let theta = self.config.edge_threshold;
        let mut weak = Vec::new();
        for k in 0..self.units[b].links.len() {
            let j = self.units[b].links[k].unit;
            if j == s {
                continue;
            }
            let c = self.units[b].links[k].strength * alpha;
            self.units[b].links[k].strength = c;
            if let Some(l) = self.units[j].links.iter_mut().find(|l| l.unit == b) {
                l.strength = c;
            }
            if c < theta {
                weak.push(j);
            }
        }
        self.set_link(b, s, 1.0);
        for j in weak {
            self.remove_link(b, j);
            if !self.reachable(b, j) {
                self.set_link(b, j, theta);
            }
        }
    }

    /// Sets the connection `a`-`b` to `c` at both ends, adding it if absent.
    fn set_link(&mut self, a: usize, b: usize, c: f64) {
        for (from, to) in [(a, b), (b, a)] {
            match self.units[from].links.iter_mut().find(|l| l.unit == to) {
                Some(l) => l.strength = c,
                None => self.units[from].links.push(Link {
                    unit: to,
                    strength: c,
                }),
            }
        }
    }

    fn remove_link(&mut self, a: usize, b: usize) {
        self.units[a].links.retain(|l| l.unit != b);
        self.units[b].links.retain(|l| l.unit != a);
    }

    /// Whether `to` can be reached from `from` along connections.
    fn reachable(&self, from: usize, to: usize) -> bool {
        let mut seen = vec![false; self.units.len()];
        let mut stack = vec![from];
        seen[from] = true;
        while let Some(i) = stack.pop() {
            if i == to {
                return true;
            }
            for l in &self.units[i].links {
                if !seen[l.unit] {
                    seen[l.unit] = true;
                    stack.push(l.unit);
                }
            }
        }
        false
    }

    /// Step 3, Kohonen-like adaptation of the winner and its neighbours. A
    /// remembered unit stays put; a local linear map moves its output along its
    /// Jacobian so the map itself is unchanged.
    fn adapt_centres(&mut self, b: usize, xn: &[f64]) {
        self.move_toward(b, xn, self.config.eps_winner);
        for k in 0..self.units[b].links.len() {
            let j = self.units[b].links[k].unit;
            self.move_toward(j, xn, self.config.eps_neighbour);
        }
    }

    fn move_toward(&mut self, i: usize, xn: &[f64], eps: f64) {
        let n = self.input_dim;
        let u = &mut self.units[i];
        if u.remembered.is_some() || eps == 0.0 {
            return;
        }
        let delta: Vec<f64> = xn
            .iter()
            .zip(&u.centre)
            .map(|(x, w)| eps * (x - w))
            .collect();
        for (w, d) in u.centre.iter_mut().zip(&delta) {
            *w += d;
        }
        if !u.jacobian.is_empty() {
            for (r, o) in u.output.iter_mut().enumerate() {
                let row = &u.jacobian[r * n..(r + 1) * n];
                *o += row.iter().zip(&delta).map(|(a, d)| a * d).sum::<f64>();
            }
        }
    }

    /// Recomputes the widths of `b`, its neighbours and theirs (every width an
    /// adaptation step around `b` can change: `b` and its neighbours move).
    fn refresh_widths_around(&mut self, b: usize) {
        let mut touched = vec![b];
        for l in &self.units[b].links {
            touched.push(l.unit);
            touched.extend(self.units[l.unit].links.iter().map(|m| m.unit));
        }
        touched.sort_unstable();
        touched.dedup();
        for i in touched {
            self.refresh_width(i);
        }
    }

    /// `sigma_i = max(min_width, width_factor * distance to i's nearest connected
    /// unit)`; a unit without connections (only ever the single unit of a
    /// one-unit network) gets `width_factor` times the distance to the nearest
    /// other unit, or `width_factor` when alone.
    fn refresh_width(&mut self, i: usize) {
        let u = &self.units[i];
        let mean = if u.links.is_empty() {
            let nearest = self
                .units
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, v)| v.dist2(&u.centre))
                .fold(f64::INFINITY, f64::min);
            if nearest.is_finite() {
                nearest.sqrt()
            } else {
                1.0
            }
        } else {
            u.links
                .iter()
                .map(|l| self.units[l.unit].dist2(&u.centre).sqrt())
                .fold(f64::INFINITY, f64::min)
        };
        let w = (self.config.width_factor * mean).max(self.config.min_width);
        self.units[i].width = w;
    }

    /// Step 7, the delta rule on the outputs (and Jacobians) of the support;
    /// returns `||y - F(x)||` before the update.
    fn delta_rule(&mut self, xn: &[f64], y: &[f64]) -> f64 {
        let mut f = vec![0.0; self.output_dim];
        let mut support = Vec::new();
        self.blend(xn, &mut f, |i, g| support.push((i, g)));
        let e: Vec<f64> = y.iter().zip(&f).map(|(a, b)| a - b).collect();
        let err = e.iter().map(|v| v * v).sum::<f64>().sqrt();
        let eta = self.config.learning_rate;
        let eta_a = self.config.jacobian_rate;
        let n = self.input_dim;
        for (i, g) in support {
            let u = &mut self.units[i];
            for (o, ev) in u.output.iter_mut().zip(&e) {
                *o += eta * g * ev;
            }
            if !u.jacobian.is_empty() && eta_a > 0.0 {
                // Normalised by sigma²: the change of A_i (x - w_i) at a
                // displacement of one width is about eta_a g e, like the
                // output's eta g e, whatever the unit's size.
                let scale = eta_a * g / (u.width * u.width);
                for (r, ev) in e.iter().enumerate() {
                    let row = &mut u.jacobian[r * n..(r + 1) * n];
                    for (a, (x, w)) in row.iter_mut().zip(xn.iter().zip(&u.centre)) {
                        *a += scale * ev * (x - w);
                    }
                }
            }
        }
        err
    }

    /// Step 5: a unit between the unit of largest resource `q` and its neighbour
    /// of largest resource `f`, at the resource-weighted mean (see
    /// [`DcsConfig::insert_fraction_min`]); output, Jacobian and resource
    /// interpolated alike; the connection `q`-`f` replaced by `q`-`r`-`f`.
    fn insert_by_resource(&mut self) {
        let Some(q) = argmax(self.units.iter().map(|u| u.resource)) else {
            return;
        };
        let Some(f) = self.units[q].links.iter().map(|l| l.unit).max_by(|&a, &b| {
            self.units[a]
                .resource
                .total_cmp(&self.units[b].resource)
                .then(b.cmp(&a))
        }) else {
            return;
        };
        let (tq, tf) = (self.units[q].resource, self.units[f].resource);
        let g = if tq + tf > 0.0 { tf / (tq + tf) } else { 0.5 };
        let g = g.clamp(self.config.insert_fraction_min, 0.5);
        let lerp = |a: &[f64], b: &[f64]| -> Vec<f64> {
            a.iter().zip(b).map(|(x, y)| x + g * (y - x)).collect()
        };
        let (uq, uf) = (&self.units[q], &self.units[f]);
        let centre = lerp(&uq.centre, &uf.centre);
        let output = lerp(&uq.output, &uf.output);
        let jacobian = lerp(&uq.jacobian, &uf.jacobian);
        let split = self.config.resource_split;
        let (tq, tf) = (tq * split, tf * split);
        self.units[q].resource = tq;
        self.units[f].resource = tf;
        self.units.push(Unit {
            centre,
            output,
            jacobian,
            width: self.lone_width(),
            resource: tq + g * (tf - tq),
            remembered: None,
            links: Vec::new(),
        });
        let r = self.units.len() - 1;
        self.remove_link(q, f);
        self.set_link(q, r, 1.0);
        self.set_link(r, f, 1.0);
        for i in [q, f, r] {
            self.refresh_width(i);
        }
    }

    /// Adds a unit at the sample `(x, y)` and makes the network reproduce it:
    /// what the transfer learner does when it has solved a new constraint.
    ///
    /// The unit is connected to its two nearest units (strength 1), its centre
    /// never moves in later training, and it remembers `y`
    /// ([`Unit::remembered`]). In [`OutputMode::LocalLinear`] the Jacobians of
    /// the new unit and of its neighbours are re-estimated by ridge least squares
    /// from their neighbours' values ([`DcsConfig::jacobian_ridge`]). Then the
    /// outputs of all remembered units are solved jointly (ridge least squares)
    /// so that the network's output at every
    /// remembered centre is its remembered output ([`DcsConfig::recall_ridge`]):
    /// eq. 5 blends neighbours, and a unit whose output were just `y` would be
    /// pulled toward them. The solved outputs may therefore lie somewhat outside
    /// the range of the remembered ones (what the blend needs). A sample
    /// within [`DcsConfig::merge_distance`] of a unit updates that unit instead.
    /// Costs one solve of a system of the number of remembered units.
    pub fn insert(&mut self, x: &[f64], y: &[f64]) -> Result<Inserted, DcsError> {
        self.check_input(x)?;
        self.check_output(y)?;
        let xn = self.scaling.normalise(x);
        self.targets.push(y);
        if !self.units.is_empty() {
            let near = self.nearest(&xn, 1);
            let b = near.idx[0];
            if near.d2[0].sqrt() <= self.config.merge_distance {
                self.units[b].remembered = Some(y.to_vec());
                self.units[b].output = y.to_vec();
                if self.config.output == OutputMode::LocalLinear {
                    self.estimate_jacobians_around(b);
                }
                self.solve_remembered();
                return Ok(Inserted::Updated(b));
            }
        }
        if self.units.len() >= self.config.max_units {
            return Err(DcsError::Full {
                max_units: self.config.max_units,
            });
        }
        let near = self.nearest(&xn, 2);
        let others = near.len;
        let r = self.push_unit(&xn, y, Some(y.to_vec()));
        for &j in &near.idx[..others] {
            self.set_link(r, j, 1.0);
        }
        self.refresh_widths_around(r);
        if self.config.output == OutputMode::LocalLinear {
            self.estimate_jacobians_around(r);
        }
        self.solve_remembered();
        Ok(Inserted::Added(r))
    }

    fn estimate_jacobians_around(&mut self, r: usize) {
        let mut around: Vec<usize> = self.units[r].links.iter().map(|l| l.unit).collect();
        around.insert(0, r);
        for i in around {
            self.estimate_jacobian(i);
        }
    }

    /// The value a unit should have at its centre: its remembered output, or its
    /// output.
    fn anchor_value(&self, i: usize) -> &[f64] {
        let u = &self.units[i];
        u.remembered.as_deref().unwrap_or(&u.output)
    }

    /// `A_i` by ridge least squares: `value_j - value_i ≈ A_i (w_j - w_i)` over
    /// the neighbours `j`.
    fn estimate_jacobian(&mut self, i: usize) {
        let (n, m) = (self.input_dim, self.output_dim);
        let u = &self.units[i];
        let k = u.links.len();
        if k == 0 {
            return;
        }
        let vi = self.anchor_value(i);
        let d = DMatrix::from_fn(k, n, |row, col| {
            self.units[u.links[row].unit].centre[col] - u.centre[col]
        });
        let t = DMatrix::from_fn(k, m, |row, col| {
            self.anchor_value(u.links[row].unit)[col] - vi[col]
        });
        let mut normal = d.transpose() * &d;
        // n is small; the ridge is relative to the mean squared extent.
        #[allow(clippy::cast_precision_loss)]
        let ridge = (self.config.jacobian_ridge * normal.trace() / n as f64).max(1e-300);
        for j in 0..n {
            normal[(j, j)] += ridge;
        }
        let Some(chol) = normal.cholesky() else {
            return;
        };
        let x = chol.solve(&(d.transpose() * t)); // n × m
        if x.iter().all(|v| v.is_finite()) {
            let jac = &mut self.units[i].jacobian;
            for r in 0..m {
                for c in 0..n {
                    jac[r * n + c] = x[(c, r)];
                }
            }
        }
    }

    /// Solves the outputs of the remembered units so the network reproduces
    /// each remembered output at its centre (see [`Dcs::insert`]).
    fn solve_remembered(&mut self) {
        let anchors: Vec<usize> = (0..self.units.len())
            .filter(|&i| self.units[i].remembered.is_some())
            .collect();
        let p = anchors.len();
        if p == 0 || p > MAX_SOLVE_UNKNOWNS {
            return;
        }
        let m = self.output_dim;
        let mut pos = vec![usize::MAX; self.units.len()];
        for (k, &a) in anchors.iter().enumerate() {
            pos[a] = k;
        }
        let mut g = DMatrix::<f64>::zeros(p, p);
        let mut rhs = DMatrix::<f64>::zeros(p, m);
        let mut targets = DMatrix::<f64>::zeros(p, m);
        let mut out = vec![0.0; m];
        let mut part = vec![0.0; m];
        for (row, &k) in anchors.iter().enumerate() {
            let xk = self.units[k].centre.clone();
            let t = self.anchor_value(k);
            for c in 0..m {
                targets[(row, c)] = t[c];
                rhs[(row, c)] = t[c];
            }
            let mut support = Vec::new();
            self.blend(&xk, &mut out, |i, w| support.push((i, w)));
            for (i, w) in support {
                // The unit's value at xk, minus its output if that is unknown.
                part.fill(0.0);
                self.units[i].add_value(&xk, w, &mut part);
                if pos[i] != usize::MAX {
                    g[(row, pos[i])] += w;
                    for (pv, o) in part.iter_mut().zip(&self.units[i].output) {
                        *pv -= w * o;
                    }
                }
                for (c, pv) in part.iter().enumerate() {
                    rhs[(row, c)] -= pv;
                }
            }
        }
        let mut normal = g.transpose() * &g;
        // p <= max_units.
        #[allow(clippy::cast_precision_loss)]
        let mean_diag = normal.trace() / p as f64;
        let mu = (self.config.recall_ridge * mean_diag).max(1e-300);
        for j in 0..p {
            normal[(j, j)] += mu;
        }
        let Some(chol) = normal.cholesky() else {
            return;
        };
        let sol = chol.solve(&(g.transpose() * rhs + targets * mu));
        if !sol.iter().all(|v| v.is_finite()) {
            return;
        }
        for (row, &k) in anchors.iter().enumerate() {
            for c in 0..m {
                self.units[k].output[c] = sol[(row, c)];
            }
        }
    }

    // ----- batch helpers ----------------------------------------------------

    /// `sum ||y - F(x)||²` over normalised samples.
    pub(crate) fn sum_squared_error(&self, xs: &[Vec<f64>], ys: &[Vec<f64>]) -> f64 {
        let mut f = vec![0.0; self.output_dim];
        let mut total = 0.0;
        for (x, y) in xs.iter().zip(ys) {
            self.blend(x, &mut f, |_, _| {});
            total += y
                .iter()
                .zip(&f)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>();
        }
        total
    }

    /// Solves the output layer (outputs, and Jacobians for local linear maps) by
    /// ridge least squares over the normalised samples; centres, widths and
    /// graph unchanged. Returns false (network unchanged) if the solve fails.
    pub(crate) fn solve_outputs(&mut self, xs: &[Vec<f64>], ys: &[Vec<f64>]) -> bool {
        let (n, m) = (self.input_dim, self.output_dim);
        let per = if self.config.output == OutputMode::LocalLinear {
            1 + n
        } else {
            1
        };
        let params = self.units.len() * per;
        if params > MAX_SOLVE_UNKNOWNS {
            return false;
        }
        let mut normal = DMatrix::<f64>::zeros(params, params);
        let mut rhs = DMatrix::<f64>::zeros(params, m);
        let mut out = vec![0.0; m];
        let mut row: Vec<(usize, f64)> = Vec::new();
        for (x, y) in xs.iter().zip(ys) {
            row.clear();
            let mut support = Vec::new();
            self.blend(x, &mut out, |i, w| support.push((i, w)));
            for (i, w) in support {
                row.push((i * per, w));
                if per > 1 {
                    let c = &self.units[i].centre;
                    for d in 0..n {
                        row.push((i * per + 1 + d, w * (x[d] - c[d])));
                    }
                }
            }
            for &(a, va) in &row {
                for &(b, vb) in &row {
                    normal[(a, b)] += va * vb;
                }
                for c in 0..m {
                    rhs[(a, c)] += va * y[c];
                }
            }
        }
        // params <= max_units * (1 + n).
        #[allow(clippy::cast_precision_loss)]
        let mean_diag = normal.trace() / params as f64;
        let mu = (self.config.output_ridge * mean_diag).max(1e-300);
        for j in 0..params {
            normal[(j, j)] += mu;
        }
        // Units no sample reaches keep their values: the ridge pulls toward them.
        for (i, u) in self.units.iter().enumerate() {
            for c in 0..m {
                rhs[(i * per, c)] += mu * u.output[c];
                for d in 0..per - 1 {
                    rhs[(i * per + 1 + d, c)] += mu * u.jacobian[c * n + d];
                }
            }
        }
        let Some(chol) = normal.cholesky() else {
            return false;
        };
        let sol = chol.solve(&rhs);
        if !sol.iter().all(|v| v.is_finite()) {
            return false;
        }
        for (i, u) in self.units.iter_mut().enumerate() {
            for c in 0..m {
                u.output[c] = sol[(i * per, c)];
                for d in 0..per - 1 {
                    u.jacobian[c * n + d] = sol[(i * per + 1 + d, c)];
                }
            }
        }
        true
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

/// Index of the largest value (the first of equals); `None` when empty.
fn argmax(values: impl Iterator<Item = f64>) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, v) in values.enumerate() {
        if best.is_none_or(|(_, b)| v > b) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}
