//! Bit-exact replay of a recorded run.
//!
//! A recording holds every state sample the daemon published and every command
//! the loop handled, with the cycle it took effect at ([`CommandRecord`]).
//! [`verify`] picks the run up at the first recorded cycle at which the
//! controller was idle and at rest (nothing else is hidden in an idle
//! controller: see [`Controller::resume`]), puts a simulated arm in exactly the
//! recorded measured state, and runs the same [`Controller`] and [`Intake`]
//! the daemon runs, in virtual time, feeding each recorded command at its
//! recorded cycle. Every replayed setpoint is compared with the recorded one
//! bit for bit, and every replayed reply with the recorded reply.
//!
//! What a recording cannot reproduce shows as a divergence at its cycle: a
//! shutdown (SIGINT/SIGTERM) while the arm moved, a deadline-miss fault of the
//! real-time clock, a configuration that differs from the daemon's.

use mimic_shm_types::{
    CommandRecord, CommandReply, Mode, NUM_JOINTS, RejectReason, ReplyStatus, StateSample,
};

use crate::backend::{Backend, BackendStartError, SimBackend};
use crate::controller::{Controller, Resume};
use crate::intake::Intake;
use mimic_config::{BackendKind, DaemonConfig};

/// The outcome of a replay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayReport {
    /// The recorded cycle the replay started at.
    pub start_cycle: u64,
    /// Cycles whose setpoints were compared (up to and including the first
    /// divergence).
    pub cycles_compared: u64,
    /// Recorded commands fed to the controller.
    pub commands_replayed: u64,
    /// Recorded commands skipped: before the start, or rejected by the
    /// scheduler without reaching the controller.
    pub commands_skipped: u64,
    /// The first difference, if any.
    pub divergence: Option<Divergence>,
}

impl ReplayReport {
    /// Whether the replay reproduced the recording exactly.
    pub fn identical(&self) -> bool {
        self.divergence.is_none()
    }
}

/// The first place a replay differs from its recording.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Divergence {
    /// The cycle.
    pub cycle: u64,
    /// The joint (for setpoints), or the command's sequence number (for replies).
    pub joint: usize,
    /// The recorded value (setpoint in rad; for replies the reply status code).
    pub recorded: f64,
    /// The replayed value.
    pub replayed: f64,
    /// What differs: `"setpoint"`, `"mode"` or `"reply"`.
    pub what: &'static str,
}

/// Why a recording cannot be replayed at all.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// No state samples.
    #[error("the recording holds no state samples")]
    Empty,
    /// No cycle at which the controller was idle at rest.
    #[error(
        "the recording has no cycle at which the arm was idle and at rest for 4 cycles in a row (start recording before the first command)"
    )]
    NoRestPoint,
    /// Samples are missing after the start.
    #[error(
        "the recording lost samples: cycle {after} is followed by cycle {next}; it can be replayed only up to the gap"
    )]
    Gap {
        /// Last cycle before the gap.
        after: u64,
        /// First cycle after it.
        next: u64,
    },
    /// Replay drives the simulated arm only.
    #[error("the recorded daemon used the {0:?} backend; replay reproduces sim-backend runs only")]
    NotSim(BackendKind),
    /// The simulated arm did not start.
    #[error(transparent)]
    Backend(#[from] BackendStartError),
}

/// Consecutive identical, motionless setpoints that make a rest point.
const REST_CYCLES: usize = 4;

fn at_rest(samples: &[StateSample]) -> bool {
    let last = &samples[samples.len() - 1];
    last.mode() == Some(Mode::Idle)
        && last.setpoint_vel.iter().all(|v| *v == 0.0)
        && last.setpoint_acc.iter().all(|v| *v == 0.0)
        && samples.windows(2).all(|w| {
            w[1].cycle == w[0].cycle + 1
                && w[0].mode() == Some(Mode::Idle)
                && bits(&w[0].setpoint) == bits(&w[1].setpoint)
        })
}

fn bits(q: &[f64; NUM_JOINTS]) -> [u64; NUM_JOINTS] {
    q.map(f64::to_bits)
}

/// Index of the first sample the replay can start at.
fn start_index(states: &[StateSample]) -> Option<usize> {
    if states.first().is_some_and(|s| {
        s.cycle == 0 && s.mode() == Some(Mode::Idle) && s.joint_vel.iter().all(|v| *v == 0.0)
    }) {
        // The daemon's first cycle: the controller was just built.
        return Some(0);
    }
    (REST_CYCLES - 1..states.len()).find(|&i| at_rest(&states[i + 1 - REST_CYCLES..=i]))
}

/// Replays `states` and `commands` (in any order; sorted here by sequence)
/// under `config` and compares every setpoint bit for bit.
pub fn verify(
    config: &DaemonConfig,
    states: &[StateSample],
    commands: &[CommandRecord],
) -> Result<ReplayReport, ReplayError> {
    if config.backend != BackendKind::Sim {
        return Err(ReplayError::NotSim(config.backend));
    }
    if states.is_empty() {
        return Err(ReplayError::Empty);
    }
    let start = start_index(states).ok_or(ReplayError::NoRestPoint)?;
    let states = &states[start..];
    let first = states[0];
    let mut commands: Vec<&CommandRecord> = commands.iter().collect();
    commands.sort_by_key(|c| c.sequence);

    let mut backend = SimBackend::new(config.sim);
    backend.start()?;
    backend.arm_mut().set_state(&first.joints, &first.joint_vel);
    let initial = backend.start()?;
    let mut controller = Controller::resume(
        config,
        backend,
        initial,
        Resume {
            cycle: first.cycle,
            setpoint: first.setpoint,
            next_goal_id: first.goal_id + 1,
            deadline_misses: first.deadline_misses,
        },
    );
    let mut intake = Intake::new(config.period_s(), mimic_shm_types::SceneSample::empty());

    let mut report = ReplayReport {
        start_cycle: first.cycle,
        cycles_compared: 0,
        commands_replayed: 0,
        commands_skipped: 0,
        divergence: None,
    };
    let mut next_command = 0;
    while next_command < commands.len() && commands[next_command].reply.cycle < first.cycle {
        next_command += 1;
        report.commands_skipped += 1;
    }
    for (k, recorded) in states.iter().enumerate() {
        if k > 0 && recorded.cycle != states[k - 1].cycle + 1 {
            return Err(ReplayError::Gap {
                after: states[k - 1].cycle,
                next: recorded.cycle,
            });
        }
        controller.begin_cycle();
        while next_command < commands.len() && commands[next_command].reply.cycle == recorded.cycle
        {
            let record = commands[next_command];
            next_command += 1;
            if schedule_rejection(&record.reply) {
                report.commands_skipped += 1;
                continue;
            }
            let reply = intake.execute(&mut controller, &record.request);
            report.commands_replayed += 1;
            if !same_reply(&reply, &record.reply) {
                report.cycles_compared = k as u64 + 1;
                report.divergence = Some(Divergence {
                    cycle: recorded.cycle,
                    joint: record.sequence as usize,
                    recorded: f64::from(record.reply.status),
                    replayed: f64::from(reply.status),
                    what: "reply",
                });
                return Ok(report);
            }
        }
        let replayed = *controller.end_cycle();
        report.cycles_compared = k as u64 + 1;
        if let Some(j) = (0..NUM_JOINTS)
            .find(|&j| replayed.setpoint[j].to_bits() != recorded.setpoint[j].to_bits())
        {
            report.divergence = Some(Divergence {
                cycle: recorded.cycle,
                joint: j,
                recorded: recorded.setpoint[j],
                replayed: replayed.setpoint[j],
                what: "setpoint",
            });
            return Ok(report);
        }
        if replayed.mode != recorded.mode {
            report.divergence = Some(Divergence {
                cycle: recorded.cycle,
                joint: 0,
                recorded: f64::from(recorded.mode),
                replayed: f64::from(replayed.mode),
                what: "mode",
            });
            return Ok(report);
        }
    }
    report.commands_skipped += (commands.len() - next_command) as u64;
    Ok(report)
}

fn schedule_rejection(reply: &CommandReply) -> bool {
    reply.status == ReplyStatus::Rejected.code()
        && RejectReason::from_code(reply.reason).is_some_and(RejectReason::is_schedule_rejection)
}

fn same_reply(a: &CommandReply, b: &CommandReply) -> bool {
    a.status == b.status
        && a.reason == b.reason
        && a.goal_id == b.goal_id
        && a.index == b.index
        && a.cycle == b.cycle
}

#[cfg(test)]
mod tests {
    use super::*;
    use mimic_shm_types::{CommandKind, CommandRequest, Header};

    /// Runs a controller like the daemon's loop, recording what a recorder
    /// would: (states, commands). `script` holds (cycle, request) pairs.
    fn record(
        config: &DaemonConfig,
        cycles: u64,
        script: &[(u64, CommandRequest)],
    ) -> (Vec<StateSample>, Vec<CommandRecord>) {
        let mut backend = SimBackend::new(config.sim);
        let initial = backend.start().unwrap();
        let mut c = Controller::new(config, backend, initial);
        let mut intake = Intake::new(config.period_s(), mimic_shm_types::SceneSample::empty());
        let mut states = Vec::new();
        let mut commands = Vec::new();
        for cycle in 0..cycles {
            c.begin_cycle();
            let mut inbox: Vec<(u64, CommandRequest)> = script
                .iter()
                .filter(|(at, _)| *at == cycle)
                .map(|(_, r)| (0, *r))
                .rev()
                .collect();
            intake.run_cycle(&mut c, 4, || inbox.pop(), &mut |_, r| commands.push(*r));
            states.push(*c.end_cycle());
        }
        (states, commands)
    }

    fn script() -> Vec<(u64, CommandRequest)> {
        let square = [
            [0.55, -0.1],
            [0.75, -0.1],
            [0.75, 0.15],
            [0.55, 0.15],
            [0.55, -0.1],
        ];
        vec![
            (50, CommandRequest::plane_move(1, 2.0, &square).unwrap()),
            (
                900,
                CommandRequest::plane_move(2, 1.0, &[[0.65, 0.0]]).unwrap(),
            ),
            (1300, CommandRequest::new(CommandKind::Stop, 3)),
            (1400, CommandRequest::new(CommandKind::Estop, 4)),
            (1700, CommandRequest::new(CommandKind::Reset, 5)),
            (1750, CommandRequest::new(CommandKind::Stop, 6).at(1800)),
            (
                2000,
                CommandRequest::plane_move(7, 0.5, &[[0.6, 0.1]]).unwrap(),
            ),
        ]
    }

    #[test]
    fn a_recorded_run_replays_bit_for_bit() {
        let config = DaemonConfig::default();
        let (states, commands) = record(&config, 3500, &script());
        assert!(commands.len() >= 7);
        let report = verify(&config, &states, &commands).unwrap();
        assert_eq!(report.divergence, None, "{report:?}");
        assert_eq!(report.start_cycle, 0);
        assert_eq!(report.cycles_compared, 3500);
        assert!(report.commands_replayed >= 7);
    }

    #[test]
    fn a_recording_that_starts_mid_run_replays_from_its_first_rest_point() {
        let config = DaemonConfig::default();
        let (states, commands) = record(&config, 3500, &script());
        // Start inside the first motion: the replay picks up once it is idle
        // again (after the second move, before the stop at 1300).
        let late = &states[400..];
        let report = verify(&config, late, &commands).unwrap();
        assert_eq!(report.divergence, None, "{report:?}");
        assert!(report.start_cycle > 400);
        assert!(report.commands_skipped >= 1);
    }

    #[test]
    fn a_changed_setpoint_or_command_is_found_at_its_cycle() {
        let config = DaemonConfig::default();
        let (mut states, commands) = record(&config, 2000, &script());
        states[1234].setpoint[2] = f64::from_bits(states[1234].setpoint[2].to_bits() ^ 1);
        let report = verify(&config, &states, &commands).unwrap();
        let d = report.divergence.unwrap();
        assert_eq!((d.cycle, d.joint, d.what), (1234, 2, "setpoint"));

        let (states, mut commands) = record(&config, 2000, &script());
        commands[0].request.goal.points[1][0] += 1e-12;
        let d = verify(&config, &states, &commands)
            .unwrap()
            .divergence
            .unwrap();
        assert_eq!(d.what, "setpoint");
        assert!((50..900).contains(&d.cycle), "{d:?}");
    }

    #[test]
    fn unreplayable_recordings_are_refused_with_a_reason() {
        let config = DaemonConfig::default();
        assert!(matches!(verify(&config, &[], &[]), Err(ReplayError::Empty)));
        let (mut states, commands) = record(&config, 600, &script());
        states.remove(300);
        assert!(matches!(
            verify(&config, &states, &commands),
            Err(ReplayError::Gap {
                after: 299,
                next: 301
            })
        ));
        let mut moving = StateSample::zeroed();
        moving.header = Header::CURRENT;
        moving.cycle = 7;
        moving.mode = Mode::Moving.code();
        assert!(matches!(
            verify(&config, &[moving; 8], &[]),
            Err(ReplayError::NoRestPoint)
        ));
    }
}
