//! Joint ranges of the RX90 and the choice of a joint angle's representative
//! (`q + 2πk`) inside them.

use crate::{Joints, NUM_JOINTS};
use core::f64::consts::TAU;

/// Degrees to radians, usable in `const` items.
const fn deg(d: f64) -> f64 {
    d * (core::f64::consts::PI / 180.0)
}

/// Position range of every joint, radians (inclusive at both ends).
///
/// The default is the RX90's: J1 ±160°, J2 ±137.5°, J3 ±142.5°, J4 ±270°,
/// J5 −105°/+120°, J6 ±270° (see `notes/rx90.md`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JointLimits {
    /// Lower bound of each joint, radians.
    pub min: Joints,
    /// Upper bound of each joint, radians.
    pub max: Joints,
}

impl Default for JointLimits {
    fn default() -> Self {
        Self::RX90
    }
}

impl JointLimits {
    /// The RX90's joint ranges, radians.
    pub const RX90: JointLimits = JointLimits {
        min: [
            deg(-160.0),
            deg(-137.5),
            deg(-142.5),
            deg(-270.0),
            deg(-105.0),
            deg(-270.0),
        ],
        max: [
            deg(160.0),
            deg(137.5),
            deg(142.5),
            deg(270.0),
            deg(120.0),
            deg(270.0),
        ],
    };

    /// True when every joint is within its range. False for any NaN.
    pub fn contains(&self, q: &Joints) -> bool {
        self.first_violation(q).is_none()
    }

    /// Index of the first joint outside its range (NaN counts as outside).
    pub fn first_violation(&self, q: &Joints) -> Option<usize> {
        (0..NUM_JOINTS).find(|&i| !self.joint_contains(i, q[i]))
    }

    /// True when `value` lies within the range of joint `joint`. False for NaN
    /// and for an index that is not a joint.
    pub fn joint_contains(&self, joint: usize, value: f64) -> bool {
        match (self.min.get(joint), self.max.get(joint)) {
            (Some(&lo), Some(&hi)) => lo <= value && value <= hi,
            _ => false,
        }
    }

    /// `q` clamped into the range of every joint. Never panics: NaN bounds
    /// are ignored, a NaN value stays NaN.
    pub fn clamp(&self, q: &Joints) -> Joints {
        let mut out = *q;
        for (i, v) in out.iter_mut().enumerate() {
            *v = v.max(self.min[i]).min(self.max[i]);
        }
        out
    }

    /// Each joint of `q` moved by a whole number of turns (`q_i + 2πk`) to the
    /// representative inside its range that is nearest `near_i`; `None` when some
    /// joint has no representative inside its range.
    ///
    /// All six joints are revolute, so `q_i` and `q_i + 2πk` are the same
    /// physical pose; only joints whose range spans more than one turn (J4 and J6
    /// on the RX90, ±270°) ever have more than one representative to choose from.
    /// When `near_i` lies outside the range, the representative nearest the
    /// closest end of the range is taken.
    pub fn wrap_near(&self, q: &Joints, near: &Joints) -> Option<Joints> {
        let mut out = [0.0; NUM_JOINTS];
        for i in 0..NUM_JOINTS {
            out[i] = self.wrap_joint_near(i, q[i], near[i])?;
        }
        Some(out)
    }

    fn wrap_joint_near(&self, joint: usize, value: f64, near: f64) -> Option<f64> {
        let (lo, hi) = (self.min[joint], self.max[joint]);
        // `max`/`min` rather than `clamp`: `clamp` panics on NaN or inverted bounds.
        let target = near.max(lo).min(hi);
        let turns = ((target - value) / TAU).round();
        let candidate = value + turns * TAU;
        if self.joint_contains(joint, candidate) {
            return Some(candidate);
        }
        let other = if candidate > hi {
            candidate - TAU
        } else {
            candidate + TAU
        };
        self.joint_contains(joint, other).then_some(other)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    #[test]
    fn default_ranges_match_the_data_sheet() {
        let l = JointLimits::default();
        let max_deg: Vec<f64> = l.max.iter().map(|v| v.to_degrees()).collect();
        let min_deg: Vec<f64> = l.min.iter().map(|v| v.to_degrees()).collect();
        let expect_max = [160.0, 137.5, 142.5, 270.0, 120.0, 270.0];
        let expect_min = [-160.0, -137.5, -142.5, -270.0, -105.0, -270.0];
        for i in 0..NUM_JOINTS {
            assert!((max_deg[i] - expect_max[i]).abs() < 1e-9);
            assert!((min_deg[i] - expect_min[i]).abs() < 1e-9);
        }
    }

    #[test]
    fn contains_and_first_violation() {
        let l = JointLimits::default();
        assert!(l.contains(&[0.0; 6]));
        assert!(l.contains(&l.min));
        assert!(l.contains(&l.max));
        let mut q = [0.0; 6];
        q[4] = deg(-106.0);
        assert_eq!(l.first_violation(&q), Some(4));
        q[2] = deg(143.0);
        assert_eq!(l.first_violation(&q), Some(2));
        let mut nan = [0.0; 6];
        nan[5] = f64::NAN;
        assert_eq!(l.first_violation(&nan), Some(5));
        assert!(!l.contains(&nan));
        assert!(!l.joint_contains(6, 0.0));
    }

    #[test]
    fn wrap_near_picks_the_turn_nearest_the_reference() {
        let l = JointLimits::default();
        // J4 at 170° near a reference of −200°: −190° is the same angle and nearer.
        let q = [0.0, 0.0, 0.0, deg(170.0), 0.0, deg(-100.0)];
        let near = [0.0, 0.0, 0.0, deg(-200.0), 0.0, deg(250.0)];
        let w = l.wrap_near(&q, &near).unwrap();
        assert!((w[3] - deg(-190.0)).abs() < 1e-12);
        assert!((w[5] - deg(260.0)).abs() < 1e-12);
        // 260° + 360° is out of range: the in-range representative is kept.
        let far = [0.0, 0.0, 0.0, 0.0, 0.0, deg(700.0)];
        let w = l.wrap_near(&q, &far).unwrap();
        assert!((w[5] - deg(260.0)).abs() < 1e-12);
    }

    #[test]
    fn wrap_near_rejects_angles_without_an_in_range_representative() {
        let l = JointLimits::default();
        // J1 at 170° (≡ −190°): no turn brings it within ±160°.
        let q = [deg(170.0), 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!(l.wrap_near(&q, &[0.0; 6]).is_none());
        // J1 at 170° − 360° = −190° is not inside either, but 0.5 + 2π is.
        let q = [0.5 + 2.0 * PI, 0.0, 0.0, 0.0, 0.0, 0.0];
        let w = l.wrap_near(&q, &[0.0; 6]).unwrap();
        assert!((w[0] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn wrap_near_survives_nan_everywhere() {
        let bad = JointLimits {
            min: [f64::NAN; 6],
            max: [f64::NAN; 6],
        };
        assert!(bad.wrap_near(&[0.0; 6], &[0.0; 6]).is_none());
        let l = JointLimits::default();
        assert!(l.wrap_near(&[f64::NAN; 6], &[0.0; 6]).is_none());
        assert!(l.wrap_near(&[0.0; 6], &[f64::NAN; 6]).is_some());
        let inverted = JointLimits {
            min: l.max,
            max: l.min,
        };
        assert!(inverted.wrap_near(&[0.0; 6], &[0.0; 6]).is_none());
        let _ = inverted.clamp(&[0.0; 6]);
    }
}
