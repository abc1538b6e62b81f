//! `mimic status`: one look at the daemon's newest state sample.

use mimic_shm_types::StateSample;

use crate::cli::StatusArgs;
use crate::json;
use crate::link::{self, degrees, point};
use crate::output::{Exit, Out};

/// Runs `status`.
pub fn run(prefix: &str, args: &StatusArgs) -> anyhow::Result<Exit> {
    let mut client = link::connect(prefix)?;
    let s = link::latest(&mut client)?;
    let mut out = Out::new();
    if args.json {
        out.json_pretty(&json::status(prefix, &s))?;
    } else {
        for line in text(prefix, &s) {
            out.line(&line)?;
        }
    }
    out.flush()?;
    Ok(Exit::Success)
}

/// The readable report, one string per line.
pub fn text(prefix: &str, s: &StateSample) -> Vec<String> {
    let l = &s.limits;
    let fault = match (json::fault_name(s), json::fault_joint(s)) {
        (None, _) => "none".to_owned(),
        (Some(f), Some(j)) => format!("{f} (joint J{})", j + 1),
        (Some(f), None) => f,
    };
    let goal = match s.goal_id {
        0 => "none yet".to_owned(),
        id => id.to_string(),
    };
    let deg_s = |v: &[f64; 6]| {
        let d: [f64; 6] = v.map(f64::to_degrees);
        d.iter()
            .map(|x| format!("{x:8.0}"))
            .collect::<Vec<_>>()
            .join("")
    };
    vec![
        format!(
            "mimicd on prefix '{prefix}': {} (backend {})",
            json::mode_name(s),
            json::backend_name(s)
        ),
        format!(
            "  cycle            {} (t = {:.3} s, period {:.3} ms)",
            s.cycle,
            s.time_s,
            s.period_s * 1e3
        ),
        format!("  end effector     {} m", point(&s.ee)),
        "  joints (deg)           J1      J2      J3      J4      J5      J6".to_owned(),
        format!("    measured       {}", degrees(&s.joints)),
        format!("    setpoint       {}", degrees(&s.setpoint)),
        format!("  goal             {goal}"),
        format!("  fault            {fault}"),
        format!(
            "  timing           {} deadline misses, last cycle computed in {:.1} us",
            s.deadline_misses,
            s.compute_ns as f64 / 1e3
        ),
        "  limits (deg)".to_owned(),
        format!("    position min   {}", degrees(&l.pos_min)),
        format!("    position max   {}", degrees(&l.pos_max)),
        format!("    vel (deg/s)    {}", deg_s(&l.vel)),
        format!("    acc (deg/s^2)  {}", deg_s(&l.acc)),
        format!("    jerk (deg/s^3) {}", deg_s(&l.jerk)),
    ]
}
