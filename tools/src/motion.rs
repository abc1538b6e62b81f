//! `mimic move`, `stop`, `estop` and `reset`: send one command, report its outcome.

use std::time::Duration;

use anyhow::Context;
use mimic_shm_types::Rejection;
use mimic_shm_types::{AbortReason, CommandKind, CommandRequest, GoalEventKind};

use crate::cli::{MoveArgs, SimpleArgs};
use crate::json::{self, ArmAt, Reason};
use crate::link::{self, degrees, point, rejection_reason, rejection_text};
use crate::output::{Exit, Out};

/// Extra wait beyond twice the duration for `move --wait`.
const WAIT_MARGIN_S: f64 = 60.0;

/// Builds the request of a `move` (the plane waypoints are the `--via` points,
/// then `--xy`).
pub fn build_move(id: u64, args: &MoveArgs) -> Result<CommandRequest, Rejection> {
    match (args.xy, args.joints) {
        (_, Some(q)) => CommandRequest::joint_move(id, args.duration, &[q]),
        (Some(end), None) => {
            let mut points = args.via.clone();
            points.push(end);
            CommandRequest::plane_move(id, args.duration, &points)
        }
        // clap requires one of them; an empty goal is what the daemon would reject.
        (None, None) => CommandRequest::plane_move(id, args.duration, &[]),
    }
}

/// Runs `move`.
pub fn run_move(prefix: &str, args: &MoveArgs) -> anyhow::Result<Exit> {
    let mut client = link::connect(prefix)?;
    let id = client.next_request_id();
    let mut out = Out::new();
    let request = match build_move(id, args) {
        Ok(r) => r,
        Err(rejection) => {
            let s = link::latest(&mut client)?;
            let at = ArmAt::from_state(&s, s.cycle);
            report_rejection(&mut out, args.json, &rejection, &at)?;
            return Ok(Exit::Rejected);
        }
    };
    let reply = link::send(&mut client, &request)?;
    if let Err(rejection) = reply.outcome() {
        let s = link::latest(&mut client)?;
        report_rejection(
            &mut out,
            args.json,
            &rejection,
            &ArmAt::from_state(&s, reply.cycle),
        )?;
        return Ok(Exit::Rejected);
    }
    let goal = reply.goal_id;
    if !args.wait {
        let s = link::latest(&mut client)?;
        let at = ArmAt::from_state(&s, reply.cycle);
        if args.json {
            out.json(&json::move_outcome(
                Some(goal),
                "accepted",
                &Reason::default(),
                &at,
            ))?;
        } else {
            out.line(&format!(
                "goal {goal} accepted at cycle {} (duration {} s); not waiting for it",
                reply.cycle, args.duration
            ))?;
        }
        out.flush()?;
        return Ok(Exit::Success);
    }
    // The duration was validated (finite, at most an hour) before it was sent.
    let timeout = args.timeout.unwrap_or(2.0 * args.duration + WAIT_MARGIN_S);
    let timeout = Duration::try_from_secs_f64(timeout).unwrap_or(Duration::MAX);
    let end = client
        .wait_goal_end(goal, timeout)
        .with_context(|| format!("waiting for goal {goal}"))?;
    let at = ArmAt::from_event(&end);
    let (exit, result, reason) = match end.kind() {
        Some(GoalEventKind::Finished) => (Exit::Success, "finished", Reason::default()),
        _ => {
            let why = end.reason();
            let reason = Reason {
                name: Some(why.map_or("unknown", AbortReason::name)),
                text: Some(why.map_or("unknown abort reason", abort_text).to_owned()),
                index: None,
            };
            (Exit::Aborted, "aborted", reason)
        }
    };
    if args.json {
        out.json(&json::move_outcome(Some(goal), result, &reason, &at))?;
    } else {
        let how = match (reason.name, &reason.text) {
            (Some(why), Some(text)) => format!("aborted: {why} ({text})"),
            _ => "finished".to_owned(),
        };
        out.line(&format!(
            "goal {goal} {how} at cycle {} (t = {:.3} s): ee {} m, joints (deg){}",
            at.cycle,
            end.time_s,
            point(&at.ee),
            degrees(&at.joints)
        ))?;
    }
    out.flush()?;
    Ok(exit)
}

/// A sentence for each abort reason.
pub fn abort_text(reason: AbortReason) -> &'static str {
    match reason {
        AbortReason::None => "not aborted",
        AbortReason::Stopped => "a stop command braked the arm to rest",
        AbortReason::Estopped => "an emergency stop: send reset before the next move",
        AbortReason::Fault => "the daemon faulted: see `mimic status`, then send reset",
        AbortReason::Preempted => "a newer goal replaced this one",
        AbortReason::Unreachable => "the path left the arm's reach between waypoints",
        AbortReason::Shutdown => "the daemon is shutting down",
    }
}

fn report_rejection(
    out: &mut Out,
    as_json: bool,
    rejection: &Rejection,
    at: &ArmAt,
) -> anyhow::Result<()> {
    if as_json {
        out.json(&json::move_outcome(
            None,
            "rejected",
            &rejection_reason(rejection),
            at,
        ))?;
    } else {
        out.line(&format!("move rejected: {}", rejection_text(rejection)))?;
    }
    out.flush()?;
    Ok(())
}

/// Runs `stop`, `estop` or `reset`.
pub fn run_simple(prefix: &str, kind: CommandKind, args: &SimpleArgs) -> anyhow::Result<Exit> {
    let mut client = link::connect(prefix)?;
    let id = client.next_request_id();
    let reply = link::send(&mut client, &CommandRequest::new(kind, id))?;
    let name = kind.name();
    let mut out = Out::new();
    let outcome = reply.outcome();
    if args.json {
        let (result, reason) = match &outcome {
            Ok(()) => ("accepted", Reason::default()),
            Err(r) => ("rejected", rejection_reason(r)),
        };
        out.json(&json::command_outcome(name, result, &reason, reply.cycle))?;
    } else {
        match &outcome {
            Ok(()) => out.line(&format!("{name} accepted at cycle {}", reply.cycle))?,
            Err(r) => out.line(&format!(
                "{name} rejected at cycle {}: {}",
                reply.cycle,
                rejection_text(r)
            ))?,
        }
    }
    let exit = if outcome.is_ok() {
        Exit::Success
    } else {
        Exit::Rejected
    };
    out.flush()?;
    Ok(exit)
}
