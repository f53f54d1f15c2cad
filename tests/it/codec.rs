//! Property tests of the serial protocol's codec: encode → decode is the identity for every
//! frame; arbitrary bytes, cut anywhere, never panic the framer or the decoders; any single
//! corrupted byte of a frame is refused.

use proptest::prelude::*;
use qfi::link::codec::{HostFrame, Line, LineFramer, RobotFrame};

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>().prop_filter("finite", |x| x.is_finite()),
        -1e3..1e3f64,
        Just(0.0),
        Just(-0.0),
        Just(f64::MIN_POSITIVE),
        Just(f64::MAX),
    ]
}

fn word() -> impl Strategy<Value = String> {
    "[A-Za-z0-9_.-]{1,12}"
}

fn robot_frame() -> impl Strategy<Value = RobotFrame> {
    prop_oneof![
        (word(), word(), 0usize..64, 0usize..8, 1u32..10_000).prop_map(
            |(name, version, sensors, actuators, period_ms)| {
                RobotFrame::Hello { name, version, sensors, actuators, period_ms }
            }
        ),
        (any::<u32>(), any::<u64>(), prop::collection::vec(finite(), 0..8))
            .prop_map(|(seq, t_ms, y)| RobotFrame::Sensors { seq, t_ms, y }),
        (any::<u32>(), finite(), finite(), finite(), finite()).prop_map(|(seq, u, kp, kd, ki)| RobotFrame::Applied {
            seq,
            u,
            kp,
            kd,
            ki
        }),
        (any::<u32>(), prop::collection::vec(word(), 1..4))
            .prop_map(|(code, words)| RobotFrame::Error { code, text: words.join(" ") }),
    ]
}

fn host_frame() -> impl Strategy<Value = HostFrame> {
    prop_oneof![
        word().prop_map(|version| HostFrame::Hello { version }),
        (any::<u32>(), prop::collection::vec(finite(), 0..6)).prop_map(|(seq, u)| HostFrame::Command { seq, u }),
        (any::<u32>(), finite(), finite(), finite()).prop_map(|(seq, kp, kd, ki)| HostFrame::Gains { seq, kp, kd, ki }),
        Just(HostFrame::Stop),
        prop::collection::vec((word(), word()), 0..4).prop_map(|params| HostFrame::Reset { params }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn robot_frames_round_trip(f in robot_frame()) {
        let line = f.encode();
        prop_assert!(line.ends_with('\n') && line.len() < qfi::link::transport::MAX_LINE);
        let back = RobotFrame::decode(line.trim_end_matches('\n')).unwrap();
        // Numbers come back to the bit (−0 as −0).
        if let (RobotFrame::Sensors { y: a, .. }, RobotFrame::Sensors { y: b, .. }) = (&f, &back) {
            prop_assert_eq!(a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), b.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
        }
        prop_assert_eq!(back, f);
    }

    #[test]
    fn host_frames_round_trip(f in host_frame()) {
        let line = f.encode();
        prop_assert_eq!(HostFrame::decode(line.trim_end_matches('\n')).unwrap(), f);
    }

    #[test]
    fn arbitrary_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..600), cuts in prop::collection::vec(1usize..40, 1..20)) {
        let mut framer = LineFramer::new(256);
        let mut rest: &[u8] = &bytes;
        let mut i = 0;
        while !rest.is_empty() {
            let n = cuts[i % cuts.len()].min(rest.len());
            for line in framer.push(&rest[..n]) {
                if let Line::Text(t) = line {
                    prop_assert!(t.chars().count() <= 256);
                    let _ = RobotFrame::decode(&t);
                    let _ = HostFrame::decode(&t);
                }
            }
            rest = &rest[n..];
            i += 1;
        }
    }

    #[test]
    fn frames_cut_anywhere_reassemble(frames in prop::collection::vec(host_frame(), 1..6), cut in 1usize..17) {
        let stream: String = frames.iter().map(|f| f.encode()).collect();
        let mut framer = LineFramer::new(512);
        let mut got = Vec::new();
        for chunk in stream.as_bytes().chunks(cut) {
            got.extend(framer.push(chunk));
        }
        let decoded: Vec<HostFrame> = got
            .into_iter()
            .map(|l| match l { Line::Text(t) => HostFrame::decode(&t).unwrap(), Line::Overlong => panic!("overlong") })
            .collect();
        prop_assert_eq!(decoded, frames);
    }

    #[test]
    fn any_single_corrupted_byte_is_refused(f in robot_frame(), at in any::<prop::sample::Index>(), bit in 0u8..7) {
        let line = f.encode();
        let mut b = line.trim_end_matches('\n').as_bytes().to_vec();
        let i = at.index(b.len());
        b[i] ^= 1 << bit;
        prop_assume!(b[i] != b'\n' && b[i] != b'\r');
        prop_assert!(RobotFrame::decode(&String::from_utf8_lossy(&b)).is_err());
    }
}
