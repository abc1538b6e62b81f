//! Transfer of a human movement to the robot (paper §3): the robot learns, by
//! trial and error and only through what its uncalibrated camera shows, to
//! reproduce a human trajectory in image space under its own constraints.
//!
//! - [`trajectory`]: the DCT representation of a trajectory (§3.2.1).
//! - [`robot`]: the one interface to a robot a trajectory can be tried on, with
//!   the offline ([`offline`]) and online ([`online`]) implementations.
//! - [`reward`]: eq. 10, shape similarity and constraint satisfaction.
//! - [`human_task`]: where the human trajectory in image space comes from (a human
//!   model trained in the image plane, or a CSV in pixels or table metres).
//! - [`qlearn`]: the paper's tree Q-learning with its QDCS (Fig. 15), as
//!   written (`--mode paper`).
//! - [`tree_es`]: the tree search tuned into an evolution strategy
//!   (`--mode tree-es`).
//! - [`engineered`]: the default learner, which also uses the pixel paths it
//!   observed (an image Jacobian) to propose near-solutions for the tree search.
//! - [`memory`]: the robot's online DCS from constraints to coefficients, with
//!   local linear maps, saved as the robot model.
//! - [`baselines`]: CMA-ES and random search over the same coefficients,
//!   reward and trial budget.
//! - [`scenario`]: the scenario file (constraints in order, human source).
//! - [`scenes`]: scene sets drawn from a seed (start and end anywhere, the
//!   obstacle on either side) for the evaluation and the demo.
//! - [`continual`]: continual learning over a scenario's constraints and its
//!   report.

pub mod baselines;
pub mod continual;
pub mod engineered;
pub mod human_task;
pub mod memory;
pub mod offline;
pub mod online;
pub mod qlearn;
pub mod reward;
pub mod robot;
pub mod scenario;
pub mod scenes;
pub mod search;
pub mod trajectory;
pub mod tree_es;

pub use offline::OfflineRobot;
pub use online::OnlineRobot;
pub use reward::{ImageCircle, ImageTask, RewardConfig, Score, ShapeMeasure};
pub use robot::{RobotError, TableObstacle, TrialObservation, TrialOutcome, TrialRobot, Truth};
pub use trajectory::TrajectorySpec;
