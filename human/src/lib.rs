//! The human movement model of mimic (paper §2).
//!
//! - [`demos`]: demonstrations (point and chain recordings) and their CSV files,
//!   per-demo constraint tables, and the segmentation of continuous recordings
//!   into single movements at minima of speed.
//! - [`human`]: the intrinsic features of human movement (paper §2.3.1): 2nd-degree
//!   B-spline interpolation, sampling at equal times, direction vectors of a
//!   chain's links, alignment by rotation and scale to a converging mean (eq. 1-2),
//!   PCA with the number of components chosen by explained variance (eq. 3-4), and
//!   the fit of a generated shape to a requested start and end (§2.4).
//! - [`synth`]: SYNTHETIC demonstrations of the paper's three movement classes
//!   (free reaches, obstacle avoidance, grasping) from documented models of human
//!   movement, with tracker noise; labelled as synthetic wherever they appear.
//! - [`dcs`]: the Dynamic Cell Structure network (§2.4, eq. 5): a growing
//!   normalised-RBF network on a graph of lateral connections, trained in batch
//!   (seeded) or online with explicit insertion, optionally with local linear maps.
//! - [`model`]: the human movement model end to end (§2.3-2.4): constraints →
//!   DCS → PCA coefficients → shape → placed on a start and end; the mean-shape
//!   and nearest-demo baselines, error measures and cross-validation.
#![deny(missing_docs)]

pub mod dcs;
pub mod demos;
pub mod human;
pub mod model;
pub mod synth;
