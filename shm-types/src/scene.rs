//! The workspace scene: obstacles on the table, the workspace corners and the
//! marker above the gripper, as `mimicd` publishes it on `<prefix>/scene`.

use crate::reject::{RejectReason, Rejection};
use crate::{Header, MAX_PLANE_COORD_M};
use iceoryx2::prelude::ZeroCopySend;

/// Largest number of obstacles in a scene.
pub const MAX_OBSTACLES: usize = 32;
/// Largest obstacle radius accepted, metres.
pub const MAX_OBSTACLE_RADIUS_M: f64 = 1.0;
/// Largest obstacle height accepted, metres.
pub const MAX_OBSTACLE_HEIGHT_M: f64 = 2.0;

/// A vertical cylinder standing on the table.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct Obstacle {
    /// Id, assigned by the daemon (from 1, never reused while it runs).
    pub id: u64,
    /// Centre on the table, x, metres, base frame.
    pub x: f64,
    /// Centre on the table, y, metres, base frame.
    pub y: f64,
    /// Radius, metres.
    pub radius: f64,
    /// Height above the table, metres.
    pub height: f64,
}

impl Obstacle {
    /// All zero: "no obstacle".
    pub const NONE: Obstacle = Obstacle {
        id: 0,
        x: 0.0,
        y: 0.0,
        radius: 0.0,
        height: 0.0,
    };

    /// Checks what a peer sent for `add_obstacle`: finite, centre within
    /// [`MAX_PLANE_COORD_M`], radius in (0, [`MAX_OBSTACLE_RADIUS_M`]], height in
    /// (0, [`MAX_OBSTACLE_HEIGHT_M`]]. The index of a rejection names the field
    /// (0 x, 1 y, 2 radius, 3 height).
    pub fn validate(&self) -> Result<Obstacle, Rejection> {
        let fields = [self.x, self.y, self.radius, self.height];
        if let Some(i) = fields.iter().position(|v| !v.is_finite()) {
            return Err(Rejection::at(RejectReason::NonFinite, i));
        }
        if self.x.abs() > MAX_PLANE_COORD_M {
            return Err(Rejection::at(RejectReason::OutOfRange, 0));
        }
        if self.y.abs() > MAX_PLANE_COORD_M {
            return Err(Rejection::at(RejectReason::OutOfRange, 1));
        }
        if !(self.radius > 0.0 && self.radius <= MAX_OBSTACLE_RADIUS_M) {
            return Err(Rejection::at(RejectReason::OutOfRange, 2));
        }
        if !(self.height > 0.0 && self.height <= MAX_OBSTACLE_HEIGHT_M) {
            return Err(Rejection::at(RejectReason::OutOfRange, 3));
        }
        Ok(*self)
    }
}

/// The scene as the daemon holds it; published on `<prefix>/scene` whenever it
/// changes (the service keeps the latest for subscribers that join later).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("mimic::SceneSample.v3")]
#[repr(C)]
pub struct SceneSample {
    /// Magic and version.
    pub header: Header,
    /// Number of valid entries in `obstacles`.
    pub count: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// Bumped on every change, from 1.
    pub revision: u64,
    /// Control cycle at which this revision took effect.
    pub cycle: u64,
    /// Height of the table surface, metres, base frame.
    pub table_z: f64,
    /// The four corners of the robot's workspace on the table, (x, y) metres,
    /// in order around the quadrilateral.
    pub workspace: [[f64; 2]; 4],
    /// Radius of the marker disc above the gripper, metres.
    pub marker_radius: f64,
    /// Height of the marker disc above the flange, metres.
    pub marker_offset: f64,
    /// The obstacles; entries from `count` on are [`Obstacle::NONE`].
    pub obstacles: [Obstacle; MAX_OBSTACLES],
}

const _: () = assert!(core::mem::size_of::<Obstacle>() == 40);
const _: () = assert!(core::mem::size_of::<SceneSample>() == 40 + 64 + 16 + 40 * MAX_OBSTACLES);
const _: () = assert!(core::mem::align_of::<SceneSample>() == 8);

impl SceneSample {
    /// An empty scene, revision 0.
    pub const fn empty() -> Self {
        SceneSample {
            header: Header::CURRENT,
            count: 0,
            reserved: 0,
            revision: 0,
            cycle: 0,
            table_z: 0.0,
            workspace: [[0.0; 2]; 4],
            marker_radius: 0.0,
            marker_offset: 0.0,
            obstacles: [Obstacle::NONE; MAX_OBSTACLES],
        }
    }

    /// The valid obstacles (a peer's `count` beyond the array is clamped).
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles[..(self.count as usize).min(MAX_OBSTACLES)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obstacle_validation_names_the_field() {
        let ok = Obstacle {
            id: 0,
            x: 0.6,
            y: 0.1,
            radius: 0.05,
            height: 0.3,
        };
        assert_eq!(ok.validate(), Ok(ok));
        let mut bad = ok;
        bad.radius = 0.0;
        assert_eq!(
            bad.validate(),
            Err(Rejection::at(RejectReason::OutOfRange, 2))
        );
        bad = ok;
        bad.y = f64::NAN;
        assert_eq!(
            bad.validate(),
            Err(Rejection::at(RejectReason::NonFinite, 1))
        );
        bad = ok;
        bad.height = 5.0;
        assert_eq!(
            bad.validate(),
            Err(Rejection::at(RejectReason::OutOfRange, 3))
        );
    }

    #[test]
    fn count_is_clamped() {
        let mut s = SceneSample::empty();
        s.count = 1000;
        assert_eq!(s.obstacles().len(), MAX_OBSTACLES);
    }
}
