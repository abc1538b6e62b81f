//! Fuzzes the decoder of the only payload a client writes to the daemon:
//! bytes -> `CommandRequest` -> validation -> waypoint decoding (DCT included).
//! Run: `cargo fuzz run command_request` (needs a nightly-capable toolchain;
//! on stable set `RUSTC_BOOTSTRAP=1`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use mimic_shm_types::{Command, CommandRequest, MAX_WAYPOINTS, NUM_JOINTS};

fuzz_target!(|data: &[u8]| {
    let mut bytes = [0u8; core::mem::size_of::<CommandRequest>()];
    let n = data.len().min(bytes.len());
    bytes[..n].copy_from_slice(&data[..n]);
    let Some(req) = CommandRequest::from_bytes(&bytes) else {
        return;
    };
    if let Ok(Command::Move(goal)) = req.validate() {
        let mut out = [[0.0; NUM_JOINTS]; MAX_WAYPOINTS];
        let count = goal.write_waypoints(&mut out);
        assert!((1..=MAX_WAYPOINTS).contains(&count));
        assert!(out[..count].iter().flatten().all(|v| v.is_finite()));
    }
});
