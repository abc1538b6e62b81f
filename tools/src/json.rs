//! The JSON shapes of `mimic`'s output, built from the wire types.
//!
//! Names are the stable wire names (`Mode::name`, `FaultCode::name`,
//! `RejectReason::name`, `AbortReason::name`); angles are radians, lengths
//! metres, times seconds; joint indices are 0-based, as on the wire.

use mimic_shm_types::{FaultCode, GoalEvent, Joints, StateSample};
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
        ] {
            assert!(v.get(key).is_some(), "missing {key}");
        }
        assert_eq!(v["mode"], "faulted");
        assert_eq!(v["fault"], "following_error");
        assert_eq!(v["fault_joint"], 2);
        assert_eq!(v["limits"]["jerk"].as_array().unwrap().len(), 6);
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
