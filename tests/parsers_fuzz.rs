//! Seeded random text for every hand-written command-line grammar (cosim signals, variable paths
//! and connections, schemes, controller modes, DAQ faults and reference profiles, rig effect
//! assignments): the parsers never panic, and what they accept is usable. A signal and a profile
//! give finite values at any time; a profile's breakpoints increase in time; a rig built with
//! accepted effects either refuses them with a reason or runs 0.2 s to finite positions.

use std::panic::{catch_unwind, AssertUnwindSafe};

use epa::control::Mode;
use epa::cosim::{Connection, Scheme, Signal, VarPath};
use epa::daq::{Injection, Profile};
use epa::model::Plant;
use epa::rig::{Effects, Rig, RigConfig, VOCABULARY};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Pieces of the grammars and of what users mistype, joined at random.
const TOKENS: [&str; 44] = [
    "step",
    "steps",
    "const",
    "csv",
    ":",
    "@",
    ",",
    ".",
    "-",
    "+",
    "e",
    "E",
    "0",
    "1",
    "7",
    "0.1",
    "1e308",
    "1e-9",
    "nan",
    "inf",
    "=",
    "->",
    " ",
    "EpaController",
    "EpaPlant",
    ".r",
    ".y",
    "u",
    "[1]",
    "gauss-seidel",
    "jacobi",
    "PP",
    "ffidz",
    "stop",
    "late",
    "dup",
    "coulomb_friction",
    "dead_time",
    "load_change",
    "end_stop",
    "upper",
    "é",
    "\t",
    "\u{0}",
];

/// Effect names as `--effect` takes them: the vocabulary, the sensor-side play, and a wrong one.
fn effect_name(rng: &mut ChaCha8Rng) -> &'static str {
    let extra = ["sensor_backlash", "bogus"];
    let i = rng.gen_range(0..VOCABULARY.len() + extra.len());
    VOCABULARY.get(i).copied().unwrap_or_else(|| extra[i - VOCABULARY.len()])
}
const NUMBERS: [&str; 12] = ["0", "1", "-1", "0.02", "3", "40", "0.5", "1e308", "-1e308", "1e-9", "nan", "x"];

/// Random tokens, or (a third of the time) a template of a grammar filled with random numbers,
/// so that valid and nearly valid text both come often.
fn random_text(rng: &mut ChaCha8Rng) -> String {
    let mut num = || NUMBERS[rng.gen_range(0..NUMBERS.len())];
    let (n1, n2, n3, n4) = (num(), num(), num(), num());
    if rng.gen_bool(1.0 / 3.0) {
        return match rng.gen_range(0..5) {
            0 => format!("{}={n1}", effect_name(rng)),
            1 => format!("load_change={n1}:{n2}"),
            2 => format!("end_stop={n1}:{}:{n2}", ["upper", "lower", "middle"][rng.gen_range(0..3)]),
            3 => format!("{n1}@{n2},{n3}@{n4}"),
            _ => format!("{}:{n1},{n2}@{n3}", ["step", "steps", "const"][rng.gen_range(0..3)]),
        };
    }
    (0..rng.gen_range(0..8)).map(|_| TOKENS[rng.gen_range(0..TOKENS.len())]).collect()
}

fn no_panic<T>(what: &str, text: &str, f: impl FnOnce() -> T) -> T {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|_| panic!("{what} panicked on {text:?}"))
}

#[test]
fn random_command_line_text_is_parsed_or_refused_never_a_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let times = [0.0, 0.3, 1.0, 2.5, 1e6];
    let mut accepted = [0usize; 3];
    for _ in 0..20_000 {
        let text = random_text(&mut rng);
        let t = text.as_str();
        no_panic("VarPath", t, || t.parse::<VarPath>().is_ok());
        no_panic("Connection", t, || t.parse::<Connection>().is_ok());
        no_panic("Scheme", t, || t.parse::<Scheme>().is_ok());
        no_panic("Mode", t, || t.parse::<Mode>().is_ok());
        no_panic("Injection", t, || t.parse::<Injection>().is_ok());
        if let Ok(signal) = no_panic("Signal", t, || t.parse::<Signal>()) {
            accepted[0] += 1;
            let mut c = signal.cursor();
            for &time in &times {
                let v = c.value(time);
                assert!(v.is_finite(), "signal {t:?} at {time} s = {v}");
            }
        }
        for profile in [
            no_panic("Profile::parse_steps", t, || Profile::parse_steps(t)),
            no_panic("Profile::parse_file_text", t, || Profile::parse_file_text(t, "profile.csv")),
        ]
        .into_iter()
        .flatten()
        {
            accepted[1] += 1;
            assert!(profile.points().windows(2).all(|w| w[1].0 > w[0].0), "profile {t:?}");
            assert!(times.iter().all(|&time| profile.at(time).is_finite()), "profile {t:?}");
        }
        let mut effects = Effects::none();
        if no_panic("Effects::parse_assignment", t, || effects.parse_assignment(t)).is_ok() {
            accepted[2] += 1;
            let cfg = RigConfig::default();
            if let Ok(mut rig) = no_panic("Rig::new", t, || Rig::new(&cfg, &effects, 1)) {
                for k in 0..20 {
                    rig.step(if k < 10 { 3.0 } else { -3.0 });
                    assert!(rig.output().is_finite(), "rig with {t:?}: y = {}", rig.output());
                }
            }
        }
    }
    // Some random text is valid in each grammar whose results are checked above.
    assert!(accepted.iter().all(|&n| n > 0), "accepted (signal, profile, effect): {accepted:?}");
}
