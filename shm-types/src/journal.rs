//! The daemon's journal: what a recorder needs to reproduce a run.
//!
//! `<prefix>/journal/state` carries every [`crate::StateSample`], and
//! `<prefix>/journal/events` every [`crate::GoalEvent`], like `<prefix>/state`
//! and `<prefix>/goal_events` but without overflow: a subscriber whose buffer is
//! full holds the daemon back under the virtual clock (for up to a bounded
//! time) and loses samples under the real-time clock, never silently: the
//! cycle numbers show the gap. `<prefix>/journal/commands` carries every
//! command the loop handled, as it saw it, with its reply ([`CommandRecord`]).
//! `<prefix>/config` keeps the daemon's effective configuration
//! ([`ConfigSample`]) for subscribers that join later.

use crate::{CommandReply, CommandRequest, Header};
use iceoryx2::prelude::ZeroCopySend;

/// One command as the control loop handled it.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("mimic::CommandRecord.v3")]
#[repr(C)]
pub struct CommandRecord {
    /// Magic and version.
    pub header: Header,
    /// Position of the command in the order the loop handled them, from 0.
    pub sequence: u64,
    /// The reply; its `cycle` is the cycle the command took effect (or was
    /// rejected) at.
    pub reply: CommandReply,
    /// The request, copied out of shared memory before it was validated.
    pub request: CommandRequest,
}

/// Largest configuration text [`ConfigSample`] carries, bytes.
pub const MAX_CONFIG_TEXT: usize = 16 * 1024;

/// The daemon's effective configuration as TOML text.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("mimic::ConfigSample.v3")]
#[repr(C)]
pub struct ConfigSample {
    /// Magic and version.
    pub header: Header,
    /// Valid bytes in `text`.
    pub len: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// UTF-8 TOML text, `len` bytes, the rest zero.
    pub text: [u8; MAX_CONFIG_TEXT],
}

const _: () = assert!(core::mem::align_of::<CommandRecord>() == 8);
const _: () = assert!(
    core::mem::size_of::<CommandRecord>()
        == 16 + core::mem::size_of::<CommandReply>() + core::mem::size_of::<CommandRequest>()
);
const _: () = assert!(core::mem::size_of::<ConfigSample>() == 16 + MAX_CONFIG_TEXT);

impl ConfigSample {
    /// `text` as a sample; `None` when it is longer than [`MAX_CONFIG_TEXT`].
    pub fn new(text: &str) -> Option<Self> {
        let bytes = text.as_bytes();
        if bytes.len() > MAX_CONFIG_TEXT {
            return None;
        }
        let mut sample = ConfigSample {
            header: Header::CURRENT,
            len: bytes.len() as u32,
            reserved: 0,
            text: [0; MAX_CONFIG_TEXT],
        };
        sample.text[..bytes.len()].copy_from_slice(bytes);
        Some(sample)
    }

    /// The text, or `None` when a peer's `len` or bytes are not valid.
    pub fn text(&self) -> Option<&str> {
        let len = self.len as usize;
        if len > MAX_CONFIG_TEXT {
            return None;
        }
        core::str::from_utf8(&self.text[..len]).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_text_round_trips_and_rejects_bad_lengths() {
        let s = ConfigSample::new("rate_hz = 1000\n").unwrap();
        assert_eq!(s.text(), Some("rate_hz = 1000\n"));
        let mut bad = s;
        bad.len = u32::MAX;
        assert_eq!(bad.text(), None);
        assert!(ConfigSample::new(&"x".repeat(MAX_CONFIG_TEXT + 1)).is_none());
    }
}
