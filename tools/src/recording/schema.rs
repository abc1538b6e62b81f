//! The JSON shape of every message of a recording, its JSON Schema, and the
//! conversions between the wire structs and JSON.
//!
//! Each message type has one serde struct used both ways: the names that are
//! there for people (`mode`, `kind`, ...) are written but not read back; the
//! codes (`mode_code`, `kind_code`, ...) are what the reader decodes.

use std::borrow::Cow;
use std::fmt;

use base64::Engine as _;
use mimic_shm_types::command::{CommandReply, ReplyStatus};
use mimic_shm_types::goal::MotionGoal;
use mimic_shm_types::scene::{MAX_OBSTACLES, Obstacle};
use mimic_shm_types::{
    AbortReason, BackendCode, CommandKind, CommandRecord, CommandRequest, FaultCode, GoalEvent,
    GoalEventKind, GoalForm, GoalSpace, Header, LimitSet, LinkSample, LinkState, MAX_WAYPOINTS,
    Mode, NUM_JOINTS, RejectReason, SceneSample, StateSample,
};
use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize, Serializer};
use serde_json::{Value, json};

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

// ---------------------------------------------------------------------------
// Floats

/// A float as a recording stores it: finite values as JSON numbers (shortest
/// round-trip form), the others as strings.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Num(pub(crate) f64);

const NAN_BITS: u64 = 0x7ff8_0000_0000_0000;

impl Serialize for Num {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let v = self.0;
        if v.is_finite() {
            s.serialize_f64(v)
        } else if v == f64::INFINITY {
            s.serialize_str("Infinity")
        } else if v == f64::NEG_INFINITY {
            s.serialize_str("-Infinity")
        } else if v.to_bits() == NAN_BITS {
            s.serialize_str("NaN")
        } else {
            s.serialize_str(&format!("NaN(0x{:016x})", v.to_bits()))
        }
    }
}

struct NumVisitor;

impl Visitor<'_> for NumVisitor {
    type Value = Num;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a number, or \"NaN\", \"Infinity\", \"-Infinity\", \"NaN(0x...)\"")
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Num, E> {
        Ok(Num(v))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Num, E> {
        Ok(Num(v as f64))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Num, E> {
        Ok(Num(v as f64))
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Num, E> {
        parse_non_finite(v)
            .map(Num)
            .ok_or_else(|| E::invalid_value(de::Unexpected::Str(v), &self))
    }
}

impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Num, D::Error> {
        d.deserialize_any(NumVisitor)
    }
}

fn parse_non_finite(text: &str) -> Option<f64> {
    match text {
        "NaN" => Some(f64::from_bits(NAN_BITS)),
        "Infinity" => Some(f64::INFINITY),
        "-Infinity" => Some(f64::NEG_INFINITY),
        _ => {
            let hex = text.strip_prefix("NaN(0x")?.strip_suffix(')')?;
            let v = f64::from_bits(u64::from_str_radix(hex, 16).ok()?);
            v.is_nan().then_some(v)
        }
    }
}

fn nums<const N: usize>(values: &[f64; N]) -> [Num; N] {
    values.map(Num)
}

fn floats<const N: usize>(values: [Num; N]) -> [f64; N] {
    values.map(|n| n.0)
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

#[derive(Serialize, Deserialize)]
struct LimitsMsg {
    pos_min: [Num; NUM_JOINTS],
    pos_max: [Num; NUM_JOINTS],
    vel: [Num; NUM_JOINTS],
    acc: [Num; NUM_JOINTS],
    jerk: [Num; NUM_JOINTS],
}

/// [`LinkSample`] as a recording stores it. Read back with defaults, so that
/// a recording of contract version 2 (without a link) still reads.
#[derive(Serialize, Deserialize)]
struct LinkMsg {
    #[serde(skip_deserializing)]
    state: Name,
    state_code: u32,
    session: u32,
    received: u64,
    lost: u64,
    late: u64,
    corrupt: u64,
    duplicated: u64,
    out_of_order: u64,
    refused: u64,
    send_errors: u64,
    arm_status: u32,
    arm_fault: u32,
    arm_missed_replies: u32,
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

#[derive(Serialize, Deserialize)]
struct StateMsg {
    cycle: u64,
    time_s: Num,
    period_s: Num,
    #[serde(skip_deserializing)]
    mode: Name,
    mode_code: u32,
    #[serde(skip_deserializing)]
    fault: Name,
    fault_code: u32,
    fault_joint: Option<u32>,
    goal_id: u64,
    joints: [Num; NUM_JOINTS],
    joint_vel: [Num; NUM_JOINTS],
    setpoint: [Num; NUM_JOINTS],
    setpoint_vel: [Num; NUM_JOINTS],
    setpoint_acc: [Num; NUM_JOINTS],
    ee: [Num; 3],
    deadline_misses: u64,
    compute_ns: u64,
    #[serde(skip_deserializing)]
    backend: Name,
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

#[derive(Serialize, Deserialize)]
struct EventMsg {
    cycle: u64,
    time_s: Num,
    #[serde(skip_deserializing)]
    kind: Name,
    kind_code: u32,
    #[serde(skip_deserializing)]
    reason: Name,
    reason_code: u32,
    goal_id: u64,
    request_id: u64,
    joints: [Num; NUM_JOINTS],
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

#[derive(Serialize, Deserialize)]
struct ObstacleMsg {
    id: u64,
    x: Num,
    y: Num,
    radius: Num,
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

#[derive(Serialize, Deserialize)]
struct GoalMsg {
    #[serde(skip_deserializing)]
    space: Name,
    space_code: u32,
    #[serde(skip_deserializing)]
    form: Name,
    form_code: u32,
    count: u32,
    samples: u32,
    duration_s: Num,
    /// Rows `0..count` (clamped to `MAX_WAYPOINTS`), and any later rows up to
    /// the last one that is not all zero, so that the goal is rebuilt exactly.
    points: Vec<[Num; NUM_JOINTS]>,
}

#[derive(Serialize, Deserialize)]
struct RequestMsg {
    #[serde(skip_deserializing)]
    kind: Name,
    kind_code: u32,
    request_id: u64,
    at_cycle: u64,
    magic: u32,
    version: u32,
    reserved: u32,
    obstacle: ObstacleMsg,
    goal: GoalMsg,
}

#[derive(Serialize, Deserialize)]
struct ReplyMsg {
    #[serde(skip_deserializing)]
    status: Name,
    status_code: u32,
    #[serde(skip_deserializing)]
    reason: Option<Name>,
    reason_code: u32,
    request_id: u64,
    goal_id: u64,
    cycle: u64,
    index: Option<u32>,
}

#[derive(Serialize, Deserialize)]
struct CommandMsg {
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

#[derive(Serialize, Deserialize)]
struct SceneMsg {
    revision: u64,
    cycle: u64,
    count: u32,
    table_z: Num,
    workspace: [[Num; 2]; 4],
    marker_radius: Num,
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

#[derive(Serialize, Deserialize)]
struct MarkerMsg {
    frame: u64,
    cycle: u64,
    time_s: Num,
    found: bool,
    u: Option<Num>,
    v: Option<Num>,
    status: String,
    pixels: Option<u64>,
    width: u32,
    height: u32,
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

fn num(description: &str) -> Value {
    json!({
        "type": ["number", "string"],
        "description": format!("{description} (NaN and infinities as the strings \"NaN\", \"Infinity\", \"-Infinity\")"),
    })
}

fn vector(n: usize, description: &str) -> Value {
    json!({
        "type": "array",
        "minItems": n,
        "maxItems": n,
        "items": { "type": ["number", "string"] },
        "description": description,
    })
}

fn joints(description: &str) -> Value {
    vector(NUM_JOINTS, &format!("{description}, joints J1..J6"))
}

fn integer(description: &str) -> Value {
    json!({ "type": "integer", "minimum": 0, "description": description })
}

fn optional_integer(description: &str) -> Value {
    json!({ "type": ["integer", "null"], "minimum": 0, "description": description })
}

fn text(description: &str) -> Value {
    json!({ "type": "string", "description": description })
}

fn object(title: &str, description: &str, properties: Value) -> Value {
    let required: Vec<String> = properties
        .as_object()
        .map(|p| p.keys().cloned().collect())
        .unwrap_or_default();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "description": description,
        "type": "object",
        "properties": properties,
        "required": required,
    })
}

fn obstacle_schema() -> Value {
    json!({
        "type": "object",
        "properties": {
            "id": integer("obstacle id (0: none)"),
            "x": num("centre x, metres, base frame"),
            "y": num("centre y, metres, base frame"),
            "radius": num("radius, metres"),
            "height": num("height above the table, metres"),
        },
        "required": ["id", "x", "y", "radius", "height"],
    })
}

/// The JSON Schema of the messages on `topic`; `None` for an unknown topic.
pub fn schema_json(topic: &str) -> Option<Value> {
    let spec = channel_spec(topic)?;
    let title = spec.schema_name;
    Some(match topic {
        TOPIC_STATE => object(
            title,
            "One control cycle of mimicd (mimic_shm_types::StateSample)",
            json!({
                "cycle": integer("control cycle since the daemon started"),
                "time_s": num("control time, seconds (cycle * period_s)"),
                "period_s": num("control period, seconds"),
                "mode": text("mode name: idle, moving, stopping, estopped, faulted"),
                "mode_code": integer("mode code (what is read back)"),
                "fault": text("fault name, 'none' when there is no fault"),
                "fault_code": integer("fault code"),
                "fault_joint": optional_integer("0-based joint the fault refers to, null if none"),
                "goal_id": integer("goal being or last executed, 0 if none yet"),
                "joints": joints("measured joint positions, rad"),
                "joint_vel": joints("measured joint velocities, rad/s"),
                "setpoint": joints("commanded joint positions, rad"),
                "setpoint_vel": joints("commanded joint velocities, rad/s"),
                "setpoint_acc": joints("commanded joint accelerations, rad/s^2"),
                "ee": vector(3, "end-effector (flange) position x, y, z, metres, base frame"),
                "deadline_misses": integer("deadlines missed since start"),
                "compute_ns": integer("time the previous cycle's work took, nanoseconds"),
                "backend": text("backend name"),
                "backend_code": integer("backend code"),
                "link": {
                    "type": "object",
                    "description": "the backend's link to the arm (mimic_shm_types::LinkSample); state 'none' and all zero for the sim",
                    "properties": {
                        "state": text("link state name: none (no link, the sim), up, down"),
                        "state_code": integer("link state code (what is read back)"),
                        "session": integer("session id in use, 0 before the first handshake"),
                        "received": integer("states accepted from the arm since the daemon started"),
                        "lost": integer("states lost: gaps between accepted sequences"),
                        "late": integer("control cycles without a fresh state"),
                        "corrupt": integer("datagrams the decoder refused"),
                        "duplicated": integer("duplicates of the last accepted state"),
                        "out_of_order": integer("states older than the last accepted one"),
                        "refused": integer("well-formed packets refused: other address, session or kind"),
                        "send_errors": integer("setpoints the socket failed to send"),
                        "arm_status": integer("the arm's STATUS_* bits: 1 enabled, 2 protective_stop, 4 watchdog, 8 setpoint_rejected, 16 estop"),
                        "arm_fault": integer("the arm's fault code (0 none, 1 watchdog, 2 setpoint_jump, 3 joint_limit, 4 following_error, 5 not_in_session)"),
                        "arm_missed_replies": integer("states in a row the arm saw unanswered"),
                        "echo_lag": integer("round trip in arm periods (sequence - last_echo)"),
                    },
                    "required": ["state", "state_code", "session", "received", "lost", "late", "corrupt", "duplicated", "out_of_order", "refused", "send_errors", "arm_status", "arm_fault", "arm_missed_replies", "echo_lag"],
                },
                "limits": {
                    "type": "object",
                    "description": "configured joint limits",
                    "properties": {
                        "pos_min": joints("lower position bound, rad"),
                        "pos_max": joints("upper position bound, rad"),
                        "vel": joints("velocity bound, rad/s"),
                        "acc": joints("acceleration bound, rad/s^2"),
                        "jerk": joints("jerk bound, rad/s^3"),
                    },
                    "required": ["pos_min", "pos_max", "vel", "acc", "jerk"],
                },
            }),
        ),
        TOPIC_GOAL_EVENTS => object(
            title,
            "A goal started, finished or was aborted (mimic_shm_types::GoalEvent)",
            json!({
                "cycle": integer("control cycle of the event"),
                "time_s": num("control time, seconds"),
                "kind": text("started, finished, aborted"),
                "kind_code": integer("event kind code"),
                "reason": text("abort reason name, 'none' unless aborted"),
                "reason_code": integer("abort reason code"),
                "goal_id": integer("the goal"),
                "request_id": integer("the request that started the goal"),
                "joints": joints("measured joint positions at the event, rad"),
                "ee": vector(3, "end-effector position at the event, metres"),
            }),
        ),
        TOPIC_COMMANDS => object(
            title,
            "A command the control loop handled, with its reply (mimic_shm_types::CommandRecord)",
            json!({
                "sequence": integer("position in the order the loop handled commands, from 0"),
                "reply": {
                    "type": "object",
                    "properties": {
                        "status": text("accepted or rejected"),
                        "status_code": integer("reply status code"),
                        "reason": { "type": ["string", "null"], "description": "reject reason name, null when accepted" },
                        "reason_code": integer("reject reason code, 0 when accepted"),
                        "request_id": integer("the request's id"),
                        "goal_id": integer("goal (move) or obstacle (add_obstacle) id, 0 otherwise"),
                        "cycle": integer("control cycle the command took effect or was rejected at"),
                        "index": optional_integer("offending waypoint, coefficient or joint, null if none"),
                    },
                    "required": ["status_code", "reason_code", "request_id", "goal_id", "cycle", "index"],
                },
                "request": {
                    "type": "object",
                    "properties": {
                        "kind": text("move, stop, estop, reset, add_obstacle, remove_obstacle"),
                        "kind_code": integer("command kind code"),
                        "request_id": integer("chosen by the client"),
                        "at_cycle": integer("cycle the command was scheduled for, 0 for as soon as possible"),
                        "magic": integer("header magic as sent"),
                        "version": integer("header contract version as sent"),
                        "reserved": integer("reserved field as sent"),
                        "obstacle": obstacle_schema(),
                        "goal": {
                            "type": "object",
                            "properties": {
                                "space": text("joint or plane"),
                                "space_code": integer("goal space code"),
                                "form": text("waypoints or dct"),
                                "form_code": integer("goal form code"),
                                "count": integer("waypoints, or DCT coefficients per axis"),
                                "samples": integer("DCT: waypoints the coefficients decode to"),
                                "duration_s": num("duration, seconds"),
                                "points": {
                                    "type": "array",
                                    "items": joints("waypoint or coefficient row (plane goals use the first two)"),
                                    "description": "rows 0..count (and any later non-zero rows, as sent)",
                                },
                            },
                            "required": ["space_code", "form_code", "count", "samples", "duration_s", "points"],
                        },
                    },
                    "required": ["kind_code", "request_id", "at_cycle", "magic", "version", "reserved", "obstacle", "goal"],
                },
            }),
        ),
        TOPIC_SCENE => object(
            title,
            "A revision of the workspace scene (mimic_shm_types::SceneSample)",
            json!({
                "revision": integer("scene revision, from 1"),
                "cycle": integer("control cycle this revision took effect at"),
                "count": integer("number of obstacles"),
                "table_z": num("table surface height, metres, base frame"),
                "workspace": {
                    "type": "array",
                    "minItems": 4,
                    "maxItems": 4,
                    "items": vector(2, "corner x, y, metres"),
                    "description": "the workspace quadrilateral on the table, corners in order",
                },
                "marker_radius": num("radius of the marker disc above the gripper, metres"),
                "marker_offset": num("height of the marker disc above the flange, metres"),
                "obstacles": { "type": "array", "items": obstacle_schema() },
            }),
        ),
        TOPIC_MARKERS => object(
            title,
            "Where the marker above the gripper was seen in one camera frame",
            json!({
                "frame": integer("camera frame number since the daemon started"),
                "cycle": integer("control cycle the frame was taken at"),
                "time_s": num("control time, seconds"),
                "found": { "type": "boolean", "description": "whether the marker was found" },
                "u": { "type": ["number", "null"], "description": "marker centre u (right), pixels; null when not found" },
                "v": { "type": ["number", "null"], "description": "marker centre v (down), pixels; null when not found" },
                "status": text("why (not) found"),
                "pixels": optional_integer("marker pixels counted, null for a point (fast-mode) frame"),
                "width": integer("image width, pixels"),
                "height": integer("image height, pixels"),
                "scene_revision": integer("scene revision the frame shows"),
            }),
        ),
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
mod tests {
    use super::*;

    fn round_trip_num(v: f64) -> f64 {
        let text = serde_json::to_string(&Num(v)).unwrap();
        serde_json::from_str::<Num>(&text).unwrap().0
    }

    #[test]
    fn floats_survive_bit_exactly() {
        let cases = [
            0.0,
            -0.0,
            0.1 + 0.2,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            f64::MIN_POSITIVE / 3.0, // subnormal
            f64::from_bits(1),       // smallest subnormal
            -f64::from_bits(0x000f_ffff_ffff_ffff),
            f64::MAX,
            f64::MIN,
            f64::EPSILON,
            1e300,
            123_456_789.123_456_78,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
            f64::from_bits(0x7ff0_0000_0000_0001), // signalling NaN
        ];
        for v in cases {
            assert_eq!(round_trip_num(v).to_bits(), v.to_bits(), "{v:e}");
        }
    }

    #[test]
    fn non_finite_floats_are_strings() {
        assert_eq!(serde_json::to_string(&Num(f64::NAN)).unwrap(), "\"NaN\"");
        assert_eq!(
            serde_json::to_string(&Num(f64::NEG_INFINITY)).unwrap(),
            "\"-Infinity\""
        );
        assert!(serde_json::from_str::<Num>("\"nan\"").is_err());
        assert!(serde_json::from_str::<Num>("\"NaN(0x0000000000000001)\"").is_err());
        assert_eq!(serde_json::from_str::<Num>("3").unwrap().0, 3.0);
    }

    #[test]
    fn every_channel_has_a_schema() {
        for c in CHANNELS {
            let s = schema_json(c.topic).unwrap();
            assert_eq!(s["title"], c.schema_name);
            assert_eq!(s["type"], "object");
        }
        assert!(schema_json("/other").is_none());
    }

    #[test]
    fn names_are_written_for_people() {
        let mut s = StateSample::zeroed();
        s.mode = Mode::Moving.code();
        s.backend = 77;
        let mut out = Vec::new();
        encode_state(&s, &mut out).unwrap();
        let v: Value = serde_json::from_slice(&out).unwrap();
        assert_eq!(v["mode"], "moving");
        assert_eq!(v["mode_code"], 1);
        assert_eq!(v["fault"], "none");
        assert_eq!(v["backend"], "unknown(77)");
        assert_eq!(v["fault_joint"], Value::Null);
    }

    #[test]
    fn a_link_round_trips_and_its_state_is_named() {
        use mimic_shm_types::udp::{ArmFault, STATUS_ENABLED, STATUS_PROTECTIVE_STOP};
        let mut s = StateSample::zeroed();
        s.backend = BackendCode::Udp.code();
        s.cycle = 1234;
        s.link = LinkSample {
            received: u64::MAX,
            lost: 2,
            late: 3,
            corrupt: 4,
            duplicated: 5,
            out_of_order: 6,
            refused: 7,
            send_errors: 8,
            state: LinkState::Down.code(),
            session: u32::MAX,
            arm_status: STATUS_ENABLED | STATUS_PROTECTIVE_STOP,
            arm_fault: ArmFault::Watchdog.code(),
            arm_missed_replies: 11,
            echo_lag: 12,
        };
        let mut out = Vec::new();
        encode_state(&s, &mut out).unwrap();
        let v: Value = serde_json::from_slice(&out).unwrap();
        assert_eq!(v["link"]["state"], "down");
        assert_eq!(v["link"]["state_code"], 2);
        assert_eq!(v["link"]["received"], u64::MAX);
        assert_eq!(decode_state(&out).unwrap(), s);
        // Every key the schema requires is written.
        let schema = schema_json(TOPIC_STATE).unwrap();
        for key in schema["properties"]["link"]["required"].as_array().unwrap() {
            let key = key.as_str().unwrap();
            assert!(v["link"].get(key).is_some(), "missing link.{key}");
        }
        for key in schema["required"].as_array().unwrap() {
            let key = key.as_str().unwrap();
            assert!(v.get(key).is_some(), "missing {key}");
        }
    }

    #[test]
    fn a_state_without_a_link_reads_as_no_link() {
        let mut out = Vec::new();
        encode_state(&StateSample::zeroed(), &mut out).unwrap();
        let mut v: Value = serde_json::from_slice(&out).unwrap();
        assert_eq!(v["link"]["state"], "none");
        // A recording of contract version 2 has no link object.
        v.as_object_mut().unwrap().remove("link");
        let old = serde_json::to_vec(&v).unwrap();
        assert_eq!(decode_state(&old).unwrap().link, LinkSample::NONE);
    }

    #[test]
    fn only_stored_goal_rows_are_written() {
        let req = CommandRequest::plane_move(1, 2.0, &[[0.6, 0.1], [0.7, 0.0]]).unwrap();
        assert_eq!(stored_rows(&req.goal), 2);
        let mut odd = req;
        odd.goal.points[9][3] = 1.0; // a peer's stray value beyond count
        assert_eq!(stored_rows(&odd.goal), 10);
        odd.goal.count = 1000;
        assert_eq!(stored_rows(&odd.goal), MAX_WAYPOINTS);
    }
}
