//! The scene every picture of a session draws, in lab metres (x toward the target, y up, z
//! toward the viewer of the side view): each trial's figure at each of its frames, the ground,
//! the wall and the target, the views' extents and the floor's ticks.
//!
//! The frames of the animation ([`crate::raster`]) and the report's viewer (`report.js`) draw
//! this description; neither lays the scene out again. A view rotation is a view parameter
//! ([`ViewAngle`]), not geometry: the report's page rotates the same points with the same
//! orthographic projection ([`ViewAngle::project`], written out again in `report.js` and checked
//! against this one by the browser test).

use crate::view::{SessionView, TrialView};

/// An axis-aligned box, lab metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cuboid {
    pub min_m: [f64; 3],
    pub max_m: [f64; 3],
}

impl Cuboid {
    /// The box holding nothing (it grows from the first point added).
    pub fn empty() -> Cuboid {
        Cuboid { min_m: [f64::INFINITY; 3], max_m: [f64::NEG_INFINITY; 3] }
    }

    /// Grows to hold `p` (ignored unless every coordinate is finite).
    pub fn add(&mut self, p: [f64; 3]) {
        if p.iter().all(|v| v.is_finite()) {
            for k in 0..3 {
                self.min_m[k] = self.min_m[k].min(p[k]);
                self.max_m[k] = self.max_m[k].max(p[k]);
            }
        }
    }

    pub fn is_empty(&self) -> bool {
        (0..3).any(|k| !(self.min_m[k] <= self.max_m[k]))
    }
}

/// The direction the scene is seen from: `yaw_rad` about the vertical (0: from +z, the side
/// view; positive turns the camera toward +x, in front of the thrower), `pitch_rad` above the
/// horizontal (positive looks down on the floor). The projection is orthographic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewAngle {
    yaw_rad: f64,
    pitch_rad: f64,
}

impl ViewAngle {
    /// The side view: picture right = lab +x, picture up = lab +y.
    pub const SIDE: ViewAngle = ViewAngle { yaw_rad: 0.0, pitch_rad: 0.0 };

    /// A view from yaw and pitch; none unless both are finite and the pitch is within ±90°.
    pub fn new(yaw_rad: f64, pitch_rad: f64) -> Option<ViewAngle> {
        let right = std::f64::consts::FRAC_PI_2;
        (yaw_rad.is_finite() && pitch_rad.is_finite() && pitch_rad.abs() <= right)
            .then_some(ViewAngle { yaw_rad, pitch_rad })
    }

    pub fn yaw_rad(&self) -> f64 {
        self.yaw_rad
    }

    pub fn pitch_rad(&self) -> f64 {
        self.pitch_rad
    }

    /// The picture's right, up and toward-the-viewer unit vectors in the lab.
    pub fn axes(&self) -> [[f64; 3]; 3] {
        let (sy, cy) = self.yaw_rad.sin_cos();
        let (sp, cp) = self.pitch_rad.sin_cos();
        let right = [cy, 0.0, -sy];
        let up = [-sp * sy, cp, -sp * cy];
        let toward = [cp * sy, sp, cp * cy];
        [right, up, toward]
    }

    /// A lab point in the picture: (right, up), metres.
    pub fn project(&self, p: [f64; 3]) -> [f64; 2] {
        let [r, u, _] = self.axes();
        [r[0] * p[0] + r[1] * p[1] + r[2] * p[2], u[0] * p[0] + u[1] * p[1] + u[2] * p[2]]
    }
}

/// What one trial shows at one of its frames.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// The stick figure's points, joint by joint (lab metres; `None`: not drawn).
    ///
    /// A frame where every marker is present shows the skeleton's pose; a frame with a gap
    /// shows the markers that are there, where they are (the skeleton's pose is held from the
    /// last whole frame and would put them elsewhere), and nothing at a missing one: a gap is a
    /// gap, not the last pose held while the live markers move on.
    pub points_m: Vec<Option<[f64; 3]>>,
    /// Whether the body's silhouette is drawn around it: only on a whole frame (over a gap the
    /// body is not where the held pose would put it).
    pub skin: bool,
}

/// Whether joint `j`'s marker has a sample at frame `f` (true where the character carries no
/// marker tracks).
pub fn marker_present(trial: &TrialView, j: usize, f: usize) -> bool {
    match trial.character.markers_m.get(j) {
        Some((_, m)) => m.get(f).is_some_and(|p| p[0].is_finite() && p[1].is_finite()),
        None => true,
    }
}

/// Whether the skeleton can pose every frame (a rotation series per non-end joint, each as long
/// as the root's).
pub fn pose_is_complete(t: &TrialView) -> bool {
    let n = t.n_frames();
    let joints = t.character.skeleton.joints.len();
    let rot = &t.character.motion.rotation_rad;
    joints > 0
        && t.character.motion.root_m.len() >= n
        && rot.len() + 1 >= joints
        && rot.iter().take(joints - 1).all(|r| r.len() >= n)
        && t.character
            .motion
            .rotation_3d
            .as_ref()
            .is_none_or(|r3| r3.len() + 1 >= joints && r3.iter().take(joints - 1).all(|r| r.len() >= n))
}

/// The figure of `trial` at its frame `f` (see [`Figure`]); empty beyond its frames.
pub fn figure(trial: &TrialView, f: usize) -> Figure {
    let n_joints = trial.character.skeleton.joints.len();
    if f >= trial.n_frames() {
        return Figure { points_m: vec![None; n_joints], skin: false };
    }
    let whole = (0..n_joints).all(|j| marker_present(trial, j, f));
    let finite = |p: [f64; 3]| p.iter().all(|v| v.is_finite()).then_some(p);
    if whole && pose_is_complete(trial) {
        let pose = trial.character.skeleton.world_positions(&trial.character.motion, f);
        let points_m: Vec<Option<[f64; 3]>> = pose.into_iter().map(finite).collect();
        let skin = points_m.iter().all(Option::is_some);
        return Figure { points_m, skin };
    }
    let points_m = (0..n_joints)
        .map(|j| match trial.character.markers_m.get(j) {
            Some((_, m)) if marker_present(trial, j, f) => m.get(f).copied().and_then(finite),
            _ => None,
        })
        .collect();
    Figure { points_m, skin: false }
}

/// The thickness of the target's wall (x from the target's x outward), metres.
pub const WALL_THICKNESS_M: f64 = 0.08;
/// Half the target's extent along its plane (its bar on the wall or the floor), metres.
pub const TARGET_HALF_M: f64 = 0.15;
/// The target bar's width across its plane, metres.
pub const TARGET_BAR_M: f64 = 0.035;
/// The ball's radius in the pictures, metres.
pub const BALL_RADIUS_M: f64 = 0.035;
/// How far the ground and the wall reach to either side of the plane of motion (z), metres.
pub const STAGE_HALF_DEPTH_M: f64 = 1.0;

/// The target's mark: its centre and the bar's direction (up the wall, or along the floor).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetMark {
    pub centre_m: [f64; 3],
    /// A unit vector: the bar runs `centre ± TARGET_HALF_M · along`.
    pub along: [f64; 3],
    pub vertical: bool,
}

/// A view of the scene to fit a picture to: its name and the box of everything it shows.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneView {
    pub name: &'static str,
    pub extent: Cuboid,
    /// The floor's ticks along x for this view: positions, metres, and labels.
    pub floor_ticks: Vec<(f64, String)>,
}

/// The static part of a session's scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    /// The ground: y from below up to the floor (y = 0).
    pub ground: Cuboid,
    /// The target's wall (a vertical target), from the floor up past the whole scene.
    pub wall: Option<Cuboid>,
    pub target: Option<TargetMark>,
    /// `scene` (the whole throw: thrower, flight, target) and `thrower` (the figure alone).
    pub views: Vec<SceneView>,
}

/// The session's stage: ground, wall, target, and the extents of its views.
pub fn stage(session: &SessionView) -> Stage {
    let body = body_box(session);
    let whole = view_extent(session, body, true);
    let thrower = view_extent(session, body, false);
    let span = (whole.min_m[0] - 20.0, whole.max_m[0] + 20.0);
    let ground = Cuboid { min_m: [span.0, -1.0, -STAGE_HALF_DEPTH_M], max_m: [span.1, 0.0, STAGE_HALF_DEPTH_M] };
    let (wall, target) = match &session.target {
        Some(t) if t.plane == kinanim_ball::TargetPlane::Vertical => (
            Some(Cuboid {
                min_m: [t.x_m, 0.0, -STAGE_HALF_DEPTH_M],
                max_m: [t.x_m + WALL_THICKNESS_M, whole.max_m[1] + 1.0, STAGE_HALF_DEPTH_M],
            }),
            Some(TargetMark { centre_m: [t.x_m, t.y_m, 0.0], along: [0.0, 1.0, 0.0], vertical: true }),
        ),
        Some(t) => (None, Some(TargetMark { centre_m: [t.x_m, t.y_m, 0.0], along: [1.0, 0.0, 0.0], vertical: false })),
        None => (None, None),
    };
    let views = [("scene", whole), ("thrower", thrower)]
        .into_iter()
        .map(|(name, extent)| SceneView { name, extent, floor_ticks: floor_ticks(extent.min_m[0], extent.max_m[0]) })
        .collect();
    Stage { ground, wall, target, views }
}

/// Ticks along the floor from `x0` to `x1` metres, at the plots' round steps (about eight).
pub fn floor_ticks(x0: f64, x1: f64) -> Vec<(f64, String)> {
    let (ticks, decimals) = crate::plot::ticks(x0, x1, 8);
    ticks
        .into_iter()
        .map(|x| {
            let label = crate::plot::fmt_tick(x, decimals);
            let zero = label.trim_start_matches(['-', '\u{2212}']).chars().all(|c| c == '0' || c == '.');
            (x, if zero { "0".to_string() } else { format!("{label} m") })
        })
        .collect()
}

/// Every trial's figure and markers over all frames (what both views hold).
fn body_box(session: &SessionView) -> Cuboid {
    let mut b = Cuboid::empty();
    for t in &session.trials {
        for f in 0..t.n_frames() {
            for p in figure(t, f).points_m.into_iter().flatten() {
                b.add(p);
            }
        }
        for (_, m) in &t.character.markers_m {
            for p in m {
                b.add(*p);
            }
        }
    }
    b
}

/// The box a view fits: the body's box (`body_box`), with the ball's flight and the target
/// (`with_flight`) or without; padded (0.35 m with the flight, 0.12 m without), from just below
/// the floor, at least 1 m (0.5 m) high.
fn view_extent(session: &SessionView, body: Cuboid, with_flight: bool) -> Cuboid {
    let mut b = body;
    if with_flight {
        for t in &session.trials {
            for p in t.character.ball_m.iter().flatten() {
                b.add(*p);
            }
        }
    }
    if with_flight {
        if let Some(t) = &session.target {
            let beyond = if t.plane == kinanim_ball::TargetPlane::Horizontal { 0.3 } else { 0.0 };
            b.add([t.x_m + beyond, t.y_m + 0.3, 0.0]);
            b.add([t.x_m, 0.0, 0.0]);
        }
    }
    if b.is_empty() {
        b = Cuboid { min_m: [0.0, 0.0, 0.0], max_m: [6.0, 2.0, 0.0] };
    }
    let pad = if with_flight { 0.35 } else { 0.12 };
    let min_top = if with_flight { 1.0 } else { 0.5 };
    Cuboid {
        min_m: [b.min_m[0] - pad, -0.05, b.min_m[2] - pad],
        max_m: [b.max_m[0] + pad, b.max_m[1].max(min_top) + pad, b.max_m[2] + pad],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The side view is the lab's x–y plane; a quarter turn of yaw shows −z to the right; a
    /// view from straight above shows the floor with −z up. Exact: the sines and cosines of 0
    /// and ±π/2 are exact to 1e-16, so 1e-15 allows for their rounding.
    #[test]
    fn projections_of_known_views() {
        let p = [1.0, 2.0, 3.0];
        assert_eq!(ViewAngle::SIDE.project(p), [1.0, 2.0]);
        let q = ViewAngle::new(std::f64::consts::FRAC_PI_2, 0.0).unwrap().project(p);
        assert!((q[0] + 3.0).abs() < 1e-15 && (q[1] - 2.0).abs() < 1e-15, "{q:?}");
        let top = ViewAngle::new(0.0, std::f64::consts::FRAC_PI_2).unwrap().project(p);
        assert!((top[0] - 1.0).abs() < 1e-15 && (top[1] + 3.0).abs() < 1e-15, "{top:?}");
        assert!(ViewAngle::new(0.0, 2.0).is_none() && ViewAngle::new(f64::NAN, 0.0).is_none());
    }

    /// The picture's axes are orthonormal and right-handed for any view (1e-15: a few roundings
    /// of products of sines and cosines).
    #[test]
    fn view_axes_are_orthonormal() {
        for (yaw, pitch) in [(0.3, 0.2), (-2.0, -1.1), (3.0, 1.5)] {
            let [r, u, t] = ViewAngle::new(yaw, pitch).unwrap().axes();
            let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            for (a, b, want) in [(r, r, 1.0), (u, u, 1.0), (t, t, 1.0), (r, u, 0.0), (r, t, 0.0), (u, t, 0.0)] {
                assert!((dot(a, b) - want).abs() < 1e-15);
            }
            let cross = [r[1] * u[2] - r[2] * u[1], r[2] * u[0] - r[0] * u[2], r[0] * u[1] - r[1] * u[0]];
            assert!((dot(cross, t) - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn floor_ticks_are_round_metres() {
        let t = floor_ticks(-0.4, 5.6);
        let xs: Vec<f64> = t.iter().map(|t| t.0).collect();
        assert_eq!(xs, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(t[0].1, "0");
        assert_eq!(t[1].1, "1 m");
    }
}
