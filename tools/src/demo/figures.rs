//! The demo's files: the robot model and three figures.
//!
//! - `transfer-constraints.png`: one panel per constraint, the human path
//!   (solid) and the path the robot's camera saw on its best trial (dashed,
//!   dots at the way points) in image pixels, v downwards, with the obstacle
//!   and the start and end, the reward on top (the paper's Fig. 23-25). Each
//!   panel is scaled to its own scene (the scenes' starts and ends differ),
//!   at equal scales on u and v.
//! - `human-vs-robot.png`: all constraints overlaid on one image frame, each
//!   with its own start and end.
//! - `q-tree.png`: the paper learner's Q-tree on the first constraint,
//!   projected on the first DCT coefficient of x and of y (Fig. 22).

use std::path::Path;

use anyhow::{Context, anyhow};
use mimic_learner::figure_style::{self, TABLEAU10, bold, font};
use mimic_learner::transfer::continual::{ConstraintDetail, ConstraintReport};
use mimic_learner::transfer::scenario::Constraint;
use mimic_learner::transfer::search::TreeNode;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::{Files, Online, PaperRun};

const HUMAN: RGBColor = figure_style::BLUE;
const ROBOT: RGBColor = figure_style::ORANGE;
const OBSTACLE: RGBColor = figure_style::RED;
const START: RGBColor = figure_style::GREEN;
const END: RGBColor = figure_style::PURPLE;
const GREY: RGBColor = RGBColor(150, 150, 150);
const BEST_PATH: RGBColor = RGBColor(20, 20, 20);
/// For the overlay.
const PALETTE: [RGBColor; 10] = TABLEAU10;

type DrawResult = Result<(), String>;

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Registers the embedded DejaVu Sans with plotters (once per process).
fn register_fonts() -> anyhow::Result<()> {
    Ok(figure_style::register_fonts()?)
}

/// Writes the robot model and the figures into `dir`.
pub fn write_all(dir: &Path, online: &Online, paper: &PaperRun) -> anyhow::Result<Files> {
    register_fonts()?;
    let mut files = Files::default();
    let model = dir.join("robot-model.json");
    online
        .outcome
        .model
        .save(&model)
        .with_context(|| format!("writing {}", model.display()))?;
    files.written.push(model);

    let report = &online.outcome.report.constraints;
    let details = &online.outcome.details;
    let scenes = &online.scenes;
    let path = dir.join("transfer-constraints.png");
    png(&path, grid_size(details.len()), |root| {
        draw_constraints(root, report, scenes, details)
    })?;
    files.written.push(path);

    let path = dir.join("human-vs-robot.png");
    png(&path, (1100 + OVERLAY_LEGEND, 900), |root| {
        draw_overlay(root, report, scenes, details)
    })?;
    files.written.push(path);

    let path = dir.join("q-tree.png");
    let detail = paper
        .outcome
        .details
        .first()
        .ok_or_else(|| anyhow!("the paper learner's run has no constraint"))?;
    let trials = paper
        .outcome
        .report
        .constraints
        .first()
        .map_or(0, |c| c.trials);
    png(&path, (1400, 900), |root| draw_tree(root, detail, trials))?;
    files.written.push(path);
    Ok(files)
}

/// Draws `draw` into the PNG `path` of `size`.
fn png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult,
) -> anyhow::Result<()> {
    let root = BitMapBackend::new(path, size).into_drawing_area();
    let drawn = draw(&root).and_then(|()| root.present().map_err(err));
    drawn.map_err(|e| anyhow!("drawing {}: {e}", path.display()))
}

/// Panel columns for `n` panels.
fn columns(n: usize) -> usize {
    match n {
        0..=3 => n.max(1),
        4 => 2,
        5..=6 => 3,
        7..=8 => 4,
        _ => 5,
    }
}

const PANEL: (u32, u32) = (380, 360);
/// Width of the overlay's legend beside its plot, pixels.
const OVERLAY_LEGEND: u32 = 330;
const GRID_TITLE: u32 = 70;

fn grid_size(n: usize) -> (u32, u32) {
    let cols = columns(n);
    let rows = n.div_ceil(cols).max(1);
    let cols = u32::try_from(cols).unwrap_or(5);
    let rows = u32::try_from(rows).unwrap_or(8);
    (cols * PANEL.0, rows * PANEL.1 + GRID_TITLE)
}

/// The observed points of a trial that the camera saw.
fn seen(detail: &ConstraintDetail) -> Vec<(f64, f64)> {
    detail
        .best
        .image
        .iter()
        .flatten()
        .map(|p| (p[0], p[1]))
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect()
}

/// The bounds in pixels of everything drawn, padded.
fn bounds(details: &[ConstraintDetail]) -> ((f64, f64), (f64, f64)) {
    let mut u = (f64::INFINITY, f64::NEG_INFINITY);
    let mut v = (f64::INFINITY, f64::NEG_INFINITY);
    let mut add = |p: (f64, f64), r: f64| {
        if p.0.is_finite() && p.1.is_finite() {
            u = (u.0.min(p.0 - r), u.1.max(p.0 + r));
            v = (v.0.min(p.1 - r), v.1.max(p.1 + r));
        }
    };
    for d in details {
        for p in &d.task.human {
            add((p[0], p[1]), 0.0);
        }
        for p in seen(d) {
            add(p, 0.0);
        }
        add((d.task.start[0], d.task.start[1]), 0.0);
        add((d.task.end[0], d.task.end[1]), 0.0);
        if let Some(o) = d.task.obstacle {
            add((o.center[0], o.center[1]), o.radius);
        }
    }
    if !(u.0.is_finite() && v.0.is_finite()) {
        return ((0.0, 640.0), (0.0, 480.0));
    }
    let span = (u.1 - u.0).max(v.1 - v.0).max(10.0);
    let pad = 0.08 * span;
    ((u.0 - pad, u.1 + pad), (v.0 - pad, v.1 + pad))
}

/// `xr`, `yr` widened so that a plot of `pw` x `ph` pixels has equal scales.
fn equal_aspect(xr: (f64, f64), yr: (f64, f64), pw: f64, ph: f64) -> ((f64, f64), (f64, f64)) {
    let (xs, ys) = (xr.1 - xr.0, yr.1 - yr.0);
    let per_px = (xs / pw).max(ys / ph);
    let (xm, ym) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
    let (hx, hy) = (0.5 * per_px * pw, 0.5 * per_px * ph);
    ((xm - hx, xm + hx), (ym - hy, ym + hy))
}

fn circle_points(c: [f64; 2], r: f64) -> Vec<(f64, f64)> {
    (0..=64)
        .map(|k| {
            let a = std::f64::consts::TAU * f64::from(k) / 64.0;
            (c[0] + r * a.cos(), c[1] + r * a.sin())
        })
        .collect()
}

/// A short caption of scene `i`: its obstacle's radius (the panel shows
/// where its start, end and obstacle are).
fn short_name(scenes: &[Constraint], i: usize, report: Option<&ConstraintReport>) -> String {
    match scenes.get(i).map(|c| c.obstacle) {
        Some(Some(o)) => format!("r {:.0} mm", o.radius * 1000.0),
        Some(None) => "no obstacle".to_owned(),
        None => report.map_or_else(String::new, |r| r.name.clone()),
    }
}

/// Figure (a): a panel per constraint.
fn draw_constraints<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    reports: &[ConstraintReport],
    scenes: &[Constraint],
    details: &[ConstraintDetail],
) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    let (title, grid) = root.split_vertically(GRID_TITLE);
    title
        .draw(&Text::new(
            "Human (SYNTHETIC) vs robot trajectories in the camera image, one panel per constraint",
            (12, 8),
            bold(20.0),
        ))
        .map_err(err)?;
    title
        .draw(&Text::new(
            "wide blue line: the human path for this scene;  orange dashes and dots: the robot's best \
             trial as its camera saw it;  red: obstacle;  green square: start;  purple triangle: end",
            (12, 38),
            font(14.0),
        ))
        .map_err(err)?;
    if details.is_empty() {
        return Ok(());
    }
    let cols = columns(details.len());
    let rows = details.len().div_ceil(cols);
    let panels = grid.split_evenly((rows, cols));
    for (i, (detail, area)) in details.iter().zip(&panels).enumerate() {
        let report = reports.get(i);
        let caption = match report {
            Some(r) => format!(
                "{}. {}: reward {:.3}, {} trials{}",
                i + 1,
                short_name(scenes, i, report),
                r.reward,
                r.trials,
                match (r.solved, r.truth.map(|t| t.solved)) {
                    (false, _) => " (unsolved)",
                    (true, Some(false)) => " (truth: unsolved)",
                    _ => "",
                }
            ),
            None => format!("{}.", i + 1),
        };
        // Each panel on its own scene: the starts and ends differ.
        let (ur, vr) = bounds(std::slice::from_ref(detail));
        let (pw, ph) = (f64::from(PANEL.0 - 60), f64::from(PANEL.1 - 70));
        let (ur, vr) = equal_aspect(ur, vr, pw, ph);
        let mut chart = ChartBuilder::on(area)
            .caption(caption, font(14.0))
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(40)
            // v grows downwards, as in the image.
            .build_cartesian_2d(ur.0..ur.1, vr.1..vr.0)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_labels(5)
            .y_labels(5)
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .x_desc("u, px")
            .y_desc("v, px")
            .label_style(font(11.0))
            .axis_desc_style(font(12.0))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        draw_one(&mut chart, detail, HUMAN, ROBOT, true)?;
    }
    Ok(())
}

/// One constraint's obstacle, human path, robot path, start and end.
fn draw_one<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    detail: &ConstraintDetail,
    human: RGBColor,
    robot: RGBColor,
    markers: bool,
) -> DrawResult {
    let task = &detail.task;
    if let Some(o) = task.obstacle {
        let rim = circle_points(o.center, o.radius);
        let fill = if markers {
            OBSTACLE.mix(0.18)
        } else {
            human.mix(0.08)
        };
        chart
            .draw_series(std::iter::once(Polygon::new(rim.clone(), fill.filled())))
            .map_err(err)?;
        let edge = if markers { OBSTACLE } else { human };
        chart
            .draw_series(std::iter::once(PathElement::new(rim, edge.stroke_width(2))))
            .map_err(err)?;
    }
    chart
        .draw_series(LineSeries::new(
            task.human.iter().map(|p| (p[0], p[1])),
            human.mix(0.75).stroke_width(if markers { 5 } else { 3 }),
        ))
        .map_err(err)?;
    let seen = seen(detail);
    chart
        .draw_series(DashedLineSeries::new(
            seen.iter().copied(),
            6,
            4,
            robot.stroke_width(if markers { 2 } else { 1 }),
        ))
        .map_err(err)?;
    chart
        .draw_series(seen.iter().map(|&p| Circle::new(p, 3, robot.filled())))
        .map_err(err)?;
    if markers {
        let s = (task.start[0], task.start[1]);
        let e = (task.end[0], task.end[1]);
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(s) + Rectangle::new([(-6, -6), (6, 6)], START.filled()),
            ))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(e) + TriangleMarker::new((0, 0), 8, END.filled()),
            ))
            .map_err(err)?;
    }
    Ok(())
}

/// Figure (c): all constraints overlaid.
fn draw_overlay<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    reports: &[ConstraintReport],
    scenes: &[Constraint],
    details: &[ConstraintDetail],
) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    // The legend beside the plot, not over it: the scenes fill the image.
    let (plot, legend) =
        root.split_horizontally(root.dim_in_pixel().0.saturating_sub(OVERLAY_LEGEND));
    let (w, h) = plot.dim_in_pixel();
    let (ur, vr) = bounds(details);
    let (ur, vr) = equal_aspect(ur, vr, f64::from(w) - 110.0, f64::from(h) - 120.0);
    let mut chart = ChartBuilder::on(&plot)
        .caption(
            "Human (solid) vs robot as its camera saw it (dashed), all scenes",
            bold(20.0),
        )
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(ur.0..ur.1, vr.1..vr.0)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .x_desc("u (pixels, right)")
        .y_desc("v (pixels, down)")
        .label_style(font(13.0))
        .axis_desc_style(font(15.0))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    for (i, detail) in details.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        draw_one(&mut chart, detail, colour, colour, false)?;
    }
    // Every scene's own start and end, in its colour, outlined in black so
    // that they stand out on the paths.
    for (i, d) in details.iter().enumerate() {
        let colour = PALETTE[i % PALETTE.len()];
        let s = (d.task.start[0], d.task.start[1]);
        let e = (d.task.end[0], d.task.end[1]);
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(s)
                    + Rectangle::new([(-7, -7), (7, 7)], colour.filled())
                    + Rectangle::new([(-7, -7), (7, 7)], BLACK.stroke_width(1)),
            ))
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(e)
                    + TriangleMarker::new((0, 0), 11, BLACK.filled())
                    + TriangleMarker::new((0, 0), 8, colour.filled()),
            ))
            .map_err(err)?;
    }

    let mut y = 60;
    legend
        .draw(&Text::new(
            "scene: start -> end (m), radius",
            (10, y - 30),
            bold(14.0),
        ))
        .map_err(err)?;
    for i in 0..details.len() {
        let colour = PALETTE[i % PALETTE.len()];
        let label = match scenes.get(i) {
            Some(c) => format!("{}. {}", i + 1, super::report::scene_label(c)),
            None => format!("{}. {}", i + 1, short_name(scenes, i, reports.get(i))),
        };
        legend
            .draw(&PathElement::new(
                vec![(10, y), (34, y)],
                colour.stroke_width(3),
            ))
            .map_err(err)?;
        legend
            .draw(&Text::new(label, (42, y - 8), font(13.0)))
            .map_err(err)?;
        y += 24;
    }
    y += 12;
    legend
        .draw(
            &(EmptyElement::at((22, y))
                + Rectangle::new([(-7, -7), (7, 7)], GREY.filled())
                + Rectangle::new([(-7, -7), (7, 7)], BLACK.stroke_width(1))),
        )
        .map_err(err)?;
    legend
        .draw(&Text::new(
            "start (in the scene's colour)",
            (42, y - 8),
            font(13.0),
        ))
        .map_err(err)?;
    y += 26;
    legend
        .draw(
            &(EmptyElement::at((22, y))
                + TriangleMarker::new((0, 0), 11, BLACK.filled())
                + TriangleMarker::new((0, 0), 8, GREY.filled())),
        )
        .map_err(err)?;
    legend
        .draw(&Text::new("end", (42, y - 8), font(13.0)))
        .map_err(err)?;
    y += 26;
    legend
        .draw(&Text::new(
            "circles: the obstacles",
            (10, y - 8),
            font(13.0),
        ))
        .map_err(err)?;
    Ok(())
}

/// Colour of `t` in 0 (worst) ..= 1 (best): red to green.
fn reward_colour(t: f64) -> RGBColor {
    let t = t.clamp(0.0, 1.0);
    let mix = |a: u8, b: u8| (f64::from(a) + t * (f64::from(b) - f64::from(a))).round() as u8;
    RGBColor(mix(214, 44), mix(39, 160), mix(40, 44))
}

/// Figure (b): the Q-tree.
fn draw_tree<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    detail: &ConstraintDetail,
    trials: usize,
) -> DrawResult {
    root.fill(&WHITE).map_err(err)?;
    let (title_area, rest) = root.split_vertically(60);
    draw_tree_title(&title_area, detail.tree.len(), trials)?;
    let (plot_area, legend_area) =
        rest.split_horizontally(rest.dim_in_pixel().0.saturating_sub(330));
    let layout = TreeLayout::new(detail);
    draw_tree_chart(&plot_area, detail, &layout)?;
    draw_tree_legend(&legend_area, detail, &layout)
}

/// Where the Q-tree's states go in the figure and how they are marked.
struct TreeLayout {
    /// Each state at its first two DCT coefficients, a1 of x and a1 of y.
    points: Vec<(f64, f64)>,
    /// The best trial at the same coordinates.
    best_trial: (f64, f64),
    /// The axes' ranges, with a margin.
    x_range: (f64, f64),
    y_range: (f64, f64),
    /// Each state's number of children.
    children: Vec<usize>,
    /// The best state: the best trial's, or (when the best trial is an
    /// action the tree did not keep as a state) the best-rewarded state.
    target: Option<usize>,
    /// The states from the root to `target`.
    path: Vec<(f64, f64)>,
    /// Each state's reward rank in [0, 1] (rewards span decades).
    rank: Vec<f64>,
    /// The lowest and highest finite rewards.
    reward_range: (f64, f64),
}

impl TreeLayout {
    fn new(detail: &ConstraintDetail) -> TreeLayout {
        let tree: &[TreeNode] = &detail.tree;
        let m = tree.first().map_or(1, |n| (n.theta.len() / 2).max(1));
        let xy = |theta: &[f64]| {
            (
                theta.first().copied().unwrap_or(0.0),
                theta.get(m).copied().unwrap_or(0.0),
            )
        };
        let points: Vec<(f64, f64)> = tree.iter().map(|n| xy(&n.theta)).collect();
        let best_trial = xy(&detail.best.theta);
        let range = |f: fn(&(f64, f64)) -> f64| {
            let (lo, hi) = points
                .iter()
                .chain(std::iter::once(&best_trial))
                .map(f)
                .filter(|v| v.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                });
            if lo.is_finite() {
                let span = (hi - lo).max(1e-3);
                (lo - 0.06 * span, hi + 0.06 * span)
            } else {
                (-0.01, 0.01)
            }
        };
        let (x_range, y_range) = (range(|p| p.0), range(|p| p.1));
        let mut children = vec![0usize; tree.len()];
        for n in tree {
            if let Some(p) = n.parent
                && let Some(c) = children.get_mut(p)
            {
                *c += 1;
            }
        }
        let target = detail.best_node.or_else(|| {
            tree.iter()
                .enumerate()
                .max_by(|a, b| a.1.reward.total_cmp(&b.1.reward))
                .map(|(i, _)| i)
        });
        let mut path = Vec::new();
        let mut at = target;
        while let Some(i) = at {
            if path.len() > tree.len() {
                break;
            }
            let Some(n) = tree.get(i) else { break };
            path.push(points[i]);
            at = n.parent;
        }
        path.reverse();
        let mut order: Vec<usize> = (0..tree.len()).collect();
        order.sort_by(|&a, &b| tree[a].reward.total_cmp(&tree[b].reward));
        let mut rank = vec![0.0; tree.len()];
        let last = tree.len().saturating_sub(1).max(1) as f64;
        for (r, &i) in order.iter().enumerate() {
            rank[i] = r as f64 / last;
        }
        let finite = tree.iter().map(|n| n.reward).filter(|r| r.is_finite());
        let lo = finite.clone().fold(f64::INFINITY, f64::min);
        let hi = finite.fold(f64::NEG_INFINITY, f64::max);
        TreeLayout {
            points,
            best_trial,
            x_range,
            y_range,
            children,
            target,
            path,
            rank,
            reward_range: (lo, hi),
        }
    }
}

fn draw_tree_title<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    states: usize,
    trials: usize,
) -> DrawResult {
    area.draw(&Text::new(
        format!(
            "Q-tree of the paper learner (tree Q-learning), first constraint: {states} states, {trials} trials"
        ),
        (15, 8),
        bold(20.0),
    ))
    .map_err(err)?;
    area.draw(&Text::new(
        "states projected on the first two DCT coefficients, a1 of x (theta[0]) and a1 of y \
         (theta[m]), metres about the workspace centre; the start state is the null trajectory (0)",
        (15, 36),
        font(14.0),
    ))
    .map_err(err)
}

/// The states, the edges, the path to the best state and the markers.
fn draw_tree_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    detail: &ConstraintDetail,
    layout: &TreeLayout,
) -> DrawResult {
    let tree: &[TreeNode] = &detail.tree;
    let points = &layout.points;
    let (xr, yr) = (layout.x_range, layout.y_range);
    let mut chart = ChartBuilder::on(area)
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_label_formatter(&|v| format!("{v:.3}"))
        .y_label_formatter(&|v| format!("{v:.3}"))
        .x_desc("DCT coefficient a1 of x, m")
        .y_desc("DCT coefficient a1 of y, m")
        .label_style(font(13.0))
        .axis_desc_style(font(15.0))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    // Edges parent -> child.
    chart
        .draw_series(tree.iter().enumerate().filter_map(|(i, n)| {
            let p = n.parent?;
            Some(PathElement::new(
                vec![*points.get(p)?, points[i]],
                GREY.stroke_width(1),
            ))
        }))
        .map_err(err)?;
    // Segment by segment: plotters joins a thick polyline with miters, which
    // spike at the tree's sharp turns.
    chart
        .draw_series(
            layout
                .path
                .windows(2)
                .map(|w| PathElement::new(vec![w[0], w[1]], BEST_PATH.stroke_width(3))),
        )
        .map_err(err)?;
    // Nodes, coloured by the rank of the reward: leaves circles, branching
    // nodes diamonds, others dots.
    for (i, n) in tree.iter().enumerate() {
        if n.parent.is_none() {
            continue;
        }
        let c = reward_colour(layout.rank[i]).filled();
        let p = points[i];
        match layout.children[i] {
            0 => chart.draw_series(std::iter::once(Circle::new(p, 5, c))),
            1 => chart.draw_series(std::iter::once(Circle::new(p, 3, c))),
            _ => chart.draw_series(std::iter::once(
                EmptyElement::at(p) + Polygon::new(vec![(0, -8), (8, 0), (0, 8), (-8, 0)], c),
            )),
        }
        .map_err(err)?;
    }
    if let Some(i) = tree.iter().position(|n| n.parent.is_none()) {
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(points[i]) + Rectangle::new([(-8, -8), (8, 8)], BLUE.filled()),
            ))
            .map_err(err)?;
    }
    if let Some(b) = layout.target.and_then(|i| points.get(i).copied()) {
        chart
            .draw_series(std::iter::once(
                EmptyElement::at(b) + Circle::new((0, 0), 11, BLACK.stroke_width(3)),
            ))
            .map_err(err)?;
    }
    if detail.best_node.is_none() {
        chart
            .draw_series(std::iter::once(Cross::new(
                layout.best_trial,
                9,
                BLACK.stroke_width(3),
            )))
            .map_err(err)?;
    }
    Ok(())
}

/// The legend, beside the plot.
fn draw_tree_legend<DB: DrawingBackend>(
    legend_area: &DrawingArea<DB, Shift>,
    detail: &ConstraintDetail,
    layout: &TreeLayout,
) -> DrawResult {
    let grey = RGBColor(120, 120, 120).filled();
    let mut y = 40;
    let mut entry = |label: String, draw: &dyn Fn(i32) -> DrawResult| -> DrawResult {
        draw(y)?;
        legend_area
            .draw(&Text::new(label, (45, y - 8), font(14.0)))
            .map_err(err)?;
        y += 30;
        Ok(())
    };
    entry("start state (null trajectory)".into(), &|y| {
        legend_area
            .draw(&Rectangle::new([(12, y - 7), (26, y + 7)], BLUE.filled()))
            .map_err(err)
    })?;
    entry("branching state (2+ children)".into(), &|y| {
        legend_area
            .draw(&Polygon::new(
                vec![(19, y - 8), (27, y), (19, y + 8), (11, y)],
                grey,
            ))
            .map_err(err)
    })?;
    entry("leaf state".into(), &|y| {
        legend_area
            .draw(&Circle::new((19, y), 5, grey))
            .map_err(err)
    })?;
    entry("state on a path (1 child)".into(), &|y| {
        legend_area
            .draw(&Circle::new((19, y), 3, grey))
            .map_err(err)
    })?;
    entry(
        if detail.best_node.is_some() {
            "best state (the best trial)".to_owned()
        } else {
            "best-rewarded state".to_owned()
        },
        &|y| {
            legend_area
                .draw(&Circle::new((19, y), 9, BLACK.stroke_width(3)))
                .map_err(err)
        },
    )?;
    if detail.best_node.is_none() {
        entry("best trial (an action, not a state)".into(), &|y| {
            legend_area
                .draw(&Cross::new((19, y), 8, BLACK.stroke_width(3)))
                .map_err(err)
        })?;
    }
    entry(
        format!(
            "path start -> best ({} steps)",
            layout.path.len().saturating_sub(1)
        ),
        &|y| {
            legend_area
                .draw(&PathElement::new(
                    vec![(6, y), (32, y)],
                    BEST_PATH.stroke_width(3),
                ))
                .map_err(err)
        },
    )?;
    entry("edge parent -> child".into(), &|y| {
        legend_area
            .draw(&PathElement::new(
                vec![(6, y), (32, y)],
                GREY.stroke_width(1),
            ))
            .map_err(err)
    })?;
    entry("colour: rank of the reward (eq. 10)".into(), &|y| {
        legend_area
            .draw(&Circle::new((12, y), 5, reward_colour(0.0).filled()))
            .map_err(err)?;
        legend_area
            .draw(&Circle::new((26, y), 5, reward_colour(1.0).filled()))
            .map_err(err)
    })?;
    let (lo, hi) = layout.reward_range;
    entry(format!("red: worst {lo:.2}, green: best {hi:.2}"), &|_| {
        Ok(())
    })?;
    Ok(())
}
