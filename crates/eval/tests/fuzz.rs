//! Fuzz suite: every parser that reads a user's bytes — scenario, pipeline config,
//! tracker config, PCD — is fed mutations of the bundled files (bytes flipped, ranges cut
//! or doubled, numbers replaced by `NaN`, `1e308`, `-1`, `0`, huge integers, fractions,
//! brackets and quotes inserted, the text truncated). Each must return `Ok` or a clear
//! error that names the file, never panic, never take long. Accepted scenarios must also
//! compile into a simulator and size their output.
//!
//! `DSGRID_FUZZ_CASES=N` sets the cases per parser (default 128, seconds in CI); a longer
//! run: `DSGRID_FUZZ_CASES=20000 cargo test --release -p dsgrid-eval --test fuzz`.

use std::time::{Duration, Instant};

use dsgrid_eval::drive::tracking::TrackingConfig;
use dsgrid_fusion::PipelineConfig;
use dsgrid_sim::{PcdCloud, Scenario, Simulator};
use proptest::prelude::*;

const TOKENS: &[&str] = &[
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "-1",
    "0",
    "1e12",
    "3e38",
    "18446744073709551616",
    "7.5",
    "(",
    ")",
    "[",
    "]",
    ",",
    "\"",
    ":",
    "\u{feff}",
    "Some(",
    "None",
    "//",
    "/*",
    "\0",
    "\u{ff}",
    "../",
    "a/b",
    "99999",
    "1e-300",
];

/// One mutation: (kind, position as a fraction of the length, a parameter).
type Op = (u8, f64, usize);

fn cases() -> u32 {
    std::env::var("DSGRID_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(128)
}

/// The fuzz seed: fixed, so CI runs the same cases every time; `DSGRID_FUZZ_SEED=N` runs
/// another set.
fn seed() -> proptest::test_runner::RngSeed {
    proptest::test_runner::RngSeed::Fixed(
        std::env::var("DSGRID_FUZZ_SEED")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(0x5eed),
    )
}

fn mutate(base: &[u8], ops: &[Op]) -> Vec<u8> {
    let mut b = base.to_vec();
    for &(kind, at, k) in ops {
        let i = ((b.len() as f64) * at) as usize;
        let i = i.min(b.len());
        let token = TOKENS[k % TOKENS.len()].as_bytes();
        match kind % 6 {
            0 if i < b.len() => b[i] ^= (k as u8) | 1,
            1 => {
                let end = (i + k % 17).min(b.len());
                b.drain(i..end);
            }
            2 => {
                b.splice(i..i, token.iter().copied());
            }
            3 => {
                // Replace the next number with a token.
                if let Some(s) = b[i..].iter().position(|c| c.is_ascii_digit()) {
                    let s = i + s;
                    let e = s + b[s..]
                        .iter()
                        .position(|c| !(c.is_ascii_digit() || *c == b'.' || *c == b'e'))
                        .unwrap_or(b.len() - s);
                    b.splice(s..e, token.iter().copied());
                }
            }
            4 => b.truncate(i),
            _ => {
                let end = (i + k % 64).min(b.len());
                let piece = b[i..end].to_vec();
                b.splice(i..i, piece);
            }
        }
    }
    b
}

fn ops() -> impl Strategy<Value = Vec<Op>> {
    prop::collection::vec((0u8..6, 0.0f64..1.0, 0usize..10_000), 1..6)
}

/// Runs `f` and checks it is quick.
fn quick<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let start = Instant::now();
    let v = f();
    assert!(
        start.elapsed() < Duration::from_secs(10),
        "{what} took {:?}",
        start.elapsed()
    );
    v
}

const SCENARIOS: &[&str] = &[
    include_str!("../../../scenarios/urban_static.ron"),
    include_str!("../../../scenarios/pedestrians.ron"),
    include_str!("../../../scenarios/roll_turn.ron"),
    include_str!("../../../scenarios/crossing.ron"),
];

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), rng_seed: seed(), ..ProptestConfig::default() })]

    #[test]
    fn scenarios(which in 0usize..SCENARIOS.len(), ops in ops()) {
        let bytes = mutate(SCENARIOS[which].as_bytes(), &ops);
        match quick("Scenario::from_bytes", || Scenario::from_bytes(&bytes, "fuzz.ron")) {
            Ok(s) => {
                let sim = quick("Simulator::new", || Simulator::new(&s));
                prop_assert_eq!(sim.frame_count(), s.frame_count());
                let all = dsgrid_sim::export::Formats::parse("pcd,pcap,kitti,mcap").unwrap();
                let _ = dsgrid_sim::export::estimated_bytes_of(&s, &all);
            }
            Err(e) => {
                let m = e.to_string();
                prop_assert!(m.starts_with("fuzz.ron") && m.len() > 12, "{}", m);
            }
        }
    }

    #[test]
    fn pipeline_configs(ops in ops()) {
        let bytes = mutate(include_bytes!("../../../configs/thesis.ron"), &ops);
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = quick("PipelineConfig", || PipelineConfig::from_str(&text, "fuzz.ron")) {
            let m = e.to_string();
            prop_assert!(m.starts_with("fuzz.ron") && m.len() > 12, "{}", m);
        }
    }

    #[test]
    fn tracker_configs(which in 0usize..3, ops in ops()) {
        let base = dsgrid_eval::drive::tracking::BUNDLED_CONFIGS[which].1;
        let bytes = mutate(base.as_bytes(), &ops);
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = quick("TrackingConfig", || TrackingConfig::from_str(&text, "fuzz.ron")) {
            let m = e.to_string();
            prop_assert!(m.starts_with("fuzz.ron") && m.len() > 12, "{}", m);
        }
    }

    #[test]
    fn pcd_clouds(ascii in any::<bool>(), ops in ops()) {
        let base = if ascii {
            b"# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity ring time\nSIZE 4 4 4 4 2 4\nTYPE F F F F U F\nCOUNT 1 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\nVIEWPOINT 1 2 3 1 0 0 0\nPOINTS 2\nDATA ascii\n1.5 -2 0.25 7 3 0.01\n4 5 6 255 15 0.09\n".to_vec()
        } else {
            let sim = Simulator::new(&Scenario::from_bytes(SCENARIOS[0].as_bytes(), "u.ron").unwrap());
            let frame = sim.frame(0);
            let mut cloud = PcdCloud::from_scan(&frame.scans[0]);
            cloud.points.truncate(50);
            cloud.encode()
        };
        let bytes = mutate(&base, &ops);
        if let Ok(c) = quick("PcdCloud::decode", || PcdCloud::decode(&bytes)) {
            prop_assert!(c.points.len() <= bytes.len());
        }
    }
}

/// Headers that claim more than the data holds are refused without allocating for them.
#[test]
fn pcd_headers_cannot_claim_memory() {
    for header in [
        "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 0 0 0\nWIDTH 4000000000000\nHEIGHT 1\nPOINTS 4000000000000\nDATA binary\n",
        "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 18446744073709551615\nHEIGHT 1\nPOINTS 18446744073709551615\nDATA binary\n",
        "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4000000000000\nHEIGHT 1\nPOINTS 4000000000000\nDATA ascii\n1 2 3\n",
    ] {
        let e = quick("decode", || PcdCloud::decode(header.as_bytes())).unwrap_err();
        assert!(!e.is_empty());
    }
}
