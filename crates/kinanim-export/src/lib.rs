//! Animation export: the skeleton and motion the animation software needs.
//!
//! - [`skeleton`]: a planar chain skeleton and its per-frame motion from kinematics, with
//!   forward kinematics, and the ball's path for an animation.
//! - [`bvh`]: BVH (HIERARCHY + MOTION) writer and reader.
//! - [`asf`]: Acclaim ASF + AMC writer and reader.
//! - [`gltf`]: glTF 2.0 binary (.glb) with a skinned arm mesh, the ball, the target and markers.
//!
//! Files are metres, Y up, right-handed, motion in the XY plane, viewer on +Z, at the trial's
//! frame rate; the rest pose is frame 1 (the first complete frame).

pub mod asf;
pub mod bvh;
pub mod gltf;
pub mod skeleton;

pub use gltf::{to_glb, GlbOptions, GltfError, Layout};
pub use skeleton::{ball_track, chain_markers, from_kinematics, Joint, Motion, Skeleton, SkeletonError};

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
