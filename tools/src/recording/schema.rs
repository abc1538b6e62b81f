//! The JSON shape of every message of a recording, its JSON Schema, and the
//! conversions between the wire structs and JSON.
//!
//! Each message type has one serde struct used both ways: the names that are
//! there for people (`mode`, `kind`, ...) are written but not read back; the
//! codes (`mode_code`, `kind_code`, ...) are what the reader decodes. The
//! JSON Schema of each channel is derived from the same struct (`schemars`,
//! the serialised form; the field documentation is each property's
//! description), so the two cannot drift; only the camera's
//! `foxglove.CompressedImage` is Foxglove's published schema.

use std::borrow::Cow;

use base64::Engine as _;
use mimic_shm_types::command::{CommandReply, ReplyStatus};
use mimic_shm_types::goal::MotionGoal;
use mimic_shm_types::scene::{MAX_OBSTACLES, Obstacle};
use mimic_shm_types::{
    AbortReason, BackendCode, CommandKind, CommandRecord, CommandRequest, FaultCode, GoalEvent,
    GoalEventKind, GoalForm, GoalSpace, Header, LimitSet, LinkSample, LinkState, MAX_WAYPOINTS,
    Mode, NUM_JOINTS, RejectReason, SceneSample, StateSample,
};
use schemars::JsonSchema;
use schemars::generate::{Contract, SchemaSettings};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::num::{Num, floats, nums};
use super::{
    CAMERA_FRAME_ID, MarkerRecord, TOPIC_CAMERA, TOPIC_COMMANDS, TOPIC_GOAL_EVENTS, TOPIC_MARKERS,
    TOPIC_SCENE, TOPIC_STATE,
};

/// Schema encoding of every channel.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";

/// One channel of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelSpec {
    /// The topic.
    pub topic: &'static str,
    /// The schema name.
    pub schema_name: &'static str,
}

/// Every channel a recording may have.
pub const CHANNELS: [ChannelSpec; 6] = [
    ChannelSpec {
        topic: TOPIC_STATE,
        schema_name: "mimic.StateSample",
    },
    ChannelSpec {
        topic: TOPIC_COMMANDS,
        schema_name: "mimic.CommandRecord",
    },
    ChannelSpec {
        topic: TOPIC_GOAL_EVENTS,
        schema_name: "mimic.GoalEvent",
    },
    ChannelSpec {
        topic: TOPIC_SCENE,
        schema_name: "mimic.SceneSample",
    },
    ChannelSpec {
        topic: TOPIC_MARKERS,
        schema_name: "mimic.MarkerObservation",
    },
    ChannelSpec {
        topic: TOPIC_CAMERA,
        schema_name: "foxglove.CompressedImage",
    },
];

/// The spec of `topic`, if it is one of [`CHANNELS`].
pub fn channel_spec(topic: &str) -> Option<ChannelSpec> {
    CHANNELS.iter().copied().find(|c| c.topic == topic)
}

/// A code's name, or `unknown(<code>)`.
fn named(name: Option<&'static str>, code: u32) -> Cow<'static, str> {
    match name {
        Some(n) => Cow::Borrowed(n),
        None => Cow::Owned(format!("unknown({code})")),
    }
}

/// `None` for `marker`, the code for "none".
fn optional(value: u32, marker: u32) -> Option<u32> {
    (value != marker).then_some(value)
}

// ---------------------------------------------------------------------------
// State

type Name = Cow<'static, str>;

/// Configured joint limits, joints J1..J6.
#[derive(Serialize, Deserialize, JsonSchema)]
struct LimitsMsg {
    /// Lower position bound, rad.
    pos_min: [Num; NUM_JOINTS],
    /// Upper position bound, rad.
    pos_max: [Num; NUM_JOINTS],
    /// Velocity bound, rad/s.
    vel: [Num; NUM_JOINTS],
    /// Acceleration bound, rad/s^2.
    acc: [Num; NUM_JOINTS],
    /// Jerk bound, rad/s^3.
    jerk: [Num; NUM_JOINTS],
}

/// The backend's link to the arm (mimic_shm_types::LinkSample); state 'none'
/// and all zero for the sim. Read back with defaults, so that a recording of
/// contract version 2 (without a link) still reads.
#[derive(Serialize, Deserialize, JsonSchema)]
struct LinkMsg {
    /// Link state name: none (no link, the sim), up, down.
    #[serde(skip_deserializing)]
    state: Name,
    /// Link state code (what is read back).
    state_code: u32,
    /// Session id in use, 0 before the first handshake.
    session: u32,
    /// States accepted from the arm since the daemon started.
    received: u64,
    /// States lost: gaps between accepted sequences.
    lost: u64,
    /// Control cycles without a fresh state.
    late: u64,
    /// Datagrams the decoder refused.
    corrupt: u64,
    /// Duplicates of the last accepted state.
    duplicated: u64,
    /// States older than the last accepted one.
    out_of_order: u64,
    /// Well-formed packets refused: other address, session or kind.
    refused: u64,
    /// Setpoints the socket failed to send.
    send_errors: u64,
    /// The arm's STATUS_* bits: 1 enabled, 2 protective_stop, 4 watchdog, 8
    /// setpoint_rejected, 16 estop.
    arm_status: u32,
    /// The arm's fault code (0 none, 1 watchdog, 2 setpoint_jump, 3
    /// joint_limit, 4 following_error, 5 not_in_session).
    arm_fault: u32,
    /// States in a row the arm saw unanswered.
    arm_missed_replies: u32,
    /// Round trip in arm periods (sequence - last_echo).
    echo_lag: u32,
}

impl LinkMsg {
    fn of(l: &LinkSample) -> Self {
        LinkMsg {
            state: named(LinkState::from_code(l.state).map(LinkState::name), l.state),
            state_code: l.state,
            session: l.session,
            received: l.received,
            lost: l.lost,
            late: l.late,
            corrupt: l.corrupt,
            duplicated: l.duplicated,
            out_of_order: l.out_of_order,
            refused: l.refused,
            send_errors: l.send_errors,
            arm_status: l.arm_status,
            arm_fault: l.arm_fault,
            arm_missed_replies: l.arm_missed_replies,
            echo_lag: l.echo_lag,
        }
    }

    fn sample(&self) -> LinkSample {
        LinkSample {
            received: self.received,
            lost: self.lost,
            late: self.late,
            corrupt: self.corrupt,
            duplicated: self.duplicated,
            out_of_order: self.out_of_order,
            refused: self.refused,
            send_errors: self.send_errors,
            state: self.state_code,
            session: self.session,
            arm_status: self.arm_status,
            arm_fault: self.arm_fault,
            arm_missed_replies: self.arm_missed_replies,
            echo_lag: self.echo_lag,
        }
    }
}

impl Default for LinkMsg {
    fn default() -> Self {
        LinkMsg::of(&LinkSample::NONE)
    }
}

/// One control cycle of mimicd (mimic_shm_types::StateSample).
#[derive(Serialize, Deserialize, JsonSchema)]
struct StateMsg {
    /// Control cycle since the daemon started.
    cycle: u64,
    /// Control time, seconds (cycle * period_s).
    time_s: Num,
    /// Control period, seconds.
    period_s: Num,
    /// Mode name: idle, moving, stopping, estopped, faulted.
    #[serde(skip_deserializing)]
    mode: Name,
    /// Mode code (what is read back).
    mode_code: u32,
    /// Fault name, 'none' when there is no fault.
    #[serde(skip_deserializing)]
    fault: Name,
    /// Fault code.
    fault_code: u32,
    /// 0-based joint the fault refers to, null if none.
    fault_joint: Option<u32>,
    /// Goal being or last executed, 0 if none yet.
    goal_id: u64,
    /// Measured joint positions, rad, joints J1..J6.
    joints: [Num; NUM_JOINTS],
    /// Measured joint velocities, rad/s, joints J1..J6.
    joint_vel: [Num; NUM_JOINTS],
    /// Commanded joint positions, rad, joints J1..J6.
    setpoint: [Num; NUM_JOINTS],
    /// Commanded joint velocities, rad/s, joints J1..J6.
    setpoint_vel: [Num; NUM_JOINTS],
    /// Commanded joint accelerations, rad/s^2, joints J1..J6.
    setpoint_acc: [Num; NUM_JOINTS],
    /// End-effector (flange) position x, y, z, metres, base frame.
    ee: [Num; 3],
    /// Deadlines missed since start.
    deadline_misses: u64,
    /// Time the previous cycle's work took, nanoseconds.
    compute_ns: u64,
    /// Backend name.
    #[serde(skip_deserializing)]
    backend: Name,
    /// Backend code.
    backend_code: u32,
    #[serde(default)]
    link: LinkMsg,
    limits: LimitsMsg,
}

pub(crate) fn encode_state(s: &StateSample, out: &mut Vec<u8>) -> serde_json::Result<()> {
    let l = &s.limits;
    let msg = StateMsg {
        cycle: s.cycle,
        time_s: Num(s.time_s),
        period_s: Num(s.period_s),
        mode: named(Mode::from_code(s.mode).map(Mode::name), s.mode),
        mode_code: s.mode,
        fault: named(FaultCode::from_code(s.fault).map(FaultCode::name), s.fault),
        fault_code: s.fault,
        fault_joint: optional(s.fault_joint, u32::MAX),
        goal_id: s.goal_id,
        joints: nums(&s.joints),
        joint_vel: nums(&s.joint_vel),
        setpoint: nums(&s.setpoint),
        setpoint_vel: nums(&s.setpoint_vel),
        setpoint_acc: nums(&s.setpoint_acc),
        ee: nums(&s.ee),
        deadline_misses: s.deadline_misses,
        compute_ns: s.compute_ns,
        backend: named(
            BackendCode::from_code(s.backend).map(BackendCode::name),
            s.backend,
        ),
        backend_code: s.backend,
        link: LinkMsg::of(&s.link),
        limits: LimitsMsg {
            pos_min: nums(&l.pos_min),
            pos_max: nums(&l.pos_max),
            vel: nums(&l.vel),
            acc: nums(&l.acc),
            jerk: nums(&l.jerk),
        },
    };
    serde_json::to_writer(out, &msg)
}

pub(crate) fn decode_state(data: &[u8]) -> serde_json::Result<StateSample> {
    let m: StateMsg = serde_json::from_slice(data)?;
    Ok(StateSample {
        header: Header::CURRENT,
        mode: m.mode_code,
        fault: m.fault_code,
        cycle: m.cycle,
        time_s: m.time_s.0,
        period_s: m.period_s.0,
        goal_id: m.goal_id,
        joints: floats(m.joints),
        joint_vel: floats(m.joint_vel),
        setpoint: floats(m.setpoint),
        setpoint_vel: floats(m.setpoint_vel),
        setpoint_acc: floats(m.setpoint_acc),
        ee: floats(m.ee),
        limits: LimitSet {
            pos_min: floats(m.limits.pos_min),
            pos_max: floats(m.limits.pos_max),
            vel: floats(m.limits.vel),
            acc: floats(m.limits.acc),
            jerk: floats(m.limits.jerk),
        },
        deadline_misses: m.deadline_misses,
        compute_ns: m.compute_ns,
        fault_joint: m.fault_joint.unwrap_or(u32::MAX),
        backend: m.backend_code,
        link: m.link.sample(),
    })
}

// ---------------------------------------------------------------------------
// Goal events

/// A goal started, finished or was aborted (mimic_shm_types::GoalEvent).
#[derive(Serialize, Deserialize, JsonSchema)]
struct EventMsg {
    /// Control cycle of the event.
    cycle: u64,
    /// Control time, seconds.
    time_s: Num,
    /// Started, finished, aborted.
    #[serde(skip_deserializing)]
    kind: Name,
    /// Event kind code.
    kind_code: u32,
    /// Abort reason name, 'none' unless aborted.
    #[serde(skip_deserializing)]
    reason: Name,
    /// Abort reason code.
    reason_code: u32,
    /// The goal.
    goal_id: u64,
    /// The request that started the goal.
    request_id: u64,
    /// Measured joint positions at the event, rad, joints J1..J6.
    joints: [Num; NUM_JOINTS],
    /// End-effector position at the event, metres.
    ee: [Num; 3],
}

pub(crate) fn encode_event(e: &GoalEvent, out: &mut Vec<u8>) -> serde_json::Result<()> {
    let msg = EventMsg {
        cycle: e.cycle,
        time_s: Num(e.time_s),
        kind: named(
            GoalEventKind::from_code(e.kind).map(GoalEventKind::name),
            e.kind,
        ),
        kind_code: e.kind,
        reason: named(
            AbortReason::from_code(e.reason).map(AbortReason::name),
            e.reason,
        ),
        reason_code: e.reason,
        goal_id: e.goal_id,
        request_id: e.request_id,
        joints: nums(&e.joints),
        ee: nums(&e.ee),
    };
    serde_json::to_writer(out, &msg)
}

pub(crate) fn decode_event(data: &[u8]) -> serde_json::Result<GoalEvent> {
    let m: EventMsg = serde_json::from_slice(data)?;
    Ok(GoalEvent {
        header: Header::CURRENT,
        kind: m.kind_code,
        reason: m.reason_code,
        goal_id: m.goal_id,
        request_id: m.request_id,
        cycle: m.cycle,
        time_s: m.time_s.0,
        joints: floats(m.joints),
        ee: floats(m.ee),
    })
}

// ---------------------------------------------------------------------------
// Commands

/// A cylinder obstacle on the table.
#[derive(Serialize, Deserialize, JsonSchema)]
struct ObstacleMsg {
    /// Obstacle id (0: none).
    id: u64,
    /// Centre x, metres, base frame.
    x: Num,
    /// Centre y, metres, base frame.
    y: Num,
    /// Radius, metres.
    radius: Num,
    /// Height above the table, metres.
    height: Num,
}

impl ObstacleMsg {
    fn of(o: &Obstacle) -> Self {
        ObstacleMsg {
            id: o.id,
            x: Num(o.x),
            y: Num(o.y),
            radius: Num(o.radius),
            height: Num(o.height),
        }
    }

    fn obstacle(&self) -> Obstacle {
        Obstacle {
            id: self.id,
            x: self.x.0,
            y: self.y.0,
            radius: self.radius.0,
            height: self.height.0,
        }
    }
}

/// The goal of a move, as sent.
#[derive(Serialize, Deserialize, JsonSchema)]
struct GoalMsg {
    /// Joint or plane.
    #[serde(skip_deserializing)]
    space: Name,
    /// Goal space code.
    space_code: u32,
    /// Waypoints or dct.
    #[serde(skip_deserializing)]
    form: Name,
    /// Goal form code.
    form_code: u32,
    /// Waypoints, or DCT coefficients per axis.
    count: u32,
    /// DCT: waypoints the coefficients decode to.
    samples: u32,
    /// Duration, seconds.
    duration_s: Num,
    /// Waypoint or coefficient rows (plane goals use the first two values of
    /// a row): rows `0..count` (clamped to `MAX_WAYPOINTS`), and any later
    /// rows up to the last one that is not all zero, as sent, so that the
    /// goal is rebuilt exactly.
    points: Vec<[Num; NUM_JOINTS]>,
}

/// The request as the loop saw it.
#[derive(Serialize, Deserialize, JsonSchema)]
struct RequestMsg {
    /// Move, stop, estop, reset, add_obstacle, remove_obstacle.
    #[serde(skip_deserializing)]
    kind: Name,
    /// Command kind code.
    kind_code: u32,
    /// Chosen by the client.
    request_id: u64,
    /// Cycle the command was scheduled for, 0 for as soon as possible.
    at_cycle: u64,
    /// Header magic as sent.
    magic: u32,
    /// Header contract version as sent.
    version: u32,
    /// Reserved field as sent.
    reserved: u32,
    obstacle: ObstacleMsg,
    goal: GoalMsg,
}

/// The reply, with the cycle the command took effect at.
#[derive(Serialize, Deserialize, JsonSchema)]
struct ReplyMsg {
    /// Accepted or rejected.
    #[serde(skip_deserializing)]
    status: Name,
    /// Reply status code.
    status_code: u32,
    /// Reject reason name, null when accepted.
    #[serde(skip_deserializing)]
    reason: Option<Name>,
    /// Reject reason code, 0 when accepted.
    reason_code: u32,
    /// The request's id.
    request_id: u64,
    /// Goal (move) or obstacle (add_obstacle) id, 0 otherwise.
    goal_id: u64,
    /// Control cycle the command took effect or was rejected at.
    cycle: u64,
    /// Offending waypoint, coefficient or joint, null if none.
    index: Option<u32>,
}

/// A command the control loop handled, with its reply
/// (mimic_shm_types::CommandRecord).
#[derive(Serialize, Deserialize, JsonSchema)]
struct CommandMsg {
    /// Position in the order the loop handled commands, from 0.
    sequence: u64,
    reply: ReplyMsg,
    request: RequestMsg,
}

/// How many rows of `goal.points` to store: `count` (clamped), extended to the
/// last non-zero row.
fn stored_rows(goal: &MotionGoal) -> usize {
    let count = (goal.count as usize).min(MAX_WAYPOINTS);
    let last_set = goal
        .points
        .iter()
        .rposition(|row| row.iter().any(|v| v.to_bits() != 0))
        .map_or(0, |i| i + 1);
    count.max(last_set)
}

pub(crate) fn encode_command(c: &CommandRecord, out: &mut Vec<u8>) -> serde_json::Result<()> {
    let q = &c.request;
    let r = &c.reply;
    let g = &q.goal;
    let msg = CommandMsg {
        sequence: c.sequence,
        reply: ReplyMsg {
            status: named(
                ReplyStatus::from_code(r.status).map(ReplyStatus::name),
                r.status,
            ),
            status_code: r.status,
            reason: (r.reason != 0).then(|| {
                named(
                    RejectReason::from_code(r.reason).map(RejectReason::name),
                    r.reason,
                )
            }),
            reason_code: r.reason,
            request_id: r.request_id,
            goal_id: r.goal_id,
            cycle: r.cycle,
            index: optional(r.index, CommandReply::NO_INDEX),
        },
        request: RequestMsg {
            kind: named(
                CommandKind::from_code(q.kind).map(CommandKind::name),
                q.kind,
            ),
            kind_code: q.kind,
            request_id: q.request_id,
            at_cycle: q.at_cycle,
            magic: q.header.magic,
            version: q.header.version,
            reserved: q.reserved,
            obstacle: ObstacleMsg::of(&q.obstacle),
            goal: GoalMsg {
                space: named(GoalSpace::from_code(g.space).map(GoalSpace::name), g.space),
                space_code: g.space,
                form: named(GoalForm::from_code(g.form).map(GoalForm::name), g.form),
                form_code: g.form,
                count: g.count,
                samples: g.samples,
                duration_s: Num(g.duration_s),
                points: g.points[..stored_rows(g)].iter().map(nums).collect(),
            },
        },
    };
    serde_json::to_writer(out, &msg)
}

pub(crate) fn decode_command(data: &[u8]) -> serde_json::Result<CommandRecord> {
    use serde::de::Error as _;
    let m: CommandMsg = serde_json::from_slice(data)?;
    let g = &m.request.goal;
    if g.points.len() > MAX_WAYPOINTS {
        return Err(serde_json::Error::custom(format!(
            "goal.points has {} rows, at most {MAX_WAYPOINTS} fit a request",
            g.points.len()
        )));
    }
    let mut goal = MotionGoal::zeroed();
    goal.space = g.space_code;
    goal.form = g.form_code;
    goal.count = g.count;
    goal.samples = g.samples;
    goal.duration_s = g.duration_s.0;
    for (row, stored) in goal.points.iter_mut().zip(&g.points) {
        *row = floats(*stored);
    }
    let q = &m.request;
    let request = CommandRequest {
        header: Header {
            magic: q.magic,
            version: q.version,
        },
        kind: q.kind_code,
        reserved: q.reserved,
        request_id: q.request_id,
        at_cycle: q.at_cycle,
        obstacle: q.obstacle.obstacle(),
        goal,
    };
    let r = &m.reply;
    let reply = CommandReply {
        header: Header::CURRENT,
        status: r.status_code,
        reason: r.reason_code,
        request_id: r.request_id,
        goal_id: r.goal_id,
        cycle: r.cycle,
        index: r.index.unwrap_or(CommandReply::NO_INDEX),
        reserved: 0,
    };
    Ok(CommandRecord {
        header: Header::CURRENT,
        sequence: m.sequence,
        reply,
        request,
    })
}

// ---------------------------------------------------------------------------
// Scene

/// A revision of the workspace scene (mimic_shm_types::SceneSample).
#[derive(Serialize, Deserialize, JsonSchema)]
struct SceneMsg {
    /// Scene revision, from 1.
    revision: u64,
    /// Control cycle this revision took effect at.
    cycle: u64,
    /// Number of obstacles.
    count: u32,
    /// Table surface height, metres, base frame.
    table_z: Num,
    /// The workspace quadrilateral on the table, corners (x, y, metres) in
    /// order.
    workspace: [[Num; 2]; 4],
    /// Radius of the marker disc above the gripper, metres.
    marker_radius: Num,
    /// Height of the marker disc above the flange, metres.
    marker_offset: Num,
    /// Entries `0..count`, and any later ones that are not all zero.
    obstacles: Vec<ObstacleMsg>,
}

fn is_none(o: &Obstacle) -> bool {
    o.id == 0
        && [o.x, o.y, o.radius, o.height]
            .iter()
            .all(|v| v.to_bits() == 0)
}

pub(crate) fn encode_scene(s: &SceneSample, out: &mut Vec<u8>) -> serde_json::Result<()> {
    let count = (s.count as usize).min(MAX_OBSTACLES);
    let last_set = s
        .obstacles
        .iter()
        .rposition(|o| !is_none(o))
        .map_or(0, |i| i + 1);
    let msg = SceneMsg {
        revision: s.revision,
        cycle: s.cycle,
        count: s.count,
        table_z: Num(s.table_z),
        workspace: s.workspace.map(|c| nums(&c)),
        marker_radius: Num(s.marker_radius),
        marker_offset: Num(s.marker_offset),
        obstacles: s.obstacles[..count.max(last_set)]
            .iter()
            .map(ObstacleMsg::of)
            .collect(),
    };
    serde_json::to_writer(out, &msg)
}

pub(crate) fn decode_scene(data: &[u8]) -> serde_json::Result<SceneSample> {
    use serde::de::Error as _;
    let m: SceneMsg = serde_json::from_slice(data)?;
    if m.obstacles.len() > MAX_OBSTACLES {
        return Err(serde_json::Error::custom(format!(
            "{} obstacles, at most {MAX_OBSTACLES} fit a scene",
            m.obstacles.len()
        )));
    }
    let mut s = SceneSample::empty();
    s.count = m.count;
    s.revision = m.revision;
    s.cycle = m.cycle;
    s.table_z = m.table_z.0;
    s.workspace = m.workspace.map(floats);
    s.marker_radius = m.marker_radius.0;
    s.marker_offset = m.marker_offset.0;
    for (slot, o) in s.obstacles.iter_mut().zip(&m.obstacles) {
        *slot = o.obstacle();
    }
    Ok(s)
}

// ---------------------------------------------------------------------------
// Markers

/// Where the marker above the gripper was seen in one camera frame.
#[derive(Serialize, Deserialize, JsonSchema)]
struct MarkerMsg {
    /// Camera frame number since the daemon started.
    frame: u64,
    /// Control cycle the frame was taken at.
    cycle: u64,
    /// Control time, seconds.
    time_s: Num,
    /// Whether the marker was found.
    found: bool,
    /// Marker centre u (right), pixels; null when not found.
    u: Option<Num>,
    /// Marker centre v (down), pixels; null when not found.
    v: Option<Num>,
    /// Why (not) found.
    status: String,
    /// Marker pixels counted, null for a point (fast-mode) frame.
    pixels: Option<u64>,
    /// Image width, pixels.
    width: u32,
    /// Image height, pixels.
    height: u32,
    /// Scene revision the frame shows.
    scene_revision: u64,
}

pub(crate) fn encode_marker(m: &MarkerRecord, out: &mut Vec<u8>) -> serde_json::Result<()> {
    let msg = MarkerMsg {
        frame: m.frame,
        cycle: m.cycle,
        time_s: Num(m.time_s),
        found: m.found,
        u: m.u.map(Num),
        v: m.v.map(Num),
        status: m.status.clone(),
        pixels: m.pixels,
        width: m.width,
        height: m.height,
        scene_revision: m.scene_revision,
    };
    serde_json::to_writer(out, &msg)
}

pub(crate) fn decode_marker(data: &[u8]) -> serde_json::Result<MarkerRecord> {
    let m: MarkerMsg = serde_json::from_slice(data)?;
    Ok(MarkerRecord {
        frame: m.frame,
        cycle: m.cycle,
        time_s: m.time_s.0,
        found: m.found,
        u: m.u.map(|n| n.0),
        v: m.v.map(|n| n.0),
        status: m.status,
        pixels: m.pixels,
        width: m.width,
        height: m.height,
        scene_revision: m.scene_revision,
    })
}

// ---------------------------------------------------------------------------
// Camera images (foxglove.CompressedImage)

#[derive(Serialize, Deserialize)]
struct TimeMsg {
    sec: u64,
    nsec: u32,
}

#[derive(Serialize)]
struct ImageOut<'a> {
    timestamp: TimeMsg,
    frame_id: &'a str,
    data: String,
    format: &'a str,
}

#[derive(Deserialize)]
#[allow(dead_code)] // Checked for shape, not used.
struct ImageIn {
    timestamp: TimeMsg,
    frame_id: String,
    data: String,
    format: String,
}

pub(crate) fn encode_image(
    png: &[u8],
    log_time_ns: u64,
    out: &mut Vec<u8>,
) -> serde_json::Result<()> {
    let msg = ImageOut {
        timestamp: TimeMsg {
            sec: log_time_ns / 1_000_000_000,
            nsec: (log_time_ns % 1_000_000_000) as u32,
        },
        frame_id: CAMERA_FRAME_ID,
        data: base64::engine::general_purpose::STANDARD.encode(png),
        format: "png",
    };
    serde_json::to_writer(out, &msg)
}

/// Checks the shape of an image message and returns its PNG bytes.
pub(crate) fn decode_image(data: &[u8]) -> Result<Vec<u8>, String> {
    let m: ImageIn = serde_json::from_slice(data).map_err(|e| e.to_string())?;
    if m.format != "png" {
        return Err(format!("format is '{}', expected 'png'", m.format));
    }
    base64::engine::general_purpose::STANDARD
        .decode(m.data.as_bytes())
        .map_err(|e| format!("data is not base64: {e}"))
}

// ---------------------------------------------------------------------------
// JSON Schemas

/// The JSON Schema of what `T` serialises to, every subschema inline, titled
/// `title`.
fn derived<T: JsonSchema>(title: &str) -> Value {
    let mut settings = SchemaSettings::draft2020_12();
    settings.inline_subschemas = true;
    settings.contract = Contract::Serialize;
    let schema = settings.into_generator().into_root_schema_for::<T>();
    let mut value = Value::from(schema);
    if let Some(object) = value.as_object_mut() {
        object.insert("title".into(), Value::from(title));
    }
    value
}

/// The JSON Schema of the messages on `topic`; `None` for an unknown topic.
pub fn schema_json(topic: &str) -> Option<Value> {
    let spec = channel_spec(topic)?;
    let title = spec.schema_name;
    Some(match topic {
        TOPIC_STATE => derived::<StateMsg>(title),
        TOPIC_GOAL_EVENTS => derived::<EventMsg>(title),
        TOPIC_COMMANDS => derived::<CommandMsg>(title),
        TOPIC_SCENE => derived::<SceneMsg>(title),
        TOPIC_MARKERS => derived::<MarkerMsg>(title),
        TOPIC_CAMERA => json!({
            "title": "foxglove.CompressedImage",
            "description": "A compressed image",
            "$comment": "The schema of https://github.com/foxglove/schemas",
            "type": "object",
            "properties": {
                "timestamp": {
                    "type": "object",
                    "title": "time",
                    "properties": {
                        "sec": { "type": "integer", "minimum": 0 },
                        "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 },
                    },
                    "description": "Timestamp of image",
                },
                "frame_id": {
                    "type": "string",
                    "description": "Frame of reference for the image. The origin of the frame is the optical center of the camera. +x points to the right in the image, +y points down, and +z points into the plane of the image.",
                },
                "data": { "type": "string", "contentEncoding": "base64", "description": "Compressed image data" },
                "format": { "type": "string", "description": "Image format\n\nSupported values: `jpeg`, `png`, `webp`, `avif`" },
            },
        }),
        _ => return None,
    })
}

#[cfg(test)]
mod tests;
