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
//! - replies (loop → IPC): one per request, in the same order.
//! - states and events (loop → IPC): when full, the oldest is replaced and
//!   counted; the loop never waits.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crossbeam_queue::ArrayQueue;
use mimic_shm_types::{CommandReply, CommandRequest, GoalEvent, StateSample};

/// Requests waiting for the loop.
pub const REQUEST_CAPACITY: usize = 16;
/// State samples waiting for the IPC thread (about 8 s at 1 kHz).
pub const STATE_CAPACITY: usize = 8192;
/// Goal events waiting for the IPC thread.
pub const EVENT_CAPACITY: usize = 256;

/// The queues and flags shared by the two threads.
#[derive(Debug)]
pub struct Bridge {
    requests: ArrayQueue<CommandRequest>,
    replies: ArrayQueue<CommandReply>,
    states: ArrayQueue<StateSample>,
    events: ArrayQueue<GoalEvent>,
    states_dropped: AtomicU64,
    events_dropped: AtomicU64,
    replies_dropped: AtomicU64,
    loop_finished: AtomicBool,
}

impl Default for Bridge {
    fn default() -> Self {
        Bridge {
            requests: ArrayQueue::new(REQUEST_CAPACITY),
            replies: ArrayQueue::new(REQUEST_CAPACITY),
            states: ArrayQueue::new(STATE_CAPACITY),
            events: ArrayQueue::new(EVENT_CAPACITY),
            states_dropped: AtomicU64::new(0),
            events_dropped: AtomicU64::new(0),
            replies_dropped: AtomicU64::new(0),
            loop_finished: AtomicBool::new(false),
        }
    }
}

impl Bridge {
    // ---- loop side ----

    /// The next request, if any (loop thread).
    pub fn take_request(&self) -> Option<CommandRequest> {
        self.requests.pop()
    }

    /// Hands the reply to the last request taken (loop thread).
    pub fn send_reply(&self, reply: CommandReply) {
        if self.replies.push(reply).is_err() {
            // Cannot happen: there are never more replies than requests taken.
            self.replies_dropped.fetch_add(1, Ordering::Relaxed);
        }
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

    /// The loop has stopped; the IPC thread drains the queues and ends.
    pub fn finish(&self) {
        self.loop_finished.store(true, Ordering::Release);
    }

    // ---- IPC side ----

    /// Whether another request fits (IPC thread).
    pub fn has_room_for_request(&self) -> bool {
        !self.requests.is_full()
    }

    /// Queues a copied request for the loop (IPC thread). `false` if the
    /// queue is full (check [`Bridge::has_room_for_request`] first).
    pub fn queue_request(&self, request: CommandRequest) -> bool {
        self.requests.push(request).is_ok()
    }

    /// The next reply, if any (IPC thread).
    pub fn take_reply(&self) -> Option<CommandReply> {
        self.replies.pop()
    }

    /// The next state sample, if any (IPC thread).
    pub fn take_state(&self) -> Option<StateSample> {
        self.states.pop()
    }

    /// The next goal event, if any (IPC thread).
    pub fn take_event(&self) -> Option<GoalEvent> {
        self.events.pop()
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
            assert!(b.queue_request(CommandRequest::new(CommandKind::Stop, id)));
        }
        assert!(!b.has_room_for_request());
        assert!(!b.queue_request(CommandRequest::new(CommandKind::Stop, 99)));
        assert_eq!(b.take_request().map(|r| r.request_id), Some(0));
    }
}
