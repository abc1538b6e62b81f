//! Independent check of a state-sample stream against the limits it carries.

use mimic_shm_types::{Mode, NUM_JOINTS, StateSample};

/// Relative slack on velocity, acceleration and jerk bounds (the daemon's
/// monitor uses the same).
pub const RELATIVE_TOLERANCE: f64 = 1e-6;
/// Absolute slack on position bounds, rad.
pub const POSITION_TOLERANCE: f64 = 1e-9;
/// Most violations an audit keeps (it counts the rest).
const MAX_KEPT_VIOLATIONS: usize = 20;

/// Checks every state sample it is shown against the limits the sample
/// carries: the setpoint inside the position range, `setpoint_vel` and
/// `setpoint_acc` inside the velocity and acceleration bounds, every value
/// finite, the mode never `faulted`; and, where consecutive cycles were
/// received, the finite differences of the setpoints (velocity from two,
/// acceleration from three, jerk from four consecutive samples) inside the
/// bounds to [`RELATIVE_TOLERANCE`] plus the rounding error of the
/// difference.
#[derive(Debug, Default)]
pub struct LimitAudit {
    /// The last samples of an unbroken run of consecutive cycles, newest last
    /// (at most 4).
    run: Vec<StateSample>,
    /// Samples checked.
    pub samples: u64,
    /// Velocity finite differences checked (pairs of consecutive cycles).
    pub velocity_differences: u64,
    /// Acceleration finite differences checked.
    pub acceleration_differences: u64,
    /// Jerk finite differences checked.
    pub jerk_differences: u64,
    /// Largest ratio of a checked value to its bound seen.
    pub worst_ratio: f64,
    violations: Vec<String>,
    violation_count: u64,
}

impl LimitAudit {
    /// An audit with nothing seen yet.
    pub fn new() -> Self {
        LimitAudit::default()
    }

    /// Forgets the history: the next sample starts a new run (use where the
    /// stream is allowed to restart, e.g. after a reset).
    pub fn restart(&mut self) {
        self.run.clear();
    }

    /// The violations found (the first few, with cycle, joint and values).
    pub fn violations(&self) -> &[String] {
        &self.violations
    }

    /// Total number of violations found.
    pub fn violation_count(&self) -> u64 {
        self.violation_count
    }

    /// One line: what was checked and the worst ratio to a bound.
    pub fn summary(&self) -> String {
        format!(
            "{} samples, {} velocity / {} acceleration / {} jerk differences checked, worst value/bound {:.6}, {} violations{}",
            self.samples,
            self.velocity_differences,
            self.acceleration_differences,
            self.jerk_differences,
            self.worst_ratio,
            self.violation_count,
            if self.violations.is_empty() {
                String::new()
            } else {
                format!(": {}", self.violations.join("; "))
            }
        )
    }

    fn violation(&mut self, text: String) {
        self.violation_count += 1;
        if self.violations.len() < MAX_KEPT_VIOLATIONS {
            self.violations.push(text);
        }
    }

    /// Checks `value` against `bound` with the relative tolerance plus `slack`.
    fn bounded(
        &mut self,
        what: &str,
        cycle: u64,
        joint: usize,
        value: f64,
        bound: f64,
        slack: f64,
    ) {
        if bound > 0.0 {
            self.worst_ratio = self.worst_ratio.max(value.abs() / bound);
        }
        if !value.is_finite() || value.abs() > bound * (1.0 + RELATIVE_TOLERANCE) + slack {
            self.violation(format!(
                "cycle {cycle} joint {}: {what} {value:.9} beyond {bound:.9}",
                joint + 1
            ));
        }
    }

    /// Checks one sample.
    pub fn observe(&mut self, s: &StateSample) {
        self.samples += 1;
        let l = s.limits;
        if s.mode() == Some(Mode::Faulted) {
            self.violation(format!(
                "cycle {}: mode faulted, fault {:?} joint {}",
                s.cycle,
                s.fault(),
                s.fault_joint
            ));
        }
        for j in 0..NUM_JOINTS {
            let p = s.setpoint[j];
            if !p.is_finite()
                || p < l.pos_min[j] - POSITION_TOLERANCE
                || p > l.pos_max[j] + POSITION_TOLERANCE
            {
                self.violation(format!(
                    "cycle {} joint {}: setpoint {p:.9} outside [{:.9}, {:.9}]",
                    s.cycle,
                    j + 1,
                    l.pos_min[j],
                    l.pos_max[j]
                ));
            }
            self.bounded("setpoint_vel", s.cycle, j, s.setpoint_vel[j], l.vel[j], 0.0);
            self.bounded("setpoint_acc", s.cycle, j, s.setpoint_acc[j], l.acc[j], 0.0);
        }

        let continues = self
            .run
            .last()
            .is_some_and(|prev| prev.cycle.checked_add(1) == Some(s.cycle));
        if !continues {
            self.run.clear();
        }
        if self.run.len() == 4 {
            self.run.remove(0);
        }
        self.run.push(*s);
        self.check_differences();
    }

    /// Finite differences over the current run of consecutive samples.
    fn check_differences(&mut self) {
        let n = self.run.len();
        if n < 2 {
            return;
        }
        let newest = self.run[n - 1];
        let dt = newest.period_s;
        let l = newest.limits;
        let cycle = newest.cycle;
        self.velocity_differences += 1;
        if n >= 3 {
            self.acceleration_differences += 1;
        }
        if n >= 4 {
            self.jerk_differences += 1;
        }
        for j in 0..NUM_JOINTS {
            // p(k) = setpoint k samples back from the newest.
            let mut back = [0.0; 4];
            for (k, b) in back.iter_mut().enumerate().take(n) {
                *b = self.run[n - 1 - k].setpoint[j];
            }
            let p = |k: usize| back[k];
            let scale = back.iter().fold(1.0, |m: f64, x| m.max(x.abs()));
            // Rounding of an order-k difference of values of size `scale`.
            let rounding = |k: i32| 16.0 * f64::EPSILON * scale / dt.powi(k);
            let v = (p(0) - p(1)) / dt;
            self.bounded("Δp/dt", cycle, j, v, l.vel[j], rounding(1));
            if n >= 3 {
                let a = (p(0) - 2.0 * p(1) + p(2)) / (dt * dt);
                self.bounded("Δ²p/dt²", cycle, j, a, l.acc[j], rounding(2));
            }
            if n >= 4 {
                let jerk = (p(0) - 3.0 * p(1) + 3.0 * p(2) - p(3)) / (dt * dt * dt);
                self.bounded("Δ³p/dt³", cycle, j, jerk, l.jerk[j], rounding(3));
            }
        }
    }
}
