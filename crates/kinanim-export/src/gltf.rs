//! glTF 2.0 binary (.glb): a skinned arm mesh on the skeleton, the ball, the target and markers.
//!
//! glTF's frame is kinanim's (metres, Y up, right-handed, +Z toward the viewer): no axis
//! conversion. Per character:
//!
//! - One joint node per skeleton joint, parented as the chain. The root joint's translation is
//!   the rest root position, every other joint's its rest offset; rotations are identity at rest.
//!   The end joint (the last marker) is a joint node too, so an importer puts every marker exactly
//!   on a joint. Joint nodes carry the marker names (`hip`, …), prefixed with the character's name
//!   when several characters' nodes are in the file (`trial_001/hip`).
//! - A skin over those joints, its inverse bind matrices the inverses of the joints' global rest
//!   transforms, and a skinned mesh (node `<prefix>arm`, a root node without transform): one
//!   tapered capsule per segment (the convex hull of a sphere at each end, radius tapering from
//!   the proximal to the distal joint), built in the rest pose in world coordinates. Each capsule
//!   follows the joint that rotates its segment; across each inner joint the weights blend
//!   (smoothstep) to the neighbouring joint within ±[`BLEND_FRACTION`] of the joint's radius.
//!   Because the caps are spheres about the joints, a bent joint stays closed with a narrow blend.
//! - The ball: a sphere on node `<prefix>ball`, its translation keyed from
//!   [`Character::ball_m`]; optional marker spheres (`<prefix>marker_<name>`) keyed from
//!   [`Character::markers_m`] (a missing sample holds the last value).
//! - Optionally the target: node `target`, a 0.5 m square in the target's plane (a wall at
//!   x = target x centred at height y, or a floor at y = target y centred at x).
//!
//! Animation: one key per frame at t = i / sample rate (the first sample at t = 0), LINEAR: the
//! root joint's translation and every non-end joint's rotation (about +Z), the ball's and the
//! markers' translations. [`Layout`] decides how several characters share a file.

use gltf_json as json;
use json::accessor::{ComponentType, GenericComponentType, Type};
use json::animation::{Channel, Interpolation, Property, Sampler};
use json::validation::{Checked::Valid, USize64};
use json::{Accessor, Animation, Index, Node};

use crate::skeleton::hold;
use crate::Character;

/// How several characters share one file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Layout {
    /// One character in the file: the first character's skeleton, mesh, ball and markers; one
    /// animation clip per character, named after it. Clip k drives skeleton 0 with character k's
    /// root positions and segment angles: character k's rotations, corrected by the difference
    /// between the two skeletons' rest directions, so each segment points where character k's
    /// does (with equal segment lengths the joints land exactly on character k's). The ball and
    /// the marker nodes (matched by name) follow character k too. Every character needs the same
    /// joint names.
    #[default]
    Clips,
    /// Every character with its own skeleton, mesh, ball and markers at its own positions; one
    /// animation with every channel.
    Overlay,
    /// Like [`Layout::Overlay`], but character k's joints, ball and markers sit under a lane node
    /// translated by (0, 0, k · [`GlbOptions::lane_spacing_m`]). The target spans every lane.
    SideBySide,
}

impl std::str::FromStr for Layout {
    type Err = String;
    /// `clips`, `overlay` or `side-by-side`.
    fn from_str(s: &str) -> Result<Layout, String> {
        match s.to_ascii_lowercase().as_str() {
            "clips" => Ok(Layout::Clips),
            "overlay" => Ok(Layout::Overlay),
            "side-by-side" => Ok(Layout::SideBySide),
            _ => Err(format!("{s:?}: expected clips, overlay or side-by-side")),
        }
    }
}

/// What goes into the file.
#[derive(Clone, Debug, PartialEq)]
pub struct GlbOptions {
    pub layout: Layout,
    /// Marker spheres, one node per marker.
    pub markers: bool,
    /// The target to draw, if any.
    pub target: Option<kinanim_ball::Target>,
    /// [`Layout::SideBySide`]: the distance between lanes along +Z, metres.
    pub lane_spacing_m: f64,
}

impl Default for GlbOptions {
    fn default() -> Self {
        GlbOptions { layout: Layout::Clips, markers: false, target: None, lane_spacing_m: 0.8 }
    }
}

/// Why a file cannot be written.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GltfError {
    #[error("no characters to export")]
    NoCharacters,
    #[error("character `{character}`: no frames")]
    NoFrames { character: String },
    #[error("character `{character}`: the sample rate {sample_rate_hz} Hz is not positive and finite")]
    SampleRate { character: String, sample_rate_hz: f64 },
    #[error("character `{character}`: the skeleton has {joints} joints, at least 2 are needed")]
    TooFewJoints { character: String, joints: usize },
    #[error("character `{character}`: the skeleton has {joints} joints, at most 65536 can be skinned")]
    TooManyJoints { character: String, joints: usize },
    #[error("character `{character}`: {what} has {found} entries, {expected} expected")]
    Length { character: String, what: String, found: usize, expected: usize },
    #[error("character `{character}`: {what} is not finite")]
    NonFinite { character: String, what: String },
    #[error("character `{character}`: the segment ending at joint `{joint}` has zero length")]
    DegenerateSegment { character: String, joint: String },
    #[error(
        "character `{character}`: its skeleton ({found}) differs from the first character's ({expected}); \
         Layout::Clips needs the same joints"
    )]
    MismatchedSkeleton { character: String, expected: String, found: String },
    #[error("the lane spacing {0} m is not finite")]
    LaneSpacing(f64),
    #[error("the file would exceed the GLB size limit of 4 GiB")]
    TooLarge,
    #[error("JSON serialisation failed: {0}")]
    Json(String),
}

/// The blend half-width across an inner joint, as a fraction of the joint's capsule radius.
pub const BLEND_FRACTION: f64 = 0.3;
/// The ball sphere's radius, metres.
pub const BALL_RADIUS_M: f64 = 0.035;
/// A marker sphere's radius, metres.
pub const MARKER_RADIUS_M: f64 = 0.012;
/// The target square's side, metres.
pub const TARGET_SIZE_M: f64 = 0.5;

const CAPSULE_SIDES: usize = 20;
const CAP_RINGS: usize = 8;
/// Past this many segments a body mesh is drawn coarser (8 sides, 3 cap rings), so a
/// 20 000-segment chain stays a few hundred MB, not several GB.
const DETAILED_SEGMENTS: usize = 64;
const SPHERE_SIDES: usize = 16;
const SPHERE_RINGS: usize = 8;

/// The .glb bytes of `characters` (see the module documentation and [`Layout`]). The same input
/// gives the same bytes.
pub fn to_glb(characters: &[Character], options: &GlbOptions) -> Result<Vec<u8>, GltfError> {
    let first = characters.first().ok_or(GltfError::NoCharacters)?;
    for c in characters {
        check(c)?;
    }
    if !options.lane_spacing_m.is_finite() {
        return Err(GltfError::LaneSpacing(options.lane_spacing_m));
    }
    if options.layout == Layout::Clips {
        let names = |c: &Character| c.skeleton.joints.iter().map(|j| j.name.clone()).collect::<Vec<_>>().join(", ");
        let expected = names(first);
        for c in &characters[1..] {
            let found = names(c);
            if found != expected {
                return Err(GltfError::MismatchedSkeleton { character: c.name.clone(), expected, found });
            }
        }
    }

    let mut b = Builder::default();
    let mut scene_nodes: Vec<Index<Node>> = Vec::new();
    let layout_name = match options.layout {
        Layout::Clips => "clips",
        Layout::Overlay => "overlay",
        Layout::SideBySide => "side_by_side",
    };

    match options.layout {
        Layout::Clips => {
            let rig = add_character(&mut b, characters, 0, "", [0.0; 3], options, &mut scene_nodes);
            let rest_angles = segment_angles(first);
            let in_space = characters.iter().any(|c| c.motion.rotation_3d.is_some());
            let d0 = if in_space { rest_directions(first) } else { Vec::new() };
            for c in characters {
                let corrections = if in_space {
                    // Each segment's rest direction, skeleton 0's turned onto character k's.
                    Corrections::Space(
                        rest_directions(c).iter().zip(&d0).map(|(d, d0)| crate::skeleton::swing(d0, d)).collect(),
                    )
                } else {
                    let angles = segment_angles(c);
                    // The offset of each segment's absolute angle, skeleton 0 vs character k.
                    let d: Vec<f64> = angles.iter().zip(&rest_angles).map(|(a, a0)| wrap_angle(a - a0)).collect();
                    Corrections::Plane((0..d.len()).map(|j| d[j] - if j == 0 { 0.0 } else { d[j - 1] }).collect())
                };
                let mut animation = new_animation(&c.name, animation_extras(&[c])?);
                add_channels(&mut b, &mut animation, c, &rig, &corrections, options.markers);
                b.root.animations.push(animation);
            }
        }
        Layout::Overlay | Layout::SideBySide => {
            let several = characters.len() > 1;
            let mut rigs = Vec::with_capacity(characters.len());
            for (k, c) in characters.iter().enumerate() {
                let prefix = if several { format!("{}/", c.name) } else { String::new() };
                let lane = if options.layout == Layout::SideBySide {
                    [0.0, 0.0, k as f64 * options.lane_spacing_m]
                } else {
                    [0.0; 3]
                };
                rigs.push(add_character(&mut b, characters, k, &prefix, lane, options, &mut scene_nodes));
            }
            let name = if several { layout_name.to_string() } else { first.name.clone() };
            let all: Vec<&Character> = characters.iter().collect();
            let mut animation = new_animation(&name, animation_extras(&all)?);
            for (c, rig) in characters.iter().zip(&rigs) {
                let zeros = Corrections::Plane(vec![0.0; c.skeleton.joints.len() - 1]);
                add_channels(&mut b, &mut animation, c, rig, &zeros, options.markers);
            }
            b.root.animations.push(animation);
        }
    }

    if let Some(target) = &options.target {
        let lanes = if options.layout == Layout::SideBySide { characters.len() } else { 1 };
        let far = (lanes.saturating_sub(1)) as f64 * options.lane_spacing_m;
        let node = add_target(&mut b, target, far.min(0.0), far.max(0.0));
        scene_nodes.push(node);
    }

    let rates: Vec<f64> = characters.iter().map(|c| c.motion.sample_rate_hz).collect();
    let names: Vec<&str> = characters.iter().map(|c| c.name.as_str()).collect();
    // glTF has no frame rate and importers use their scene's: say it (one rate when all agree).
    let sample_rate_hz = rates.first().copied().filter(|r| rates.iter().all(|x| x == r));
    let extras = serde_json::json!({
        "sample_rate_hz": sample_rate_hz,
        "units": "metres",
        "up": "+Y",
        "viewer": "+Z",
        "handedness": "right",
        "motionPlane": "XY",
        "rotations": "about +Z, counterclockwise seen from the viewer",
        "layout": layout_name,
        "characters": names,
        "frameRatesHz": rates,
        "frameTime": "sample i at t = i / frame rate",
    });
    b.root.asset = json::Asset { generator: Some("kinanim".to_string()), extras: raw(&extras)?, ..Default::default() };
    b.root.scenes.push(json::Scene {
        extensions: None,
        extras: None,
        name: Some("kinanim".to_string()),
        nodes: scene_nodes,
    });
    b.root.scene = Some(Index::new(0));
    b.finish()
}

/// Checks what the file needs of a character.
fn check(c: &Character) -> Result<(), GltfError> {
    let character = || c.name.clone();
    let joints = c.skeleton.joints.len();
    if joints < 2 {
        return Err(GltfError::TooFewJoints { character: character(), joints });
    }
    if joints > 65536 {
        return Err(GltfError::TooManyJoints { character: character(), joints });
    }
    let n = c.motion.n_frames();
    if n == 0 {
        return Err(GltfError::NoFrames { character: character() });
    }
    let rate = c.motion.sample_rate_hz;
    if !(rate.is_finite() && rate > 0.0) {
        return Err(GltfError::SampleRate { character: character(), sample_rate_hz: rate });
    }
    let length = |what: &str, found: usize, expected: usize| {
        if found == expected {
            Ok(())
        } else {
            Err(GltfError::Length { character: character(), what: what.to_string(), found, expected })
        }
    };
    let finite = |what: &str, values: &[f64]| {
        if values.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(GltfError::NonFinite { character: character(), what: what.to_string() })
        }
    };
    length("the rotations", c.motion.rotation_rad.len(), joints - 1)?;
    for (k, r) in c.motion.rotation_rad.iter().enumerate() {
        let what = format!("the rotation of joint `{}`", c.skeleton.joints[k].name);
        length(&what, r.len(), n)?;
        finite(&what, r)?;
    }
    if let Some(r3) = &c.motion.rotation_3d {
        length("the 3-D rotations", r3.len(), joints - 1)?;
        for (k, r) in r3.iter().enumerate() {
            let what = format!("the 3-D rotation of joint `{}`", c.skeleton.joints[k].name);
            length(&what, r.len(), n)?;
            finite(&what, r.as_flattened())?;
            if r.iter().any(|q| !((q.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-6)) {
                return Err(GltfError::NonFinite {
                    character: character(),
                    what: format!("{what} (not a unit quaternion)"),
                });
            }
        }
    }
    finite("the root position", c.motion.root_m.as_flattened())?;
    finite("the rest root position", &c.skeleton.rest_root_m)?;
    for j in &c.skeleton.joints {
        finite(&format!("the rest offset of `{}`", j.name), &j.rest_offset_m)?;
    }
    for j in &c.skeleton.joints[1..] {
        let o = j.rest_offset_m;
        if (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt() < 1e-9 {
            return Err(GltfError::DegenerateSegment { character: character(), joint: j.name.clone() });
        }
    }
    if let Some(ball) = &c.ball_m {
        length("the ball track", ball.len(), n)?;
        finite("the ball track", ball.as_flattened())?;
    }
    for (name, track) in &c.markers_m {
        length(&format!("marker `{name}`"), track.len(), n)?;
    }
    Ok(())
}

/// How a character's rotations are turned onto the rig it drives (the clips layout's rig is
/// the first character's; its rest directions may differ).
enum Corrections {
    /// Planar: each joint's rotation about +Z plus this angle.
    Plane(Vec<f64>),
    /// In space: per segment k the world rotation `C_k` taking the rig's rest direction onto
    /// the character's; the rig's joint rotation is `C_{k−1}⁻¹ · L_k · C_k`.
    Space(Vec<nalgebra::UnitQuaternion<f64>>),
}

/// Each segment's unit direction in the rest pose.
fn rest_directions(c: &Character) -> Vec<nalgebra::Vector3<f64>> {
    c.skeleton.joints[1..]
        .iter()
        .map(|j| nalgebra::Vector3::from(j.rest_offset_m).try_normalize(1e-12).unwrap_or_else(nalgebra::Vector3::x))
        .collect()
}

/// Character `c`'s joint `j` rotations per frame as glTF's `[x, y, z, w]` through the rig's
/// corrections.
fn joint_rotations(c: &Character, j: usize, corrections: &Corrections) -> Vec<f32> {
    let planar = &c.motion.rotation_rad[j];
    match (corrections, &c.motion.rotation_3d) {
        (Corrections::Plane(d), None) => {
            let correction = d.get(j).copied().unwrap_or(0.0);
            planar.iter().flat_map(|r| quat_z(r + correction)).collect()
        }
        (corrections, r3) => {
            let id = nalgebra::UnitQuaternion::identity();
            let (before, after) = match corrections {
                Corrections::Space(cs) => {
                    (if j == 0 { id } else { cs.get(j - 1).copied().unwrap_or(id) }, cs.get(j).copied().unwrap_or(id))
                }
                Corrections::Plane(_) => (id, id),
            };
            let z = nalgebra::Vector3::z_axis();
            let mut last = [0.0f64, 0.0, 0.0, 1.0];
            (0..planar.len())
                .flat_map(|i| {
                    let local = match r3 {
                        Some(r3) => crate::quaternion(r3[j][i]),
                        None => nalgebra::UnitQuaternion::from_axis_angle(&z, planar[i]),
                    };
                    last = crate::skeleton::near(&(before.inverse() * local * after), last);
                    last.map(|v| v as f32)
                })
                .collect()
        }
    }
}

/// Each segment's direction in the rest pose, radians from +X (in the XY plane).
fn segment_angles(c: &Character) -> Vec<f64> {
    c.skeleton.joints[1..].iter().map(|j| j.rest_offset_m[1].atan2(j.rest_offset_m[0])).collect()
}

fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let w = a - two_pi * (a / two_pi).round();
    if w <= -std::f64::consts::PI {
        w + two_pi
    } else {
        w
    }
}

/// The unit quaternion (x, y, z, w) of a rotation by `angle` about +Z.
fn quat_z(angle: f64) -> [f32; 4] {
    let (s, c) = (angle / 2.0).sin_cos();
    [0.0, 0.0, s as f32, c as f32]
}

fn f32x3(p: [f64; 3]) -> [f32; 3] {
    [p[0] as f32, p[1] as f32, p[2] as f32]
}

fn add3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale3(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn norm3(a: [f64; 3]) -> f64 {
    dot3(a, a).sqrt()
}

fn raw(value: &serde_json::Value) -> Result<json::Extras, GltfError> {
    json::extras::RawValue::from_string(value.to_string()).map(Some).map_err(|e| GltfError::Json(e.to_string()))
}

fn animation_extras(characters: &[&Character]) -> Result<json::Extras, GltfError> {
    let list: Vec<serde_json::Value> = characters
        .iter()
        .map(|c| {
            serde_json::json!({
                "character": c.name,
                "sampleRateHz": c.motion.sample_rate_hz,
                "frames": c.motion.n_frames(),
                "restFrameIndex": c.skeleton.rest_frame,
                "releaseFrameIndex": c.release_index,
            })
        })
        .collect();
    raw(&serde_json::json!({ "kinanim": list }))
}

fn new_animation(name: &str, extras: json::Extras) -> Animation {
    Animation { extensions: None, extras, channels: Vec::new(), name: Some(name.to_string()), samplers: Vec::new() }
}

/// The nodes of one character in the file.
struct Rig {
    joints: Vec<Index<Node>>,
    ball: Option<Index<Node>>,
    markers: Vec<(String, Index<Node>)>,
}

/// The materials.
#[derive(Clone, Copy, PartialEq, Eq)]
enum MaterialKind {
    Skin,
    /// Character k's skin, in its trial colour (several characters in one file).
    TrialSkin(usize),
    Ball,
    Target,
    Marker,
}

impl MaterialKind {
    fn material(self) -> json::Material {
        if let MaterialKind::TrialSkin(k) = self {
            // sRGB to the linear factors glTF wants.
            let lin = |c: u8| {
                let v = f64::from(c) / 255.0;
                (if v <= 0.04045 { v / 12.92 } else { ((v + 0.055) / 1.055).powf(2.4) }) as f32
            };
            let [r, g, b] = crate::palette::trial_rgb(k);
            return json::Material {
                name: Some(format!("skin_{}", k + 1)),
                pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                    base_color_factor: json::material::PbrBaseColorFactor([lin(r), lin(g), lin(b), 1.0]),
                    metallic_factor: json::material::StrengthFactor(0.0),
                    roughness_factor: json::material::StrengthFactor(0.6),
                    ..Default::default()
                },
                ..Default::default()
            };
        }
        let (name, color, roughness, double_sided) = match self {
            MaterialKind::Skin | MaterialKind::TrialSkin(_) => ("skin", [0.80, 0.56, 0.43, 1.0], 0.6, false),
            MaterialKind::Ball => ("ball", [1.0, 0.40, 0.04, 1.0], 0.5, false),
            // Flat: seen from both sides.
            MaterialKind::Target => ("target", [0.15, 0.45, 0.85, 1.0], 0.8, true),
            MaterialKind::Marker => ("marker", [0.85, 0.10, 0.55, 1.0], 0.4, false),
        };
        json::Material {
            name: Some(name.to_string()),
            double_sided,
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor(color),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(roughness),
                ..Default::default()
            },
            ..Default::default()
        }
    }
}

/// Adds character `k`'s nodes: the lane (side by side), the joints, the skinned mesh, the ball
/// and the markers; pushes its root nodes onto `scene_nodes`.
fn add_character(
    b: &mut Builder,
    characters: &[Character],
    k: usize,
    prefix: &str,
    lane: [f64; 3],
    options: &GlbOptions,
    scene_nodes: &mut Vec<Index<Node>>,
) -> Rig {
    let c = &characters[k];
    let skeleton = &c.skeleton;
    let several = characters.len() > 1 && options.layout != Layout::Clips;
    // Each character of several under a node of its own (side by side: its lane), so importers
    // make one armature per trial, not one for all.
    let lane_node = if options.layout == Layout::SideBySide || several {
        let node = b.root.push(Node {
            name: Some(if options.layout == Layout::SideBySide { format!("{prefix}lane") } else { c.name.clone() }),
            translation: (options.layout == Layout::SideBySide).then(|| f32x3(lane)),
            ..Default::default()
        });
        scene_nodes.push(node);
        Some(node)
    } else {
        None
    };
    let mut top: Vec<Index<Node>> = Vec::new();

    // Joints, parented as the chain.
    let mut joints: Vec<Index<Node>> = Vec::with_capacity(skeleton.joints.len());
    for (j, joint) in skeleton.joints.iter().enumerate() {
        let translation = if j == 0 { skeleton.rest_root_m } else { joint.rest_offset_m };
        let node = b.root.push(Node {
            name: Some(format!("{prefix}{}", joint.name)),
            translation: Some(f32x3(translation)),
            ..Default::default()
        });
        if let Some(&parent) = joints.last() {
            b.root.nodes[parent.value()].children = Some(vec![node]);
        }
        joints.push(node);
    }
    top.push(joints[0]);

    // The rest pose in world coordinates, as the nodes hold it (f32 translations).
    let mut rest: Vec<[f64; 3]> = Vec::with_capacity(joints.len());
    let mut p = lane.map(|v| v as f32 as f64);
    for (j, joint) in skeleton.joints.iter().enumerate() {
        let t = if j == 0 { skeleton.rest_root_m } else { joint.rest_offset_m };
        p = add3(p, f32x3(t).map(f64::from));
        rest.push(p);
    }

    // The skin and the arm mesh.
    let ibm: Vec<f32> = rest
        .iter()
        .flat_map(|q| {
            let t = f32x3(scale3(*q, -1.0));
            [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, t[0], t[1], t[2], 1.0]
        })
        .collect();
    let ibm_accessor = b.floats(&ibm, Type::Mat4, None, false);
    let skin = b.root.push(json::Skin {
        extensions: None,
        extras: None,
        inverse_bind_matrices: Some(ibm_accessor),
        joints: joints.clone(),
        name: Some(format!("{prefix}skeleton")),
        skeleton: Some(joints[0]),
    });
    let arm = arm_mesh(c, &rest);
    let material = if several { MaterialKind::TrialSkin(k) } else { MaterialKind::Skin };
    // The body mesh is named after the model (`arm5`, `leg` …).
    let body = if skeleton.name.is_empty() { "body".to_string() } else { skeleton.name.clone() };
    let mesh = b.mesh(&format!("{prefix}{body}"), &arm, material, joints.len());
    let arm_node = b.root.push(Node {
        name: Some(format!("{prefix}{body}")),
        mesh: Some(mesh),
        skin: Some(skin),
        ..Default::default()
    });

    // The ball: in the clips layout, present when any clip has one.
    let ball_start = if options.layout == Layout::Clips {
        characters.iter().find_map(|c| c.ball_m.as_ref().map(|ball| ball[c.skeleton.rest_frame.min(ball.len() - 1)]))
    } else {
        c.ball_m.as_ref().map(|ball| ball[c.skeleton.rest_frame.min(ball.len() - 1)])
    };
    let ball = match ball_start {
        Some(start) => {
            let mesh = b.shared_sphere(Shared::Ball);
            let node = b.root.push(Node {
                name: Some(format!("{prefix}ball")),
                mesh: Some(mesh),
                translation: Some(f32x3(start)),
                ..Default::default()
            });
            top.push(node);
            Some(node)
        }
        None => None,
    };

    // Marker spheres.
    let mut markers = Vec::new();
    if options.markers {
        for (name, track) in &c.markers_m {
            let held = hold_track(track);
            let start = held[c.skeleton.rest_frame.min(held.len() - 1)];
            let mesh = b.shared_sphere(Shared::Marker);
            let node = b.root.push(Node {
                name: Some(format!("{prefix}marker_{name}")),
                mesh: Some(mesh),
                translation: Some(f32x3(start)),
                ..Default::default()
            });
            top.push(node);
            markers.push((name.clone(), node));
        }
    }

    match lane_node {
        Some(lane) => b.root.nodes[lane.value()].children = Some(top),
        None => scene_nodes.extend(top),
    }
    // The skinned mesh node: a root node without transform.
    scene_nodes.push(arm_node);
    Rig { joints, ball, markers }
}

/// Holds missing (NaN) samples of a track at the last present value, per coordinate.
fn hold_track(track: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let axes: Vec<Vec<f64>> = (0..3).map(|a| hold(&track.iter().map(|p| p[a]).collect::<Vec<_>>())).collect();
    (0..track.len()).map(|i| [axes[0][i], axes[1][i], axes[2][i]]).collect()
}

/// Adds character `c`'s channels driving `rig` to `animation`; `corrections[j]` is added to
/// joint j's rotation (non-zero when retargeting onto another skeleton).
fn add_channels(
    b: &mut Builder,
    animation: &mut Animation,
    c: &Character,
    rig: &Rig,
    corrections: &Corrections,
    markers: bool,
) {
    let n = c.motion.n_frames();
    let rate = c.motion.sample_rate_hz;
    let times: Vec<f32> = (0..n).map(|i| (i as f64 / rate) as f32).collect();
    let input = b.floats(&times, Type::Scalar, None, true);
    let mut channel = |b: &mut Builder, node: Index<Node>, property: Property, values: Vec<f32>, ty: Type| {
        let output = b.floats(&values, ty, None, false);
        let sampler = Index::push(
            &mut animation.samplers,
            Sampler { extensions: None, extras: None, input, interpolation: Valid(Interpolation::Linear), output },
        );
        animation.channels.push(Channel {
            sampler,
            target: json::animation::Target { extensions: None, extras: None, node, path: Valid(property) },
            extensions: None,
            extras: None,
        });
    };
    let translations = |track: &[[f64; 3]]| track.iter().flat_map(|p| f32x3(*p)).collect::<Vec<f32>>();

    channel(b, rig.joints[0], Property::Translation, translations(&c.motion.root_m), Type::Vec3);
    for j in 0..c.motion.rotation_rad.len() {
        let values = joint_rotations(c, j, corrections);
        channel(b, rig.joints[j], Property::Rotation, values, Type::Vec4);
    }
    if let (Some(node), Some(ball)) = (rig.ball, &c.ball_m) {
        channel(b, node, Property::Translation, translations(ball), Type::Vec3);
    }
    if markers {
        for (name, node) in &rig.markers {
            if let Some((_, track)) = c.markers_m.iter().find(|(m, _)| m == name) {
                channel(b, *node, Property::Translation, translations(&hold_track(track)), Type::Vec3);
            }
        }
    }
}

/// Adds the target node (its mesh in the node's frame, centred on the target); the square spans
/// z ∈ [z0 − size/2, z1 + size/2].
fn add_target(b: &mut Builder, target: &kinanim_ball::Target, z0: f64, z1: f64) -> Index<Node> {
    let h = TARGET_SIZE_M / 2.0;
    let zc = (z0 + z1) / 2.0;
    let (za, zb) = (z0 - zc - h, z1 - zc + h);
    let (positions, normal, centre) = match target.plane {
        // A wall at x = target x, facing the thrower (−X).
        kinanim_ball::TargetPlane::Vertical => {
            ([[0.0, -h, za], [0.0, -h, zb], [0.0, h, zb], [0.0, h, za]], [-1.0, 0.0, 0.0], [target.x_m, target.y_m, zc])
        }
        // A floor at y = target y, facing up.
        kinanim_ball::TargetPlane::Horizontal => {
            ([[-h, 0.0, za], [-h, 0.0, zb], [h, 0.0, zb], [h, 0.0, za]], [0.0, 1.0, 0.0], [target.x_m, target.y_m, zc])
        }
    };
    let data = MeshData {
        positions: positions.to_vec(),
        normals: vec![normal; 4],
        indices: vec![0, 1, 2, 0, 2, 3],
        weights: Vec::new(),
    };
    let mesh = b.mesh("target", &data, MaterialKind::Target, 0);
    b.root.push(Node {
        name: Some("target".to_string()),
        mesh: Some(mesh),
        translation: Some(f32x3(centre)),
        ..Default::default()
    })
}

/// Vertex data of one primitive, f64 until written.
#[derive(Default)]
struct MeshData {
    positions: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
    indices: Vec<u32>,
    /// Per vertex, the joints with non-zero weight (empty for a rigid mesh).
    weights: Vec<Vec<(usize, f64)>>,
}

/// One ring of a surface of revolution: its centre on the axis, its radius, and the normal's
/// axial and radial components (the same all around).
struct Ring {
    centre: [f64; 3],
    radius: f64,
    normal_axial: f64,
    normal_radial: f64,
}

/// An orthonormal frame around `axis`: the axis and two perpendicular directions, e2 = a × e1.
fn axis_frame(axis: [f64; 3]) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let a = scale3(axis, 1.0 / norm3(axis));
    let helper = if a[2].abs() < 0.9 { [0.0, 0.0, 1.0] } else { [1.0, 0.0, 0.0] };
    let e1 = cross3(a, helper);
    let e1 = scale3(e1, 1.0 / norm3(e1));
    let e2 = cross3(a, e1);
    (a, e1, e2)
}

impl MeshData {
    /// Adds a closed surface of revolution about unit axis `a`: a pole (normal −a), the rings in
    /// order along +a, a pole (normal +a); triangles wound counterclockwise seen from outside.
    fn revolve(
        &mut self,
        frame: ([f64; 3], [f64; 3], [f64; 3]),
        start: [f64; 3],
        rings: &[Ring],
        end: [f64; 3],
        sides: usize,
    ) {
        let (a, e1, e2) = frame;
        let base = self.positions.len() as u32;
        self.positions.push(start);
        self.normals.push(scale3(a, -1.0));
        for ring in rings {
            for s in 0..sides {
                let phi = std::f64::consts::TAU * s as f64 / sides as f64;
                let d = add3(scale3(e1, phi.cos()), scale3(e2, phi.sin()));
                self.positions.push(add3(ring.centre, scale3(d, ring.radius)));
                let n = add3(scale3(a, ring.normal_axial), scale3(d, ring.normal_radial));
                self.normals.push(scale3(n, 1.0 / norm3(n)));
            }
        }
        let end_index = self.positions.len() as u32;
        self.positions.push(end);
        self.normals.push(a);
        let sides32 = sides as u32;
        let at = |ring: usize, s: usize| base + 1 + ring as u32 * sides32 + (s % sides) as u32;
        for s in 0..sides {
            self.indices.extend([base, at(0, s + 1), at(0, s)]);
        }
        for r in 0..rings.len().saturating_sub(1) {
            for s in 0..sides {
                let (v00, v01, v11, v10) = (at(r, s), at(r, s + 1), at(r + 1, s + 1), at(r + 1, s));
                self.indices.extend([v00, v01, v11, v00, v11, v10]);
            }
        }
        let last = rings.len().saturating_sub(1);
        for s in 0..sides {
            self.indices.extend([at(last, s), at(last, s + 1), end_index]);
        }
    }
}

/// A UV sphere of `radius` about the origin.
fn sphere(radius: f64) -> MeshData {
    let mut m = MeshData::default();
    let rings: Vec<Ring> = (1..SPHERE_RINGS)
        .map(|j| {
            let beta = std::f64::consts::PI * j as f64 / SPHERE_RINGS as f64;
            Ring {
                centre: [0.0, -radius * beta.cos(), 0.0],
                radius: radius * beta.sin(),
                normal_axial: -beta.cos(),
                normal_radial: beta.sin(),
            }
        })
        .collect();
    m.revolve(axis_frame([0.0, 1.0, 0.0]), [0.0, -radius, 0.0], &rings, [0.0, radius, 0.0], SPHERE_SIDES);
    m
}

pub use kinanim_skeleton::body::capsule_radii;

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// The arm: a tapered capsule per segment around the rest joints `rest` (world coordinates),
/// skinned to the joints.
fn arm_mesh(c: &Character, rest: &[[f64; 3]]) -> MeshData {
    let joints = &c.skeleton.joints;
    let n_segments = joints.len() - 1;
    let (sides, cap_rings) = if n_segments > DETAILED_SEGMENTS { (8, 3) } else { (CAPSULE_SIDES, CAP_RINGS) };
    let radii: Vec<(f64, f64)> = (0..n_segments)
        .map(|k| capsule_radii(joints[k].segment.as_deref(), norm3(sub3(rest[k + 1], rest[k]))))
        .collect();
    // The blend half-width at each inner joint j (1..n_segments-1), shared by both capsules.
    let blend = |j: usize| BLEND_FRACTION * radii[j - 1].1.min(radii[j].0);
    let mut m = MeshData::default();
    for k in 0..n_segments {
        let (p0, p1) = (rest[k], rest[k + 1]);
        let axis = sub3(p1, p0);
        let length = norm3(axis);
        let frame = axis_frame(axis);
        let a = frame.0;
        let (r0, r1) = radii[k];
        // The cone touches both spheres where the normal makes angle α with the radial direction.
        let alpha = ((r0 - r1) / length).asin();
        let beta_t = std::f64::consts::FRAC_PI_2 + alpha;
        let sphere_ring = |centre: [f64; 3], r: f64, beta: f64| Ring {
            centre: add3(centre, scale3(a, -r * beta.cos())),
            radius: r * beta.sin(),
            normal_axial: -beta.cos(),
            normal_radial: beta.sin(),
        };
        let mut rings: Vec<Ring> =
            (1..=cap_rings).map(|j| sphere_ring(p0, r0, beta_t * j as f64 / cap_rings as f64)).collect();
        // Cone rings: where the blends end, and evenly along the cone.
        let h0 = (k > 0).then(|| blend(k));
        let h1 = (k + 1 < n_segments).then(|| blend(k + 1));
        let (ta, tb) = (-r0 * beta_t.cos(), length - r1 * beta_t.cos());
        let mut cone_t: Vec<f64> = (1..6).map(|i| ta + (tb - ta) * i as f64 / 6.0).collect();
        cone_t.extend(h0);
        cone_t.extend(h1.map(|h| length - h));
        cone_t.retain(|t| *t > ta + 1e-4 && *t < tb - 1e-4);
        cone_t.sort_by(f64::total_cmp);
        cone_t.dedup_by(|x, y| (*x - *y).abs() < 1e-4);
        let start = sphere_ring(p0, r0, beta_t);
        let stop = sphere_ring(p1, r1, beta_t);
        for t in cone_t {
            let lambda = (t - ta) / (tb - ta);
            rings.push(Ring {
                centre: add3(start.centre, scale3(sub3(stop.centre, start.centre), lambda)),
                radius: start.radius + (stop.radius - start.radius) * lambda,
                normal_axial: start.normal_axial,
                normal_radial: start.normal_radial,
            });
        }
        let beta_span = std::f64::consts::PI - beta_t;
        rings.extend((0..cap_rings).map(|j| sphere_ring(p1, r1, beta_t + beta_span * j as f64 / cap_rings as f64)));
        let first = m.positions.len();
        m.revolve(frame, add3(p0, scale3(a, -r0)), &rings, add3(p1, scale3(a, r1)), sides);
        for v in &m.positions[first..] {
            let t = dot3(sub3(*v, p0), a);
            let parent = h0.map_or(0.0, |h| smoothstep((h - t) / (2.0 * h)));
            let child = h1.map_or(0.0, |h| smoothstep((t - length + h) / (2.0 * h)));
            let own = (1.0 - parent - child).max(0.0);
            let mut w: Vec<(usize, f64)> = vec![(k, own)];
            if k > 0 {
                w.push((k - 1, parent));
            }
            if k + 1 < n_segments {
                w.push((k + 1, child));
            }
            m.weights.push(w);
        }
    }
    m
}

/// Which shared mesh.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Shared {
    Ball,
    Marker,
}

/// The glTF document and its binary buffer under construction.
#[derive(Default)]
struct Builder {
    root: json::Root,
    bin: Vec<u8>,
    ball_mesh: Option<Index<json::Mesh>>,
    marker_mesh: Option<Index<json::Mesh>>,
    materials: Vec<(MaterialKind, Index<json::Material>)>,
}

impl Builder {
    /// A buffer view of `bytes`, 4-byte aligned.
    fn view(&mut self, bytes: &[u8], target: Option<json::buffer::Target>) -> Index<json::buffer::View> {
        self.bin.resize(self.bin.len().next_multiple_of(4), 0);
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.root.push(json::buffer::View {
            buffer: Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: None,
        })
    }

    fn accessor(
        &mut self,
        bytes: &[u8],
        count: usize,
        component: ComponentType,
        ty: Type,
        target: Option<json::buffer::Target>,
        bounds: Option<(Vec<f32>, Vec<f32>)>,
    ) -> Index<Accessor> {
        let view = self.view(bytes, target);
        let values = |v: Vec<f32>| serde_json::Value::from(v.into_iter().map(f64::from).collect::<Vec<f64>>());
        let (min, max) = match bounds {
            Some((lo, hi)) => (Some(values(lo)), Some(values(hi))),
            None => (None, None),
        };
        self.root.push(Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(count),
            component_type: Valid(GenericComponentType(component)),
            extensions: None,
            extras: None,
            type_: Valid(ty),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    /// A float accessor; with `bounds`, its per-component min and max.
    fn floats(
        &mut self,
        data: &[f32],
        ty: Type,
        target: Option<json::buffer::Target>,
        bounds: bool,
    ) -> Index<Accessor> {
        let width = ty.multiplicity();
        let bounds = bounds.then(|| {
            let mut lo = vec![f32::INFINITY; width];
            let mut hi = vec![f32::NEG_INFINITY; width];
            for chunk in data.chunks(width) {
                for (i, v) in chunk.iter().enumerate() {
                    lo[i] = lo[i].min(*v);
                    hi[i] = hi[i].max(*v);
                }
            }
            (lo, hi)
        });
        let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.accessor(&bytes, data.len() / width, ComponentType::F32, ty, target, bounds)
    }

    /// A mesh of one primitive; `joints` > 0 writes JOINTS_0 and WEIGHTS_0 for a skin of that
    /// many joints.
    fn mesh(&mut self, name: &str, data: &MeshData, material: MaterialKind, joints: usize) -> Index<json::Mesh> {
        use json::mesh::Semantic;
        let array = Some(json::buffer::Target::ArrayBuffer);
        let positions: Vec<f32> = data.positions.iter().flat_map(|p| f32x3(*p)).collect();
        let normals: Vec<f32> = data
            .normals
            .iter()
            .flat_map(|n| {
                // Unit length in f32.
                let f = f32x3(*n).map(f64::from);
                f32x3(scale3(f, 1.0 / norm3(f)))
            })
            .collect();
        let mut attributes = std::collections::BTreeMap::new();
        let position = self.floats(&positions, Type::Vec3, array, true);
        attributes.insert(Valid(Semantic::Positions), position);
        attributes.insert(Valid(Semantic::Normals), self.floats(&normals, Type::Vec3, array, false));
        if joints > 0 {
            let (indices, weights) = encode_weights(&data.weights);
            let joints_accessor = if joints <= 256 {
                let bytes: Vec<u8> = indices.iter().map(|j| *j as u8).collect();
                self.accessor(&bytes, data.weights.len(), ComponentType::U8, Type::Vec4, array, None)
            } else {
                let bytes: Vec<u8> = indices.iter().flat_map(|j| j.to_le_bytes()).collect();
                self.accessor(&bytes, data.weights.len(), ComponentType::U16, Type::Vec4, array, None)
            };
            attributes.insert(Valid(Semantic::Joints(0)), joints_accessor);
            attributes.insert(Valid(Semantic::Weights(0)), self.floats(&weights, Type::Vec4, array, false));
        }
        let element = Some(json::buffer::Target::ElementArrayBuffer);
        let indices = if data.positions.len() <= usize::from(u16::MAX) {
            let bytes: Vec<u8> = data.indices.iter().flat_map(|i| (*i as u16).to_le_bytes()).collect();
            self.accessor(&bytes, data.indices.len(), ComponentType::U16, Type::Scalar, element, None)
        } else {
            let bytes: Vec<u8> = data.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
            self.accessor(&bytes, data.indices.len(), ComponentType::U32, Type::Scalar, element, None)
        };
        let material = self.material(material);
        self.root.push(json::Mesh {
            extensions: None,
            extras: None,
            name: Some(name.to_string()),
            primitives: vec![json::mesh::Primitive {
                attributes,
                extensions: None,
                extras: None,
                indices: Some(indices),
                material: Some(material),
                mode: Valid(json::mesh::Mode::Triangles),
                targets: None,
            }],
            weights: None,
        })
    }

    /// A material, written on first use.
    fn material(&mut self, kind: MaterialKind) -> Index<json::Material> {
        if let Some((_, index)) = self.materials.iter().find(|(k, _)| *k == kind) {
            return *index;
        }
        let index = self.root.push(kind.material());
        self.materials.push((kind, index));
        index
    }

    /// The ball's or the markers' sphere mesh, written once.
    fn shared_sphere(&mut self, which: Shared) -> Index<json::Mesh> {
        let slot = match which {
            Shared::Ball => self.ball_mesh,
            Shared::Marker => self.marker_mesh,
        };
        if let Some(mesh) = slot {
            return mesh;
        }
        let (name, radius, material) = match which {
            Shared::Ball => ("ball", BALL_RADIUS_M, MaterialKind::Ball),
            Shared::Marker => ("marker", MARKER_RADIUS_M, MaterialKind::Marker),
        };
        let mesh = self.mesh(name, &sphere(radius), material, 0);
        match which {
            Shared::Ball => self.ball_mesh = Some(mesh),
            Shared::Marker => self.marker_mesh = Some(mesh),
        }
        mesh
    }

    /// Sets the buffer and writes the GLB container.
    fn finish(mut self) -> Result<Vec<u8>, GltfError> {
        self.bin.resize(self.bin.len().next_multiple_of(4), 0);
        self.root.buffers = vec![json::Buffer {
            byte_length: USize64::from(self.bin.len()),
            name: None,
            uri: None,
            extensions: None,
            extras: None,
        }];
        let mut json_bytes = self.root.to_vec().map_err(|e| GltfError::Json(e.to_string()))?;
        json_bytes.resize(json_bytes.len().next_multiple_of(4), b' ');
        let total = 12 + 8 + json_bytes.len() + 8 + self.bin.len();
        let total32 = u32::try_from(total).map_err(|_| GltfError::TooLarge)?;
        let chunk_len = |len: usize| u32::try_from(len).map_err(|_| GltfError::TooLarge);
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&total32.to_le_bytes());
        out.extend_from_slice(&chunk_len(json_bytes.len())?.to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json_bytes);
        out.extend_from_slice(&chunk_len(self.bin.len())?.to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&self.bin);
        Ok(out)
    }
}

/// JOINTS_0 and WEIGHTS_0 values: per vertex up to 4 joints with non-zero weight, heaviest
/// first, distinct; unused slots are joint 0 with weight 0 (what the validator asks); the
/// weights sum to 1 in f32.
fn encode_weights(weights: &[Vec<(usize, f64)>]) -> (Vec<u16>, Vec<f32>) {
    let mut joints_out = Vec::with_capacity(weights.len() * 4);
    let mut weights_out = Vec::with_capacity(weights.len() * 4);
    for w in weights {
        let mut w: Vec<(usize, f64)> = w.iter().copied().filter(|(_, x)| *x > 1e-6).collect();
        w.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        w.truncate(4);
        if w.is_empty() {
            w.push((0, 1.0));
        }
        let total: f64 = w.iter().map(|x| x.1).sum();
        let mut slots = [(0u16, 0.0f32); 4];
        for (s, (j, x)) in w.iter().enumerate() {
            slots[s] = (*j as u16, (*x / total) as f32);
        }
        // The heaviest absorbs the rounding.
        let rest: f32 = slots[1..].iter().map(|s| s.1).sum();
        slots[0].1 = 1.0 - rest;
        for (j, x) in slots {
            joints_out.push(j);
            weights_out.push(x);
        }
    }
    (joints_out, weights_out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: the thigh's capsule was thinner than the shank's (radius ∝ segment length).
    #[test]
    fn capsules_follow_body_proportions_not_segment_length() {
        // A thigh shorter than the shank (a short-legged marker set) is still the thicker.
        let thigh = capsule_radii(Some("thigh"), 0.25);
        let shank = capsule_radii(Some("shank"), 0.32);
        assert!(thigh.0 > shank.0 && thigh.1 > shank.1, "{thigh:?} {shank:?}");
        // Unknown segments do not scale with length.
        assert_eq!(capsule_radii(Some("x"), 0.3), capsule_radii(Some("y"), 0.6));
        // Never wider than 0.3 of the length.
        assert!(capsule_radii(Some("thigh"), 0.1).0 <= 0.03 + 1e-12);
    }
}
