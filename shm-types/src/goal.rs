//! Motion goals: waypoints with a duration, or DCT coefficients per axis, in
//! joint space or in the end-effector plane.

use crate::reject::{RejectReason, Rejection};
use crate::{
    Joints, MAX_DCT_COEFFS, MAX_DURATION_S, MAX_JOINT_RAD, MAX_PLANE_COORD_M, MAX_WAYPOINTS,
    NUM_JOINTS, dct, wire_enum,
};
use iceoryx2::prelude::ZeroCopySend;

wire_enum! {
    /// Which space a goal's values live in.
    GoalSpace {
        /// Six joint angles, radians.
        Joint = 1 => "joint",
        /// The end-effector plane: `x`, `y` metres in the robot base frame, the
        /// gripper pointing down at the daemon's configured height. Only axes 0
        /// and 1 of every point are used; the others must be zero.
        Plane = 2 => "plane",
    }
}

wire_enum! {
    /// How a goal's values are given.
    GoalForm {
        /// `count` waypoints, passed in order; the last one is reached at rest.
        Waypoints = 1 => "waypoints",
        /// `count` low-frequency DCT coefficients per axis (paper eq. 6-9),
        /// decoded by [`dct::decode`] into `samples` waypoints.
        Dct = 2 => "dct",
    }
}

impl GoalSpace {
    /// Number of axes a point of this space uses.
    pub const fn axes(self) -> usize {
        match self {
            GoalSpace::Joint => NUM_JOINTS,
            GoalSpace::Plane => 2,
        }
    }
}

/// A motion goal as it travels on the wire.
///
/// Timing: the arm leaves its current position at the moment the goal takes
/// effect and passes waypoint `i` (0-based) of `n` at `(i + 1) / n * duration_s`;
/// the daemon's smoothing keeps every joint inside its velocity, acceleration and
/// jerk limits, so a goal faster than the limits allow takes longer than asked.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct MotionGoal {
    /// [`GoalSpace`] code.
    pub space: u32,
    /// [`GoalForm`] code.
    pub form: u32,
    /// Number of waypoints, or of DCT coefficients per axis.
    pub count: u32,
    /// DCT only: number of waypoints the coefficients decode to (N of eq. 8).
    /// Must be 0 for waypoint goals.
    pub samples: u32,
    /// Total duration, seconds, `0 < duration_s <= MAX_DURATION_S`.
    pub duration_s: f64,
    /// Row `i`: waypoint `i`, or DCT coefficient `i` (row) of each axis (column).
    /// Rows at and beyond `count` are ignored.
    pub points: [[f64; NUM_JOINTS]; MAX_WAYPOINTS],
}

impl MotionGoal {
    /// An empty goal (invalid until filled in).
    pub const fn zeroed() -> Self {
        MotionGoal {
            space: 0,
            form: 0,
            count: 0,
            samples: 0,
            duration_s: 0.0,
            points: [[0.0; NUM_JOINTS]; MAX_WAYPOINTS],
        }
    }

    /// Validates every field a peer controls.
    pub fn validate(&self) -> Result<ValidGoal<'_>, Rejection> {
        let space = GoalSpace::from_code(self.space)
            .ok_or(Rejection::new(RejectReason::UnknownGoalSpace))?;
        let form =
            GoalForm::from_code(self.form).ok_or(Rejection::new(RejectReason::UnknownGoalForm))?;
        if !self.duration_s.is_finite() {
            return Err(Rejection::new(RejectReason::NonFinite));
        }
        if self.duration_s <= 0.0 || self.duration_s > MAX_DURATION_S {
            return Err(Rejection::new(RejectReason::BadDuration));
        }
        let count = self.count as usize;
        if count == 0 {
            return Err(Rejection::new(RejectReason::NoWaypoints));
        }
        match form {
            GoalForm::Waypoints => {
                if count > MAX_WAYPOINTS {
                    return Err(Rejection::new(RejectReason::TooManyWaypoints));
                }
                if self.samples != 0 {
                    return Err(Rejection::new(RejectReason::BadSampleCount));
                }
            }
            GoalForm::Dct => {
                if count > MAX_DCT_COEFFS {
                    return Err(Rejection::new(RejectReason::TooManyCoefficients));
                }
                let samples = self.samples as usize;
                if samples > MAX_WAYPOINTS {
                    return Err(Rejection::new(RejectReason::TooManyWaypoints));
                }
                if samples < count.max(2) {
                    return Err(Rejection::new(RejectReason::BadSampleCount));
                }
            }
        }
        let bound = match (space, form) {
            (GoalSpace::Joint, GoalForm::Waypoints) => MAX_JOINT_RAD,
            (GoalSpace::Plane, GoalForm::Waypoints) => MAX_PLANE_COORD_M,
            // A coefficient is a sum over N samples weighted by sqrt(2/N): its
            // magnitude is at most sqrt(2N) times the largest sample.
            (GoalSpace::Joint, GoalForm::Dct) => {
                MAX_JOINT_RAD * (2.0 * MAX_WAYPOINTS as f64).sqrt()
            }
            (GoalSpace::Plane, GoalForm::Dct) => {
                MAX_PLANE_COORD_M * (2.0 * MAX_WAYPOINTS as f64).sqrt()
            }
        };
        let axes = space.axes();
        for (i, row) in self.points[..count].iter().enumerate() {
            for (axis, &v) in row.iter().enumerate() {
                if axis >= axes {
                    if v != 0.0 {
                        return Err(Rejection::at(RejectReason::UnusedFieldSet, i));
                    }
                    continue;
                }
                if !v.is_finite() {
                    return Err(Rejection::at(RejectReason::NonFinite, i));
                }
                if v.abs() > bound {
                    return Err(Rejection::at(RejectReason::OutOfRange, i));
                }
            }
        }
        Ok(ValidGoal {
            space,
            form,
            duration_s: self.duration_s,
            count,
            samples: self.samples as usize,
            points: &self.points[..count],
        })
    }
}

/// A goal whose every field has been checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidGoal<'a> {
    /// Space of the values.
    pub space: GoalSpace,
    /// Form of the values.
    pub form: GoalForm,
    /// Total duration, seconds.
    pub duration_s: f64,
    count: usize,
    samples: usize,
    points: &'a [[f64; NUM_JOINTS]],
}

impl ValidGoal<'_> {
    /// Number of waypoints this goal describes (decoded, for DCT goals).
    pub fn waypoint_count(&self) -> usize {
        match self.form {
            GoalForm::Waypoints => self.count,
            GoalForm::Dct => self.samples,
        }
    }

    /// Writes the goal's waypoints into `out` (decoding DCT coefficients with
    /// [`dct::decode`]) and returns how many there are. Unused axes are zero.
    /// Allocation-free.
    pub fn write_waypoints(&self, out: &mut [Joints; MAX_WAYPOINTS]) -> usize {
        match self.form {
            GoalForm::Waypoints => {
                out[..self.count].copy_from_slice(self.points);
                self.count
            }
            GoalForm::Dct => {
                let n = self.samples;
                for row in out[..n].iter_mut() {
                    *row = [0.0; NUM_JOINTS];
                }
                let mut coeffs = [0.0; MAX_DCT_COEFFS];
                let mut column = [0.0; MAX_WAYPOINTS];
                for axis in 0..self.space.axes() {
                    for (c, row) in coeffs.iter_mut().zip(self.points) {
                        *c = row[axis];
                    }
                    dct::decode(&coeffs[..self.count], &mut column[..n]);
                    for (row, &v) in out[..n].iter_mut().zip(&column[..n]) {
                        row[axis] = v;
                    }
                }
                n
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(points: &[[f64; 2]], duration: f64) -> MotionGoal {
        let mut g = MotionGoal::zeroed();
        g.space = GoalSpace::Plane.code();
        g.form = GoalForm::Waypoints.code();
        g.count = points.len() as u32;
        g.duration_s = duration;
        for (row, p) in g.points.iter_mut().zip(points) {
            row[0] = p[0];
            row[1] = p[1];
        }
        g
    }

    #[test]
    fn accepts_a_plain_plane_goal() {
        let g = plane(&[[0.6, 0.0], [0.7, 0.1]], 1.0);
        let v = g.validate().unwrap();
        assert_eq!(v.waypoint_count(), 2);
        let mut out = [[0.0; NUM_JOINTS]; MAX_WAYPOINTS];
        assert_eq!(v.write_waypoints(&mut out), 2);
        assert_eq!(out[1][..2], [0.7, 0.1]);
    }

    #[test]
    fn rejects_each_bad_field_with_its_reason() {
        let good = plane(&[[0.6, 0.0]], 1.0);
        type Case = (fn(&mut MotionGoal), RejectReason);
        let cases: [Case; 10] = [
            (|g| g.space = 9, RejectReason::UnknownGoalSpace),
            (|g| g.form = 0, RejectReason::UnknownGoalForm),
            (|g| g.duration_s = 0.0, RejectReason::BadDuration),
            (|g| g.duration_s = -1.0, RejectReason::BadDuration),
            (|g| g.duration_s = f64::NAN, RejectReason::NonFinite),
            (|g| g.count = 0, RejectReason::NoWaypoints),
            (
                |g| g.count = MAX_WAYPOINTS as u32 + 1,
                RejectReason::TooManyWaypoints,
            ),
            (|g| g.points[0][1] = f64::INFINITY, RejectReason::NonFinite),
            (|g| g.points[0][0] = 1e6, RejectReason::OutOfRange),
            (|g| g.points[0][4] = 0.1, RejectReason::UnusedFieldSet),
        ];
        for (mutate, reason) in cases {
            let mut g = good;
            mutate(&mut g);
            assert_eq!(g.validate().map(|_| ()).unwrap_err().reason, reason);
        }
    }

    #[test]
    fn rejection_names_the_offending_waypoint() {
        let mut g = plane(&[[0.6, 0.0], [0.6, 0.0], [0.6, 0.0]], 1.0);
        g.points[2][0] = f64::NAN;
        let r = g.validate().unwrap_err();
        assert_eq!(r, Rejection::at(RejectReason::NonFinite, 2));
        assert!(r.to_string().contains("index 2"));
    }

    #[test]
    fn dct_goal_decodes_to_its_samples() {
        let mut g = MotionGoal::zeroed();
        g.space = GoalSpace::Plane.code();
        g.form = GoalForm::Dct.code();
        g.count = 1;
        g.samples = 20;
        g.duration_s = 2.0;
        // The DC coefficient alone is a constant path at a / sqrt(N).
        g.points[0] = [0.6 * 20f64.sqrt(), -0.1 * 20f64.sqrt(), 0.0, 0.0, 0.0, 0.0];
        let v = g.validate().unwrap();
        let mut out = [[0.0; NUM_JOINTS]; MAX_WAYPOINTS];
        assert_eq!(v.write_waypoints(&mut out), 20);
        for row in &out[..20] {
            assert!((row[0] - 0.6).abs() < 1e-12 && (row[1] + 0.1).abs() < 1e-12);
        }
    }

    #[test]
    fn dct_sample_count_is_checked() {
        let mut g = MotionGoal::zeroed();
        g.space = GoalSpace::Joint.code();
        g.form = GoalForm::Dct.code();
        g.count = 5;
        g.duration_s = 1.0;
        g.samples = 4;
        assert_eq!(
            g.validate().unwrap_err().reason,
            RejectReason::BadSampleCount
        );
        g.samples = MAX_WAYPOINTS as u32 + 1;
        assert_eq!(
            g.validate().unwrap_err().reason,
            RejectReason::TooManyWaypoints
        );
        g.samples = 20;
        g.count = MAX_DCT_COEFFS as u32 + 1;
        assert_eq!(
            g.validate().unwrap_err().reason,
            RejectReason::TooManyCoefficients
        );
    }
}
