//! Property tests of the UDP packet codec: no datagram a peer can send makes
//! `decode` panic, and every finite packet survives `encode` → `decode` intact.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mimic_shm_types::udp::{
    ArmState, Bye, DecodeError, Hello, MAX_PACKET, Packet, PacketKind, SequenceFilter, Setpoint,
    Verdict, Welcome, crc32, decode, encode,
};
use proptest::prelude::*;

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -10.0..10.0f64,
        Just(0.0),
        Just(-0.0),
        Just(f64::MAX),
        Just(f64::MIN_POSITIVE),
        any::<f64>().prop_filter("finite", |v| v.is_finite()),
    ]
}

fn joints() -> BoxedStrategy<[f64; 6]> {
    proptest::array::uniform6(finite()).boxed()
}

/// Boxed: the unboxed value tree of this union overflows a test thread's
/// stack in debug builds.
fn packet() -> BoxedStrategy<Packet> {
    prop_oneof![
        (any::<u32>(), any::<u32>(), any::<u32>()).prop_map(|(session, sequence, period_us)| {
            Packet::Hello(Hello {
                session,
                sequence,
                period_us,
            })
        }),
        (any::<[u32; 4]>(), joints()).prop_map(|(u, joints)| Packet::Welcome(Welcome {
            session: u[0],
            sequence: u[1],
            period_us: u[2],
            max_missed: u[3],
            joints,
        })),
        (any::<[u32; 6]>(), any::<u64>(), joints(), joints()).prop_map(
            |(u, arm_time_ns, joints, velocity)| Packet::State(ArmState {
                session: u[0],
                sequence: u[1],
                arm_time_ns,
                joints,
                velocity,
                status: u[2],
                fault: u[3],
                missed_replies: u[4],
                last_echo: u[5],
            })
        ),
        (any::<[u32; 4]>(), joints()).prop_map(|(u, joints)| Packet::Setpoint(Setpoint {
            session: u[0],
            sequence: u[1],
            echo: u[2],
            joints,
            flags: u[3],
        })),
        any::<[u32; 3]>().prop_map(|u| Packet::Bye(Bye {
            session: u[0],
            sequence: u[1],
            reason: u[2],
        })),
    ]
    .boxed()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
        let _ = decode(&bytes);
    }

    /// Random bytes behind a valid magic and with a valid CRC, so that the
    /// checks after the integrity check are reached too.
    #[test]
    fn sealed_random_bodies_never_panic(
        body in proptest::collection::vec(any::<u8>(), 20..=MAX_PACKET - 4),
        version_ok in any::<bool>(),
    ) {
        let mut b = vec![0x55, 0x4D, 0x49, 0x4D];
        b.extend_from_slice(&body[4..]);
        if version_ok {
            b[4] = 1;
            b[5] = 0;
        }
        let crc = crc32(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        match decode(&b) {
            Ok(p) => {
                prop_assert_eq!(b.len(), p.kind().wire_len());
                let mut buf = [0u8; MAX_PACKET];
                let n = encode(&p, &mut buf);
                prop_assert_eq!(&buf[..n], b.as_slice());
                prop_assert_eq!(decode(&buf[..n]), Ok(p));
            }
            Err(e) => prop_assert!(!matches!(e, DecodeError::BadMagic | DecodeError::BadCrc)),
        }
    }

    #[test]
    fn encode_decode_is_identity(p in packet()) {
        let mut buf = [0u8; MAX_PACKET];
        let n = encode(&p, &mut buf);
        prop_assert_eq!(n, p.kind().wire_len());
        prop_assert_eq!(decode(&buf[..n]), Ok(p));
        prop_assert_eq!(PacketKind::from_code(p.kind().code()), Some(p.kind()));
    }

    #[test]
    fn truncated_or_extended_packets_are_refused(p in packet(), cut in 1usize..MAX_PACKET, extra in 1usize..8) {
        let mut buf = [0u8; MAX_PACKET];
        let n = encode(&p, &mut buf);
        prop_assert!(decode(&buf[..n.saturating_sub(cut)]).is_err());
        let mut long = buf[..n].to_vec();
        long.extend(std::iter::repeat_n(0u8, extra));
        prop_assert!(decode(&long).is_err());
    }

    /// Every sequence is accepted at most once and accepted sequences only
    /// move forward, whatever order they arrive in.
    #[test]
    fn sequence_filter_accepts_each_sequence_once(
        start in any::<u32>(),
        offsets in proptest::collection::vec(0u32..64, 1..200),
    ) {
        let mut f = SequenceFilter::new(3);
        let mut accepted = std::collections::HashSet::new();
        let mut last: Option<u32> = None;
        for o in offsets {
            let seq = start.wrapping_add(o);
            if let Verdict::Accept { .. } = f.check(3, seq) {
                prop_assert!(accepted.insert(seq));
                if let Some(l) = last {
                    prop_assert!(seq.wrapping_sub(l) < 1 << 31 && seq != l);
                }
                last = Some(seq);
            }
        }
    }
}
