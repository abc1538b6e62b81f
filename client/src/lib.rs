//! A client of `mimicd`: everything a program needs to command a running
//! daemon and read its streams over iceoryx2 shared memory, and nothing of
//! the daemon itself (this crate depends on `mimic_shm_types` and iceoryx2
//! only).
//!
//! - [`Client`]: commands, their replies, the state stream and the goal
//!   events of one daemon (see [`client`]).
//! - [`streams`]: the latest scene and configuration, the journal a recorder
//!   reads, the camera frames.
//! - [`contract`]: the node names, wake-up event ids and port settings the
//!   daemon and its clients share; the daemon builds its services from them.
//! - [`liveness`]: whether a live daemon serves a prefix.
//!
//! ```no_run
//! use std::time::Duration;
//! use mimic_client::Client;
//! use mimic_shm_types::CommandRequest;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut client = Client::connect("mimic")?;
//! let req = CommandRequest::plane_move(client.next_request_id(), 2.0, &[[0.6, 0.1]])?;
//! let reply = client.request(&req, Duration::from_secs(1))?;
//! reply.outcome()?;
//! let end = client.wait_goal_end(reply.goal_id, Duration::from_secs(10))?;
//! println!("goal {} ended: {:?}", end.goal_id, end.kind());
//! # Ok(())
//! # }
//! ```
#![deny(missing_docs)]

pub mod client;
pub mod contract;
mod error;
pub mod liveness;
pub mod streams;

pub use client::Client;
pub use error::ClientError;
