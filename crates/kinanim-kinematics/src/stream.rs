//! The kinematics a block of frames at a time: a trial's chain found and its plane chosen
//! ([`Chain`]), then every series computed [`BLOCK`] frames at a time in frame order
//! ([`Chain::blocks`]), nothing of the trial's length held, and the trial's summary (segment
//! lengths, angle ranges, the reconstruction's error, the warnings) from two such passes
//! ([`Chain::summary`]). [`Chain::kinematics`] keeps every series instead (the same bits).

use std::f64::consts::PI;

use kinanim_core::Trial;

use crate::model::Clinical;
use crate::{
    atan2, len3, mean_sd, per_frame, plane, sub3, ContinuousUnwrap, Ends, Kinematics, KinematicsError, Model, Options,
    PaperUnwrap, Part, PlaneOrientation, Resolved, Side, BLOCK, LENGTH_VARIATION_WARNING, MIN_SEGMENT_LENGTH_M,
};

/// A trial's chain found and its picture plane chosen: what the per-frame kinematics need
/// besides the frames. It holds no frames; its functions take the trial it was made from.
#[derive(Clone, Debug)]
pub struct Chain {
    model: String,
    /// The model's names of the chain's markers, root first.
    chain: Vec<String>,
    /// The chain's markers' indices in the trial, root first.
    indices: Vec<usize>,
    /// The trial's (unique) names of the chain's markers, root first.
    names: Vec<String>,
    /// The file labels of the chain's markers.
    labels: Vec<String>,
    segments: Vec<String>,
    clinical: Vec<Clinical>,
    orientation: PlaneOrientation,
    plane_rule: String,
    side: Option<Side>,
    /// `--side` as given, when the chain's labels carry none (a warning).
    side_not_found: Option<Side>,
    dims: usize,
    n_frames: usize,
    /// The root's first present position in the plane.
    first_root: Option<[f64; 2]>,
    /// The trunk's first vector with a length.
    first_trunk: Option<[f64; 2]>,
}

/// What a [`Chain`] is, read only (its constructors keep its parts consistent: one more
/// marker than segments, one joint per inner marker).
impl Chain {
    /// The model's name.
    pub fn model(&self) -> &str {
        &self.model
    }

    /// The model's names of the chain's markers, root first.
    pub fn chain(&self) -> &[String] {
        &self.chain
    }

    /// The chain's markers' indices in the trial, root first.
    pub fn indices(&self) -> &[usize] {
        &self.indices
    }

    /// The trial's (unique) names of the chain's markers, root first.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The file labels of the chain's markers, root first.
    pub fn labels(&self) -> &[String] {
        &self.labels
    }

    /// The segments' names, root first.
    pub fn segments(&self) -> &[String] {
        &self.segments
    }

    /// Each joint's clinical rule ([`Chain::n_joints`] of them).
    pub fn clinical(&self) -> &[Clinical] {
        &self.clinical[..self.n_joints()]
    }

    /// The joints: the inner markers.
    pub fn n_joints(&self) -> usize {
        self.clinical.len().min(self.segments.len().saturating_sub(1))
    }

    /// The joint `j`'s name (the model's name of its marker).
    pub fn joint_name(&self, j: usize) -> &str {
        self.chain.get(j + 1).map_or("", String::as_str)
    }

    /// The picture plane.
    pub fn orientation(&self) -> &PlaneOrientation {
        &self.orientation
    }

    /// How the plane was chosen, in words.
    pub fn plane_rule(&self) -> &str {
        &self.plane_rule
    }

    /// The side the chain was taken from, if its labels carry one.
    pub fn side(&self) -> Option<Side> {
        self.side
    }
}

/// Which series [`Chain::blocks`] computes. The root's translation always; the points and
/// lengths of the markers and segments the asked-for series are made from (all with
/// [`Want::points`]). A segment or joint past the 64th is always computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Want {
    directions: u64,
    joints: u64,
    rotation: bool,
    in_space: bool,
    points: bool,
}

impl Want {
    /// Every series.
    pub const ALL: Want = Want { directions: u64::MAX, joints: u64::MAX, rotation: true, in_space: true, points: true };
    /// The root's translation only.
    pub const NONE: Want = Want { directions: 0, joints: 0, rotation: false, in_space: false, points: false };

    /// Every marker's points and every segment's length too.
    pub fn points(mut self) -> Want {
        self.points = true;
        self
    }

    /// Segment `s`'s direction too.
    pub fn direction(mut self, s: usize) -> Want {
        self.directions |= 1u64.checked_shl(s as u32).unwrap_or(0);
        self
    }

    /// Joint `j`'s α, θ and clinical angle too.
    pub fn joint(mut self, j: usize) -> Want {
        self.joints |= 1u64.checked_shl(j as u32).unwrap_or(0);
        self
    }

    /// The trunk's rotation too.
    pub fn rotation(mut self) -> Want {
        self.rotation = true;
        self
    }

    /// A 3-D trial's lengths in space and included angles too.
    pub fn in_space(mut self) -> Want {
        self.in_space = true;
        self
    }

    #[inline]
    pub(crate) fn wants_direction(&self, s: usize) -> bool {
        s >= 64 || self.directions >> s & 1 == 1
    }

    #[inline]
    pub(crate) fn wants_joint(&self, j: usize) -> bool {
        j >= 64 || self.joints >> j & 1 == 1
    }

    #[inline]
    pub(crate) fn wants_rotation(&self) -> bool {
        self.rotation
    }

    /// Whether segment `s`'s vector and length are needed.
    #[inline]
    pub(crate) fn needs_segment(&self, s: usize) -> bool {
        self.points
            || self.wants_direction(s)
            || self.wants_joint(s)
            || (s > 0 && self.wants_joint(s - 1))
            || (s == 0 && self.rotation)
    }

    /// Whether marker `k` is needed in the plane (the root always: its translation).
    #[inline]
    pub(crate) fn needs_marker(&self, k: usize) -> bool {
        k == 0 || self.needs_segment(k) || self.needs_segment(k - 1)
    }
}

/// Up to [`BLOCK`] consecutive frames of every series [`Chain::blocks`] was asked for (the
/// others hold stale values); each accessor gives the block's frames.
pub struct Block {
    first_frame: usize,
    len: usize,
    points_m: Vec<[[f64; 2]; BLOCK]>,
    translation_m: [[f64; 2]; BLOCK],
    lengths_m: Vec<[f64; BLOCK]>,
    counts: Vec<(usize, usize)>,
    directions_rad: Vec<[f64; BLOCK]>,
    alpha_rad: Vec<[f64; BLOCK]>,
    theta_rad: Vec<[f64; BLOCK]>,
    flexion_rad: Vec<[f64; BLOCK]>,
    rotation_rad: [f64; BLOCK],
    lengths_3d_m: Vec<[f64; BLOCK]>,
    included_rad: Vec<[f64; BLOCK]>,
}

impl Block {
    fn new(markers: usize, segments: usize, joints: usize) -> Block {
        Block {
            first_frame: 0,
            len: 0,
            points_m: vec![[[0.0; 2]; BLOCK]; markers],
            translation_m: [[0.0; 2]; BLOCK],
            lengths_m: vec![[0.0; BLOCK]; segments],
            counts: vec![(0, 0); segments],
            directions_rad: vec![[0.0; BLOCK]; segments],
            alpha_rad: vec![[0.0; BLOCK]; joints],
            theta_rad: vec![[0.0; BLOCK]; joints],
            flexion_rad: vec![[0.0; BLOCK]; joints],
            rotation_rad: [f64::NAN; BLOCK],
            lengths_3d_m: vec![[f64::NAN; BLOCK]; segments],
            included_rad: vec![[f64::NAN; BLOCK]; joints],
        }
    }

    /// The trial's index of the block's first frame.
    pub fn first_frame(&self) -> usize {
        self.first_frame
    }

    /// Frames in the block.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Chain marker `k` in the picture plane ([`Kinematics::points_m`]); stale unless asked
    /// for ([`Want::points`]) or needed by a series asked for.
    pub fn points_m(&self, k: usize) -> &[[f64; 2]] {
        self.points_m.get(k).map_or(&[], |p| &p[..self.len])
    }

    /// The root's translation ([`crate::RootSeries::translation_m`]).
    pub fn translation_m(&self) -> &[[f64; 2]] {
        &self.translation_m[..self.len]
    }

    /// Segment `s`'s length ([`crate::SegmentSeries::lengths_m`]); stale unless asked for or
    /// needed, as the points.
    pub fn lengths_m(&self, s: usize) -> &[f64] {
        self.lengths_m.get(s).map_or(&[], |p| &p[..self.len])
    }

    /// Segment `s`'s frames with a length and frames shorter than [`MIN_SEGMENT_LENGTH_M`],
    /// in this block.
    pub fn counts(&self, s: usize) -> (usize, usize) {
        self.counts.get(s).copied().unwrap_or((0, 0))
    }

    /// Segment `s`'s unwrapped direction ([`crate::SegmentSeries::angle_rad`]).
    pub fn direction_rad(&self, s: usize) -> &[f64] {
        self.directions_rad.get(s).map_or(&[], |p| &p[..self.len])
    }

    /// Joint `j`'s α ([`crate::JointSeries::alpha_rad`]).
    pub fn alpha_rad(&self, j: usize) -> &[f64] {
        self.alpha_rad.get(j).map_or(&[], |p| &p[..self.len])
    }

    /// Joint `j`'s θ ([`crate::JointSeries::theta_rad`]).
    pub fn theta_rad(&self, j: usize) -> &[f64] {
        self.theta_rad.get(j).map_or(&[], |p| &p[..self.len])
    }

    /// Joint `j`'s clinical angle ([`crate::JointSeries::flexion_rad`]).
    pub fn flexion_rad(&self, j: usize) -> &[f64] {
        self.flexion_rad.get(j).map_or(&[], |p| &p[..self.len])
    }

    /// The trunk's rotation ([`crate::RootSeries::rotation_rad`]).
    pub fn rotation_rad(&self) -> &[f64] {
        &self.rotation_rad[..self.len]
    }

    /// A 3-D trial's segment `s` length in space ([`crate::SegmentSeries::lengths_3d_m`]); NaN
    /// for planar data.
    pub fn length_3d_m(&self, s: usize) -> &[f64] {
        self.lengths_3d_m.get(s).map_or(&[], |p| &p[..self.len])
    }

    /// A 3-D trial's included angle at joint `j` ([`crate::JointSeries::included_rad`]); NaN
    /// for planar data.
    pub fn included_rad(&self, j: usize) -> &[f64] {
        self.included_rad.get(j).map_or(&[], |p| &p[..self.len])
    }
}

/// A segment's length over the trial.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SegmentStats {
    /// Mean and population SD of the length in the picture plane ([`mean_sd`]).
    pub length_m: (f64, f64),
    /// The same in space, for a 3-D trial.
    pub length_3d_m: Option<(f64, f64)>,
    /// Frames with a length.
    pub present: usize,
    /// Frames where the two markers are closer than [`MIN_SEGMENT_LENGTH_M`].
    pub coincident: usize,
}

/// A joint's angles over the trial.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointStats {
    /// Frames without α.
    pub missing: usize,
    /// Smallest and largest clinical angle (frame order, `f64::min`/`max`).
    pub flexion_range_rad: Option<(f64, f64)>,
    /// Smallest and largest θ.
    pub theta_range_rad: Option<(f64, f64)>,
    /// The clinical angle of largest magnitude beyond π (the first such), or 0.
    pub beyond_rad: f64,
}

/// What a trial's kinematics come to, without their series.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub segments: Vec<SegmentStats>,
    pub joints: Vec<JointStats>,
    /// [`crate::reconstruct`]'s RMS error per chain marker, metres (0 for a marker alone,
    /// [`Chain::single`]: it is its own reconstruction).
    pub reconstruction_rms_m: Vec<f64>,
    /// [`Kinematics::warnings`].
    pub warnings: Vec<String>,
}

/// `min`/`max` of the finite values folded in frame order (the text report's ranges).
#[derive(Clone, Copy, Default)]
struct Range(Option<(f64, f64)>);

impl Range {
    #[inline]
    fn push(&mut self, t: f64) {
        if t.is_finite() {
            self.0 = Some(match self.0 {
                None => (t, t),
                Some((lo, hi)) => (lo.min(t), hi.max(t)),
            });
        }
    }
}

/// A track's first present position in the plane (the root's, from which its translation
/// is measured).
fn first_present(o: &PlaneOrientation, track: &[[f64; 3]]) -> Option<[f64; 2]> {
    track.iter().map(|&p| plane::project_point(o, p)).find(|p| p[0].is_finite())
}

/// A clinical angle's largest magnitude beyond π, as the materialized pass tracks it.
#[inline]
pub(crate) fn track_beyond(worst: &mut f64, f: f64) {
    if f.abs() > PI + 1e-9 && f.abs() > worst.abs() {
        *worst = f;
    }
}

impl Chain {
    /// Finds `model`'s chain in `trial` (or takes `resolved`, see [`crate::analyze_resolved`])
    /// and chooses the picture plane; checks the trial and that some frame has a segment.
    pub fn new(
        trial: &Trial,
        model: &Model,
        options: &Options,
        resolved: Option<Resolved>,
    ) -> Result<Chain, KinematicsError> {
        trial.check()?;
        if model.chain.len() < 2
            || model.segments.len() + 1 != model.chain.len()
            || model.clinical.len() + 2 != model.chain.len()
        {
            return Err(KinematicsError::ShortChain {
                model: model.name.clone(),
                markers: model.chain.len(),
                segments: model.segments.len(),
                rules: model.clinical.len(),
            });
        }
        let valid =
            |r: &Resolved| r.indices.len() == model.chain.len() && r.indices.iter().all(|&k| k < trial.markers.len());
        debug_assert!(resolved.as_ref().is_none_or(valid), "a chain resolved beforehand does not fit the trial");
        let resolved = match resolved {
            Some(r) if valid(&r) => r,
            _ => model.resolve_side(trial, options.side)?,
        };
        let chain = resolved.indices;
        let (orientation, plane_rule) = crate::project_with_rule(trial, &chain, options)?;
        let n = trial.n_frames();
        let segment_somewhere = chain
            .windows(2)
            .any(|w| (0..n).any(|i| trial.markers[w[0]].is_present(i) && trial.markers[w[1]].is_present(i)));
        if !segment_somewhere {
            return Err(KinematicsError::NothingPresent {
                markers: chain.iter().map(|&k| trial.markers[k].name.as_str()).collect::<Vec<_>>().join(", "),
            });
        }
        let project = |p: [f64; 3]| plane::project_point(&orientation, p);
        let (root, trunk) = (&trial.markers[chain[0]].positions_m, &trial.markers[chain[1]].positions_m);
        let first_root = first_present(&orientation, root);
        let first_trunk = root.iter().zip(trunk).find_map(|(&a, &b)| {
            let (a, b) = (project(a), project(b));
            let v = [b[0] - a[0], b[1] - a[1]];
            let l = crate::len(v);
            (l.is_finite() && l >= MIN_SEGMENT_LENGTH_M).then_some(v)
        });
        Ok(Chain {
            model: model.name.clone(),
            chain: model.chain.clone(),
            names: chain.iter().map(|&k| trial.markers[k].name.clone()).collect(),
            labels: chain.iter().map(|&k| trial.markers[k].label.clone()).collect(),
            segments: model.segments.clone(),
            clinical: model.clinical.clone(),
            orientation,
            plane_rule,
            side: resolved.side,
            side_not_found: options.side.filter(|_| resolved.side.is_none()),
            dims: trial.dims,
            n_frames: n,
            first_root,
            first_trunk,
            indices: chain,
        })
    }

    /// One marker alone (the `ball` model): its track in the plane `orientation` and the
    /// translation from its first present position; no segments, no joints, no rotation.
    pub fn single(
        trial: &Trial,
        marker: usize,
        model: &str,
        orientation: PlaneOrientation,
        plane_rule: String,
    ) -> Chain {
        let m = trial.markers.get(marker);
        let first_root = m.and_then(|m| first_present(&orientation, &m.positions_m));
        Chain {
            model: model.to_string(),
            chain: m.map(|m| m.name.clone()).into_iter().collect(),
            indices: vec![marker],
            names: m.map(|m| m.name.clone()).into_iter().collect(),
            labels: m.map(|m| m.label.clone()).into_iter().collect(),
            segments: Vec::new(),
            clinical: Vec::new(),
            orientation,
            plane_rule,
            side: None,
            side_not_found: None,
            dims: trial.dims,
            n_frames: trial.n_frames(),
            first_root,
            first_trunk: None,
        }
    }

    /// The chain's markers' positions in the lab, root first.
    fn positions<'t>(&self, trial: &'t Trial) -> Vec<&'t [[f64; 3]]> {
        self.indices.iter().map(|&k| trial.markers.get(k).map_or(&[][..], |m| m.positions_m.as_slice())).collect()
    }

    pub(crate) fn ends<'a>(&'a self, positions: &'a [&'a [[f64; 3]]]) -> Ends<'a> {
        Ends { positions, orientation: &self.orientation, first_root: self.first_root, first_trunk: self.first_trunk }
    }

    /// Whether `trial` has the chain's markers over the chain's frames (the one it was found
    /// in, or one like it).
    pub fn fits(&self, trial: &Trial) -> bool {
        trial.n_frames() == self.n_frames
            && self.indices.iter().all(|&k| trial.markers.get(k).is_some_and(|m| m.positions_m.len() == self.n_frames))
    }

    /// Frames of the trial.
    pub fn n_frames(&self) -> usize {
        self.n_frames
    }

    /// The chain's markers in the picture plane, every frame (what a release's detection reads).
    pub fn points_m(&self, trial: &Trial) -> Vec<Vec<[f64; 2]>> {
        self.positions(trial).into_iter().map(|p| plane::project_track(&self.orientation, p)).collect()
    }

    /// Calls `f` with every [`BLOCK`] frames of the series `want` asks for, in frame order:
    /// the same bits as [`Chain::kinematics`]'s series. (Given a trial the chain does not fit,
    /// [`Chain::fits`], only the frames every chain marker has.)
    pub fn blocks(&self, trial: &Trial, want: Want, mut f: impl FnMut(&Block)) {
        self.blocks_while(trial, want, |b| {
            f(b);
            true
        });
    }

    /// [`Chain::blocks`] until `f` says false.
    fn blocks_while(&self, trial: &Trial, want: Want, mut f: impl FnMut(&Block) -> bool) {
        let positions = self.positions(trial);
        let n = positions.iter().map(|p| p.len()).min().unwrap_or(0).min(self.n_frames);
        let (n_seg, n_joint) = (self.indices.len().saturating_sub(1), self.n_joints());
        let ends = self.ends(&positions);
        let mut block = Block::new(positions.len(), n_seg, n_joint);
        let mut directions = vec![ContinuousUnwrap::default(); n_seg];
        let mut theta = vec![PaperUnwrap::default(); n_joint];
        let mut flexion = vec![ContinuousUnwrap::default(); n_joint];
        let mut rotation = PaperUnwrap::default();
        let in_space = want.in_space && self.dims == 3;
        for f0 in (0..n).step_by(BLOCK) {
            let m = BLOCK.min(n - f0);
            block.first_frame = f0;
            block.len = m;
            if self.first_trunk.is_none() {
                block.rotation_rad = [f64::NAN; BLOCK];
            }
            let part = Part {
                first_frame: f0,
                points_m: block.points_m.iter_mut().map(|p| &mut p[..m]).collect(),
                translation_m: &mut block.translation_m[..m],
                lengths_m: block.lengths_m.iter_mut().map(|p| &mut p[..m]).collect(),
                segment_angle_rad: block.directions_rad.iter_mut().map(|p| &mut p[..m]).collect(),
                alpha_rad: block.alpha_rad.iter_mut().map(|p| &mut p[..m]).collect(),
                flexion_rad: block.flexion_rad.iter_mut().map(|p| &mut p[..m]).collect(),
                rotation_rad: &mut block.rotation_rad[..m],
            };
            block.counts = per_frame(&ends, &self.clinical, part, want);
            for (s, u) in directions.iter_mut().enumerate().filter(|(s, _)| want.wants_direction(*s)) {
                block.directions_rad[s][..m].iter_mut().for_each(|a| *a = u.push(*a));
            }
            for j in (0..n_joint).filter(|&j| want.wants_joint(j)) {
                for i in 0..m {
                    block.theta_rad[j][i] = theta[j].push(block.alpha_rad[j][i]);
                    block.flexion_rad[j][i] = flexion[j].push(block.flexion_rad[j][i]);
                }
            }
            if want.wants_rotation() {
                block.rotation_rad[..m].iter_mut().for_each(|a| *a = rotation.push(*a));
            }
            if in_space {
                for s in 0..n_seg {
                    let (a, b) = (&positions[s][f0..f0 + m], &positions[s + 1][f0..f0 + m]);
                    for (o, (&a, &b)) in block.lengths_3d_m[s][..m].iter_mut().zip(a.iter().zip(b)) {
                        *o = len3(sub3(b, a));
                    }
                }
                for j in 0..n_joint {
                    let [p, q, r] = [j, j + 1, j + 2].map(|k| &positions[k][f0..f0 + m]);
                    crate::included_block(p, q, r, &mut block.included_rad[j][..m]);
                }
            }
            if !f(&block) {
                return;
            }
        }
    }

    /// [`Chain::blocks`] on another thread, ahead of `consume`: `fill` draws values from each
    /// block (in frame order), `consume` is given them in order, some thousands at a time, on
    /// this thread. For a long trial (at least 2¹⁶ frames) and a thread budget of two or more;
    /// otherwise all on this thread. The first error of `consume` ends it and is returned.
    pub fn values_ahead<E>(
        &self,
        trial: &Trial,
        want: Want,
        fill: impl Fn(&Block, &mut Vec<f64>) + Sync,
        mut consume: impl FnMut(&[f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        const CHUNK: usize = 1 << 14;
        let produce = |send: &mut dyn FnMut(Vec<f64>) -> bool| {
            let mut buf = Vec::with_capacity(2 * CHUNK);
            let mut open = true;
            self.blocks_while(trial, want, |b| {
                fill(b, &mut buf);
                if buf.len() >= CHUNK {
                    open = send(std::mem::replace(&mut buf, Vec::with_capacity(2 * CHUNK)));
                }
                open
            });
            if open && !buf.is_empty() {
                send(buf);
            }
        };
        if self.n_frames < crate::PARALLEL_FRAMES || kinanim_core::threads::budget() < 2 {
            let mut result = Ok(());
            produce(&mut |v| {
                result = consume(&v);
                result.is_ok()
            });
            return result;
        }
        let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<f64>>(4);
        std::thread::scope(|scope| {
            let ahead = scope.spawn(move || produce(&mut |v| tx.send(v).is_ok()));
            let mut result = Ok(());
            for v in rx.iter() {
                result = consume(&v);
                if result.is_err() {
                    break;
                }
            }
            // The computing thread stops at its next chunk once nothing receives.
            drop(rx);
            kinanim_core::threads::join(ahead);
            result
        })
    }

    /// The trial's summary from two passes of [`Chain::blocks`]: the same numbers as
    /// [`Chain::kinematics`] and [`crate::reconstruct`] give, without keeping a series.
    pub fn summary(&self, trial: &Trial) -> Result<Summary, KinematicsError> {
        if !self.fits(trial) {
            return Err(KinematicsError::OtherTrial);
        }
        let (n_seg, n_joint) = (self.indices.len().saturating_sub(1), self.n_joints());
        let in_space = self.dims == 3;
        // Pass 1: counts, sums, ranges.
        let mut counts = vec![(0usize, 0usize); n_seg];
        let mut sums = vec![(0usize, 0.0f64); n_seg];
        let mut sums_3d = vec![(0usize, 0.0f64); n_seg];
        let mut missing = vec![0usize; n_joint];
        let mut flexion = vec![Range::default(); n_joint];
        let mut theta = vec![Range::default(); n_joint];
        let mut beyond = vec![0.0f64; n_joint];
        self.blocks(trial, Want::ALL, |b| {
            for s in 0..n_seg {
                let c = b.counts(s);
                counts[s].0 += c.0;
                counts[s].1 += c.1;
                for &l in b.lengths_m(s).iter().filter(|l| l.is_finite()) {
                    sums[s].0 += 1;
                    sums[s].1 += l;
                }
                if in_space {
                    for &l in b.length_3d_m(s).iter().filter(|l| l.is_finite()) {
                        sums_3d[s].0 += 1;
                        sums_3d[s].1 += l;
                    }
                }
            }
            for j in 0..n_joint {
                missing[j] += b.alpha_rad(j).iter().filter(|a| a.is_nan()).count();
                for &f in b.flexion_rad(j) {
                    flexion[j].push(f);
                    track_beyond(&mut beyond[j], f);
                }
                for &t in b.theta_rad(j) {
                    theta[j].push(t);
                }
            }
        });
        check_coincident(self, &counts)?;
        let mean = |(n, sum): (usize, f64)| if n == 0 { f64::NAN } else { sum / n as f64 };
        let means: Vec<f64> = sums.iter().map(|&s| mean(s)).collect();
        let means_3d: Vec<f64> = sums_3d.iter().map(|&s| mean(s)).collect();
        // Pass 2: the deviations from the means, and the chain rebuilt with the mean lengths.
        let mut squares = vec![0.0f64; n_seg];
        let mut squares_3d = vec![0.0f64; n_seg];
        let markers = self.indices.len();
        let mut errors = vec![(0.0f64, 0usize); markers];
        let base_dir = self.first_trunk.map_or(f64::NAN, |v| atan2::atan2(v[1], v[0]));
        let first_root = self.first_root.unwrap_or([f64::NAN; 2]);
        let mut want = Want::NONE.points().rotation();
        for j in 0..n_joint {
            want = want.joint(j);
        }
        if in_space {
            want = want.in_space();
        }
        let (mut alpha, mut rebuilt) = (vec![0.0; n_joint], Vec::with_capacity(markers));
        self.blocks(trial, want, |b| {
            for s in 0..n_seg {
                for &l in b.lengths_m(s).iter().filter(|l| l.is_finite()) {
                    squares[s] += (l - means[s]) * (l - means[s]);
                }
                if in_space {
                    for &l in b.length_3d_m(s).iter().filter(|l| l.is_finite()) {
                        squares_3d[s] += (l - means_3d[s]) * (l - means_3d[s]);
                    }
                }
            }
            if n_seg == 0 {
                return;
            }
            for i in 0..b.len() {
                let t = b.translation_m()[i];
                let root = [first_root[0] + t[0], first_root[1] + t[1]];
                for (j, a) in alpha.iter_mut().enumerate() {
                    *a = b.alpha_rad(j)[i];
                }
                crate::forward_into(root, base_dir + b.rotation_rad()[i], &alpha, &means, &mut rebuilt);
                for (k, (e, p)) in errors.iter_mut().zip(&rebuilt).enumerate() {
                    let a = b.points_m(k)[i];
                    let e2 = (a[0] - p[0]).powi(2) + (a[1] - p[1]).powi(2);
                    if e2.is_finite() {
                        e.0 += e2;
                        e.1 += 1;
                    }
                }
            }
        });
        let sd = |(n, _): (usize, f64), sq: f64| if n == 0 { f64::NAN } else { (sq / n as f64).sqrt() };
        let segments: Vec<SegmentStats> = (0..n_seg)
            .map(|s| SegmentStats {
                length_m: (means[s], sd(sums[s], squares[s])),
                length_3d_m: in_space.then(|| (means_3d[s], sd(sums_3d[s], squares_3d[s]))),
                present: counts[s].0,
                coincident: counts[s].1,
            })
            .collect();
        let joints: Vec<JointStats> = (0..n_joint)
            .map(|j| JointStats {
                missing: missing[j],
                flexion_range_rad: flexion[j].0,
                theta_range_rad: theta[j].0,
                beyond_rad: beyond[j],
            })
            .collect();
        // A marker alone is its own reconstruction.
        let reconstruction_rms_m = errors
            .iter()
            .map(|&(sum, count)| match (n_seg, count) {
                (0, _) => 0.0,
                (_, 0) => f64::NAN,
                _ => (sum / count as f64).sqrt(),
            })
            .collect();
        let warnings = warnings(self, &segments, &beyond);
        Ok(Summary { segments, joints, reconstruction_rms_m, warnings })
    }

    /// Every series kept ([`crate::analyze`]).
    pub fn kinematics(&self, trial: &Trial) -> Result<Kinematics, KinematicsError> {
        crate::materialize(self, trial)
    }
}

/// A segment whose markers coincide wherever both are present is an error.
pub(crate) fn check_coincident(chain: &Chain, counts: &[(usize, usize)]) -> Result<(), KinematicsError> {
    for (s, &(present, coincident)) in counts.iter().enumerate() {
        if present > 0 && coincident == present {
            return Err(KinematicsError::CoincidentEverywhere {
                segment: chain.segments.get(s).cloned().unwrap_or_default(),
                from: chain.names.get(s).cloned().unwrap_or_default(),
                to: chain.names.get(s + 1).cloned().unwrap_or_default(),
            });
        }
    }
    Ok(())
}

/// What the kinematics warn of: coincident markers, segments varying in length, a side asked
/// for that the labels do not carry, a chain of no body's size, clinical angles past a fold.
pub(crate) fn warnings(chain: &Chain, segments: &[SegmentStats], beyond_rad: &[f64]) -> Vec<String> {
    let mut warnings = Vec::new();
    for (s, st) in segments.iter().enumerate() {
        let name = chain.segments.get(s).map_or("", String::as_str);
        let from = chain.names.get(s).map_or("", String::as_str);
        let to = chain.names.get(s + 1).map_or("", String::as_str);
        let coincident = st.coincident;
        if coincident > 0 {
            warnings.push(format!(
                "segment {name} ({from} → {to}) is shorter than 1e-9 m in {coincident} frame(s): those frames' angles are missing"
            ));
        }
        // In space a segment is rigid whatever the plane: a length that varies there is the
        // markers'; one that varies only in the picture plane is motion out of it.
        let (mean, sd) = st.length_m;
        let varies = |(mean, sd): (f64, f64)| mean > 0.0 && sd / mean > LENGTH_VARIATION_WARNING;
        let segment = format!("segment {name} ({from} → {to})");
        match st.length_3d_m {
            Some((m3, sd3)) if varies((m3, sd3)) => warnings.push(format!(
                "{segment} varies in length in space by {:.0} % (SD/mean {sd3:.4} m / {m3:.4} m): a swapped or \
                 mislabelled marker, or one moving on the skin",
                100.0 * sd3 / m3
            )),
            Some((m3, sd3)) if varies((mean, sd)) => warnings.push(format!(
                "{segment} varies in length in the picture plane by {:.0} % (SD/mean {sd:.4} m / {mean:.4} m), in \
                 space by {:.1} %: a wrong plane (see --plane) or movement out of the plane; the planar angles are \
                 its projection's",
                100.0 * sd / mean,
                100.0 * sd3 / m3
            )),
            None if varies((mean, sd)) => warnings.push(format!(
                "{segment} varies in length by {:.0} % (SD/mean {sd:.4} m / {mean:.4} m): a wrong plane (see \
                 --plane), movement out of the plane, or a swapped or mislabelled marker",
                100.0 * sd / mean
            )),
            _ => {}
        }
    }
    if let Some(wanted) = chain.side_not_found {
        warnings.push(format!(
            "--side {} was given, but no label of the chain carries a side ({}): the model names its markers exactly",
            wanted.name(),
            chain.labels.join(", ")
        ));
    }
    // A human chain is a metre or two: tens of metres (or millimetres) mean a wrong unit.
    let chain_length_m: f64 = segments.iter().map(|s| s.length_m.0).filter(|l| l.is_finite()).sum();
    if chain_length_m > 5.0 || (chain_length_m > 0.0 && chain_length_m < 0.02) {
        warnings.push(format!(
            "the chain's segments add up to {chain_length_m:.4} m, not a body's size: check the length unit (--units)"
        ));
    }
    for (j, &beyond) in beyond_rad.iter().enumerate() {
        if beyond != 0.0 {
            warnings.push(format!(
                "joint {}'s clinical angle reaches {:.1}°, past a full fold: swapped or mislabelled markers, the other \
                 body side, or the wrong plane",
                chain.chain.get(j + 1).map_or("", String::as_str),
                beyond.to_degrees()
            ));
        }
    }
    warnings
}

/// [`mean_sd`] as [`Summary`] computes it, for the kept series.
pub(crate) fn stats(lengths_m: &[f64], lengths_3d_m: Option<&[f64]>, counts: (usize, usize)) -> SegmentStats {
    SegmentStats {
        length_m: mean_sd(lengths_m.iter().copied()),
        length_3d_m: lengths_3d_m.map(|l| mean_sd(l.iter().copied())),
        present: counts.0,
        coincident: counts.1,
    }
}
