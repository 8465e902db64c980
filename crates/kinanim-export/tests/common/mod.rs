//! Shared by the export tests: a noiseless synthetic throw as a [`Character`], made by kinanim's
//! own pipeline (the library the program uses), and its forward kinematics.
#![allow(dead_code)]

use kinanim_export::Character;

/// Trial `k` (0-based) of a noiseless synthetic session, ready to export, with its truth.
pub fn noiseless_character(k: usize) -> (Character, kinanim_synth::TrialTruth) {
    let spec = kinanim_synth::SessionSpec { trials: k + 1, noise_mm: 0.0, ..Default::default() };
    let (throws, truth) = kinanim_synth::session(&spec);
    let a = kinanim_pipeline::session::analyze_throws(&throws[k..=k], &Default::default()).unwrap();
    (a[0].character().unwrap(), truth.trials[k].clone())
}

/// Every joint's world position per frame by kinanim's forward kinematics: `[frame][joint]`.
pub fn forward_kinematics(c: &Character) -> Vec<Vec<[f64; 3]>> {
    (0..c.motion.n_frames()).map(|i| c.skeleton.world_positions(&c.motion, i)).collect()
}
