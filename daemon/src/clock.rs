//! The two clocks that pace the loop.
//!
//! - [`RealtimeClock`]: absolute deadlines on the monotonic clock (no drift:
//!   deadline `k` is `start + k * period`), sleep until shortly before the
//!   deadline, then spin. A cycle whose work ends after its deadline is a miss;
//!   after a miss of more than one whole period the schedule is re-anchored
//!   instead of running a burst of catch-up cycles.
//! - [`VirtualClock`]: lock-step simulated time. Control time is always
//!   `cycle * period`; while the controller is busy the loop runs as fast as
//!   the machine allows, while it is idle each cycle sleeps one period of wall
//!   time, so an idle daemon does not burn a core.

use std::time::{Duration, Instant};

/// How one wait went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tick {
    /// The cycle's work ended after its deadline.
    pub missed: bool,
    /// How late the wake-up was against the deadline, nanoseconds (0 for the
    /// virtual clock).
    pub lateness_ns: u64,
}

/// Absolute-deadline clock.
#[derive(Debug)]
pub struct RealtimeClock {
    period: Duration,
    spin: Duration,
    next: Instant,
}

impl RealtimeClock {
    /// A clock whose first deadline is one period from now; it sleeps until
    /// `spin` before each deadline and spins the rest.
    pub fn new(period: Duration, spin: Duration) -> Self {
        RealtimeClock {
            period,
            spin,
            next: Instant::now() + period,
        }
    }

    /// Waits for the current deadline and advances to the next.
    pub fn wait(&mut self) -> Tick {
        let now = Instant::now();
        let deadline = self.next;
        if now > deadline {
            let late = now - deadline;
            self.next = if late > self.period {
                now + self.period
            } else {
                deadline + self.period
            };
            return Tick {
                missed: true,
                lateness_ns: late.as_nanos() as u64,
            };
        }
        if let Some(sleep) = (deadline - now).checked_sub(self.spin) {
            std::thread::sleep(sleep);
        }
        let mut woke = Instant::now();
        while woke < deadline {
            std::hint::spin_loop();
            woke = Instant::now();
        }
        self.next = deadline + self.period;
        Tick {
            missed: false,
            lateness_ns: (woke - deadline).as_nanos() as u64,
        }
    }
}

/// Lock-step clock.
#[derive(Debug)]
pub struct VirtualClock {
    idle_pace: Duration,
}

impl VirtualClock {
    /// A virtual clock that sleeps `idle_pace` per idle cycle.
    pub fn new(idle_pace: Duration) -> Self {
        VirtualClock { idle_pace }
    }

    /// Returns at once while `busy`; sleeps one pace otherwise.
    pub fn wait(&mut self, busy: bool) -> Tick {
        if !busy {
            std::thread::sleep(self.idle_pace);
        }
        Tick::default()
    }
}

/// Either clock.
#[derive(Debug)]
pub enum Clock {
    /// Wall-clock deadlines.
    Realtime(RealtimeClock),
    /// Simulated time.
    Virtual(VirtualClock),
}

impl Clock {
    /// Waits for the next cycle.
    pub fn wait(&mut self, busy: bool) -> Tick {
        match self {
            Clock::Realtime(c) => c.wait(),
            Clock::Virtual(c) => c.wait(busy),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn realtime_clock_does_not_drift() {
        let period = Duration::from_millis(2);
        let mut c = RealtimeClock::new(period, Duration::from_micros(200));
        let start = Instant::now();
        for _ in 0..50 {
            c.wait();
        }
        // 50 deadlines at 2 ms: at least 100 ms have passed (no early wake-up).
        assert!(start.elapsed() >= Duration::from_millis(98));
    }

    #[test]
    fn a_late_cycle_is_a_miss_and_the_schedule_re_anchors() {
        let mut c = RealtimeClock::new(Duration::from_millis(1), Duration::ZERO);
        std::thread::sleep(Duration::from_millis(5));
        let before = Instant::now();
        let t = c.wait();
        assert!(t.missed && t.lateness_ns > 1_000_000);
        // Re-anchored: the next deadline lies after the late wake-up instead
        // of 3 ms in the past (which would cause a burst of catch-up cycles).
        assert!(c.next > before);
    }
}
