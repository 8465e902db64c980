//! A planar skeleton and its motion, built from [`Kinematics`].
//!
//! Conventions, the same in every file written from here: metres, Y up, right-handed, the
//! motion in the XY plane, the viewer on +Z; every rotation is about +Z (counterclockwise seen
//! from the viewer). One joint per chain marker: the root at the root marker, with translation
//! and rotation; each inner joint rotates the segment going out of it; the chain's last marker
//! is an end joint (an End Site in BVH). The rest pose is the first frame at which every chain
//! marker is present (frame 1 for complete data), with each segment at its mean length.

use kinanim_kinematics::Kinematics;

/// One joint of the skeleton.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The model's marker name.
    pub name: String,
    /// Offset from the parent joint in the rest pose, metres (the root's is zero).
    pub rest_offset_m: [f64; 3],
    /// The segment going out of this joint (none for the end joint).
    pub segment: Option<String>,
}

/// A chain skeleton: `joints[0]` is the root, each next joint the child of the one before.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    pub name: String,
    pub joints: Vec<Joint>,
    /// The root's position in the rest pose, metres.
    pub rest_root_m: [f64; 3],
    /// The frame index of the rest pose.
    pub rest_frame: usize,
}

/// Per-frame pose of a [`Skeleton`].
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    pub sample_rate_hz: f64,
    /// The root joint's position per frame, metres.
    pub root_m: Vec<[f64; 3]>,
    /// Per joint except the end joint, per frame: rotation about +Z relative to the rest pose,
    /// radians (the root's is the trunk's rotation φ, the others the joints' θ).
    pub rotation_rad: Vec<Vec<f64>>,
}

impl Motion {
    pub fn n_frames(&self) -> usize {
        self.root_m.len()
    }
}

/// Why a skeleton cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SkeletonError {
    #[error("no frame has every marker of the chain present: no rest pose")]
    NoRestPose,
}

/// Replaces NaN by the nearest earlier value (the first values by the first finite one).
/// Animation files cannot hold missing values: a missing pose holds the last one.
pub fn hold(values: &[f64]) -> Vec<f64> {
    let first = values.iter().copied().find(|v| v.is_finite()).unwrap_or(0.0);
    let mut last = first;
    values
        .iter()
        .map(|&v| {
            if v.is_finite() {
                last = v;
            }
            last
        })
        .collect()
}

fn hold_points(points: &[[f64; 2]]) -> Vec<[f64; 3]> {
    let xs = hold(&points.iter().map(|p| p[0]).collect::<Vec<_>>());
    let ys = hold(&points.iter().map(|p| p[1]).collect::<Vec<_>>());
    xs.into_iter().zip(ys).map(|(x, y)| [x, y, 0.0]).collect()
}

/// The skeleton and motion of a trial's kinematics.
pub fn from_kinematics(kin: &Kinematics, sample_rate_hz: f64) -> Result<(Skeleton, Motion), SkeletonError> {
    let n = kin.root.position_m.len();
    let rest = (0..n)
        .find(|&i| kin.points_m.iter().all(|p| p[i][0].is_finite() && p[i][1].is_finite()))
        .ok_or(SkeletonError::NoRestPose)?;
    let lengths: Vec<f64> = kin.segments.iter().map(|s| s.length_stats_m().0).collect();
    let mut joints = Vec::with_capacity(kin.points_m.len());
    for (k, name) in chain_names(kin).into_iter().enumerate() {
        let rest_offset_m = if k == 0 {
            [0.0; 3]
        } else {
            let v = kin.segments[k - 1].vectors_m[rest];
            let l = v[0].hypot(v[1]);
            [v[0] / l * lengths[k - 1], v[1] / l * lengths[k - 1], 0.0]
        };
        joints.push(Joint { name, rest_offset_m, segment: kin.segments.get(k).map(|s| s.name.clone()) });
    }
    let root = kin.root.position_m[rest];
    let skeleton = Skeleton { name: kin.model.clone(), joints, rest_root_m: [root[0], root[1], 0.0], rest_frame: rest };
    let relative = |series: &[f64]| {
        let held = hold(series);
        let r0 = held[rest];
        held.into_iter().map(|v| v - r0).collect::<Vec<f64>>()
    };
    let mut rotation_rad = vec![relative(&kin.root.rotation_rad)];
    rotation_rad.extend(kin.joints.iter().map(|j| relative(&j.theta_rad)));
    let motion = Motion { sample_rate_hz, root_m: hold_points(&kin.root.position_m), rotation_rad };
    Ok((skeleton, motion))
}

/// The chain's markers as analysed, per marker `(joint name, positions per frame)` in the XY
/// plane (z = 0, NaN where missing): what [`crate::Character::markers_m`] holds.
pub fn chain_markers(kin: &Kinematics, skeleton: &Skeleton) -> Vec<(String, Vec<[f64; 3]>)> {
    kin.points_m
        .iter()
        .zip(&skeleton.joints)
        .map(|(pts, j)| (j.name.clone(), pts.iter().map(|p| [p[0], p[1], 0.0]).collect()))
        .collect()
}

/// The model's names of the chain's markers (not the file's labels: `RIGHT TOE`, `RKNE_2`).
fn chain_names(kin: &Kinematics) -> Vec<String> {
    if kin.chain.len() == kin.segments.len() + 1 {
        return kin.chain.clone();
    }
    let mut names = vec![kin.root.marker.clone()];
    names.extend(kin.joints.iter().map(|j| j.name.clone()));
    names.push(kin.segments.last().map(|s| s.to.clone()).unwrap_or_default());
    names
}

impl Skeleton {
    /// World positions of every joint at `frame` (forward kinematics), metres.
    pub fn world_positions(&self, motion: &Motion, frame: usize) -> Vec<[f64; 3]> {
        let mut out = Vec::with_capacity(self.joints.len());
        let mut p = motion.root_m[frame];
        let mut angle = 0.0;
        out.push(p);
        for (k, joint) in self.joints.iter().enumerate().skip(1) {
            angle += motion.rotation_rad[k - 1][frame];
            let (s, c) = angle.sin_cos();
            let o = joint.rest_offset_m;
            p = [p[0] + c * o[0] - s * o[1], p[1] + s * o[0] + c * o[1], p[2] + o[2]];
            out.push(p);
        }
        out
    }
}

/// The ball's path for an animation: the tracked ball wherever it is tracked (in the hand
/// too: a video's ball is seen while the hand hides the finger's marker); elsewhere at the
/// finger up to and including the release frame (its last position held over a gap), then
/// the projectile from the release state (g = 9.81 m/s²) up to the target's plane (without a
/// target, the floor y = 0), where it stays.
pub fn ball_track(
    finger_m: &[[f64; 2]],
    tracked_m: Option<&[[f64; 2]]>,
    release_index: usize,
    release: &kinanim_ball::ReleaseState,
    sample_rate_hz: f64,
    target: Option<&kinanim_ball::Target>,
) -> Vec<[f64; 3]> {
    let finger = hold_points(finger_m);
    let floor = kinanim_ball::Target { x_m: 0.0, y_m: 0.0, plane: kinanim_ball::TargetPlane::Horizontal };
    let crossing = kinanim_ball::outcome(release, target.unwrap_or(&floor), kinanim_ball::G_M_PER_S2);
    (0..finger.len())
        .map(|i| {
            if let Some(p) = tracked_m.and_then(|t| t.get(i)).filter(|p| p[0].is_finite() && p[1].is_finite()) {
                return [p[0], p[1], 0.0];
            }
            if i <= release_index {
                return finger[i];
            }
            let mut t = (i - release_index) as f64 / sample_rate_hz;
            if let Some(c) = crossing {
                t = t.min(c.flight_time_s);
            }
            let p = release.position_after(t, kinanim_ball::G_M_PER_S2);
            [p[0], p[1], 0.0]
        })
        .collect()
}
