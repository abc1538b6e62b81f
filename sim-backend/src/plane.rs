//! The paper's 2.5D working plane: the gripper moves parallel to the table at a
//! fixed height, pointing straight down, at a fixed rotation about the vertical.

use crate::Rx90Geometry;
use crate::pose::{Mat3, Pose};

/// The paper's 2.5D working plane: gripper pointing straight down (flange z =
/// −base z) at `height` metres above the table, whose surface is at z = `table_z` in
/// the base frame. `yaw` (rad) fixes the tool's rotation about the vertical.
///
/// # Orientation convention
/// The flange rotation is `Rz(yaw) · Ry(π)`: the arm's zero-pose flange frame
/// (which is the base frame) turned half a turn about base y, then turned by `yaw`
/// about base z. So the flange axes in the base frame are
/// x = (−cos yaw, −sin yaw, 0), y = (−sin yaw, cos yaw, 0), z = (0, 0, −1).
/// `yaw = 0` is what the arm reaches with J1 = J4 = J6 = 0 in front of itself
/// (base +x): the wrist joints then sit in the middle of their ranges.
///
/// # Defaults and reach
/// `table_z = 0` (the table carries the robot's base), `height = 0.25` (a hand's
/// height above objects on the table, as in the paper §3.3), `yaw = 0`. The wrist
/// centre is then 0.085 m above the flange at z = 0.335, 0.085 m below the
/// shoulder (z = 0.420), which leaves a horizontal reach of
/// [`EePlane::max_radius`] ≈ 0.896 m and keeps every joint well inside its range
/// over the workspace (J5 ≈ 20°–82°, away from the wrist singularity).
///
/// With the tool pointing down the wrist centre is straight above the flange, so
/// no height reaches farther than `a3 + d4` = 0.9 m from the J1 axis. Of the
/// nominal workspace x ∈ [0.45, 0.85], y ∈ [−0.35, 0.35] the corners beyond
/// 0.896 m (e.g. (0.85, ±0.35), 0.919 m away) are therefore out of the RX90's
/// reach, and near that edge the arm is almost stretched (J3 → 0). The whole of
/// x ∈ [0.45, 0.80], y ∈ [−0.35, 0.35] is reachable with J3 ≥ 25°.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EePlane {
    /// Height of the table surface in the base frame, metres.
    pub table_z: f64,
    /// Height of the flange above the table surface, metres.
    pub height: f64,
    /// Rotation of the tool about the vertical, radians (see the convention above).
    pub yaw: f64,
}

impl Default for EePlane {
    fn default() -> Self {
        Self::DEFAULT
    }
}

impl EePlane {
    /// The default plane: table at z = 0, flange 0.25 m above it, yaw 0.
    pub const DEFAULT: EePlane = EePlane {
        table_z: 0.0,
        height: 0.25,
        yaw: 0.0,
    };

    /// Height of the flange in the base frame, metres.
    pub fn z(&self) -> f64 {
        self.table_z + self.height
    }

    /// The flange rotation of every pose in the plane (see the convention above).
    pub fn rotation(&self) -> Mat3 {
        let (s, c) = self.yaw.sin_cos();
        [[-c, -s, 0.0], [-s, c, 0.0], [0.0, 0.0, -1.0]]
    }

    /// The flange pose at plane point (`x`, `y`), base frame, metres.
    pub fn pose(&self, x: f64, y: f64) -> Pose {
        Pose::new(self.rotation(), [x, y, self.z()])
    }

    /// Largest horizontal distance from the J1 axis at which an arm of `geometry`
    /// reaches this plane with the tool pointing down, metres (0 when it cannot
    /// reach the plane's height at all). Joint limits are not considered.
    pub fn max_radius(&self, geometry: &Rx90Geometry) -> f64 {
        // The wrist centre sits d6 straight above the flange.
        let dz = self.z() + geometry.d6 - geometry.d1;
        let reach = geometry.wrist_reach();
        (reach * reach - dz * dz).max(0.0).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_plane_height() {
        let p = EePlane::default();
        assert_eq!(p.z(), 0.25);
        let moved = EePlane {
            table_z: -0.1,
            ..EePlane::default()
        };
        assert!((moved.z() - 0.15).abs() < 1e-15);
    }

    #[test]
    fn tool_points_down_and_yaw_turns_about_the_vertical() {
        for yaw in [0.0, 0.3, -2.0, 3.0] {
            let plane = EePlane {
                yaw,
                ..EePlane::default()
            };
            let pose = plane.pose(0.6, -0.1);
            assert!(pose.is_rotation(1e-12));
            assert_eq!(pose.z_axis(), [0.0, 0.0, -1.0]);
            assert_eq!(pose.translation, [0.6, -0.1, 0.25]);
            let x = [pose.rotation[0][0], pose.rotation[1][0]];
            assert!(
                (x[1].atan2(x[0]) - (yaw + core::f64::consts::PI))
                    .sin()
                    .abs()
                    < 1e-12
            );
        }
        let r = EePlane::default().rotation();
        assert_eq!(r, [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]);
    }

    /// The nominal workspace x ∈ [0.45, 0.85], y ∈ [−0.35, 0.35] on a 1 cm grid: every
    /// point within [`EePlane::max_radius`] is reached from the default initial
    /// joints, on the same branch, exactly on the plane with the tool down; the
    /// corners beyond it are unreachable; the rectangle up to x = 0.80 is all in.
    #[test]
    fn default_workspace_is_reachable_from_the_default_initial_joints() {
        use crate::{IkError, Kinematics, SimConfig};
        let c = SimConfig::default();
        let k = Kinematics::new(c.geometry);
        let plane = c.plane;
        let radius = plane.max_radius(&c.geometry);
        let mut joint_range = [(f64::INFINITY, f64::NEG_INFINITY); 6];
        let (mut reached, mut out_of_reach) = (0, 0);
        let mut rectangle_min_j3 = f64::INFINITY;
        for ix in 0..=40 {
            for iy in 0..=70 {
                let (x, y) = (0.45 + 0.01 * ix as f64, -0.35 + 0.01 * iy as f64);
                let pose = plane.pose(x, y);
                let result = k.inverse_nearest(&pose, &c.initial_joints, &c.limits);
                if x.hypot(y) > radius {
                    assert_eq!(result, Err(IkError::Unreachable), "({x}, {y})");
                    assert!(x > 0.80, "({x}, {y}) should be in the reachable rectangle");
                    out_of_reach += 1;
                    continue;
                }
                let q = result.unwrap_or_else(|e| panic!("({x}, {y}): {e}"));
                let fk = k.forward(&q);
                assert!((fk.translation[2] - plane.z()).abs() <= 1e-9, "({x}, {y})");
                assert!(
                    (fk.translation[0] - x).abs() <= 1e-9 && (fk.translation[1] - y).abs() <= 1e-9
                );
                let z = fk.z_axis();
                assert!(z[0].abs() <= 1e-9 && z[1].abs() <= 1e-9 && (z[2] + 1.0).abs() <= 1e-9);
                assert!(fk.rotation_error(&pose) <= 1e-9);
                // Same branch as the initial joints: facing the point, elbow up
                // (J3 > 0 at the front shoulder), wrist unflipped (J5 > 0).
                assert!(
                    (q[0] - y.atan2(x)).abs() < 1e-9 && q[2] > 0.0 && q[4] > 0.0,
                    "({x}, {y}) {q:?}"
                );
                for (i, v) in q.iter().enumerate() {
                    joint_range[i] = (joint_range[i].0.min(*v), joint_range[i].1.max(*v));
                }
                if x <= 0.80 + 1e-9 {
                    rectangle_min_j3 = rectangle_min_j3.min(q[2]);
                }
                reached += 1;
            }
        }
        assert_eq!(reached + out_of_reach, 41 * 71);
        assert!(out_of_reach > 0 && out_of_reach < 30, "{out_of_reach}");
        // Well inside the limits and away from the wrist singularity everywhere.
        let deg = |v: f64| v.to_degrees();
        assert!(deg(joint_range[4].0) > 15.0, "J5 {:?}", joint_range[4]);
        // Towards the edge of reach the arm straightens (J3 → 0): keep to x ≤ 0.80
        // for J3 ≥ 25°.
        assert!(deg(joint_range[2].0) > 0.0, "J3 {:?}", joint_range[2]);
        assert!(deg(rectangle_min_j3) > 25.0, "J3 {rectangle_min_j3}");
        for (i, (lo, hi)) in joint_range.iter().enumerate() {
            assert!(
                c.limits.min[i] + 0.1 < *lo && *hi < c.limits.max[i] - 0.1,
                "J{} {:?}",
                i + 1,
                (deg(*lo), deg(*hi))
            );
        }
        println!(
            "reached {reached}, out of reach {out_of_reach}; joint ranges (deg): {:?}; J3 ≥ {} for x ≤ 0.80",
            joint_range.map(|(a, b)| (deg(a).round(), deg(b).round())),
            deg(rectangle_min_j3)
        );
    }

    #[test]
    fn max_radius_at_the_default_plane() {
        let r = EePlane::default().max_radius(&Rx90Geometry::default());
        assert!((r - (0.81f64 - 0.085 * 0.085).sqrt()).abs() < 1e-12);
        assert!(r > 0.80f64.hypot(0.35) && r < 0.85f64.hypot(0.35));
        let out_of_reach = EePlane {
            height: 2.0,
            ..EePlane::default()
        };
        assert_eq!(out_of_reach.max_radius(&Rx90Geometry::default()), 0.0);
    }
}
