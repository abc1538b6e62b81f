//! The demo's output: a readable report, or one JSON object.

use std::time::Duration;

use mimic_config::DaemonConfig;
use mimic_learner::transfer::scenario::Constraint;
use mimic_learner::transfer::scenes::SceneSetOptions;
use serde_json::{Value, json};

use super::{Files, Human, Online, PaperRun};
use crate::output::Out;

/// A scene the demo did not solve, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Unsolved {
    /// Its index in the scene set.
    pub index: usize,
    /// Why, in words.
    pub why: String,
}

/// `v <= limit` (false when either is NaN, as in the truth test).
fn at_most(v: f64, limit: f64) -> bool {
    v <= limit
}

/// The scenes not solved: by the robot's own success test, or (where the
/// robot knows it, as the simulator does) by the truth of the best trial.
/// Empty when the demo worked.
pub fn unsolved(online: &Online) -> Vec<Unsolved> {
    let tol = &online.reward;
    online
        .outcome
        .report
        .constraints
        .iter()
        .enumerate()
        .filter_map(|(index, c)| {
            let mut why = Vec::new();
            if !c.solved {
                why.push(format!(
                    "not solved by the robot's test (best reward {:.3}, Hausdorff {:.1} px)",
                    c.reward, c.hausdorff_px
                ));
            }
            if let Some(t) = c.truth.filter(|t| !t.solved) {
                let mut failed = Vec::new();
                for (what, e) in [("start", t.start_error_m), ("end", t.end_error_m)] {
                    if !at_most(e, tol.truth_endpoint_tolerance_m) {
                        failed.push(format!(
                            "{what} {:.1} mm off (tolerance {:.0} mm)",
                            1000.0 * e,
                            1000.0 * tol.truth_endpoint_tolerance_m
                        ));
                    }
                }
                if let Some(m) = t.clearance_m.filter(|m| !at_most(0.0, *m)) {
                    failed.push(format!(
                        "the tool hit the obstacle ({:.1} mm deep, approach move included)",
                        -1000.0 * m
                    ));
                }
                if !at_most(t.hausdorff_px, tol.hausdorff_tolerance_px) {
                    failed.push(format!(
                        "shape {:.1} px from the human path (tolerance {:.0} px)",
                        t.hausdorff_px, tol.hausdorff_tolerance_px
                    ));
                }
                if failed.is_empty() {
                    failed.push("the truth test failed".to_owned());
                }
                let lead = if c.solved {
                    "solved by the robot's test, NOT by the truth: "
                } else {
                    "nor by the truth: "
                };
                why.push(format!("{lead}{}", failed.join("; ")));
            }
            (!why.is_empty()).then(|| Unsolved {
                index,
                why: why.join("; "),
            })
        })
        .collect()
}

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

/// The scenario: the scene set and how it was drawn.
pub fn scenario_line(
    out: &mut Out,
    scenes: &[Constraint],
    o: &SceneSetOptions,
    seed: u64,
) -> std::io::Result<()> {
    out.line(&format!(
        "  scenes       {} drawn from seed {seed} (the scenes the evaluation measures): start and \
         end anywhere",
        scenes.len()
    ))?;
    out.line(&format!(
        "               in the workspace, at least {:.2} m apart, an obstacle of radius {:.0}-{:.0} mm \
         across the",
        o.min_length_m,
        o.radius_m[0] * 1000.0,
        o.radius_m[1] * 1000.0
    ))?;
    out.line(
        "               line on either side; learned online in order (default learner), each \
         scene",
    )?;
    out.line("               starting from what the robot learned on the ones before")?;
    out.line("")?;
    out.flush()
}

/// A scene in a few characters: start and end (metres) and the obstacle's
/// radius.
pub fn scene_label(c: &Constraint) -> String {
    let r = c.obstacle.map_or_else(
        || "no obstacle".to_owned(),
        |o| format!("r {:.0} mm", o.radius * 1000.0),
    );
    format!(
        "({:.2}, {:.2}) -> ({:.2}, {:.2})  {r}",
        c.start[0], c.start[1], c.end[0], c.end[1]
    )
}

/// Which start a search used, with the remembered scenes named by their
/// row (`neighbour #2`) rather than by their long names.
fn start_label(used: &str, names: &[&str]) -> String {
    for prefix in ["neighbour ", "step from "] {
        if let Some(name) = used.strip_prefix(prefix)
            && let Some(i) = names.iter().position(|n| *n == name)
        {
            return format!("{prefix}#{}", i + 1);
        }
    }
    used.to_owned()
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
    let labels: Vec<String> = report
        .constraints
        .iter()
        .enumerate()
        .map(|(i, c)| {
            online
                .scenes
                .get(i)
                .map_or_else(|| c.name.clone(), scene_label)
        })
        .collect();
    let width = labels
        .iter()
        .map(|l| l.chars().count())
        .max()
        .unwrap_or(10)
        .max(24);
    out.line("  the robot's view: through its camera and its four-corner map")?;
    out.line(&format!(
        "  {:>2}  {:<width$}  {:>6}  {:>7}  {:>9}  {:>11}  {:>12}  {:>6}",
        "#",
        "scene: start -> end (m)",
        "trials",
        "reward",
        "Hausdorff",
        "clearance",
        "clearance",
        "solved"
    ))?;
    out.line(&format!(
        "  {:>2}  {:<width$}  {:>6}  {:>7}  {:>9}  {:>11}  {:>12}  {:>6}",
        "", "", "", "(eq.10)", "px", "m (table)", "px (image)", ""
    ))?;
    for (i, c) in report.constraints.iter().enumerate() {
        out.line(&format!(
            "  {:>2}  {:<width$}  {:>6}  {:>7.3}  {:>9.1}  {:>11}  {:>12}  {:>6}",
            i + 1,
            labels[i],
            c.trials,
            c.reward,
            c.hausdorff_px,
            opt(c.obstacle_clearance_m, 4),
            opt(c.clearance_px, 1),
            yes_no(c.solved)
        ))?;
    }
    let names: Vec<&str> = report.constraints.iter().map(|c| c.name.as_str()).collect();
    let tol = &online.reward;
    out.line("")?;
    out.line(
        "  where each search started, and the truth of its best trial (the simulator: the arm's \
         true path;",
    )?;
    out.line(&format!(
        "  solved = start and end within {:.0} mm, no contact of the tool with the obstacle, \
         Hausdorff within {:.0} px)",
        1000.0 * tol.truth_endpoint_tolerance_m,
        tol.hausdorff_tolerance_px
    ))?;
    out.line(&format!(
        "  {:>2}  {:<16}  {:>9}  {:>9}  {:>9}  {:>9}  {:>9}  {:>6}",
        "#", "search started", "start", "end", "clearance", "Hausdorff", "Hausdorff", "solved"
    ))?;
    out.line(&format!(
        "  {:>2}  {:<16}  {:>9}  {:>9}  {:>9}  {:>9}  {:>9}  {:>6}",
        "", "from", "error mm", "error mm", "mm (3-D)", "mm", "px", "(truth)"
    ))?;
    for (i, c) in report.constraints.iter().enumerate() {
        let start = start_label(&c.start.used, &names);
        match &c.truth {
            Some(t) => out.line(&format!(
                "  {:>2}  {:<16}  {:>9.1}  {:>9.1}  {:>9}  {:>9}  {:>9.1}  {:>6}",
                i + 1,
                start,
                1000.0 * t.start_error_m,
                1000.0 * t.end_error_m,
                opt(t.clearance_m.map(|m| 1000.0 * m), 1),
                opt(t.hausdorff_m.map(|m| 1000.0 * m), 1),
                t.hausdorff_px,
                yes_no(t.solved)
            ))?,
            None => out.line(&format!(
                "  {:>2}  {:<16}  (no truth: the robot cannot know it)",
                i + 1,
                start
            ))?,
        }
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
    let truths: Vec<bool> = report
        .constraints
        .iter()
        .filter_map(|c| c.truth.map(|t| t.solved))
        .collect();
    match s.truth_solved_fraction {
        Some(f) => out.line(&format!(
            "    truth solved        {}/{} ({:.0} %, judged by the simulator on the arm's true path)",
            truths.iter().filter(|&&b| b).count(),
            truths.len(),
            100.0 * f
        ))?,
        None => out.line("    truth solved        - (the robot cannot know the truth)")?,
    }
    let unsolved = unsolved(online);
    if !unsolved.is_empty() {
        out.line(&format!(
            "    NOT SOLVED          {} of {} scenes:",
            unsolved.len(),
            report.constraints.len()
        ))?;
        for u in &unsolved {
            out.line(&format!(
                "                          #{} {}",
                u.index + 1,
                u.why
            ))?;
        }
    }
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
            "    paper learner, offline, first constraint: {} trials ({}{}, reward {:.3}, \
             Q-tree of {tree} states, {:.1} s)",
            c.trials,
            if c.solved { "solved" } else { "NOT solved" },
            match c.truth {
                Some(t) if t.solved => ", truth: solved",
                Some(_) => ", truth: NOT solved",
                None => "",
            },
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
    let n = report.constraints.len();
    if unsolved.is_empty() {
        out.line(&format!(
            "  {:<13}all {n} scenes solved, by the robot's test and by the truth",
            "result"
        ))?;
    } else {
        out.line(&format!(
            "  {:<13}FAILED: {} of {n} scenes not solved (see NOT SOLVED above; exit code 1)",
            "result",
            unsolved.len()
        ))?;
    }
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
        "scenes": {
            "seed": online.outcome.report.summary.seed,
            "options": online.scene_options,
            "constraints": online.scenes.iter().map(|c| json!({
                "name": c.name,
                "start": c.start,
                "end": c.end,
                "obstacle": c.obstacle.map(|o| json!({"center": o.center, "radius": o.radius})),
            })).collect::<Vec<_>>(),
        },
        "unsolved": unsolved(online).iter().map(|u| json!({
            "index": u.index,
            "name": online.outcome.report.constraints.get(u.index).map(|c| c.name.clone()),
            "why": u.why,
        })).collect::<Vec<_>>(),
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
