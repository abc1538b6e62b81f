//! The MCAP format of a mimic recording: what [`RecordingWriter`] writes and
//! [`Recording::read`] reads back.
//!
//! A recording is an MCAP file (profile `mimic`, LZ4-compressed chunks) whose
//! messages are JSON (message encoding `json`) described by JSON Schemas
//! (schema encoding `jsonschema`), so that Foxglove and other MCAP viewers open
//! it as it is. Its channels:
//!
//! | topic | schema | one message per |
//! |---|---|---|
//! | `/mimic/state` | `mimic.StateSample` | control cycle ([`mimic_shm_types::StateSample`]) |
//! | `/mimic/commands` | `mimic.CommandRecord` | command the loop handled ([`mimic_shm_types::CommandRecord`]) |
//! | `/mimic/goal_events` | `mimic.GoalEvent` | goal started, finished, aborted ([`mimic_shm_types::GoalEvent`]) |
//! | `/mimic/scene` | `mimic.SceneSample` | scene revision ([`mimic_shm_types::SceneSample`]) |
//! | `/mimic/markers` | `mimic.MarkerObservation` | camera frame: where the marker was seen ([`MarkerRecord`]) |
//! | `/mimic/camera` | `foxglove.CompressedImage` | camera frame as PNG (only when recorded with images) |
//!
//! Log time and publish time of every message are its control time,
//! `cycle * period`, in nanoseconds. Two metadata records: `mimicd` (written
//! first: the daemon's configuration TOML, the prefix, the contract version
//! and the format of this file, [`RecordingInfo`]) and `recording` (written
//! last: counts and the data the recorder lost, [`RecorderCounters`]). A file
//! without the `recording` record was not finalised.
//!
//! Floats are JSON numbers in their shortest round-trip form, so every finite
//! value reads back bit-exactly; NaN and the infinities, which JSON has no
//! numbers for, are the strings `"NaN"`, `"Infinity"` and `"-Infinity"` (a NaN
//! with other bits `"NaN(0x...)"`). Codes travel as numbers (`mode_code`,
//! `kind_code`, ...) beside their names (`mode`, `kind`, ...) for people; the
//! codes are what is read back.

mod num;
mod reader;
mod schema;
mod writer;

use std::collections::BTreeMap;

pub use reader::Recording;
pub use schema::{CHANNELS, ChannelSpec, schema_json};
pub use writer::{RecordingWriter, WriteSummary, decode_png, encode_png};

/// Topic of the state samples.
pub const TOPIC_STATE: &str = "/mimic/state";
/// Topic of the command records.
pub const TOPIC_COMMANDS: &str = "/mimic/commands";
/// Topic of the goal events.
pub const TOPIC_GOAL_EVENTS: &str = "/mimic/goal_events";
/// Topic of the scene revisions.
pub const TOPIC_SCENE: &str = "/mimic/scene";
/// Topic of the marker observations.
pub const TOPIC_MARKERS: &str = "/mimic/markers";
/// Topic of the camera images.
pub const TOPIC_CAMERA: &str = "/mimic/camera";

/// MCAP profile of a mimic recording.
pub const PROFILE: &str = "mimic";
/// Version of the recording format (the JSON shapes and metadata), bumped on
/// any change a reader would notice.
pub const FORMAT_VERSION: u32 = 1;
/// Name of the metadata record written first.
pub const METADATA_DAEMON: &str = "mimicd";
/// Name of the metadata record written last.
pub const METADATA_RECORDING: &str = "recording";
/// `frame_id` of the camera images.
pub const CAMERA_FRAME_ID: &str = "camera";

/// Where the marker was seen in one camera frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerRecord {
    /// Frame number since the daemon started.
    pub frame: u64,
    /// Control cycle the frame was taken at.
    pub cycle: u64,
    /// Control time the frame was taken at, seconds.
    pub time_s: f64,
    /// Whether the marker was found.
    pub found: bool,
    /// Marker centre, u (right), pixels; `None` when not found.
    pub u: Option<f64>,
    /// Marker centre, v (down), pixels; `None` when not found.
    pub v: Option<f64>,
    /// Why (not) found, a stable lower-case name (`found`, `visible`,
    /// `occluded`, `not_found`, ...).
    pub status: String,
    /// Marker pixels counted in the image; `None` for a fast-mode (point)
    /// frame, which has no image.
    pub pixels: Option<u64>,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Revision of the scene the frame shows.
    pub scene_revision: u64,
}

/// What the `mimicd` metadata record holds: where a recording came from.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingInfo {
    /// Service prefix of the daemon.
    pub prefix: String,
    /// The daemon's effective configuration, TOML.
    pub config_toml: String,
    /// Control period, seconds (log times are `cycle * period_s`).
    pub period_s: f64,
    /// Wire-contract version of the daemon ([`mimic_shm_types::VERSION`] when
    /// written by this build).
    pub contract_version: u32,
}

impl RecordingInfo {
    /// Info for a recording of this build's contract version.
    pub fn new(prefix: &str, config_toml: &str, period_s: f64) -> Self {
        RecordingInfo {
            prefix: prefix.to_owned(),
            config_toml: config_toml.to_owned(),
            period_s,
            contract_version: mimic_shm_types::VERSION,
        }
    }
}

/// Why the recorder stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndReason {
    /// The requested control time was recorded.
    Duration,
    /// SIGINT (Ctrl-C).
    Interrupted,
    /// The daemon went away.
    DaemonGone,
    /// Writing failed (the file is finalised as far as possible).
    WriteError,
    /// The writer was finished without a reason (a program using the API).
    Finished,
}

impl EndReason {
    /// Stable lower-case name, as stored in the metadata.
    pub const fn name(self) -> &'static str {
        match self {
            EndReason::Duration => "duration",
            EndReason::Interrupted => "interrupted",
            EndReason::DaemonGone => "daemon_gone",
            EndReason::WriteError => "write_error",
            EndReason::Finished => "finished",
        }
    }

    /// The reason named `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        [
            EndReason::Duration,
            EndReason::Interrupted,
            EndReason::DaemonGone,
            EndReason::WriteError,
            EndReason::Finished,
        ]
        .into_iter()
        .find(|r| r.name() == name)
    }
}

/// The recorder's account of what it lost, stored in the `recording` metadata.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecorderCounters {
    /// State samples missing between the first and the last recorded cycle
    /// (gaps in the cycle numbers).
    pub lost_states: u64,
    /// Camera frames missing (gaps in the frame numbers).
    pub lost_frames: u64,
    /// Messages the recorder itself dropped because its queue to the writer
    /// was full (the disk was too slow).
    pub dropped: u64,
    /// Camera images not stored as PNG because the image queue was full (their
    /// marker observations are stored).
    pub dropped_images: u64,
    /// Why the recording ended.
    pub ended_by: EndReason,
}

impl RecorderCounters {
    /// No loss, ended by `ended_by`.
    pub const fn clean(ended_by: EndReason) -> Self {
        RecorderCounters {
            lost_states: 0,
            lost_frames: 0,
            dropped: 0,
            dropped_images: 0,
            ended_by,
        }
    }

    /// True if anything was lost.
    pub const fn lost_data(&self) -> bool {
        self.lost_states > 0 || self.lost_frames > 0 || self.dropped > 0 || self.dropped_images > 0
    }
}

/// Failures of writing or reading a recording.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordingError {
    /// A file could not be created, opened, read or written.
    #[error("{what} {path}: {source}")]
    Io {
        /// What was being done ("cannot create", "cannot read").
        what: &'static str,
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// The MCAP layer failed (a damaged or truncated file, a full disk).
    #[error("{what}: {source}")]
    Mcap {
        /// What was being done.
        what: String,
        /// The MCAP library's error.
        source: mcap::McapError,
    },
    /// A message does not decode.
    #[error("message {index} on channel {topic} is malformed: {reason}")]
    Malformed {
        /// The channel.
        topic: String,
        /// 0-based position of the message on its channel.
        index: u64,
        /// What is wrong.
        reason: String,
    },
    /// A known channel with an unexpected schema or encoding.
    #[error(
        "channel {topic} has {field} '{found}', expected '{expected}': the file was not written by this version of mimic"
    )]
    WrongChannel {
        /// The channel.
        topic: String,
        /// Which property differs.
        field: &'static str,
        /// What the file has.
        found: String,
        /// What this reader expects.
        expected: &'static str,
    },
    /// A metadata record is missing or malformed.
    #[error("metadata record '{name}': {reason}")]
    Metadata {
        /// The record's name.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A message could not be encoded.
    #[error("encoding a message for {topic}: {reason}")]
    Encode {
        /// The channel.
        topic: &'static str,
        /// Why.
        reason: String,
    },
}

impl RecordingError {
    pub(crate) fn mcap(what: impl Into<String>, source: mcap::McapError) -> Self {
        RecordingError::Mcap {
            what: what.into(),
            source,
        }
    }
}

/// `cycle * period_s` in nanoseconds, the log time of every message.
pub fn log_time_ns(cycle: u64, period_s: f64) -> u64 {
    let ns = (cycle as f64 * period_s * 1e9).round();
    if ns.is_finite() && ns >= 0.0 {
        // Saturates above u64::MAX (an absurd period): still monotonic.
        ns as u64
    } else {
        0
    }
}

/// The metadata of the `recording` record.
pub(crate) fn counters_metadata(
    counters: &RecorderCounters,
    summary: &WriteSummary,
) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    let mut put = |k: &str, v: String| {
        m.insert(k.to_owned(), v);
    };
    put("complete", "true".into());
    put("ended_by", counters.ended_by.name().into());
    put("lost_states", counters.lost_states.to_string());
    put("lost_frames", counters.lost_frames.to_string());
    put("dropped", counters.dropped.to_string());
    put("dropped_images", counters.dropped_images.to_string());
    put("states", summary.states.to_string());
    put("commands", summary.commands.to_string());
    put("events", summary.events.to_string());
    put("scenes", summary.scenes.to_string());
    put("markers", summary.markers.to_string());
    put("images", summary.images.to_string());
    put(
        "first_cycle",
        summary.first_cycle.map_or(String::new(), |c| c.to_string()),
    );
    put(
        "last_cycle",
        summary.last_cycle.map_or(String::new(), |c| c.to_string()),
    );
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_time_is_control_time() {
        assert_eq!(log_time_ns(0, 0.001), 0);
        assert_eq!(log_time_ns(1, 0.001), 1_000_000);
        assert_eq!(log_time_ns(123_456_789, 0.001), 123_456_789_000_000);
        assert_eq!(log_time_ns(3, 1.0 / 300.0), 10_000_000);
        assert_eq!(log_time_ns(5, f64::NAN), 0);
    }

    #[test]
    fn end_reasons_round_trip_their_names() {
        for r in [
            EndReason::Duration,
            EndReason::Interrupted,
            EndReason::DaemonGone,
            EndReason::WriteError,
            EndReason::Finished,
        ] {
            assert_eq!(EndReason::from_name(r.name()), Some(r));
        }
        assert_eq!(EndReason::from_name("x"), None);
    }
}
