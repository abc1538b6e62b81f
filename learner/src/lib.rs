//! The learning side of mimic.
//!
//! - [`perception`]: the robot's eye. Finds the coloured marker above the gripper
//!   in a camera image by thresholding hue and taking the centroid (paper §3.3),
//!   and maps between the image and the table plane through the four workspace
//!   corners seen in the image (a homography), with no camera model.
#![deny(missing_docs)]

pub mod perception;
