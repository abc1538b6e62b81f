//! Fuzzes the decoder of every datagram the UDP driver and the hardware
//! emulator receive: bytes -> `udp::decode`; whatever it accepts must encode
//! back to the same bytes and decode to the same packet.
//! Run: `cargo fuzz run udp_packet` (on stable set `RUSTC_BOOTSTRAP=1`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use mimic_shm_types::udp::{MAX_PACKET, decode, encode};

fuzz_target!(|data: &[u8]| {
    let Ok(packet) = decode(data) else {
        return;
    };
    assert_eq!(data.len(), packet.kind().wire_len());
    let mut buf = [0u8; MAX_PACKET];
    let len = encode(&packet, &mut buf);
    assert_eq!(&buf[..len], data);
    assert_eq!(decode(&buf[..len]), Ok(packet));
});
