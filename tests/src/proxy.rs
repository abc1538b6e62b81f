//! A fault-injecting UDP proxy for hardware-in-the-loop tests: it stands
//! between a controller (`mimicd --backend udp`) and an arm (the emulator)
//! and drops, delays, duplicates, reorders, replays and corrupts datagrams on
//! a seeded schedule, each direction on its own, and can cut the link.
//!
//! The proxy is one thread with two sockets on loopback: the *downstream*
//! socket faces the controller (its address, [`Proxy::local_addr`], is what
//! the controller is told is the robot; the proxy learns the controller's
//! address from the latest datagram it sends), the *upstream* socket sends to
//! the arm and takes only the arm's datagrams. Every datagram that survives
//! the schedule goes into a small scheduler (a binary heap ordered by due
//! time, then arrival) and is sent when it is due.
//!
//! The schedule is a [`FaultSchedule`] per direction: a ChaCha8 stream seeded
//! from [`ProxyConfig::seed`] that draws the same number of values for every
//! datagram, so the n-th datagram of a direction always gets the same fate
//! for a given seed, whatever the timing.
//!
//! ```no_run
//! use std::time::Duration;
//! use mimic_tests::proxy::{Jitter, LinkFaults, Proxy, ProxyConfig};
//!
//! let arm: std::net::SocketAddr = "127.0.0.1:30200".parse().unwrap();
//! let lossy = LinkFaults {
//!     drop: 0.01,
//!     jitter: Jitter::Uniform { max: Duration::from_millis(2) },
//!     ..LinkFaults::default()
//! };
//! let proxy = Proxy::spawn(arm, ProxyConfig::symmetric(7, lossy)).unwrap();
//! println!("point the controller at {}", proxy.local_addr());
//! proxy.cut_for(Duration::from_millis(500));
//! println!("{:?}", proxy.stats());
//! proxy.stop();
//! ```

use std::cmp::Reverse;
use std::collections::{BinaryHeap, VecDeque};
use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Longest datagram the proxy forwards whole (longer ones are truncated by
/// the receive buffer, which damages them: the receiver counts them corrupt).
pub const MAX_DATAGRAM: usize = 2048;
/// How many of a direction's recent datagrams are kept for replays.
pub const REPLAY_HISTORY: usize = 64;
/// Longest the proxy thread sleeps between looks at its sockets.
const POLL: Duration = Duration::from_micros(50);
/// Most datagrams taken from one socket per loop turn.
const MAX_BURST: usize = 64;

/// The extra delay a datagram gets on its way.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Jitter {
    /// None: forwarded as soon as it arrives.
    #[default]
    None,
    /// Uniform in `[0, max]`.
    Uniform {
        /// The largest extra delay.
        max: Duration,
    },
    /// |N(0, sigma)|, cut at `max`.
    Normal {
        /// Standard deviation of the underlying normal.
        sigma: Duration,
        /// The largest extra delay.
        max: Duration,
    },
}

/// What happens to the datagrams of one direction. Probabilities are per
/// datagram, in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LinkFaults {
    /// Dropped.
    pub drop: f64,
    /// Extra delay of every forwarded datagram (so datagrams may overtake
    /// each other).
    pub jitter: Jitter,
    /// Sent twice (the copy at the same time as the original).
    pub duplicate: f64,
    /// Held back by `reorder_delay` on top of the jitter, so that the next
    /// datagrams overtake it.
    pub reorder: f64,
    /// How long a reordered datagram is held back.
    pub reorder_delay: Duration,
    /// One random bit flipped (the damaged datagram replaces the original).
    pub corrupt: f64,
    /// After this datagram, one of the last [`REPLAY_HISTORY`] datagrams of
    /// the direction (chosen at random) is sent again.
    pub replay: f64,
}

impl LinkFaults {
    /// A clean link: everything forwarded at once.
    pub fn clean() -> LinkFaults {
        LinkFaults::default()
    }
}

/// The proxy's configuration: the seed and the faults of each direction.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ProxyConfig {
    /// Seeds both directions' schedules.
    pub seed: u64,
    /// Controller → arm.
    pub to_upstream: LinkFaults,
    /// Arm → controller.
    pub to_downstream: LinkFaults,
}

impl ProxyConfig {
    /// The same faults both ways (drawn independently).
    pub fn symmetric(seed: u64, faults: LinkFaults) -> ProxyConfig {
        ProxyConfig {
            seed,
            to_upstream: faults,
            to_downstream: faults,
        }
    }
}

/// The fate of one datagram, as drawn by a [`FaultSchedule`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fate {
    /// Not forwarded at all.
    pub drop: bool,
    /// Flip this bit (index into the datagram's bits, modulo its length).
    pub corrupt_bit: Option<u64>,
    /// Extra delay before it is sent.
    pub delay: Duration,
    /// The delay includes a reorder hold-back.
    pub reordered: bool,
    /// Sent twice.
    pub duplicate: bool,
    /// Replay the history entry this many back (modulo the history's length).
    pub replay: Option<u64>,
}

/// A seeded schedule of fates for one direction. It draws the same number
/// of random values per datagram, so the n-th fate depends only on the seed.
#[derive(Debug, Clone)]
pub struct FaultSchedule {
    faults: LinkFaults,
    rng: ChaCha8Rng,
}

impl FaultSchedule {
    /// A schedule for `faults` from `seed`.
    pub fn new(seed: u64, faults: LinkFaults) -> FaultSchedule {
        FaultSchedule {
            faults,
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The fate of the next datagram.
    pub fn next_fate(&mut self) -> Fate {
        let f = &self.faults;
        let r = &mut self.rng;
        // Always the same draws, in the same order.
        let u_drop: f64 = r.random();
        let u_corrupt: f64 = r.random();
        let bit: u64 = r.random();
        let u_dup: f64 = r.random();
        let u_reorder: f64 = r.random();
        let u_replay: f64 = r.random();
        let back: u64 = r.random();
        let u_jitter: f64 = r.random();
        let u_jitter2: f64 = r.random();
        let jitter = match f.jitter {
            Jitter::None => Duration::ZERO,
            Jitter::Uniform { max } => max.mul_f64(u_jitter),
            Jitter::Normal { sigma, max } => {
                // Box-Muller; 1 - u is in (0, 1].
                let n = (-2.0 * (1.0 - u_jitter).ln()).sqrt()
                    * (std::f64::consts::TAU * u_jitter2).cos();
                sigma.mul_f64(n.abs()).min(max)
            }
        };
        let reordered = u_reorder < f.reorder;
        Fate {
            drop: u_drop < f.drop,
            corrupt_bit: (u_corrupt < f.corrupt).then_some(bit),
            delay: if reordered {
                jitter + f.reorder_delay
            } else {
                jitter
            },
            reordered,
            duplicate: u_dup < f.duplicate,
            replay: (u_replay < f.replay).then_some(back),
        }
    }
}

/// What the proxy did to the datagrams of one direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DirectionStats {
    /// Datagrams received from the sender.
    pub received: u64,
    /// Datagrams sent on (copies and replays included).
    pub sent: u64,
    /// Dropped by the schedule.
    pub dropped: u64,
    /// Forwarded with a nonzero extra delay.
    pub delayed: u64,
    /// Held back to be overtaken.
    pub reordered: u64,
    /// Sent twice.
    pub duplicated: u64,
    /// Damaged (one bit flipped).
    pub corrupted: u64,
    /// Old datagrams sent again.
    pub replayed: u64,
    /// Dropped because the link was cut (on arrival or when due).
    pub cut: u64,
    /// Failed sends.
    pub send_errors: u64,
}

/// What the proxy did, per direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ProxyStats {
    /// Controller → arm.
    pub to_upstream: DirectionStats,
    /// Arm → controller.
    pub to_downstream: DirectionStats,
    /// Link cuts begun.
    pub cuts: u64,
    /// The controller's address, once learnt.
    pub downstream_peer: Option<SocketAddr>,
}

/// Which way a datagram goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Direction {
    Up,
    Down,
}

/// A datagram waiting for its time: ordered by due time, then arrival.
#[derive(Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Pending {
    due: Instant,
    order: u64,
    direction: Direction,
    bytes: Vec<u8>,
}

/// What the test thread shares with the proxy thread.
#[derive(Debug, Default)]
struct Shared {
    /// The worker's counters (its `cuts` is not used).
    stats: ProxyStats,
    cut_until: Option<Instant>,
    cuts: u64,
}

/// A running proxy. Dropping it stops the thread.
#[derive(Debug)]
pub struct Proxy {
    local_addr: SocketAddr,
    shared: Arc<Mutex<Shared>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Proxy {
    /// Binds both sockets on loopback (the upstream one in `upstream`'s
    /// family) and starts forwarding to and from `upstream`.
    pub fn spawn(upstream: SocketAddr, config: ProxyConfig) -> io::Result<Proxy> {
        let any = |a: SocketAddr| -> SocketAddr {
            if a.is_ipv4() {
                SocketAddr::from(([127, 0, 0, 1], 0))
            } else {
                SocketAddr::from((std::net::Ipv6Addr::LOCALHOST, 0))
            }
        };
        let down = UdpSocket::bind(any(upstream))?;
        let up = UdpSocket::bind(any(upstream))?;
        down.set_nonblocking(true)?;
        up.set_nonblocking(true)?;
        let local_addr = down.local_addr()?;
        let shared = Arc::new(Mutex::new(Shared::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let mut worker = Worker {
            down,
            up,
            upstream,
            downstream: None,
            schedules: [
                FaultSchedule::new(config.seed.wrapping_mul(2), config.to_upstream),
                FaultSchedule::new(
                    config.seed.wrapping_mul(2).wrapping_add(1),
                    config.to_downstream,
                ),
            ],
            history: [VecDeque::new(), VecDeque::new()],
            heap: BinaryHeap::new(),
            order: 0,
            stats: ProxyStats::default(),
            shared: Arc::clone(&shared),
        };
        let flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("mimic-udp-proxy".into())
            .spawn(move || worker.run(&flag))?;
        Ok(Proxy {
            local_addr,
            shared,
            stop,
            thread: Some(thread),
        })
    }

    /// The address the controller should send to (as if it were the arm).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// Cuts the link both ways for `duration` from now: everything that
    /// arrives, or falls due, meanwhile is dropped (counted in `cut`).
    pub fn cut_for(&self, duration: Duration) {
        if let Ok(mut s) = self.shared.lock() {
            s.cut_until = Some(Instant::now() + duration);
            s.cuts += 1;
        }
    }

    /// True while a cut lasts.
    pub fn is_cut(&self) -> bool {
        self.shared
            .lock()
            .ok()
            .and_then(|s| s.cut_until)
            .is_some_and(|until| Instant::now() < until)
    }

    /// A snapshot of the counters (updated every loop turn).
    pub fn stats(&self) -> ProxyStats {
        self.shared
            .lock()
            .map(|s| ProxyStats {
                cuts: s.cuts,
                ..s.stats
            })
            .unwrap_or_default()
    }

    /// Stops the thread (datagrams still waiting are dropped) and returns
    /// the final counters.
    pub fn stop(mut self) -> ProxyStats {
        self.shutdown();
        self.stats()
    }

    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

impl Drop for Proxy {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// The proxy thread's state.
struct Worker {
    down: UdpSocket,
    up: UdpSocket,
    upstream: SocketAddr,
    downstream: Option<SocketAddr>,
    /// Up, down.
    schedules: [FaultSchedule; 2],
    history: [VecDeque<Vec<u8>>; 2],
    heap: BinaryHeap<Reverse<Pending>>,
    order: u64,
    stats: ProxyStats,
    shared: Arc<Mutex<Shared>>,
}

impl Worker {
    fn run(&mut self, stop: &AtomicBool) {
        let mut buf = vec![0u8; MAX_DATAGRAM];
        while !stop.load(Ordering::Relaxed) {
            let cut_until = self.shared.lock().ok().and_then(|s| s.cut_until);
            let now = Instant::now();
            let cut = cut_until.is_some_and(|until| now < until);
            self.receive(Direction::Up, &mut buf, cut, now);
            self.receive(Direction::Down, &mut buf, cut, now);
            self.deliver(cut_until);
            if let Ok(mut s) = self.shared.lock() {
                s.stats = self.stats;
            }
            let now = Instant::now();
            let sleep = self
                .heap
                .peek()
                .map_or(POLL, |Reverse(p)| p.due.saturating_duration_since(now))
                .min(POLL);
            if !sleep.is_zero() {
                std::thread::sleep(sleep);
            }
        }
    }

    fn stats_of(&mut self, direction: Direction) -> &mut DirectionStats {
        match direction {
            Direction::Up => &mut self.stats.to_upstream,
            Direction::Down => &mut self.stats.to_downstream,
        }
    }

    /// Takes what arrived for `direction` (controller datagrams go up, the
    /// arm's go down) and schedules it.
    fn receive(&mut self, direction: Direction, buf: &mut [u8], cut: bool, now: Instant) {
        for _ in 0..MAX_BURST {
            let socket = match direction {
                Direction::Up => &self.down,
                Direction::Down => &self.up,
            };
            let (len, from) = match socket.recv_from(buf) {
                Ok(r) => r,
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return,
                // E.g. ECONNREFUSED from an earlier send to a closed port.
                Err(_) => continue,
            };
            match direction {
                Direction::Up => {
                    self.downstream = Some(from);
                    self.stats.downstream_peer = Some(from);
                }
                Direction::Down if from != self.upstream => continue,
                Direction::Down => {}
            }
            let bytes = buf.get(..len).unwrap_or(&[]).to_vec();
            self.stats_of(direction).received += 1;
            if cut {
                self.stats_of(direction).cut += 1;
                continue;
            }
            self.schedule(direction, bytes, now);
        }
    }

    fn schedule(&mut self, direction: Direction, mut bytes: Vec<u8>, now: Instant) {
        let d = direction as usize;
        let fate = self.schedules[d].next_fate();
        // The history holds what the sender sent, for replays.
        let replay = fate.replay.and_then(|back| {
            let h = &self.history[d];
            (!h.is_empty()).then(|| {
                let n = h.len() as u64;
                let i = h.len() - 1 - usize::try_from(back % n).unwrap_or(0);
                h[i].clone()
            })
        });
        self.history[d].push_back(bytes.clone());
        if self.history[d].len() > REPLAY_HISTORY {
            self.history[d].pop_front();
        }
        let stats = self.stats_of(direction);
        if fate.drop {
            stats.dropped += 1;
        } else {
            if let Some(bit) = fate.corrupt_bit
                && !bytes.is_empty()
            {
                let bits = bytes.len() as u64 * 8;
                let bit = bit % bits;
                let byte = usize::try_from(bit / 8).unwrap_or(0);
                bytes[byte] ^= 1 << (bit % 8);
                stats.corrupted += 1;
            }
            if !fate.delay.is_zero() {
                stats.delayed += 1;
            }
            if fate.reordered {
                stats.reordered += 1;
            }
            let due = now + fate.delay;
            if fate.duplicate {
                stats.duplicated += 1;
                self.push(direction, due, bytes.clone());
            }
            self.push(direction, due, bytes);
        }
        if let Some(old) = replay {
            self.stats_of(direction).replayed += 1;
            self.push(direction, now + fate.delay, old);
        }
    }

    fn push(&mut self, direction: Direction, due: Instant, bytes: Vec<u8>) {
        self.order += 1;
        self.heap.push(Reverse(Pending {
            due,
            order: self.order,
            direction,
            bytes,
        }));
    }

    /// Sends every datagram that is due (drops it if the link is cut).
    fn deliver(&mut self, cut_until: Option<Instant>) {
        let now = Instant::now();
        while self.heap.peek().is_some_and(|Reverse(p)| p.due <= now) {
            let Some(Reverse(p)) = self.heap.pop() else {
                break;
            };
            if cut_until.is_some_and(|until| now < until) {
                self.stats_of(p.direction).cut += 1;
                continue;
            }
            let sent = match p.direction {
                Direction::Up => self.down_to_up(&p.bytes),
                Direction::Down => match self.downstream {
                    Some(to) => self.down.send_to(&p.bytes, to).map(|_| ()),
                    None => Err(io::Error::from(io::ErrorKind::NotConnected)),
                },
            };
            let stats = self.stats_of(p.direction);
            match sent {
                Ok(()) => stats.sent += 1,
                Err(_) => stats.send_errors += 1,
            }
        }
    }

    /// Controller → arm: sent from the upstream socket, so the arm sees one
    /// peer address for the whole run.
    fn down_to_up(&self, bytes: &[u8]) -> io::Result<()> {
        self.up.send_to(bytes, self.upstream).map(|_| ())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;

    fn lossy() -> LinkFaults {
        LinkFaults {
            drop: 0.01,
            jitter: Jitter::Normal {
                sigma: Duration::from_millis(1),
                max: Duration::from_millis(2),
            },
            duplicate: 0.02,
            reorder: 0.03,
            reorder_delay: Duration::from_millis(3),
            corrupt: 0.04,
            replay: 0.05,
        }
    }

    #[test]
    fn the_schedule_is_a_function_of_the_seed() {
        let fates = |seed| {
            let mut s = FaultSchedule::new(seed, lossy());
            (0..5000).map(|_| s.next_fate()).collect::<Vec<_>>()
        };
        assert_eq!(fates(42), fates(42));
        assert_ne!(fates(42), fates(43));
    }

    #[test]
    fn measured_rates_match_the_configured_ones() {
        let mut s = FaultSchedule::new(1, lossy());
        let n = 200_000;
        let (mut drop, mut dup, mut reorder, mut corrupt, mut replay) = (0, 0, 0, 0, 0);
        let mut max_delay = Duration::ZERO;
        for _ in 0..n {
            let f = s.next_fate();
            drop += u32::from(f.drop);
            dup += u32::from(f.duplicate);
            reorder += u32::from(f.reordered);
            corrupt += u32::from(f.corrupt_bit.is_some());
            replay += u32::from(f.replay.is_some());
            if !f.reordered {
                max_delay = max_delay.max(f.delay);
            }
        }
        let rate = |k: u32| f64::from(k) / f64::from(n);
        // 5 standard deviations of a binomial at these rates is < 0.003.
        for (what, got, want) in [
            ("drop", rate(drop), 0.01),
            ("duplicate", rate(dup), 0.02),
            ("reorder", rate(reorder), 0.03),
            ("corrupt", rate(corrupt), 0.04),
            ("replay", rate(replay), 0.05),
        ] {
            assert!((got - want).abs() < 0.003, "{what}: {got} vs {want}");
        }
        assert!(max_delay <= Duration::from_millis(2), "{max_delay:?}");
    }

    #[test]
    fn uniform_jitter_stays_in_range() {
        let faults = LinkFaults {
            jitter: Jitter::Uniform {
                max: Duration::from_millis(2),
            },
            ..LinkFaults::default()
        };
        let mut s = FaultSchedule::new(3, faults);
        let delays: Vec<Duration> = (0..10_000).map(|_| s.next_fate().delay).collect();
        let max = delays.iter().max().copied().unwrap();
        let mean = delays.iter().sum::<Duration>() / 10_000;
        assert!(max <= Duration::from_millis(2) && max > Duration::from_micros(1900));
        assert!(
            (mean.as_secs_f64() - 1e-3).abs() < 5e-5,
            "mean delay {mean:?}"
        );
    }

    /// An echo server: answers every datagram with the same bytes.
    fn echo() -> (SocketAddr, Arc<AtomicBool>, JoinHandle<()>) {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket
            .set_read_timeout(Some(Duration::from_millis(10)))
            .unwrap();
        let addr = socket.local_addr().unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::spawn(move || {
            let mut buf = [0u8; 2048];
            while !flag.load(Ordering::Relaxed) {
                if let Ok((n, from)) = socket.recv_from(&mut buf) {
                    let _ = socket.send_to(&buf[..n], from);
                }
            }
        });
        (addr, stop, thread)
    }

    /// Sends `n` numbered datagrams through `proxy` to an echo server, one
    /// every 200 µs, and returns the numbers that came back, in order.
    fn round_trip(proxy: &Proxy, n: u32) -> Vec<u32> {
        let client = UdpSocket::bind("127.0.0.1:0").unwrap();
        // Connected: only datagrams from the proxy's address are received.
        client.connect(proxy.local_addr()).unwrap();
        client.set_nonblocking(true).unwrap();
        let mut got = Vec::new();
        let mut buf = [0u8; 64];
        let mut take = |got: &mut Vec<u32>| {
            while let Ok(len) = client.recv(&mut buf) {
                if len == 4 {
                    got.push(u32::from_le_bytes(buf[..4].try_into().unwrap()));
                }
            }
        };
        for i in 0..n {
            client.send(&i.to_le_bytes()).unwrap();
            std::thread::sleep(Duration::from_micros(200));
            take(&mut got);
        }
        let end = Instant::now() + Duration::from_millis(100);
        while Instant::now() < end {
            take(&mut got);
            std::thread::sleep(Duration::from_millis(1));
        }
        got
    }

    #[test]
    fn a_clean_proxy_forwards_everything_in_order() {
        let (addr, stop, thread) = echo();
        let proxy = Proxy::spawn(addr, ProxyConfig::default()).unwrap();
        let got = round_trip(&proxy, 500);
        let stats = proxy.stop();
        stop.store(true, Ordering::Relaxed);
        thread.join().unwrap();
        assert_eq!(got, (0..500).collect::<Vec<_>>(), "{stats:?}");
        assert_eq!(stats.to_upstream.sent, 500);
        assert_eq!(stats.to_downstream.sent, 500);
    }

    #[test]
    fn drops_duplicates_and_reorders_are_counted_and_happen() {
        let (addr, stop, thread) = echo();
        let faults = LinkFaults {
            drop: 0.05,
            duplicate: 0.05,
            reorder: 0.05,
            reorder_delay: Duration::from_millis(2),
            ..LinkFaults::default()
        };
        let config = ProxyConfig {
            seed: 9,
            to_upstream: faults,
            to_downstream: LinkFaults::clean(),
        };
        let proxy = Proxy::spawn(addr, config).unwrap();
        let n = 2000;
        let got = round_trip(&proxy, n);
        let stats = proxy.stop();
        stop.store(true, Ordering::Relaxed);
        thread.join().unwrap();
        let up = stats.to_upstream;
        assert_eq!(up.received, u64::from(n));
        let drop_rate = up.dropped as f64 / f64::from(n);
        assert!((drop_rate - 0.05).abs() < 0.02, "{up:?}");
        assert_eq!(up.sent, up.received - up.dropped + up.duplicated, "{up:?}");
        assert_eq!(got.len() as u64, up.sent, "{stats:?}");
        let mut unique = got.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len() as u64, up.received - up.dropped);
        let out_of_order = got.windows(2).filter(|w| w[1] < w[0]).count();
        assert!(out_of_order > 0 && up.reordered > 0, "{up:?}");
    }

    #[test]
    fn a_cut_drops_everything_both_ways_then_ends() {
        let (addr, stop, thread) = echo();
        let proxy = Proxy::spawn(addr, ProxyConfig::default()).unwrap();
        assert_eq!(round_trip(&proxy, 10).len(), 10);
        proxy.cut_for(Duration::from_millis(300));
        assert!(proxy.is_cut());
        assert!(round_trip(&proxy, 50).is_empty());
        std::thread::sleep(Duration::from_millis(300));
        assert!(!proxy.is_cut());
        assert_eq!(round_trip(&proxy, 10).len(), 10);
        let stats = proxy.stop();
        stop.store(true, Ordering::Relaxed);
        thread.join().unwrap();
        assert_eq!(stats.cuts, 1);
        assert!(stats.to_upstream.cut >= 49, "{stats:?}");
    }

    #[test]
    fn corrupt_flips_exactly_one_bit() {
        let (addr, stop, thread) = echo();
        let config = ProxyConfig {
            seed: 5,
            to_upstream: LinkFaults {
                corrupt: 1.0,
                ..LinkFaults::default()
            },
            to_downstream: LinkFaults::clean(),
        };
        let proxy = Proxy::spawn(addr, config).unwrap();
        let got = round_trip(&proxy, 100);
        let stats = proxy.stop();
        stop.store(true, Ordering::Relaxed);
        thread.join().unwrap();
        assert_eq!(stats.to_upstream.corrupted, 100);
        assert_eq!(got.len(), 100);
        // Datagram i came back with exactly one bit flipped (in order: no delay).
        for (i, v) in got.iter().enumerate() {
            assert_eq!(
                (v ^ i as u32).count_ones(),
                1,
                "datagram {i} came back as {v}"
            );
        }
    }
}
