//! The demo's output: a readable report, or one JSON object.

use std::time::Duration;

use mimic_daemon::config::DaemonConfig;
use serde_json::{Value, json};

use super::{Files, Human, Online, PaperRun};
use crate::output::Out;

/// The title.
pub fn header(out: &mut Out) -> std::io::Result<()> {
    out.line("mimic demo: a simulated Stäubli RX90 learns a human movement through its camera")?;
    out.line("            (Al-Zubi & Sommer 2007, §3: continual transfer around obstacles)")?;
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

/// The human model.
pub fn human_line(out: &mut Out, human: &Human, config: &DaemonConfig) -> std::io::Result<()> {
    out.line(&format!(
        "  human model  SYNTHETIC: {} obstacle-avoidance demonstrations on the table,",
        human.demos
    ))?;
    out.line(&format!(
        "               filmed by the daemon's camera ({} x {} px), fitted in the image in {:.1} s",
        config.camera.width,
        config.camera.height,
        human.train_time.as_secs_f64()
    ))?;
    for line in wrap(&human.label, 84) {
        out.line(&format!("               {line}"))?;
    }
    out.flush()
}

/// The scenario.
pub fn scenario_line(out: &mut Out, count: usize, seed: u64) -> std::io::Result<()> {
    out.line(&format!(
        "  scenario     {count} obstacle sizes and positions, learned online in order \
         (default learner, seed {seed})"
    ))?;
    out.line("")?;
    out.flush()
}

/// `text` in lines of at most `width` characters (longer words alone).
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

fn yes_no(b: bool) -> &'static str {
    if b { "yes" } else { "NO" }
}

fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map_or_else(|| "-".to_owned(), |v| format!("{v:.decimals$}"))
}

/// The table, the summary and the files.
pub fn text(
    out: &mut Out,
    online: &Online,
    paper: &PaperRun,
    files: &Files,
    stopped: &str,
    wall: Duration,
) -> std::io::Result<()> {
    let report = &online.outcome.report;
    let width = report
        .constraints
        .iter()
        .map(|c| c.name.chars().count())
        .max()
        .unwrap_or(10)
        .max(10);
    out.line(&format!(
        "  {:>2}  {:<width$}  {:>6}  {:>7}  {:>9}  {:>11}  {:>12}  {:>6}",
        "#", "constraint", "trials", "reward", "Hausdorff", "clearance", "clearance", "solved"
    ))?;
    out.line(&format!(
        "  {:>2}  {:<width$}  {:>6}  {:>7}  {:>9}  {:>11}  {:>12}  {:>6}",
        "", "", "", "(eq.10)", "px", "m (table)", "px (image)", ""
    ))?;
    for (i, c) in report.constraints.iter().enumerate() {
        out.line(&format!(
            "  {:>2}  {:<width$}  {:>6}  {:>7.3}  {:>9.1}  {:>11}  {:>12}  {:>6}",
            i + 1,
            c.name,
            c.trials,
            c.reward,
            c.hausdorff_px,
            opt(c.obstacle_clearance_m, 4),
            opt(c.clearance_px, 1),
            yes_no(c.solved)
        ))?;
    }
    let s = &report.summary;
    let solved = report.constraints.iter().filter(|c| c.solved).count();
    out.line("")?;
    out.line("  summary")?;
    out.line(&format!(
        "    first constraint    {} trials (including the {} calibration moves)",
        s.first_trials, s.calibration_trials
    ))?;
    out.line(&format!(
        "    later constraints   {} trials on average",
        opt(s.later_trials_mean, 1)
    ))?;
    out.line(&format!(
        "    speed-up            {}x (first / later mean: the robot reuses what it learned)",
        opt(s.speedup, 1)
    ))?;
    out.line(&format!(
        "    solved              {solved}/{} ({:.0} %)",
        report.constraints.len(),
        100.0 * s.solved_fraction
    ))?;
    out.line(&format!(
        "    robot DCS           {} units (saved as robot-model.json)",
        s.robot_units
    ))?;
    let secs = online.wall.as_secs_f64();
    out.line(&format!(
        "    online trials       {} in {secs:.1} s wall time ({:.1} trials/s, daemon on the virtual clock)",
        s.total_trials,
        if secs > 0.0 {
            s.total_trials as f64 / secs
        } else {
            0.0
        }
    ))?;
    if let Some(c) = paper.outcome.report.constraints.first() {
        let tree = paper.outcome.details.first().map_or(0, |d| d.tree.len());
        out.line(&format!(
            "    paper learner, offline, first constraint: {} trials ({}, reward {:.3}, \
             Q-tree of {tree} states, {:.1} s)",
            c.trials,
            if c.solved { "solved" } else { "NOT solved" },
            c.reward,
            paper.wall.as_secs_f64()
        ))?;
    }
    out.line("")?;
    for (i, f) in files.written.iter().enumerate() {
        let label = if i == 0 { "  files" } else { "" };
        out.line(&format!("{label:<15}{}", f.display()))?;
    }
    out.line(&format!("  {:<13}{stopped}", "daemon"))?;
    out.line(&format!("  {:<13}{:.1} s", "wall time", wall.as_secs_f64()))?;
    out.flush()
}

/// The daemon the demo ran, for the JSON object.
#[derive(Debug)]
pub struct DaemonInfo<'a> {
    /// Its prefix.
    pub prefix: &'a str,
    /// `child` or `in-process`.
    pub kind: &'a str,
    /// The binary of a child.
    pub binary: Option<&'a str>,
    /// How it stopped.
    pub stopped: &'a str,
}

/// The JSON object: the transfer report's `constraints` and `summary`, and
/// the rest of the demo.
pub fn json(
    daemon: &DaemonInfo<'_>,
    online: &Online,
    paper: &PaperRun,
    files: &Files,
    wall: Duration,
) -> anyhow::Result<Value> {
    let mut value = serde_json::to_value(&online.outcome.report)?;
    let paper_report = paper.outcome.report.constraints.first();
    let extra = json!({
        "human": {
            "synthetic": online.human.label,
            "demos": online.human.demos,
            "train_s": online.human.train_time.as_secs_f64(),
            "camera": [online.config.camera.width, online.config.camera.height],
        },
        "online_wall_s": online.wall.as_secs_f64(),
        "paper_offline": {
            "constraint": paper_report.map(|c| c.name.clone()),
            "trials": paper_report.map(|c| c.trials),
            "solved": paper_report.map(|c| c.solved),
            "reward": paper_report.map(|c| c.reward),
            "tree_states": paper.outcome.details.first().map(|d| d.tree.len()),
            "wall_s": paper.wall.as_secs_f64(),
        },
        "daemon": {
            "prefix": daemon.prefix,
            "kind": daemon.kind,
            "binary": daemon.binary,
            "stopped": daemon.stopped,
        },
        "files": files.written.iter().map(|f| f.display().to_string()).collect::<Vec<_>>(),
        "wall_s": wall.as_secs_f64(),
    });
    if let (Value::Object(map), Value::Object(more)) = (&mut value, extra) {
        map.extend(more);
    }
    Ok(value)
}
