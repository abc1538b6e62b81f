//! `mimic-hw-emulator`: the simulated RX90 behind the arm side of mimic's
//! cyclic UDP protocol (PROTOCOL.md), for driving `mimicd --backend udp`
//! without an arm.
//!
//! ```text
//! mimic-hw-emulator --listen 127.0.0.1:30200 [--period-us 1000] [--max-missed 20]
//!                   [--max-step-rad 0.01] [--duration-s 10] [--stats-every-s 1]
//! ```

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Parser;
use mimic_sim::emulator::{Emulator, EmulatorConfig};

/// Emulates the arm controller of a Stäubli RX90 over mimic's UDP protocol.
#[derive(Debug, Parser)]
#[command(name = "mimic-hw-emulator", version)]
struct Args {
    /// Address and port to listen on, e.g. 127.0.0.1:30200 (port 0: any free one).
    #[arg(long)]
    listen: SocketAddr,
    /// Cycle period, microseconds: one state packet per period.
    #[arg(long, default_value_t = 1000)]
    period_us: u32,
    /// Watchdog: states in a row without a matching reply before a protective stop.
    #[arg(long, default_value_t = 20)]
    max_missed: u32,
    /// Largest accepted setpoint change of a joint per cycle, radians.
    #[arg(long, default_value_t = 0.01)]
    max_step_rad: f64,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long)]
    duration_s: Option<f64>,
    /// Log a line of counters this often, seconds (0: never).
    #[arg(long, default_value_t = 1.0)]
    stats_every_s: f64,
    /// Log level.
    #[arg(long, default_value_t = tracing::Level::INFO)]
    log_level: tracing::Level,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    tracing_subscriber::fmt()
        .with_max_level(args.log_level)
        .with_writer(std::io::stderr)
        .init();
    let config = EmulatorConfig {
        period_us: args.period_us,
        max_missed: args.max_missed,
        max_step_rad: args.max_step_rad,
        ..EmulatorConfig::default()
    };
    let handle = Emulator::spawn(args.listen, config)
        .with_context(|| format!("starting the emulator on {}", args.listen))?;
    // The bound address on stdout, so that a script using port 0 can read it.
    println!("{}", handle.local_addr());
    tracing::info!(
        addr = %handle.local_addr(),
        period_us = config.period_us,
        max_missed = config.max_missed,
        max_step_rad = config.max_step_rad,
        "mimic-hw-emulator listening"
    );
    let end = args
        .duration_s
        .filter(|s| s.is_finite() && *s >= 0.0)
        .map(|s| Instant::now() + Duration::from_secs_f64(s));
    let every = (args.stats_every_s.is_finite() && args.stats_every_s > 0.0)
        .then(|| Duration::from_secs_f64(args.stats_every_s));
    let mut next_log = every.map(|d| Instant::now() + d);
    loop {
        let now = Instant::now();
        if end.is_some_and(|e| now >= e) {
            break;
        }
        if let (Some(at), Some(d)) = (next_log, every)
            && now >= at
        {
            let s = handle.stats();
            tracing::info!(
                session = s.session,
                in_session = s.in_session,
                states = s.states_sent,
                applied = s.setpoints_applied,
                rejected = s.rejected,
                missed = s.missed_replies,
                stops = s.protective_stops,
                status = s.status,
                fault = s.fault,
                lost = s.link.lost,
                late = s.link.late,
                corrupt = s.link.corrupt,
                dropped = s.link.dropped(),
                "emulator"
            );
            next_log = Some(at + d);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    handle.stop();
    Ok(())
}
