//! The DAQ wire protocol: byte layout against a hand-written frame, round trips, and rejection of
//! malformed datagrams.

use epa::daq::protocol::{cmd, smp, Frame, FrameError, Kind, FRAME_LEN, MAGIC, VERSION};

/// A command frame written out byte by byte from the table in the protocol docs.
fn hand_written_command() -> Vec<u8> {
    let mut b = Vec::new();
    b.extend_from_slice(b"EPAD"); // magic
    b.push(1); // version
    b.push(1); // kind = command
    b.extend_from_slice(&[32, 0]); // length, u16 LE
    b.extend_from_slice(&[0x2a, 0, 0, 0]); // seq = 42
    b.extend_from_slice(&[0x29, 0, 0, 0]); // ack = 41
    b.extend_from_slice(&[0x01, 0, 0, 0]); // status = ENABLE
    b.extend_from_slice(&[0x10, 0x27, 0, 0]); // period_us = 10000
    b.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0xf8, 0xbf]); // value = -1.5 (IEEE 754 binary64 LE)
    b
}

#[test]
fn command_frame_has_the_documented_layout() {
    let f = Frame::command(42, 41, cmd::ENABLE, 10_000, -1.5);
    assert_eq!(f.encode().to_vec(), hand_written_command());
    assert_eq!(Frame::decode(&hand_written_command()).unwrap(), f);
    assert_eq!(FRAME_LEN, 32);
    assert_eq!(MAGIC, [0x45, 0x50, 0x41, 0x44]);
    assert_eq!(VERSION, 1);
}

#[test]
fn round_trips_both_kinds_and_extreme_values() {
    let values = [0.0, -0.0, 0.123456789012345, -5.0, 1e-300, f64::MAX, f64::INFINITY, f64::NEG_INFINITY];
    for (i, &v) in values.iter().enumerate() {
        for f in [
            Frame::command(i as u32, u32::MAX - i as u32, cmd::ENABLE | cmd::FINAL, 1000, v),
            Frame::sample(u32::MAX, i as u32, smp::STREAMING | smp::END_STOP, 0, v),
        ] {
            let d = Frame::decode(&f.encode()).unwrap();
            assert_eq!(d.kind, f.kind);
            assert_eq!((d.seq, d.ack, d.status, d.period_us), (f.seq, f.ack, f.status, f.period_us));
            assert_eq!(d.value.to_bits(), v.to_bits(), "value {v} must survive bit for bit");
        }
    }
    // NaN is a well-formed frame (the watchdog, not the decoder, judges it).
    let d = Frame::decode(&Frame::sample(1, 0, 0, 0, f64::NAN).encode()).unwrap();
    assert_eq!(d.kind, Kind::Sample);
    assert!(d.value.is_nan());
}

#[test]
fn rejects_malformed_datagrams() {
    let good = hand_written_command();
    assert_eq!(Frame::decode(&good[..31]), Err(FrameError::Size(31)));
    let mut long = good.clone();
    long.push(0);
    assert_eq!(Frame::decode(&long), Err(FrameError::Size(33)));
    assert_eq!(Frame::decode(&[]), Err(FrameError::Size(0)));

    let mut bad = good.clone();
    bad[0] = b'X';
    assert!(matches!(Frame::decode(&bad), Err(FrameError::Magic(_))));
    let mut bad = good.clone();
    bad[4] = 2;
    assert_eq!(Frame::decode(&bad), Err(FrameError::Version(2)));
    let mut bad = good.clone();
    bad[5] = 7;
    assert_eq!(Frame::decode(&bad), Err(FrameError::Kind(7)));
    let mut bad = good.clone();
    bad[6] = 28;
    assert_eq!(Frame::decode(&bad), Err(FrameError::Length(28)));

    // The messages say what is wrong.
    let msg = Frame::decode(&good[..10]).unwrap_err().to_string();
    assert!(msg.contains("10 bytes") && msg.contains("32"), "{msg}");
    let mut bad = good;
    bad[4] = 9;
    assert!(Frame::decode(&bad).unwrap_err().to_string().contains("version 9"));
}

/// Seeded random datagrams (damaged good frames, and noise of any length): decoding never
/// panics, a datagram it accepts re-encodes to the very same bytes (no field dropped, NaN
/// payloads kept), and one it refuses breaks a rule of the layout: size, magic, version, kind or
/// length field.
#[test]
fn random_datagrams_decode_exactly_or_break_a_layout_rule() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let good = hand_written_command();
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..100_000 {
        let bytes: Vec<u8> = if rng.gen_bool(0.8) {
            let mut b = good.clone();
            for _ in 0..rng.gen_range(1..=3) {
                // mostly the payload, sometimes the header
                let i = if rng.gen_bool(0.7) { rng.gen_range(8..FRAME_LEN) } else { rng.gen_range(0..8) };
                b[i] = rng.gen();
            }
            b
        } else {
            let n = if rng.gen_bool(0.5) { FRAME_LEN } else { rng.gen_range(0..64) };
            (0..n).map(|_| rng.gen()).collect()
        };
        match Frame::decode(&bytes) {
            Ok(f) => {
                assert_eq!(f.encode().as_slice(), bytes.as_slice());
                accepted += 1;
            }
            Err(e) => {
                let broken = bytes.len() != FRAME_LEN
                    || bytes[0..4] != MAGIC
                    || bytes[4] != VERSION
                    || !matches!(bytes[5], 1 | 2)
                    || u16::from_le_bytes([bytes[6], bytes[7]]) as usize != FRAME_LEN;
                assert!(broken, "refused a well-formed datagram ({e}): {bytes:?}");
                refused += 1;
            }
        }
    }
    assert!(accepted > 30_000 && refused > 30_000, "accepted {accepted}, refused {refused}");
}
