//! `mimic scene`: list the workspace scene, add and remove obstacles.

use mimic_shm_types::Rejection;
use mimic_shm_types::{CommandKind, CommandRequest, RejectReason, SceneSample};

use crate::cli::{AddObstacleArgs, RemoveObstacleArgs, SceneListArgs};
use crate::json::{self, Reason};
use crate::link::{self, STATE_TIMEOUT};
use crate::output::{Exit, Out};

/// Runs `scene list`.
pub fn run_list(prefix: &str, args: &SceneListArgs) -> anyhow::Result<Exit> {
    let mut client = link::connect(prefix)?;
    let scene = client.scene(STATE_TIMEOUT)?;
    let mut out = Out::new();
    if args.json {
        out.json_pretty(&json::scene(&scene))?;
    } else {
        for line in text(prefix, &scene) {
            out.line(&line)?;
        }
    }
    out.flush()?;
    Ok(Exit::Success)
}

/// The readable scene, one string per line.
pub fn text(prefix: &str, s: &SceneSample) -> Vec<String> {
    let corners = s
        .workspace
        .iter()
        .map(|c| format!("({:.3}, {:.3})", c[0], c[1]))
        .collect::<Vec<_>>()
        .join(" ");
    let mut lines = vec![
        format!(
            "scene of prefix '{prefix}': revision {} (since cycle {}), {} obstacles",
            s.revision,
            s.cycle,
            s.obstacles().len()
        ),
        format!("  workspace corners (m)  {corners}"),
        format!(
            "  table z {:.3} m; marker disc radius {:.3} m, {:.3} m above the flange",
            s.table_z, s.marker_radius, s.marker_offset
        ),
    ];
    if !s.obstacles().is_empty() {
        lines.push("      id         x (m)     y (m)  radius (m)  height (m)".to_owned());
        for o in s.obstacles() {
            lines.push(format!(
                "  {:>6}  {:>12.4}  {:>8.4}  {:>10.4}  {:>10.4}",
                o.id, o.x, o.y, o.radius, o.height
            ));
        }
    }
    lines
}

/// The field an obstacle rejection's index names.
fn field(index: Option<u32>) -> Option<&'static str> {
    match index? {
        0 => Some("x"),
        1 => Some("y"),
        2 => Some("radius (--r)"),
        3 => Some("height"),
        _ => None,
    }
}

/// `out_of_range (...; field radius (--r))`.
fn rejection_text(r: &Rejection) -> String {
    match field(r.index) {
        Some(f) if r.reason != RejectReason::UnknownObstacle => {
            format!("{} ({}; field {f})", r.reason.name(), r.reason.describe())
        }
        _ => format!("{} ({})", r.reason.name(), r.reason.describe()),
    }
}

/// Runs `scene add-obstacle`.
pub fn run_add(prefix: &str, args: &AddObstacleArgs) -> anyhow::Result<Exit> {
    let mut client = link::connect(prefix)?;
    let id = client.next_request_id();
    let name = CommandKind::AddObstacle.name();
    let request = CommandRequest::add_obstacle(id, args.x, args.y, args.r, args.height);
    let outcome = match request {
        Ok(req) => {
            let reply = link::send(&mut client, &req)?;
            reply
                .outcome()
                .map(|()| (reply.goal_id, reply.cycle))
                .map_err(|r| (r, reply.cycle))
        }
        Err(r) => {
            let cycle = link::latest(&mut client)?.cycle;
            Err((r, cycle))
        }
    };
    report(args.json, name, outcome, |id, cycle| {
        format!("obstacle {id} added at cycle {cycle}")
    })
}

/// Runs `scene remove-obstacle`.
pub fn run_remove(prefix: &str, args: &RemoveObstacleArgs) -> anyhow::Result<Exit> {
    let mut client = link::connect(prefix)?;
    let request_id = client.next_request_id();
    let reply = link::send(
        &mut client,
        &CommandRequest::remove_obstacle(request_id, args.id),
    )?;
    let outcome = reply
        .outcome()
        .map(|()| (args.id, reply.cycle))
        .map_err(|r| (r, reply.cycle));
    report(
        args.json,
        CommandKind::RemoveObstacle.name(),
        outcome,
        |id, cycle| format!("obstacle {id} removed at cycle {cycle}"),
    )
}

fn report(
    as_json: bool,
    name: &str,
    outcome: Result<(u64, u64), (Rejection, u64)>,
    done: impl Fn(u64, u64) -> String,
) -> anyhow::Result<Exit> {
    let mut out = Out::new();
    let exit = match &outcome {
        Ok(_) => Exit::Success,
        Err(_) => Exit::Rejected,
    };
    match outcome {
        Ok((id, cycle)) => {
            if as_json {
                out.json(&json::scene_outcome(
                    name,
                    "accepted",
                    &Reason::default(),
                    cycle,
                    Some(id),
                ))?;
            } else {
                out.line(&done(id, cycle))?;
            }
        }
        Err((r, cycle)) => {
            if as_json {
                let reason = link::rejection_reason(&r);
                out.json(&json::scene_outcome(name, "rejected", &reason, cycle, None))?;
            } else {
                out.line(&format!(
                    "{name} rejected at cycle {cycle}: {}",
                    rejection_text(&r)
                ))?;
            }
        }
    }
    out.flush()?;
    Ok(exit)
}
