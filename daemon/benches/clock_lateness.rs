//! Wake-up lateness of the realtime clock at 1 kHz, next to a naive
//! `std::thread::sleep(period)` loop, measured the same way in the same run.
//! Not a criterion micro-benchmark: a bench target with its own `main` that
//! prints a table.
//!
//! ```text
//! cargo bench -p mimic-daemon --bench clock_lateness              # 10 s per loop
//! cargo bench -p mimic-daemon --bench clock_lateness -- --seconds 30
//! ```
//!
//! Loops, run one after the other on the calling thread, with no work per cycle:
//!
//! - `RealtimeClock spin 100us`: [`RealtimeClock`] as `mimicd` uses it by
//!   default (absolute deadlines, sleep until 100 µs before, then spin);
//! - `RealtimeClock spin 0`: the same clock without the spin (sleep only), to
//!   show what the spin buys;
//! - `RealtimeClock spin 100us, timerslack 1ns`: the default clock on a thread
//!   whose timer slack (`prctl(PR_SET_TIMERSLACK)`, 50 µs by default for a
//!   normal thread) is 1 ns, to show how much of the spin the sleep's
//!   overshoot eats;
//! - `naive sleep(period)`: `std::thread::sleep(period)` after each wake-up.
//!
//! Wake-up `k` (1-based) is compared with the ideal schedule `start + k·period`:
//! lateness percentiles, the largest lateness, the missed deadlines (periods
//! `[start + k·period, start + (k+1)·period)` of the ideal schedule, up to the
//! last wake-up, in which no wake-up happened) and the lateness of the last
//! wake-up (drift). The interval between
//! consecutive wake-ups minus the period is shown too (per-cycle oversleep).
//! For the realtime clock the lateness against its own deadline
//! (`Tick::lateness_ns`; the clock re-anchors its schedule after a miss of more
//! than a period, and the ideal schedule does not) is shown as well.
//! CPU time is the thread's user + system time (`getrusage(RUSAGE_THREAD)`)
//! over the loop. `Tick::missed` is what the clock itself reported.
//!
//! Arguments: `--seconds N` (default 10 under `cargo bench`, which passes
//! `--bench`; 0.2 without `--bench`, i.e. when `cargo test --all-targets`
//! runs it as a smoke test). Unknown arguments are ignored.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    missing_docs,
    missing_debug_implementations
)]

use std::time::{Duration, Instant};

use mimic_daemon::clock::{RealtimeClock, Tick};

const PERIOD: Duration = Duration::from_millis(1);

struct Run {
    name: &'static str,
    /// Lateness of each wake-up against `start + k·period`, ns.
    lateness: Vec<u64>,
    /// Interval between consecutive wake-ups minus the period, ns (signed).
    oversleep: Vec<i64>,
    clock_missed: Option<u64>,
    /// `Tick::lateness_ns` of each wake-up: against the clock's own deadline.
    own_lateness: Vec<u64>,
    wall: Duration,
    cpu: Duration,
}

/// The calling thread's timer slack, ns.
fn timer_slack() -> u64 {
    // SAFETY: PR_GET_TIMERSLACK takes no pointer arguments.
    let slack = unsafe { libc::prctl(libc::PR_GET_TIMERSLACK, 0, 0, 0, 0) };
    assert!(slack >= 0, "PR_GET_TIMERSLACK failed");
    slack as u64
}

fn set_timer_slack(ns: u64) {
    // SAFETY: PR_SET_TIMERSLACK takes a plain integer.
    let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong, 0, 0, 0) };
    assert_eq!(rc, 0, "PR_SET_TIMERSLACK failed");
}

fn thread_cpu_time() -> Duration {
    // SAFETY: getrusage only writes into the zero-initialised struct we own.
    let usage = unsafe {
        let mut usage: libc::rusage = core::mem::zeroed();
        let rc = libc::getrusage(libc::RUSAGE_THREAD, &mut usage);
        assert_eq!(rc, 0, "getrusage failed");
        usage
    };
    let tv = |t: libc::timeval| {
        Duration::from_secs(t.tv_sec as u64) + Duration::from_micros(t.tv_usec as u64)
    };
    tv(usage.ru_utime) + tv(usage.ru_stime)
}

/// Runs `cycles` wake-ups of `wait` (which returns the clock's own tick, if
/// it has one) and measures them against `start + k·period`.
fn measure(name: &'static str, cycles: usize, mut wait: impl FnMut() -> Option<Tick>) -> Run {
    let mut lateness = Vec::with_capacity(cycles);
    let mut oversleep = Vec::with_capacity(cycles);
    let mut own_lateness = Vec::with_capacity(cycles);
    let mut clock_missed: Option<u64> = None;
    let cpu0 = thread_cpu_time();
    let start = Instant::now();
    let mut previous = start;
    for k in 1..=cycles {
        let tick = wait();
        let woke = Instant::now();
        let ideal = start + PERIOD * k as u32;
        lateness.push(woke.saturating_duration_since(ideal).as_nanos() as u64);
        oversleep.push((woke - previous).as_nanos() as i64 - PERIOD.as_nanos() as i64);
        previous = woke;
        if let Some(t) = tick {
            *clock_missed.get_or_insert(0) += u64::from(t.missed);
            own_lateness.push(t.lateness_ns);
        }
    }
    let wall = start.elapsed();
    let cpu = thread_cpu_time() - cpu0;
    Run {
        name,
        lateness,
        oversleep,
        clock_missed,
        own_lateness,
        wall,
        cpu,
    }
}

fn percentile<T: Copy + Ord>(sorted: &[T], p: f64) -> T {
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

/// Periods of the ideal schedule (up to the last wake-up) without a wake-up.
/// Wake-up `k` (1-based) happened at `start + k·period + lateness[k-1]`.
fn missed_slots(lateness: &[u64], period_ns: u64) -> usize {
    let slots: Vec<u64> = lateness
        .iter()
        .enumerate()
        .map(|(i, &l)| i as u64 + 1 + l / period_ns)
        .collect();
    let last = slots.iter().copied().max().unwrap_or(0);
    let mut hit = vec![false; last as usize + 1];
    for s in slots {
        hit[s as usize] = true;
    }
    hit[1..].iter().filter(|&&h| !h).count()
}

fn us(ns: i64) -> String {
    format!("{:.1}", ns as f64 / 1000.0)
}

fn parse_seconds() -> f64 {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut seconds = if args.iter().any(|a| a == "--bench") {
        10.0
    } else {
        0.2
    };
    let mut i = 0;
    while i < args.len() {
        if let Some(v) = args[i].strip_prefix("--seconds=") {
            seconds = v.parse().expect("--seconds takes a number");
        } else if args[i] == "--seconds" {
            let v = args.get(i + 1).expect("--seconds takes a number");
            seconds = v.parse().expect("--seconds takes a number");
            i += 1;
        }
        i += 1;
    }
    assert!(seconds > 0.0, "--seconds must be positive");
    seconds
}

fn main() {
    let seconds = parse_seconds();
    let cycles = ((seconds / PERIOD.as_secs_f64()).round() as usize).max(1);
    println!(
        "clock lateness: {} wake-ups at {:.0} Hz per loop ({seconds} s), no work per cycle",
        cycles,
        1.0 / PERIOD.as_secs_f64()
    );

    let mut runs = Vec::new();
    let mut clock = RealtimeClock::new(PERIOD, Duration::from_micros(100));
    runs.push(measure("RealtimeClock spin 100us", cycles, || {
        Some(clock.wait())
    }));
    let mut clock = RealtimeClock::new(PERIOD, Duration::ZERO);
    runs.push(measure("RealtimeClock spin 0", cycles, || {
        Some(clock.wait())
    }));
    let slack = timer_slack();
    set_timer_slack(1);
    let mut clock = RealtimeClock::new(PERIOD, Duration::from_micros(100));
    runs.push(measure(
        "RealtimeClock spin 100us, timerslack 1ns",
        cycles,
        || Some(clock.wait()),
    ));
    set_timer_slack(slack);
    runs.push(measure("naive sleep(period)", cycles, || {
        std::thread::sleep(PERIOD);
        None
    }));

    println!();
    println!(
        "| loop | wake-ups | lateness p50 µs | p99 µs | p99.9 µs | max µs | missed deadlines | clock's Tick::missed | drift at end µs | wall s | CPU s (user+sys) | CPU % |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &runs {
        let mut sorted = r.lateness.clone();
        sorted.sort_unstable();
        let period_ns = PERIOD.as_nanos() as u64;
        let missed = missed_slots(&r.lateness, period_ns);
        let drift = *r.lateness.last().unwrap_or(&0);
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.1} |",
            r.name,
            r.lateness.len(),
            us(percentile(&sorted, 0.50) as i64),
            us(percentile(&sorted, 0.99) as i64),
            us(percentile(&sorted, 0.999) as i64),
            us(*sorted.last().unwrap_or(&0) as i64),
            missed,
            r.clock_missed.map_or("-".to_owned(), |m| m.to_string()),
            us(drift as i64),
            r.wall.as_secs_f64(),
            r.cpu.as_secs_f64(),
            100.0 * r.cpu.as_secs_f64() / r.wall.as_secs_f64(),
        );
    }
    println!();
    println!("| loop | interval − period p50 µs | p99 µs | p99.9 µs | max µs |");
    println!("|---|---|---|---|---|");
    for r in &runs {
        let mut sorted = r.oversleep.clone();
        sorted.sort_unstable();
        println!(
            "| {} | {} | {} | {} | {} |",
            r.name,
            us(percentile(&sorted, 0.50)),
            us(percentile(&sorted, 0.99)),
            us(percentile(&sorted, 0.999)),
            us(*sorted.last().unwrap_or(&0)),
        );
    }
    println!();
    println!(
        "| loop | lateness vs the clock's own deadline (Tick::lateness_ns) p50 µs | p99 µs | p99.9 µs | max µs |"
    );
    println!("|---|---|---|---|---|");
    for r in runs.iter().filter(|r| !r.own_lateness.is_empty()) {
        let mut sorted = r.own_lateness.clone();
        sorted.sort_unstable();
        println!(
            "| {} | {} | {} | {} | {} |",
            r.name,
            us(percentile(&sorted, 0.50) as i64),
            us(percentile(&sorted, 0.99) as i64),
            us(percentile(&sorted, 0.999) as i64),
            us(*sorted.last().unwrap_or(&0) as i64),
        );
    }
}
