//! `mimic status`: one look at the daemon's newest state sample.

use mimic_shm_types::{LinkState, StateSample};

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
    let mut lines = vec![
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
    ];
    lines.extend(link_text(s));
    lines.extend([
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
    ]);
    lines
}

/// The link lines of the report: one line for a backend without a link,
/// the counters and the arm's status for one with a link.
pub fn link_text(s: &StateSample) -> Vec<String> {
    let l = &s.link;
    if l.state() == Some(LinkState::None) {
        return vec![format!(
            "  link             none ({} backend)",
            json::backend_name(s)
        )];
    }
    let status = match json::arm_status_names(s) {
        names if names.is_empty() => "no status bits".to_owned(),
        names => names.join(", "),
    };
    let arm_fault = json::arm_fault_name(s).unwrap_or_else(|| "none".to_owned());
    vec![
        format!(
            "  link             {} (session {})",
            json::link_state_name(s),
            l.session
        ),
        format!("    received       {} states", l.received),
        format!(
            "    lost           {} ({:.2} % of cycles)",
            l.lost,
            json::percent_of_cycles(l.lost, s)
        ),
        format!(
            "    late           {} ({:.2} % of cycles)",
            l.late,
            json::percent_of_cycles(l.late, s)
        ),
        format!(
            "    rejected       {} (corrupt {}, duplicated {}, out of order {}, refused {})",
            l.rejected(),
            l.corrupt,
            l.duplicated,
            l.out_of_order,
            l.refused
        ),
        format!(
            "    round trip     {} arm periods (echo lag), {} send errors",
            l.echo_lag, l.send_errors
        ),
        format!("  arm status       {status}"),
        format!(
            "  arm fault        {arm_fault} ({} replies missed in a row)",
            l.arm_missed_replies
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use mimic_shm_types::udp::{ArmFault, STATUS_ENABLED, STATUS_WATCHDOG};
    use mimic_shm_types::{BackendCode, FaultCode, LinkSample, Mode};

    #[test]
    fn the_sim_has_no_link() {
        let mut s = StateSample::zeroed();
        s.backend = BackendCode::Sim.code();
        let text = text("p", &s).join("\n");
        assert!(text.contains("(backend sim)"), "{text}");
        assert!(
            text.contains("link             none (sim backend)"),
            "{text}"
        );
        assert!(!text.contains("arm status"), "{text}");
    }

    #[test]
    fn a_udp_link_shows_quality_arm_status_and_faults() {
        let mut s = StateSample::zeroed();
        s.backend = BackendCode::Udp.code();
        s.mode = Mode::Faulted.code();
        s.fault = FaultCode::Backend.code();
        s.cycle = 1999;
        s.link = LinkSample {
            received: 1990,
            lost: 10,
            late: 20,
            corrupt: 1,
            duplicated: 2,
            out_of_order: 3,
            refused: 4,
            state: LinkState::Up.code(),
            session: 5,
            arm_status: STATUS_ENABLED | STATUS_WATCHDOG,
            arm_fault: ArmFault::Watchdog.code(),
            arm_missed_replies: 50,
            ..LinkSample::NONE
        };
        let text = text("p", &s).join("\n");
        for want in [
            "faulted (backend udp)",
            "fault            backend",
            "link             up (session 5)",
            "received       1990 states",
            "lost           10 (0.50 % of cycles)",
            "late           20 (1.00 % of cycles)",
            "rejected       10 (corrupt 1, duplicated 2, out of order 3, refused 4)",
            "arm status       enabled, watchdog",
            "arm fault        watchdog (50 replies missed in a row)",
        ] {
            assert!(text.contains(want), "missing {want:?} in\n{text}");
        }
    }
}
