//! The independent limit monitor.
//!
//! It trusts nothing the generator reports about velocity or acceleration: it
//! sees only the stream of setpoint *positions* and differentiates them itself.
//! For a trajectory whose velocity, acceleration and jerk stay within bounds,
//! the backward differences `Δp/dt`, `Δ²p/dt²`, `Δ³p/dt³` of its samples are
//! averages of the continuous quantities (weighted by B-spline kernels), so
//! they obey the same bounds; a violation of a difference therefore proves a
//! violation of the stream. A relative tolerance of [`RELATIVE_TOLERANCE`]
//! absorbs floating-point rounding.

use mimic_shm_types::{FaultCode, Joints, LimitSet, NUM_JOINTS};

/// Relative slack on velocity, acceleration and jerk bounds.
pub const RELATIVE_TOLERANCE: f64 = 1e-6;
/// Absolute slack on position bounds, rad.
pub const POSITION_TOLERANCE: f64 = 1e-9;

/// A setpoint that would break a limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// Which limit.
    pub code: FaultCode,
    /// Which joint (0-based).
    pub joint: usize,
    /// The offending value (rad, rad/s, ...).
    pub value: f64,
    /// The bound.
    pub bound: f64,
}

impl core::fmt::Display for Violation {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "{} on joint {}: {:.6} beyond {:.6}",
            self.code,
            self.joint + 1,
            self.value,
            self.bound
        )
    }
}

/// Remembers the last accepted setpoints and checks each new one.
#[derive(Debug, Clone)]
pub struct LimitMonitor {
    limits: LimitSet,
    dt: f64,
    position: Joints,
    velocity: Joints,
    acceleration: Joints,
}

impl LimitMonitor {
    /// A monitor for `limits` at period `dt`, the arm at rest at `q`.
    pub fn new(limits: LimitSet, dt: f64, q: Joints) -> Self {
        LimitMonitor {
            limits,
            dt,
            position: q,
            velocity: [0.0; NUM_JOINTS],
            acceleration: [0.0; NUM_JOINTS],
        }
    }

    /// Forgets the history: the arm is at rest at `q` (after a reset).
    pub fn reset_to(&mut self, q: Joints) {
        self.position = q;
        self.velocity = [0.0; NUM_JOINTS];
        self.acceleration = [0.0; NUM_JOINTS];
    }

    /// Whether `next` would keep every finite-difference velocity,
    /// acceleration and jerk within `fraction` of its limit (and the position
    /// inside the range). Changes nothing.
    pub fn fits(&self, next: &Joints, fraction: f64) -> bool {
        let l = &self.limits;
        (0..NUM_JOINTS).all(|j| {
            let p = next[j];
            let v = (p - self.position[j]) / self.dt;
            let a = (v - self.velocity[j]) / self.dt;
            let jerk = (a - self.acceleration[j]) / self.dt;
            p.is_finite()
                && p >= l.pos_min[j]
                && p <= l.pos_max[j]
                && v.abs() <= fraction * l.vel[j]
                && a.abs() <= fraction * l.acc[j]
                && jerk.abs() <= fraction * l.jerk[j]
        })
    }

    /// Velocity and acceleration at `next` of the cubic through `next` and
    /// the last three setpoints: the state from which a Ruckig plan continues
    /// the stream without a step in its finite differences. (For samples of
    /// a cubic, the backward differences are `v - a·dt/2 + j·dt²/6`, `a - j·dt`
    /// and `j`; this inverts them.)
    pub fn continuation(&self, next: &Joints) -> (Joints, Joints) {
        let dt = self.dt;
        let mut v = [0.0; NUM_JOINTS];
        let mut a = [0.0; NUM_JOINTS];
        for j in 0..NUM_JOINTS {
            let vf = (next[j] - self.position[j]) / dt;
            let af = (vf - self.velocity[j]) / dt;
            let jf = (af - self.acceleration[j]) / dt;
            a[j] = af + jf * dt;
            v[j] = vf + af * dt / 2.0 + jf * dt * dt / 3.0;
        }
        (v, a)
    }

    /// Records `next` as sent without checking it (the fault reaction's last
    /// resort: see `Controller::end_cycle`).
    pub fn accept(&mut self, next: &Joints) {
        for (j, &p) in next.iter().enumerate() {
            let v = (p - self.position[j]) / self.dt;
            self.acceleration[j] = (v - self.velocity[j]) / self.dt;
            self.velocity[j] = v;
        }
        self.position = *next;
    }

    /// Checks `next` against the history; on success it becomes the newest
    /// accepted setpoint, on a violation the history is unchanged.
    pub fn check(&mut self, next: &Joints) -> Result<(), Violation> {
        let l = &self.limits;
        let mut v = [0.0; NUM_JOINTS];
        let mut a = [0.0; NUM_JOINTS];
        for j in 0..NUM_JOINTS {
            let p = next[j];
            if !p.is_finite() {
                return Err(Violation {
                    code: FaultCode::NonFinite,
                    joint: j,
                    value: p,
                    bound: 0.0,
                });
            }
            if p < l.pos_min[j] - POSITION_TOLERANCE || p > l.pos_max[j] + POSITION_TOLERANCE {
                let bound = if p < l.pos_min[j] {
                    l.pos_min[j]
                } else {
                    l.pos_max[j]
                };
                return Err(Violation {
                    code: FaultCode::PositionLimit,
                    joint: j,
                    value: p,
                    bound,
                });
            }
            v[j] = (p - self.position[j]) / self.dt;
            a[j] = (v[j] - self.velocity[j]) / self.dt;
            let jerk = (a[j] - self.acceleration[j]) / self.dt;
            for (code, value, bound) in [
                (FaultCode::VelocityLimit, v[j], l.vel[j]),
                (FaultCode::AccelerationLimit, a[j], l.acc[j]),
                (FaultCode::JerkLimit, jerk, l.jerk[j]),
            ] {
                if value.abs() > bound * (1.0 + RELATIVE_TOLERANCE) {
                    return Err(Violation {
                        code,
                        joint: j,
                        value,
                        bound,
                    });
                }
            }
        }
        self.position = *next;
        self.velocity = v;
        self.acceleration = a;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> LimitSet {
        LimitSet {
            pos_min: [-1.0; 6],
            pos_max: [1.0; 6],
            vel: [1.0; 6],
            acc: [10.0; 6],
            jerk: [1000.0; 6],
        }
    }

    #[test]
    fn catches_each_kind_of_violation() {
        let dt = 0.001;
        let mut m = LimitMonitor::new(limits(), dt, [0.0; 6]);
        let mut q = [0.0; 6];
        q[2] = 1.5;
        assert_eq!(m.check(&q).unwrap_err().code, FaultCode::PositionLimit);
        q[2] = 0.01; // 10 rad/s in one step
        assert_eq!(m.check(&q).unwrap_err().code, FaultCode::VelocityLimit);
        q[2] = 1e-6; // 1 mrad/s from rest in one step: a = 1 rad/s^2 fine, jerk 1000 fine
        m.check(&q).unwrap();
        q[2] = f64::NAN;
        assert_eq!(m.check(&q).unwrap_err().code, FaultCode::NonFinite);
        let mut m = LimitMonitor::new(limits(), dt, [0.0; 6]);
        let mut q = [0.0; 6];
        q[0] = 2e-6; // a = 2 rad/s^2 from rest: jerk 2000 > 1000
        let e = m.check(&q).unwrap_err();
        assert_eq!((e.code, e.joint), (FaultCode::JerkLimit, 0));
    }

    #[test]
    fn a_violation_leaves_the_history_unchanged() {
        let mut m = LimitMonitor::new(limits(), 0.001, [0.0; 6]);
        assert!(m.check(&[0.5; 6]).is_err());
        m.check(&[1e-7; 6]).unwrap();
    }
}
