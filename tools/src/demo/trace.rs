//! Running one goal while recording the state stream, `watch`-style: every
//! sample between the goal's acceptance and its end, gaps counted.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::bail;
use mimic_daemon::client::{Client, ClientError};
use mimic_shm_types::{AbortReason, CommandRequest, GoalEvent, GoalEventKind, StateSample};

use crate::link::{self, rejection_text};
use crate::motion::abort_text;

/// Sleep between polls of the state stream (its buffer holds 1024 cycles).
const POLL: Duration = Duration::from_micros(200);
/// With nothing new for this long, check that the daemon is still alive.
const LIVENESS: Duration = Duration::from_millis(250);

/// What one goal did.
#[derive(Debug, Clone)]
pub struct Trace {
    /// The goal.
    pub goal_id: u64,
    /// Cycle at which the daemon accepted it.
    pub accepted_cycle: u64,
    /// Its `finished` event.
    pub end: GoalEvent,
    /// Every sample received from `accepted_cycle` to `end.cycle`, in order.
    pub samples: Vec<StateSample>,
    /// Samples of that window that this reader missed.
    pub missed: u64,
    /// Wall time from sending the request to the end event.
    pub wall: Duration,
}

impl Trace {
    /// Control cycles the goal took.
    pub fn cycles(&self) -> u64 {
        self.end.cycle.saturating_sub(self.accepted_cycle)
    }
}

/// Sends `request` and records the goal until it finishes. A rejection, an
/// abort, a timeout, a vanished daemon or `interrupted` is an error.
pub fn run_goal(
    client: &mut Client,
    request: &CommandRequest,
    what: &str,
    timeout: Duration,
    interrupted: &AtomicBool,
) -> anyhow::Result<Trace> {
    let started = Instant::now();
    let reply = link::send(client, request)?;
    if let Err(r) = reply.outcome() {
        bail!("the {what} was rejected: {}", rejection_text(&r));
    }
    let goal_id = reply.goal_id;
    let mut samples: Vec<StateSample> = Vec::with_capacity(16 * 1024);
    let mut batch: Vec<StateSample> = Vec::with_capacity(2048);
    let mut last_news = Instant::now();
    let end = loop {
        if interrupted.load(Ordering::Relaxed) {
            bail!("interrupted");
        }
        batch.clear();
        client.drain_states(&mut batch)?;
        let mut news = !batch.is_empty();
        samples.extend(batch.iter().filter(|s| s.cycle >= reply.cycle));
        let mut end = None;
        while let Some(event) = client.next_event(Duration::ZERO)? {
            news = true;
            if event.goal_id != goal_id {
                continue;
            }
            match event.kind() {
                Some(GoalEventKind::Finished) => end = Some(event),
                Some(GoalEventKind::Aborted) => {
                    let why = event.reason().unwrap_or(AbortReason::None);
                    bail!("the {what} was aborted: {} ({})", why, abort_text(why));
                }
                Some(GoalEventKind::Started) | None => {}
            }
        }
        if let Some(end) = end {
            // The end event follows the state sample of its cycle.
            batch.clear();
            client.drain_states(&mut batch)?;
            samples.extend(batch.iter().filter(|s| s.cycle >= reply.cycle));
            break end;
        }
        if news {
            last_news = Instant::now();
        } else if last_news.elapsed() >= LIVENESS {
            if !mimic_daemon::ipc::daemon_alive(client.prefix()) {
                return Err(ClientError::NoDaemon {
                    prefix: client.prefix().to_owned(),
                }
                .into());
            }
            last_news = Instant::now();
        }
        if started.elapsed() >= timeout {
            bail!(
                "the {what} did not finish within {:.0} s",
                timeout.as_secs_f64()
            );
        }
        std::thread::sleep(POLL);
    };
    samples.retain(|s| s.cycle <= end.cycle);
    let window = end.cycle.saturating_sub(reply.cycle) + 1;
    let missed = window.saturating_sub(samples.len() as u64);
    Ok(Trace {
        goal_id,
        accepted_cycle: reply.cycle,
        end,
        samples,
        missed,
        wall: started.elapsed(),
    })
}
