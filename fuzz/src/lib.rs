//! Invariant checks shared by the fuzz targets. A broken invariant panics, which libFuzzer
//! reports as a crash with the input that caused it.

use kinanim_core::{Provenance, Trial};
use kinanim_io::ReadOptions;

/// The options a run reads with, chosen by the input's length so that the fuzzer reaches the
/// option paths (given rate, given units) without a byte of the input being spent on them:
/// 0 none, 1 a given rate, 2 a given rate and unit.
pub fn options_for(data: &[u8]) -> ReadOptions {
    match data.len() % 3 {
        0 => ReadOptions::default(),
        1 => ReadOptions { rate_hz: Some(100.0), units: None },
        _ => ReadOptions { rate_hz: Some(60.0), units: Some(kinanim_core::LengthUnit::Millimetre) },
    }
}

/// What every trial a reader returns must satisfy: [`Trial::check`], positions finite or NaN
/// (a missing sample is `[NaN; 3]`, provenance `Missing`), analog channels consistent.
pub fn check_trial(what: &str, trial: &Trial) {
    if let Err(e) = trial.check() {
        panic!("{what}: Trial::check failed: {e}");
    }
    for m in &trial.markers {
        for (i, p) in m.positions_m.iter().enumerate() {
            if p.iter().any(|c| c.is_infinite()) {
                panic!("{what}: marker {:?} frame {i} has an infinite coordinate {p:?}", m.name);
            }
            let missing = p.iter().any(|c| c.is_nan());
            if missing && !p.iter().all(|c| c.is_nan()) {
                panic!("{what}: marker {:?} frame {i} is partly missing {p:?}", m.name);
            }
            if missing != (m.provenance[i] == Provenance::Missing) {
                panic!("{what}: marker {:?} frame {i}: provenance {:?} for {p:?}", m.name, m.provenance[i]);
            }
        }
    }
    if let Some(a) = &trial.analog {
        assert_eq!(a.labels.len(), a.channels.len(), "{what}: analog labels per channel");
        assert_eq!(a.units.len(), a.channels.len(), "{what}: analog units per channel");
        if let Some(first) = a.channels.first() {
            assert!(a.channels.iter().all(|c| c.len() == first.len()), "{what}: analog channels differ in length");
        }
    }
}
