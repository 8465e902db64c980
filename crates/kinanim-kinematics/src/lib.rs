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

pub mod euler;
pub mod model;
pub mod plane;
pub mod segments;

use std::f64::consts::PI;

use kinanim_core::Trial;
pub use model::{Clinical, Model, ModelError, Neutral, Resolved, Side, Turn};
pub use plane::{PlaneOrientation, PlaneSpec, SignedAxis};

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
}

/// One segment's vectors over the trial.
#[derive(Clone, Debug)]
pub struct SegmentSeries {
    pub name: String,
    pub from: String,
    pub to: String,
    /// `p_to − p_from` per frame, metres, NaN where either marker is missing.
    pub vectors_m: Vec<[f64; 2]>,
    pub lengths_m: Vec<f64>,
    /// The direction of `vectors_m`, counterclockwise from the picture's right (seen from the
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
    pub marker: String,
    /// Root position per frame, metres, in the picture plane.
    pub position_m: Vec<[f64; 2]>,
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

fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn len3(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// The angle between two vectors in space, in [0, π] (`atan2(|a × b|, a · b)`, accurate near 0
/// and π); NaN where either is missing or of zero length.
pub fn included_angle(a: [f64; 3], b: [f64; 3]) -> f64 {
    let c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    if !(len3(a) > 0.0 && len3(b) > 0.0) {
        return f64::NAN;
    }
    len3(c).atan2(d)
}

/// The signed angle from `a` to `b`, in (−π, π].
pub fn signed_angle(a: [f64; 2], b: [f64; 2]) -> f64 {
    let cross = a[0] * b[1] - a[1] * b[0];
    let dot = a[0] * b[0] + a[1] * b[1];
    let t = cross.atan2(dot);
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
fn len(v: [f64; 2]) -> f64 {
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

/// The paper's rotation since the first frame: `θ_1 = 0`, `θ_n = θ_(n−1) + (α_n − α_(n−1))`, with
/// the term replaced by `sign(α_(n−1))·(2π − |α_n| − |α_(n−1)|)` where α passes through ±π
/// (the difference exceeds π). Missing angles (NaN) give NaN; the recurrence carries on across
/// a gap from the last present angle, and counts from the first present one.
pub fn unwrap_paper(alpha: &[f64]) -> Vec<f64> {
    let mut out = vec![f64::NAN; alpha.len()];
    let mut last: Option<(f64, f64)> = None; // (α, θ) at the last present frame
    for (i, &a) in alpha.iter().enumerate() {
        if a.is_nan() {
            continue;
        }
        let theta = match last {
            None => 0.0,
            Some((prev, theta_prev)) => {
                let d = a - prev;
                let step = if d.abs() > PI { prev.signum() * (2.0 * PI - a.abs() - prev.abs()) } else { d };
                theta_prev + step
            }
        };
        out[i] = theta;
        last = Some((a, theta));
    }
    out
}

/// Continues an angle series without jumps: the first present value as it is, then each
/// present value moved by whole turns to lie within π of the previous present one. NaN stays.
pub fn unwrap_continuous(angles: &[f64]) -> Vec<f64> {
    let mut out = vec![f64::NAN; angles.len()];
    let mut last: Option<f64> = None;
    for (o, &a) in out.iter_mut().zip(angles) {
        if a.is_nan() {
            continue;
        }
        let v = match last {
            None => a,
            Some(prev) => prev + model::wrap_pi(a - prev),
        };
        *o = v;
        last = Some(v);
    }
    out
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
    let points = chain
        .iter()
        .map(|&k| trial.markers[k].positions_m.iter().map(|&p| plane::project_point(&orientation, p)).collect())
        .collect();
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
    let resolved = model.resolve_side(trial, options.side)?;
    let chain = resolved.indices;
    let (orientation, plane_rule) = project_with_rule(trial, &chain, options)?;
    let points: Vec<Vec<[f64; 2]>> = chain
        .iter()
        .map(|&k| trial.markers[k].positions_m.iter().map(|&p| plane::project_point(&orientation, p)).collect())
        .collect();
    let n = trial.n_frames();
    let segment_somewhere = chain
        .windows(2)
        .any(|w| (0..n).any(|i| trial.markers[w[0]].is_present(i) && trial.markers[w[1]].is_present(i)));
    if !segment_somewhere {
        return Err(KinematicsError::NothingPresent {
            markers: chain.iter().map(|&k| trial.markers[k].name.as_str()).collect::<Vec<_>>().join(", "),
        });
    }
    let mut warnings = Vec::new();
    let mut segments = Vec::with_capacity(chain.len() - 1);
    for s in 0..chain.len() - 1 {
        let (a, b) = (&points[s], &points[s + 1]);
        let vectors_m: Vec<[f64; 2]> = (0..n).map(|i| [b[i][0] - a[i][0], b[i][1] - a[i][1]]).collect();
        let mut lengths_m: Vec<f64> = vectors_m.iter().map(|&v| len(v)).collect();
        let (from, to) = (trial.markers[chain[s]].name.clone(), trial.markers[chain[s + 1]].name.clone());
        let coincident = lengths_m.iter().filter(|l| **l < MIN_SEGMENT_LENGTH_M).count();
        let present = lengths_m.iter().filter(|l| !l.is_nan()).count();
        if present > 0 && coincident == present {
            return Err(KinematicsError::CoincidentEverywhere { segment: model.segments[s].clone(), from, to });
        }
        if coincident > 0 {
            warnings.push(format!(
                "segment {} ({from} → {to}) is shorter than 1e-9 m in {coincident} frame(s): those frames' angles are missing",
                model.segments[s]
            ));
            for l in lengths_m.iter_mut().filter(|l| **l < MIN_SEGMENT_LENGTH_M) {
                *l = f64::NAN;
            }
        }
        let lengths_3d_m: Option<Vec<f64>> = (trial.dims == 3).then(|| {
            let (a, b) = (&trial.markers[chain[s]].positions_m, &trial.markers[chain[s + 1]].positions_m);
            (0..n).map(|i| len3(sub3(b[i], a[i]))).collect()
        });
        // In space a segment is rigid whatever the plane: a length that varies there is the
        // markers'; one that varies only in the picture plane is motion out of it.
        let (mean, sd) = mean_sd(lengths_m.iter().copied());
        let in_space = lengths_3d_m.as_deref().map(|l| mean_sd(l.iter().copied()));
        let varies = |(mean, sd): (f64, f64)| mean > 0.0 && sd / mean > LENGTH_VARIATION_WARNING;
        let segment = format!("segment {} ({from} → {to})", model.segments[s]);
        match in_space {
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
        let raw_angle: Vec<f64> = vectors_m
            .iter()
            .zip(&lengths_m)
            .map(|(v, l)| if l.is_finite() { v[1].atan2(v[0]) } else { f64::NAN })
            .collect();
        let angle_rad = unwrap_continuous(&raw_angle);
        segments.push(SegmentSeries {
            name: model.segments[s].clone(),
            from,
            to,
            vectors_m,
            lengths_m,
            angle_rad,
            lengths_3d_m,
        });
    }
    if let (Some(wanted), None) = (options.side, resolved.side) {
        warnings.push(format!(
            "--side {} was given, but no label of the chain carries a side ({}): the model names its markers exactly",
            wanted.name(),
            chain.iter().map(|&k| trial.markers[k].label.as_str()).collect::<Vec<_>>().join(", ")
        ));
    }
    // A human chain is a metre or two: tens of metres (or millimetres) mean a wrong unit.
    let chain_length_m: f64 = segments.iter().map(|s| s.length_stats_m().0).filter(|l| l.is_finite()).sum();
    if chain_length_m > 5.0 || (chain_length_m > 0.0 && chain_length_m < 0.02) {
        warnings.push(format!(
            "the chain's segments add up to {chain_length_m:.4} m, not a body's size: check the length unit (--units)"
        ));
    }
    let joints: Vec<JointSeries> = (0..chain.len() - 2)
        .map(|j| {
            let alpha_rad: Vec<f64> =
                (0..n).map(|i| joint_angle(segments[j].vectors_m[i], segments[j + 1].vectors_m[i])).collect();
            let theta_rad = unwrap_paper(&alpha_rad);
            let rule = model.clinical[j];
            let clinical: Vec<f64> =
                alpha_rad.iter().map(|&a| if a.is_nan() { a } else { rule.angle_rad(a) }).collect();
            let flexion_rad = unwrap_continuous(&clinical);
            let included_rad = (trial.dims == 3).then(|| {
                let [p, q, r] = [chain[j], chain[j + 1], chain[j + 2]].map(|k| &trial.markers[k].positions_m);
                (0..n).map(|i| included_angle(sub3(p[i], q[i]), sub3(r[i], q[i]))).collect()
            });
            JointSeries { name: model.chain[j + 1].clone(), alpha_rad, theta_rad, flexion_rad, included_rad }
        })
        .collect();
    for j in &joints {
        let beyond = j.flexion_rad.iter().copied().filter(|f| f.abs() > PI + 1e-9).fold(0.0f64, |m, f| {
            if f.abs() > m.abs() {
                f
            } else {
                m
            }
        });
        if beyond != 0.0 {
            warnings.push(format!(
                "joint {}'s clinical angle reaches {:.1}°, past a full fold: swapped or mislabelled markers, the other \
                 body side, or the wrong plane",
                j.name,
                beyond.to_degrees()
            ));
        }
    }
    let root_pos = points[0].clone();
    let first_root = root_pos.iter().find(|p| p[0].is_finite()).copied();
    let translation_m = root_pos
        .iter()
        .map(|p| match first_root {
            Some(f) => [p[0] - f[0], p[1] - f[1]],
            None => [f64::NAN; 2],
        })
        .collect();
    let trunk = &segments[0];
    let first_trunk = trunk.vectors_m.iter().zip(&trunk.lengths_m).find(|(_, l)| l.is_finite()).map(|(v, _)| *v);
    let phi_raw: Vec<f64> = trunk
        .vectors_m
        .iter()
        .zip(&trunk.lengths_m)
        .map(|(&v, l)| match first_trunk {
            Some(f) if l.is_finite() => signed_angle(f, v),
            _ => f64::NAN,
        })
        .collect();
    let rotation_rad = unwrap_paper(&phi_raw);
    Ok(Kinematics {
        model: model.name.clone(),
        chain: model.chain.clone(),
        orientation,
        plane_rule,
        side: resolved.side,
        labels: chain.iter().map(|&k| trial.markers[k].label.clone()).collect(),
        root: RootSeries { marker: model.chain[0].clone(), position_m: root_pos, translation_m, rotation_rad },
        depth_m: (trial.dims == 3).then(|| {
            chain
                .iter()
                .map(|&k| trial.markers[k].positions_m.iter().map(|&p| plane::depth_point(&orientation, p)).collect())
                .collect()
        }),
        points_m: points,
        segments,
        joints,
        warnings,
    })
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
    out
}

/// Rebuilds every chain marker from [`Kinematics`] with the mean segment lengths, and reports
/// each marker's RMS error: what the paper's constant-length assumption costs.
pub fn reconstruct(kin: &Kinematics) -> Reconstruction {
    let lengths_m: Vec<f64> = kin.segments.iter().map(|s| s.length_stats_m().0).collect();
    let n = kin.root.position_m.len();
    let m = kin.points_m.len();
    let trunk0 = kin.segments.first().and_then(|s| s.vectors_m.iter().zip(&s.lengths_m).find(|(_, l)| l.is_finite()));
    let base_dir = trunk0.map(|(v, _)| v[1].atan2(v[0])).unwrap_or(f64::NAN);
    let first_root = kin.root.position_m.iter().find(|p| p[0].is_finite()).copied().unwrap_or([f64::NAN; 2]);
    let mut points_m: Vec<Vec<[f64; 2]>> = (0..m).map(|_| Vec::with_capacity(n)).collect();
    let mut alpha = vec![0.0; kin.joints.len()];
    for i in 0..n {
        let t = kin.root.translation_m[i];
        let root = [first_root[0] + t[0], first_root[1] + t[1]];
        for (a, j) in alpha.iter_mut().zip(&kin.joints) {
            *a = j.alpha_rad[i];
        }
        let pts = forward(root, base_dir + kin.root.rotation_rad[i], &alpha, &lengths_m);
        for (col, p) in points_m.iter_mut().zip(pts) {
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
