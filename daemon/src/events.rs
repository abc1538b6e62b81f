//! A fixed-capacity queue of goal events between the controller and the
//! publisher: the controller pushes during a cycle, the runtime drains after it.

use mimic_shm_types::GoalEvent;

/// Capacity of the queue. A cycle produces at most a handful of events.
pub const EVENT_QUEUE_CAPACITY: usize = 32;

/// Ring buffer of [`GoalEvent`]s; when full, the oldest is dropped and counted.
#[derive(Debug, Clone)]
pub struct EventQueue {
    buf: [Option<GoalEvent>; EVENT_QUEUE_CAPACITY],
    head: usize,
    len: usize,
    dropped: u64,
}

impl Default for EventQueue {
    fn default() -> Self {
        EventQueue {
            buf: [None; EVENT_QUEUE_CAPACITY],
            head: 0,
            len: 0,
            dropped: 0,
        }
    }
}

impl EventQueue {
    /// Appends an event.
    pub fn push(&mut self, event: GoalEvent) {
        if self.len == EVENT_QUEUE_CAPACITY {
            self.head = (self.head + 1) % EVENT_QUEUE_CAPACITY;
            self.len -= 1;
            self.dropped += 1;
        }
        self.buf[(self.head + self.len) % EVENT_QUEUE_CAPACITY] = Some(event);
        self.len += 1;
    }

    /// Removes the oldest event.
    pub fn pop(&mut self) -> Option<GoalEvent> {
        if self.len == 0 {
            return None;
        }
        let e = self.buf[self.head].take();
        self.head = (self.head + 1) % EVENT_QUEUE_CAPACITY;
        self.len -= 1;
        e
    }

    /// Events dropped because nobody drained the queue.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mimic_shm_types::Header;

    fn ev(id: u64) -> GoalEvent {
        GoalEvent {
            header: Header::CURRENT,
            kind: 1,
            reason: 0,
            goal_id: id,
            request_id: 0,
            cycle: 0,
            time_s: 0.0,
            joints: [0.0; 6],
            ee: [0.0; 3],
        }
    }

    #[test]
    fn fifo_and_overflow_drops_oldest() {
        let mut q = EventQueue::default();
        for i in 0..(EVENT_QUEUE_CAPACITY as u64 + 3) {
            q.push(ev(i));
        }
        assert_eq!(q.dropped(), 3);
        assert_eq!(q.pop().map(|e| e.goal_id), Some(3));
        let mut n = 1;
        while q.pop().is_some() {
            n += 1;
        }
        assert_eq!(n, EVENT_QUEUE_CAPACITY);
    }
}
