//! `mimic watch`: the state stream, one line per sample, gaps reported.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context;
use mimic_client::ClientError;
use mimic_shm_types::{LinkState, StateSample};

use crate::cli::WatchArgs;
use crate::json;
use crate::link::{self, degrees, point};
use crate::output::{Exit, Out};

/// Sleep between polls when nothing arrived.
const POLL: Duration = Duration::from_micros(500);
/// With no sample for this long, check that the daemon is still alive.
const LIVENESS: Duration = Duration::from_millis(250);

/// Tracks cycle numbers and reports jumps.
#[derive(Debug, Default)]
pub struct GapDetector {
    last: Option<u64>,
}

impl GapDetector {
    /// Records `cycle`; returns `(after_cycle, missed)` when cycles before it
    /// were skipped.
    pub fn next(&mut self, cycle: u64) -> Option<(u64, u64)> {
        let gap = match self.last {
            Some(prev) if cycle > prev.saturating_add(1) => Some((prev, cycle - prev - 1)),
            _ => None,
        };
        self.last = Some(cycle);
        gap
    }
}

/// Installs a SIGINT handler that sets the returned flag.
pub fn interrupt_flag() -> anyhow::Result<Arc<AtomicBool>> {
    let flag = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::clone(&flag))
        .context("installing the SIGINT handler")?;
    Ok(flag)
}

/// Runs `watch`.
pub fn run(prefix: &str, args: &WatchArgs) -> anyhow::Result<Exit> {
    let interrupted = interrupt_flag()?;
    let mut client = link::connect(prefix)?;
    let mut out = Out::new();
    let mut gaps = GapDetector::default();
    let mut batch: Vec<StateSample> = Vec::with_capacity(2048);
    let mut printed: u64 = 0;
    let mut last_sample = Instant::now();
    let limit = args.count.unwrap_or(u64::MAX);
    if limit == 0 {
        return Ok(Exit::Success);
    }
    while !interrupted.load(Ordering::Relaxed) {
        batch.clear();
        client.drain_states(&mut batch)?;
        if batch.is_empty() {
            if last_sample.elapsed() >= LIVENESS {
                if !mimic_client::liveness::daemon_alive(prefix) {
                    return Err(ClientError::NoDaemon {
                        prefix: prefix.to_owned(),
                    }
                    .into());
                }
                last_sample = Instant::now();
            }
            std::thread::sleep(POLL);
            continue;
        }
        last_sample = Instant::now();
        for s in &batch {
            if let Some((after, missed)) = gaps.next(s.cycle) {
                if args.json {
                    out.json(&json::watch_gap(after, missed))?;
                } else {
                    out.line(&format!(
                        "... {missed} samples missed after cycle {after} (this reader fell behind) ..."
                    ))?;
                }
            }
            if args.json {
                out.json(&json::watch_sample(s))?;
            } else {
                out.line(&text(s))?;
            }
            printed += 1;
            if printed >= limit {
                out.flush()?;
                return Ok(Exit::Success);
            }
        }
        out.flush()?;
    }
    out.flush()?;
    Ok(Exit::Success)
}

/// One text line; with a link (udp), its state and counters at the end.
fn text(s: &StateSample) -> String {
    let mut line = format!(
        "cycle {:>9}  t {:>10.3} s  {:<8}  ee {} m  joints (deg){}",
        s.cycle,
        s.time_s,
        json::mode_name(s),
        point(&s.ee),
        degrees(&s.joints)
    );
    let l = &s.link;
    if l.state() != Some(LinkState::None) {
        line.push_str(&format!(
            "  link {} lost {} late {} rejected {}",
            json::link_state_name(s),
            l.lost,
            l.late,
            l.rejected()
        ));
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;
    use mimic_shm_types::LinkSample;

    #[test]
    fn a_link_is_shown_only_when_there_is_one() {
        let mut s = StateSample::zeroed();
        assert!(!text(&s).contains("link"), "{}", text(&s));
        s.link = LinkSample {
            lost: 3,
            late: 4,
            corrupt: 1,
            refused: 1,
            state: LinkState::Up.code(),
            ..LinkSample::NONE
        };
        assert!(
            text(&s).ends_with("  link up lost 3 late 4 rejected 2"),
            "{}",
            text(&s)
        );
    }

    #[test]
    fn gaps_are_found() {
        let mut g = GapDetector::default();
        assert_eq!(g.next(10), None);
        assert_eq!(g.next(11), None);
        assert_eq!(g.next(15), Some((11, 3)));
        assert_eq!(g.next(16), None);
        // A restarted daemon counts from 0 again: not a gap.
        assert_eq!(g.next(0), None);
    }
}
