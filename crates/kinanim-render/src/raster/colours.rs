//! The scene's colours (the trials' hues come from `kinanim_skeleton::palette`).
#![allow(unused_imports)]

use super::*;

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// The ball: opaque, the same in every trial.
pub const BALL_COLOR: Rgb = [0xff, 0x7f, 0x0e];
/// The ball's outline.
pub const BALL_EDGE_COLOR: Rgb = [0x9a, 0x45, 0x00];
/// The sky (the background above the floor).
pub const SKY_COLOR: Rgb = [0xee, 0xf3, 0xf8];
/// The ground below the floor line.
pub const GROUND_COLOR: Rgb = [0xe4, 0xdf, 0xd3];
/// The floor line, y = 0.
pub const FLOOR_COLOR: Rgb = [0x55, 0x4e, 0x44];
/// The target's wall.
pub const WALL_COLOR: Rgb = [0xcc, 0xc5, 0xb8];
/// The wall's face, the plane the ball crosses.
pub const WALL_EDGE_COLOR: Rgb = [0x7c, 0x72, 0x64];
/// The target's extent and centre.
pub const TARGET_COLOR: Rgb = [0xb0, 0x10, 0x30];
/// Labels and the scale bar.
pub const TEXT_COLOR: Rgb = [0x22, 0x22, 0x22];
/// Marker dots' fill.
pub const MARKER_COLOR: Rgb = [0xff, 0xff, 0xff];

/// The hues trials and blocks take (see [`kinanim_skeleton::palette`]: one palette for every
/// picture and file).
pub const PALETTE: [Rgb; 9] = kinanim_skeleton::palette::HUES;

/// The ball's radius in the picture, metres (at least 4 px at 360 px high).
pub use crate::scene::BALL_RADIUS_M;
