//! The loop's command intake: scheduled commands, the scene, and the order in
//! which one cycle's commands reach the controller.
//!
//! The live loop (`runtime.rs`) and the replay (`replay.rs`) both run a cycle's
//! commands through [`Intake`], so a recording replays through the same code
//! that made it.
//!
//! - A request with `at_cycle` = 0 (or the current cycle) takes effect now. One
//!   with a later `at_cycle` waits in one of [`SCHEDULE_CAPACITY`] preallocated
//!   slots and takes effect at the start of that cycle, before anything that
//!   arrives in the same cycle; its reply comes then. Scheduled commands with
//!   the same cycle run in the order they arrived; at most one move may be
//!   scheduled per cycle ([`RejectReason::ScheduleConflict`]), so that a cycle
//!   never examines two goals.
//! - An accepted e-stop cancels every scheduled command ([`RejectReason::Cancelled`]);
//!   so does shutdown.
//! - `add_obstacle` and `remove_obstacle` change the scene, which the daemon
//!   publishes on `<p>/scene` and the camera renders; the controller never sees
//!   them (obstacles are for the camera and for planners, not limits).
//!
//! Every handled command leaves a [`CommandRecord`]: the request as the loop
//! saw it and its reply, whose `cycle` is the cycle the command took effect
//! (or was rejected) at. Allocation-free after [`Intake::new`].

use mimic_shm_types::Rejection;
use mimic_shm_types::scene::MAX_OBSTACLES;
use mimic_shm_types::{
    Command, CommandKind, CommandRecord, CommandReply, CommandRequest, Header, Obstacle,
    RejectReason, SceneSample,
};

use crate::backend::Backend;
use crate::controller::Controller;

/// Commands that can wait for their cycle at once.
pub const SCHEDULE_CAPACITY: usize = 16;
/// Furthest ahead a command may be scheduled, seconds of control time.
pub const MAX_SCHEDULE_AHEAD_S: f64 = 3600.0;

#[derive(Debug, Clone, Copy)]
struct Slot {
    used: bool,
    ticket: u64,
    arrival: u64,
    request: CommandRequest,
}

impl Slot {
    const EMPTY: Slot = Slot {
        used: false,
        ticket: 0,
        arrival: 0,
        request: CommandRequest::new(CommandKind::Stop, 0),
    };
}

/// What happened to a request handed to [`Intake::submit`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Submitted {
    /// Handled now (accepted or rejected); the record went to the sink.
    Handled {
        /// Whether it was a move the controller accepted.
        moved: bool,
    },
    /// Waiting in a slot for its cycle; no reply yet.
    Scheduled,
}

/// Scheduled commands and the scene (see the module docs).
#[derive(Debug)]
pub struct Intake {
    slots: Box<[Slot]>,
    arrivals: u64,
    sequence: u64,
    max_ahead_cycles: u64,
    scene: SceneSample,
    next_obstacle_id: u64,
    scene_changed: bool,
}

impl Intake {
    /// An intake with an empty schedule and `scene` as the initial scene (its
    /// obstacles keep their ids when non-zero, else get ids from 1), for a
    /// control period of `period_s`.
    pub fn new(period_s: f64, scene: SceneSample) -> Self {
        let mut scene = scene;
        scene.header = Header::CURRENT;
        let count = (scene.count as usize).min(MAX_OBSTACLES);
        scene.count = count as u32;
        let mut next_obstacle_id = scene.obstacles[..count]
            .iter()
            .map(|o| o.id)
            .max()
            .unwrap_or(0)
            + 1;
        for o in &mut scene.obstacles[..count] {
            if o.id == 0 {
                o.id = next_obstacle_id;
                next_obstacle_id += 1;
            }
        }
        for o in &mut scene.obstacles[count..] {
            *o = Obstacle::NONE;
        }
        scene.revision = scene.revision.max(1);
        Intake {
            slots: vec![Slot::EMPTY; SCHEDULE_CAPACITY].into_boxed_slice(),
            arrivals: 0,
            sequence: 0,
            max_ahead_cycles: (MAX_SCHEDULE_AHEAD_S / period_s).max(1.0) as u64,
            scene,
            next_obstacle_id,
            // Published once at start.
            scene_changed: true,
        }
    }

    /// The scene as it stands.
    pub fn scene(&self) -> &SceneSample {
        &self.scene
    }

    /// The scene, once after each change (and once at start).
    pub fn take_scene_change(&mut self) -> Option<&SceneSample> {
        if self.scene_changed {
            self.scene_changed = false;
            Some(&self.scene)
        } else {
            None
        }
    }

    /// Commands waiting for their cycle.
    pub fn scheduled(&self) -> usize {
        self.slots.iter().filter(|s| s.used).count()
    }

    /// Step 2 of a cycle: the scheduled commands due at this cycle, then up to
    /// `max` requests from `source` (`(ticket, request)` pairs; the ticket comes
    /// back with the record). Stops taking from `source` after a move that was
    /// handled now, so that a cycle examines at most one goal. Returns how many
    /// requests were taken from `source`.
    pub fn run_cycle<B: Backend>(
        &mut self,
        controller: &mut Controller<B>,
        max: usize,
        mut source: impl FnMut() -> Option<(u64, CommandRequest)>,
        sink: &mut impl FnMut(u64, &CommandRecord),
    ) -> usize {
        let mut moved = self.run_due(controller, sink);
        let mut taken = 0;
        while taken < max && !moved {
            let Some((ticket, request)) = source() else {
                break;
            };
            taken += 1;
            if let Submitted::Handled { moved: m } = self.submit(controller, ticket, &request, sink)
            {
                moved = m;
            }
        }
        taken
    }

    fn run_due<B: Backend>(
        &mut self,
        controller: &mut Controller<B>,
        sink: &mut impl FnMut(u64, &CommandRecord),
    ) -> bool {
        let cycle = controller.cycle();
        let mut moved = false;
        // Bounded: each pass empties one slot.
        for _ in 0..SCHEDULE_CAPACITY {
            let next = self
                .slots
                .iter()
                .enumerate()
                .filter(|(_, s)| s.used && s.request.at_cycle <= cycle)
                .min_by_key(|(_, s)| s.arrival)
                .map(|(i, _)| i);
            let Some(i) = next else {
                break;
            };
            self.slots[i].used = false;
            let Slot {
                ticket, request, ..
            } = self.slots[i];
            let reply = self.execute(controller, &request);
            moved |= request.kind == CommandKind::Move.code() && reply.outcome().is_ok();
            self.record(ticket, &request, reply, sink);
        }
        moved
    }

    /// One request from a client, at the controller's current cycle: handled
    /// now, or scheduled for its `at_cycle`.
    pub fn submit<B: Backend>(
        &mut self,
        controller: &mut Controller<B>,
        ticket: u64,
        request: &CommandRequest,
        sink: &mut impl FnMut(u64, &CommandRecord),
    ) -> Submitted {
        let cycle = controller.cycle();
        let at = request.at_cycle;
        if at != 0 && at > cycle {
            match self.schedule(cycle, ticket, request) {
                Ok(()) => return Submitted::Scheduled,
                Err(rejection) => {
                    let reply = CommandReply::rejected(request.request_id, rejection, cycle);
                    self.record(ticket, request, reply, sink);
                    return Submitted::Handled { moved: false };
                }
            }
        }
        let reply = if at != 0 && at < cycle {
            CommandReply::rejected(
                request.request_id,
                Rejection::new(RejectReason::TooLate),
                cycle,
            )
        } else {
            self.execute(controller, request)
        };
        let moved = request.kind == CommandKind::Move.code() && reply.outcome().is_ok();
        self.record(ticket, request, reply, sink);
        if request.kind == CommandKind::Estop.code() && reply.outcome().is_ok() {
            self.cancel_all(cycle, RejectReason::Cancelled, sink);
        }
        Submitted::Handled { moved }
    }

    fn schedule(
        &mut self,
        cycle: u64,
        ticket: u64,
        request: &CommandRequest,
    ) -> Result<(), Rejection> {
        // Tell the client about a malformed command now, not when it is due.
        request.validate()?;
        if request.at_cycle - cycle > self.max_ahead_cycles {
            return Err(Rejection::new(RejectReason::TooFarAhead));
        }
        let is_move = request.kind == CommandKind::Move.code();
        if is_move
            && self.slots.iter().any(|s| {
                s.used && s.request.at_cycle == request.at_cycle && s.request.kind == request.kind
            })
        {
            return Err(Rejection::new(RejectReason::ScheduleConflict));
        }
        let Some(slot) = self.slots.iter_mut().find(|s| !s.used) else {
            return Err(Rejection::new(RejectReason::ScheduleFull));
        };
        self.arrivals += 1;
        *slot = Slot {
            used: true,
            ticket,
            arrival: self.arrivals,
            request: *request,
        };
        Ok(())
    }

    /// The effect of one command at the controller's current cycle, whatever
    /// its `at_cycle`: the scene's commands here, the rest in the controller.
    /// The replay calls this with each recorded command at its recorded cycle.
    pub fn execute<B: Backend>(
        &mut self,
        controller: &mut Controller<B>,
        request: &CommandRequest,
    ) -> CommandReply {
        let cycle = controller.cycle();
        let id = request.request_id;
        match request.validate() {
            Ok(Command::AddObstacle(obstacle)) => match self.add_obstacle(obstacle, cycle) {
                Ok(oid) => CommandReply::accepted(id, oid, cycle),
                Err(r) => CommandReply::rejected(id, r, cycle),
            },
            Ok(Command::RemoveObstacle(oid)) => match self.remove_obstacle(oid, cycle) {
                Ok(()) => CommandReply::accepted(id, 0, cycle),
                Err(r) => CommandReply::rejected(id, r, cycle),
            },
            _ => controller.handle_command(request),
        }
    }

    fn add_obstacle(&mut self, obstacle: Obstacle, cycle: u64) -> Result<u64, Rejection> {
        let count = self.scene.count as usize;
        if count >= MAX_OBSTACLES {
            return Err(Rejection::new(RejectReason::SceneFull));
        }
        let id = self.next_obstacle_id;
        self.next_obstacle_id += 1;
        self.scene.obstacles[count] = Obstacle { id, ..obstacle };
        self.scene.count += 1;
        self.changed(cycle);
        Ok(id)
    }

    fn remove_obstacle(&mut self, id: u64, cycle: u64) -> Result<(), Rejection> {
        let count = self.scene.count as usize;
        let Some(i) = self.scene.obstacles[..count]
            .iter()
            .position(|o| o.id == id && id != 0)
        else {
            return Err(Rejection::new(RejectReason::UnknownObstacle));
        };
        self.scene.obstacles.copy_within(i + 1..count, i);
        self.scene.obstacles[count - 1] = Obstacle::NONE;
        self.scene.count -= 1;
        self.changed(cycle);
        Ok(())
    }

    fn changed(&mut self, cycle: u64) {
        self.scene.revision += 1;
        self.scene.cycle = cycle;
        self.scene_changed = true;
    }

    /// Rejects every scheduled command with `reason` at `cycle` (e-stop,
    /// shutdown).
    pub fn cancel_all(
        &mut self,
        cycle: u64,
        reason: RejectReason,
        sink: &mut impl FnMut(u64, &CommandRecord),
    ) {
        for i in 0..self.slots.len() {
            if !self.slots[i].used {
                continue;
            }
            self.slots[i].used = false;
            let Slot {
                ticket, request, ..
            } = self.slots[i];
            let reply = CommandReply::rejected(request.request_id, Rejection::new(reason), cycle);
            self.record(ticket, &request, reply, sink);
        }
    }

    fn record(
        &mut self,
        ticket: u64,
        request: &CommandRequest,
        reply: CommandReply,
        sink: &mut impl FnMut(u64, &CommandRecord),
    ) {
        let record = CommandRecord {
            header: Header::CURRENT,
            sequence: self.sequence,
            reply,
            request: *request,
        };
        self.sequence += 1;
        sink(ticket, &record);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::{Backend, SimBackend};
    use mimic_config::DaemonConfig;
    use mimic_shm_types::Mode;

    fn controller() -> Controller<SimBackend> {
        let config = DaemonConfig::default();
        let mut backend = SimBackend::new(config.sim);
        let initial = backend.start().unwrap();
        Controller::new(&config, backend, initial)
    }

    fn step(
        c: &mut Controller<SimBackend>,
        intake: &mut Intake,
        inbox: &mut Vec<(u64, CommandRequest)>,
        out: &mut Vec<(u64, CommandRecord)>,
    ) {
        c.begin_cycle();
        inbox.reverse();
        intake.run_cycle(c, 4, || inbox.pop(), &mut |t, r| out.push((t, *r)));
        inbox.reverse();
        c.end_cycle();
    }

    #[test]
    fn scheduled_commands_take_effect_at_their_cycle_in_arrival_order() {
        let mut c = controller();
        let mut intake = Intake::new(0.001, SceneSample::empty());
        let mut out = Vec::new();
        let mv = CommandRequest::plane_move(1, 0.5, &[[0.6, 0.05]])
            .unwrap()
            .at(20);
        let stop = CommandRequest::new(CommandKind::Stop, 2).at(20);
        let mut inbox = vec![(10, mv), (11, stop)];
        for _ in 0..30 {
            step(&mut c, &mut intake, &mut inbox, &mut out);
        }
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].0, 10);
        assert_eq!(out[0].1.reply.cycle, 20);
        assert_eq!(out[0].1.reply.outcome(), Ok(()));
        assert_eq!(out[1].0, 11);
        assert_eq!(out[1].1.reply.cycle, 20);
        assert_eq!(out[0].1.sequence + 1, out[1].1.sequence);
        assert_ne!(c.mode(), Mode::Moving);
    }

    #[test]
    fn late_far_conflicting_and_overflowing_schedules_are_rejected() {
        let mut c = controller();
        let mut intake = Intake::new(0.001, SceneSample::empty());
        let mut out = Vec::new();
        let mut inbox = Vec::new();
        for _ in 0..5 {
            step(&mut c, &mut intake, &mut inbox, &mut out);
        }
        let reason = |r: &CommandRecord| r.reply.outcome().unwrap_err().reason;
        inbox.push((1, CommandRequest::new(CommandKind::Stop, 1).at(2)));
        inbox.push((2, CommandRequest::new(CommandKind::Stop, 2).at(u64::MAX)));
        let mv = CommandRequest::plane_move(3, 0.5, &[[0.6, 0.05]]).unwrap();
        inbox.push((3, mv.at(100)));
        inbox.push((4, mv.at(100)));
        step(&mut c, &mut intake, &mut inbox, &mut out);
        assert_eq!(reason(&out[0].1), RejectReason::TooLate);
        assert_eq!(reason(&out[1].1), RejectReason::TooFarAhead);
        assert_eq!(reason(&out[2].1), RejectReason::ScheduleConflict);
        assert_eq!(intake.scheduled(), 1);
        out.clear();
        for i in 0..SCHEDULE_CAPACITY as u64 {
            inbox.push((
                10 + i,
                CommandRequest::new(CommandKind::Stop, 10 + i).at(200 + i),
            ));
        }
        for _ in 0..5 {
            step(&mut c, &mut intake, &mut inbox, &mut out);
        }
        assert_eq!(intake.scheduled(), SCHEDULE_CAPACITY);
        assert_eq!(out.len(), 1);
        assert_eq!(reason(&out[0].1), RejectReason::ScheduleFull);
    }

    #[test]
    fn estop_cancels_the_schedule() {
        let mut c = controller();
        let mut intake = Intake::new(0.001, SceneSample::empty());
        let mut out = Vec::new();
        let mut inbox = vec![
            (1, CommandRequest::new(CommandKind::Stop, 1).at(50)),
            (2, CommandRequest::new(CommandKind::Estop, 2)),
        ];
        step(&mut c, &mut intake, &mut inbox, &mut out);
        assert_eq!(intake.scheduled(), 0);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].0, 2);
        assert_eq!(out[1].0, 1);
        assert_eq!(
            out[1].1.reply.outcome().unwrap_err().reason,
            RejectReason::Cancelled
        );
    }

    #[test]
    fn one_move_per_cycle() {
        let mut c = controller();
        let mut intake = Intake::new(0.001, SceneSample::empty());
        let mut out = Vec::new();
        let a = CommandRequest::plane_move(1, 0.5, &[[0.6, 0.05]]).unwrap();
        let b = CommandRequest::plane_move(2, 0.5, &[[0.62, 0.05]]).unwrap();
        let mut inbox = vec![(1, a), (2, b)];
        step(&mut c, &mut intake, &mut inbox, &mut out);
        assert_eq!(out.len(), 1);
        step(&mut c, &mut intake, &mut inbox, &mut out);
        assert_eq!(out.len(), 2);
        assert_eq!(out[1].1.reply.cycle, out[0].1.reply.cycle + 1);
    }

    #[test]
    fn obstacles_are_added_and_removed_with_fresh_ids() {
        let mut c = controller();
        let mut scene = SceneSample::empty();
        scene.count = 1;
        scene.obstacles[0] = Obstacle {
            id: 0,
            x: 0.6,
            y: 0.0,
            radius: 0.05,
            height: 0.2,
        };
        let mut intake = Intake::new(0.001, scene);
        assert_eq!(
            intake.take_scene_change().map(|s| s.obstacles()[0].id),
            Some(1)
        );
        assert!(intake.take_scene_change().is_none());
        let add = CommandRequest::add_obstacle(1, 0.7, 0.1, 0.04, 0.3).unwrap();
        let reply = intake.execute(&mut c, &add);
        assert_eq!(reply.goal_id, 2);
        let s = *intake.take_scene_change().unwrap();
        assert_eq!(s.count, 2);
        assert_eq!(s.revision, 2);
        assert_eq!(
            intake
                .execute(&mut c, &CommandRequest::remove_obstacle(2, 1))
                .outcome(),
            Ok(())
        );
        assert_eq!(intake.scene().obstacles()[0].id, 2);
        let again = intake.execute(&mut c, &CommandRequest::remove_obstacle(3, 1));
        assert_eq!(
            again.outcome().unwrap_err().reason,
            RejectReason::UnknownObstacle
        );
        let mut bad = add;
        bad.obstacle.radius = -1.0;
        assert_eq!(
            intake.execute(&mut c, &bad).outcome().unwrap_err().reason,
            RejectReason::OutOfRange
        );
        for i in 0..MAX_OBSTACLES as u64 {
            let r = intake.execute(&mut c, &add);
            assert_eq!(r.outcome().is_ok(), i < MAX_OBSTACLES as u64 - 1);
        }
        assert_eq!(
            intake.execute(&mut c, &add).outcome().unwrap_err().reason,
            RejectReason::SceneFull
        );
    }
}
