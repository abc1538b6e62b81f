//! `mimic track`: where the marker is in each camera frame.

use std::sync::atomic::Ordering;
use std::time::Duration;

use anyhow::Context;
use mimic_client::streams::CameraSubscriber;
use mimic_tools::marker::MarkerEye;
use mimic_tools::recording::MarkerRecord;

use crate::cli::TrackArgs;
use crate::json;
use crate::output::{Exit, Out};
use crate::watch::interrupt_flag;

/// Longest single wait for a frame before checking for Ctrl-C.
const WAIT: Duration = Duration::from_millis(100);

/// Runs `track`.
pub fn run(prefix: &str, args: &TrackArgs) -> anyhow::Result<Exit> {
    let interrupted = interrupt_flag()?;
    let limit = args.count.unwrap_or(u64::MAX);
    if limit == 0 {
        return Ok(Exit::Success);
    }
    let mut camera = CameraSubscriber::open(prefix)?;
    let mut eye = MarkerEye::new().context("setting up the marker tracker")?;
    let mut out = Out::new();
    let mut printed = 0u64;
    while !interrupted.load(Ordering::Relaxed) {
        // Checks that the daemon is alive while it waits (NoDaemon: exit 1).
        let Some(frame) = camera.next_frame(WAIT)? else {
            continue;
        };
        let m = eye.observe(&frame.header, &frame.pixels);
        if args.json {
            out.json(&json::track_line(&m))?;
        } else {
            out.line(&text(&m))?;
        }
        out.flush()?;
        printed += 1;
        if printed >= limit {
            break;
        }
    }
    out.flush()?;
    Ok(Exit::Success)
}

/// One text line.
pub fn text(m: &MarkerRecord) -> String {
    let head = format!(
        "frame {:>7}  cycle {:>9}  t {:>9.3} s",
        m.frame, m.cycle, m.time_s
    );
    match (m.found, m.u, m.v) {
        (true, Some(u), Some(v)) => format!(
            "{head}  found      u {u:8.2}  v {v:8.2} px  ({}{})",
            m.status,
            m.pixels.map_or(String::new(), |p| format!(", {p} pixels"))
        ),
        _ => format!("{head}  not found  ({})", m.status),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_say_found_or_not() {
        let mut m = MarkerRecord {
            frame: 5,
            cycle: 200,
            time_s: 0.2,
            found: true,
            u: Some(401.256),
            v: Some(299.5),
            status: "found".into(),
            pixels: Some(321),
            width: 800,
            height: 600,
            scene_revision: 1,
        };
        let t = text(&m);
        assert!(
            t.contains("found") && t.contains("u   401.26") && t.contains("321 pixels"),
            "{t}"
        );
        m.found = false;
        m.u = None;
        m.v = None;
        m.status = "occluded".into();
        assert!(text(&m).ends_with("not found  (occluded)"));
    }
}
