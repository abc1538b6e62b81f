//! `mimicd`, the deterministic fixed-rate control daemon of mimic, as a library.
//!
//! Where to start reading: [`controller::Controller`] is one control cycle
//! (state machine, goal sampling, smoothing, limit monitor, backend write)
//! with no IPC and no clock; [`runtime`] wraps it in the loop that talks to
//! shared memory and keeps time. Its clients (the CLI, the tests, the
//! learner) talk to it through the `mimic-client` crate, whose `contract`
//! module holds the names and port settings both sides build on.
//!
//! ```
//! use mimic_daemon::backend::{Backend, SimBackend};
//! use mimic_config::DaemonConfig;
//! use mimic_daemon::controller::Controller;
//! use mimic_shm_types::{CommandRequest, Mode};
//!
//! // A controller over the simulated arm, driven in-process, cycle by cycle.
//! let config = DaemonConfig::default();
//! let mut backend = SimBackend::new(config.sim);
//! let initial = backend.start().unwrap();
//! let mut controller = Controller::new(&config, backend, initial);
//! let request = CommandRequest::plane_move(1, 1.0, &[[0.70, 0.10]]).unwrap();
//! controller.begin_cycle();
//! assert!(controller.handle_command(&request).outcome().is_ok());
//! controller.end_cycle();
//! while controller.mode() == Mode::Moving {
//!     controller.begin_cycle();
//!     controller.end_cycle();
//! }
//! let ee = controller.sample().ee;
//! assert!((ee[0] - 0.70).abs() < 1e-4 && (ee[1] - 0.10).abs() < 1e-4);
//! ```
#![deny(missing_docs)]

pub mod backend;
pub mod bridge;
pub mod camera;
pub mod clock;
pub mod controller;
pub mod events;
pub mod generator;
pub mod intake;
pub mod ipc;
mod ipc_setup;
pub mod monitor;
pub mod replay;
pub mod runtime;
pub mod udp_backend;
