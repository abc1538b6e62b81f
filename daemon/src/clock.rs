//! The three clocks that pace the loop.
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
//! - [`ArmClock`]: the arm is the clock (`clock = "arm"`, UDP backend only). A
//!   cycle starts when the arm's next fresh state packet has been taken in
//!   ([`StateStream::wait_for_state`]); see [`ArmClock`] for the timeout, the
//!   spin and what counts as a missed deadline.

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

/// How a wait for the arm's next state ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateArrival {
    /// A fresh state was already waiting when the wait began: the cycle's
    /// work ended after the next state had arrived (a missed deadline).
    Queued,
    /// A fresh state arrived during the wait.
    Arrived,
    /// No fresh state came before the deadline (lost, late, or no link).
    TimedOut,
}

/// When [`StateStream::wait_for_state`] may sleep, must poll, and gives up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateWindow {
    /// Sleep (blocked on the socket) until here, then poll without sleeping.
    pub spin_from: Instant,
    /// Stop polling here and sleep on the socket again.
    pub spin_until: Instant,
    /// Give up here.
    pub deadline: Instant,
}

/// A backend whose arm streams its state on its own clock: what the
/// [`ArmClock`] waits on. Implemented by the UDP driver.
pub trait StateStream {
    /// Takes packets in until a fresh state has been accepted (it is then the
    /// measured state the next `Backend::read` returns, without counting that
    /// cycle late) or `window.deadline` has passed. Blocks on the socket
    /// outside `[spin_from, spin_until)` and polls without sleeping inside it.
    /// Allocation-free: it runs once per cycle on the loop thread.
    fn wait_for_state(&mut self, window: StateWindow) -> StateArrival;
}

/// The arm's state packets as the clock.
///
/// The arm sends a state every `period` on its own clock; a cycle starts as
/// soon as the next fresh state has been taken in, so that the setpoint
/// answers it with the least delay (one cycle of work, no phase between two
/// clocks). The clock keeps the time the next state is *expected*: one
/// period after the last one arrived.
///
/// - **Timeout**: no fresh state by `expected + period / 2` (a lost or very
///   late packet) ends the wait; the cycle runs with the last measured state
///   (the UDP driver counts it `late`, toward `max_lost_states`) and the next
///   state is expected one period later. So the loop keeps the arm's cadence
///   through a loss, like a flywheel, and goes on at the nominal rate through
///   an outage (the fault and its brake run in control time as usual). Half a
///   period is the margin that never overlaps the next state's slot.
/// - **Sleep, then spin**: the wait blocks on the socket until `spin` before
///   the expected time, then polls without sleeping until `spin` after it,
///   then blocks again until the timeout: at most `2 * spin` of busy CPU per
///   cycle, like [`RealtimeClock`]'s spin before its deadline; `spin = 0`
///   only sleeps (the kernel wakes the thread when the packet arrives).
/// - **Missed deadline**: a cycle missed it when its work ended after the
///   next state had arrived (the state was already queued when the wait
///   began: [`StateArrival::Queued`]), or after the timeout of a state that
///   never came. A lost state alone is the link's business, not a miss.
/// - **Lateness** ([`Tick::lateness_ns`]): how long after the expected time
///   the cycle started (arm jitter + wake-up), 0 if it started before.
#[derive(Debug)]
pub struct ArmClock {
    period: Duration,
    spin: Duration,
    expected: Instant,
}

impl ArmClock {
    /// A clock for an arm with this period, which has just sent a state;
    /// `spin` as for [`RealtimeClock`].
    pub fn new(period: Duration, spin: Duration) -> Self {
        ArmClock {
            period,
            spin,
            expected: Instant::now() + period,
        }
    }

    /// When the next state is expected.
    pub fn expected(&self) -> Instant {
        self.expected
    }

    /// Waits (through `wait_for_state`) for the arm's next state.
    pub fn wait(&mut self, mut wait_for_state: impl FnMut(StateWindow) -> StateArrival) -> Tick {
        let work_ended = Instant::now();
        let deadline = self.expected + self.period / 2;
        let window = StateWindow {
            spin_from: self
                .expected
                .checked_sub(self.spin)
                .unwrap_or(self.expected),
            spin_until: (self.expected + self.spin).min(deadline),
            deadline,
        };
        let arrival = wait_for_state(window);
        let woke = Instant::now();
        let lateness_ns = woke.saturating_duration_since(self.expected).as_nanos() as u64;
        let missed = match arrival {
            StateArrival::Queued | StateArrival::Arrived => {
                self.expected = woke + self.period;
                arrival == StateArrival::Queued
            }
            StateArrival::TimedOut => {
                self.expected += self.period;
                if self.expected + self.period / 2 <= woke {
                    // Far behind (a stalled loop): re-anchor instead of a
                    // burst of cycles with zero timeouts.
                    self.expected = woke + self.period;
                }
                work_ended > deadline
            }
        };
        Tick {
            missed,
            lateness_ns,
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
    /// The arm's state packets; [`Clock::wait`] needs the backend for it, see
    /// [`Clock::wait_for`].
    Arm(ArmClock),
}

impl Clock {
    /// Waits for the next cycle. The arm clock, without the arm's stream to
    /// wait on, sleeps to each timeout (it runs at the nominal rate).
    pub fn wait(&mut self, busy: bool) -> Tick {
        match self {
            Clock::Realtime(c) => c.wait(),
            Clock::Virtual(c) => c.wait(busy),
            Clock::Arm(c) => c.wait(|window| {
                let now = Instant::now();
                if window.deadline > now {
                    std::thread::sleep(window.deadline - now);
                }
                StateArrival::TimedOut
            }),
        }
    }

    /// Waits for the next cycle; the arm clock waits on `stream`.
    pub fn wait_for<S: StateStream>(&mut self, busy: bool, stream: &mut S) -> Tick {
        match self {
            Clock::Arm(c) => c.wait(|window| stream.wait_for_state(window)),
            other => other.wait(busy),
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

    #[test]
    fn the_arm_clock_starts_a_cycle_per_state_and_misses_a_queued_one() {
        let period = Duration::from_millis(2);
        let mut c = ArmClock::new(period, Duration::ZERO);
        let expected = c.expected();
        let t = c.wait(|w| {
            assert!(w.deadline >= expected + period / 2);
            assert!(w.spin_from <= w.spin_until && w.spin_until <= w.deadline);
            StateArrival::Arrived
        });
        assert!(!t.missed);
        // Re-anchored on the arrival.
        assert!(c.expected() >= Instant::now() + period - Duration::from_millis(1));
        let t = c.wait(|_| StateArrival::Queued);
        assert!(t.missed);
    }

    #[test]
    fn the_arm_clock_keeps_its_cadence_through_lost_states() {
        let period = Duration::from_millis(2);
        let mut c = ArmClock::new(period, Duration::ZERO);
        let first = c.expected();
        let sleep_to = |w: StateWindow| {
            let now = Instant::now();
            if w.deadline > now {
                std::thread::sleep(w.deadline - now);
            }
            StateArrival::TimedOut
        };
        let start = Instant::now();
        for k in 1..=10u32 {
            let t = c.wait(sleep_to);
            assert!(!t.missed, "timeout {k} counted as a miss");
            assert_eq!(c.expected(), first + period * k);
        }
        // Ten timeouts take about ten periods (flywheel), not twenty.
        assert!(start.elapsed() >= period * 9);
        // A stalled loop re-anchors instead of bursting.
        std::thread::sleep(period * 5);
        let t = c.wait(sleep_to);
        assert!(t.missed);
        assert!(c.expected() > Instant::now());
    }
}
