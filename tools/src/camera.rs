//! `mimic camera snapshot`: the next camera frame as a PNG file.

use anyhow::Context;
use mimic_client::streams::CameraSubscriber;
use mimic_shm_types::FrameFormat;
use mimic_tools::recording::encode_png;

use crate::cli::SnapshotArgs;
use crate::output::{Exit, Out};

/// Runs `camera snapshot`.
pub fn run_snapshot(prefix: &str, args: &SnapshotArgs) -> anyhow::Result<Exit> {
    let mut camera = CameraSubscriber::open(prefix)?;
    // Parsed as positive and finite.
    let timeout = std::time::Duration::from_secs_f64(args.timeout);
    let frame = camera.next_frame(timeout)?.ok_or_else(|| {
        anyhow::anyhow!(
            "no camera frame arrived within {} s: is the daemon's camera on (see its camera settings in `mimicd --print-config`)?",
            args.timeout
        )
    })?;
    let h = frame.header;
    match h.format() {
        Some(FrameFormat::Rgb8) => {}
        Some(FrameFormat::Point) => anyhow::bail!(
            "the camera runs in the fast (point) mode: frame {} carries the projected marker point ({}) but no image; start mimicd with camera.mode = \"render\" to get images",
            h.frame,
            match h.point_status() {
                Some(s) => format!("{s}, u = {:.2}, v = {:.2} px", h.point_u, h.point_v),
                None => "unknown status".to_owned(),
            }
        ),
        None => anyhow::bail!("frame {} has an unknown format code {}", h.frame, h.format),
    }
    let png = encode_png(h.width, h.height, h.stride as usize, &frame.pixels)
        .map_err(|e| anyhow::anyhow!("encoding frame {} as PNG: {e}", h.frame))?;
    std::fs::write(&args.out, &png).with_context(|| format!("writing {}", args.out.display()))?;
    let mut out = Out::new();
    out.line(&format!(
        "saved frame {} (cycle {}, t = {:.3} s, {} x {} px, scene revision {}) to {}",
        h.frame,
        h.cycle,
        h.time_s,
        h.width,
        h.height,
        h.scene_revision,
        args.out.display()
    ))?;
    out.flush()?;
    Ok(Exit::Success)
}
