//! The `Backend` trait: where setpoints go and measured state comes from.
//!
//! The life cycle follows copper-rs tasks: everything that can fail slowly or
//! allocate happens in [`Backend::start`]; [`Backend::read`] and
//! [`Backend::write`] run once per control cycle and must be short,
//! allocation-free and non-blocking; [`Backend::stop`] runs once at the end.

use mimic_shm_types::{BackendCode, FaultCode, Joints, LinkSample};
use mimic_sim::{SimArm, SimConfig, SimFault};

/// What a backend measured at the start of a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measured {
    /// Joint positions, rad.
    pub joints: Joints,
    /// Joint velocities, rad/s.
    pub velocity: Joints,
}

/// A backend fault: small and `Copy`, so it can travel through the loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BackendFault {
    /// The daemon-level classification.
    pub code: FaultCode,
    /// The joint concerned, if any.
    pub joint: Option<u8>,
}

impl core::fmt::Display for BackendFault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.joint {
            Some(j) => write!(f, "{} on joint {}", self.code, j + 1),
            None => write!(f, "{}", self.code),
        }
    }
}

impl std::error::Error for BackendFault {}

/// A start-up failure (may allocate: it is not on the cycle path).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BackendStartError {
    /// The backend could not be brought up.
    #[error("backend {backend} failed to start: {reason}")]
    Failed {
        /// Which backend.
        backend: &'static str,
        /// Why, and what to do.
        reason: String,
    },
}

/// An arm the daemon can drive.
pub trait Backend {
    /// What kind of backend this is (published in every state sample).
    fn kind(&self) -> BackendCode;
    /// Short name for logs (`sim`, `udp`).
    fn name(&self) -> &'static str {
        self.kind().name()
    }
    /// Brings the backend up and returns the arm's initial state.
    fn start(&mut self) -> Result<Measured, BackendStartError>;
    /// Reads the measured state at the start of a cycle.
    fn read(&mut self) -> Result<Measured, BackendFault>;
    /// Sends this cycle's setpoint. `dt` is the control period.
    fn write(&mut self, setpoint: &Joints, dt: f64) -> Result<(), BackendFault>;
    /// Clears a latched backend fault (on the operator's reset), if the
    /// backend allows it.
    fn clear_fault(&mut self) -> Result<(), BackendFault>;
    /// Shuts the backend down (the arm is at rest by then).
    fn stop(&mut self);
    /// The link to the arm, for the state stream: counters, link state and
    /// the arm's status bits. Called once per cycle after [`Backend::write`],
    /// so it must be as cheap as the cycle methods (a copy of plain fields).
    /// `None` for a backend without a link (the sim), which publishes
    /// [`LinkSample::NONE`].
    fn link(&self) -> Option<LinkSample> {
        None
    }
}

/// The simulated RX90 as a backend: the servo model advances one period per
/// [`Backend::write`], so simulated time is exactly the loop's time.
#[derive(Debug)]
pub struct SimBackend {
    arm: SimArm,
}

impl SimBackend {
    /// A simulated arm with this configuration.
    pub fn new(config: SimConfig) -> Self {
        SimBackend {
            arm: SimArm::new(config),
        }
    }

    /// The simulated arm (for tests and fault injection).
    pub fn arm_mut(&mut self) -> &mut SimArm {
        &mut self.arm
    }

    fn fault(&self) -> Result<(), BackendFault> {
        match self.arm.fault() {
            SimFault::None => Ok(()),
            SimFault::FollowingError { joint } => Err(BackendFault {
                code: FaultCode::FollowingError,
                joint: Some(joint),
            }),
            SimFault::Injected => Err(BackendFault {
                code: FaultCode::Backend,
                joint: None,
            }),
        }
    }
}

impl Backend for SimBackend {
    fn kind(&self) -> BackendCode {
        BackendCode::Sim
    }

    fn start(&mut self) -> Result<Measured, BackendStartError> {
        Ok(Measured {
            joints: self.arm.measured(),
            velocity: self.arm.measured_velocity(),
        })
    }

    fn read(&mut self) -> Result<Measured, BackendFault> {
        self.fault()?;
        Ok(Measured {
            joints: self.arm.measured(),
            velocity: self.arm.measured_velocity(),
        })
    }

    fn write(&mut self, setpoint: &Joints, dt: f64) -> Result<(), BackendFault> {
        self.arm.step(setpoint, dt);
        self.fault()
    }

    fn clear_fault(&mut self) -> Result<(), BackendFault> {
        self.arm.clear_fault();
        self.fault()
    }

    fn stop(&mut self) {}
}
