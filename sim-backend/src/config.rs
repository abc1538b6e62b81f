//! Configuration of the simulated arm, with defaults and validation.

use crate::{EePlane, JointLimits, Joints, Kinematics, NUM_JOINTS, Rx90Geometry, ServoParams};

/// Seed for the default initial joints: elbow up, wrist not flipped, roughly the
/// solution over plane point (0.65, 0) at the default plane.
const INITIAL_SEED: Joints = [0.0, 0.95, 1.5, 0.0, 0.7, 0.0];

/// Plane point (x, y), metres, over which the default initial pose holds the tool:
/// the middle of the default workspace.
pub const DEFAULT_INITIAL_PLANE_POINT: [f64; 2] = [0.65, 0.0];

/// Everything the simulated arm needs. Angles in radians, lengths in metres.
/// Deserialises with every field optional (missing fields take the defaults; note
/// that a missing `initial_joints` is the default one, computed for the default
/// plane, not for a plane given in the same file).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Link lengths.
    pub geometry: Rx90Geometry,
    /// Joint ranges.
    pub limits: JointLimits,
    /// Servo dynamics and following-error limit.
    pub servo: ServoParams,
    /// The end-effector working plane.
    pub plane: EePlane,
    /// Joints at start and after nothing else was asked for, radians.
    pub initial_joints: Joints,
}

impl Default for SimConfig {
    /// The RX90 with the default plane and servo; the initial joints hold the tool
    /// pointing down over [`DEFAULT_INITIAL_PLANE_POINT`] with the elbow up and the
    /// wrist unflipped — about (0°, 54.3°, 86.5°, 0°, 39.2°, 0°): inside every joint
    /// range with a wide margin, with J5 far from its singularity at 0 and the elbow
    /// far from stretched or folded.
    fn default() -> Self {
        let geometry = Rx90Geometry::default();
        let limits = JointLimits::default();
        let plane = EePlane::default();
        Self {
            geometry,
            limits,
            servo: ServoParams::default(),
            plane,
            initial_joints: initial_joints_over(
                &geometry,
                &limits,
                &plane,
                DEFAULT_INITIAL_PLANE_POINT,
            ),
        }
    }
}

/// Joints that hold the tool pointing down over plane point `xy`, on the branch
/// nearest the default seed (elbow up, wrist unflipped); the seed itself when the
/// point is out of reach.
pub fn initial_joints_over(
    geometry: &Rx90Geometry,
    limits: &JointLimits,
    plane: &EePlane,
    xy: [f64; 2],
) -> Joints {
    Kinematics::new(*geometry)
        .inverse_nearest(&plane.pose(xy[0], xy[1]), &INITIAL_SEED, limits)
        .unwrap_or(INITIAL_SEED)
}

/// A configuration value that cannot describe a working arm.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimConfigError {
    /// A value is NaN or infinite.
    #[error("{field} is not finite ({value})")]
    NonFinite {
        /// Which value.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A length, frequency or ratio that must be positive is not.
    #[error("{field} must be positive, got {value}")]
    NotPositive {
        /// Which value.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A joint's lower limit is above its upper limit.
    #[error("joint {joint}: lower limit {min} rad is above upper limit {max} rad")]
    InvertedLimits {
        /// Joint index, 0-based.
        joint: usize,
        /// Lower limit, radians.
        min: f64,
        /// Upper limit, radians.
        max: f64,
    },
    /// An initial joint is outside its range.
    #[error("initial joint {joint} = {value} rad is outside [{min}, {max}]")]
    InitialOutsideLimits {
        /// Joint index, 0-based.
        joint: usize,
        /// Initial value, radians.
        value: f64,
        /// Lower limit, radians.
        min: f64,
        /// Upper limit, radians.
        max: f64,
    },
}

impl SimConfig {
    /// Checks that every value is finite, lengths, bandwidth, damping and
    /// following-error limit are positive, limits are ordered and the initial joints
    /// are inside them.
    pub fn validate(&self) -> Result<(), SimConfigError> {
        let g = &self.geometry;
        for (field, value) in [
            ("geometry.d1", g.d1),
            ("geometry.a3", g.a3),
            ("geometry.d4", g.d4),
            ("geometry.d6", g.d6),
            ("servo.bandwidth_hz", self.servo.bandwidth_hz),
            ("servo.damping", self.servo.damping),
            (
                "servo.following_error_limit",
                self.servo.following_error_limit,
            ),
        ] {
            finite(field, value)?;
            if value <= 0.0 {
                return Err(SimConfigError::NotPositive { field, value });
            }
        }
        finite("plane.table_z", self.plane.table_z)?;
        finite("plane.height", self.plane.height)?;
        finite("plane.yaw", self.plane.yaw)?;
        let l = &self.limits;
        for joint in 0..NUM_JOINTS {
            finite("limits.min", l.min[joint])?;
            finite("limits.max", l.max[joint])?;
            finite("initial_joints", self.initial_joints[joint])?;
            let (min, max) = (l.min[joint], l.max[joint]);
            if min > max {
                return Err(SimConfigError::InvertedLimits { joint, min, max });
            }
            let value = self.initial_joints[joint];
            if !l.joint_contains(joint, value) {
                return Err(SimConfigError::InitialOutsideLimits {
                    joint,
                    value,
                    min,
                    max,
                });
            }
        }
        Ok(())
    }
}

fn finite(field: &'static str, value: f64) -> Result<(), SimConfigError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(SimConfigError::NonFinite { field, value })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_holds_the_tool_down_over_the_middle() {
        let c = SimConfig::default();
        c.validate().unwrap();
        let k = Kinematics::new(c.geometry);
        let pose = k.forward(&c.initial_joints);
        let target = c.plane.pose(0.65, 0.0);
        assert!(pose.position_error(&target) < 1e-12);
        assert!(pose.rotation_error(&target) < 1e-12);
        let q = c.initial_joints;
        let deg: Vec<f64> = q.iter().map(|v| v.to_degrees()).collect();
        assert!(
            q[0].abs() < 1e-12 && q[3].abs() < 1e-12 && q[5].abs() < 1e-12,
            "{deg:?}"
        );
        assert!(
            (deg[1] - 54.3).abs() < 0.1 && (deg[2] - 86.5).abs() < 0.1,
            "{deg:?}"
        );
        assert!((deg[4] - 39.2).abs() < 0.1, "{deg:?}");
        // At least 25° from every limit.
        for i in 0..NUM_JOINTS {
            assert!(q[i] - c.limits.min[i] > 25f64.to_radians());
            assert!(c.limits.max[i] - q[i] > 25f64.to_radians());
        }
    }

    #[test]
    fn validation_names_the_offending_value() {
        let mut c = SimConfig::default();
        c.geometry.d4 = -0.1;
        assert_eq!(
            c.validate(),
            Err(SimConfigError::NotPositive {
                field: "geometry.d4",
                value: -0.1
            })
        );
        let mut c = SimConfig::default();
        c.servo.damping = f64::NAN;
        assert!(matches!(
            c.validate(),
            Err(SimConfigError::NonFinite {
                field: "servo.damping",
                ..
            })
        ));
        let mut c = SimConfig::default();
        c.limits.min[2] = 3.0;
        assert!(matches!(
            c.validate(),
            Err(SimConfigError::InvertedLimits { joint: 2, .. })
        ));
        let mut c = SimConfig::default();
        c.initial_joints[4] = 3.0;
        let e = c.validate().unwrap_err();
        assert!(matches!(
            e,
            SimConfigError::InitialOutsideLimits { joint: 4, .. }
        ));
        assert!(e.to_string().contains("initial joint 4"));
    }

    #[test]
    fn serde_round_trip_and_partial_input() {
        let c = SimConfig::default();
        let json = serde_json::to_string(&c).unwrap();
        let back: SimConfig = serde_json::from_str(&json).unwrap();
        // serde_json's default float parser may be off by one unit in the last place.
        let close = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= 1e-15 * x.abs().max(1.0))
        };
        assert!(close(&back.initial_joints, &c.initial_joints));
        assert!(close(&back.limits.min, &c.limits.min) && close(&back.limits.max, &c.limits.max));
        assert_eq!(
            (back.geometry, back.servo, back.plane),
            (c.geometry, c.servo, c.plane)
        );
        let partial: SimConfig =
            serde_json::from_str(r#"{"servo": {"bandwidth_hz": 55.0}}"#).unwrap();
        assert_eq!(partial.servo.bandwidth_hz, 55.0);
        assert_eq!(partial.servo.damping, 1.0);
        assert_eq!(partial.geometry, Rx90Geometry::default());
        assert!(serde_json::from_str::<SimConfig>(r#"{"servo": {"bandwith_hz": 55.0}}"#).is_err());
    }

    #[test]
    fn unreachable_initial_point_falls_back_to_the_seed() {
        let q = initial_joints_over(
            &Rx90Geometry::default(),
            &JointLimits::default(),
            &EePlane::default(),
            [3.0, 0.0],
        );
        assert_eq!(q, INITIAL_SEED);
    }
}
