//! `mimic replay`: what a recording holds, and `--verify`: re-run its
//! commands through the controller and compare every setpoint bit for bit.

use std::path::Path;

use anyhow::Context;
use mimic_config::DaemonConfig;
use mimic_shm_types::Mode;
use mimic_tools::recording::Recording;

use crate::cli::ReplayArgs;
use crate::json::{self, Divergence};
use crate::output::{Exit, Out};

/// Reads a recording with the file named in the error.
pub fn read(path: &Path) -> anyhow::Result<Recording> {
    Recording::read(path).with_context(|| format!("reading the recording {}", path.display()))
}

/// Runs `replay`.
pub fn run(args: &ReplayArgs) -> anyhow::Result<Exit> {
    let shown = args.file.display().to_string();
    let rec = read(&args.file)?;
    let mut out = Out::new();
    if !args.verify {
        if args.json {
            let mut v = json::recording_counts(&shown, &rec);
            v["verified"] = serde_json::Value::Bool(false);
            out.json(&v)?;
        } else {
            for line in describe(&shown, &rec) {
                out.line(&line)?;
            }
            out.line("(pass --verify to re-run the recorded commands and compare every setpoint)")?;
        }
        out.flush()?;
        return Ok(Exit::Success);
    }
    if rec.info.contract_version != mimic_shm_types::VERSION {
        tracing::warn!(
            "the recording was made with contract version {}, this mimic speaks {}",
            rec.info.contract_version,
            mimic_shm_types::VERSION
        );
    }
    let config = DaemonConfig::from_toml(&rec.info.config_toml).with_context(|| {
        format!("the daemon configuration stored in {shown} does not parse with this mimic")
    })?;
    let report = mimic_daemon::replay::verify(&config, &rec.states, &rec.commands)
        .with_context(|| format!("{shown} cannot be replayed"))?;
    let divergence = report.divergence.map(|d| Divergence {
        cycle: d.cycle,
        joint: d.joint,
        what: d.what,
        recorded: d.recorded,
        replayed: d.replayed,
    });
    if args.json {
        let mut v = json::recording_counts(&shown, &rec);
        let result = json::replay_result(
            report.start_cycle,
            report.cycles_compared,
            report.commands_replayed,
            report.commands_skipped,
            divergence.as_ref(),
        );
        if let (Some(v), Some(r)) = (v.as_object_mut(), result.as_object()) {
            v.extend(r.clone());
        }
        out.json(&v)?;
    } else {
        match &divergence {
            None => out.line(&format!(
                "replay identical: {} cycles from cycle {} compared bit for bit, {} commands replayed ({} skipped)",
                report.cycles_compared,
                report.start_cycle,
                report.commands_replayed,
                report.commands_skipped
            ))?,
            Some(d) => {
                out.line(&divergence_text(d))?;
                out.line(&format!(
                    "  (replay started at cycle {}, {} cycles compared, {} commands replayed)",
                    report.start_cycle, report.cycles_compared, report.commands_replayed
                ))?;
            }
        }
    }
    out.flush()?;
    Ok(if divergence.is_some() {
        Exit::Failed
    } else {
        Exit::Success
    })
}

/// `%.17g`-like decimal, then the bits.
fn value(v: f64) -> String {
    format!("{v:?} (0x{:016x})", v.to_bits())
}

/// The sentence for a divergence.
pub fn divergence_text(d: &Divergence) -> String {
    match d.what {
        "setpoint" => format!(
            "replay DIVERGED at cycle {}: setpoint of joint J{} (index {}): recorded {} rad, replayed {} rad",
            d.cycle,
            d.joint + 1,
            d.joint,
            value(d.recorded),
            value(d.replayed)
        ),
        "mode" => {
            let name = |v: f64| {
                Mode::from_code(v as u32)
                    .map_or_else(|| format!("unknown({v})"), |m| m.name().to_owned())
            };
            format!(
                "replay DIVERGED at cycle {}: mode: recorded {}, replayed {}",
                d.cycle,
                name(d.recorded),
                name(d.replayed)
            )
        }
        "reply" => format!(
            "replay DIVERGED at cycle {}: the reply to command {} differs: recorded status {}, replayed status {}",
            d.cycle, d.joint, d.recorded, d.replayed
        ),
        other => format!(
            "replay DIVERGED at cycle {}: {other} (index {}): recorded {}, replayed {}",
            d.cycle,
            d.joint,
            value(d.recorded),
            value(d.replayed)
        ),
    }
}

/// The text description of a recording, one string per line.
pub fn describe(path: &str, r: &Recording) -> Vec<String> {
    let mut lines = vec![format!(
        "recording {path}: prefix '{}', period {} ms, contract v{}",
        r.info.prefix,
        r.info.period_s * 1e3,
        r.info.contract_version
    )];
    lines.push(match (r.states.first(), r.states.last()) {
        (Some(a), Some(b)) => format!(
            "  cycles {}..={} (t = {:.3}..{:.3} s): {} states",
            a.cycle,
            b.cycle,
            a.time_s,
            b.time_s,
            r.states.len()
        ),
        _ => "  no state samples".to_owned(),
    });
    lines.push(format!(
        "  {} commands, {} goal events, {} scene revisions, {} marker observations, {} images",
        r.commands.len(),
        r.events.len(),
        r.scenes.len(),
        r.markers.len(),
        r.images
    ));
    lines.push(match &r.counters {
        Some(c) if c.lost_data() => format!(
            "  DATA LOST while recording: {} state samples, {} camera frames, {} dropped messages, {} images; ended: {}",
            c.lost_states,
            c.lost_frames,
            c.dropped,
            c.dropped_images,
            c.ended_by.name()
        ),
        Some(c) => format!("  nothing lost; ended: {}", c.ended_by.name()),
        None => "  not finalised by the recorder (no 'recording' metadata): it may be incomplete".to_owned(),
    });
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn divergences_name_cycle_joint_and_bits() {
        let d = Divergence {
            cycle: 1234,
            joint: 2,
            what: "setpoint",
            recorded: 0.1 + 0.2,
            replayed: 0.3,
        };
        let t = divergence_text(&d);
        assert!(t.contains("cycle 1234") && t.contains("J3"), "{t}");
        assert!(
            t.contains("0.30000000000000004 (0x3fd3333333333334)"),
            "{t}"
        );
        assert!(t.contains("0.3 (0x3fd3333333333333)"), "{t}");
        let m = Divergence {
            what: "mode",
            recorded: 1.0,
            replayed: 0.0,
            ..d
        };
        assert!(divergence_text(&m).contains("recorded moving, replayed idle"));
    }
}
