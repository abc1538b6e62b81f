//! A simulated Stäubli RX90, in-process, deterministic and allocation-free per step.
//!
//! - [`Kinematics`]: closed-form forward and inverse kinematics (all 8 analytic
//!   branches, or the one nearest the current joints within [`JointLimits`]).
//! - [`EePlane`]: the paper's 2.5D working plane (tool pointing down at a fixed
//!   height above the table).
//! - [`ServoModel`]: per-joint second-order servo lag, discretised exactly.
//! - [`SimArm`]: all of it together, with following-error and injected faults,
//!   configured by a [`SimConfig`] (serde, with defaults).
//! - [`Scene`]: the table, the four workspace corners, obstacles (vertical
//!   cylinders) and the coloured marker disc above the gripper ([`SceneConfig`]).
//! - [`Camera`] and [`Renderer`]: the virtual pinhole camera at the side of the
//!   workspace (radial distortion, pixel noise), rendering RGB frames with
//!   perspective and occlusion, or reporting the projected marker centre
//!   without an image ([`Camera::observe_marker`], the fast mode).
//!
//! Units: metres, radians, seconds, base frame of the robot (z up, origin on the
//! floor of the base, J1 axis along z).
//!
//! ```
//! use mimic_sim::{IkSolutions, SimArm, SimConfig, SimFault};
//!
//! let mut arm = SimArm::new(SimConfig::default());
//! // Joints that put the flange over plane point (0.70, 0.10), tool down,
//! // on the branch nearest where the arm is now.
//! let target = arm.plane().pose(0.70, 0.10);
//! let goal = arm
//!     .kinematics()
//!     .inverse_nearest(&target, &arm.measured(), arm.limits())
//!     .expect("inside the workspace");
//!
//! // Stream setpoints at 1 kHz: a linear ramp over 0.5 s, then hold for 0.5 s.
//! let start = arm.measured();
//! for k in 1..=1000 {
//!     let s = (k as f64 / 500.0).min(1.0);
//!     let mut setpoint = start;
//!     for i in 0..mimic_sim::NUM_JOINTS {
//!         setpoint[i] += s * (goal[i] - start[i]);
//!     }
//!     arm.step(&setpoint, 0.001);
//! }
//! assert_eq!(arm.fault(), SimFault::None);
//! let p = arm.ee_position();
//! assert!((p[0] - 0.70).abs() < 1e-6 && (p[1] - 0.10).abs() < 1e-6);
//! assert!((p[2] - arm.plane().z()).abs() < 1e-6);
//!
//! // Every analytic solution of a pose, without allocating.
//! let mut all = IkSolutions::new();
//! assert_eq!(arm.kinematics().inverse_all(&target, &mut all), 8);
//! ```
#![deny(missing_docs)]
// Joint-space numerics index several parallel `[f64; 6]` arrays by joint number;
// `for i in 0..NUM_JOINTS` says that more plainly than zipped iterators.
#![allow(clippy::needless_range_loop)]

mod arm;
mod camera;
mod config;
pub mod emulator;
mod kinematics;
mod limits;
mod plane;
mod pose;
mod scene;
mod scene_sample;
mod servo;

pub use arm::{SimArm, SimFault};
pub use camera::{
    AMBIENT, BACKGROUND_RGB, CORNER_DOT_RADIUS, CORNER_RGB, Camera, CameraConfig, CameraError,
    CameraMode, MAX_CAMERA_COORD, MAX_IMAGE_SIZE, MAX_NOISE_STD, MAX_POINT_NOISE_STD_PX, MIN_DEPTH,
    MarkerPoint, OBSTACLE_RGB, OUTLINE_HALF_WIDTH, OUTLINE_RGB, Renderer, TABLE_RGB, Visibility,
};
pub use config::{DEFAULT_INITIAL_PLANE_POINT, SimConfig, SimConfigError, initial_joints_over};
pub use kinematics::{
    DH_THETA_OFFSETS, IkBranch, IkError, IkSolutions, Kinematics, ROTATION_TOLERANCE, Rx90Geometry,
};
pub use limits::JointLimits;
pub use plane::EePlane;
pub use pose::{IDENTITY3, Mat3, Pose};
pub use scene::{
    MAX_OBSTACLE_COORD, MAX_OBSTACLE_HEIGHT, MAX_OBSTACLE_RADIUS, MAX_OBSTACLES, MAX_SCENE_COORD,
    MIN_WORKSPACE_AREA, Marker, Obstacle, Scene, SceneConfig, SceneError, Tool, Workspace,
};
pub use scene_sample::{sample_from_config, scene_from_sample};
pub use servo::{ServoModel, ServoParams};

/// Number of joints of the RX90.
pub const NUM_JOINTS: usize = 6;

/// A joint vector, radians (or rad/s for velocities).
pub type Joints = [f64; NUM_JOINTS];
