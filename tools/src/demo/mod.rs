//! `mimic demo`: start a simulated daemon, draw a five-pointed star with the
//! gripper, report how well the arm followed it, shut the daemon down.
//!
//! The figure and the commands are fixed, and the daemon is deterministic, so
//! every run draws the same star with the same cycle counts; only wall times
//! (and, on a badly overloaded machine, the number of samples this reader
//! missed) vary.

mod canvas;
mod daemon;
mod figure;
mod metrics;
mod report;
mod trace;

use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use anyhow::Context;
use mimic_daemon::client::Client;
use mimic_shm_types::{CommandRequest, StateSample};

use crate::cli::DemoArgs;
use crate::link;
use crate::output::{Exit, Out};
use crate::watch::interrupt_flag;

use self::daemon::{DemoDaemon, Launch};
use self::figure::{Star, Xy};
use self::metrics::Metrics;
use self::trace::Trace;

/// Time to move from the rest pose to the star's first tip, seconds.
const APPROACH_S: f64 = 1.0;
/// Time to draw the star, seconds.
const STAR_S: f64 = 8.0;
/// Longest wall time one goal of the demo may take.
const GOAL_TIMEOUT: Duration = Duration::from_secs(60);

/// Everything the demo did, for the report.
#[derive(Debug)]
pub struct Drawing {
    /// The figure.
    pub star: Star,
    /// The waypoints sent for the star.
    pub waypoints: Vec<Xy>,
    /// The state before anything moved.
    pub initial: StateSample,
    /// Commanded duration of the approach, seconds.
    pub approach_s: f64,
    /// Commanded duration of the star, seconds.
    pub star_s: f64,
    /// The move to the first tip.
    pub approach: Trace,
    /// The star itself.
    pub drawing: Trace,
    /// How well the arm followed the star.
    pub metrics: Metrics,
}

/// Runs `demo`.
pub fn run(prefix: Option<&str>, args: &DemoArgs) -> anyhow::Result<Exit> {
    let wall = Instant::now();
    let interrupted = interrupt_flag()?;
    let prefix = prefix.map_or_else(|| format!("demo-{}", std::process::id()), str::to_owned);
    let launch = Launch::choose(args.daemon_bin.as_deref(), args.in_process)?;
    let mut out = Out::new();
    if !args.json {
        report::header(&mut out)?;
    }
    let (daemon, mut client) = DemoDaemon::start(&prefix, &launch)?;
    if !args.json {
        report::daemon_line(&mut out, &daemon.describe(), &prefix)?;
    }
    let drawn = draw(&mut client, &interrupted, &mut out, args.json);
    drop(client);
    // Stop the daemon whatever happened; report the first failure.
    let stopped = daemon_summary(daemon);
    let drawn = drawn?;
    let (kind, binary, stopped) = stopped;
    let stopped = stopped?;
    if args.json {
        out.json_pretty(&report::json(
            &prefix,
            kind,
            binary.as_deref(),
            &drawn,
            &stopped,
            wall.elapsed(),
        ))?;
    } else {
        report::text(&mut out, &drawn, &stopped, wall.elapsed())?;
    }
    out.flush()?;
    Ok(Exit::Success)
}

type Summary = (&'static str, Option<String>, anyhow::Result<String>);

fn daemon_summary(daemon: DemoDaemon) -> Summary {
    let kind = daemon.kind();
    let binary = daemon.binary().map(|p| p.display().to_string());
    (kind, binary, daemon.shutdown())
}

/// The approach and the star.
fn draw(
    client: &mut Client,
    interrupted: &AtomicBool,
    out: &mut Out,
    quiet: bool,
) -> anyhow::Result<Drawing> {
    let star = Star::DEMO;
    let initial = link::latest(client)?;
    if !quiet {
        report::arm_line(out, &initial)?;
    }

    let id = client.next_request_id();
    let to_start = CommandRequest::plane_move(id, APPROACH_S, &[star.start()])
        .map_err(|r| anyhow::anyhow!("building the approach: {r}"))?;
    let approach = trace::run_goal(client, &to_start, "approach", GOAL_TIMEOUT, interrupted)?;
    if !quiet {
        report::step_line(
            out,
            "1. approach",
            &format!(
                "to the first tip ({:.3}, {:.3}) m in {APPROACH_S:.1} s",
                star.start()[0],
                star.start()[1]
            ),
            &approach,
        )?;
    }

    let waypoints = star.waypoints();
    let id = client.next_request_id();
    let request = CommandRequest::plane_move(id, STAR_S, &waypoints)
        .map_err(|r| anyhow::anyhow!("building the star: {r}"))?;
    let drawing = trace::run_goal(client, &request, "star", GOAL_TIMEOUT, interrupted)
        .context("drawing the star")?;
    if !quiet {
        report::step_line(
            out,
            "2. star",
            &format!(
                "{} waypoints on 5 strokes in {STAR_S:.1} s",
                waypoints.len()
            ),
            &drawing,
        )?;
    }
    let metrics = Metrics::measure(&drawing, &star.outline(), &waypoints, initial.ee[2], STAR_S);
    Ok(Drawing {
        star,
        waypoints,
        initial,
        approach_s: APPROACH_S,
        star_s: STAR_S,
        approach,
        drawing,
        metrics,
    })
}
