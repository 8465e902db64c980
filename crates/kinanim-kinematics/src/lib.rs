//! Planar kinematics, the paper's §3.1.
//!
//! Conventions: the lab frame has x toward the target, y up, z to the thrower's right
//! (right-handed); pictures look from +z, and angles are positive counterclockwise seen from
//! there. Angles are radians inside.
//!
//! Per frame: segment vectors `v_k = p_(k+1) − p_k` and their lengths; the signed joint angle α
//! at each inner marker between the reversed incoming and the outgoing segment,
//! `α = atan2(−v_k × v_(k+1), ⟨−v_k, v_(k+1)⟩)` in (−π, π]; θ, the rotation since the first frame
//! that has the angle, by the paper's recurrence with its rule for passing ±π; and the root's
//! translation and the trunk's rotation φ relative to its first frame, unwrapped the same way.

pub mod atan2;
pub mod euler;
pub mod model;
pub mod plane;
pub mod segments;
pub mod stream;

use std::f64::consts::PI;

use kinanim_core::Trial;
pub use model::{Clinical, Model, ModelError, Neutral, Resolved, Side, Turn};
pub use plane::{PlaneOrientation, PlaneSpec, SignedAxis};
pub use stream::{Block, Chain, JointStats, SegmentStats, Summary, Want};

/// How a trial is turned into planar kinematics.
#[derive(Clone, Debug, Default)]
pub struct Options {
    pub plane: PlaneSpec,
    /// Negate the picture's horizontal (data filmed from the thrower's left).
    pub flip_x: bool,
    /// The body side to take the chain from where the file has both.
    pub side: Option<Side>,
    /// Negate the picture's vertical (image coordinates, whose y points down).
    pub flip_y: bool,
}

/// A segment whose length varies more than this (SD / mean) gets a warning.
pub const LENGTH_VARIATION_WARNING: f64 = 0.10;

/// Segments shorter than this (metres) in a frame are coincident markers: no angle there.
pub const MIN_SEGMENT_LENGTH_M: f64 = 1e-9;

/// What can go wrong computing kinematics.
#[derive(Debug, thiserror::Error)]
pub enum KinematicsError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("--plane names lab axis {axis} but the data are planar (x, y only)")]
    PlaneOnPlanarData { axis: char },
    #[error("cannot fit a plane: fewer than three present, non-collinear samples of the chain's markers")]
    DegeneratePlane,
    #[error("segment {segment:?} ({from} → {to}) is shorter than 1e-9 m in every frame: coincident markers")]
    CoincidentEverywhere { segment: String, from: String, to: String },
    #[error("the trial is not valid: {0}")]
    Trial(#[from] kinanim_core::InvariantError),
    #[error(
        "model {model:?} has {markers} chain marker(s), {segments} segment name(s) and {rules} joint rule(s); \
         kinematics needs at least 2 markers, one segment name fewer and a rule per inner marker"
    )]
    ShortChain { model: String, markers: usize, segments: usize, rules: usize },
    #[error("no frame has both markers of any segment of the chain ({markers}): nothing to analyse")]
    NothingPresent { markers: String },
    #[error("the trial is not the one the chain was found in (its markers or frames differ)")]
    OtherTrial,
}

/// One segment's vectors over the trial.
#[derive(Clone, Debug)]
pub struct SegmentSeries {
    pub name: String,
    pub from: String,
    pub to: String,
    /// `|p_to − p_from|` per frame in the picture plane, metres (the vector is
    /// [`Kinematics::segment_vector_m`]); NaN where either marker is missing or the two are
    /// closer than [`MIN_SEGMENT_LENGTH_M`].
    pub lengths_m: Vec<f64>,
    /// The segment's direction, counterclockwise from the picture's right (seen from the
    /// viewer), unwrapped over time from its first present value in (−π, π]; NaN where missing.
    pub angle_rad: Vec<f64>,
    /// For a 3-D trial: the segment's length in space per frame (the plane's `lengths_m` are
    /// its projection's), metres, NaN where missing.
    pub lengths_3d_m: Option<Vec<f64>>,
}

impl SegmentSeries {
    /// Mean and population SD of the length over frames that have it.
    pub fn length_stats_m(&self) -> (f64, f64) {
        mean_sd(self.lengths_m.iter().copied())
    }
}

/// One joint's angles over the trial.
#[derive(Clone, Debug)]
pub struct JointSeries {
    /// The model's name of the joint's marker.
    pub name: String,
    /// Signed angle in (−π, π], NaN where missing.
    pub alpha_rad: Vec<f64>,
    /// Rotation since the first frame with an angle, continuous, NaN where missing.
    pub theta_rad: Vec<f64>,
    /// The clinical angle (see [`Clinical`]): zero at the joint's neutral posture, positive in
    /// its flexion sense; in (−π, π] at its first present frame, then continuous. NaN where
    /// missing.
    pub flexion_rad: Vec<f64>,
    /// For a 3-D trial: the included angle in space between the joint's two segments (from the
    /// joint to the proximal marker and to the distal one), in [0, π]: π for a straight chain.
    /// NaN where missing.
    pub included_rad: Option<Vec<f64>>,
}

/// The root's motion.
#[derive(Clone, Debug)]
pub struct RootSeries {
    /// Its positions are the chain's first, [`Kinematics::points_m`]`[0]`.
    pub marker: String,
    /// Root position minus its first present position.
    pub translation_m: Vec<[f64; 2]>,
    /// Trunk (first segment) rotation since its first present frame, unwrapped.
    pub rotation_rad: Vec<f64>,
}

/// The planar kinematics of one trial.
#[derive(Clone, Debug)]
pub struct Kinematics {
    pub model: String,
    /// The model's names of the chain's markers, root first (the file's labels are `labels`).
    pub chain: Vec<String>,
    pub orientation: PlaneOrientation,
    /// How the plane was chosen, in words.
    pub plane_rule: String,
    /// The side the chain was taken from, if its labels carry one.
    pub side: Option<Side>,
    /// The file labels of the chain's markers, chain order.
    pub labels: Vec<String>,
    /// Chain marker positions in the picture plane, chain order.
    pub points_m: Vec<Vec<[f64; 2]>>,
    /// A 3-D trial's third coordinate of each chain marker, toward the viewer of the picture
    /// (along picture right × picture up, so `(points_m, depth_m)` is a right-handed frame;
    /// see [`plane::depth_point`]); none for planar data.
    pub depth_m: Option<Vec<Vec<f64>>>,
    pub segments: Vec<SegmentSeries>,
    pub joints: Vec<JointSeries>,
    pub root: RootSeries,
    pub warnings: Vec<String>,
}

impl Kinematics {
    /// Segment `s`'s vector `p_to − p_from` at frame `i` in the picture plane, metres; NaN
    /// where either marker is missing or past the trial.
    pub fn segment_vector_m(&self, s: usize, i: usize) -> [f64; 2] {
        match (self.points_m.get(s).and_then(|p| p.get(i)), self.points_m.get(s + 1).and_then(|p| p.get(i))) {
            (Some(a), Some(b)) => [b[0] - a[0], b[1] - a[1]],
            _ => [f64::NAN; 2],
        }
    }

    /// The root's position per frame in the picture plane, metres: the chain's first marker.
    pub fn root_position_m(&self) -> &[[f64; 2]] {
        self.points_m.first().map_or(&[], Vec::as_slice)
    }
}

pub(crate) fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(crate) fn len3(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// The angle between two vectors in space, in [0, π] (`atan2(|a × b|, a · b)`, accurate near 0
/// and π); NaN where either is missing or of zero length.
pub fn included_angle(a: [f64; 3], b: [f64; 3]) -> f64 {
    let (y, x) = included_parts(a, b);
    atan2::atan2(y, x)
}

/// [`included_angle`]'s atan2 arguments: |a × b| (NaN where either is missing or of zero
/// length) and a · b.
#[inline(always)]
fn included_parts(a: [f64; 3], b: [f64; 3]) -> (f64, f64) {
    let c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let ok = len3(a) > 0.0 && len3(b) > 0.0;
    (if ok { len3(c) } else { f64::NAN }, d)
}

/// [`included_angle`] at every frame between `p − q` and `r − q`, a block of frames' atan2s at
/// a time in SIMD lanes (the same bits).
fn included_angles(p: &[[f64; 3]], q: &[[f64; 3]], r: &[[f64; 3]]) -> Vec<f64> {
    let n = p.len().min(q.len()).min(r.len());
    let mut out = kinanim_core::memory::with_capacity(n);
    let mut t = [0.0; BLOCK];
    for b0 in (0..n).step_by(BLOCK) {
        let m = BLOCK.min(n - b0);
        included_block(&p[b0..b0 + m], &q[b0..b0 + m], &r[b0..b0 + m], &mut t[..m]);
        out.extend_from_slice(&t[..m]);
    }
    out
}

/// [`included_angle`] between `p − q` and `r − q` for up to [`BLOCK`] frames, into `out`
/// (its length: how many).
pub(crate) fn included_block(p: &[[f64; 3]], q: &[[f64; 3]], r: &[[f64; 3]], out: &mut [f64]) {
    let (mut ys, mut xs) = ([0.0; BLOCK], [0.0; BLOCK]);
    let m = out.len().min(BLOCK).min(p.len()).min(q.len()).min(r.len());
    for i in 0..m {
        (ys[i], xs[i]) = included_parts(sub3(p[i], q[i]), sub3(r[i], q[i]));
    }
    atan2::atan2_many(&ys[..m], &xs[..m], &mut out[..m]);
}

/// The signed angle from `a` to `b`, in (−π, π].
pub fn signed_angle(a: [f64; 2], b: [f64; 2]) -> f64 {
    let (cross, dot) = cross_dot(a, b);
    half_open(atan2::atan2(cross, dot))
}

/// `a × b` and `a · b`: [`signed_angle`]'s atan2 arguments.
#[inline(always)]
fn cross_dot(a: [f64; 2], b: [f64; 2]) -> (f64, f64) {
    (a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1])
}

/// An atan2 result in (−π, π]: −π is π.
#[inline(always)]
fn half_open(t: f64) -> f64 {
    if t == -PI {
        PI
    } else {
        t
    }
}

/// The paper's joint angle at the marker between segments `v_in` and `v_out`: the signed angle
/// from `−v_in` to `v_out`, in (−π, π]. NaN when either is missing or shorter than 1e-9 m.
pub fn joint_angle(v_in: [f64; 2], v_out: [f64; 2]) -> f64 {
    if !(len(v_in) >= MIN_SEGMENT_LENGTH_M && len(v_out) >= MIN_SEGMENT_LENGTH_M) {
        return f64::NAN;
    }
    signed_angle([-v_in[0], -v_in[1]], v_out)
}

/// Euclidean length. `sqrt(x² + y²)` rather than `hypot`: several times faster, and marker
/// coordinates (1e-9 m to 1e3 m) are far from where the squares could overflow or underflow.
pub(crate) fn len(v: [f64; 2]) -> f64 {
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

/// The paper's rotation since the first frame: `θ_1 = 0`, `θ_n = θ_(n−1) + (α_n − α_(n−1))`, with
/// the term replaced by `sign(α_(n−1))·(2π − |α_n| − |α_(n−1)|)` where α passes through ±π
/// (the difference exceeds π). Missing angles (NaN) give NaN; the recurrence carries on across
/// a gap from the last present angle, and counts from the first present one.
pub fn unwrap_paper(alpha: &[f64]) -> Vec<f64> {
    let mut u = PaperUnwrap::default();
    alpha.iter().map(|&a| u.push(a)).collect()
}

/// [`unwrap_paper`] one frame at a time.
#[derive(Clone, Copy, Debug, Default)]
pub struct PaperUnwrap {
    /// (α, θ) at the last present frame.
    last: Option<(f64, f64)>,
}

impl PaperUnwrap {
    /// θ for the next frame's α (NaN for a missing one).
    #[inline]
    pub fn push(&mut self, a: f64) -> f64 {
        if a.is_nan() {
            return f64::NAN;
        }
        let theta = match self.last {
            None => 0.0,
            Some((prev, theta_prev)) => {
                let d = a - prev;
                let step = if d.abs() > PI { prev.signum() * (2.0 * PI - a.abs() - prev.abs()) } else { d };
                theta_prev + step
            }
        };
        self.last = Some((a, theta));
        theta
    }
}

/// Continues an angle series without jumps: the first present value as it is, then each
/// present value moved by whole turns to lie within π of the previous present one. NaN stays.
pub fn unwrap_continuous(angles: &[f64]) -> Vec<f64> {
    let mut u = ContinuousUnwrap::default();
    angles.iter().map(|&a| u.push(a)).collect()
}

/// [`unwrap_continuous`] one frame at a time.
#[derive(Clone, Copy, Debug, Default)]
pub struct ContinuousUnwrap {
    last: Option<f64>,
}

impl ContinuousUnwrap {
    /// The next frame's angle, moved by whole turns to lie within π of the last (NaN stays).
    #[inline]
    pub fn push(&mut self, a: f64) -> f64 {
        if a.is_nan() {
            return f64::NAN;
        }
        let v = match self.last {
            None => a,
            Some(prev) => prev + model::wrap_pi(a - prev),
        };
        self.last = Some(v);
        v
    }
}

/// Mean and population SD of the finite values (NaN, NaN when there are none).
pub fn mean_sd(values: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let (mut n, mut sum) = (0usize, 0.0);
    for v in values.clone().filter(|v| v.is_finite()) {
        n += 1;
        sum += v;
    }
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = sum / n as f64;
    let var = values.filter(|v| v.is_finite()).map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
    (mean, var.sqrt())
}

/// Projects the chain's markers into the picture plane.
pub fn project(
    trial: &Trial,
    chain: &[usize],
    options: &Options,
) -> Result<(PlaneOrientation, Vec<Vec<[f64; 2]>>), KinematicsError> {
    let (orientation, _) = project_with_rule(trial, chain, options)?;
    let points = chain.iter().map(|&k| plane::project_track(&orientation, &trial.markers[k].positions_m)).collect();
    Ok((orientation, points))
}

/// The picture plane for the chain, and how it was chosen in words.
pub fn project_with_rule(
    trial: &Trial,
    chain: &[usize],
    options: &Options,
) -> Result<(PlaneOrientation, String), KinematicsError> {
    let xy = || plane::axes_orientation(SignedAxis::X, SignedAxis::Y);
    let (mut orientation, rule) = match options.plane {
        PlaneSpec::Auto if trial.dims == 2 => (xy(), "planar data, as they are".to_string()),
        PlaneSpec::Auto => plane::auto_plane(trial, chain),
        PlaneSpec::Axes { h, v } => {
            if trial.dims == 2 {
                if let Some(a) = [h, v].iter().find(|a| a.axis == 2) {
                    let _ = a;
                    return Err(KinematicsError::PlaneOnPlanarData { axis: 'z' });
                }
            }
            let o = plane::axes_orientation(h, v);
            let name = plane::axes_name(&o).unwrap_or_default();
            (o, format!("{name}: as given (--plane)"))
        }
        PlaneSpec::Fit if trial.dims == 2 => (xy(), "planar data, as they are".to_string()),
        PlaneSpec::Fit => (
            plane::fit_plane(trial, chain).ok_or(KinematicsError::DegeneratePlane)?,
            "the least-squares plane of the chain's markers (--plane fit)".to_string(),
        ),
    };
    orientation.flip_x = options.flip_x;
    if options.flip_y {
        orientation.v = orientation.v.map(|c| -c);
        orientation.normal = orientation.normal.map(|c| -c);
    }
    Ok((orientation, rule))
}

/// The kinematics of `trial` under `model`.
pub fn analyze(trial: &Trial, model: &Model, options: &Options) -> Result<Kinematics, KinematicsError> {
    analyze_resolved(trial, model, options, None)
}

/// [`analyze`] with the chain already found: `resolved` (from [`Model::resolve_side`] on the
/// whole file's labels, its indices into `trial`) for a trial read with only the chain's
/// markers, where resolving again could differ (a label repeated in the file is no longer
/// repeated). `None` resolves the chain in `trial`.
pub fn analyze_resolved(
    trial: &Trial,
    model: &Model,
    options: &Options,
    resolved: Option<Resolved>,
) -> Result<Kinematics, KinematicsError> {
    Chain::new(trial, model, options, resolved)?.kinematics(trial)
}

/// [`Chain::kinematics`]: every series of the chain's kinematics kept.
pub(crate) fn materialize(chain: &Chain, trial: &Trial) -> Result<Kinematics, KinematicsError> {
    let indices = chain.indices();
    let n = trial.n_frames();
    if !chain.fits(trial) {
        return Err(KinematicsError::OtherTrial);
    }
    if indices.len() == 1 {
        return Ok(materialize_single(chain, trial));
    }
    let positions: Vec<&[[f64; 3]]> = indices.iter().map(|&k| trial.markers[k].positions_m.as_slice()).collect();
    let mut pass = angle_pass(&chain.ends(&positions), chain.clinical());
    let points = std::mem::take(&mut pass.points_m);
    stream::check_coincident(chain, &pass.counts)?;
    let name = |k: usize| chain.names().get(k).cloned().unwrap_or_default();
    let mut segments = Vec::with_capacity(indices.len() - 1);
    let mut stats = Vec::with_capacity(indices.len() - 1);
    let series = pass.lengths_m.into_iter().zip(pass.segment_angle_rad).zip(&pass.counts);
    for (s, ((lengths_m, angle_rad), &counts)) in series.enumerate() {
        let lengths_3d_m: Option<Vec<f64>> = (trial.dims == 3).then(|| {
            let (a, b) = (positions[s], positions[s + 1]);
            (0..n).map(|i| len3(sub3(b[i], a[i]))).collect()
        });
        stats.push(stream::stats(&lengths_m, lengths_3d_m.as_deref(), counts));
        segments.push(SegmentSeries {
            name: chain.segments().get(s).cloned().unwrap_or_default(),
            from: name(s),
            to: name(s + 1),
            lengths_m,
            angle_rad,
            lengths_3d_m,
        });
    }
    let warnings = stream::warnings(chain, &stats, &pass.beyond_rad);
    let joint_series = pass.alpha_rad.into_iter().zip(pass.theta_rad).zip(pass.flexion_rad);
    let joints: Vec<JointSeries> = joint_series
        .enumerate()
        .map(|(j, ((alpha_rad, theta_rad), flexion_rad))| {
            let included_rad =
                (trial.dims == 3).then(|| included_angles(positions[j], positions[j + 1], positions[j + 2]));
            JointSeries { name: chain.joint_name(j).to_string(), alpha_rad, theta_rad, flexion_rad, included_rad }
        })
        .collect();
    let orientation = *chain.orientation();
    Ok(Kinematics {
        model: chain.model().to_string(),
        chain: chain.chain().to_vec(),
        orientation,
        plane_rule: chain.plane_rule().to_string(),
        side: chain.side(),
        labels: chain.labels().to_vec(),
        root: RootSeries {
            marker: chain.chain().first().cloned().unwrap_or_default(),
            translation_m: pass.translation_m,
            rotation_rad: pass.rotation_rad,
        },
        depth_m: (trial.dims == 3).then(|| {
            positions.iter().map(|p| p.iter().map(|&p| plane::depth_point(&orientation, p)).collect()).collect()
        }),
        points_m: points,
        segments,
        joints,
        warnings,
    })
}

/// [`Chain::single`]'s kinematics: the marker's track and translation (no depth: nothing is
/// drawn in space from a marker alone).
fn materialize_single(chain: &Chain, trial: &Trial) -> Kinematics {
    let mut points = Vec::with_capacity(trial.n_frames());
    let mut translation_m = Vec::with_capacity(trial.n_frames());
    chain.blocks(trial, Want::NONE.points(), |b| {
        points.extend_from_slice(b.points_m(0));
        translation_m.extend_from_slice(b.translation_m());
    });
    let name = chain.names().first().cloned().unwrap_or_default();
    Kinematics {
        model: chain.model().to_string(),
        chain: vec![name.clone()],
        orientation: *chain.orientation(),
        plane_rule: chain.plane_rule().to_string(),
        side: None,
        labels: chain.labels().to_vec(),
        root: RootSeries { marker: name, rotation_rad: vec![f64::NAN; points.len()], translation_m },
        points_m: vec![points],
        depth_m: None,
        segments: Vec::new(),
        joints: Vec::new(),
        warnings: Vec::new(),
    }
}

/// Frames the angle pass takes at a time: its scratch stays in the first-level cache.
pub(crate) const BLOCK: usize = 256;

/// Trials at least this long are shared over the cores (shorter ones are done before a thread
/// would have started).
pub(crate) const PARALLEL_FRAMES: usize = 1 << 16;

/// Everything [`analyze`] derives per frame from the chain's markers.
struct AnglePass {
    /// The chain's markers in the picture plane.
    points_m: Vec<Vec<[f64; 2]>>,
    /// The root's position minus its first present one.
    translation_m: Vec<[f64; 2]>,
    /// NaN where missing or shorter than [`MIN_SEGMENT_LENGTH_M`].
    lengths_m: Vec<Vec<f64>>,
    /// Per segment: frames with a length, and frames shorter than [`MIN_SEGMENT_LENGTH_M`].
    counts: Vec<(usize, usize)>,
    segment_angle_rad: Vec<Vec<f64>>,
    alpha_rad: Vec<Vec<f64>>,
    theta_rad: Vec<Vec<f64>>,
    flexion_rad: Vec<Vec<f64>>,
    /// Per joint: the clinical angle of largest magnitude beyond π (the first such), or 0.
    beyond_rad: Vec<f64>,
    /// The trunk's rotation since its first frame with a length (paper's unwrapping).
    rotation_rad: Vec<f64>,
}

/// Every series' part for one run of frames, in the order of [`AnglePass`]'s fields.
pub(crate) struct Part<'a> {
    pub(crate) first_frame: usize,
    pub(crate) points_m: Vec<&'a mut [[f64; 2]]>,
    pub(crate) translation_m: &'a mut [[f64; 2]],
    pub(crate) lengths_m: Vec<&'a mut [f64]>,
    pub(crate) segment_angle_rad: Vec<&'a mut [f64]>,
    pub(crate) alpha_rad: Vec<&'a mut [f64]>,
    pub(crate) flexion_rad: Vec<&'a mut [f64]>,
    pub(crate) rotation_rad: &'a mut [f64],
}

/// The chain's per-frame quantities in two steps, each shared over the cores with the same
/// bits at any number of them:
/// 1. runs of frames, [`BLOCK`] at a time in cache: segment vectors, lengths and directions,
///    joint angles, clinical angles and the trunk's rotation from its first vector, the atan2s
///    of a block in SIMD lanes ([`atan2::atan2_many`]);
/// 2. series by series, each in frame order: the unwrappings (directions, θ, clinical angles,
///    the trunk's rotation).
fn angle_pass(ends: &Ends, clinical: &[Clinical]) -> AnglePass {
    let positions = ends.positions;
    let n = positions.first().map_or(0, |p| p.len());
    let n_seg = positions.len().saturating_sub(1);
    let n_joint = n_seg.saturating_sub(1).min(clinical.len());
    let series = |k: usize| -> Vec<Vec<f64>> { (0..k).map(|_| kinanim_core::memory::zeroed(n)).collect() };
    let mut out = AnglePass {
        points_m: (0..positions.len()).map(|_| kinanim_core::memory::zeroed(n)).collect(),
        translation_m: kinanim_core::memory::zeroed(n),
        lengths_m: series(n_seg),
        counts: vec![(0, 0); n_seg],
        segment_angle_rad: series(n_seg),
        alpha_rad: series(n_joint),
        theta_rad: series(n_joint),
        flexion_rad: series(n_joint),
        beyond_rad: vec![0.0; n_joint],
        rotation_rad: vec![f64::NAN; n],
    };
    if n_seg == 0 || n == 0 {
        return out;
    }
    let threads = if n >= PARALLEL_FRAMES { kinanim_core::threads::budget() } else { 1 };
    let run = n.div_ceil(threads);
    let runs = n.div_ceil(run);
    let mut points = kinanim_core::threads::cut_runs(&mut out.points_m, run, runs).into_iter();
    let mut translation = out.translation_m.chunks_mut(run);
    let mut lengths = kinanim_core::threads::cut_runs(&mut out.lengths_m, run, runs).into_iter();
    let mut directions = kinanim_core::threads::cut_runs(&mut out.segment_angle_rad, run, runs).into_iter();
    let mut alpha = kinanim_core::threads::cut_runs(&mut out.alpha_rad, run, runs).into_iter();
    let mut flexion = kinanim_core::threads::cut_runs(&mut out.flexion_rad, run, runs).into_iter();
    let mut rotation = out.rotation_rad.chunks_mut(run);
    let mut parts = Vec::with_capacity(runs);
    for r in 0..runs {
        let (
            Some(points_m),
            Some(translation_m),
            Some(lengths_m),
            Some(segment_angle_rad),
            Some(alpha_rad),
            Some(flexion_rad),
            Some(rotation_rad),
        ) = (
            points.next(),
            translation.next(),
            lengths.next(),
            directions.next(),
            alpha.next(),
            flexion.next(),
            rotation.next(),
        )
        else {
            break;
        };
        parts.push(Part {
            first_frame: r * run,
            points_m,
            translation_m,
            lengths_m,
            segment_angle_rad,
            alpha_rad,
            flexion_rad,
            rotation_rad,
        });
    }
    let counts: Vec<Vec<(usize, usize)>> = if parts.len() == 1 {
        parts.into_iter().map(|p| per_frame(&ends, clinical, p, Want::ALL)).collect()
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = parts
                .into_iter()
                .map(|p| {
                    let ends = &ends;
                    scope.spawn(move || per_frame(ends, clinical, p, Want::ALL))
                })
                .collect();
            handles.into_iter().map(kinanim_core::threads::join).collect()
        })
    };
    for run_counts in &counts {
        for (total, c) in out.counts.iter_mut().zip(run_counts) {
            total.0 += c.0;
            total.1 += c.1;
        }
    }
    // Step 2: one job per series.
    enum Job<'a> {
        Continuous(&'a mut [f64]),
        Paper(&'a mut [f64]),
        Theta(&'a [f64], &'a mut [f64]),
        Flexion(usize, &'a mut [f64]),
    }
    let mut jobs: Vec<Job> = Vec::new();
    jobs.extend(out.segment_angle_rad.iter_mut().map(|s| Job::Continuous(s)));
    jobs.extend(out.alpha_rad.iter().zip(out.theta_rad.iter_mut()).map(|(a, t)| Job::Theta(a, t)));
    jobs.extend(out.flexion_rad.iter_mut().enumerate().map(|(j, f)| Job::Flexion(j, f)));
    jobs.push(Job::Paper(&mut out.rotation_rad));
    let run_jobs = |jobs: Vec<Job>| -> Vec<(usize, f64)> {
        let mut beyond = Vec::new();
        for job in jobs {
            match job {
                Job::Continuous(s) => {
                    let mut u = ContinuousUnwrap::default();
                    s.iter_mut().for_each(|a| *a = u.push(*a));
                }
                Job::Paper(s) => {
                    let mut u = PaperUnwrap::default();
                    s.iter_mut().for_each(|a| *a = u.push(*a));
                }
                Job::Theta(a, t) => {
                    let mut u = PaperUnwrap::default();
                    t.iter_mut().zip(a).for_each(|(t, &a)| *t = u.push(a));
                }
                Job::Flexion(j, s) => {
                    let (mut u, mut worst) = (ContinuousUnwrap::default(), 0.0f64);
                    for f in s.iter_mut() {
                        *f = u.push(*f);
                        stream::track_beyond(&mut worst, *f);
                    }
                    beyond.push((j, worst));
                }
            }
        }
        beyond
    };
    let beyond: Vec<(usize, f64)> = if threads == 1 {
        run_jobs(jobs)
    } else {
        // Dealt round the threads, the long-running kinds spread evenly.
        let mut hands: Vec<Vec<Job>> = (0..threads).map(|_| Vec::new()).collect();
        for (i, job) in jobs.into_iter().enumerate() {
            hands[i % threads].push(job);
        }
        std::thread::scope(|scope| {
            let handles: Vec<_> = hands.into_iter().map(|h| scope.spawn(move || run_jobs(h))).collect();
            handles.into_iter().flat_map(kinanim_core::threads::join).collect()
        })
    };
    for (j, worst) in beyond {
        if let Some(b) = out.beyond_rad.get_mut(j) {
            *b = worst;
        }
    }
    out
}

/// What every run of frames of [`angle_pass`] reads.
pub(crate) struct Ends<'a> {
    /// The chain's markers in the lab.
    pub(crate) positions: &'a [&'a [[f64; 3]]],
    pub(crate) orientation: &'a PlaneOrientation,
    pub(crate) first_root: Option<[f64; 2]>,
    pub(crate) first_trunk: Option<[f64; 2]>,
}

kinanim_core::widest_simd!(
    /// Step 1 of [`angle_pass`] on one run of frames; the (present, coincident) counts of each
    /// segment over it. Compiled for AVX-512, for AVX2 (found at run time) and for neither; no
    /// multiply and add fused in any, so all give the same bits.
    pub(crate) fn per_frame(ends: &Ends, clinical: &[Clinical], part: Part, want: Want) -> Vec<(usize, usize)> => per_frame_body
);

#[inline(always)]
fn per_frame_body(ends: &Ends, clinical: &[Clinical], mut part: Part, want: Want) -> Vec<(usize, usize)> {
    let first_trunk = ends.first_trunk;
    let nan = f64::NAN;
    let n_seg = part.lengths_m.len();
    let n = part.rotation_rad.len();
    let mut counts = vec![(0usize, 0usize); n_seg];
    // The block's segment vectors, segment after segment.
    let mut vectors = vec![[0.0; 2]; n_seg * BLOCK];
    let (mut ys, mut xs, mut t) = ([0.0; BLOCK], [0.0; BLOCK], [0.0; BLOCK]);
    for b0 in (0..n).step_by(BLOCK) {
        let m = BLOCK.min(n - b0);
        let f0 = part.first_frame + b0;
        for (k, points) in part.points_m.iter_mut().enumerate() {
            if !want.needs_marker(k) {
                continue;
            }
            let Some(lab) = ends.positions.get(k).and_then(|p| p.get(f0..f0 + m)) else {
                return counts;
            };
            for (o, &p) in points[b0..b0 + m].iter_mut().zip(lab) {
                *o = plane::project_point(ends.orientation, p);
            }
        }
        let root = &part.points_m[0][b0..b0 + m];
        for (t, p) in part.translation_m[b0..b0 + m].iter_mut().zip(root) {
            *t = match ends.first_root {
                Some(f) => [p[0] - f[0], p[1] - f[1]],
                None => [f64::NAN; 2],
            };
        }
        for s in 0..n_seg {
            if !want.needs_segment(s) {
                continue;
            }
            let (a, b) = (&part.points_m[s][b0..b0 + m], &part.points_m[s + 1][b0..b0 + m]);
            let vs = &mut vectors[s * BLOCK..s * BLOCK + m];
            let ls = &mut part.lengths_m[s][b0..b0 + m];
            let (present, coincident) = &mut counts[s];
            for i in 0..m {
                let v = [b[i][0] - a[i][0], b[i][1] - a[i][1]];
                let l = len(v);
                *present += usize::from(!l.is_nan());
                *coincident += usize::from(l < MIN_SEGMENT_LENGTH_M);
                let l = if l < MIN_SEGMENT_LENGTH_M { nan } else { l };
                vs[i] = v;
                ls[i] = l;
                ys[i] = if l.is_finite() { v[1] } else { nan };
                xs[i] = v[0];
            }
            if want.wants_direction(s) {
                atan2::atan2_many_plain(&ys[..m], &xs[..m], &mut part.segment_angle_rad[s][b0..b0 + m]);
            }
        }
        for (j, rule) in clinical.iter().enumerate().take(part.alpha_rad.len()) {
            if !want.wants_joint(j) {
                continue;
            }
            let (vi, vo) = (&vectors[j * BLOCK..j * BLOCK + m], &vectors[(j + 1) * BLOCK..(j + 1) * BLOCK + m]);
            let (li, lo) = (&part.lengths_m[j][b0..b0 + m], &part.lengths_m[j + 1][b0..b0 + m]);
            for i in 0..m {
                // From the reversed incoming segment to the outgoing one (`joint_angle`).
                let (cross, dot) = cross_dot([-vi[i][0], -vi[i][1]], vo[i]);
                let ok = li[i] >= MIN_SEGMENT_LENGTH_M && lo[i] >= MIN_SEGMENT_LENGTH_M;
                ys[i] = if ok { cross } else { nan };
                xs[i] = dot;
            }
            atan2::atan2_many_plain(&ys[..m], &xs[..m], &mut t[..m]);
            let (alpha, flexion) = (&mut part.alpha_rad[j][b0..b0 + m], &mut part.flexion_rad[j][b0..b0 + m]);
            for i in 0..m {
                let a = half_open(t[i]);
                alpha[i] = a;
                flexion[i] = if a.is_nan() { a } else { rule.angle_rad(a) };
            }
        }
        if let Some(f) = first_trunk.filter(|_| want.wants_rotation()) {
            let (vs, ls) = (&vectors[..m], &part.lengths_m[0][b0..b0 + m]);
            for i in 0..m {
                let (cross, dot) = cross_dot(f, vs[i]);
                ys[i] = if ls[i].is_finite() { cross } else { nan };
                xs[i] = dot;
            }
            atan2::atan2_many_plain(&ys[..m], &xs[..m], &mut t[..m]);
            for (o, &a) in part.rotation_rad[b0..b0 + m].iter_mut().zip(&t[..m]) {
                *o = half_open(a);
            }
        }
    }
    counts
}

/// The chain rebuilt by forward kinematics from the root, the trunk's rotation, the joint angles
/// and constant segment lengths.
#[derive(Clone, Debug)]
pub struct Reconstruction {
    /// Mean length per segment used, metres.
    pub lengths_m: Vec<f64>,
    /// Rebuilt positions per chain marker per frame (NaN where an input is missing).
    pub points_m: Vec<Vec<[f64; 2]>>,
    /// Euclidean RMS error per chain marker over frames where both exist, metres.
    pub rms_m: Vec<f64>,
}

/// Forward kinematics: marker positions from a root position, the first segment's absolute
/// direction, the joint angles α (paper's convention) and segment lengths. A joint angle
/// missing from `alpha_rad` (fewer than `lengths_m.len() − 1`) gives NaN positions beyond it.
pub fn forward(root_m: [f64; 2], trunk_direction_rad: f64, alpha_rad: &[f64], lengths_m: &[f64]) -> Vec<[f64; 2]> {
    let mut out = Vec::with_capacity(lengths_m.len() + 1);
    forward_into(root_m, trunk_direction_rad, alpha_rad, lengths_m, &mut out);
    out
}

/// [`forward`] into `out` (cleared first): no allocation a frame where it is called for every
/// frame.
pub(crate) fn forward_into(
    root_m: [f64; 2],
    trunk_direction_rad: f64,
    alpha_rad: &[f64],
    lengths_m: &[f64],
    out: &mut Vec<[f64; 2]>,
) {
    out.clear();
    out.push(root_m);
    let mut dir = trunk_direction_rad;
    let mut p = root_m;
    for (k, &l) in lengths_m.iter().enumerate() {
        if k > 0 {
            // α is the angle from the reversed incoming segment to the outgoing one.
            dir += PI + alpha_rad.get(k - 1).copied().unwrap_or(f64::NAN);
        }
        p = [p[0] + l * dir.cos(), p[1] + l * dir.sin()];
        out.push(p);
    }
}

/// Rebuilds every chain marker from [`Kinematics`] with the mean segment lengths, and reports
/// each marker's RMS error: what the paper's constant-length assumption costs.
pub fn reconstruct(kin: &Kinematics) -> Reconstruction {
    let lengths_m: Vec<f64> = kin.segments.iter().map(|s| s.length_stats_m().0).collect();
    let n = kin.root_position_m().len();
    let m = kin.points_m.len();
    let trunk0 = kin.segments.first().and_then(|s| s.lengths_m.iter().position(|l| l.is_finite()));
    let base_dir = trunk0.map(|i| kin.segment_vector_m(0, i)).map(|v| atan2::atan2(v[1], v[0])).unwrap_or(f64::NAN);
    let first_root = kin.root_position_m().iter().find(|p| p[0].is_finite()).copied().unwrap_or([f64::NAN; 2]);
    let mut points_m: Vec<Vec<[f64; 2]>> = (0..m).map(|_| Vec::with_capacity(n)).collect();
    let mut alpha = vec![0.0; kin.joints.len()];
    let mut pts = Vec::with_capacity(m);
    for i in 0..n {
        let t = kin.root.translation_m[i];
        let root = [first_root[0] + t[0], first_root[1] + t[1]];
        for (a, j) in alpha.iter_mut().zip(&kin.joints) {
            *a = j.alpha_rad[i];
        }
        forward_into(root, base_dir + kin.root.rotation_rad[i], &alpha, &lengths_m, &mut pts);
        for (col, &p) in points_m.iter_mut().zip(&pts) {
            col.push(p);
        }
    }
    let rms_m = (0..m)
        .map(|k| {
            let (mut sum, mut count) = (0.0, 0usize);
            for i in 0..n {
                let (a, b) = (kin.points_m[k][i], points_m[k][i]);
                let e2 = (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
                if e2.is_finite() {
                    sum += e2;
                    count += 1;
                }
            }
            if count == 0 {
                f64::NAN
            } else {
                (sum / count as f64).sqrt()
            }
        })
        .collect();
    Reconstruction { lengths_m, points_m, rms_m }
}

#[cfg(test)]
mod tests;
