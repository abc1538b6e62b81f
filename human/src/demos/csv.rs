//! Readers and writers of the demonstration and constraint CSV files (format in
//! the [module documentation](super)).

use super::gaps::{self, GapOptions, GapReport, Source};
use super::{ChainDemo, ConstraintTable, DemoError, DemoSet, Location, PointDemo};
use nalgebra::Vector3;
use std::collections::HashMap;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Read, Write};
use std::path::Path;

const POINTS_HEADER: &str = "demo,t,x,y[,z]";
const IMAGE_POINTS_HEADER: &str = "demo,t,u,v";
const CHAINS_HEADER: &str = "demo,t,joint,x,y,z";
const CONSTRAINTS_HEADER: &str = "demo,<name>,<name>...";

/// How to read a demonstrations file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReadOptions {
    /// Frame rate, frames per second, for demos whose times are `NaN`; `None`
    /// makes such demos an error ([`DemoError::NoFrameRate`]).
    pub fps: Option<f64>,
    /// The names of a points file's coordinate columns.
    pub axes: Axes,
    /// What a drop-out is and what is done about it ([`super::gaps`]).
    pub gaps: GapOptions,
    /// Chains files: read only these joints (the ones the caller uses), in the
    /// file's order, so that the drop-outs of the others change nothing; a name
    /// a demo does not have is an error ([`DemoError::NoSelectedJoint`]).
    /// `None` (or an empty list): every joint. Points files ignore it.
    pub joints: Option<Vec<String>>,
}

/// The names of a points file's coordinate columns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Axes {
    /// `x, y[, z]`: table or world coordinates (chains files always).
    #[default]
    Table,
    /// `u, v`: image coordinates, read as a 2-D point demo's `x, y`; errors
    /// name the columns `u` and `v`, as the file does.
    Image,
}

impl ReadOptions {
    /// Options with frame rate `fps`.
    pub fn with_fps(fps: f64) -> Self {
        Self {
            fps: Some(fps),
            ..Self::default()
        }
    }

    /// These options reading only `joints` of a chains file (see
    /// [`ReadOptions::joints`]).
    pub fn with_joints<S: AsRef<str>>(self, joints: &[S]) -> Self {
        Self {
            joints: Some(joints.iter().map(|j| j.as_ref().to_owned()).collect()),
            ..self
        }
    }

    fn checked_fps(&self) -> Result<Option<f64>, DemoError> {
        match self.fps {
            Some(fps) if !(fps.is_finite() && fps > 0.0) => Err(DemoError::BadFrameRate { fps }),
            other => Ok(other),
        }
    }
}

// ---------------------------------------------------------------- tokenising
//
// Hand-written rather than on the `csv` crate: the demo format is one record
// per line, and a malformed quote must be refused at its file:line:column
// (`DemoError::BadQuote`, pinned by the tests). The `csv` crate is lenient
// there by design: `"a"b` reads as `ab`, and an unclosed `"` makes a quoted
// field that runs on over the following lines to the end of the file, so a
// typo in one row would turn into a field-count error many lines later, or
// into no error at all.

/// Lines of a CSV input with their 1-based numbers, comments and blank lines
/// skipped.
struct Records<R> {
    input: R,
    file: String,
    line: usize,
    buf: String,
}

impl<R: BufRead> Records<R> {
    fn new(input: R, file: &str) -> Self {
        Self {
            input,
            file: file.to_owned(),
            line: 0,
            buf: String::new(),
        }
    }

    /// The next non-comment line's number and text.
    fn next_line(&mut self) -> Result<Option<(usize, &str)>, DemoError> {
        loop {
            self.buf.clear();
            let n = self
                .input
                .read_line(&mut self.buf)
                .map_err(|source| DemoError::Io {
                    file: self.file.clone(),
                    source,
                })?;
            if n == 0 {
                return Ok(None);
            }
            self.line += 1;
            let first = self.buf.trim_start();
            if !(first.is_empty() || first.starts_with('#')) {
                break;
            }
        }
        Ok(Some((self.line, self.buf.trim_end_matches(['\n', '\r']))))
    }

    fn at(&self, line: usize, column: usize, names: &[String]) -> Location {
        at(&self.file, line, column, names)
    }
}

fn at(file: &str, line: usize, column: usize, names: &[String]) -> Location {
    Location {
        file: file.to_owned(),
        line,
        column,
        name: if column == 0 {
            String::new()
        } else {
            names
                .get(column - 1)
                .cloned()
                .unwrap_or_else(|| format!("#{column}"))
        },
    }
}

/// Splits one line into fields: `"`-quoted fields (with `""` for a quote) or
/// unquoted ones, spaces around unquoted text trimmed. `Err(column)` (1-based)
/// for a malformed quoted field.
fn split(line: &str) -> Result<Vec<String>, usize> {
    let mut fields = Vec::new();
    let mut chars = line.chars().peekable();
    loop {
        let column = fields.len() + 1;
        while chars.peek().is_some_and(|c| *c == ' ' || *c == '\t') {
            chars.next();
        }
        let mut field = String::new();
        if chars.peek() == Some(&'"') {
            chars.next();
            let mut closed = false;
            while let Some(c) = chars.next() {
                if c == '"' {
                    if chars.peek() == Some(&'"') {
                        chars.next();
                        field.push('"');
                    } else {
                        closed = true;
                        break;
                    }
                } else {
                    field.push(c);
                }
            }
            if !closed {
                return Err(column);
            }
            while chars.peek().is_some_and(|c| *c == ' ' || *c == '\t') {
                chars.next();
            }
            match chars.next() {
                None => {
                    fields.push(field);
                    return Ok(fields);
                }
                Some(',') => fields.push(field),
                Some(_) => return Err(column),
            }
        } else {
            let mut ended = true;
            for c in chars.by_ref() {
                if c == ',' {
                    ended = false;
                    break;
                }
                if c == '"' {
                    return Err(column);
                }
                field.push(c);
            }
            fields.push(field.trim_end().to_owned());
            if ended {
                return Ok(fields);
            }
        }
    }
}

/// The fields of line `line`, checked to number `names.len()`.
fn fields(file: &str, line: usize, text: &str, names: &[String]) -> Result<Vec<String>, DemoError> {
    let f = split(text).map_err(|column| DemoError::BadQuote {
        at: at(file, line, column, names),
    })?;
    if f.len() != names.len() {
        return Err(DemoError::FieldCount {
            at: at(file, line, 0, names),
            expected: names.len(),
            got: f.len(),
        });
    }
    Ok(f)
}

fn number(text: &str, at: impl FnOnce() -> Location) -> Result<f64, DemoError> {
    text.parse::<f64>().map_err(|_| DemoError::BadNumber {
        at: at(),
        value: text.to_owned(),
    })
}

fn finite(text: &str, at: impl Fn() -> Location) -> Result<f64, DemoError> {
    let v = number(text, &at)?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(DemoError::NotFinite { at: at(), value: v })
    }
}

/// A coordinate: a finite number, or `nan` (any case) for a drop-out
/// ([`super::gaps`]); infinity is an error.
fn coordinate(text: &str, at: impl Fn() -> Location) -> Result<f64, DemoError> {
    let v = number(text, &at)?;
    if v.is_infinite() {
        Err(DemoError::NotFinite { at: at(), value: v })
    } else {
        Ok(v)
    }
}

// ---------------------------------------------------------------- headers

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Col {
    Demo,
    Frame,
    T,
    Joint,
    X,
    Y,
    Z,
}

/// Column positions (0-based) of a points or chains header.
#[derive(Debug)]
struct Header {
    names: Vec<String>,
    demo: usize,
    frame: Option<usize>,
    t: usize,
    joint: Option<usize>,
    xyz: [Option<usize>; 3],
}

fn parse_header(
    file: &str,
    line: usize,
    text: &str,
    chains: bool,
    axes: Axes,
) -> Result<Header, DemoError> {
    let image = !chains && axes == Axes::Image;
    let expected = points_header(chains, axes);
    let (x_name, y_name) = if image { ("u", "v") } else { ("x", "y") };
    let raw = split(text).map_err(|column| DemoError::BadQuote {
        at: at(file, line, column, &[]),
    })?;
    let names: Vec<String> = raw;
    let mut seen: Vec<(Col, usize)> = Vec::new();
    for (k, name) in names.iter().enumerate() {
        let col = match name.as_str() {
            "demo" | "clip" => Col::Demo,
            "frame" => Col::Frame,
            "t" => Col::T,
            "joint" if chains => Col::Joint,
            n if n == x_name => Col::X,
            n if n == y_name => Col::Y,
            "z" if !image => Col::Z,
            _ => {
                return Err(DemoError::UnknownColumn {
                    at: at(file, line, k + 1, &names),
                    expected,
                });
            }
        };
        if let Some(&(_, first)) = seen.iter().find(|(c, _)| *c == col) {
            return Err(DemoError::DuplicateColumn {
                at: at(file, line, k + 1, &names),
                first: first + 1,
            });
        }
        seen.push((col, k));
    }
    let find = |c: Col| seen.iter().find(|(s, _)| *s == c).map(|&(_, k)| k);
    let need = |c: Col, column: &'static str| {
        find(c).ok_or_else(|| DemoError::MissingColumn {
            at: at(file, line, 0, &names),
            column,
            expected,
        })
    };
    let demo = need(Col::Demo, "demo")?;
    let t = need(Col::T, "t")?;
    let joint = if chains {
        Some(need(Col::Joint, "joint")?)
    } else {
        None
    };
    let x = need(Col::X, x_name)?;
    let y = need(Col::Y, y_name)?;
    let z = if chains {
        Some(need(Col::Z, "z")?)
    } else {
        find(Col::Z)
    };
    Ok(Header {
        frame: find(Col::Frame),
        names,
        demo,
        t,
        joint,
        xyz: [Some(x), Some(y), z],
    })
}

// ---------------------------------------------------------------- rows and grouping

/// One data row of a points or chains file.
struct Row {
    line: usize,
    demo: String,
    frame: Option<u64>,
    t: f64,
    joint: Option<String>,
    p: Vector3<f64>,
}

fn parse_row(file: &str, line: usize, text: &str, h: &Header) -> Result<Row, DemoError> {
    let f = fields(file, line, text, &h.names)?;
    let loc = |k: usize| at(file, line, k + 1, &h.names);
    let demo = f[h.demo].clone();
    if demo.is_empty() {
        return Err(DemoError::EmptyField { at: loc(h.demo) });
    }
    let frame = match h.frame {
        None => None,
        Some(k) => Some(f[k].parse::<u64>().map_err(|_| DemoError::BadFrame {
            at: loc(k),
            value: f[k].clone(),
        })?),
    };
    let t = if f[h.t].is_empty() {
        f64::NAN
    } else {
        let v = number(&f[h.t], || loc(h.t))?;
        if v.is_infinite() {
            return Err(DemoError::NotFinite {
                at: loc(h.t),
                value: v,
            });
        }
        v
    };
    let joint = match h.joint {
        None => None,
        Some(k) => {
            if f[k].is_empty() {
                return Err(DemoError::EmptyField { at: loc(k) });
            }
            Some(f[k].clone())
        }
    };
    let mut p = Vector3::zeros();
    for (axis, col) in h.xyz.iter().enumerate() {
        if let Some(k) = *col {
            p[axis] = coordinate(&f[k], || loc(k))?;
        }
    }
    Ok(Row {
        line,
        demo,
        frame,
        t,
        joint,
        p,
    })
}

/// A frame being collected: its first line, key and rows (joint, position, line).
struct RawFrame {
    line: usize,
    frame: Option<u64>,
    t: f64,
    rows: Vec<(String, Vector3<f64>, usize)>,
}

/// A demo being collected.
struct RawDemo {
    id: String,
    line: usize,
    frames: Vec<RawFrame>,
}

/// Groups rows into demos and frames, enforcing contiguity; `chains` selects the
/// frame rule (points: one row = one frame).
struct Grouper<'a> {
    file: &'a str,
    header: &'a Header,
    chains: bool,
    done: HashMap<String, usize>,
    current: Option<RawDemo>,
}

impl<'a> Grouper<'a> {
    fn push(&mut self, row: Row) -> Result<Option<RawDemo>, DemoError> {
        let loc = |k: usize| at(self.file, row.line, k + 1, &self.header.names);
        let mut finished = None;
        if self.current.as_ref().is_some_and(|d| d.id != row.demo)
            && let Some(d) = self.current.take()
        {
            self.done.insert(d.id.clone(), d.line);
            finished = Some(d);
        }
        if let Some(&first_line) = self.done.get(&row.demo) {
            return Err(DemoError::NotContiguous {
                at: loc(self.header.demo),
                demo: row.demo,
                first_line,
            });
        }
        let demo = self.current.get_or_insert_with(|| RawDemo {
            id: row.demo.clone(),
            line: row.line,
            frames: Vec::new(),
        });
        let joint = row.joint.unwrap_or_default();
        let new_frame = match demo.frames.last() {
            None => true,
            Some(_) if !self.chains => true,
            Some(last) => match (row.frame, last.frame) {
                (Some(a), Some(b)) => a != b,
                _ if !(row.t.is_nan() && last.t.is_nan()) => row.t.to_bits() != last.t.to_bits(),
                _ => last.rows.iter().any(|(j, _, _)| *j == joint),
            },
        };
        if new_frame {
            demo.frames.push(RawFrame {
                line: row.line,
                frame: row.frame,
                t: row.t,
                rows: Vec::new(),
            });
        }
        if let Some(frame) = demo.frames.last_mut() {
            if self.chains && frame.rows.iter().any(|(j, _, _)| *j == joint) {
                return Err(DemoError::DuplicateJoint {
                    at: loc(self.header.joint.unwrap_or(0)),
                    demo: demo.id.clone(),
                    joint,
                    frame_line: frame.line,
                });
            }
            frame.rows.push((joint, row.p, row.line));
        }
        Ok(finished)
    }
}

/// Resolves a demo's frame times: given ones, or frame (or index) over `fps`.
fn resolve_times(
    file: &str,
    h: &Header,
    d: &RawDemo,
    fps: Option<f64>,
) -> Result<Vec<f64>, DemoError> {
    let loc = |line: usize, k: usize| at(file, line, k + 1, &h.names);
    let nan = d.frames.first().is_some_and(|f| f.t.is_nan());
    if let Some(f) = d.frames.iter().find(|f| f.t.is_nan() != nan) {
        return Err(DemoError::MixedTimes {
            at: loc(f.line, h.t),
            demo: d.id.clone(),
            first_kind: if nan { "is NaN" } else { "has a time" },
        });
    }
    if let Some(k) = h.frame {
        for w in d.frames.windows(2) {
            if let (Some(a), Some(b)) = (w[0].frame, w[1].frame)
                && b <= a
            {
                return Err(DemoError::NotIncreasing {
                    at: loc(w[1].line, k),
                    demo: d.id.clone(),
                    previous: a as f64,
                    value: b as f64,
                });
            }
        }
    }
    let t: Vec<f64> = if nan {
        let Some(fps) = fps else {
            return Err(DemoError::NoFrameRate {
                at: loc(d.line, h.t),
                demo: d.id.clone(),
            });
        };
        d.frames
            .iter()
            .enumerate()
            .map(|(i, f)| f.frame.map_or(i as f64, |n| n as f64) / fps)
            .collect()
    } else {
        d.frames.iter().map(|f| f.t).collect()
    };
    for (k, w) in t.windows(2).enumerate() {
        if !(w[1] > w[0]) {
            return Err(DemoError::NotIncreasing {
                at: loc(d.frames[k + 1].line, h.t),
                demo: d.id.clone(),
                previous: w[0],
                value: w[1],
            });
        }
    }
    Ok(t)
}

fn finish_points(
    file: &str,
    h: &Header,
    d: RawDemo,
    _: &ReadOptions,
    fps: Option<f64>,
) -> Result<PointDemo, DemoError> {
    let t = resolve_times(file, h, &d, fps)?;
    Ok(PointDemo {
        id: d.id,
        dim: if h.xyz[2].is_some() { 3 } else { 2 },
        t,
        points: d
            .frames
            .iter()
            .filter_map(|f| f.rows.first().map(|r| r.1))
            .collect(),
    })
}

fn finish_chain(
    file: &str,
    h: &Header,
    d: RawDemo,
    opts: &ReadOptions,
    fps: Option<f64>,
) -> Result<ChainDemo, DemoError> {
    let t = resolve_times(file, h, &d, fps)?;
    let jcol = h.joint.unwrap_or(0);
    let joints: Vec<String> = d
        .frames
        .first()
        .map(|f| f.rows.iter().map(|r| r.0.clone()).collect())
        .unwrap_or_default();
    let mut frames = Vec::with_capacity(d.frames.len());
    for f in &d.frames {
        let mut positions = vec![None; joints.len()];
        for (joint, p, line) in &f.rows {
            let Some(j) = joints.iter().position(|n| n == joint) else {
                return Err(DemoError::UnknownJoint {
                    at: at(file, *line, jcol + 1, &h.names),
                    demo: d.id.clone(),
                    joint: joint.clone(),
                    known: joints.join(","),
                });
            };
            positions[j] = Some(*p);
        }
        let mut frame = Vec::with_capacity(joints.len());
        for (j, p) in positions.into_iter().enumerate() {
            match p {
                Some(p) => frame.push(p),
                None => {
                    return Err(DemoError::MissingJoint {
                        at: at(file, f.line, jcol + 1, &h.names),
                        demo: d.id.clone(),
                        joint: joints[j].clone(),
                    });
                }
            }
        }
        frames.push(frame);
    }
    let demo = ChainDemo {
        id: d.id,
        joints,
        t,
        frames,
    };
    match opts.joints.as_deref() {
        Some(names) if !names.is_empty() => {
            if let Some(name) = names.iter().find(|n| !demo.joints.contains(n)) {
                return Err(DemoError::NoSelectedJoint {
                    at: at(file, d.line, 0, &h.names),
                    demo: demo.id.clone(),
                    joint: name.clone(),
                    known: demo.joints.join(","),
                });
            }
            let keep: Vec<&str> = demo
                .joints
                .iter()
                .filter(|j| names.contains(j))
                .map(String::as_str)
                .collect();
            demo.select(&keep)
        }
        _ => Ok(demo),
    }
}

/// The header a points (`chains = false`) or chains file must have.
fn points_header(chains: bool, axes: Axes) -> &'static str {
    match (chains, axes) {
        (true, _) => CHAINS_HEADER,
        (false, Axes::Table) => POINTS_HEADER,
        (false, Axes::Image) => IMAGE_POINTS_HEADER,
    }
}

/// Builds a demo of type `T` from its rows.
type Finish<T> = fn(&str, &Header, RawDemo, &ReadOptions, Option<f64>) -> Result<T, DemoError>;

/// Reads a whole points or chains file, drop-outs mended.
fn read_kind<R: BufRead, T: gaps::Tracked>(
    input: R,
    file: &str,
    opts: &ReadOptions,
    chains: bool,
    finish: Finish<T>,
) -> Result<(Vec<T>, GapReport), DemoError> {
    let fps = opts.checked_fps()?;
    let mut rec = Records::new(input, file);
    let Some((line, text)) = rec.next_line()? else {
        return Err(DemoError::NoHeader {
            file: file.to_owned(),
            expected: points_header(chains, opts.axes),
        });
    };
    let header = parse_header(file, line, text, chains, opts.axes)?;
    let mut g = Grouper {
        file,
        header: &header,
        chains,
        done: HashMap::new(),
        current: None,
    };
    let mut out = Vec::new();
    let mut report = GapReport::new(opts.gaps);
    let mut done = |d: RawDemo, out: &mut Vec<T>| -> Result<(), DemoError> {
        let lines: Vec<usize> = d.frames.iter().map(|f| f.line).collect();
        let demo = finish(file, &header, d, opts, fps)?;
        let source = Source {
            file,
            lines: &lines,
        };
        out.extend(gaps::mend(demo, Some(source), &opts.gaps, &mut report)?);
        Ok(())
    };
    while let Some((line, text)) = rec.next_line()? {
        let row = parse_row(file, line, text, &header)?;
        if let Some(d) = g.push(row)? {
            done(d, &mut out)?;
        }
    }
    match g.current.take() {
        Some(d) => done(d, &mut out)?,
        None => {
            return Err(DemoError::NoRows {
                file: file.to_owned(),
            });
        }
    }
    gaps::check_ids(Some(file), &out, &report)?;
    Ok((out, report))
}

/// Logs a report that is not clean: nothing is mended silently.
fn warn(file: &str, report: &GapReport) {
    if !report.is_clean() {
        tracing::warn!("{file}: {report}");
    }
}

/// Reads point demos (`demo,t,x,y[,z]`) from `input`; `file` names it in errors.
/// Drop-outs are mended by the rules of [`super::gaps`] and logged as a warning;
/// [`read_points_with_report`] returns what was done instead.
pub fn read_points<R: BufRead>(
    input: R,
    file: &str,
    opts: &ReadOptions,
) -> Result<Vec<PointDemo>, DemoError> {
    let (demos, report) = read_points_with_report(input, file, opts)?;
    warn(file, &report);
    Ok(demos)
}

/// [`read_points`], with what was done about drop-outs.
pub fn read_points_with_report<R: BufRead>(
    input: R,
    file: &str,
    opts: &ReadOptions,
) -> Result<(Vec<PointDemo>, GapReport), DemoError> {
    read_kind(input, file, opts, false, finish_points)
}

/// Reads chain demos (`demo,t,joint,x,y,z`) from `input`; `file` names it in
/// errors. Only [`ReadOptions::joints`] are read, when given; drop-outs are
/// mended as by [`read_points`].
pub fn read_chains<R: BufRead>(
    input: R,
    file: &str,
    opts: &ReadOptions,
) -> Result<Vec<ChainDemo>, DemoError> {
    let (demos, report) = read_chains_with_report(input, file, opts)?;
    warn(file, &report);
    Ok(demos)
}

/// [`read_chains`], with what was done about drop-outs.
pub fn read_chains_with_report<R: BufRead>(
    input: R,
    file: &str,
    opts: &ReadOptions,
) -> Result<(Vec<ChainDemo>, GapReport), DemoError> {
    read_kind(input, file, opts, true, finish_chain)
}

/// Reads either kind: a header with a `joint` column makes a chains file.
/// Drop-outs are mended as by [`read_points`].
pub fn read_demos<R: Read>(input: R, file: &str, opts: &ReadOptions) -> Result<DemoSet, DemoError> {
    let (demos, report) = read_demos_with_report(input, file, opts)?;
    warn(file, &report);
    Ok(demos)
}

/// [`read_demos`], with what was done about drop-outs.
pub fn read_demos_with_report<R: Read>(
    mut input: R,
    file: &str,
    opts: &ReadOptions,
) -> Result<(DemoSet, GapReport), DemoError> {
    let mut text = String::new();
    input
        .read_to_string(&mut text)
        .map_err(|source| DemoError::Io {
            file: file.to_owned(),
            source,
        })?;
    let mut rec = Records::new(text.as_bytes(), file);
    let chains = match rec.next_line()? {
        Some((_, header)) => split(header).is_ok_and(|h| h.iter().any(|c| c == "joint")),
        None => false,
    };
    if chains {
        read_chains_with_report(text.as_bytes(), file, opts).map(|(d, r)| (DemoSet::Chains(d), r))
    } else {
        read_points_with_report(text.as_bytes(), file, opts).map(|(d, r)| (DemoSet::Points(d), r))
    }
}

fn open(path: &Path) -> Result<BufReader<File>, DemoError> {
    File::open(path)
        .map(BufReader::new)
        .map_err(|source| DemoError::Io {
            file: path.display().to_string(),
            source,
        })
}

/// Reads the point demos of file `path` (see [`read_points`]).
pub fn read_points_csv(path: &Path, opts: &ReadOptions) -> Result<Vec<PointDemo>, DemoError> {
    read_points(open(path)?, &path.display().to_string(), opts)
}

/// [`read_points_csv`], with what was done about drop-outs.
pub fn read_points_csv_with_report(
    path: &Path,
    opts: &ReadOptions,
) -> Result<(Vec<PointDemo>, GapReport), DemoError> {
    read_points_with_report(open(path)?, &path.display().to_string(), opts)
}

/// Reads the chain demos of file `path` (see [`read_chains`]).
pub fn read_chains_csv(path: &Path, opts: &ReadOptions) -> Result<Vec<ChainDemo>, DemoError> {
    read_chains(open(path)?, &path.display().to_string(), opts)
}

/// [`read_chains_csv`], with what was done about drop-outs.
pub fn read_chains_csv_with_report(
    path: &Path,
    opts: &ReadOptions,
) -> Result<(Vec<ChainDemo>, GapReport), DemoError> {
    read_chains_with_report(open(path)?, &path.display().to_string(), opts)
}

/// Reads file `path` as points or chains, by its header (see [`read_demos`]).
pub fn read_demos_csv(path: &Path, opts: &ReadOptions) -> Result<DemoSet, DemoError> {
    read_demos(open(path)?, &path.display().to_string(), opts)
}

/// [`read_demos_csv`], with what was done about drop-outs.
pub fn read_demos_csv_with_report(
    path: &Path,
    opts: &ReadOptions,
) -> Result<(DemoSet, GapReport), DemoError> {
    read_demos_with_report(open(path)?, &path.display().to_string(), opts)
}

/// Reads a constraints table (`demo,<name>,<name>…`, `demo` may be `clip`) from
/// `input`; `file` names it in errors and becomes [`ConstraintTable::source`].
/// Names must be distinct and non-empty, values finite, demos distinct.
pub fn read_constraints<R: BufRead>(input: R, file: &str) -> Result<ConstraintTable, DemoError> {
    let mut rec = Records::new(input, file);
    let Some((line, text)) = rec.next_line()? else {
        return Err(DemoError::NoHeader {
            file: file.to_owned(),
            expected: CONSTRAINTS_HEADER,
        });
    };
    let names = split(text).map_err(|column| DemoError::BadQuote {
        at: at(file, line, column, &[]),
    })?;
    if names.first().is_none_or(|n| n != "demo" && n != "clip") {
        return Err(DemoError::MissingColumn {
            at: at(file, line, 0, &names),
            column: "demo",
            expected: CONSTRAINTS_HEADER,
        });
    }
    if names.len() < 2 {
        return Err(DemoError::NoConstraintColumns {
            at: at(file, line, 0, &names),
        });
    }
    for (k, n) in names.iter().enumerate().skip(1) {
        if n.is_empty() {
            return Err(DemoError::EmptyField {
                at: at(file, line, k + 1, &names),
            });
        }
        let first = if n == "demo" || n == "clip" {
            Some(0)
        } else {
            names[..k].iter().position(|m| m == n)
        };
        if let Some(first) = first {
            return Err(DemoError::DuplicateColumn {
                at: at(file, line, k + 1, &names),
                first: first + 1,
            });
        }
    }
    let mut table = ConstraintTable {
        names: names[1..].to_vec(),
        ids: Vec::new(),
        values: Vec::new(),
        source: file.to_owned(),
    };
    let mut lines: HashMap<String, usize> = HashMap::new();
    while let Some((line, text)) = rec.next_line()? {
        let f = fields(file, line, text, &names)?;
        let id = f[0].clone();
        if id.is_empty() {
            return Err(DemoError::EmptyField {
                at: rec.at(line, 1, &names),
            });
        }
        if let Some(&first_line) = lines.get(&id) {
            return Err(DemoError::DuplicateDemo {
                at: rec.at(line, 1, &names),
                demo: id,
                first_line,
            });
        }
        let values = f[1..]
            .iter()
            .enumerate()
            .map(|(k, v)| finite(v, || at(file, line, k + 2, &names)))
            .collect::<Result<Vec<_>, _>>()?;
        lines.insert(id.clone(), line);
        table.ids.push(id);
        table.values.push(values);
    }
    if table.ids.is_empty() {
        return Err(DemoError::NoRows {
            file: file.to_owned(),
        });
    }
    Ok(table)
}

/// Reads the constraints table of file `path`.
pub fn read_constraints_csv(path: &Path) -> Result<ConstraintTable, DemoError> {
    read_constraints(open(path)?, &path.display().to_string())
}

// ---------------------------------------------------------------- writing

/// A field as CSV: quoted when it holds a separator, a quote, a line break,
/// leading or trailing spaces, or starts with `#`.
fn quote(field: &str) -> String {
    let needs = field.contains([',', '"', '\n', '\r'])
        || field.starts_with('#')
        || field.starts_with([' ', '\t'])
        || field.ends_with([' ', '\t']);
    if needs {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_owned()
    }
}

fn io(file: &str) -> impl Fn(std::io::Error) -> DemoError + '_ {
    move |source| DemoError::Io {
        file: file.to_owned(),
        source,
    }
}

fn write_comments<W: Write>(out: &mut W, file: &str, comments: &[&str]) -> Result<(), DemoError> {
    for c in comments {
        for line in c.lines() {
            writeln!(out, "# {line}").map_err(io(file))?;
        }
    }
    Ok(())
}

/// Writes point demos as `demo,t,x,y` (all 2D) or `demo,t,x,y,z` (all 3D), each
/// line of `comments` first as a `# ` comment. Every demo is validated first; a
/// mix of dimensions is an error. Numbers are written so that they read back
/// bit-exactly.
pub fn write_points<W: Write>(
    mut out: W,
    file: &str,
    demos: &[PointDemo],
    comments: &[&str],
) -> Result<(), DemoError> {
    let dim = demos.first().map_or(2, |d| d.dim);
    for d in demos {
        d.validate()?;
        if d.dim != dim {
            return Err(DemoError::BadDemo {
                demo: d.id.clone(),
                problem: format!("is {}D in a file of {dim}D demos", d.dim),
            });
        }
    }
    write_comments(&mut out, file, comments)?;
    let header = if dim == 3 {
        "demo,t,x,y,z"
    } else {
        "demo,t,x,y"
    };
    writeln!(out, "{header}").map_err(io(file))?;
    for d in demos {
        let id = quote(&d.id);
        for (t, p) in d.t.iter().zip(&d.points) {
            if dim == 3 {
                writeln!(out, "{id},{t},{},{},{}", p.x, p.y, p.z)
            } else {
                writeln!(out, "{id},{t},{},{}", p.x, p.y)
            }
            .map_err(io(file))?;
        }
    }
    out.flush().map_err(io(file))
}

/// Writes chain demos as `demo,t,joint,x,y,z`, one row per frame and joint in
/// [`ChainDemo::joints`] order, each line of `comments` first as a `# ` comment.
/// Every demo is validated first.
pub fn write_chains<W: Write>(
    mut out: W,
    file: &str,
    demos: &[ChainDemo],
    comments: &[&str],
) -> Result<(), DemoError> {
    for d in demos {
        d.validate()?;
    }
    write_comments(&mut out, file, comments)?;
    writeln!(out, "demo,t,joint,x,y,z").map_err(io(file))?;
    for d in demos {
        let id = quote(&d.id);
        let joints: Vec<String> = d.joints.iter().map(|j| quote(j)).collect();
        for (t, frame) in d.t.iter().zip(&d.frames) {
            for (j, p) in joints.iter().zip(frame) {
                writeln!(out, "{id},{t},{j},{},{},{}", p.x, p.y, p.z).map_err(io(file))?;
            }
        }
    }
    out.flush().map_err(io(file))
}

/// Writes a constraints table as `demo,<name>,…`, comments first.
pub fn write_constraints<W: Write>(
    mut out: W,
    file: &str,
    table: &ConstraintTable,
    comments: &[&str],
) -> Result<(), DemoError> {
    for (id, v) in table.ids.iter().zip(&table.values) {
        if v.len() != table.names.len() || !v.iter().all(|x| x.is_finite()) {
            return Err(DemoError::BadDemo {
                demo: id.clone(),
                problem: format!(
                    "constraints {v:?} are not {} finite numbers",
                    table.names.len()
                ),
            });
        }
    }
    write_comments(&mut out, file, comments)?;
    let header: Vec<String> = std::iter::once("demo".to_owned())
        .chain(table.names.iter().map(|n| quote(n)))
        .collect();
    writeln!(out, "{}", header.join(",")).map_err(io(file))?;
    for (id, v) in table.ids.iter().zip(&table.values) {
        let row: Vec<String> = std::iter::once(quote(id))
            .chain(v.iter().map(|x| x.to_string()))
            .collect();
        writeln!(out, "{}", row.join(",")).map_err(io(file))?;
    }
    out.flush().map_err(io(file))
}

fn create(path: &Path) -> Result<BufWriter<File>, DemoError> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|source| DemoError::Io {
            file: path.display().to_string(),
            source,
        })
}

/// [`write_points`] to file `path` (created or truncated).
pub fn write_points_csv(
    path: &Path,
    demos: &[PointDemo],
    comments: &[&str],
) -> Result<(), DemoError> {
    write_points(create(path)?, &path.display().to_string(), demos, comments)
}

/// [`write_chains`] to file `path` (created or truncated).
pub fn write_chains_csv(
    path: &Path,
    demos: &[ChainDemo],
    comments: &[&str],
) -> Result<(), DemoError> {
    write_chains(create(path)?, &path.display().to_string(), demos, comments)
}

/// [`write_constraints`] to file `path` (created or truncated).
pub fn write_constraints_csv(
    path: &Path,
    table: &ConstraintTable,
    comments: &[&str],
) -> Result<(), DemoError> {
    write_constraints(create(path)?, &path.display().to_string(), table, comments)
}

#[cfg(test)]
mod tests;
