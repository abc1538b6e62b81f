//! The library side of `mimic-tools`: what the `mimic` binary, its benches
//! and tests share.
//!
//! - [`recording`]: the MCAP format of a mimic recording, its writer and reader.
//! - [`plot`]: the figure `mimic plot` draws from a recording.
//! - [`marker`]: one camera frame to one marker observation, for `mimic track`
//!   and `mimic record`.

pub mod marker;
pub mod plot;
pub mod recording;

#[cfg(test)]
mod testutil;
