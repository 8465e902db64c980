//! The character every picture and file shows, below the writers (kinanim-export) and the
//! renderer (kinanim-render): a chain skeleton with its motion from the kinematics, the ball's
//! path, the model's markers, the body's proportions, and the one palette of trial colours.

pub mod body;
pub mod palette;
pub mod skeleton;

pub use skeleton::{
    ball_track, chain_markers, from_kinematics, near, quaternion, BallDepth, Joint, Motion, Skeleton, SkeletonError,
};

/// One character to export: a skeleton, its motion, and what goes with it.
#[derive(Clone, Debug)]
pub struct Character {
    /// A label for the character (the trial's file stem).
    pub name: String,
    pub skeleton: Skeleton,
    pub motion: Motion,
    /// The ball's position per frame (see [`ball_track`]), when there is a release.
    pub ball_m: Option<Vec<[f64; 3]>>,
    /// The release frame index, when known.
    pub release_index: Option<usize>,
    /// The model's markers as analysed, per frame (NaN where missing), for marker spheres.
    pub markers_m: Vec<(String, Vec<[f64; 3]>)>,
}

/// A [`Character`] the writers cannot use (built by hand with parts that disagree).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CharacterError {
    #[error("character {name:?} has {joints} joint(s); a skeleton needs at least 2")]
    TooFewJoints { name: String, joints: usize },
    #[error("character {name:?}: {rotations} rotation series for {joints} joints (expected {expected})")]
    Rotations { name: String, rotations: usize, joints: usize, expected: usize },
    #[error("character {name:?}: a rotation series has {found} frames, the root {frames}")]
    Frames { name: String, found: usize, frames: usize },
    #[error("character {name:?}: a 3-D rotation is not a unit quaternion")]
    NotUnit { name: String },
    #[error("character {name:?} moves in space: {format} is written for planar motion here (give bvh or glb)")]
    PlanarOnly { name: String, format: &'static str },
    #[error("character {name:?}: sample rate {sample_rate_hz} Hz is not a positive number")]
    SampleRate { name: String, sample_rate_hz: f64 },
}

impl Character {
    /// Checks what every writer relies on: at least two joints, one rotation series per joint
    /// but the last, every series as long as the root's, a positive rate.
    pub fn check(&self) -> Result<(), CharacterError> {
        let name = self.name.clone();
        let joints = self.skeleton.joints.len();
        if joints < 2 {
            return Err(CharacterError::TooFewJoints { name, joints });
        }
        let rotations = self.motion.rotation_rad.len();
        if rotations != joints - 1 {
            return Err(CharacterError::Rotations { name, rotations, joints, expected: joints - 1 });
        }
        let frames = self.motion.n_frames();
        if let Some(r) = self.motion.rotation_rad.iter().find(|r| r.len() != frames) {
            return Err(CharacterError::Frames { name, found: r.len(), frames });
        }
        if let Some(r3) = &self.motion.rotation_3d {
            if r3.len() != joints - 1 {
                return Err(CharacterError::Rotations { name, rotations: r3.len(), joints, expected: joints - 1 });
            }
            if let Some(r) = r3.iter().find(|r| r.len() != frames) {
                return Err(CharacterError::Frames { name, found: r.len(), frames });
            }
            if r3.iter().flatten().any(|q| {
                let n2: f64 = q.iter().map(|c| c * c).sum();
                !((n2 - 1.0).abs() < 1e-6)
            }) {
                return Err(CharacterError::NotUnit { name });
            }
        }
        let rate = self.motion.sample_rate_hz;
        if !(rate.is_finite() && rate > 0.0) {
            return Err(CharacterError::SampleRate { name, sample_rate_hz: rate });
        }
        Ok(())
    }
}
