//! The figure `mimic plot` draws from a recording: the end-effector path on
//! the table with the scene, the marker path in the image, and the joints over
//! time.
//!
//! ```text
//! +--------------------------------+--------------------------------+
//! | (a) end effector on the table  | (b) marker in the camera image |
//! |     x, y metres, equal aspect, |     u right, v down, pixels,   |
//! |     workspace and obstacles    |     the image bounds           |
//! +--------------------------------+--------------------------------+
//! | (c) joint positions, rad, over time, s                          |
//! +-----------------------------------------------------------------+
//! |     joint velocities, rad/s, over time, s                       |
//! +-----------------------------------------------------------------+
//! ```
//!
//! Long series are decimated for drawing ([`decimate`]) to at most
//! [`MAX_POINTS`] points per series, keeping every bucket's first, last,
//! smallest and largest values, so that no extreme disappears.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use mimic_learner::figure_style::{self, TABLEAU10, bold, font};

use crate::recording::Recording;

/// Most points drawn per series.
pub const MAX_POINTS: usize = 5000;
/// Default figure size, pixels.
pub const DEFAULT_SIZE: (u32, u32) = (1600, 1200);
/// Smallest figure side accepted, pixels.
pub const MIN_SIDE: u32 = 300;
/// Largest figure side accepted, pixels.
pub const MAX_SIDE: u32 = 10_000;

/// The six joint colours (the first six of Tableau 10).
const JOINT_COLOURS: [RGBColor; 6] = [
    TABLEAU10[0],
    TABLEAU10[1],
    TABLEAU10[2],
    TABLEAU10[3],
    TABLEAU10[4],
    TABLEAU10[5],
];
const PATH_COLOUR: RGBColor = figure_style::BLUE;
const OBSTACLE_COLOUR: RGBColor = figure_style::RED;
const GREY: RGBColor = RGBColor(140, 140, 140);
const START_COLOUR: RGBColor = figure_style::GREEN;
const END_COLOUR: RGBColor = figure_style::RED;

/// What the figure is written as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlotFormat {
    /// A PNG bitmap.
    Png,
    /// An SVG drawing.
    Svg,
}

impl PlotFormat {
    /// The format of `path`, from its extension (`.png`, `.svg`).
    pub fn of(path: &Path) -> Option<PlotFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "png" => Some(PlotFormat::Png),
            "svg" => Some(PlotFormat::Svg),
            _ => None,
        }
    }
}

/// Failures of drawing the figure.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The output file's extension is neither `.png` nor `.svg`.
    #[error("cannot tell the figure format of {path}: name it .png or .svg")]
    UnknownFormat {
        /// The file.
        path: String,
    },
    /// A side outside [`MIN_SIDE`]..=[`MAX_SIDE`].
    #[error("figure size {width} x {height} is outside {MIN_SIDE}..={MAX_SIDE} pixels a side")]
    BadSize {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
    /// The embedded font could not be registered.
    #[error("the embedded font could not be loaded")]
    Font,
    /// Drawing or writing failed.
    #[error("drawing {path}: {reason}")]
    Draw {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
}

/// Registers the embedded DejaVu Sans with plotters (once per process).
fn register_fonts() -> Result<(), PlotError> {
    figure_style::register_fonts().map_err(|_| PlotError::Font)
}

/// Draws the figure of `recording` into `out` (`.png` or `.svg`), `width` x
/// `height` pixels.
pub fn plot(
    recording: &Recording,
    out: &Path,
    width: u32,
    height: u32,
) -> Result<PlotFormat, PlotError> {
    let shown = out.display().to_string();
    let format = PlotFormat::of(out).ok_or_else(|| PlotError::UnknownFormat {
        path: shown.clone(),
    })?;
    if !(MIN_SIDE..=MAX_SIDE).contains(&width) || !(MIN_SIDE..=MAX_SIDE).contains(&height) {
        return Err(PlotError::BadSize { width, height });
    }
    register_fonts()?;
    let draw_error = |reason: String| PlotError::Draw {
        path: shown.clone(),
        reason,
    };
    match format {
        PlotFormat::Png => {
            let root = BitMapBackend::new(out, (width, height)).into_drawing_area();
            draw(&root, recording).map_err(draw_error)?;
            root.present().map_err(|e| draw_error(e.to_string()))?;
        }
        PlotFormat::Svg => {
            let root = SVGBackend::new(out, (width, height)).into_drawing_area();
            draw(&root, recording).map_err(draw_error)?;
            root.present().map_err(|e| draw_error(e.to_string()))?;
        }
    }
    Ok(format)
}

/// Indices of `0..len` to draw: all when `len <= max_points`; otherwise
/// `len` is cut into buckets and each bucket keeps its first and last index
/// and, for every key, the index of its smallest and largest (non-NaN) value,
/// in increasing order. The global extremes of every key are therefore kept.
/// At most `max(max_points, 2 + 2 * keys.len())` indices.
pub fn decimate(len: usize, max_points: usize, keys: &[&dyn Fn(usize) -> f64]) -> Vec<usize> {
    if len <= max_points {
        return (0..len).collect();
    }
    let per_bucket = 2 + 2 * keys.len();
    let buckets = (max_points / per_bucket).max(1);
    let mut out = Vec::with_capacity(buckets * per_bucket);
    let mut picks = Vec::with_capacity(per_bucket);
    for b in 0..buckets {
        let start = b * len / buckets;
        let end = (b + 1) * len / buckets;
        if start >= end {
            continue;
        }
        picks.clear();
        picks.push(start);
        picks.push(end - 1);
        for key in keys {
            let mut lo: Option<(usize, f64)> = None;
            let mut hi: Option<(usize, f64)> = None;
            for i in start..end {
                let v = key(i);
                if v.is_nan() {
                    continue;
                }
                if lo.is_none_or(|(_, l)| v < l) {
                    lo = Some((i, v));
                }
                if hi.is_none_or(|(_, h)| v > h) {
                    hi = Some((i, v));
                }
            }
            picks.extend(lo.map(|(i, _)| i));
            picks.extend(hi.map(|(i, _)| i));
        }
        picks.sort_unstable();
        picks.dedup();
        out.extend_from_slice(&picks);
    }
    out
}

type DrawResult = Result<(), String>;

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// A range around `values` (finite ones), padded by 5 % (at least `min_span`).
fn padded(values: impl Iterator<Item = f64>, min_span: f64) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !(lo.is_finite() && hi.is_finite()) {
        return None;
    }
    let span = (hi - lo).max(min_span);
    let mid = 0.5 * (lo + hi);
    Some((mid - 0.55 * span, mid + 0.55 * span))
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, rec: &Recording) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    let (w, h) = root.dim_in_pixel();
    let scale = (f64::from(w.min(h)) / 1200.0).clamp(0.5, 4.0);
    let title = match (rec.states.first(), rec.states.last()) {
        (Some(a), Some(b)) => format!(
            "mimic recording of '{}': cycles {}..{} (t = {:.3}..{:.3} s), {} states, {} commands, {} markers",
            rec.info.prefix,
            a.cycle,
            b.cycle,
            a.time_s,
            b.time_s,
            rec.states.len(),
            rec.commands.len(),
            rec.markers.len()
        ),
        _ => format!("mimic recording of '{}': no state samples", rec.info.prefix),
    };
    let framed = root.margin((8.0 * scale) as u32, 0, 0, 0);
    let body = framed.titled(&title, bold(22.0 * scale)).map_err(err)?;
    let (_, bh) = body.dim_in_pixel();
    let (top, bottom) = body.split_vertically(bh / 2);
    let (tw, _) = top.dim_in_pixel();
    let (table, image) = top.split_horizontally(tw / 2);
    let (_, lh) = bottom.dim_in_pixel();
    let (positions, velocities) = bottom.split_vertically(lh / 2);
    draw_table(&table, rec, scale)?;
    draw_image(&image, rec, scale)?;
    draw_joints(&positions, rec, scale, JointSeries::Position)?;
    draw_joints(&velocities, rec, scale, JointSeries::Velocity)?;
    Ok(())
}

/// Margin and label-area sizes of a panel, pixels.
struct Layout {
    margin: u32,
    x_label: u32,
    y_label: u32,
}

impl Layout {
    fn new(scale: f64) -> Layout {
        Layout {
            margin: (12.0 * scale) as u32,
            x_label: (45.0 * scale) as u32,
            y_label: (70.0 * scale) as u32,
        }
    }

    /// The plotting area's size in a panel of `dim` pixels.
    fn plot_size(&self, dim: (u32, u32)) -> (f64, f64) {
        let w = dim.0.saturating_sub(2 * self.margin + self.y_label).max(1);
        let h = dim.1.saturating_sub(2 * self.margin + self.x_label).max(1);
        (f64::from(w), f64::from(h))
    }

    fn chart<'a, DB: DrawingBackend>(
        &self,
        area: &'a DrawingArea<DB, Shift>,
    ) -> ChartBuilder<'a, 'a, DB> {
        let mut b = ChartBuilder::on(area);
        b.margin(self.margin)
            .x_label_area_size(self.x_label)
            .y_label_area_size(self.y_label);
        b
    }
}

fn no_data<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    scale: f64,
) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    area.draw_text(
        text,
        &font(18.0 * scale).pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Center,
            plotters::style::text_anchor::VPos::Center,
        )),
        ((w / 2) as i32, (h / 2) as i32),
    )
    .map_err(err)
}

fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
    scale: f64,
) -> DrawResult {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .label_font(font(14.0 * scale))
        .draw()
        .map_err(err)
}

/// Decimals for tick labels of an axis spanning `span`: enough to tell about
/// ten ticks apart.
fn decimals_for(span: f64) -> usize {
    let step = (span / 10.0).abs();
    if !step.is_finite() || step == 0.0 {
        return 2;
    }
    (-step.log10().floor()).clamp(0.0, 6.0) as usize
}

/// A tick label with `decimals` decimals; never "-0.00".
fn tick(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_owned(),
        _ => text,
    }
}

/// A closed polygon approximating a circle, in data coordinates.
fn circle_points(x: f64, y: f64, r: f64) -> Vec<(f64, f64)> {
    (0..=64)
        .map(|i| {
            let a = f64::from(i) / 64.0 * std::f64::consts::TAU;
            (x + r * a.cos(), y + r * a.sin())
        })
        .collect()
}

/// Panel (a): the end-effector path on the table, the workspace and the obstacles.
fn draw_table<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rec: &Recording,
    scale: f64,
) -> DrawResult {
    let area = area
        .titled(
            "(a) End effector on the table, seen from above",
            bold(18.0 * scale),
        )
        .map_err(err)?;
    let states = &rec.states;
    let scene = rec.scenes.last();
    // Every obstacle that existed during the recording: those of the last
    // revision, and those removed before it.
    let mut current = Vec::new();
    let mut removed = Vec::new();
    if let Some(last) = scene {
        current.extend_from_slice(last.obstacles());
        for s in &rec.scenes {
            for o in s.obstacles() {
                if !current.iter().any(|c| c.id == o.id)
                    && !removed
                        .iter()
                        .any(|r: &mimic_shm_types::Obstacle| r.id == o.id)
                {
                    removed.push(*o);
                }
            }
        }
    }
    let workspace: Vec<[f64; 2]> = scene.map(|s| s.workspace.to_vec()).unwrap_or_default();
    let obstacles_x = current
        .iter()
        .chain(&removed)
        .flat_map(|o| [o.x - o.radius, o.x + o.radius]);
    let obstacles_y = current
        .iter()
        .chain(&removed)
        .flat_map(|o| [o.y - o.radius, o.y + o.radius]);
    let xs = states
        .iter()
        .map(|s| s.ee[0])
        .chain(workspace.iter().map(|c| c[0]))
        .chain(obstacles_x);
    let ys = states
        .iter()
        .map(|s| s.ee[1])
        .chain(workspace.iter().map(|c| c[1]))
        .chain(obstacles_y);
    let (Some(xr), Some(yr)) = (padded(xs, 0.05), padded(ys, 0.05)) else {
        return no_data(&area, "no end-effector positions in this recording", scale);
    };
    // Equal aspect: widen the range that is short for its side.
    let layout = Layout::new(scale);
    let (pw, ph) = layout.plot_size(area.dim_in_pixel());
    let (xr, yr) = equal_aspect(xr, yr, pw, ph);
    let mut chart = layout
        .chart(&area)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(err)?;
    let (dx, dy) = (decimals_for(xr.1 - xr.0), decimals_for(yr.1 - yr.0));
    chart
        .configure_mesh()
        .x_label_formatter(&|v| tick(*v, dx))
        .y_label_formatter(&|v| tick(*v, dy))
        .x_desc("x (m, robot base frame)")
        .y_desc("y (m)")
        .label_style(font(13.0 * scale))
        .axis_desc_style(font(15.0 * scale))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    if workspace.len() == 4 {
        let mut quad: Vec<(f64, f64)> = workspace.iter().map(|c| (c[0], c[1])).collect();
        quad.push(quad[0]);
        chart
            .draw_series(std::iter::once(PathElement::new(
                quad,
                GREY.stroke_width(2),
            )))
            .map_err(err)?
            .label("workspace")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREY.stroke_width(2)));
    }
    if !removed.is_empty() {
        chart
            .draw_series(
                removed.iter().map(|o| {
                    PathElement::new(circle_points(o.x, o.y, o.radius), GREY.stroke_width(1))
                }),
            )
            .map_err(err)?
            .label(format!("removed obstacles ({})", removed.len()))
            .legend(|(x, y)| Circle::new((x + 10, y), 5, GREY.stroke_width(1)));
    }
    if !current.is_empty() {
        chart
            .draw_series(current.iter().map(|o| {
                Polygon::new(
                    circle_points(o.x, o.y, o.radius),
                    OBSTACLE_COLOUR.mix(0.3).filled(),
                )
            }))
            .map_err(err)?;
        chart
            .draw_series(current.iter().map(|o| {
                PathElement::new(
                    circle_points(o.x, o.y, o.radius),
                    OBSTACLE_COLOUR.stroke_width(2),
                )
            }))
            .map_err(err)?
            .label(format!("obstacles ({})", current.len()))
            .legend(|(x, y)| Circle::new((x + 10, y), 5, OBSTACLE_COLOUR.mix(0.5).filled()));
    }
    let finite: Vec<(f64, f64)> = states
        .iter()
        .map(|s| (s.ee[0], s.ee[1]))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    let keep = decimate(
        finite.len(),
        MAX_POINTS,
        &[&|i| finite[i].0, &|i| finite[i].1],
    );
    chart
        .draw_series(LineSeries::new(
            keep.iter().map(|&i| finite[i]),
            PATH_COLOUR.stroke_width(2),
        ))
        .map_err(err)?
        .label("end-effector path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PATH_COLOUR.stroke_width(2)));
    if let (Some(&first), Some(&last)) = (finite.first(), finite.last()) {
        let r = (5.0 * scale) as i32;
        chart
            .draw_series(std::iter::once(Circle::new(
                first,
                r,
                START_COLOUR.filled(),
            )))
            .map_err(err)?
            .label("start")
            .legend(move |(x, y)| Circle::new((x + 10, y), r, START_COLOUR.filled()));
        chart
            .draw_series(std::iter::once(Cross::new(
                last,
                r + 2,
                END_COLOUR.stroke_width(3),
            )))
            .map_err(err)?
            .label("end")
            .legend(move |(x, y)| Cross::new((x + 10, y), r, END_COLOUR.stroke_width(3)));
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, scale)
}

/// Widens `xr` or `yr` so that a metre is as long on both axes of a `pw` x `ph`
/// plotting area.
fn equal_aspect(xr: (f64, f64), yr: (f64, f64), pw: f64, ph: f64) -> ((f64, f64), (f64, f64)) {
    let (xs, ys) = (xr.1 - xr.0, yr.1 - yr.0);
    let per_px = (xs / pw).max(ys / ph);
    let (xm, ym) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
    let (hx, hy) = (0.5 * per_px * pw, 0.5 * per_px * ph);
    ((xm - hx, xm + hx), (ym - hy, ym + hy))
}

/// Panel (b): the marker path in image coordinates.
fn draw_image<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rec: &Recording,
    scale: f64,
) -> DrawResult {
    let area = area
        .titled("(b) Marker in the camera image", bold(18.0 * scale))
        .map_err(err)?;
    let Some(first) = rec.markers.first() else {
        return no_data(&area, "no camera frames in this recording", scale);
    };
    let (iw, ih) = (
        f64::from(first.width.max(1)),
        f64::from(first.height.max(1)),
    );
    let seen: Vec<(f64, f64)> = rec
        .markers
        .iter()
        .filter(|m| m.found)
        .filter_map(|m| Some((m.u?, m.v?)))
        .filter(|(u, v)| u.is_finite() && v.is_finite())
        .collect();
    let missing = rec.markers.len() - seen.len();
    let layout = Layout::new(scale);
    let (pw, ph) = layout.plot_size(area.dim_in_pixel());
    let pad = 0.03 * iw.max(ih);
    let (ur, vr) = equal_aspect((-pad, iw + pad), (-pad, ih + pad), pw, ph);
    // v grows downwards, as in the image.
    let mut chart = layout
        .chart(&area)
        .build_cartesian_2d(ur.0..ur.1, vr.1..vr.0)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_label_formatter(&|v| tick(*v, 0))
        .y_label_formatter(&|v| tick(*v, 0))
        .x_desc("u (pixels, right)")
        .y_desc("v (pixels, down)")
        .label_style(font(13.0 * scale))
        .axis_desc_style(font(15.0 * scale))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    let bounds = vec![(0.0, 0.0), (iw, 0.0), (iw, ih), (0.0, ih), (0.0, 0.0)];
    chart
        .draw_series(std::iter::once(PathElement::new(
            bounds,
            BLACK.stroke_width(2),
        )))
        .map_err(err)?
        .label(format!("image {} x {} px", first.width, first.height))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    let keep = decimate(seen.len(), MAX_POINTS, &[&|i| seen[i].0, &|i| seen[i].1]);
    chart
        .draw_series(LineSeries::new(
            keep.iter().map(|&i| seen[i]),
            PATH_COLOUR.stroke_width(2),
        ))
        .map_err(err)?
        .label(format!("marker path ({} frames found)", seen.len()))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PATH_COLOUR.stroke_width(2)));
    let r = (3.0 * scale).max(2.0) as i32;
    chart
        .draw_series(
            keep.iter()
                .map(|&i| Circle::new(seen[i], r, PATH_COLOUR.filled())),
        )
        .map_err(err)?;
    // The legend entry that says how many frames are not drawn.
    chart
        .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
        .map_err(err)?
        .label(format!("not found: {missing} frames (not drawn)"))
        .legend(move |(x, y)| Cross::new((x + 10, y), r + 2, GREY.stroke_width(2)));
    legend(&mut chart, SeriesLabelPosition::LowerRight, scale)
}

#[derive(Clone, Copy, PartialEq)]
enum JointSeries {
    Position,
    Velocity,
}

/// Panel (c): measured joint positions or velocities over time.
fn draw_joints<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rec: &Recording,
    scale: f64,
    which: JointSeries,
) -> DrawResult {
    let (title, y_desc) = match which {
        JointSeries::Position => ("(c) Joint positions (measured)", "position (rad)"),
        JointSeries::Velocity => ("     Joint velocities (measured)", "velocity (rad/s)"),
    };
    let area = area.titled(title, bold(18.0 * scale)).map_err(err)?;
    let states = &rec.states;
    let value = |s: &mimic_shm_types::StateSample, j: usize| match which {
        JointSeries::Position => s.joints[j],
        JointSeries::Velocity => s.joint_vel[j],
    };
    let tr = padded(states.iter().map(|s| s.time_s), 1e-3);
    let vr = padded(
        states.iter().flat_map(|s| (0..6).map(move |j| value(s, j))),
        1e-3,
    );
    let (Some(tr), Some(vr)) = (tr, vr) else {
        return no_data(&area, "no state samples in this recording", scale);
    };
    let layout = Layout::new(scale);
    let mut chart = layout
        .chart(&area)
        .build_cartesian_2d(tr.0..tr.1, vr.0..vr.1)
        .map_err(err)?;
    let (dt, dv) = (decimals_for(tr.1 - tr.0), decimals_for(vr.1 - vr.0));
    chart
        .configure_mesh()
        .x_label_formatter(&|v| tick(*v, dt))
        .y_label_formatter(&|v| tick(*v, dv))
        .x_desc("control time (s)")
        .y_desc(y_desc)
        .label_style(font(13.0 * scale))
        .axis_desc_style(font(15.0 * scale))
        .light_line_style(BLACK.mix(0.05))
        .draw()
        .map_err(err)?;
    for (j, colour) in JOINT_COLOURS.iter().enumerate() {
        let points: Vec<(f64, f64)> = states
            .iter()
            .map(|s| (s.time_s, value(s, j)))
            .filter(|(t, v)| t.is_finite() && v.is_finite())
            .collect();
        let keep = decimate(points.len(), MAX_POINTS, &[&|i| points[i].1]);
        let colour = *colour;
        chart
            .draw_series(LineSeries::new(
                keep.iter().map(|&i| points[i]),
                colour.stroke_width(2),
            ))
            .map_err(err)?
            .label(format!("J{}", j + 1))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight, scale)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::{MarkerRecord, RecordingInfo};
    use crate::testutil::TempPath;
    use mimic_shm_types::{Obstacle, SceneSample, StateSample};

    #[test]
    fn decimation_keeps_extremes_and_order() {
        let n = 100_000;
        let values: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 / n as f64;
                (t * 40.0).sin() + if i == 77_777 { 50.0 } else { 0.0 }
                    - if i == 3 { 9.0 } else { 0.0 }
            })
            .collect();
        let keep = decimate(n, 5000, &[&|i| values[i]]);
        assert!(keep.len() <= 5000, "{}", keep.len());
        assert!(keep.windows(2).all(|w| w[0] < w[1]));
        assert!(keep.contains(&77_777) && keep.contains(&3));
        assert_eq!(keep.first(), Some(&0));
        assert_eq!(keep.last(), Some(&(n - 1)));
        // Every bucket's min and max survive: the drawn envelope is the true one.
        let max_kept = keep.iter().map(|&i| values[i]).fold(f64::MIN, f64::max);
        assert_eq!(max_kept, 50.0 + (77_777.0f64 / n as f64 * 40.0).sin());
        // Short series pass through.
        assert_eq!(
            decimate(10, 5000, &[&|i| values[i]]),
            (0..10).collect::<Vec<_>>()
        );
        // NaN is skipped, never picked as an extreme.
        let with_nan = [1.0, f64::NAN, 3.0, -2.0, f64::NAN, 0.0];
        let keep = decimate(6, 4, &[&|i| with_nan[i]]);
        assert!(keep.contains(&2) && keep.contains(&3));
    }

    #[test]
    fn tick_labels_are_short_and_never_negative_zero() {
        assert_eq!(tick(-0.0001, 2), "0.00");
        assert_eq!(tick(-0.0, 0), "0");
        assert_eq!(tick(-0.25, 2), "-0.25");
        assert_eq!(decimals_for(1.0), 1);
        assert_eq!(decimals_for(20.0), 0);
        assert_eq!(decimals_for(0.7), 2);
        assert_eq!(decimals_for(f64::NAN), 2);
    }

    #[test]
    fn equal_aspect_gives_equal_scales() {
        let ((x0, x1), (y0, y1)) = equal_aspect((0.0, 1.0), (0.0, 0.1), 400.0, 300.0);
        assert!(((x1 - x0) / 400.0 - (y1 - y0) / 300.0).abs() < 1e-12);
        assert!(x1 - x0 >= 1.0 && x0 <= 0.0 && x1 >= 1.0);
        assert!(y0 <= 0.0 && y1 >= 0.1);
    }

    /// A synthetic recording: a circle drawn by the gripper, its marker path,
    /// two obstacles.
    pub(crate) fn synthetic() -> Recording {
        let states: Vec<StateSample> = (0..20_000u64)
            .map(|c| {
                let mut s = StateSample::zeroed();
                let t = c as f64 * 0.001;
                s.cycle = c;
                s.time_s = t;
                s.period_s = 0.001;
                s.ee = [0.6 + 0.1 * (t).cos(), 0.1 * (t).sin(), 0.3];
                for j in 0..6 {
                    s.joints[j] = (t * (j + 1) as f64 * 0.3).sin() * 0.5;
                    s.joint_vel[j] = (t * (j + 1) as f64 * 0.3).cos() * 0.15 * (j + 1) as f64;
                }
                s
            })
            .collect();
        let markers = (0..500u64)
            .map(|f| {
                let t = f as f64 * 0.04;
                let found = f % 50 != 0;
                MarkerRecord {
                    frame: f,
                    cycle: f * 40,
                    time_s: t,
                    found,
                    u: found.then_some(400.0 + 150.0 * t.cos()),
                    v: found.then_some(300.0 + 80.0 * t.sin()),
                    status: if found { "found" } else { "occluded" }.into(),
                    pixels: Some(300),
                    width: 800,
                    height: 600,
                    scene_revision: 1,
                }
            })
            .collect();
        let mut scene = SceneSample::empty();
        scene.revision = 2;
        scene.workspace = [[0.45, -0.35], [0.8, -0.35], [0.8, 0.35], [0.45, 0.35]];
        scene.count = 1;
        scene.obstacles[0] = Obstacle {
            id: 2,
            x: 0.6,
            y: 0.0,
            radius: 0.04,
            height: 0.3,
        };
        let mut earlier = scene;
        earlier.revision = 1;
        earlier.obstacles[0].id = 1;
        earlier.obstacles[0].x = 0.7;
        Recording {
            info: RecordingInfo::new("synthetic", "", 0.001),
            counters: None,
            states,
            commands: Vec::new(),
            events: Vec::new(),
            scenes: vec![earlier, scene],
            markers,
            images: 0,
            image_pngs: Vec::new(),
        }
    }

    #[test]
    fn the_png_is_drawn_and_not_blank() {
        let out = TempPath::with_ext("plot", "png");
        assert_eq!(
            plot(&synthetic(), &out.0, 1200, 900).unwrap(),
            PlotFormat::Png
        );
        let bytes = std::fs::read(&out.0).unwrap();
        let (w, h, pixels) = crate::recording::decode_png(&bytes).unwrap();
        assert_eq!((w, h), (1200, 900));
        let is_white = |p: &[u8]| p.iter().all(|&c| c >= 250);
        let inked = pixels.chunks_exact(3).filter(|p| !is_white(p)).count();
        let share = inked as f64 / (w * h) as f64;
        assert!(share > 0.02 && share < 0.6, "inked share {share}");
        // Text was drawn: the title band holds dark pixels.
        let title_band = &pixels[..3 * w as usize * 30];
        assert!(
            title_band
                .chunks_exact(3)
                .filter(|p| p.iter().all(|&c| c < 100))
                .count()
                > 100
        );
        // The joint colours are there.
        for c in JOINT_COLOURS {
            assert!(
                pixels.chunks_exact(3).any(|p| p == [c.0, c.1, c.2]),
                "colour {c:?} missing"
            );
        }
    }

    #[test]
    fn the_svg_is_valid_and_holds_the_panels() {
        let out = TempPath::with_ext("plot", "svg");
        assert_eq!(
            plot(&synthetic(), &out.0, 1600, 1200).unwrap(),
            PlotFormat::Svg
        );
        let text = std::fs::read_to_string(&out.0).unwrap();
        assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
        for needle in [
            "End effector on the table",
            "Marker in the camera image",
            "Joint positions",
            "Joint velocities",
            "x (m, robot base frame)",
            "v (pixels, down)",
            "not found: 10 frames",
            "obstacles (1)",
            "J6",
        ] {
            assert!(text.contains(needle), "missing {needle}");
        }
        // Parses as XML: balanced tags (a cheap check without an XML crate).
        assert_eq!(text.matches("<svg").count(), text.matches("</svg>").count());
    }

    #[test]
    fn an_empty_recording_still_draws() {
        let mut rec = synthetic();
        rec.states.clear();
        rec.markers.clear();
        rec.scenes.clear();
        let out = TempPath::with_ext("plot-empty", "png");
        plot(&rec, &out.0, 800, 600).unwrap();
        let out = TempPath::with_ext("plot-bad", "jpg");
        assert!(matches!(
            plot(&rec, &out.0, 800, 600),
            Err(PlotError::UnknownFormat { .. })
        ));
        let out = TempPath::with_ext("plot-small", "png");
        assert!(matches!(
            plot(&rec, &out.0, 10, 600),
            Err(PlotError::BadSize { .. })
        ));
    }
}
