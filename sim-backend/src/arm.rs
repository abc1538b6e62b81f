//! The whole simulated arm: kinematics, limits, plane and servo, with faults.

use crate::pose::Pose;
use crate::{EePlane, JointLimits, Joints, Kinematics, ServoModel, SimConfig, SimConfigError};

/// The simulated drive's fault state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimFault {
    /// No fault: the servo follows the setpoint.
    None,
    /// `|setpoint − measured|` exceeded the following-error limit on this joint
    /// (0-based), or its setpoint was not a finite number.
    FollowingError {
        /// Joint index, 0-based.
        joint: u8,
    },
    /// A fault injected by [`SimArm::inject_fault`] (tests, fault drills).
    Injected,
}

/// Whole simulated arm, in-process, deterministic, allocation-free per step.
///
/// While a fault is set the drives are off and the brakes hold: measured joints
/// stay where they were with zero velocity and setpoints are ignored until
/// [`SimArm::clear_fault`] or [`SimArm::reset_to`].
#[derive(Debug, Clone)]
pub struct SimArm {
    config: SimConfig,
    kinematics: Kinematics,
    servo: ServoModel,
    fault: SimFault,
}

impl SimArm {
    /// An arm at rest at `config.initial_joints`. Does not validate: a configuration
    /// read from a file should go through [`SimArm::try_new`] (an invalid servo
    /// simply does not move; nothing panics).
    pub fn new(config: SimConfig) -> Self {
        Self {
            config,
            kinematics: Kinematics::new(config.geometry),
            servo: ServoModel::new(config.servo, config.initial_joints),
            fault: SimFault::None,
        }
    }

    /// [`SimArm::new`] after [`SimConfig::validate`].
    pub fn try_new(config: SimConfig) -> Result<Self, SimConfigError> {
        config.validate()?;
        Ok(Self::new(config))
    }

    /// The configuration the arm was built from.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Advances the servo by `dt` seconds towards `setpoint`, then sets a
    /// [`SimFault::FollowingError`] when `|setpoint − measured|` exceeds the limit on
    /// any joint (the lowest such joint is reported; a non-finite setpoint trips
    /// before moving). Does nothing while a fault is set, or when `dt` is not finite
    /// and positive.
    pub fn step(&mut self, setpoint: &Joints, dt: f64) {
        if self.fault != SimFault::None || !(dt > 0.0 && dt.is_finite()) {
            return;
        }
        if let Some(joint) = setpoint.iter().position(|v| !v.is_finite()) {
            self.trip(joint);
            return;
        }
        self.servo.step(setpoint, dt);
        if let Some(joint) = self.servo.following_error_joint(setpoint) {
            self.trip(joint);
        }
    }

    fn trip(&mut self, joint: usize) {
        self.servo.hold();
        // A joint index always fits: there are six.
        self.fault = SimFault::FollowingError {
            joint: u8::try_from(joint).unwrap_or(u8::MAX),
        };
    }

    /// Measured joint positions, radians.
    pub fn measured(&self) -> Joints {
        self.servo.position()
    }

    /// Measured joint velocities, rad/s.
    pub fn measured_velocity(&self) -> Joints {
        self.servo.velocity()
    }

    /// The current fault, [`SimFault::None`] when healthy.
    pub fn fault(&self) -> SimFault {
        self.fault
    }

    /// Sets [`SimFault::Injected`] (unless another fault is already set) and holds.
    pub fn inject_fault(&mut self) {
        if self.fault == SimFault::None {
            self.fault = SimFault::Injected;
        }
        self.servo.hold();
    }

    /// Clears any fault; the arm follows setpoints again from where it stands.
    pub fn clear_fault(&mut self) {
        self.fault = SimFault::None;
    }

    /// The arm's kinematics.
    pub fn kinematics(&self) -> &Kinematics {
        &self.kinematics
    }

    /// The arm's joint ranges.
    pub fn limits(&self) -> &JointLimits {
        &self.config.limits
    }

    /// The working plane.
    pub fn plane(&self) -> &EePlane {
        &self.config.plane
    }

    /// Flange pose of the measured joints, base frame.
    pub fn ee_pose(&self) -> Pose {
        self.kinematics.forward(&self.servo.position())
    }

    /// Flange position of the measured joints, base frame, metres.
    pub fn ee_position(&self) -> [f64; 3] {
        self.ee_pose().translation
    }

    /// Puts the joints at `q` moving at `v`, healthy: the state a recording
    /// shows (measured positions and velocities), so that a replay continues
    /// bit for bit where the recorded arm was.
    pub fn set_state(&mut self, q: &Joints, v: &Joints) {
        self.servo.set_state(*q, *v);
        self.fault = SimFault::None;
    }

    /// Puts the arm at rest at `q` and clears any fault.
    pub fn reset_to(&mut self, q: &Joints) {
        self.servo.reset_to(*q);
        self.fault = SimFault::None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::NUM_JOINTS;

    #[test]
    fn starts_at_rest_at_the_initial_joints() {
        let arm = SimArm::new(SimConfig::default());
        assert_eq!(arm.measured(), SimConfig::default().initial_joints);
        assert_eq!(arm.measured_velocity(), [0.0; NUM_JOINTS]);
        assert_eq!(arm.fault(), SimFault::None);
        let p = arm.ee_position();
        assert!(
            (p[0] - 0.65).abs() < 1e-12
                && p[1].abs() < 1e-12
                && (p[2] - arm.plane().z()).abs() < 1e-12
        );
    }

    #[test]
    fn follows_a_slow_ramp_without_fault() {
        let mut arm = SimArm::new(SimConfig::default());
        let start = arm.measured();
        let dt = 0.001;
        let mut sp = start;
        for k in 1..=1000 {
            let t = k as f64 * dt;
            sp = start;
            sp[0] += 0.5 * t;
            sp[5] -= 2.0 * t;
            arm.step(&sp, dt);
            assert_eq!(arm.fault(), SimFault::None, "cycle {k}");
        }
        for _ in 0..500 {
            arm.step(&sp, dt);
        }
        for i in 0..NUM_JOINTS {
            assert!((arm.measured()[i] - sp[i]).abs() < 1e-6);
        }
    }

    #[test]
    fn setpoint_jump_trips_a_following_error_and_holds() {
        let mut arm = SimArm::new(SimConfig::default());
        let mut sp = arm.measured();
        sp[2] += 0.5;
        arm.step(&sp, 0.001);
        assert_eq!(arm.fault(), SimFault::FollowingError { joint: 2 });
        assert_eq!(arm.measured_velocity(), [0.0; NUM_JOINTS]);
        let held = arm.measured();
        arm.step(&sp, 0.001);
        assert_eq!(arm.measured(), held);
        arm.clear_fault();
        let mut near = held;
        near[2] += 0.01;
        arm.step(&near, 0.001);
        assert_eq!(arm.fault(), SimFault::None);
        assert_ne!(arm.measured(), held);
    }

    #[test]
    fn lowest_joint_is_reported_and_nan_trips() {
        let mut arm = SimArm::new(SimConfig::default());
        let mut sp = arm.measured();
        sp[4] += 1.0;
        sp[1] -= 1.0;
        arm.step(&sp, 0.001);
        assert_eq!(arm.fault(), SimFault::FollowingError { joint: 1 });
        let mut arm = SimArm::new(SimConfig::default());
        let before = arm.measured();
        let mut sp = before;
        sp[5] = f64::NAN;
        arm.step(&sp, 0.001);
        assert_eq!(arm.fault(), SimFault::FollowingError { joint: 5 });
        assert_eq!(arm.measured(), before);
    }

    #[test]
    fn injected_fault_holds_until_cleared_and_reset_clears() {
        let mut arm = SimArm::new(SimConfig::default());
        let mut sp = arm.measured();
        sp[0] += 0.1;
        arm.step(&sp, 0.001);
        arm.inject_fault();
        assert_eq!(arm.fault(), SimFault::Injected);
        let held = arm.measured();
        arm.step(&sp, 0.001);
        assert_eq!(arm.measured(), held);
        assert_eq!(arm.measured_velocity(), [0.0; NUM_JOINTS]);
        arm.reset_to(&[0.0; NUM_JOINTS]);
        assert_eq!(arm.fault(), SimFault::None);
        assert_eq!(arm.measured(), [0.0; NUM_JOINTS]);
        assert!((arm.ee_position()[2] - 1.405).abs() < 1e-12);
    }

    #[test]
    fn same_inputs_give_bit_identical_runs() {
        let run = || {
            let mut arm = SimArm::new(SimConfig::default());
            let start = arm.measured();
            let mut trace = Vec::new();
            for k in 0..2000 {
                let t = k as f64 * 0.001;
                let mut sp = start;
                for (i, v) in sp.iter_mut().enumerate() {
                    *v += 0.05 * (t * (i + 1) as f64).sin();
                }
                arm.step(&sp, 0.001);
                trace.push((arm.measured(), arm.measured_velocity()));
            }
            trace
        };
        let (a, b) = (run(), run());
        assert!(a.iter().zip(&b).all(|(x, y)| {
            x.0.iter()
                .zip(&y.0)
                .all(|(p, q)| p.to_bits() == q.to_bits())
                && x.1
                    .iter()
                    .zip(&y.1)
                    .all(|(p, q)| p.to_bits() == q.to_bits())
        }));
    }

    #[test]
    fn try_new_rejects_invalid_config() {
        let mut c = SimConfig::default();
        c.servo.bandwidth_hz = 0.0;
        assert!(SimArm::try_new(c).is_err());
        assert!(SimArm::try_new(SimConfig::default()).is_ok());
    }
}
