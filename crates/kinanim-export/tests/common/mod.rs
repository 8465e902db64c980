//! Shared by the export tests: a noiseless synthetic throw as a [`Character`], and its
//! forward kinematics.
#![allow(dead_code)]

use kinanim_export::{ball_track, from_kinematics, Character};
use kinanim_kinematics::{analyze, Model, Options};

/// Trial `k` (0-based) of a noiseless synthetic session, ready to export.
pub fn noiseless_character(k: usize) -> (Character, kinanim_synth::TrialTruth) {
    let spec = kinanim_synth::SessionSpec { trials: k + 1, noise_mm: 0.0, ..Default::default() };
    let (throws, truth) = kinanim_synth::session(&spec);
    let trial = &throws[k].trial;
    let kin = analyze(trial, &Model::arm5(), &Options::default()).unwrap();
    let (skeleton, motion) = from_kinematics(&kin, trial.sample_rate_hz).unwrap();
    let tt = truth.trials[k].clone();
    let r = (tt.release_frame - 1) as usize;
    let release =
        kinanim_ball::ReleaseState { position_m: tt.release_position_m, velocity_m_per_s: tt.release_velocity_m_per_s };
    let tracked: Vec<[f64; 2]> = trial.marker("ball").unwrap().positions_m.iter().map(|p| [p[0], p[1]]).collect();
    let finger = kin.points_m.last().unwrap();
    let ball =
        ball_track(finger, Some(&tracked), r, &release, trial.sample_rate_hz, Some(&kinanim_ball::Target::default()));
    let markers_m = kinanim_export::chain_markers(&kin, &skeleton);
    let character = Character {
        name: format!("trial_{:03}", k + 1),
        skeleton,
        motion,
        ball_m: Some(ball),
        release_index: Some(r),
        markers_m,
    };
    (character, tt)
}

/// Every joint's world position per frame by kinanim's forward kinematics: `[frame][joint]`.
pub fn forward_kinematics(c: &Character) -> Vec<Vec<[f64; 3]>> {
    (0..c.motion.n_frames()).map(|i| c.skeleton.world_positions(&c.motion, i)).collect()
}
