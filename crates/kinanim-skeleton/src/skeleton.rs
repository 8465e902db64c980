//! A skeleton and its motion, built from [`Kinematics`]: planar, or in space for a 3-D trial.
//!
//! Conventions, the same in every file written from here: metres, Y up, right-handed, X the
//! picture's right and Y its up (the analysis's plane), the viewer on +Z. Planar motion is in
//! the XY plane and every rotation is about +Z (counterclockwise seen from the viewer); a 3-D
//! trial's third coordinate is its depth toward the viewer ([`Kinematics::depth_m`]) and its
//! joints turn in space ([`Motion::rotation_3d`]). One joint per chain marker: the root at the
//! root marker, with translation and rotation; each inner joint rotates the segment going out
//! of it; the chain's last marker is an end joint (an End Site in BVH). The rest pose is the
//! first frame at which every chain marker is present (frame 1 for complete data), with each
//! segment at its mean length (in the plane, or in space for a 3-D trial), and every joint's
//! frame parallel to the world's.
//!
//! In space a chain of single markers fixes each segment's direction but not its twist about
//! itself: each segment's rotation from the rest pose is carried from frame to frame by the
//! smallest turn that takes its direction from one frame to the next (parallel transport), so
//! no segment twists that need not, and the motion is continuous through every direction. For
//! motion in a plane this is the planar rotation about +Z.

use kinanim_kinematics::Kinematics;
use nalgebra::{UnitQuaternion, Vector3};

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
    /// radians (the root's is the trunk's rotation φ, the others the joints' θ). For a 3-D
    /// trial, the planar rotations in the analysis's plane (the motion is `rotation_3d`).
    pub rotation_rad: Vec<Vec<f64>>,
    /// A 3-D trial's motion: per joint except the end joint, per frame, the joint's rotation
    /// relative to the rest pose in its parent's frame (`parent_from_joint`; the root's in the
    /// world), a unit quaternion `[x, y, z, w]` with consecutive frames in the same hemisphere.
    /// None for planar motion.
    pub rotation_3d: Option<Vec<Vec<[f64; 4]>>>,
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

/// The skeleton and motion of a trial's kinematics (in space when it has depths).
pub fn from_kinematics(kin: &Kinematics, sample_rate_hz: f64) -> Result<(Skeleton, Motion), SkeletonError> {
    let n = kin.root_position_m().len();
    let depth_ok = |k: usize, i: usize| kin.depth_m.as_ref().is_none_or(|d| d[k][i].is_finite());
    let rest = (0..n)
        .find(|&i| {
            kin.points_m.iter().enumerate().all(|(k, p)| p[i][0].is_finite() && p[i][1].is_finite() && depth_ok(k, i))
        })
        .ok_or(SkeletonError::NoRestPose)?;
    if let Some(depth) = &kin.depth_m {
        return Ok(in_space(kin, depth, rest, sample_rate_hz));
    }
    let lengths: Vec<f64> = kin.segments.iter().map(|s| s.length_stats_m().0).collect();
    let mut joints = Vec::with_capacity(kin.points_m.len());
    for (k, name) in chain_names(kin).into_iter().enumerate() {
        let rest_offset_m = if k == 0 {
            [0.0; 3]
        } else {
            let v = kin.segment_vector_m(k - 1, rest);
            let l = v[0].hypot(v[1]);
            [v[0] / l * lengths[k - 1], v[1] / l * lengths[k - 1], 0.0]
        };
        joints.push(Joint { name, rest_offset_m, segment: kin.segments.get(k).map(|s| s.name.clone()) });
    }
    let root = kin.root_position_m()[rest];
    let skeleton = Skeleton { name: kin.model.clone(), joints, rest_root_m: [root[0], root[1], 0.0], rest_frame: rest };
    let rotation_rad = planar_rotations(kin, rest);
    let motion = Motion { sample_rate_hz, root_m: hold_points(kin.root_position_m()), rotation_rad, rotation_3d: None };
    Ok((skeleton, motion))
}

/// The relative planar rotations (`Motion::rotation_rad`): the trunk's φ and the joints' θ
/// from the rest frame, held over gaps.
fn planar_rotations(kin: &Kinematics, rest: usize) -> Vec<Vec<f64>> {
    let relative = |series: &[f64]| {
        let held = hold(series);
        let r0 = held[rest];
        held.into_iter().map(|v| v - r0).collect::<Vec<f64>>()
    };
    let mut rotation_rad = vec![relative(&kin.root.rotation_rad)];
    rotation_rad.extend(kin.joints.iter().map(|j| relative(&j.theta_rad)));
    rotation_rad
}

/// Chain marker `k` at frame `i` in the skeleton's frame: (picture right, picture up, depth).
fn point_3d(kin: &Kinematics, depth: &[Vec<f64>], k: usize, i: usize) -> Vector3<f64> {
    let p = kin.points_m[k][i];
    Vector3::new(p[0], p[1], depth[k][i])
}

/// The smallest rotation taking unit vector `a` to unit vector `b`; half a turn about an axis
/// square to `a` when they are opposite.
pub fn swing(a: &Vector3<f64>, b: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(a, b).unwrap_or_else(|| {
        let helper = if a.z.abs() < 0.9 { Vector3::z() } else { Vector3::x() };
        let axis = nalgebra::Unit::new_normalize(a.cross(&helper));
        UnitQuaternion::from_axis_angle(&axis, std::f64::consts::PI)
    })
}

/// The skeleton and motion of a 3-D trial (see the module's notes): rest offsets along each
/// segment's direction at the rest frame with its mean length in space, each segment's world
/// rotation carried frame to frame from the rest frame outward (held over a gap), the joints'
/// rotations relative to their parents'.
fn in_space(kin: &Kinematics, depth: &[Vec<f64>], rest: usize, sample_rate_hz: f64) -> (Skeleton, Motion) {
    let n = kin.root_position_m().len();
    let names = chain_names(kin);
    let n_segments = kin.points_m.len().saturating_sub(1);
    let direction = |s: usize, i: usize| -> Option<Vector3<f64>> {
        let v = point_3d(kin, depth, s + 1, i) - point_3d(kin, depth, s, i);
        let l = v.norm();
        (l.is_finite() && l > 1e-9).then(|| v / l)
    };
    let mean_length = |s: usize| {
        let l: Vec<f64> = (0..n)
            .map(|i| (point_3d(kin, depth, s + 1, i) - point_3d(kin, depth, s, i)).norm())
            .filter(|l| l.is_finite())
            .collect();
        l.iter().sum::<f64>() / l.len().max(1) as f64
    };
    let mut joints = Vec::with_capacity(names.len());
    let mut rest_dirs = Vec::with_capacity(n_segments);
    for (k, name) in names.into_iter().enumerate() {
        let rest_offset_m = if k == 0 {
            [0.0; 3]
        } else {
            let d = direction(k - 1, rest).unwrap_or_else(Vector3::x);
            rest_dirs.push(d);
            let o = d * mean_length(k - 1);
            [o.x, o.y, o.z]
        };
        joints.push(Joint { name, rest_offset_m, segment: kin.segments.get(k).map(|s| s.name.clone()) });
    }
    let root = point_3d(kin, depth, 0, rest);
    let skeleton =
        Skeleton { name: kin.model.clone(), joints, rest_root_m: [root.x, root.y, root.z], rest_frame: rest };
    // Each segment's world rotation per frame, from the rest frame outward both ways.
    let world: Vec<Vec<UnitQuaternion<f64>>> = (0..n_segments)
        .map(|s| {
            let mut w = vec![UnitQuaternion::identity(); n];
            let step = |from: &UnitQuaternion<f64>, i: usize| match direction(s, i) {
                Some(d) => swing(&(from * rest_dirs[s]), &d) * from,
                None => *from,
            };
            for i in rest + 1..n {
                w[i] = step(&w[i - 1], i);
            }
            for i in (0..rest).rev() {
                w[i] = step(&w[i + 1], i);
            }
            w
        })
        .collect();
    let rotation_3d = (0..n_segments)
        .map(|s| {
            let mut last = [0.0, 0.0, 0.0, 1.0];
            (0..n)
                .map(|i| {
                    let local = if s == 0 { world[0][i] } else { world[s - 1][i].inverse() * world[s][i] };
                    last = near(&local, last);
                    last
                })
                .collect()
        })
        .collect();
    let xs = hold(&kin.points_m[0].iter().map(|p| p[0]).collect::<Vec<_>>());
    let ys = hold(&kin.points_m[0].iter().map(|p| p[1]).collect::<Vec<_>>());
    let zs = hold(&depth[0]);
    let root_m = (0..n).map(|i| [xs[i], ys[i], zs[i]]).collect();
    let motion =
        Motion { sample_rate_hz, root_m, rotation_rad: planar_rotations(kin, rest), rotation_3d: Some(rotation_3d) };
    (skeleton, motion)
}

/// The chain's markers as analysed, per marker `(joint name, positions per frame)` in the
/// skeleton's frame (z the depth of a 3-D trial, else 0; NaN where missing): what
/// [`crate::Character::markers_m`] holds.
pub fn chain_markers(kin: &Kinematics, skeleton: &Skeleton) -> Vec<(String, Vec<[f64; 3]>)> {
    kin.points_m
        .iter()
        .zip(&skeleton.joints)
        .enumerate()
        .map(|(k, (pts, j))| {
            let z = |i: usize| kin.depth_m.as_ref().map_or(0.0, |d| d[k][i]);
            (j.name.clone(), pts.iter().enumerate().map(|(i, p)| [p[0], p[1], z(i)]).collect())
        })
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
    /// World positions of every joint at `frame` (forward kinematics), metres; NaN from a
    /// joint whose rotation (or the root's position) the motion does not hold at `frame`.
    pub fn world_positions(&self, motion: &Motion, frame: usize) -> Vec<[f64; 3]> {
        let mut out = Vec::with_capacity(self.joints.len());
        let mut p = motion.root_m.get(frame).copied().unwrap_or([f64::NAN; 3]);
        if let Some(rotations) = &motion.rotation_3d {
            let mut w = UnitQuaternion::identity();
            out.push(p);
            for (k, joint) in self.joints.iter().enumerate().skip(1) {
                let Some(q) = rotations.get(k - 1).and_then(|r| r.get(frame)) else {
                    out.push([f64::NAN; 3]);
                    continue;
                };
                w *= quaternion(*q);
                let o = w * Vector3::from(joint.rest_offset_m);
                p = [p[0] + o.x, p[1] + o.y, p[2] + o.z];
                out.push(p);
            }
            return out;
        }
        let mut angle = 0.0;
        out.push(p);
        for (k, joint) in self.joints.iter().enumerate().skip(1) {
            angle += motion.rotation_rad.get(k - 1).and_then(|r| r.get(frame)).copied().unwrap_or(f64::NAN);
            let (s, c) = angle.sin_cos();
            let o = joint.rest_offset_m;
            p = [p[0] + c * o[0] - s * o[1], p[1] + s * o[0] + c * o[1], p[2] + o[2]];
            out.push(p);
        }
        out
    }
}

/// `q` as `[x, y, z, w]`, negated if that brings it nearer `last` (q and −q are one rotation;
/// the nearer one interpolates along the short way).
pub fn near(q: &UnitQuaternion<f64>, last: [f64; 4]) -> [f64; 4] {
    let x = [q.i, q.j, q.k, q.w];
    if x.iter().zip(&last).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
        x.map(|c| -c)
    } else {
        x
    }
}

/// A stored `[x, y, z, w]` as a unit quaternion (normalized).
pub fn quaternion(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]))
}

/// The ball's path for an animation: the tracked ball wherever it is tracked (in the hand
/// too: a video's ball is seen while the hand hides the finger's marker); elsewhere at the
/// finger up to and including the release frame (its last position held over a gap), then
/// the projectile from the release state (g = 9.81 m/s²; the state holds at `state_time_s`,
/// seconds from the first sample: the release instant, between two frames) up to the target's
/// plane (without a target, the floor y = 0), where it stays. A 3-D trial's `depth` gives the third
/// coordinate (else it is 0): the tracked ball's and the finger's, and after the release the
/// flight's, moving on at its depth velocity.
pub fn ball_track(
    finger_m: &[[f64; 2]],
    tracked_m: Option<&[[f64; 2]]>,
    release_index: usize,
    release: &kinanim_ball::ReleaseState,
    state_time_s: f64,
    sample_rate_hz: f64,
    target: Option<&kinanim_ball::Target>,
    depth: Option<&BallDepth>,
) -> Vec<[f64; 3]> {
    let mut finger = hold_points(finger_m);
    if let Some(d) = depth {
        for (p, z) in finger.iter_mut().zip(hold(d.finger_m)) {
            p[2] = z;
        }
    }
    let tracked_z = |i: usize| depth.and_then(|d| d.tracked_m).and_then(|z| z.get(i)).copied().unwrap_or(0.0);
    let floor = kinanim_ball::Target { x_m: 0.0, y_m: 0.0, plane: kinanim_ball::TargetPlane::Horizontal };
    let crossing = kinanim_ball::outcome(release, target.unwrap_or(&floor), kinanim_ball::G_M_PER_S2);
    (0..finger.len())
        .map(|i| {
            if let Some(p) = tracked_m.and_then(|t| t.get(i)).filter(|p| p[0].is_finite() && p[1].is_finite()) {
                return [p[0], p[1], tracked_z(i)];
            }
            if i <= release_index {
                return finger[i];
            }
            let mut t = (i as f64 / sample_rate_hz - state_time_s).max(0.0);
            if let Some(c) = crossing {
                t = t.min(c.flight_time_s);
            }
            let p = release.position_after(t, kinanim_ball::G_M_PER_S2);
            let z = depth.map_or(0.0, |d| d.at_release_m + d.velocity_m_per_s * t);
            [p[0], p[1], z]
        })
        .collect()
}

/// A 3-D trial's ball in depth (the skeleton's z, toward the viewer), for [`ball_track`].
#[derive(Clone, Copy, Debug)]
pub struct BallDepth<'a> {
    /// The finger marker's depth per frame (NaN where missing).
    pub finger_m: &'a [f64],
    /// The tracked ball's depth per frame, where it is tracked.
    pub tracked_m: Option<&'a [f64]>,
    /// The flight's depth when the release state holds (`ball_track`'s `state_time_s`), metres.
    pub at_release_m: f64,
    /// The flight's depth velocity, metres per second.
    pub velocity_m_per_s: f64,
}
