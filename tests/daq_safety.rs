//! Safety pieces and the reference profile, one rule at a time.

use epa::daq::protocol::smp;
use epa::daq::watchdog::{Limiter, Watchdog};
use epa::daq::{Fault, Profile, SafetyConfig, Sample};

const TS: f64 = 0.01;

fn sample(seq: u32, y: f64) -> Sample {
    Sample { seq, ack: seq.saturating_sub(1), status: 0, y, period_us: 10_000 }
}

#[test]
fn limiter_clips_and_slews_but_null_is_immediate() {
    let cfg = SafetyConfig { u_max: 4.0, slew: 100.0, ..SafetyConfig::default() }; // 1 V per 10 ms
    let mut l = Limiter::new(&cfg, TS);
    assert_eq!(l.apply(3.5), 1.0);
    assert_eq!(l.apply(3.5), 2.0);
    assert_eq!(l.apply(10.0), 3.0);
    assert_eq!(l.apply(10.0), 4.0);
    assert_eq!(l.apply(10.0), 4.0, "clipped at u_max");
    assert_eq!(l.null(), 0.0, "null is not slew limited");
    assert_eq!(l.apply(-10.0), -1.0, "and the slew restarts from null");
    let mut free = Limiter::new(&SafetyConfig::default(), TS);
    assert_eq!(free.apply(-7.0), -5.0);
    assert_eq!(free.apply(4.9), 4.9);
}

#[test]
fn stuck_sensor_needs_motion_command_mid_stroke_and_time() {
    let cfg = SafetyConfig { stuck_time: 0.05, stuck_u: 2.0, ..SafetyConfig::default() };
    // Mid-stroke, commanding 3 V, identical readings: a fault after 5 periods.
    let mut w = Watchdog::new(cfg, TS, &sample(1, 0.2));
    w.commanded(3.0);
    let mut got = None;
    for k in 1..20u64 {
        if let Err(f) = w.position(k, Some(&sample(k as u32 + 1, 0.2))) {
            got = Some((k, f));
            break;
        }
        w.commanded(3.0);
    }
    let (k, f) = got.expect("stuck detected");
    assert_eq!(k, 5);
    assert!(matches!(f, Fault::Stuck { .. }), "{f:?}");
    // Small command (valve inside its dead band): identical readings are normal.
    let mut w = Watchdog::new(cfg, TS, &sample(1, 0.2));
    for k in 1..50u64 {
        w.commanded(1.0);
        w.position(k, Some(&sample(k as u32 + 1, 0.2))).unwrap();
    }
    // Pushing against an end stop: the piston cannot move.
    let mut w = Watchdog::new(cfg, TS, &sample(1, 0.5));
    for k in 1..50u64 {
        w.commanded(5.0);
        w.position(k, Some(&sample(k as u32 + 1, 0.5))).unwrap();
    }
    let mut w = Watchdog::new(cfg, TS, &sample(1, 0.3));
    for k in 1..50u64 {
        w.commanded(5.0);
        let s = Sample { status: smp::END_STOP, ..sample(k as u32 + 1, 0.3) };
        w.position(k, Some(&s)).unwrap();
    }
    // Moving readings never count.
    let mut w = Watchdog::new(cfg, TS, &sample(1, 0.2));
    for k in 1..50u64 {
        w.commanded(5.0);
        w.position(k, Some(&sample(k as u32 + 1, 0.2 + 1e-6 * k as f64))).unwrap();
    }
}

#[test]
fn sequence_rules_and_lost_frames() {
    let mut w = Watchdog::new(SafetyConfig::default(), TS, &sample(1, 0.2));
    w.on_sample(&sample(2, 0.2)).unwrap();
    w.on_sample(&sample(5, 0.2)).unwrap();
    assert_eq!(w.lost, 2, "3 and 4 never came");
    assert_eq!(w.on_sample(&sample(5, 0.2)), Err(Fault::Duplicate { seq: 5 }));
    assert_eq!(w.on_sample(&sample(4, 0.2)), Err(Fault::OutOfOrder { seq: 4, newest: 5 }));
}

#[test]
fn staleness_stroke_and_status_bits() {
    let cfg = SafetyConfig::default();
    let mut w = Watchdog::new(cfg, TS, &sample(1, 0.2));
    assert_eq!(w.position(1, None), Ok(0.2), "one missing sample: hold");
    assert_eq!(w.position(2, None), Err(Fault::Stale { periods: 2 }));
    // A longer limit holds that many periods less one; a fresh sample restarts the count.
    let mut w = Watchdog::new(SafetyConfig { max_stale_periods: 4, ..cfg }, TS, &sample(1, 0.2));
    for k in 1..4 {
        assert_eq!(w.position(k, None), Ok(0.2), "tick {k}: held");
    }
    assert_eq!(w.position(4, Some(&sample(2, 0.21))), Ok(0.21));
    for k in 5..8 {
        assert_eq!(w.position(k, None), Ok(0.21), "tick {k}: held");
    }
    assert_eq!(w.position(8, None), Err(Fault::Stale { periods: 4 }));
    let w = Watchdog::new(cfg, TS, &sample(1, 0.2));
    assert!(w.check(&sample(2, 0.504)).is_ok(), "within the 5 mm margin");
    assert!(matches!(w.check(&sample(2, 0.506)), Err(Fault::OutOfStroke { .. })));
    assert!(matches!(w.check(&sample(2, -0.006)), Err(Fault::OutOfStroke { .. })));
    assert!(matches!(w.check(&sample(2, f64::INFINITY)), Err(Fault::NotFinite { .. })));
    for bit in [smp::SENSOR_FAULT, smp::RIG_FAULT, smp::COMMAND_REJECTED] {
        let s = Sample { status: bit, ..sample(2, 0.2) };
        assert_eq!(w.check(&s), Err(Fault::RigStatus { status: bit }));
    }
    let s = Sample { status: smp::END_STOP | smp::STREAMING, ..sample(2, 0.2) };
    assert!(w.check(&s).is_ok(), "information bits are not faults");
}

#[test]
fn profiles_hold_each_breakpoint_until_the_next() {
    let p = Profile::parse_file_text("# reference\n0 0.25\n\n1.0, 0.35   # up\n3 0.30\n", "p.txt").unwrap();
    assert_eq!(p, Profile::parse_steps("0.25@0, 0.35@1, 0.30@3").unwrap());
    let r = p.sample(0.01, 400);
    assert_eq!(r[0], 0.25);
    assert_eq!(r[99], 0.25);
    assert_eq!(r[100], 0.35, "t = 1.00 s takes the new value although 100·0.01 is not exactly 1");
    assert_eq!(r[299], 0.35);
    assert_eq!(r[300], 0.30);
    // Before the first breakpoint the first value holds.
    assert_eq!(Profile::parse_steps("0.3@0.5").unwrap().at(0.0), 0.3);
    for (text, words) in [
        ("0 0.25\n0 0.3\n", "line 2: time 0 s is not after"),
        ("0 0.25\nx 0.3\n", "line 2"),
        ("", "no breakpoint"),
        ("0 0.25 7\n", "3 fields"),
    ] {
        let e = Profile::parse_file_text(text, "p.txt").unwrap_err().to_string();
        assert!(e.contains("p.txt") && e.contains(words), "{text:?}: {e}");
    }
    assert!(Profile::parse_steps("0.25@1,0.3@0.5").unwrap_err().to_string().contains("not after"));
    assert!(Profile::parse_steps("0.25").unwrap_err().to_string().contains("no `@`"));
    assert!(Profile::parse_steps("nan@0").unwrap_err().to_string().contains("not finite"));
}

/// A NaN limit would switch its check off silently (every comparison with NaN is false): the
/// settings are refused by name instead; 0 still switches the stuck-sensor check off.
#[test]
fn the_stale_limit_allows_1_s_but_never_less_than_the_default() {
    use epa::daq::most_stale_periods;
    assert_eq!(most_stale_periods(0.01), 100);
    assert_eq!(most_stale_periods(0.003), 333, "333 periods are 0.999 s");
    assert_eq!(most_stale_periods(0.001), 1000);
    for slow in [0.4, 0.5, 1.0, 2.0] {
        assert_eq!(most_stale_periods(slow), SafetyConfig::default().max_stale_periods, "{slow} s");
    }
}

#[test]
fn safety_settings_that_would_disable_a_check_are_refused() {
    assert!(SafetyConfig::default().check().is_ok());
    assert!(SafetyConfig { stuck_time: 0.0, ..SafetyConfig::default() }.check().is_ok());
    assert!(SafetyConfig { u_max: 2.0, stuck_u: 1.5, ..SafetyConfig::default() }.check().is_ok());
    assert!(SafetyConfig { u_max: 2.0, stuck_time: 0.0, ..SafetyConfig::default() }.check().is_ok(), "check off");
    let bad = [
        (SafetyConfig { stuck_time: f64::NAN, ..SafetyConfig::default() }, "stuck-sensor time"),
        (SafetyConfig { stuck_time: -1.0, ..SafetyConfig::default() }, "stuck-sensor time"),
        (SafetyConfig { stuck_u: f64::NAN, ..SafetyConfig::default() }, "stuck-sensor command"),
        (SafetyConfig { stroke: (0.0, f64::NAN), ..SafetyConfig::default() }, "stroke"),
        (SafetyConfig { u_max: f64::NAN, ..SafetyConfig::default() }, "u_max"),
        (SafetyConfig { slew: f64::NAN, ..SafetyConfig::default() }, "slew"),
        (SafetyConfig { max_stale_periods: 0, ..SafetyConfig::default() }, "stale-sample limit"),
        // A cautious u_max below the stuck-sensor threshold (2.5 V) would silence that check.
        (SafetyConfig { u_max: 2.0, ..SafetyConfig::default() }, "which u_max = 2 V never reaches"),
    ];
    for (cfg, name) in bad {
        let e = cfg.check().unwrap_err();
        assert!(e.contains(name), "{e}");
    }
}
