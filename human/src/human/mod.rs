//! The intrinsic features of human movement (paper §2.3.1): the steps that turn
//! recorded demonstrations into a low-dimensional shape space.
//!
//! 1. **Interpolation** — [`bspline`]: a 2nd-degree B-spline through each
//!    recording ([`QuadraticBSpline`]).
//! 2. **Sampling** — `n` samples at equal times from start to end
//!    ([`QuadraticBSpline::sample`], [`resample_points`], [`resample_frames`]).
//! 3. **Direction vectors** — [`directions`]: every link of a kinematic chain (or
//!    tree) as the unit vector from its parent joint to its child joint
//!    ([`Links`], [`DirectionPath`]), and back to positions given link lengths.
//! 4. **Alignment** — [`align`]: each sample path is rotated (`R = Rx Ry Rz`) and
//!    scaled ([`Similarity`]) onto a mean path, which is re-estimated until it
//!    converges ([`align_directions`], eq. 1-2; [`align_points`] for point
//!    trajectories, the geometric analogue about the start point); the same fit
//!    places a generated shape on a requested start and end
//!    ([`fit_directions_to_endpoints`], [`fit_points_to_endpoints`], §2.4).
//! 5. **Angles and PCA** — [`angles`]: the aligned directions as two angles each
//!    about the mean ([`AngleFrame`]); [`pca`]: principal components with `q`
//!    chosen by explained variance, projection (eq. 4) and reconstruction
//!    (eq. 3) ([`Pca`]).
//!
//! [`ShapeModel`] runs all five steps on a set of demos and keeps what generation
//! needs (the mean, the angle frame, the PCA).
//!
//! Angles are radians throughout; positions keep the demos' unit. Nothing here
//! is random: the same input gives the same output.
//!
//! ```
//! use mimic_human::human::{Components, Shape, ShapeModel, ShapeOptions};
//! use mimic_human::synth::{MovementClass, SynthOptions, generate};
//!
//! // 30 synthetic (not recorded) reaches of a shoulder-elbow-wrist chain.
//! let set = generate(&SynthOptions { class: MovementClass::Free, count: 30, ..SynthOptions::default() })?;
//! let opts = ShapeOptions { samples: 20, components: Components::Count(3), ..ShapeOptions::default() };
//! let (model, training) = ShapeModel::fit_chains(&set.demos, &set.links, &opts)?;
//! assert_eq!(model.pca.len(), 3);
//!
//! // Eq. 3: coefficients to a canonical shape; §2.4: placed on a start and an
//! // end configuration of the arm (here demo 0's own).
//! let Shape::Directions(shape) = model.shape(&training[0].coefficients)? else {
//!     return Err("a chain model gives direction paths".into());
//! };
//! let demo = &set.demos[0];
//! let frames = model.place_chain(&shape, &demo.frames[0], &demo.frames[demo.len() - 1])?;
//! assert_eq!((frames.len(), frames[0].len()), (20, 3));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// `!(a <= b)` is used on purpose: it is true for NaN, so one test refuses
// out-of-range and non-finite values alike.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod align;
pub mod angles;
pub mod bspline;
pub mod directions;
pub mod pca;
mod shape;

pub use align::{
    AlignOptions, Alignment, RotationFreedom, Similarity, align_directions, align_points,
    fit_directions, fit_directions_to_endpoints, fit_points, fit_points_to_endpoints, rotation_xyz,
};
pub use angles::AngleFrame;
pub use bspline::{QuadraticBSpline, resample_frames, resample_points};
pub use directions::{DirectionPath, Links, angle_between, path_distance};
pub use pca::{Components, Pca};
pub use shape::{
    Shape, ShapeKind, ShapeModel, ShapeOptions, TrainingShape, chain_directions, point_path,
};

/// Why a step of the pipeline cannot run on its input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HumanError {
    /// A recording has too few frames for the step.
    #[error("{got} frames, at least {need} needed")]
    TooFewFrames {
        /// Frames given.
        got: usize,
        /// Frames needed.
        need: usize,
    },
    /// The number of samples per path is below 2.
    #[error("{samples} samples per path; at least 2 needed")]
    BadSamples {
        /// Samples asked for.
        samples: usize,
    },
    /// Times do not increase strictly.
    #[error("time {index} = {value} does not increase on {previous}")]
    NotIncreasing {
        /// Index of the offending time.
        index: usize,
        /// The time before it.
        previous: f64,
        /// The offending time.
        value: f64,
    },
    /// A value that must be finite is not.
    #[error("{what} {index} = {value} is not finite")]
    NotFinite {
        /// What kind of value.
        what: &'static str,
        /// Its index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// Sizes do not match.
    #[error("{what}: expected {expected}, got {got}")]
    Mismatch {
        /// What was counted.
        what: &'static str,
        /// The size needed.
        expected: usize,
        /// The size given.
        got: usize,
    },
    /// A link of zero length (its two joints at the same place).
    #[error("sample {sample}: link {link} has zero length (joints {parent} and {child} coincide)")]
    ZeroLink {
        /// Sample (frame) index.
        sample: usize,
        /// Link index.
        link: usize,
        /// Parent joint index.
        parent: usize,
        /// Child joint index.
        child: usize,
    },
    /// A link list that is not a tree in parent-before-child order.
    #[error("link {link} ({parent} -> {child}) is not valid: {problem}")]
    BadLink {
        /// Link index.
        link: usize,
        /// Its parent joint.
        parent: usize,
        /// Its child joint.
        child: usize,
        /// What is wrong, in words.
        problem: &'static str,
    },
    /// Nothing to work on.
    #[error("no {what} given")]
    Empty {
        /// What is missing.
        what: &'static str,
    },
    /// A shape whose start and end coincide cannot be rotated and scaled onto a
    /// requested start and end.
    #[error(
        "the shape's start and end coincide (distance {distance}); it cannot be fitted to end points"
    )]
    DegenerateShape {
        /// Start-to-end distance (or angle), in the shape's unit.
        distance: f64,
    },
    /// An option is out of its range.
    #[error("{field} = {value} is not in {allowed}")]
    BadOption {
        /// Which option.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A deserialised model is inconsistent.
    #[error("model is inconsistent: {problem}")]
    BadModel {
        /// What is wrong, in words.
        problem: String,
    },
    /// A demo could not be turned into a shape.
    #[error("demo `{demo}`: {source}")]
    Demo {
        /// The demo's id.
        demo: String,
        /// What went wrong.
        source: Box<HumanError>,
    },
}

impl HumanError {
    /// This error, attributed to demo `demo`.
    pub fn in_demo(self, demo: &str) -> Self {
        Self::Demo {
            demo: demo.to_owned(),
            source: Box::new(self),
        }
    }
}
