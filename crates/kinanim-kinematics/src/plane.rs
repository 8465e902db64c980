//! From lab coordinates to the picture plane.
//!
//! The picture's right is `h`, its up is `v`, both unit vectors in lab coordinates; a point `p`
//! projects to `(p·h, p·v)`. Planar data are already in the picture plane (`x,y`).

use std::str::FromStr;

pub use kinanim_core::SignedAxis;
use kinanim_core::Trial;

/// How 3-D data become planar.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum PlaneSpec {
    /// From the data (see [`auto_plane`]): up as the file says, right along the root's travel
    /// or the chain's widest horizontal motion. Planar data stay as they are.
    #[default]
    Auto,
    /// Two lab axes, each possibly negated: the picture's right and up.
    Axes { h: SignedAxis, v: SignedAxis },
    /// The least-squares plane of the chain's markers (see [`fit_plane`]).
    Fit,
}

/// An unreadable `--plane` value.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("plane {given:?}: expected two different lab axes like `x,y`, `x,z` or `-y,z`, or `fit` or `auto`")]
pub struct PlaneParseError {
    pub given: String,
}

impl FromStr for PlaneSpec {
    type Err = PlaneParseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = || PlaneParseError { given: s.to_string() };
        if s.trim().eq_ignore_ascii_case("fit") {
            return Ok(PlaneSpec::Fit);
        }
        if s.trim().eq_ignore_ascii_case("auto") {
            return Ok(PlaneSpec::Auto);
        }
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        let [a, b] = parts.as_slice() else {
            return Err(err());
        };
        let (h, v) = (SignedAxis::parse(a).ok_or_else(err)?, SignedAxis::parse(b).ok_or_else(err)?);
        if h.axis == v.axis {
            return Err(err());
        }
        Ok(PlaneSpec::Axes { h, v })
    }
}

/// The picture plane actually used, in lab coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneOrientation {
    /// The picture's right.
    pub h: [f64; 3],
    /// The picture's up.
    pub v: [f64; 3],
    /// `h × v`: toward the viewer.
    pub normal: [f64; 3],
    /// Whether the horizontal was flipped (`--flip-x`) after projection.
    pub flip_x: bool,
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn normalized(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

fn sub_scaled(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] - s * b[0], a[1] - s * b[1], a[2] - s * b[2]]
}

/// Eigenvectors of a symmetric 3×3 matrix by cyclic Jacobi rotations, as columns, with their
/// eigenvalues (unsorted).
fn symmetric_eigen(mut a: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..64 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        let scale = a[0][0].abs() + a[1][1].abs() + a[2][2].abs();
        if off <= 1e-300 || off <= f64::EPSILON * 1e-3 * scale {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in v.iter_mut() {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2]], v)
}

/// The least-squares plane through every present sample of the given markers.
///
/// Rule: the normal is the direction of least variance. The picture's up is the lab axis, y or
/// z, lying more nearly in that plane (y on a tie), projected into the plane; the picture's
/// right is lab x projected into the plane and made orthogonal to up (lab y when x lies within
/// 25° of the normal, for a movement along y). Right points toward +x, up toward +up.
/// Returns `None` when fewer than three samples are present or they are collinear.
pub fn fit_plane(trial: &Trial, markers: &[usize]) -> Option<PlaneOrientation> {
    let mut n = 0usize;
    let mut mean = [0.0; 3];
    for &k in markers {
        for p in trial.markers[k].positions_m.iter().filter(|p| p[0].is_finite()) {
            n += 1;
            for d in 0..3 {
                mean[d] += p[d];
            }
        }
    }
    if n < 3 {
        return None;
    }
    for m in mean.iter_mut() {
        *m /= n as f64;
    }
    let mut cov = [[0.0; 3]; 3];
    for &k in markers {
        for p in trial.markers[k].positions_m.iter().filter(|p| p[0].is_finite()) {
            let d = [p[0] - mean[0], p[1] - mean[1], p[2] - mean[2]];
            for i in 0..3 {
                for j in 0..3 {
                    cov[i][j] += d[i] * d[j];
                }
            }
        }
    }
    let (vals, vecs) = symmetric_eigen(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]));
    if vals[order[1]] <= 1e-18 * vals[order[2]].max(1e-300) {
        return None;
    }
    let col = |c: usize| [vecs[0][c], vecs[1][c], vecs[2][c]];
    let normal = normalized(col(order[0]));
    let (y, z) = ([0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let up_lab = if dot(z, normal).abs() < dot(y, normal).abs() { z } else { y };
    let v = normalized(sub_scaled(up_lab, normal, dot(up_lab, normal)));
    let x = [1.0, 0.0, 0.0];
    let h_lab = if dot(x, normal).abs() > 25f64.to_radians().cos() { y } else { x };
    let h0 = sub_scaled(h_lab, normal, dot(h_lab, normal));
    let h = normalized(sub_scaled(h0, v, dot(h0, v)));
    Some(PlaneOrientation { h, v, normal: cross(h, v), flip_x: false })
}

/// How far the root must travel horizontally, as a fraction of the chain's length, for its
/// direction to be the picture's right.
pub const TRAVEL_FRACTION: f64 = 0.5;
/// A travel direction within this angle (degrees) of a lab axis is taken as that axis.
pub const SNAP_DEG: f64 = 15.0;

/// The picture plane of 3-D data, from the data.
///
/// Rule: up is the axis the file states ([`Trial::up_axis`]: C3D `POINT:Y_SCREEN`, else Z; TRC
/// Y; a CSV's `# up=`), else lab y. Right is horizontal (perpendicular to up): the direction the
/// root marker travels between its first and last present samples when that is at least half
/// the chain's length, or 0.5 m for a one-marker chain (a walk; within 15° of a lab axis it is that axis); otherwise, for a
/// movement in place, the horizontal lab axis along which the chain's markers move most (their
/// summed variance), positive. Returns the orientation and a sentence saying how it was chosen.
pub fn auto_plane(trial: &Trial, chain: &[usize]) -> (PlaneOrientation, String) {
    let (up, up_said) = match &trial.up_axis {
        Some((a, said)) => (*a, format!("up {a} ({said})")),
        None => (SignedAxis::Y, "up +y (the file states no up axis; lab y)".to_string()),
    };
    let v = up.unit();
    let others: Vec<usize> = (0..3).filter(|&a| a != up.axis).collect();
    // The chain's length: the sum over segments of the mean 3-D distance.
    let mut chain_len = 0.0;
    for w in chain.windows(2) {
        let (a, b) = (&trial.markers[w[0]].positions_m, &trial.markers[w[1]].positions_m);
        let (mut sum, mut n) = (0.0, 0usize);
        for (p, q) in a.iter().zip(b) {
            let d = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt();
            if d.is_finite() {
                sum += d;
                n += 1;
            }
        }
        if n > 0 {
            chain_len += sum / n as f64;
        }
    }
    let root = chain.first().map(|&k| &trial.markers[k].positions_m);
    let first = root.and_then(|r| r.iter().find(|p| p[0].is_finite()).copied());
    let last = root.and_then(|r| r.iter().rev().find(|p| p[0].is_finite()).copied());
    let travel = match (first, last) {
        (Some(f), Some(l)) => {
            let d = [l[0] - f[0], l[1] - f[1], l[2] - f[2]];
            sub_scaled(d, v, dot(d, v))
        }
        _ => [0.0; 3],
    };
    let travel_len = dot(travel, travel).sqrt();
    // A lone marker has no length: half a metre stands in.
    let needed = if chain.len() < 2 { 0.5 } else { TRAVEL_FRACTION * chain_len };
    let (h, h_said) = if needed > 0.0 && travel_len >= needed {
        let dir = normalized(travel);
        let best = others
            .iter()
            .map(|&a| SignedAxis { axis: a, negate: dir[a] < 0.0 })
            .max_by(|a, b| dir[a.axis].abs().total_cmp(&dir[b.axis].abs()))
            .unwrap_or(SignedAxis::X);
        if dir[best.axis].abs() >= SNAP_DEG.to_radians().cos() {
            (best.unit(), format!("right {best} (the root travels {travel_len:.2} m along {best})"))
        } else {
            (
                dir,
                format!(
                    "right ({:.3}, {:.3}, {:.3}) (the root travels {travel_len:.2} m in that direction)",
                    dir[0], dir[1], dir[2]
                ),
            )
        }
    } else {
        let spread = |axis: usize| -> f64 {
            chain
                .iter()
                .map(|&k| {
                    let vals: Vec<f64> =
                        trial.markers[k].positions_m.iter().map(|p| p[axis]).filter(|c| c.is_finite()).collect();
                    if vals.len() < 2 {
                        return 0.0;
                    }
                    let mean = vals.iter().sum::<f64>() / vals.len() as f64;
                    vals.iter().map(|c| (c - mean).powi(2)).sum::<f64>() / vals.len() as f64
                })
                .sum()
        };
        // Ties go to the first (x before y before z).
        let mut best = others[0];
        if spread(others[1]) > spread(best) {
            best = others[1];
        }
        let a = SignedAxis { axis: best, negate: false };
        (a.unit(), format!("right {a} (the horizontal axis along which the chain moves most)"))
    };
    let o = PlaneOrientation { h, v, normal: cross(h, v), flip_x: false };
    (o, format!("{up_said}; {h_said}"))
}

/// The axis pair `H,V` of an orientation whose vectors are both lab axes (`x,z`, `-y,z` …).
pub fn axes_name(o: &PlaneOrientation) -> Option<String> {
    let axis = |u: [f64; 3]| -> Option<SignedAxis> {
        let a = (0..3).find(|&a| u[a].abs() == 1.0)?;
        Some(SignedAxis { axis: a, negate: u[a] < 0.0 })
    };
    let (h, v) = (axis(o.h)?, axis(o.v)?);
    let name = |a: SignedAxis| {
        let s = a.to_string();
        s.strip_prefix('+').map(str::to_string).unwrap_or(s)
    };
    Some(format!("{},{}", name(h), name(v)))
}

/// The orientation for an axis pair.
pub fn axes_orientation(h: SignedAxis, v: SignedAxis) -> PlaneOrientation {
    let (h, v) = (h.unit(), v.unit());
    PlaneOrientation { h, v, normal: cross(h, v), flip_x: false }
}

/// Projects lab point `p` into the picture plane.
pub fn project_point(o: &PlaneOrientation, p: [f64; 3]) -> [f64; 2] {
    let x = dot(p, o.h);
    [if o.flip_x { -x } else { x }, dot(p, o.v)]
}

/// A marker's track (lab points per frame) projected into the picture plane.
pub fn project_track(o: &PlaneOrientation, track: &[[f64; 3]]) -> Vec<[f64; 2]> {
    track.iter().map(|&p| project_point(o, p)).collect()
}

/// A lab point's coordinate toward the viewer of the picture: along picture right × picture
/// up (the normal, or its opposite when the horizontal is flipped), so that with
/// [`project_point`] it makes a right-handed frame.
pub fn depth_point(o: &PlaneOrientation, p: [f64; 3]) -> f64 {
    let z = dot(p, o.normal);
    if o.flip_x {
        -z
    } else {
        z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_spec_parses_axes_signs_and_fit() {
        assert_eq!("x,y".parse::<PlaneSpec>(), Ok(PlaneSpec::Axes { h: SignedAxis::X, v: SignedAxis::Y }));
        assert_eq!("auto".parse::<PlaneSpec>(), Ok(PlaneSpec::Auto));
        assert_eq!(
            "-x,y".parse::<PlaneSpec>(),
            Ok(PlaneSpec::Axes { h: SignedAxis { axis: 0, negate: true }, v: SignedAxis::Y })
        );
        assert_eq!(
            "-y, z".parse::<PlaneSpec>(),
            Ok(PlaneSpec::Axes { h: SignedAxis { axis: 1, negate: true }, v: SignedAxis { axis: 2, negate: false } })
        );
        assert_eq!("FIT".parse::<PlaneSpec>(), Ok(PlaneSpec::Fit));
        assert!("x,x".parse::<PlaneSpec>().is_err());
        assert!("x".parse::<PlaneSpec>().is_err());
        assert!("q,y".parse::<PlaneSpec>().is_err());
    }

    #[test]
    fn axes_orientation_normal_is_right_handed() {
        let o = axes_orientation(SignedAxis { axis: 0, negate: false }, SignedAxis { axis: 2, negate: false });
        // x right, z up: the viewer looks from -y.
        assert_eq!(o.normal, [0.0, -1.0, 0.0]);
    }

    #[test]
    fn jacobi_recovers_known_eigenvalues() {
        let (vals, _) = symmetric_eigen([[2.0, 1.0, 0.0], [1.0, 2.0, 0.0], [0.0, 0.0, 5.0]]);
        let mut v = vals;
        v.sort_by(f64::total_cmp);
        // Eigenvalues 1, 3, 5; Jacobi converges to machine precision, so 1e-12 is generous.
        for (got, want) in v.iter().zip([1.0, 3.0, 5.0]) {
            assert!((got - want).abs() < 1e-12, "{v:?}");
        }
    }
}
