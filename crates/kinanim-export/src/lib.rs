//! Animation export: the skeleton and motion the animation software needs.
//!
//! - [`skeleton`] (from `kinanim-skeleton`): a planar chain skeleton and its per-frame motion
//!   from kinematics, with forward kinematics, and the ball's path for an animation.
//! - [`bvh`]: BVH (HIERARCHY + MOTION) writer and reader.
//! - [`asf`]: Acclaim ASF + AMC writer and reader.
//! - [`gltf`]: glTF 2.0 binary (.glb) with a skinned arm mesh, the ball, the target and markers.
//!
//! Files are metres, Y up, right-handed, motion in the XY plane, viewer on +Z, at the trial's
//! frame rate; the rest pose is frame 1 (the first complete frame).

pub mod asf;
pub mod bvh;
pub mod gltf;

pub use gltf::{to_glb, GlbOptions, GltfError, Layout};
// The character, its skeleton and the palette live below the writers and the renderer.
pub use kinanim_skeleton::skeleton::{
    ball_track, chain_markers, from_kinematics, hold, quaternion, BallDepth, Joint, Motion, Skeleton, SkeletonError,
};
pub use kinanim_skeleton::{palette, skeleton, Character, CharacterError};
