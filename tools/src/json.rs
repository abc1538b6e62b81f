//! The JSON shapes of `mimic`'s output, built from the wire types.
//!
//! Names are the stable wire names (`Mode::name`, `FaultCode::name`,
//! `RejectReason::name`, `AbortReason::name`); angles are radians, lengths
//! metres, times seconds; joint indices are 0-based, as on the wire.

use mimic_shm_types::{FaultCode, GoalEvent, Joints, LinkState, SceneSample, StateSample};
use mimic_tools::recording::{MarkerRecord, RecorderCounters, Recording, WriteSummary};
use serde_json::{Value, json};

/// The backend's wire name, or `unknown(<code>)`.
pub fn backend_name(s: &StateSample) -> String {
    match s.backend() {
        Some(b) => b.name().to_owned(),
        None => format!("unknown({})", s.backend),
    }
}

/// The mode's wire name, or `unknown(<code>)`.
pub fn mode_name(s: &StateSample) -> String {
    match s.mode() {
        Some(m) => m.name().to_owned(),
        None => format!("unknown({})", s.mode),
    }
}

/// The fault's wire name, `None` when there is no fault.
pub fn fault_name(s: &StateSample) -> Option<String> {
    match s.fault() {
        Some(FaultCode::None) => None,
        Some(f) => Some(f.name().to_owned()),
        None => Some(format!("unknown({})", s.fault)),
    }
}

/// The fault joint (0-based), `None` when there is none.
pub fn fault_joint(s: &StateSample) -> Option<u32> {
    (s.fault_joint != u32::MAX).then_some(s.fault_joint)
}

/// `part` as a percentage of the cycles run so far (`cycle + 1`).
pub fn percent_of_cycles(part: u64, s: &StateSample) -> f64 {
    100.0 * part as f64 / s.cycle.saturating_add(1) as f64
}

/// The link state's wire name, or `unknown(<code>)`.
pub fn link_state_name(s: &StateSample) -> String {
    match s.link.state() {
        Some(l) => l.name().to_owned(),
        None => format!("unknown({})", s.link.state),
    }
}

/// The names of the arm's status bits, unknown bits as `unknown(0x..)`.
pub fn arm_status_names(s: &StateSample) -> Vec<String> {
    let mut names: Vec<String> = s.link.arm_status_names().map(str::to_owned).collect();
    let unknown = s.link.unknown_arm_status();
    if unknown != 0 {
        names.push(format!("unknown(0x{unknown:x})"));
    }
    names
}

/// The arm's fault name, `None` when there is none.
pub fn arm_fault_name(s: &StateSample) -> Option<String> {
    match s.link.arm_fault() {
        Some(mimic_shm_types::udp::ArmFault::None) => None,
        Some(f) => Some(f.name().to_owned()),
        None => Some(format!("unknown({})", s.link.arm_fault)),
    }
}

/// The `link` object of `status --json`; `null` for a backend without a
/// link (the sim).
pub fn link(s: &StateSample) -> Value {
    let l = &s.link;
    if l.state() == Some(LinkState::None) {
        return Value::Null;
    }
    json!({
        "state": link_state_name(s),
        "session": l.session,
        "received": l.received,
        "lost": l.lost,
        "lost_pct": percent_of_cycles(l.lost, s),
        "late": l.late,
        "late_pct": percent_of_cycles(l.late, s),
        "rejected": l.rejected(),
        "corrupt": l.corrupt,
        "duplicated": l.duplicated,
        "out_of_order": l.out_of_order,
        "refused": l.refused,
        "send_errors": l.send_errors,
        "echo_lag": l.echo_lag,
        "arm_status": arm_status_names(s),
        "arm_status_bits": l.arm_status,
        "arm_fault": arm_fault_name(s),
        "arm_missed_replies": l.arm_missed_replies,
    })
}

/// `goal_id`, `None` for 0 (no goal yet).
fn goal_id(id: u64) -> Option<u64> {
    (id != 0).then_some(id)
}

/// The full `status --json` object.
pub fn status(prefix: &str, s: &StateSample) -> Value {
    let l = &s.limits;
    json!({
        "prefix": prefix,
        "backend": backend_name(s),
        "mode": mode_name(s),
        "cycle": s.cycle,
        "time_s": s.time_s,
        "period_s": s.period_s,
        "goal_id": goal_id(s.goal_id),
        "joints": s.joints,
        "joint_vel": s.joint_vel,
        "setpoint": s.setpoint,
        "setpoint_vel": s.setpoint_vel,
        "ee": s.ee,
        "fault": fault_name(s),
        "fault_joint": fault_joint(s),
        "deadline_misses": s.deadline_misses,
        "compute_ns": s.compute_ns,
        "link": link(s),
        "limits": {
            "pos_min": l.pos_min,
            "pos_max": l.pos_max,
            "vel": l.vel,
            "acc": l.acc,
            "jerk": l.jerk,
        },
    })
}

/// One `watch --json` line.
pub fn watch_sample(s: &StateSample) -> Value {
    json!({
        "cycle": s.cycle,
        "time_s": s.time_s,
        "mode": mode_name(s),
        "goal_id": goal_id(s.goal_id),
        "joints": s.joints,
        "setpoint": s.setpoint,
        "ee": s.ee,
        "fault": fault_name(s),
        "link": watch_link(s),
    })
}

/// The `link` of a `watch --json` line: state and counters, `null` for a
/// backend without a link (the sim).
fn watch_link(s: &StateSample) -> Value {
    let l = &s.link;
    if l.state() == Some(LinkState::None) {
        return Value::Null;
    }
    json!({
        "state": link_state_name(s),
        "received": l.received,
        "lost": l.lost,
        "late": l.late,
        "rejected": l.rejected(),
        "arm_status": arm_status_names(s),
        "arm_fault": arm_fault_name(s),
    })
}

/// One `watch --json` gap line.
pub fn watch_gap(after_cycle: u64, missed: u64) -> Value {
    json!({ "gap": { "after_cycle": after_cycle, "missed": missed } })
}

/// Where the arm was when a command's outcome was known.
#[derive(Debug, Clone, Copy)]
pub struct ArmAt {
    /// End effector, metres.
    pub ee: [f64; 3],
    /// Measured joints, rad.
    pub joints: Joints,
    /// Control cycle.
    pub cycle: u64,
}

impl ArmAt {
    /// From a goal event.
    pub fn from_event(e: &GoalEvent) -> Self {
        ArmAt {
            ee: e.ee,
            joints: e.joints,
            cycle: e.cycle,
        }
    }

    /// From a state sample, at `cycle`.
    pub fn from_state(s: &StateSample, cycle: u64) -> Self {
        ArmAt {
            ee: s.ee,
            joints: s.joints,
            cycle,
        }
    }
}

/// The reason fields of an outcome: name, sentence, index.
#[derive(Debug, Clone, Default)]
pub struct Reason {
    /// Wire name (`unreachable`, `stopped`, ...).
    pub name: Option<&'static str>,
    /// A sentence for a person.
    pub text: Option<String>,
    /// Offending waypoint, coefficient or joint.
    pub index: Option<u32>,
}

/// The `move --json` object.
pub fn move_outcome(goal_id: Option<u64>, result: &str, reason: &Reason, at: &ArmAt) -> Value {
    json!({
        "goal_id": goal_id,
        "result": result,
        "reason": reason.name,
        "reason_text": reason.text,
        "index": reason.index,
        "final_ee": at.ee,
        "final_joints": at.joints,
        "cycle": at.cycle,
    })
}

/// The `stop|estop|reset --json` object.
pub fn command_outcome(command: &str, result: &str, reason: &Reason, cycle: u64) -> Value {
    json!({
        "command": command,
        "result": result,
        "reason": reason.name,
        "reason_text": reason.text,
        "index": reason.index,
        "cycle": cycle,
    })
}

/// The `record --json` summary.
pub fn record_summary(path: &str, s: &WriteSummary, c: &RecorderCounters) -> Value {
    let cycles = match (s.first_cycle, s.last_cycle) {
        (Some(a), Some(b)) => b.saturating_sub(a) + 1,
        _ => 0,
    };
    json!({
        "path": path,
        "cycles": cycles,
        "first_cycle": s.first_cycle,
        "last_cycle": s.last_cycle,
        "states": s.states,
        "commands": s.commands,
        "events": s.events,
        "scenes": s.scenes,
        "markers": s.markers,
        "images": s.images,
        "lost_states": c.lost_states,
        "lost_frames": c.lost_frames,
        "dropped": c.dropped,
        "dropped_images": c.dropped_images,
        "ended_by": c.ended_by.name(),
    })
}

/// One `track --json` line: exactly frame, cycle, time_s, found, u, v,
/// status, pixels (u, v null when not found; pixels null for point frames).
pub fn track_line(m: &MarkerRecord) -> Value {
    json!({
        "frame": m.frame,
        "cycle": m.cycle,
        "time_s": m.time_s,
        "found": m.found,
        "u": m.u,
        "v": m.v,
        "status": m.status,
        "pixels": m.pixels,
    })
}

/// The `scene list --json` object.
pub fn scene(s: &SceneSample) -> Value {
    let obstacles: Vec<Value> = s
        .obstacles()
        .iter()
        .map(|o| json!({ "id": o.id, "x": o.x, "y": o.y, "radius": o.radius, "height": o.height }))
        .collect();
    json!({
        "revision": s.revision,
        "cycle": s.cycle,
        "table_z": s.table_z,
        "workspace": s.workspace,
        "marker_radius": s.marker_radius,
        "marker_offset": s.marker_offset,
        "obstacles": obstacles,
    })
}

/// The `scene add-obstacle|remove-obstacle --json` object.
pub fn scene_outcome(
    command: &str,
    result: &str,
    reason: &Reason,
    cycle: u64,
    id: Option<u64>,
) -> Value {
    let mut v = command_outcome(command, result, reason, cycle);
    v["id"] = json!(id);
    v
}

/// What a recording holds, for `replay --json`.
pub fn recording_counts(path: &str, r: &Recording) -> Value {
    let counters = r.counters.as_ref();
    json!({
        "path": path,
        "prefix": r.info.prefix,
        "period_s": r.info.period_s,
        "contract_version": r.info.contract_version,
        "finalised": counters.is_some(),
        "states": r.states.len(),
        "commands": r.commands.len(),
        "events": r.events.len(),
        "scenes": r.scenes.len(),
        "markers": r.markers.len(),
        "images": r.images,
        "first_cycle": r.states.first().map(|s| s.cycle),
        "last_cycle": r.states.last().map(|s| s.cycle),
        "lost_states": counters.map(|c| c.lost_states),
        "lost_frames": counters.map(|c| c.lost_frames),
        "ended_by": counters.map(|c| c.ended_by.name()),
    })
}

/// The first difference of a replay, for `replay --json`.
#[derive(Debug, Clone, Copy)]
pub struct Divergence {
    /// The cycle.
    pub cycle: u64,
    /// Joint (setpoint) or command sequence (reply).
    pub joint: usize,
    /// `setpoint`, `mode` or `reply`.
    pub what: &'static str,
    /// Recorded value.
    pub recorded: f64,
    /// Replayed value.
    pub replayed: f64,
}

/// The replay part of `replay --json`.
pub fn replay_result(
    start_cycle: u64,
    cycles_compared: u64,
    commands_replayed: u64,
    commands_skipped: u64,
    divergence: Option<&Divergence>,
) -> Value {
    let divergence = divergence.map(|d| {
        json!({
            "cycle": d.cycle,
            "joint": d.joint,
            "what": d.what,
            "recorded": d.recorded,
            "replayed": d.replayed,
            "recorded_bits": format!("0x{:016x}", d.recorded.to_bits()),
            "replayed_bits": format!("0x{:016x}", d.replayed.to_bits()),
        })
    });
    json!({
        "verified": true,
        "identical": divergence.is_none(),
        "start_cycle": start_cycle,
        "cycles_compared": cycles_compared,
        "commands_replayed": commands_replayed,
        "commands_skipped": commands_skipped,
        "divergence": divergence,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use mimic_shm_types::Mode;

    #[test]
    fn status_has_every_contract_key() {
        let mut s = StateSample::zeroed();
        s.mode = Mode::Faulted.code();
        s.fault = FaultCode::FollowingError.code();
        s.fault_joint = 2;
        let v = status("p", &s);
        for key in [
            "mode",
            "cycle",
            "time_s",
            "joints",
            "ee",
            "goal_id",
            "fault",
            "fault_joint",
            "limits",
            "setpoint",
            "deadline_misses",
            "period_s",
            "compute_ns",
            "backend",
            "link",
        ] {
            assert!(v.get(key).is_some(), "missing {key}");
        }
        assert_eq!(v["link"], Value::Null, "the sim has no link");
        assert_eq!(v["mode"], "faulted");
        assert_eq!(v["fault"], "following_error");
        assert_eq!(v["fault_joint"], 2);
        assert_eq!(v["limits"]["jerk"].as_array().unwrap().len(), 6);
    }

    #[test]
    fn a_udp_link_shows_its_counters_and_the_arms_status_by_name() {
        use mimic_shm_types::udp::{ArmFault, STATUS_ENABLED, STATUS_PROTECTIVE_STOP};
        use mimic_shm_types::{BackendCode, LinkSample};
        let mut s = StateSample::zeroed();
        s.backend = BackendCode::Udp.code();
        s.cycle = 999;
        s.link = LinkSample {
            received: 990,
            lost: 10,
            late: 5,
            corrupt: 1,
            duplicated: 2,
            out_of_order: 3,
            refused: 4,
            state: LinkState::Down.code(),
            session: 77,
            arm_status: STATUS_ENABLED | STATUS_PROTECTIVE_STOP | 0x40,
            arm_fault: ArmFault::Watchdog.code(),
            ..LinkSample::NONE
        };
        let v = status("p", &s);
        let l = &v["link"];
        assert_eq!(l["state"], "down");
        assert_eq!(l["received"], 990);
        assert_eq!(l["lost"], 10);
        assert_eq!(l["late"], 5);
        assert_eq!(l["rejected"], 10);
        assert_eq!(l["refused"], 4);
        assert!((l["lost_pct"].as_f64().unwrap() - 1.0).abs() < 1e-12);
        assert!((l["late_pct"].as_f64().unwrap() - 0.5).abs() < 1e-12);
        assert_eq!(
            l["arm_status"],
            json!(["enabled", "protective_stop", "unknown(0x40)"])
        );
        assert_eq!(l["arm_fault"], "watchdog");
        assert_eq!(l["session"], 77);
    }

    #[test]
    fn track_lines_have_exactly_the_contract_keys() {
        let m = MarkerRecord {
            frame: 1,
            cycle: 40,
            time_s: 0.04,
            found: false,
            u: None,
            v: None,
            status: "occluded".into(),
            pixels: None,
            width: 800,
            height: 600,
            scene_revision: 1,
        };
        let v = track_line(&m);
        let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "cycle", "found", "frame", "pixels", "status", "time_s", "u", "v"
            ]
        );
        assert_eq!(v["u"], Value::Null);
        assert_eq!(v["found"], false);
    }

    #[test]
    fn unknown_codes_are_named_not_hidden() {
        let mut s = StateSample::zeroed();
        s.mode = 99;
        assert_eq!(mode_name(&s), "unknown(99)");
        assert_eq!(fault_name(&s), None);
        assert_eq!(fault_joint(&s), None);
    }
}
