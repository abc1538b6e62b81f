//! Service names. Every name starts with a prefix (default [`DEFAULT_PREFIX`])
//! so that several daemons and test runs coexist on one machine.

/// The default service prefix.
pub const DEFAULT_PREFIX: &str = "mimic";

/// Request-response: [`crate::CommandRequest`] -> [`crate::CommandReply`].
pub const COMMAND: &str = "command";
/// Publish-subscribe: one [`crate::StateSample`] per control cycle.
pub const STATE: &str = "state";
/// Publish-subscribe: [`crate::GoalEvent`]s.
pub const GOAL_EVENTS: &str = "goal_events";
/// Event: notified when a goal event is published, so waiting clients sleep.
pub const WAKE: &str = "wake";
/// Publish-subscribe: [`crate::SceneSample`] whenever the scene changes (the
/// latest is kept for late subscribers).
pub const SCENE: &str = "scene";
/// Publish-subscribe: camera frames, a [`crate::FrameHeader`] user header over
/// a byte slice of pixels. Without overflow: see [`crate::journal`].
pub const CAMERA: &str = "camera";
/// Publish-subscribe: [`crate::ConfigSample`], the effective configuration
/// (kept for late subscribers).
pub const CONFIG: &str = "config";
/// Publish-subscribe without overflow: every [`crate::StateSample`].
pub const JOURNAL_STATE: &str = "journal/state";
/// Publish-subscribe without overflow: every [`crate::GoalEvent`].
pub const JOURNAL_EVENTS: &str = "journal/events";
/// Publish-subscribe without overflow: every [`crate::CommandRecord`].
pub const JOURNAL_COMMANDS: &str = "journal/commands";

/// Largest prefix length accepted (iceoryx2 service names are bounded).
pub const MAX_PREFIX_LEN: usize = 128;

/// `<prefix>/<service>`.
pub fn name(prefix: &str, service: &str) -> String {
    format!("{prefix}/{service}")
}

/// Checks a prefix: non-empty, at most [`MAX_PREFIX_LEN`] bytes, ASCII
/// letters, digits, `_`, `-`, `.` and `/` only, not starting or ending in `/`.
pub fn check_prefix(prefix: &str) -> Result<(), &'static str> {
    if prefix.is_empty() {
        return Err("the prefix is empty");
    }
    if prefix.len() > MAX_PREFIX_LEN {
        return Err("the prefix is longer than 128 bytes");
    }
    if prefix.starts_with('/') || prefix.ends_with('/') {
        return Err("the prefix must not start or end with '/'");
    }
    if !prefix
        .bytes()
        .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.' | b'/'))
    {
        return Err("the prefix may hold only ASCII letters, digits, '_', '-', '.' and '/'");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixes() {
        assert_eq!(name("mimic", STATE), "mimic/state");
        assert!(check_prefix("mimic").is_ok());
        assert!(check_prefix("test-1.a/b").is_ok());
        assert!(check_prefix("").is_err());
        assert!(check_prefix("/x").is_err());
        assert!(check_prefix("a b").is_err());
    }
}
