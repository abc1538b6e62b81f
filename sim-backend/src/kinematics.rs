//! Forward and inverse kinematics of the RX90, closed form, allocation-free.
//!
//! # Model
//! Modified Denavit–Hartenberg parameters (Craig), metres and radians, one link
//! transform `T(i−1,i) = Rx(α(i−1)) · Tx(a(i−1)) · Rz(θi) · Tz(di)` per joint with
//! `θi = qi + offset_i`:
//!
//! | joint | α(i−1) | a(i−1) | d(i) | θ offset |
//! |---|---|---|---|---|
//! | 1 | 0 | 0 | `d1` = 0.420 | 0 |
//! | 2 | −π/2 | 0 | 0 | −π/2 |
//! | 3 | 0 | `a3` = 0.450 | 0 | −π/2 |
//! | 4 | −π/2 | 0 | `d4` = 0.450 | 0 |
//! | 5 | +π/2 | 0 | 0 | 0 |
//! | 6 | −π/2 | 0 | `d6` = 0.085 | π |
//!
//! Multiplying out (with `c23 = cos(q2+q3)` etc.) gives what [`Kinematics::forward`]
//! evaluates:
//! - wrist centre (origin of frames 4 and 5) `p_w = (c1·r, s1·r, d1 + h)`, with
//!   `r = a3·s2 + d4·s23` and `h = a3·c2 + d4·c23`;
//! - `R03 = [[−c1·c23, c1·s23, −s1], [−s1·c23, s1·s23, c1], [s23, c23, 0]]`;
//! - `R36 = [[s4s6 − c4c5c6, c4c5s6 + s4c6, −c4s5], [−s5c6, s5s6, c5],
//!   [s4c5c6 + c4s6, c4c6 − s4c5s6, s4s5]]`;
//! - flange `R = R03·R36`, `p = p_w + d6·R·ẑ`.
//!
//! At `q = 0` the arm stands straight up: `R = I`, `p = (0, 0, d1 + a3 + d4 + d6)`.
//! Positive J2 tilts the upper arm towards base +x (for J1 = 0).
//!
//! # Inverse
//! The wrist is spherical, so the wrist centre `p − d6·ẑ` fixes J1–J3 (two
//! shoulders × two elbows) and `R03ᵀ·R` fixes J4–J6 (two wrists). J4 and J6 are
//! computed so that the pose stays exact near the wrist singularity: J4 from the
//! third column, then J6 from `q4 + q6` (or `q4 − q6` when `c5 < 0`), whose
//! coefficients `1 ± c5` never vanish together.
//!
//! # Cost
//! Measured with `cargo bench -p mimic-sim` (criterion, optimised build, one core of
//! the development machine): `forward` ≈ 0.09 µs, `inverse_all` ≈ 0.9 µs,
//! `inverse_nearest` ≈ 0.9 µs. No heap allocation (`tests/no_alloc.rs`).

mod solutions;
#[cfg(test)]
mod tests;

pub use solutions::{IkBranch, IkSolutions};

use crate::pose::{Mat3, Pose, mul3, mul3_transpose_left};
use crate::{JointLimits, Joints, NUM_JOINTS};
use core::f64::consts::{FRAC_PI_2, PI, TAU};

/// The θ offsets of the modified DH table, radians: `θi = qi + DH_THETA_OFFSETS[i]`.
pub const DH_THETA_OFFSETS: Joints = [0.0, -FRAC_PI_2, -FRAC_PI_2, 0.0, 0.0, PI];

/// Below this the wrist centre is taken to be on the J1 axis (shoulder
/// singularity) and J1 is taken from the reference, metres.
const SHOULDER_SINGULAR_M: f64 = 1e-12;
/// Below this `|sin q5|` the wrist is taken to be singular and J4 is taken from
/// the reference (only `q4 ± q6` is determined there).
const WRIST_SINGULAR: f64 = 1e-12;
/// How far `cos q3` may exceed ±1 through rounding and still count as reachable
/// (the arm fully stretched or folded).
const ELBOW_ROUNDING: f64 = 1e-12;
/// Tolerance on `RᵀR − I` for a pose's rotation to be accepted by
/// [`Kinematics::inverse_nearest`].
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// RX90 geometry, modified DH (Craig), metres. The θ offsets of the table are fixed
/// ([`DH_THETA_OFFSETS`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Rx90Geometry {
    /// Height of the shoulder (J2 axis) above the base frame: `d(1)`.
    pub d1: f64,
    /// Upper arm, J2 axis to J3 axis: the table's `a(2)`, the link length before
    /// joint 3 (named after the joint it leads to).
    pub a3: f64,
    /// Forearm, J3 axis to the wrist centre: `d(4)`.
    pub d4: f64,
    /// Wrist centre to flange: `d(6)`.
    pub d6: f64,
}

impl Rx90Geometry {
    /// The RX90's published geometry: 420 / 450 / 450 / 85 mm.
    pub const RX90: Rx90Geometry = Rx90Geometry {
        d1: 0.420,
        a3: 0.450,
        d4: 0.450,
        d6: 0.085,
    };

    /// Farthest the wrist centre gets from the shoulder (arm stretched), metres.
    pub fn wrist_reach(&self) -> f64 {
        self.a3 + self.d4
    }
}

impl Default for Rx90Geometry {
    fn default() -> Self {
        Self::RX90
    }
}

/// Why [`Kinematics::inverse_nearest`] found no joint solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IkError {
    /// No joint configuration reaches the pose: out of reach, not a proper
    /// rotation, or a non-finite number in the pose or the reference joints.
    Unreachable,
    /// Solutions exist, but every one violates the joint limits.
    OutsideJointLimits,
}

impl core::fmt::Display for IkError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            IkError::Unreachable => "pose is unreachable (or not a finite rigid pose)",
            IkError::OutsideJointLimits => "every solution of the pose violates the joint limits",
        })
    }
}

impl std::error::Error for IkError {}

/// Closed-form kinematics of an RX90 of the given geometry.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Kinematics {
    geometry: Rx90Geometry,
}

impl Kinematics {
    /// Kinematics of an arm with this geometry.
    pub const fn new(geometry: Rx90Geometry) -> Self {
        Self { geometry }
    }

    /// The geometry in use.
    pub fn geometry(&self) -> &Rx90Geometry {
        &self.geometry
    }

    /// Flange pose of joint configuration `q` (radians), base frame.
    pub fn forward(&self, q: &Joints) -> Pose {
        let g = &self.geometry;
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s23, c23) = (q[1] + q[2]).sin_cos();
        let r03 = r03(s1, c1, s23, c23);
        let r36 = r36(q[3], q[4], q[5]);
        let rotation = mul3(&r03, &r36);
        let r = g.a3 * s2 + g.d4 * s23;
        let h = g.a3 * c2 + g.d4 * c23;
        let translation = [
            c1 * r + g.d6 * rotation[0][2],
            s1 * r + g.d6 * rotation[1][2],
            g.d1 + h + g.d6 * rotation[2][2],
        ];
        Pose {
            rotation,
            translation,
        }
    }

    /// Position of the wrist centre (where axes 4, 5 and 6 meet) for `q`.
    pub fn wrist_center(&self, q: &Joints) -> [f64; 3] {
        let g = &self.geometry;
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s23, c23) = (q[1] + q[2]).sin_cos();
        let r = g.a3 * s2 + g.d4 * s23;
        [c1 * r, s1 * r, g.d1 + g.a3 * c2 + g.d4 * c23]
    }

    /// All analytic IK solutions of the flange `pose` (up to 8: shoulder front/back ×
    /// elbow up/down × wrist normal/flipped), written into `out` (cleared first)
    /// without allocation; returns how many.
    ///
    /// Every angle is wrapped into `[−π, π]`; joint limits are not applied. A
    /// reachable pose always yields all 8, in the order described on
    /// [`IkSolutions`] (at a singularity some coincide); an unreachable or non-finite
    /// one yields 0. At the shoulder singularity (wrist centre on the J1 axis) J1 is
    /// set to 0, at the wrist singularity (J5 = 0 or π) J4 is set to 0; use
    /// [`Kinematics::inverse_nearest`] to take them from the current joints instead.
    /// The rotation is used as given: pass a proper rotation.
    pub fn inverse_all(&self, pose: &Pose, out: &mut IkSolutions) -> usize {
        self.solve(pose, 0.0, 0.0, out)
    }

    /// The solution within `limits` nearest `current`.
    ///
    /// Distance is the largest absolute joint difference (max-abs, Chebyshev, in
    /// radians; roughly the time the move takes when joints are equally fast), ties
    /// broken by the Euclidean joint distance. Before comparing, every joint of every
    /// solution is moved by whole turns to its representative inside `limits`
    /// nearest `current` ([`JointLimits::wrap_near`]): this is what lets J4 and J6
    /// (±270°) use their extra half turn. At a singularity the undetermined joint
    /// (J1 on the shoulder axis, J4 at J5 = 0) is taken from `current`.
    ///
    /// Errors: [`IkError::Unreachable`] when no solution exists, when a number in
    /// `pose` or `current` is not finite, or when `pose.rotation` is not a rotation
    /// within [`ROTATION_TOLERANCE`]; [`IkError::OutsideJointLimits`] when solutions
    /// exist but none fits `limits`.
    pub fn inverse_nearest(
        &self,
        pose: &Pose,
        current: &Joints,
        limits: &JointLimits,
    ) -> Result<Joints, IkError> {
        if !pose.is_finite()
            || !current.iter().all(|v| v.is_finite())
            || !pose.is_rotation(ROTATION_TOLERANCE)
        {
            return Err(IkError::Unreachable);
        }
        let mut solutions = IkSolutions::new();
        if self.solve(pose, current[0], current[3], &mut solutions) == 0 {
            return Err(IkError::Unreachable);
        }
        let mut best: Option<(Joints, f64, f64)> = None;
        for q in solutions.iter() {
            let Some(q) = limits.wrap_near(q, current) else {
                continue;
            };
            let (chebyshev, squared) = joint_distance(&q, current);
            let better = match best {
                None => true,
                Some((_, bc, bs)) => chebyshev < bc || (chebyshev == bc && squared < bs),
            };
            if better {
                best = Some((q, chebyshev, squared));
            }
        }
        best.map(|(q, _, _)| q).ok_or(IkError::OutsideJointLimits)
    }

    /// The solver behind both inverse functions. `hint_q1` and `hint_q4` fill in J1
    /// and J4 where they are undetermined (singularities).
    fn solve(&self, pose: &Pose, hint_q1: f64, hint_q4: f64, out: &mut IkSolutions) -> usize {
        out.clear();
        if !pose.is_finite() {
            return 0;
        }
        let g = &self.geometry;
        let rot = &pose.rotation;
        let p = &pose.translation;
        let px = p[0] - g.d6 * rot[0][2];
        let py = p[1] - g.d6 * rot[1][2];
        let pz = p[2] - g.d6 * rot[2][2] - g.d1;
        let rho_sq = px * px + py * py;
        // Law of cosines for the elbow; NaN fails the reachability test.
        let cos3 = (rho_sq + pz * pz - g.a3 * g.a3 - g.d4 * g.d4) / (2.0 * g.a3 * g.d4);
        let reachable = cos3.abs() <= 1.0 + ELBOW_ROUNDING;
        if !reachable || !hint_q1.is_finite() || !hint_q4.is_finite() {
            return 0;
        }
        let cos3 = cos3.clamp(-1.0, 1.0);
        let sin3_abs = (1.0 - cos3 * cos3).max(0.0).sqrt();
        let q1_front = if rho_sq.sqrt() < SHOULDER_SINGULAR_M {
            hint_q1
        } else {
            py.atan2(px)
        };
        for shoulder in 0..2 {
            let q1 = q1_front + if shoulder == 0 { 0.0 } else { PI };
            let (s1, c1) = q1.sin_cos();
            // Signed horizontal reach along the arm's plane.
            let r = c1 * px + s1 * py;
            for elbow in 0..2 {
                let sin3 = if shoulder == elbow {
                    sin3_abs
                } else {
                    -sin3_abs
                };
                let q3 = sin3.atan2(cos3);
                let q2 = r.atan2(pz) - (g.d4 * sin3).atan2(g.a3 + g.d4 * cos3);
                let (s23, c23) = (q2 + q3).sin_cos();
                let m = mul3_transpose_left(&r03(s1, c1, s23, c23), rot);
                for wrist in 0..2 {
                    let (q4, q5, q6) = solve_wrist(&m, wrist == 1, hint_q4);
                    out.push([wrap(q1), wrap(q2), wrap(q3), wrap(q4), wrap(q5), wrap(q6)]);
                }
            }
        }
        out.len()
    }
}

/// J4, J5, J6 from `m = R03ᵀ·R` (see the module docs for `R36`).
fn solve_wrist(m: &Mat3, flipped: bool, hint_q4: f64) -> (f64, f64, f64) {
    let sign = if flipped { -1.0 } else { 1.0 };
    let cos5 = m[1][2];
    let sin5_abs = m[0][2].hypot(m[2][2]);
    let q5 = (sign * sin5_abs).atan2(cos5);
    let q4 = if sin5_abs < WRIST_SINGULAR {
        hint_q4 + if flipped { PI } else { 0.0 }
    } else {
        (sign * m[2][2]).atan2(-sign * m[0][2])
    };
    let q6 = if cos5 >= 0.0 {
        // m20 + m01 = (1 + c5)·sin(q4 + q6), m21 − m00 = (1 + c5)·cos(q4 + q6)
        let sum = (m[2][0] + m[0][1]).atan2(m[2][1] - m[0][0]);
        sum - q4
    } else {
        // m01 − m20 = (1 − c5)·sin(q4 − q6), m00 + m21 = (1 − c5)·cos(q4 − q6)
        let difference = (m[0][1] - m[2][0]).atan2(m[0][0] + m[2][1]);
        q4 - difference
    };
    (q4, q5, q6)
}

/// Rotation of frame 3 in the base frame.
fn r03(s1: f64, c1: f64, s23: f64, c23: f64) -> Mat3 {
    [
        [-c1 * c23, c1 * s23, -s1],
        [-s1 * c23, s1 * s23, c1],
        [s23, c23, 0.0],
    ]
}

/// Rotation of frame 6 (flange) in frame 3.
fn r36(q4: f64, q5: f64, q6: f64) -> Mat3 {
    let (s4, c4) = q4.sin_cos();
    let (s5, c5) = q5.sin_cos();
    let (s6, c6) = q6.sin_cos();
    [
        [s4 * s6 - c4 * c5 * c6, c4 * c5 * s6 + s4 * c6, -c4 * s5],
        [-s5 * c6, s5 * s6, c5],
        [s4 * c5 * c6 + c4 * s6, c4 * c6 - s4 * c5 * s6, s4 * s5],
    ]
}

/// `angle` wrapped into `[−π, π]`.
fn wrap(angle: f64) -> f64 {
    angle - TAU * (angle / TAU).round()
}

/// (max-abs, sum of squares) of `a − b`.
fn joint_distance(a: &Joints, b: &Joints) -> (f64, f64) {
    let mut chebyshev = 0.0_f64;
    let mut squared = 0.0;
    for i in 0..NUM_JOINTS {
        let d = a[i] - b[i];
        chebyshev = chebyshev.max(d.abs());
        squared += d * d;
    }
    (chebyshev, squared)
}
