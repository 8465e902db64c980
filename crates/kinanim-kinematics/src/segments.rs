//! Segment coordinate systems from three markers each, and joint angles as intrinsic
//! (moving-axis) Euler/Cardan sequences, as the ISB recommends (Wu et al. 2002, 2005).
//!
//! A segments file (TOML) names each segment's frame and each joint's sequence:
//!
//! ```toml
//! [[segment]]
//! name = "forearm"
//! origin = "wrist_centre"   # the frame's origin: a marker
//! axis = "y"                # this axis points from `origin` to `toward`
//! toward = "elbow_centre"
//! plane_axis = "x"          # this axis lies in the plane of origin, toward and `plane`,
//! plane = "radial_styloid"  # on `plane`'s side
//!
//! [[joint]]
//! name = "elbow"
//! proximal = "upper_arm"
//! distal = "forearm"
//! sequence = "ZXY"          # any of the 12 (`XYX` … `ZYZ`)
//! ```
//!
//! Instead of a third marker, the plane axis may follow a joint axis: through two markers
//! (`along = ["EM", "EL"]`, from the first toward the second, as the line through a joint's
//! epicondyles) or another segment's axis (`along_axis = "upper_arm.z"`, the axis a hinge
//! shares with its proximal segment); the plane axis is its part square to `axis`:
//!
//! ```toml
//! [[segment]]
//! name = "shank"
//! origin = "ankle_centre"
//! axis = "y"
//! toward = "knee_centre"
//! plane_axis = "z"
//! along = ["KM", "KL"]      # or: along_axis = "thigh.z"
//! ```
//!
//! A marker's name may also be a point the file defines as the mean of markers, as a joint
//! centre between two epicondyles (the ISB's definitions use such points):
//!
//! ```toml
//! [[point]]
//! name = "elbow_centre"
//! mean = ["EL", "EM"]
//! ```
//!
//! The third axis completes a right-handed frame. A joint's rotation is the distal frame seen
//! in the proximal one, `R = R_proximalᵀ · R_distal`, decomposed in its sequence
//! ([`crate::euler`]), each angle unwrapped over the frames; frames within 1° of a gimbal lock
//! are flagged.

use std::path::{Path, PathBuf};

use kinanim_core::Trial;
use serde::Deserialize;

use crate::euler::{self, Sequence};

/// What can be wrong with a segments file or its markers.
#[derive(Debug, thiserror::Error)]
pub enum SegmentsError {
    #[error("{}: cannot read: {message}", path.display())]
    Io { path: PathBuf, message: String },
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    #[error("segment {segment:?} needs marker {marker:?}; the trial has {available:?}")]
    MissingMarker { segment: String, marker: String, available: Vec<String> },
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SegmentDef {
    pub name: String,
    pub origin: String,
    pub axis: char,
    pub toward: String,
    pub plane_axis: char,
    /// The plane axis lies in the plane of origin, toward and this marker, on its side; or
    /// (exactly one of the three) ...
    #[serde(default)]
    pub plane: Option<String>,
    /// ... along a joint axis through two markers, first to second; or ...
    #[serde(default)]
    pub along: Option<Vec<String>>,
    /// ... along another segment's axis, `SEGMENT.x|y|z` (a segment whose own frame needs no
    /// other segment's).
    #[serde(default)]
    pub along_axis: Option<String>,
}

/// Where a segment's plane axis comes from.
enum PlaneFrom<'a> {
    Marker(&'a str),
    Line(&'a str, &'a str),
    Axis(&'a SegmentDef, usize),
}

impl SegmentDef {
    fn plane_from<'a>(&'a self, spec: &'a Segments) -> Option<PlaneFrom<'a>> {
        match (&self.plane, &self.along, &self.along_axis) {
            (Some(m), None, None) => Some(PlaneFrom::Marker(m)),
            (None, Some(l), None) if l.len() == 2 => Some(PlaneFrom::Line(&l[0], &l[1])),
            (None, None, Some(a)) => {
                let (seg, axis) = a.rsplit_once('.')?;
                let g = spec.segments.iter().find(|g| g.name == seg)?;
                let axis = axis_index(axis.chars().next()?).filter(|_| axis.len() == 1)?;
                Some(PlaneFrom::Axis(g, axis))
            }
            _ => None,
        }
    }
}

#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointDef {
    pub name: String,
    pub proximal: String,
    pub distal: String,
    pub sequence: String,
}

/// A point defined as the mean of markers (a joint centre).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PointDef {
    pub name: String,
    pub mean: Vec<String>,
}

/// A segments file, checked.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Segments {
    #[serde(rename = "point", default)]
    pub points: Vec<PointDef>,
    #[serde(rename = "segment")]
    pub segments: Vec<SegmentDef>,
    #[serde(rename = "joint", default)]
    pub joints: Vec<JointDef>,
}

fn axis_index(c: char) -> Option<usize> {
    match c.to_ascii_lowercase() {
        'x' => Some(0),
        'y' => Some(1),
        'z' => Some(2),
        _ => None,
    }
}

impl Segments {
    pub fn load(path: &Path) -> Result<Segments, SegmentsError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SegmentsError::Io { path: path.into(), message: e.to_string() })?;
        Segments::parse(path, &text)
    }

    pub fn parse(path: &Path, text: &str) -> Result<Segments, SegmentsError> {
        let bad = |message: String| SegmentsError::Invalid { path: path.into(), message };
        let s: Segments = toml::from_str(text).map_err(|e| bad(e.to_string()))?;
        if s.segments.is_empty() {
            return Err(bad("no [[segment]]".into()));
        }
        for p in &s.points {
            if p.mean.is_empty() {
                return Err(bad(format!("point {:?}: mean of which markers?", p.name)));
            }
            if s.points.iter().filter(|q| q.name == p.name).count() > 1 {
                return Err(bad(format!("point {:?} twice", p.name)));
            }
            if let Some(m) = p.mean.iter().find(|m| s.points.iter().any(|q| q.name == **m)) {
                return Err(bad(format!("point {:?}: {m:?} is a point; a point is a mean of markers", p.name)));
            }
        }
        for g in &s.segments {
            let (Some(a), Some(p)) = (axis_index(g.axis), axis_index(g.plane_axis)) else {
                return Err(bad(format!("segment {:?}: axis and plane_axis are each x, y or z", g.name)));
            };
            if a == p {
                return Err(bad(format!("segment {:?}: axis and plane_axis must differ", g.name)));
            }
            match g.plane_from(&s) {
                None => {
                    return Err(bad(format!(
                        "segment {:?}: give one of plane = \"MARKER\", along = [\"FROM\", \"TO\"] (a joint axis) or \
                         along_axis = \"SEGMENT.x|y|z\" (another segment's axis)",
                        g.name
                    )))
                }
                Some(PlaneFrom::Marker(m)) if m == g.origin || m == g.toward || g.toward == g.origin => {
                    return Err(bad(format!("segment {:?}: origin, toward and plane must be three markers", g.name)));
                }
                Some(PlaneFrom::Line(a, b)) if a == b => {
                    return Err(bad(format!("segment {:?}: along needs two markers", g.name)));
                }
                Some(PlaneFrom::Axis(h, _)) if h.name == g.name || h.along_axis.is_some() => {
                    return Err(bad(format!(
                        "segment {:?}: along_axis names a segment whose frame needs no other's (not itself, not one \
                         with along_axis)",
                        g.name
                    )));
                }
                _ if g.toward == g.origin => {
                    return Err(bad(format!("segment {:?}: origin and toward must be two markers", g.name)));
                }
                _ => {}
            }
            if s.segments.iter().filter(|h| h.name == g.name).count() > 1 {
                return Err(bad(format!("segment {:?} twice", g.name)));
            }
        }
        for j in &s.joints {
            if s.joints.iter().filter(|k| k.name == j.name).count() > 1 {
                return Err(bad(format!("joint {:?} twice", j.name)));
            }
            for side in [&j.proximal, &j.distal] {
                if !s.segments.iter().any(|g| g.name == *side) {
                    return Err(bad(format!("joint {:?}: no segment {side:?}", j.name)));
                }
            }
            j.sequence.parse::<Sequence>().map_err(|e| bad(format!("joint {:?}: {e}", j.name)))?;
        }
        Ok(s)
    }
}

/// A segment's frame per frame: `world_from_segment` (columns: its x, y, z axes in the lab),
/// `None` where a marker is missing or the three are in a line.
pub fn frames(trial: &Trial, spec: &Segments, g: &SegmentDef) -> Result<Vec<Option<[[f64; 3]; 3]>>, SegmentsError> {
    let marker = |name: &str| {
        trial.markers.iter().position(|m| m.name == name || m.label == name).ok_or_else(|| {
            SegmentsError::MissingMarker {
                segment: g.name.clone(),
                marker: name.to_string(),
                available: trial.markers.iter().map(|m| m.name.clone()).collect(),
            }
        })
    };
    // A marker's positions, or a point's: the mean of its markers (missing where one is).
    let track = |name: &str| -> Result<Vec<[f64; 3]>, SegmentsError> {
        match spec.points.iter().find(|p| p.name == name) {
            Some(p) => {
                let ks = p.mean.iter().map(|m| marker(m)).collect::<Result<Vec<_>, _>>()?;
                let w = 1.0 / ks.len() as f64;
                Ok((0..trial.n_frames())
                    .map(|i| {
                        std::array::from_fn(|c| ks.iter().map(|&k| trial.markers[k].positions_m[i][c]).sum::<f64>() * w)
                    })
                    .collect())
            }
            None => Ok(trial.markers[marker(name)?].positions_m.clone()),
        }
    };
    let (po_all, pt_all) = (track(&g.origin)?, track(&g.toward)?);
    // Per frame, the vector whose part square to the long axis is the plane axis.
    let plane_vectors: Vec<[f64; 3]> = match g.plane_from(spec) {
        Some(PlaneFrom::Marker(m)) => {
            let pp = track(m)?;
            (0..trial.n_frames()).map(|i| std::array::from_fn(|c| pp[i][c] - po_all[i][c])).collect()
        }
        Some(PlaneFrom::Line(a, b)) => {
            let (pa, pb) = (track(a)?, track(b)?);
            (0..trial.n_frames()).map(|i| std::array::from_fn(|c| pb[i][c] - pa[i][c])).collect()
        }
        Some(PlaneFrom::Axis(h, axis)) => frames(trial, spec, h)?
            .into_iter()
            .map(|r| r.map_or([f64::NAN; 3], |r| [r[0][axis], r[1][axis], r[2][axis]]))
            .collect(),
        None => {
            return Err(SegmentsError::Invalid {
                path: PathBuf::from(&g.name),
                message: "no plane, along or along_axis".into(),
            })
        }
    };
    let (a, b) = (axis_index(g.axis).unwrap_or(0), axis_index(g.plane_axis).unwrap_or(1));
    let c = 3 - a - b;
    // Right-handed: the third axis is e_a × e_b when (a, b) is cyclic, else e_b × e_a.
    let cyclic = (b + 3 - a) % 3 == 1;
    let sub = |u: [f64; 3], v: [f64; 3]| [u[0] - v[0], u[1] - v[1], u[2] - v[2]];
    let dot = |u: [f64; 3], v: [f64; 3]| u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    let cross =
        |u: [f64; 3], v: [f64; 3]| [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    let unit = |u: [f64; 3]| {
        let n = dot(u, u).sqrt();
        (n > 1e-12).then(|| u.map(|x| x / n))
    };
    Ok((0..trial.n_frames())
        .map(|i| {
            let (po, pt, v) = (po_all[i], pt_all[i], plane_vectors[i]);
            let ea = unit(sub(pt, po))?;
            let d = dot(v, ea);
            let eb = unit(sub(v, ea.map(|x| x * d)))?;
            let ec = if cyclic { cross(ea, eb) } else { cross(eb, ea) };
            let mut r = [[0.0; 3]; 3];
            for row in 0..3 {
                r[row][a] = ea[row];
                r[row][b] = eb[row];
                r[row][c] = ec[row];
            }
            r.iter().flatten().all(|x| x.is_finite()).then_some(r)
        })
        .collect())
}

/// One joint's angles over the frames.
#[derive(Clone, Debug, PartialEq)]
pub struct JointAngles {
    pub name: String,
    pub sequence: Sequence,
    /// The three angles per frame, radians, each unwrapped over time; NaN where a segment's
    /// frame is missing.
    pub rad: [Vec<f64>; 3],
    /// Frames within 1° of a gimbal lock.
    pub near_lock: Vec<bool>,
}

/// How close to a gimbal lock a frame is flagged.
pub const NEAR_LOCK_RAD: f64 = 1.0 * std::f64::consts::PI / 180.0;

/// Every joint's angles.
pub fn joint_angles(trial: &Trial, spec: &Segments) -> Result<Vec<JointAngles>, SegmentsError> {
    let mut out = Vec::new();
    for j in &spec.joints {
        let def = |name: &str| spec.segments.iter().find(|g| g.name == name);
        let (Some(p), Some(d)) = (def(&j.proximal), def(&j.distal)) else { continue };
        let sequence: Sequence =
            j.sequence.parse().map_err(|message| SegmentsError::Invalid { path: PathBuf::from(&j.name), message })?;
        let (fp, fd) = (frames(trial, spec, p)?, frames(trial, spec, d)?);
        let n = trial.n_frames();
        let mut rad = [vec![f64::NAN; n], vec![f64::NAN; n], vec![f64::NAN; n]];
        let mut near_lock = vec![false; n];
        for i in 0..n {
            let (Some(a), Some(b)) = (fp[i], fd[i]) else { continue };
            // Rᵀ_proximal · R_distal.
            let r: [[f64; 3]; 3] =
                std::array::from_fn(|row| std::array::from_fn(|col| (0..3).map(|k| a[k][row] * b[k][col]).sum()));
            let e = euler::angles(&r, sequence, NEAR_LOCK_RAD);
            for k in 0..3 {
                rad[k][i] = e.rad[k];
            }
            near_lock[i] = e.near_lock;
        }
        for series in rad.iter_mut() {
            euler::unwrap(series);
        }
        out.push(JointAngles { name: j.name.clone(), sequence, rad, near_lock });
    }
    Ok(out)
}
