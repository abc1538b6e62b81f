//! Tracker drop-outs: positions a recording does not have.
//!
//! A tracker that loses a joint writes `nan` for it (in any case: `nan`, `NaN`,
//! `NAN`; a position with any coordinate `nan` is missing as a whole), and some
//! write exactly `0,0,0` instead. The readers ([`super::read_points`],
//! [`super::read_chains`], [`super::read_demos`] and their `_csv` and
//! `_with_report` forms) take `nan` as missing always, and a position that is
//! exactly all-zero (`x = y = 0` in 2-D, `x = y = z = 0` in 3-D) only with
//! [`GapOptions::zero_is_missing`]. Infinite values and text that is no number
//! stay errors.
//!
//! # Rules
//! Missing positions are found per point (point demos) or per joint (chain
//! demos; only the joints read, see [`super::ReadOptions::joints`], so that a
//! drop-out of a joint the caller does not use changes nothing). For each
//! point or joint, every run of consecutive missing frames is
//!
//! - **filled** by linear interpolation in time between the valid frames on
//!   either side, when it has valid frames on both sides and is at most
//!   [`GapOptions::max_gap`] frames long (default 3);
//! - **cut** otherwise (longer, or at the start or end of the demo): its frames
//!   are removed, and the demo is split there into pieces.
//!
//! A piece shorter than [`MIN_PIECE_FRAMES`] (3) frames is dropped. A demo
//! that comes out in one piece keeps its id; a demo split into several pieces
//! becomes `<id>~1`, `<id>~2`, … in time order. Times are kept as they are, so a
//! piece starts at its first frame's time.
//!
//! A demo without missing positions is passed on untouched (whatever its
//! length), so a file without drop-outs reads exactly as it did before these
//! rules. Errors, naming the file, the demo's first line, the demo and the joint:
//! a joint (or point) missing in every frame of a demo
//! ([`DemoError::AllMissing`]), and a demo of which no piece of 3 frames is left
//! ([`DemoError::TooFewFrames`]).
//!
//! What was done is counted in a [`GapReport`], whose [`Display`](fmt::Display)
//! is one line for a person (`drop-outs: 12 frames filled, 40 frames cut, 1 demo
//! split, 0 pieces dropped (...)`); nothing is filled silently: the plain
//! readers log that line as a warning, the `mimic-learner` commands print it.

use super::{ChainDemo, DemoError, Location, PointDemo};
use nalgebra::Vector3;
use std::fmt;

/// A piece of a split demo needs at least this many frames; shorter ones are
/// dropped.
pub const MIN_PIECE_FRAMES: usize = 3;

/// How drop-outs are found and handled (see the [module documentation](self)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GapOptions {
    /// A position that is exactly all-zero is missing too (trackers that write
    /// `0,0,0` for a lost joint). Default false: zero is a position.
    pub zero_is_missing: bool,
    /// The longest run of missing frames, with valid frames on both sides, that
    /// is filled by interpolation; longer runs split the demo. 0 fills nothing.
    /// Default 3.
    pub max_gap: usize,
}

impl Default for GapOptions {
    fn default() -> Self {
        Self {
            zero_is_missing: false,
            max_gap: 3,
        }
    }
}

impl GapOptions {
    /// True when `p` is a missing position under these options: any coordinate
    /// NaN, or (with `zero_is_missing`) all coordinates exactly zero.
    pub fn is_missing(&self, p: &Vector3<f64>) -> bool {
        p.iter().any(|v| v.is_nan()) || (self.zero_is_missing && p.iter().all(|v| *v == 0.0))
    }

    /// What counts as missing, in words.
    fn rule(&self) -> &'static str {
        if self.zero_is_missing {
            "nan or 0,0,0"
        } else {
            "nan"
        }
    }
}

/// The missing positions of one point or joint of a demo.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct TrackGaps {
    /// The joint (chains) or `None` (the point of a point demo).
    pub joint: Option<String>,
    /// Frames in which it is missing.
    pub missing: usize,
    /// Runs of consecutive missing frames.
    pub gaps: usize,
    /// The longest run, frames.
    pub longest: usize,
}

/// A piece of a demo that was kept.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct GapPiece {
    /// Its id: the demo's, or `<demo>~<k>` when the demo was split.
    pub id: String,
    /// First and last frame (inclusive, 0-based indices into the demo as read).
    pub frames: (usize, usize),
}

/// What was done about the drop-outs of one demo.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct DemoGaps {
    /// The demo's id as read.
    pub demo: String,
    /// Its frames as read.
    pub frames: usize,
    /// Each point or joint with missing positions.
    pub missing: Vec<TrackGaps>,
    /// Frames kept in which at least one position was interpolated.
    pub filled: usize,
    /// Frames removed: in gaps too long to fill or at an end, or in pieces
    /// dropped as too short.
    pub cut: usize,
    /// The pieces kept, in time order.
    pub pieces: Vec<GapPiece>,
    /// Pieces dropped as shorter than [`MIN_PIECE_FRAMES`].
    pub dropped: usize,
}

/// What the drop-out rules did to a set of demos (the demos without missing
/// positions are not listed).
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct GapReport {
    /// The options used.
    pub options: GapOptions,
    /// Frames kept in which at least one position was interpolated.
    pub frames_filled: usize,
    /// Frames removed (see [`DemoGaps::cut`]).
    pub frames_cut: usize,
    /// Demos that came out in two or more pieces.
    pub demos_split: usize,
    /// Pieces dropped as shorter than [`MIN_PIECE_FRAMES`] frames.
    pub pieces_dropped: usize,
    /// Each demo with missing positions.
    pub demos: Vec<DemoGaps>,
}

impl GapReport {
    /// An empty report for `options`.
    pub fn new(options: GapOptions) -> Self {
        Self {
            options,
            ..Self::default()
        }
    }

    /// True when nothing was filled, cut, split or dropped.
    pub fn is_clean(&self) -> bool {
        self.demos.is_empty()
    }

    fn push(&mut self, d: DemoGaps) {
        self.frames_filled += d.filled;
        self.frames_cut += d.cut;
        self.demos_split += usize::from(d.pieces.len() > 1);
        self.pieces_dropped += d.dropped;
        self.demos.push(d);
    }
}

/// `n` and the noun, singular or plural.
pub(super) fn count(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

impl fmt::Display for GapReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_clean() {
            return write!(f, "drop-outs: none");
        }
        write!(
            f,
            "drop-outs: {} filled, {} cut, {} split, {} dropped \
             (missing: {}; gaps of up to {} filled)",
            count(self.frames_filled, "frame", "frames"),
            count(self.frames_cut, "frame", "frames"),
            count(self.demos_split, "demo", "demos"),
            count(self.pieces_dropped, "piece", "pieces"),
            self.options.rule(),
            count(self.options.max_gap, "frame", "frames"),
        )
    }
}

/// `"joint `x`"` or `"the point"`.
pub(super) fn what(joint: &Option<String>) -> String {
    match joint {
        Some(j) => format!("joint `{j}`"),
        None => "the point".to_owned(),
    }
}

/// What to do about a joint (or point) that is missing too much.
pub(super) fn advice(joint: &Option<String>) -> &'static str {
    match joint {
        Some(_) => {
            "check the tracker's output for that joint, or leave the joint out \
             (mimic-learner: --joints for segment, --chain for fit and cv)"
        }
        None => "check the tracker's output, or leave the demo out of the file",
    }
}

/// `"<file>:<line>: "` or nothing.
pub(super) fn place(at: &Option<Location>) -> String {
    at.as_ref().map(|a| format!("{a}: ")).unwrap_or_default()
}

/// A demo whose positions can be checked and mended: one track per point
/// (points) or joint (chains).
pub(super) trait Tracked: Sized {
    fn id(&self) -> &str;
    fn times(&self) -> &[f64];
    fn tracks(&self) -> usize;
    fn track_name(&self, j: usize) -> Option<String>;
    fn position(&self, i: usize, j: usize) -> Vector3<f64>;
    fn set_position(&mut self, i: usize, j: usize, p: Vector3<f64>);
    fn piece(&self, range: std::ops::Range<usize>, id: String) -> Self;
}

impl Tracked for PointDemo {
    fn id(&self) -> &str {
        &self.id
    }
    fn times(&self) -> &[f64] {
        &self.t
    }
    fn tracks(&self) -> usize {
        1
    }
    fn track_name(&self, _: usize) -> Option<String> {
        None
    }
    fn position(&self, i: usize, _: usize) -> Vector3<f64> {
        self.points[i]
    }
    fn set_position(&mut self, i: usize, _: usize, p: Vector3<f64>) {
        self.points[i] = p;
    }
    fn piece(&self, range: std::ops::Range<usize>, id: String) -> Self {
        self.slice(range, id)
    }
}

impl Tracked for ChainDemo {
    fn id(&self) -> &str {
        &self.id
    }
    fn times(&self) -> &[f64] {
        &self.t
    }
    fn tracks(&self) -> usize {
        self.joints.len()
    }
    fn track_name(&self, j: usize) -> Option<String> {
        self.joints.get(j).cloned()
    }
    fn position(&self, i: usize, j: usize) -> Vector3<f64> {
        self.frames[i][j]
    }
    fn set_position(&mut self, i: usize, j: usize, p: Vector3<f64>) {
        self.frames[i][j] = p;
    }
    fn piece(&self, range: std::ops::Range<usize>, id: String) -> Self {
        self.slice(range, id)
    }
}

/// Where a demo was read: the file and the line of each frame's first row.
#[derive(Debug, Clone, Copy)]
pub(super) struct Source<'a> {
    pub file: &'a str,
    pub lines: &'a [usize],
}

impl Source<'_> {
    fn line(&self, frame: usize) -> Location {
        Location {
            file: self.file.to_owned(),
            line: self.lines.get(frame).copied().unwrap_or(0),
            column: 0,
            name: String::new(),
        }
    }
}

/// Runs `[a, b)` of `true` in `mask`.
fn runs(mask: &[bool]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < mask.len() {
        if mask[i] {
            let a = i;
            while i < mask.len() && mask[i] {
                i += 1;
            }
            out.push((a, i));
        } else {
            i += 1;
        }
    }
    out
}

/// Applies the rules of the [module documentation](self) to one demo: the
/// pieces to keep (the demo itself when it has no missing position), with what
/// was done added to `report`.
pub(super) fn mend<T: Tracked>(
    mut demo: T,
    source: Option<Source<'_>>,
    opts: &GapOptions,
    report: &mut GapReport,
) -> Result<Vec<T>, DemoError> {
    let n = demo.times().len();
    let m = demo.tracks();
    let missing: Vec<Vec<bool>> = (0..m)
        .map(|j| {
            (0..n)
                .map(|i| opts.is_missing(&demo.position(i, j)))
                .collect()
        })
        .collect();
    if !missing.iter().flatten().any(|&x| x) {
        return Ok(vec![demo]);
    }
    let at = source.map(|s| s.line(0));
    let mut tracks = Vec::new();
    let mut keep = vec![true; n];
    let mut filled = vec![false; n];
    // The longest gap that could not be filled: (length, joint, first frame).
    let mut worst: Option<(usize, usize, usize)> = None;
    for (j, mask) in missing.iter().enumerate() {
        let gaps = runs(mask);
        if gaps.is_empty() {
            continue;
        }
        let total: usize = gaps.iter().map(|(a, b)| b - a).sum();
        if total == n {
            return Err(DemoError::AllMissing {
                at,
                demo: demo.id().to_owned(),
                joint: demo.track_name(j),
                frames: n,
                rule: opts.rule(),
            });
        }
        tracks.push(TrackGaps {
            joint: demo.track_name(j),
            missing: total,
            gaps: gaps.len(),
            longest: gaps.iter().map(|(a, b)| b - a).max().unwrap_or(0),
        });
        for &(a, b) in &gaps {
            if a > 0 && b < n && b - a <= opts.max_gap {
                // Valid frames a - 1 and b (the run is maximal).
                let (ta, tb) = (demo.times()[a - 1], demo.times()[b]);
                let (pa, pb) = (demo.position(a - 1, j), demo.position(b, j));
                for i in a..b {
                    let s = (demo.times()[i] - ta) / (tb - ta);
                    demo.set_position(i, j, pa + (pb - pa) * s);
                }
                filled[a..b].iter_mut().for_each(|f| *f = true);
            } else {
                keep[a..b].iter_mut().for_each(|k| *k = false);
                if worst.is_none_or(|(len, _, _)| b - a > len) {
                    worst = Some((b - a, j, a));
                }
            }
        }
    }
    let (pieces, short): (Vec<_>, Vec<_>) = runs(&keep)
        .into_iter()
        .partition(|(a, b)| b - a >= MIN_PIECE_FRAMES);
    if pieces.is_empty() {
        let gap = match worst {
            Some((len, j, a)) => format!(
                "the longest gap that cannot be filled is {} of {} from frame {a}{}",
                count(len, "frame", "frames"),
                what(&demo.track_name(j)),
                source
                    .map(|s| format!(" (line {})", s.line(a).line))
                    .unwrap_or_default(),
            ),
            None => "no gap is too long, but the demo is too short".to_owned(),
        };
        return Err(DemoError::TooFewFrames {
            at,
            demo: demo.id().to_owned(),
            frames: n,
            missing: (0..n)
                .filter(|&i| missing.iter().any(|mask| mask[i]))
                .count(),
            gap,
            max_gap: opts.max_gap,
            rule: opts.rule(),
        });
    }
    let kept: usize = pieces.iter().map(|(a, b)| b - a).sum();
    let mut detail = DemoGaps {
        demo: demo.id().to_owned(),
        frames: n,
        missing: tracks,
        filled: pieces
            .iter()
            .map(|&(a, b)| filled[a..b].iter().filter(|&&f| f).count())
            .sum(),
        cut: n - kept,
        pieces: Vec::new(),
        dropped: short.len(),
    };
    let out: Vec<T> = if pieces.len() == 1 && kept == n {
        vec![demo]
    } else if pieces.len() == 1 {
        let (a, b) = pieces[0];
        vec![demo.piece(a..b, demo.id().to_owned())]
    } else {
        pieces
            .iter()
            .enumerate()
            .map(|(k, &(a, b))| demo.piece(a..b, format!("{}~{}", demo.id(), k + 1)))
            .collect()
    };
    detail.pieces = out
        .iter()
        .zip(&pieces)
        .map(|(d, &(a, b))| GapPiece {
            id: d.id().to_owned(),
            frames: (a, b - 1),
        })
        .collect();
    report.push(detail);
    Ok(out)
}

/// Applies the drop-out rules to point demos built in memory (missing
/// positions NaN, or all-zero with `zero_is_missing`); errors name no file.
pub fn mend_points(
    demos: Vec<PointDemo>,
    opts: &GapOptions,
) -> Result<(Vec<PointDemo>, GapReport), DemoError> {
    mend_all(demos, opts)
}

/// Applies the drop-out rules to chain demos built in memory, every joint
/// counting ([`ChainDemo::select`] the used joints first).
pub fn mend_chains(
    demos: Vec<ChainDemo>,
    opts: &GapOptions,
) -> Result<(Vec<ChainDemo>, GapReport), DemoError> {
    mend_all(demos, opts)
}

fn mend_all<T: Tracked>(
    demos: Vec<T>,
    opts: &GapOptions,
) -> Result<(Vec<T>, GapReport), DemoError> {
    let mut report = GapReport::new(*opts);
    let mut out = Vec::with_capacity(demos.len());
    for d in demos {
        out.extend(mend(d, None, opts, &mut report)?);
    }
    check_ids(None, &out, &report)?;
    Ok((out, report))
}

/// Refuses a piece id that another demo of the set has already.
pub(super) fn check_ids<T: Tracked>(
    file: Option<&str>,
    demos: &[T],
    report: &GapReport,
) -> Result<(), DemoError> {
    if report.demos_split == 0 {
        return Ok(());
    }
    let mut seen = std::collections::HashSet::new();
    for d in demos {
        if !seen.insert(d.id()) {
            let split = report
                .demos
                .iter()
                .find(|g| g.pieces.len() > 1 && g.pieces.iter().any(|p| p.id == d.id()))
                .map_or_else(|| d.id().to_owned(), |g| g.demo.clone());
            return Err(DemoError::PieceIdTaken {
                file: file.map(str::to_owned),
                demo: split,
                id: d.id().to_owned(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
