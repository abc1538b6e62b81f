//! The lock-free hand-over between the loop thread and the IPC thread.
//!
//! The loop thread never touches iceoryx2: iceoryx2 0.10 allocates a small
//! reference-counted block per sample, reply and received request, and every
//! notification is a system call. The IPC thread owns the ports; the two
//! threads exchange plain `Copy` payloads through bounded, preallocated,
//! lock-free queues (`crossbeam_queue::ArrayQueue`: push and pop neither
//! allocate nor lock).
//!
//! - requests (IPC → loop): a copy of each request taken from shared memory, so
//!   the client can no longer change it; the IPC thread stops taking requests
//!   while [`REQUEST_CAPACITY`] are waiting (they stay queued in iceoryx2).
//! - handled commands (loop → IPC): one per request, carrying the IPC thread's
//!   ticket (a scheduled command is answered when its cycle comes, so replies
//!   need not come back in request order) and the journal record.
//! - scene revisions (loop → IPC) and camera exposures (loop → camera thread).
//! - states and events (loop → IPC): when full, the oldest is replaced and
//!   counted; the loop never waits.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crossbeam_queue::ArrayQueue;
use mimic_shm_types::{CommandRecord, CommandRequest, GoalEvent, SceneSample, StateSample};

use crate::intake::SCHEDULE_CAPACITY;

/// Requests waiting for the loop.
pub const REQUEST_CAPACITY: usize = 16;
/// Requests the IPC thread may hold unanswered: waiting for the loop, or
/// scheduled in the loop for a later cycle.
pub const IN_FLIGHT_CAPACITY: usize = REQUEST_CAPACITY + SCHEDULE_CAPACITY;
/// State samples waiting for the IPC thread (about 8 s at 1 kHz).
pub const STATE_CAPACITY: usize = 8192;
/// Goal events waiting for the IPC thread.
pub const EVENT_CAPACITY: usize = 256;
/// Scene revisions waiting for the IPC thread (only the newest matters).
pub const SCENE_CAPACITY: usize = 4;
/// Camera exposures waiting for the camera thread.
pub const SHUTTER_CAPACITY: usize = 4;

/// A request copied out of shared memory, with the IPC thread's ticket.
#[derive(Debug, Clone, Copy)]
pub struct Ticketed {
    /// Chosen by the IPC thread; comes back with the record.
    pub ticket: u64,
    /// The copy the loop validates.
    pub request: CommandRequest,
}

/// A handled command on its way back: the reply goes to the client holding
/// `ticket`, the record to the journal.
#[derive(Debug, Clone, Copy)]
pub struct Handled {
    /// The ticket of the request.
    pub ticket: u64,
    /// Request and reply.
    pub record: CommandRecord,
}

/// What the camera needs to take one frame: the cycle, and where the marker
/// was as measured in that cycle, in the scene of that cycle.
#[derive(Debug, Clone, Copy)]
pub struct Shutter {
    /// Frame number from 0.
    pub frame: u64,
    /// Control cycle of the exposure.
    pub cycle: u64,
    /// Control time, seconds.
    pub time_s: f64,
    /// Flange position of the measured joints, metres, base frame.
    pub flange: [f64; 3],
    /// The scene.
    pub scene: SceneSample,
}

/// The queues and flags shared by the loop, IPC and camera threads.
#[derive(Debug)]
pub struct Bridge {
    requests: ArrayQueue<Ticketed>,
    handled: ArrayQueue<Handled>,
    states: ArrayQueue<StateSample>,
    events: ArrayQueue<GoalEvent>,
    scenes: ArrayQueue<SceneSample>,
    shutters: ArrayQueue<Shutter>,
    states_dropped: AtomicU64,
    events_dropped: AtomicU64,
    replies_dropped: AtomicU64,
    frames_dropped: AtomicU64,
    loop_finished: AtomicBool,
}

impl Default for Bridge {
    fn default() -> Self {
        Bridge {
            requests: ArrayQueue::new(REQUEST_CAPACITY),
            handled: ArrayQueue::new(IN_FLIGHT_CAPACITY),
            states: ArrayQueue::new(STATE_CAPACITY),
            events: ArrayQueue::new(EVENT_CAPACITY),
            scenes: ArrayQueue::new(SCENE_CAPACITY),
            shutters: ArrayQueue::new(SHUTTER_CAPACITY),
            states_dropped: AtomicU64::new(0),
            events_dropped: AtomicU64::new(0),
            replies_dropped: AtomicU64::new(0),
            frames_dropped: AtomicU64::new(0),
            loop_finished: AtomicBool::new(false),
        }
    }
}

impl Bridge {
    // ---- loop side ----

    /// The next request, if any (loop thread).
    pub fn take_request(&self) -> Option<Ticketed> {
        self.requests.pop()
    }

    /// Hands a handled command back (loop thread).
    pub fn send_handled(&self, ticket: u64, record: &CommandRecord) {
        let handled = Handled {
            ticket,
            record: *record,
        };
        if self.handled.push(handled).is_err() {
            // Cannot happen: the IPC thread holds at most IN_FLIGHT_CAPACITY
            // requests, and each is handled once.
            self.replies_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Whether the state queue is full (the virtual clock waits instead of
    /// dropping).
    pub fn states_full(&self) -> bool {
        self.states.is_full()
    }

    /// Hands a state sample over (loop thread); replaces the oldest when full.
    pub fn publish_state(&self, sample: StateSample) {
        if self.states.force_push(sample).is_some() {
            self.states_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Hands a goal event over (loop thread); replaces the oldest when full.
    pub fn publish_event(&self, event: GoalEvent) {
        if self.events.force_push(event).is_some() {
            self.events_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Hands a new scene revision over (loop thread); older ones waiting are
    /// superseded.
    pub fn publish_scene(&self, scene: &SceneSample) {
        let _ = self.scenes.force_push(*scene);
    }

    /// Whether the camera is still busy with [`SHUTTER_CAPACITY`] exposures.
    pub fn shutters_full(&self) -> bool {
        self.shutters.is_full()
    }

    /// Asks the camera thread for a frame (loop thread); a frame the camera has
    /// no room for is dropped and counted.
    pub fn expose(&self, shutter: &Shutter) {
        if self.shutters.push(*shutter).is_err() {
            self.frames_dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// The loop has stopped; the other threads drain the queues and end.
    pub fn finish(&self) {
        self.loop_finished.store(true, Ordering::Release);
    }

    // ---- IPC and camera side ----

    /// Whether another request fits (IPC thread).
    pub fn has_room_for_request(&self) -> bool {
        !self.requests.is_full()
    }

    /// Queues a copied request for the loop (IPC thread). `false` if the
    /// queue is full (check [`Bridge::has_room_for_request`] first).
    pub fn queue_request(&self, ticket: u64, request: CommandRequest) -> bool {
        self.requests.push(Ticketed { ticket, request }).is_ok()
    }

    /// The next handled command, if any (IPC thread).
    pub fn take_handled(&self) -> Option<Handled> {
        self.handled.pop()
    }

    /// The next state sample, if any (IPC thread).
    pub fn take_state(&self) -> Option<StateSample> {
        self.states.pop()
    }

    /// The next goal event, if any (IPC thread).
    pub fn take_event(&self) -> Option<GoalEvent> {
        self.events.pop()
    }

    /// The newest scene revision, if one is waiting (IPC thread).
    pub fn take_scene(&self) -> Option<SceneSample> {
        let mut newest = None;
        while let Some(s) = self.scenes.pop() {
            newest = Some(s);
        }
        newest
    }

    /// The next exposure, if any (camera thread).
    pub fn take_shutter(&self) -> Option<Shutter> {
        self.shutters.pop()
    }

    /// Whether the loop has finished.
    pub fn is_finished(&self) -> bool {
        self.loop_finished.load(Ordering::Acquire)
    }

    /// (states, events, replies) dropped so far.
    pub fn dropped(&self) -> (u64, u64, u64) {
        (
            self.states_dropped.load(Ordering::Relaxed),
            self.events_dropped.load(Ordering::Relaxed),
            self.replies_dropped.load(Ordering::Relaxed),
        )
    }

    /// Camera frames dropped because the camera thread was busy.
    pub fn frames_dropped(&self) -> u64 {
        self.frames_dropped.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mimic_shm_types::CommandKind;

    #[test]
    fn full_state_queue_replaces_the_oldest_and_counts() {
        let b = Bridge::default();
        let mut s = StateSample::zeroed();
        for cycle in 0..(STATE_CAPACITY as u64 + 5) {
            s.cycle = cycle;
            b.publish_state(s);
        }
        assert_eq!(b.dropped().0, 5);
        assert_eq!(b.take_state().map(|s| s.cycle), Some(5));
    }

    #[test]
    fn requests_are_bounded_and_fifo() {
        let b = Bridge::default();
        for id in 0..REQUEST_CAPACITY as u64 {
            assert!(b.queue_request(id, CommandRequest::new(CommandKind::Stop, id)));
        }
        assert!(!b.has_room_for_request());
        assert!(!b.queue_request(99, CommandRequest::new(CommandKind::Stop, 99)));
        let first = b.take_request().unwrap();
        assert_eq!((first.ticket, first.request.request_id), (0, 0));
    }
}
