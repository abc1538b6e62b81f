//! The demo's output: a readable report, or one JSON object.

use std::time::Duration;

use mimic_shm_types::StateSample;
use serde_json::{Value, json};

use super::Drawing;
use super::canvas::{Canvas, TopView};
use super::trace::Trace;
use crate::output::Out;

/// Plot resolution, metres per Braille dot.
const METRES_PER_DOT: f64 = 0.0035;
/// Above this deviation from the star or its plane the report adds a note.
const NOTE_THRESHOLD_M: f64 = 0.001;
/// Free space around the figure in the plot, metres.
const PLOT_MARGIN: f64 = 0.01;

fn mm(m: f64) -> String {
    format!("{:.3} mm", m * 1e3)
}

/// The title.
pub fn header(out: &mut Out) -> std::io::Result<()> {
    out.line("mimic demo: a simulated Stäubli RX90 draws a five-pointed star")?;
    out.line("")?;
    out.flush()
}

/// How the daemon runs.
pub fn daemon_line(out: &mut Out, how: &str, prefix: &str) -> std::io::Result<()> {
    out.line(&format!("  daemon       {how}"))?;
    out.line(&format!(
        "               prefix {prefix}, simulated arm, virtual clock"
    ))?;
    out.flush()
}

/// Where the arm starts.
pub fn arm_line(out: &mut Out, s: &StateSample) -> std::io::Result<()> {
    out.line(&format!(
        "  arm          at rest over ({:.3}, {:.3}) m, tool pointing down at z = {:.3} m, {:.0} Hz loop",
        s.ee[0],
        s.ee[1],
        s.ee[2],
        if s.period_s > 0.0 { 1.0 / s.period_s } else { 0.0 }
    ))?;
    out.line("")?;
    out.flush()
}

/// One goal, once it finished.
pub fn step_line(out: &mut Out, label: &str, what: &str, t: &Trace) -> std::io::Result<()> {
    let left = format!("  {label:<12} {what} ");
    let right = format!(" finished after {} cycles", t.cycles());
    let dots = 68usize.saturating_sub(left.chars().count()).max(3);
    out.line(&format!("{left}{}{right}", ".".repeat(dots)))?;
    out.flush()
}

/// The measured path seen from above, one string per line.
fn plot(d: &Drawing) -> Vec<String> {
    let outline = d.star.outline();
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in &outline {
        x0 = x0.min(p[0]);
        x1 = x1.max(p[0]);
        y0 = y0.min(p[1]);
        y1 = y1.max(p[1]);
    }
    let (x0, x1) = (x0 - PLOT_MARGIN, x1 + PLOT_MARGIN);
    let (y0, y1) = (y0 - PLOT_MARGIN, y1 + PLOT_MARGIN);
    let cols = ((y1 - y0) / METRES_PER_DOT / 2.0).ceil() as usize;
    let rows = ((x1 - x0) / METRES_PER_DOT / 4.0).ceil() as usize;
    let mut canvas = Canvas::new(cols, rows);
    let view = TopView::new(x1, y1, METRES_PER_DOT);
    let mut prev: Option<(f64, f64)> = None;
    for s in &d.drawing.samples {
        let dot = view.dot([s.ee[0], s.ee[1]]);
        match prev {
            Some(p) => canvas.line(p, dot),
            None => canvas.set(dot.0, dot.1),
        }
        prev = Some(dot);
    }
    let mut lines = vec![format!(
        "      the measured gripper path, seen from above (+x up, +y left):"
    )];
    let body = canvas.lines();
    let last = body.len().saturating_sub(1);
    for (i, l) in body.into_iter().enumerate() {
        let axis = match i {
            0 => format!("  x {x1:.2} ┤"),
            i if i == last => format!("  x {x0:.2} ┤"),
            _ => "         │".to_owned(),
        };
        lines.push(format!("{axis}{l}"));
    }
    let left = format!("y {y1:+.2}");
    let right = format!("y {y0:+.2}");
    lines.push(format!(
        "          {left}{}{right}",
        " ".repeat(cols.saturating_sub(left.len() + right.len()))
    ));
    lines.push(
        format!(
            "          {:^cols$}",
            format!("(the robot's base is {x0:.2} m further down)")
        )
        .trim_end()
        .to_owned(),
    );
    lines
}

/// The full report after the daemon stopped.
pub fn text(out: &mut Out, d: &Drawing, stopped: &str, wall: Duration) -> std::io::Result<()> {
    let m = &d.metrics;
    out.line("")?;
    for line in plot(d) {
        out.line(&line)?;
    }
    out.line("")?;
    let speedup = if m.wall_s > 0.0 {
        m.simulated_s / m.wall_s
    } else {
        0.0
    };
    let deadline_misses = d.drawing.samples.last().map_or(0, |s| s.deadline_misses);
    let lines = [
        "  what the arm did while drawing the star".to_owned(),
        format!(
            "    waypoints         {} sent ({} per stroke, 5 strokes), commanded {:.1} s",
            d.waypoints.len(),
            d.star.points_per_stroke,
            d.star_s
        ),
        format!(
            "    control cycles    {} = {:.3} s simulated, in {:.3} s of wall time ({speedup:.0}x real time)",
            m.cycles, m.simulated_s, m.wall_s
        ),
        format!(
            "    state samples     {} recorded, {} missed",
            m.samples, m.missed
        ),
        format!(
            "    gripper path      {:.4} m long (the star's outline: {:.4} m)",
            m.path_length_m, m.outline_length_m
        ),
        format!(
            "    off the outline   max {}, mean {} (the daemon's reference curve: max {})",
            mm(m.max_deviation_m),
            mm(m.mean_deviation_m),
            mm(m.reference_max_deviation_m)
        ),
        format!(
            "    waypoints passed  all within {} (closest approach, worst: waypoint {})",
            mm(m.worst_waypoint_miss_m),
            m.worst_waypoint + 1
        ),
        format!(
            "    final position    {} from the first tip, height held within {}",
            mm(m.final_error_m),
            mm(m.height_error_m)
        ),
        format!(
            "    peak joint speed  J{} at {:.0}% of its limit ({:.0} of {:.0} deg/s)",
            m.peak_speed_joint + 1,
            m.peak_speed_fraction * 100.0,
            m.peak_speed_rad_s.to_degrees(),
            m.peak_speed_limit_rad_s.to_degrees()
        ),
        format!(
            "    peak gripper      {:.3} m/s in the plane",
            m.peak_ee_speed_m_s
        ),
        format!("    deadline misses   {deadline_misses}"),
    ];
    for line in lines {
        out.line(&line)?;
    }
    let strayed = m.max_deviation_m.max(m.height_error_m);
    if strayed > NOTE_THRESHOLD_M {
        out.line(&format!(
            "    note              the gripper strayed up to {} from the star or its plane,",
            mm(strayed)
        ))?;
        out.line(&format!(
            "                      while the reference curve it tracks stays within {}:",
            mm(m.reference_max_deviation_m)
        ))?;
        out.line("                      the difference is the controller's tracking error")?;
    }
    let lines = [
        String::new(),
        format!("  daemon       {stopped}"),
        format!("  wall time    {:.2} s in all", wall.as_secs_f64()),
    ];
    for line in lines {
        out.line(&line)?;
    }
    out.flush()
}

fn goal_json(t: &Trace, commanded_s: f64) -> Value {
    let period = t.samples.first().map_or(0.0, |s| s.period_s);
    json!({
        "goal_id": t.goal_id,
        "result": "finished",
        "commanded_s": commanded_s,
        "cycles": t.cycles(),
        "simulated_s": t.cycles() as f64 * period,
        "wall_s": t.wall.as_secs_f64(),
        "final_ee": t.end.ee,
        "final_joints": t.end.joints,
    })
}

/// The `demo --json` object.
pub fn json(
    prefix: &str,
    kind: &str,
    binary: Option<&str>,
    d: &Drawing,
    stopped: &str,
    wall: Duration,
) -> Value {
    let m = &d.metrics;
    json!({
        "prefix": prefix,
        "daemon": kind,
        "daemon_bin": binary,
        "daemon_stopped": stopped,
        "figure": {
            "name": "five-pointed star",
            "center": d.star.center,
            "radius_m": d.star.radius,
            "corners": d.star.outline(),
            "waypoints": d.waypoints.len(),
        },
        "initial_ee": d.initial.ee,
        "approach": goal_json(&d.approach, d.approach_s),
        "star": goal_json(&d.drawing, d.star_s),
        "samples": m.samples,
        "missed_samples": m.missed,
        "path_length_m": m.path_length_m,
        "outline_length_m": m.outline_length_m,
        "max_deviation_m": m.max_deviation_m,
        "reference_max_deviation_m": m.reference_max_deviation_m,
        "mean_deviation_m": m.mean_deviation_m,
        "worst_waypoint_miss_m": m.worst_waypoint_miss_m,
        "worst_waypoint_index": m.worst_waypoint,
        "final_error_m": m.final_error_m,
        "height_error_m": m.height_error_m,
        "peak_joint_speed": {
            "joint_index": m.peak_speed_joint,
            "fraction_of_limit": m.peak_speed_fraction,
            "speed_rad_s": m.peak_speed_rad_s,
            "limit_rad_s": m.peak_speed_limit_rad_s,
        },
        "peak_ee_speed_m_s": m.peak_ee_speed_m_s,
        "deadline_misses": d.drawing.samples.last().map_or(0, |s| s.deadline_misses),
        "wall_s": wall.as_secs_f64(),
    })
}
