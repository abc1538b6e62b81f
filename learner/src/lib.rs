//! The learning side of mimic.
//!
//! - [`perception`]: the robot's eye. Finds the coloured marker above the gripper
//!   in a camera image by thresholding hue and taking the centroid (paper §3.3),
//!   and maps between the image and the table plane through the four workspace
//!   corners seen in the image (a homography), with no camera model.
//! - [`transfer`]: the transfer learner of paper §3: the human movement model of
//!   [`mimic_human`] moved to the robot through what its camera sees, trials on
//!   the simulator, rewards, and the search and continual learning over them.
//! - [`figure_style`] (feature `figures`): the font and colours every figure
//!   of mimic shares.
//! - the `mimic-learner` binary (`src/bin/mimic-learner/`): its
//!   command line.
#![deny(missing_docs)]

#[cfg(feature = "figures")]
pub mod figure_style;
pub mod files;
pub mod perception;
pub mod transfer;
