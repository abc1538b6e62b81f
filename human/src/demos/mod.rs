//! Demonstrations: recorded (or synthetic) human movements as the learner reads
//! them, the CSV files they live in, and the segmentation of continuous
//! recordings into single movements.
//!
//! - [`PointDemo`]: one point moving in 2D or 3D (a hand, a pen tip).
//! - [`ChainDemo`]: several named joints moving together (shoulder, elbow, wrist).
//! - [`DemoSet`]: a file's worth of either kind.
//! - [`ConstraintTable`]: named constraint values per demo (obstacle position,
//!   object size, …).
//! - [`gaps`]: tracker drop-outs (missing positions): short gaps filled, long
//!   ones cut out, with a [`GapReport`] of what was done.
//! - [`segment`]: cut continuous recordings at minima of speed.
//!
//! # CSV formats (version 1)
//! Plain comma-separated text, UTF-8, one header line naming the columns, then one
//! row per sample. Fields may be quoted with `"` (a `""` inside a quoted field is
//! one `"`); spaces around unquoted fields are ignored; empty lines and lines whose
//! first character is `#` are comments (synthetic files say so there).
//!
//! | file | columns |
//! |---|---|
//! | points | `demo,t,x,y` (2D) or `demo,t,x,y,z` (3D) |
//! | chains | `demo,t,joint,x,y,z` |
//! | constraints | `demo,<name>,<name>…`, one row per demo |
//!
//! - `demo` may also be called `clip`; an optional `frame` column (a 0-based,
//!   increasing integer) may stand anywhere. Columns may come in any order; an
//!   unknown or repeated column is an error.
//! - `t` is in seconds. It may be `NaN` (or empty) for every row of a demo: then the
//!   caller must give a frame rate ([`ReadOptions::fps`]) and `t = frame / fps`
//!   (with a `frame` column) or `t = k / fps` for the demo's `k`-th sample
//!   (without). A demo mixing times and `NaN` is an error, so is a missing rate.
//!   Times must increase strictly within a demo.
//! - The rows of one demo are contiguous. In a chain file the rows of one frame are
//!   contiguous too, one row per joint: a frame is the run of rows sharing a
//!   `frame` value (or, without that column, a `t` value; with neither, a frame
//!   ends when a joint repeats). Every frame of a demo names the same joints; their
//!   order in the demo's first frame is the order of [`ChainDemo::joints`].
//! - Coordinates are finite numbers in any unit (the learner keeps the file's),
//!   or `nan` (any case: `nan`, `NaN`, `NAN`) where the tracker lost the point or
//!   joint; with [`GapOptions::zero_is_missing`] a position that is exactly
//!   `0,0,0` (`0,0` in 2-D) is missing too. A position with any coordinate
//!   `nan` is missing as a whole. Infinite values and text that is no number
//!   are errors. The readers mend missing positions by the rules of [`gaps`]:
//!   per point or joint (of the chains file's joints read,
//!   [`ReadOptions::joints`]), a run of at most [`GapOptions::max_gap`]
//!   (default 3) missing frames with valid frames on both sides is filled by
//!   linear interpolation in time; a longer run, or one at the start or end of
//!   a demo, is cut out and splits the demo into pieces `<demo>~1`, `<demo>~2`,
//!   … (a demo left in one piece keeps its id); pieces of fewer than 3 frames
//!   are dropped. A joint missing in every frame of a demo, and a demo of which
//!   nothing of 3 frames is left, are errors. A demo without missing positions
//!   is read as it is.
//!
//! Every error names the file, the 1-based line and column (and the column's name)
//! of the offending field: see [`DemoError`].

// Errors are built on the cold path of reading a file and carry the offending
// location and names by value; their size does not matter.
#![allow(clippy::result_large_err)]
// `!(a <= b)` is used on purpose: it is true for NaN, so one test refuses
// out-of-range and non-finite values alike.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod csv;
pub mod gaps;
pub mod segment;

pub use csv::{
    Axes, ReadOptions, read_chains, read_chains_csv, read_chains_csv_with_report,
    read_chains_with_report, read_constraints, read_constraints_csv, read_demos, read_demos_csv,
    read_demos_csv_with_report, read_demos_with_report, read_points, read_points_csv,
    read_points_csv_with_report, read_points_with_report, write_chains, write_chains_csv,
    write_constraints, write_constraints_csv, write_points, write_points_csv,
};
pub use gaps::{GapOptions, GapReport};
pub use segment::{
    Boundary, SegmentOptions, SegmentRecord, SegmentReport, Verdict, find_movements,
    segment_at_speed_minima, segment_chains, segment_points, speed_profile,
};

use nalgebra::Vector3;
use std::fmt;

/// Where in a file something is wrong: 1-based line and column, and the column's
/// header name. Column 0 (with an empty name) stands for the line as a whole.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file's name as the caller gave it (or a label such as `<memory>`).
    pub file: String,
    /// Line, 1-based.
    pub line: usize,
    /// Column (field), 1-based; 0 = the whole line.
    pub column: usize,
    /// The column's header name; empty for column 0.
    pub name: String,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.column == 0 {
            write!(f, "{}:{}", self.file, self.line)
        } else {
            write!(
                f,
                "{}:{}:{} (column `{}`)",
                self.file, self.line, self.column, self.name
            )
        }
    }
}

/// What is wrong with a demonstrations or constraints file, or with a demo.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DemoError {
    /// The file could not be opened, read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// What the system said.
        source: std::io::Error,
    },
    /// The file has no header line.
    #[error("{file}: empty file, expected a header line such as `{expected}`")]
    NoHeader {
        /// The file.
        file: String,
        /// The header this kind of file needs, in words.
        expected: &'static str,
    },
    /// The file has a header but no data rows.
    #[error("{file}: no data rows after the header")]
    NoRows {
        /// The file.
        file: String,
    },
    /// A required column is missing from the header.
    #[error("{at}: the header has no `{column}` column (expected `{expected}`)")]
    MissingColumn {
        /// The header line.
        at: Location,
        /// The missing column.
        column: &'static str,
        /// The header this kind of file needs, in words.
        expected: &'static str,
    },
    /// A header column this kind of file does not have.
    #[error("{at}: unknown column (expected `{expected}`)")]
    UnknownColumn {
        /// The column in the header line.
        at: Location,
        /// The header this kind of file needs, in words.
        expected: &'static str,
    },
    /// A header names a column twice (`demo` and `clip` count as the same).
    #[error("{at}: repeated column, first at column {first}")]
    DuplicateColumn {
        /// The second occurrence.
        at: Location,
        /// Column of the first occurrence, 1-based.
        first: usize,
    },
    /// A row has a different number of fields than the header.
    #[error("{at}: {got} fields, the header has {expected}")]
    FieldCount {
        /// The line.
        at: Location,
        /// Number of header columns.
        expected: usize,
        /// Number of fields on this line.
        got: usize,
    },
    /// A quoted field is not closed, or text follows its closing quote.
    #[error("{at}: malformed quoted field")]
    BadQuote {
        /// The field.
        at: Location,
    },
    /// A field that must be a number is not one.
    #[error("{at}: `{value}` is not a number")]
    BadNumber {
        /// The field.
        at: Location,
        /// Its text.
        value: String,
    },
    /// A `frame` field is not a non-negative integer.
    #[error("{at}: `{value}` is not a frame number (a non-negative integer)")]
    BadFrame {
        /// The field.
        at: Location,
        /// Its text.
        value: String,
    },
    /// A number that must be finite is not (a coordinate, a constraint, a time
    /// that is infinite).
    #[error("{at}: {value} is not a finite number")]
    NotFinite {
        /// The field.
        at: Location,
        /// Its value.
        value: f64,
    },
    /// A field that must not be empty is (a demo id, a joint name).
    #[error("{at}: empty field")]
    EmptyField {
        /// The field.
        at: Location,
    },
    /// Times are `NaN` and no frame rate was given.
    #[error(
        "{at}: demo `{demo}` has no times (t is NaN) and no frame rate was given; \
         pass a frame rate (e.g. --fps 30)"
    )]
    NoFrameRate {
        /// The first row of the demo.
        at: Location,
        /// The demo.
        demo: String,
    },
    /// Some rows of a demo have times, others `NaN`.
    #[error("{at}: demo `{demo}` mixes times and NaN (its first row {first_kind})")]
    MixedTimes {
        /// The first row that differs from the demo's first row.
        at: Location,
        /// The demo.
        demo: String,
        /// `"has a time"` or `"is NaN"`.
        first_kind: &'static str,
    },
    /// Times (or frame numbers) do not increase strictly within a demo.
    #[error("{at}: demo `{demo}`: {value} does not increase on the previous frame's {previous}")]
    NotIncreasing {
        /// The offending field.
        at: Location,
        /// The demo.
        demo: String,
        /// The previous frame's time (or frame number).
        previous: f64,
        /// This frame's.
        value: f64,
    },
    /// A demo's rows are not contiguous: it reappears after another demo.
    #[error("{at}: demo `{demo}` started at line {first_line} and reappears after other demos")]
    NotContiguous {
        /// The reappearing row's demo field.
        at: Location,
        /// The demo.
        demo: String,
        /// Line of the demo's first row.
        first_line: usize,
    },
    /// A joint appears twice in one frame.
    #[error(
        "{at}: demo `{demo}`: joint `{joint}` appears twice in the frame starting at line {frame_line}"
    )]
    DuplicateJoint {
        /// The second row's joint field.
        at: Location,
        /// The demo.
        demo: String,
        /// The joint.
        joint: String,
        /// First line of the frame.
        frame_line: usize,
    },
    /// A frame lacks a joint that the demo's first frame has.
    #[error("{at}: demo `{demo}`: the frame starting here has no `{joint}` row")]
    MissingJoint {
        /// The frame's first row.
        at: Location,
        /// The demo.
        demo: String,
        /// The joint.
        joint: String,
    },
    /// A frame names a joint that the demo's first frame does not have.
    #[error("{at}: demo `{demo}`: joint `{joint}` is not in the demo's first frame ({known})")]
    UnknownJoint {
        /// The joint field.
        at: Location,
        /// The demo.
        demo: String,
        /// The joint.
        joint: String,
        /// The first frame's joints, comma-separated.
        known: String,
    },
    /// A demo (constraints row) appears twice.
    #[error("{at}: demo `{demo}` already has a row at line {first_line}")]
    DuplicateDemo {
        /// The repeated demo field.
        at: Location,
        /// The demo.
        demo: String,
        /// Line of its first row.
        first_line: usize,
    },
    /// A constraints file names no constraint column.
    #[error("{at}: a constraints header needs at least one constraint column after `demo`")]
    NoConstraintColumns {
        /// The header line.
        at: Location,
    },
    /// The frame rate is not finite and positive.
    #[error("frame rate {fps} is not a finite positive number of frames per second")]
    BadFrameRate {
        /// The rate given.
        fps: f64,
    },
    /// A demo built in memory breaks an invariant (see `validate`).
    #[error("demo `{demo}`: {problem}")]
    BadDemo {
        /// The demo.
        demo: String,
        /// What is wrong, in words.
        problem: String,
    },
    /// A joint name that a demo does not have.
    #[error("demo `{demo}` has no joint `{joint}` (it has {known})")]
    NoSuchJoint {
        /// The demo.
        demo: String,
        /// The joint asked for.
        joint: String,
        /// The demo's joints, comma-separated.
        known: String,
    },
    /// Chains are segmented by one joint's speed, and none was named.
    #[error("name the joint to segment chains by (one of {known})")]
    NoSegmentJoint {
        /// The first demo's joints, comma-separated.
        known: String,
    },
    /// A demo has no row in a constraints table.
    #[error("no constraints for demo `{demo}` in {file}")]
    MissingConstraints {
        /// The demo.
        demo: String,
        /// The constraints file (its label).
        file: String,
    },
    /// A joint (or a point demo's point) is missing in every frame of a demo
    /// (see [`gaps`]).
    #[error(
        "{}demo `{demo}`: {} is missing ({rule}) in every frame ({}); {}",
        gaps::place(.at), gaps::what(.joint), gaps::count(*.frames, "frame", "frames"),
        gaps::advice(.joint)
    )]
    AllMissing {
        /// The demo's first row, when read from a file.
        at: Option<Location>,
        /// The demo.
        demo: String,
        /// The joint; `None` for a point demo.
        joint: Option<String>,
        /// The demo's frames.
        frames: usize,
        /// What counts as missing, in words (`nan`, `nan or 0,0,0`).
        rule: &'static str,
    },
    /// No piece of at least [`gaps::MIN_PIECE_FRAMES`] frames is left of a demo
    /// once its drop-outs that cannot be filled are cut out (see [`gaps`]).
    #[error(
        "{}demo `{demo}`: nothing usable is left after its drop-outs: {missing} of its \
         {frames} frames miss a position ({rule}), and no piece of at least 3 frames remains \
         between the gaps that cannot be filled ({gap}; gaps of up to {max_gap} frames with \
         valid frames on both sides are filled); raise the largest gap filled (--max-gap), \
         check the tracker, or leave the joint out (--joints for segment, --chain for fit \
         and cv)",
        gaps::place(.at)
    )]
    TooFewFrames {
        /// The demo's first row, when read from a file.
        at: Option<Location>,
        /// The demo.
        demo: String,
        /// The demo's frames.
        frames: usize,
        /// Frames in which a position is missing.
        missing: usize,
        /// The longest gap that cannot be filled, in words.
        gap: String,
        /// [`GapOptions::max_gap`].
        max_gap: usize,
        /// What counts as missing, in words.
        rule: &'static str,
    },
    /// A demo split at its drop-outs would give a piece the id of another demo.
    #[error(
        "{}demo `{demo}` is split at its drop-outs into pieces `{demo}~1`, `{demo}~2`, ..., \
         but demo `{id}` is already in the set; rename that demo",
        .file.as_ref().map(|f| format!("{f}: ")).unwrap_or_default()
    )]
    PieceIdTaken {
        /// The file, when read from one.
        file: Option<String>,
        /// The demo that was split.
        demo: String,
        /// The id twice in the set.
        id: String,
    },
    /// [`ReadOptions::joints`] names a joint that a demo of the file does not have.
    #[error(
        "{at}: demo `{demo}` has no joint `{joint}` (it has {known}); name only joints the file has"
    )]
    NoSelectedJoint {
        /// The demo's first row.
        at: Location,
        /// The demo.
        demo: String,
        /// The joint asked for.
        joint: String,
        /// The demo's joints, comma-separated.
        known: String,
    },
    /// A segmentation setting is out of range.
    #[error("segmentation option {field} = {value} is not in {allowed}")]
    BadOption {
        /// Which option.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
}

/// One point moving in 2D or 3D: samples at strictly increasing times.
///
/// 2D demos keep `z = 0` in [`PointDemo::points`].
#[derive(Debug, Clone, PartialEq)]
pub struct PointDemo {
    /// Identifier, unique within a set.
    pub id: String,
    /// 2 or 3.
    pub dim: usize,
    /// Sample times, seconds, strictly increasing.
    pub t: Vec<f64>,
    /// Positions, one per time, in the file's unit; `z = 0` when `dim` is 2.
    pub points: Vec<Vector3<f64>>,
}

impl PointDemo {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Checks `dim` is 2 or 3, one point per time, at least one sample, times
    /// finite and strictly increasing, coordinates finite (and `z = 0` in 2D).
    pub fn validate(&self) -> Result<(), DemoError> {
        let bad = |problem: String| DemoError::BadDemo {
            demo: self.id.clone(),
            problem,
        };
        if self.dim != 2 && self.dim != 3 {
            return Err(bad(format!("dimension {} is not 2 or 3", self.dim)));
        }
        if self.points.len() != self.t.len() {
            return Err(bad(format!(
                "{} points for {} times",
                self.points.len(),
                self.t.len()
            )));
        }
        validate_times(&self.id, &self.t)?;
        for (k, p) in self.points.iter().enumerate() {
            if !p.iter().all(|v| v.is_finite()) || (self.dim == 2 && p.z != 0.0) {
                return Err(bad(format!(
                    "sample {k}: point {p:?} is not a finite {}D point",
                    self.dim
                )));
            }
        }
        Ok(())
    }

    /// Samples `range` (indices into the demo) as a new demo called `id`; the
    /// times are kept as they are.
    pub fn slice(&self, range: std::ops::Range<usize>, id: String) -> Self {
        let range = range.start.min(self.len())..range.end.min(self.len());
        Self {
            id,
            dim: self.dim,
            t: self.t[range.clone()].to_vec(),
            points: self.points[range].to_vec(),
        }
    }
}

/// Several named joints moving together (a kinematic chain such as shoulder,
/// elbow, wrist): all joints at every frame, frames at strictly increasing times.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainDemo {
    /// Identifier, unique within a set.
    pub id: String,
    /// Joint names, distinct; the order of `frames[i]`.
    pub joints: Vec<String>,
    /// Frame times, seconds, strictly increasing.
    pub t: Vec<f64>,
    /// `frames[i][j]`: position of joint `j` at time `t[i]`, in the file's unit.
    pub frames: Vec<Vec<Vector3<f64>>>,
}

impl ChainDemo {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are no frames.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Checks: at least one joint, names distinct and non-empty, one frame per
    /// time, at least one frame, every frame holding one finite position per joint,
    /// times finite and strictly increasing.
    pub fn validate(&self) -> Result<(), DemoError> {
        let bad = |problem: String| DemoError::BadDemo {
            demo: self.id.clone(),
            problem,
        };
        if self.joints.is_empty() {
            return Err(bad("no joints".into()));
        }
        for (j, name) in self.joints.iter().enumerate() {
            if name.is_empty() {
                return Err(bad(format!("joint {j} has an empty name")));
            }
            if self.joints[..j].contains(name) {
                return Err(bad(format!("joint `{name}` is named twice")));
            }
        }
        if self.frames.len() != self.t.len() {
            return Err(bad(format!(
                "{} frames for {} times",
                self.frames.len(),
                self.t.len()
            )));
        }
        validate_times(&self.id, &self.t)?;
        for (i, frame) in self.frames.iter().enumerate() {
            if frame.len() != self.joints.len() {
                return Err(bad(format!(
                    "frame {i} has {} positions for {} joints",
                    frame.len(),
                    self.joints.len()
                )));
            }
            if let Some((j, p)) = frame
                .iter()
                .enumerate()
                .find(|(_, p)| !p.iter().all(|v| v.is_finite()))
            {
                return Err(bad(format!(
                    "frame {i}, joint `{}`: position {p:?} is not finite",
                    self.joints[j]
                )));
            }
        }
        Ok(())
    }

    /// Index of joint `name`.
    pub fn joint_index(&self, name: &str) -> Result<usize, DemoError> {
        self.joints
            .iter()
            .position(|j| j == name)
            .ok_or_else(|| DemoError::NoSuchJoint {
                demo: self.id.clone(),
                joint: name.to_owned(),
                known: self.joints.join(","),
            })
    }

    /// The demo restricted to `names`, in that order (e.g. `["R_shoulder",
    /// "R_elbow", "R_wrist"]` to make a chain out of a two-armed recording).
    pub fn select(&self, names: &[&str]) -> Result<Self, DemoError> {
        let idx = names
            .iter()
            .map(|n| self.joint_index(n))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            id: self.id.clone(),
            joints: names.iter().map(|n| (*n).to_owned()).collect(),
            t: self.t.clone(),
            frames: self
                .frames
                .iter()
                .map(|f| idx.iter().map(|&j| f[j]).collect())
                .collect(),
        })
    }

    /// The positions of joint `joint` (an index into [`ChainDemo::joints`]) over
    /// the frames; empty if the index is out of range.
    pub fn track(&self, joint: usize) -> Vec<Vector3<f64>> {
        self.frames
            .iter()
            .filter_map(|f| f.get(joint).copied())
            .collect()
    }

    /// Mean distance between consecutive joints `j` and `j + 1` over the frames,
    /// one per link of the chain (`joints.len() - 1` values).
    pub fn link_lengths(&self) -> Vec<f64> {
        let links = self.joints.len().saturating_sub(1);
        let mut sum = vec![0.0; links];
        for f in &self.frames {
            for (j, s) in sum.iter_mut().enumerate() {
                if let (Some(a), Some(b)) = (f.get(j), f.get(j + 1)) {
                    *s += (b - a).norm();
                }
            }
        }
        let n = self.frames.len().max(1) as f64;
        sum.into_iter().map(|s| s / n).collect()
    }

    /// Frames `range` (indices into the demo) as a new demo called `id`; times are
    /// kept as they are.
    pub fn slice(&self, range: std::ops::Range<usize>, id: String) -> Self {
        let range = range.start.min(self.len())..range.end.min(self.len());
        Self {
            id,
            joints: self.joints.clone(),
            t: self.t[range.clone()].to_vec(),
            frames: self.frames[range].to_vec(),
        }
    }
}

/// A file's worth of demonstrations, of one kind.
#[derive(Debug, Clone, PartialEq)]
pub enum DemoSet {
    /// Point demos (all of the same dimension).
    Points(Vec<PointDemo>),
    /// Chain demos.
    Chains(Vec<ChainDemo>),
}

impl DemoSet {
    /// Number of demos.
    pub fn len(&self) -> usize {
        match self {
            Self::Points(d) => d.len(),
            Self::Chains(d) => d.len(),
        }
    }

    /// True when there are no demos.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The demos' ids, in order.
    pub fn ids(&self) -> Vec<&str> {
        match self {
            Self::Points(d) => d.iter().map(|d| d.id.as_str()).collect(),
            Self::Chains(d) => d.iter().map(|d| d.id.as_str()).collect(),
        }
    }
}

/// Named constraint values per demo, as read from a `demo,<name>,<name>…` file.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstraintTable {
    /// The constraint names, in column order.
    pub names: Vec<String>,
    /// The demo ids, in row order, distinct.
    pub ids: Vec<String>,
    /// `values[k][c]`: constraint `names[c]` of demo `ids[k]`, finite.
    pub values: Vec<Vec<f64>>,
    /// Where the table came from (a file name or label), for error messages.
    pub source: String,
}

impl ConstraintTable {
    /// The constraints of demo `id`, in [`ConstraintTable::names`] order.
    pub fn get(&self, id: &str) -> Option<&[f64]> {
        self.ids
            .iter()
            .position(|i| i == id)
            .map(|k| self.values[k].as_slice())
    }

    /// Index of constraint `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The constraints of each of `ids`, in that order; an error names the first
    /// demo without a row.
    pub fn for_demos<S: AsRef<str>>(&self, ids: &[S]) -> Result<Vec<Vec<f64>>, DemoError> {
        ids.iter()
            .map(|id| {
                self.get(id.as_ref()).map(<[f64]>::to_vec).ok_or_else(|| {
                    DemoError::MissingConstraints {
                        demo: id.as_ref().to_owned(),
                        file: self.source.clone(),
                    }
                })
            })
            .collect()
    }
}

/// Checks that `t` is non-empty, finite and strictly increasing.
fn validate_times(id: &str, t: &[f64]) -> Result<(), DemoError> {
    let bad = |problem: String| DemoError::BadDemo {
        demo: id.to_owned(),
        problem,
    };
    if t.is_empty() {
        return Err(bad("no samples".into()));
    }
    if let Some((k, v)) = t.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(bad(format!("time {k} = {v} is not finite")));
    }
    if let Some(k) = (1..t.len()).find(|&k| t[k] <= t[k - 1]) {
        return Err(bad(format!(
            "time {k} = {} does not increase on {}",
            t[k],
            t[k - 1]
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chain() -> ChainDemo {
        ChainDemo {
            id: "a".into(),
            joints: vec!["s".into(), "e".into(), "w".into()],
            t: vec![0.0, 0.1],
            frames: vec![
                vec![
                    Vector3::zeros(),
                    Vector3::new(0.3, 0.0, 0.0),
                    Vector3::new(0.3, 0.2, 0.0),
                ],
                vec![
                    Vector3::zeros(),
                    Vector3::new(0.0, 0.3, 0.0),
                    Vector3::new(0.0, 0.3, 0.2),
                ],
            ],
        }
    }

    #[test]
    fn chain_select_track_lengths() {
        let c = chain();
        c.validate().unwrap();
        let s = c.select(&["w", "s"]).unwrap();
        assert_eq!(s.joints, ["w", "s"]);
        assert_eq!(s.frames[1][0], Vector3::new(0.0, 0.3, 0.2));
        let l = c.link_lengths();
        assert!((l[0] - 0.3).abs() < 1e-12 && (l[1] - 0.2).abs() < 1e-12);
        assert_eq!(c.track(2)[0], Vector3::new(0.3, 0.2, 0.0));
        let e = c.select(&["hip"]).unwrap_err();
        assert_eq!(e.to_string(), "demo `a` has no joint `hip` (it has s,e,w)");
        assert_eq!(c.slice(1..5, "b".into()).len(), 1);
    }

    #[test]
    fn validate_refuses_broken_demos() {
        let mut c = chain();
        c.t[1] = 0.0;
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("does not increase")
        );
        let mut c = chain();
        c.frames[1][2].x = f64::NAN;
        assert!(c.validate().unwrap_err().to_string().contains("joint `w`"));
        let p = PointDemo {
            id: "p".into(),
            dim: 2,
            t: vec![0.0],
            points: vec![Vector3::new(1.0, 2.0, 3.0)],
        };
        assert!(p.validate().is_err());
    }

    #[test]
    fn location_display() {
        let at = Location {
            file: "f.csv".into(),
            line: 3,
            column: 4,
            name: "x".into(),
        };
        assert_eq!(at.to_string(), "f.csv:3:4 (column `x`)");
        let line = Location {
            column: 0,
            name: String::new(),
            ..at
        };
        assert_eq!(line.to_string(), "f.csv:3");
    }
}
