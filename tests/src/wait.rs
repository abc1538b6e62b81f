//! Waits with timeouts, and small predicates on state samples.

use std::time::{Duration, Instant};

use mimic_client::Client;
use mimic_shm_types::{CommandReply, CommandRequest, GoalEvent, Mode, StateSample};

use crate::{HarnessError, REPLY_TIMEOUT};

/// A goal that was accepted and ended.
#[derive(Debug, Clone, Copy)]
pub struct GoalRun {
    /// The acceptance.
    pub reply: CommandReply,
    /// The `finished` or `aborted` event.
    pub end: GoalEvent,
}

/// Sends `req` and returns the reply if the daemon accepted it.
pub fn send_ok(client: &mut Client, req: &CommandRequest) -> Result<CommandReply, HarnessError> {
    let reply = client.request(req, REPLY_TIMEOUT)?;
    reply
        .outcome()
        .map_err(|rejection| HarnessError::Rejected {
            request_id: req.request_id,
            rejection,
        })?;
    Ok(reply)
}

/// Sends a move, expects it accepted, and waits up to `timeout` for its goal
/// to finish or abort.
pub fn run_goal(
    client: &mut Client,
    req: &CommandRequest,
    timeout: Duration,
) -> Result<GoalRun, HarnessError> {
    let reply = send_ok(client, req)?;
    let end = client.wait_goal_end(reply.goal_id, timeout)?;
    Ok(GoalRun { reply, end })
}

/// Drains state samples, shows each to `seen` (oldest first), and returns the
/// first one for which `done` holds; times out after `timeout`.
pub fn wait_state(
    client: &mut Client,
    timeout: Duration,
    mut seen: impl FnMut(&StateSample),
    mut done: impl FnMut(&StateSample) -> bool,
) -> Result<StateSample, HarnessError> {
    let start = Instant::now();
    let mut batch = Vec::with_capacity(2048);
    let mut last: Option<StateSample> = None;
    loop {
        batch.clear();
        client.drain_states(&mut batch)?;
        for s in &batch {
            seen(s);
            if done(s) {
                return Ok(*s);
            }
        }
        if let Some(s) = batch.last() {
            last = Some(*s);
        }
        if start.elapsed() >= timeout {
            let what = match last {
                Some(s) => format!(
                    "a state sample (last seen: cycle {}, mode {:?}, goal {})",
                    s.cycle,
                    s.mode(),
                    s.goal_id
                ),
                None => "a state sample (none received)".into(),
            };
            return Err(HarnessError::Timeout {
                what,
                after: timeout,
            });
        }
        if batch.is_empty() {
            std::thread::sleep(Duration::from_micros(200));
        }
    }
}

/// The first state sample of cycle `cycle` or later.
pub fn state_at_or_after(
    client: &mut Client,
    cycle: u64,
    timeout: Duration,
) -> Result<StateSample, HarnessError> {
    wait_state(client, timeout, |_| {}, |s| s.cycle >= cycle)
}

/// True when the sample's mode is `mode`.
pub fn is_mode(s: &StateSample, mode: Mode) -> bool {
    s.mode() == Some(mode)
}

/// True when every commanded velocity and acceleration is exactly zero.
pub fn setpoint_at_rest(s: &StateSample) -> bool {
    s.setpoint_vel.iter().all(|&v| v == 0.0) && s.setpoint_acc.iter().all(|&a| a == 0.0)
}

/// Largest |setpoint_vel| over the joints.
pub fn max_setpoint_speed(s: &StateSample) -> f64 {
    s.setpoint_vel.iter().fold(0.0, |m, v| m.max(v.abs()))
}

/// Distance in the plane (x, y) between `a` and `b`.
pub fn plane_distance(a: &[f64; 3], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}
