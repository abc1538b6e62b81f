//! Fuzzes the decoder of the camera frame header every subscriber checks:
//! bytes -> `FrameHeader` -> `check` against a payload length.
//! Run: `cargo fuzz run frame_header` (on stable set `RUSTC_BOOTSTRAP=1`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use mimic_shm_types::{FrameFormat, FrameHeader};

fuzz_target!(|data: &[u8]| {
    let size = core::mem::size_of::<FrameHeader>();
    let mut bytes = [0u8; 80];
    let n = data.len().min(size);
    bytes[..n].copy_from_slice(&data[..n]);
    let Some(h) = FrameHeader::from_bytes(&bytes) else {
        return;
    };
    // The payload length also comes from the peer (the slice it sent).
    let len = data
        .get(size..size + 8)
        .map_or(0, |b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])) as usize);
    if let Ok(format) = h.check(len) {
        assert!(h.width >= 1 && h.height >= 1);
        if format == FrameFormat::Rgb8 {
            assert_eq!(h.stride as u64 * h.height as u64, len as u64);
        } else {
            assert_eq!(len, 0);
        }
    }
});
