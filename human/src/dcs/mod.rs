//! The Dynamic Cell Structure network (Bruske & Sommer 1995; paper §2.4, eq. 5):
//! a growing radial-basis network on a topology-preserving graph. The human
//! model maps constraints to PCA coefficients with it; the transfer learner uses
//! it online for the Q-function (§3.2.3, at most 200 units) and for the robot's
//! constraint → coefficients memory ([`Dcs::insert`], local linear maps).
//!
//! - [`config`]: [`DcsConfig`], every hyperparameter with its default and why;
//!   [`DcsError`].
//! - [`network`]: [`Dcs`] and its [`Unit`]s; online training
//!   ([`Dcs::train_one`], [`Dcs::insert`]), prediction ([`Dcs::predict`],
//!   [`Dcs::predict_with_support`]), graph inspection ([`Dcs::edges`],
//!   [`Dcs::is_connected`]).
//! - [`fit`](mod@fit): batch training ([`fit()`]) and the leave-one-out choice
//!   of smoothing ([`choose_smoothing`]).
//! - [`report`]: [`FitReport`], how a batch fit went, kept by the network.
//! - [`scaling`]: [`InputScaling`], the per-dimension input normalisation stored
//!   with the network.
//!
//! # The algorithm (`shared/notes/dcs.md`)
//! A unit `i` has a centre `w_i` (normalised input space), an output `o_i`, a
//! width `sigma_i` and a resource `tau_i`; units are joined by symmetric lateral
//! connections of strength `c_ij` in (0, 1], kept as per-unit neighbour lists.
//! For each training pair `(x, y)`, `x` normalised:
//!
//! 1. Winner `b`, the unit nearest to `x`, and second winner `s`.
//! 2. Competitive Hebbian update: every connection of `b` decays, `c_bj ←
//!    alpha c_bj`, and is removed below `theta`, except that a connection whose
//!    removal would split the graph is kept at `theta` (a choice: the graph stays
//!    connected, so every unit keeps a neighbour and a width); then `c_bs ← 1`.
//! 3. Kohonen-like adaptation: `w_b += eps_b (x - w_b)`, `w_j += eps_n (x -
//!    w_j)` for the neighbours `j` of `b`. Units added by [`Dcs::insert`] do not
//!    move.
//! 4. Widths: `sigma_i = max(min_width, width_factor · distance to i's nearest
//!    connected unit)` for every unit whose neighbourhood changed (one of dcs.md
//!    step 6's choices: it follows the local density of units, needs no extra
//!    search, and is not inflated by a long connection kept for connectivity).
//! 5. Output and delta rule: `F(x)` by eq. 5 below, `e = y - F(x)`, `o_i += eta
//!    e h_i / sum_j h_j` over the support.
//! 6. Resource: `tau_b += ||e||`; every resource decays, `tau_i ← (1 - beta)
//!    tau_i`.
//! 7. Growth, every `lambda` steps while there are fewer than `max_units` units
//!    and the running RMS error is above the target: `q` the unit of largest
//!    resource, `f` its neighbour of largest resource; a new unit `r` at the
//!    resource-weighted mean of their centres (nearer `q`, see
//!    [`DcsConfig::insert_fraction_min`]), output and resource interpolated the
//!    same way; the connection `q`-`f` replaced by `q`-`r` and `r`-`f`; the
//!    resources of `q` and `f` halved ([`DcsConfig::resource_split`], as in
//!    GNG, so the next insertion goes elsewhere).
//!
//! The output (eq. 5), over the support `A(x)` — the winner and its connected
//! units ([`Support::WinnerAndNeighbours`], the paper's) or the `k` nearest
//! units ([`Support::Nearest`], a smoother blend for few units):
//!
//! `F(x) = sum_{i in A(x)} v_i(x) h_i / sum_{j in A(x)} h_j`, `h_i =
//! exp(-||x - w_i||² / (2 sigma_i²))`,
//!
//! with `v_i(x) = o_i` ([`OutputMode::Constant`]) or `v_i(x) = o_i + A_i (x -
//! w_i)` ([`OutputMode::LocalLinear`], a local linear map per unit; `A_i` is
//! learned by the delta rule `A_i += eta_A e (x - w_i)ᵀ (h_i / sum h) /
//! sigma_i²`, and a moving centre carries its output along `A_i`).
//!
//! Explicit insertion ([`Dcs::insert`], the transfer learner's "remembered
//! solutions") adds a unit at the sample, connects it to its two nearest units,
//! pins its centre, estimates local Jacobians from the neighbours (local linear
//! maps), and solves the outputs of all remembered units jointly so that the
//! network returns each remembered output at its centre.
//!
//! Batch training ([`fit()`]) runs these steps in seeded shuffled epochs and
//! after each epoch solves the output layer by least squares: the fixed point
//! the delta rule converges to for the current centres and widths.
//!
//! # Accuracy (measured, `tests.rs`, ignored test `measurements`)
//! Held-out RMS error, mean over five data sets and seeds, noise-free data,
//! default configuration unless noted (target: 2 % of the output spread):
//!
//! | mapping | constant (eq. 5) | constant, 32 nearest, width 1.5 | local linear | nearest sample |
//! |---|---|---|---|---|
//! | sin 2πx, 100 samples | 0.026, 16-23 units | 0.011, 11-19 units | 0.013, 11-14 units | 0.034 |
//! | (x1² + x2, sin x1 cos x2) on [-1, 1]², 350 samples | 0.096 at a 60-unit bound (0.11 at 200) | 0.020, 64-92 units | 0.018, 12-22 units | 0.075 |
//!
//! Constant outputs over the winner and its neighbours, the paper's eq. 5
//! literally, cannot follow a slope with few units and jump where the winner
//! changes; [`OutputMode::LocalLinear`] or a wide [`Support::Nearest`] fix
//! that. The default stays the paper's; [`choose_smoothing`] picks among such
//! settings on the training data.
//!
//! # Cost
//! A prediction scans every unit once for the winner (no spatial index: the unit
//! bound keeps it small) and blends the support: `O(units · input_dim +
//! |A(x)| · input_dim · output_dim)`, no allocation for inputs of up to 64
//! dimensions ([`Dcs::predict_into`]). A training step also recomputes the
//! widths of the winner's 2-hop neighbourhood and, when a connection is pruned,
//! searches the graph. Measured (`cargo bench -p mimic-human --bench dcs`,
//! release, two runs on a busy two-core machine), 2-D constraints → 20
//! coefficients, default configuration:
//!
//! | | constant | local linear |
//! |---|---|---|
//! | fit, 100 samples | 16 ms (84 units) | 2.0-2.6 ms (10 units) |
//! | fit, 350 samples | 63-75 ms (200 units, the bound) | 3.4 ms (15 units) |
//! | predict one | 0.5-0.6 µs (200 units) | 0.3 µs (15 units) |
//!
//! The Q-function's size, 25-D input, 200 units (mean degree 27): predict
//! 3.9 µs, one [`Dcs::train_one`] 90-115 µs (the 2-hop width update covers
//! most of the graph in 25 dimensions). Adding a 20th remembered solution
//! ([`Dcs::insert`], local linear): 35 µs.
//!
//! ```
//! use mimic_human::dcs::{fit, Dcs, DcsConfig};
//!
//! // y = sin(2 pi x) on [0, 1].
//! let xs: Vec<[f64; 1]> = (0..100).map(|i| [f64::from(i) / 99.0]).collect();
//! let ys: Vec<[f64; 1]> = xs.iter().map(|x| [(std::f64::consts::TAU * x[0]).sin()]).collect();
//! let net = fit(&xs, &ys, &DcsConfig::default(), 7)?;
//! let y = net.predict(&[0.25])?;
//! assert!((y[0] - 1.0).abs() < 0.05, "{y:?}");
//! assert!(net.is_connected() && net.len() <= 200);
//!
//! // Online: remember two solutions and interpolate between them.
//! let mut memory = Dcs::new_online(1, 2, DcsConfig::default())?;
//! memory.insert(&[0.0], &[1.0, 0.0])?;
//! memory.insert(&[1.0], &[0.0, 1.0])?;
//! let back = memory.predict(&[0.0])?;
//! assert!((back[0] - 1.0).abs() < 1e-4 && back[1].abs() < 1e-4, "{back:?}");
//! # Ok::<(), mimic_human::dcs::DcsError>(())
//! ```

pub mod config;
pub mod fit;
pub mod network;
pub mod report;
pub mod scaling;

#[cfg(test)]
mod tests;

pub use config::{DcsConfig, DcsError, ErrorTarget, MAX_NEAREST, MAX_UNITS, OutputMode, Support};
pub use fit::{Smoothing, SmoothingChoice, SmoothingScore, choose_smoothing, fit};
pub use network::{
    Contribution, DCS_FORMAT_VERSION, Dcs, Edge, Inserted, Link, MAX_SOLVE_UNKNOWNS, Prediction,
    Unit,
};
pub use report::{FitReport, StopReason};
pub use scaling::InputScaling;
