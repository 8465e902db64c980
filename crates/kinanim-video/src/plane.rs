//! Planar calibration: pixels (u right, v down) into lab metres in the plane of motion (x
//! toward the target, y up), as Tracker's calibration stick and axes, or its four-point
//! perspective calibration, do.
//!
//! - **Scale, origin and direction** (a camera square to the plane): `x = (p − o)·e / s`,
//!   `y = (p − o)·n / s`, with `s` pixels per metre, `o` the origin's pixel, `e` the unit image
//!   direction of lab +x and `n` its perpendicular pointing up the image. The scale comes as
//!   pixels per metre or from a stick: two pixels a known distance apart (its uncertainty from
//!   the clicks' σ: `σ_s / s = √2 σ / L_px`).
//! - **A homography** from four or more points of known lab position in the plane (a camera not
//!   square to it): the normalized direct linear transform (Hartley 1997: both point sets moved
//!   to their centroid and scaled to a mean distance of √2, the 2n × 9 system solved for its
//!   least singular vector), with the residuals of the points in metres and pixels.
//!
//! The file (`PLANE.json`, which the studio writes too):
//!
//! ```json
//! { "kinanim_plane": 1,
//!   "px_per_m": 200.0,                                   // or "stick": {...}
//!   "stick": { "a_px": [u, v], "b_px": [u, v], "length_m": 1.0 },
//!   "origin_px": [u, v], "x_axis_px": [du, dv],          // default [1, 0]: +x to the right
//!   "points": [ { "u_px": 0, "v_px": 0, "x_m": 0, "y_m": 0 }, … ],   // instead: a homography
//!   "click_sigma_px": 0.5 }                              // default 0.5
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::VideoError;

/// A point of known lab position and its pixel.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct KnownPoint {
    pub u_px: f64,
    pub v_px: f64,
    pub x_m: f64,
    pub y_m: f64,
}

/// Two pixels a known distance apart.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stick {
    pub a_px: [f64; 2],
    pub b_px: [f64; 2],
    pub length_m: f64,
}

/// The calibration file as written.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneFile {
    pub kinanim_plane: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub px_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stick: Option<Stick>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin_px: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x_axis_px: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub points: Vec<KnownPoint>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub click_sigma_px: Option<f64>,
}

/// A calibration, checked: it maps every pixel to a finite point.
#[derive(Clone, Debug, PartialEq)]
pub enum Calibration {
    Similarity {
        px_per_m: f64,
        origin_px: [f64; 2],
        x_axis: [f64; 2],
    },
    /// Image (u, v, 1) to plane (x, y, w).
    Homography {
        h: [[f64; 3]; 3],
    },
}

/// What a calibration reports about itself.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CalibrationReport {
    /// `scale` or `homography`.
    pub kind: &'static str,
    /// Pixels per metre (for a homography: at the image point of the lab origin).
    pub px_per_m: f64,
    /// Its standard uncertainty, pixels per metre (none where nothing gives one).
    pub px_per_m_sd: Option<f64>,
    /// A homography's known points: RMS and worst residual, metres (zero for exactly four).
    pub residual_rms_m: Option<f64>,
    pub residual_max_m: Option<f64>,
}

impl Calibration {
    /// From scale, origin and direction.
    pub fn similarity(px_per_m: f64, origin_px: [f64; 2], x_axis_px: [f64; 2]) -> Result<Calibration, String> {
        if !(px_per_m.is_finite() && px_per_m > 0.0) {
            return Err(format!("scale {px_per_m} px/m: expected a positive number"));
        }
        if !origin_px.iter().all(|v| v.is_finite()) {
            return Err("the origin must be two numbers".into());
        }
        let n = x_axis_px[0].hypot(x_axis_px[1]);
        if !(n.is_finite() && n > 0.0) {
            return Err("the x axis direction must be two numbers, not both zero".into());
        }
        Ok(Calibration::Similarity { px_per_m, origin_px, x_axis: [x_axis_px[0] / n, x_axis_px[1] / n] })
    }

    /// The homography through `points` (at least four, no three of them on a line).
    pub fn homography(points: &[KnownPoint]) -> Result<Calibration, String> {
        if points.len() < 4 {
            return Err(format!("{} known points: a homography needs at least 4", points.len()));
        }
        if points.iter().any(|p| ![p.u_px, p.v_px, p.x_m, p.y_m].iter().all(|v| v.is_finite())) {
            return Err("every known point needs four numbers".into());
        }
        let img: Vec<[f64; 2]> = points.iter().map(|p| [p.u_px, p.v_px]).collect();
        let lab: Vec<[f64; 2]> = points.iter().map(|p| [p.x_m, p.y_m]).collect();
        let (ti, ni) = normalizer(&img).ok_or("the known points' pixels are all one point")?;
        let (tl, nl) = normalizer(&lab).ok_or("the known points' lab positions are all one point")?;
        let mut ata = [[0.0f64; 9]; 9];
        for (a, b) in ni.iter().zip(&nl) {
            let (u, v) = (a[0], a[1]);
            let (x, y) = (b[0], b[1]);
            let rows = [[u, v, 1.0, 0.0, 0.0, 0.0, -x * u, -x * v, -x], [0.0, 0.0, 0.0, u, v, 1.0, -y * u, -y * v, -y]];
            for r in rows {
                for i in 0..9 {
                    for j in 0..9 {
                        ata[i][j] += r[i] * r[j];
                    }
                }
            }
        }
        let (vals, vecs) = jacobi_eigen(ata);
        let k = (0..9).min_by(|&a, &b| vals[a].total_cmp(&vals[b])).unwrap_or(0);
        // The second-least eigenvalue near zero too: the points do not fix a homography.
        let mut sorted = vals;
        sorted.sort_by(f64::total_cmp);
        if sorted[1] <= 1e-10 * sorted[8].max(1e-300) {
            return Err("the known points do not fix a homography (three or more on one line?)".into());
        }
        let hn = [
            [vecs[0][k], vecs[1][k], vecs[2][k]],
            [vecs[3][k], vecs[4][k], vecs[5][k]],
            [vecs[6][k], vecs[7][k], vecs[8][k]],
        ];
        // Undo the normalizations: H = Tl⁻¹ · Hn · Ti.
        let h = mul(&mul(&inverse_similarity(&tl), &hn), &ti);
        let scale = h[2][2];
        if !(scale.abs() > 1e-300) {
            return Err("the known points give a degenerate homography".into());
        }
        let h = h.map(|r| r.map(|v| v / scale));
        Ok(Calibration::Homography { h })
    }

    /// From a PLANE.json file.
    pub fn load(path: &Path) -> Result<(Calibration, CalibrationReport), VideoError> {
        let err = |message: String| VideoError::Calibration { path: path.to_path_buf(), message };
        let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
        let f: PlaneFile = serde_json::from_str(&text).map_err(|e| err(e.to_string()))?;
        f.calibration().map_err(err)
    }

    /// A pixel into lab metres.
    pub fn to_lab(&self, u: f64, v: f64) -> [f64; 2] {
        match self {
            Calibration::Similarity { px_per_m, origin_px, x_axis } => {
                let (du, dv) = (u - origin_px[0], v - origin_px[1]);
                // Up the image is −v: the perpendicular of e turned counterclockwise on screen.
                let up = [x_axis[1], -x_axis[0]];
                [(du * x_axis[0] + dv * x_axis[1]) / px_per_m, (du * up[0] + dv * up[1]) / px_per_m]
            }
            Calibration::Homography { h } => {
                let w = h[2][0] * u + h[2][1] * v + h[2][2];
                [(h[0][0] * u + h[0][1] * v + h[0][2]) / w, (h[1][0] * u + h[1][1] * v + h[1][2]) / w]
            }
        }
    }

    /// A lab point into pixels.
    pub fn to_pixel(&self, x: f64, y: f64) -> [f64; 2] {
        self.pixel_from_lab()(x, y)
    }

    /// [`Calibration::to_pixel`] for many points: a homography inverted once.
    pub fn pixel_from_lab(&self) -> impl Fn(f64, f64) -> [f64; 2] + '_ {
        let g = self.pixel_from_lab_matrix();
        move |x, y| match self {
            Calibration::Similarity { px_per_m, origin_px, x_axis } => {
                let up = [x_axis[1], -x_axis[0]];
                [
                    origin_px[0] + px_per_m * (x * x_axis[0] + y * up[0]),
                    origin_px[1] + px_per_m * (x * x_axis[1] + y * up[1]),
                ]
            }
            Calibration::Homography { .. } => {
                let w = g[2][0] * x + g[2][1] * y + g[2][2];
                [(g[0][0] * x + g[0][1] * y + g[0][2]) / w, (g[1][0] * x + g[1][1] * y + g[1][2]) / w]
            }
        }
    }

    /// Lab (x, y, 1) to image (u, v, w), pixels `(u / w, v / w)`: the calibration's inverse as
    /// one projective matrix (a similarity's last row is 0, 0, 1).
    pub fn pixel_from_lab_matrix(&self) -> [[f64; 3]; 3] {
        match self {
            Calibration::Similarity { px_per_m, origin_px, x_axis } => {
                // Lab +y is image up: the perpendicular of e turned counterclockwise on screen.
                let up = [x_axis[1], -x_axis[0]];
                [
                    [px_per_m * x_axis[0], px_per_m * up[0], origin_px[0]],
                    [px_per_m * x_axis[1], px_per_m * up[1], origin_px[1]],
                    [0.0, 0.0, 1.0],
                ]
            }
            Calibration::Homography { h } => inverse3(h),
        }
    }

    /// Pixels per metre near lab point (x, y): the square root of the mapping's area scale.
    pub fn local_px_per_m(&self, x: f64, y: f64) -> f64 {
        let d = 1e-3;
        let p = self.to_pixel(x, y);
        let px = self.to_pixel(x + d, y);
        let py = self.to_pixel(x, y + d);
        let det = (px[0] - p[0]) * (py[1] - p[1]) - (px[1] - p[1]) * (py[0] - p[0]);
        det.abs().sqrt() / d
    }
}

impl PlaneFile {
    /// The calibration the file describes, and what it reports.
    pub fn calibration(&self) -> Result<(Calibration, CalibrationReport), String> {
        if self.kinanim_plane != 1 {
            return Err(format!("kinanim_plane {}: this kinanim reads version 1", self.kinanim_plane));
        }
        let sigma = self.click_sigma_px.unwrap_or(0.5);
        if !(sigma.is_finite() && sigma >= 0.0) {
            return Err("click_sigma_px must be a non-negative number".into());
        }
        if !self.points.is_empty() {
            if self.px_per_m.is_some() || self.stick.is_some() || self.origin_px.is_some() || self.x_axis_px.is_some() {
                return Err("give either known points (a homography) or a scale and an origin, not both".into());
            }
            let c = Calibration::homography(&self.points)?;
            let res: Vec<f64> = self
                .points
                .iter()
                .map(|p| {
                    let q = c.to_lab(p.u_px, p.v_px);
                    (q[0] - p.x_m).hypot(q[1] - p.y_m)
                })
                .collect();
            let rms = (res.iter().map(|r| r * r).sum::<f64>() / res.len() as f64).sqrt();
            let max = res.iter().copied().fold(0.0, f64::max);
            let report = CalibrationReport {
                kind: "homography",
                px_per_m: c.local_px_per_m(0.0, 0.0),
                px_per_m_sd: None,
                residual_rms_m: Some(rms),
                residual_max_m: Some(max),
            };
            return Ok((c, report));
        }
        let (px_per_m, sd) = match (self.px_per_m, self.stick) {
            (Some(s), None) => (s, None),
            (None, Some(st)) => {
                let l = (st.b_px[0] - st.a_px[0]).hypot(st.b_px[1] - st.a_px[1]);
                if !(st.length_m.is_finite() && st.length_m > 0.0) {
                    return Err(format!("stick length {} m: expected a positive number", st.length_m));
                }
                if !(l.is_finite() && l > 0.0) {
                    return Err("the stick's two ends are the same pixel".into());
                }
                let s = l / st.length_m;
                (s, Some(s * std::f64::consts::SQRT_2 * sigma / l))
            }
            (Some(_), Some(_)) => return Err("give px_per_m or a stick, not both".into()),
            (None, None) => return Err("no scale: give px_per_m, a stick, or four or more points".into()),
        };
        let origin = self.origin_px.ok_or("no origin_px: the pixel of the lab origin")?;
        let c = Calibration::similarity(px_per_m, origin, self.x_axis_px.unwrap_or([1.0, 0.0]))?;
        Ok((
            c,
            CalibrationReport { kind: "scale", px_per_m, px_per_m_sd: sd, residual_rms_m: None, residual_max_m: None },
        ))
    }
}

type M3 = [[f64; 3]; 3];

/// The product of two 3 × 3 matrices, `a · b`.
pub fn mul(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

fn inverse3(m: &M3) -> M3 {
    let c = |i: usize, j: usize| {
        m[(i + 1) % 3][(j + 1) % 3] * m[(i + 2) % 3][(j + 2) % 3]
            - m[(i + 1) % 3][(j + 2) % 3] * m[(i + 2) % 3][(j + 1) % 3]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let mut inv = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            inv[j][i] = c(i, j) / det;
        }
    }
    inv
}

/// The similarity taking `pts` to their centroid at a mean distance √2, and the moved points.
fn normalizer(pts: &[[f64; 2]]) -> Option<(M3, Vec<[f64; 2]>)> {
    let n = pts.len() as f64;
    let (cx, cy) = (pts.iter().map(|p| p[0]).sum::<f64>() / n, pts.iter().map(|p| p[1]).sum::<f64>() / n);
    let mean = pts.iter().map(|p| (p[0] - cx).hypot(p[1] - cy)).sum::<f64>() / n;
    if !(mean > 0.0 && mean.is_finite()) {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / mean;
    let t = [[s, 0.0, -s * cx], [0.0, s, -s * cy], [0.0, 0.0, 1.0]];
    Some((t, pts.iter().map(|p| [s * (p[0] - cx), s * (p[1] - cy)]).collect()))
}

fn inverse_similarity(t: &M3) -> M3 {
    let s = t[0][0];
    [[1.0 / s, 0.0, -t[0][2] / s], [0.0, 1.0 / s, -t[1][2] / s], [0.0, 0.0, 1.0]]
}

/// Eigenvalues and eigenvectors (columns) of a symmetric matrix by cyclic Jacobi rotations.
fn jacobi_eigen(mut a: [[f64; 9]; 9]) -> ([f64; 9], [[f64; 9]; 9]) {
    let mut v = [[0.0; 9]; 9];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _ in 0..100 {
        let off: f64 = (0..9)
            .flat_map(|i| (0..9).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let scale: f64 = (0..9).map(|i| a[i][i] * a[i][i]).sum::<f64>().max(1e-300);
        if off <= 1e-30 * scale {
            break;
        }
        for p in 0..9 {
            for q in p + 1..9 {
                if a[p][q].abs() <= 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..9 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..9 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    (std::array::from_fn(|i| a[i][i]), v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Scale, origin and a tilted x axis: the origin maps to 0, a pixel 200 px along the axis
    /// to 1 m, one 200 px up the image (perpendicular) to y = 1 m. Exact to 1e-12 m: a few
    /// products and sums of numbers near 100.
    #[test]
    fn similarity_maps_the_axes() {
        let c = Calibration::similarity(200.0, [100.0, 500.0], [3.0, -0.5]).unwrap();
        let Calibration::Similarity { x_axis: e, .. } = c else { unreachable!() };
        let p = c.to_lab(100.0, 500.0);
        assert!(p[0].abs() < 1e-12 && p[1].abs() < 1e-12);
        let q = c.to_lab(100.0 + 200.0 * e[0], 500.0 + 200.0 * e[1]);
        assert!((q[0] - 1.0).abs() < 1e-12 && q[1].abs() < 1e-12, "{q:?}");
        let r = c.to_lab(100.0 + 200.0 * e[1], 500.0 - 200.0 * e[0]);
        assert!(r[0].abs() < 1e-12 && (r[1] - 1.0).abs() < 1e-12, "{r:?}");
        let back = c.to_pixel(q[0], q[1]);
        assert!((back[0] - 100.0 - 200.0 * e[0]).abs() < 1e-9);
    }

    /// A known perspective (a camera turned 25° about the vertical) through six points: the
    /// DLT gives it back; points off the known ones map within 1e-9 m (double precision
    /// through a normalized 9 × 9 eigenproblem).
    #[test]
    fn resampling_a_ramp_gives_its_mean_over_each_output_pixel() {
        // Red = 2u + v, green = 100, blue = v: linear, so bilinear samples are exact and an
        // output pixel is the ramp at the mean of its four quarter points.
        let (w, h) = (64, 48);
        let rgb: Vec<u8> = (0..h).flat_map(|v| (0..w).flat_map(move |u| [(2 * u + v) as u8, 100, v as u8])).collect();
        // Output half the size: (x, y) → (2x − 0.5, 2y − 0.5).
        let m = [[2.0, 0.0, -0.5], [0.0, 2.0, -0.5], [0.0, 0.0, 1.0]];
        let out = resample(&rgb, w, h, 32, 24, &m);
        assert_eq!(out.len(), 32 * 24 * 3);
        for j in 1..23 {
            for i in 1..31 {
                let (u, v) = (2.0 * i as f64 + 0.5, 2.0 * j as f64 + 0.5);
                let p = &out[3 * (j * 32 + i)..3 * (j * 32 + i) + 3];
                assert_eq!([p[0], p[1], p[2]], [(2.0 * u + v).round() as u8, 100, v.round() as u8], "({i}, {j})");
            }
        }
        // Outside the frame: mid-grey; a wrong-sized buffer: nothing.
        let away = [[1.0, 0.0, 1000.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(resample(&rgb, w, h, 2, 2, &away).iter().all(|&c| c == 128));
        assert!(resample(&rgb[1..], w, h, 2, 2, &m).is_empty());
    }

    #[test]
    fn homography_recovers_a_known_perspective() {
        let truth = [[180.0, 12.0, 640.0], [-8.0, -195.0, 520.0], [0.05, 0.002, 1.0]];
        let to_px = |x: f64, y: f64| {
            let w = truth[2][0] * x + truth[2][1] * y + truth[2][2];
            [
                (truth[0][0] * x + truth[0][1] * y + truth[0][2]) / w,
                (truth[1][0] * x + truth[1][1] * y + truth[1][2]) / w,
            ]
        };
        let pts: Vec<KnownPoint> = [(0.0, 0.0), (5.0, 0.0), (5.0, 2.0), (0.0, 2.0), (2.5, 1.0), (1.0, 0.5)]
            .iter()
            .map(|&(x, y)| {
                let p = to_px(x, y);
                KnownPoint { u_px: p[0], v_px: p[1], x_m: x, y_m: y }
            })
            .collect();
        let c = Calibration::homography(&pts).unwrap();
        for (x, y) in [(3.3, 1.7), (-0.5, 0.2), (4.9, 0.01)] {
            let p = to_px(x, y);
            let q = c.to_lab(p[0], p[1]);
            assert!((q[0] - x).abs() < 1e-9 && (q[1] - y).abs() < 1e-9, "{q:?} vs {x},{y}");
        }
        let collinear: Vec<KnownPoint> =
            (0..5).map(|k| KnownPoint { u_px: k as f64 * 10.0, v_px: 0.0, x_m: k as f64, y_m: 0.0 }).collect();
        assert!(Calibration::homography(&collinear).is_err());
    }

    #[test]
    fn the_file_says_what_it_is() {
        let f: PlaneFile = serde_json::from_str(
            r#"{"kinanim_plane": 1, "stick": {"a_px": [100, 600], "b_px": [300, 600], "length_m": 1.0}, "origin_px": [100, 600]}"#,
        )
        .unwrap();
        let (c, r) = f.calibration().unwrap();
        assert_eq!(r.kind, "scale");
        assert!((r.px_per_m - 200.0).abs() < 1e-12);
        // √2 · 0.5 px over 200 px: 0.354 % of the scale.
        assert!((r.px_per_m_sd.unwrap() - 200.0 * std::f64::consts::SQRT_2 * 0.5 / 200.0).abs() < 1e-12);
        assert!((c.to_lab(300.0, 600.0)[0] - 1.0).abs() < 1e-12);
        let bad: Result<PlaneFile, _> = serde_json::from_str(r#"{"kinanim_plane": 1, "scale": 3}"#);
        assert!(bad.is_err(), "unknown fields are refused");
    }
}

/// A frame (`rgb`, `width × height`) resampled through `image_from_out` (output pixel
/// coordinates (x, y, 1), the output's pixel (i, j) covering [i, i + 1) × [j, j + 1), to image
/// (u, v, w), the frame's pixel (0, 0) centred at u = v = 0) into `out_width × out_height` RGB:
/// each output pixel the mean of bilinear samples at its four quarter points; mid-grey where
/// they fall outside the frame or behind the camera (w of the other sign than at the output's
/// centre). Empty when the sizes do not match the buffer.
pub fn resample(
    rgb: &[u8],
    width: usize,
    height: usize,
    out_width: usize,
    out_height: usize,
    image_from_out: &[[f64; 3]; 3],
) -> Vec<u8> {
    if width < 2 || height < 2 || width.checked_mul(height).and_then(|n| n.checked_mul(3)) != Some(rgb.len()) {
        return Vec::new();
    }
    let m = image_from_out;
    let (umax, vmax) = ((width - 1) as f64, (height - 1) as f64);
    // A projective map's points behind the camera come out with the other sign of w: they
    // are outside, not a mirrored copy of the frame. The output's centre is in front.
    let (cx, cy) = (out_width as f64 / 2.0, out_height as f64 / 2.0);
    let front = (m[2][0] * cx + m[2][1] * cy + m[2][2]).signum();
    let sample = |u: f64, v: f64| -> [f64; 3] {
        if !(u >= 0.0 && v >= 0.0 && u <= umax && v <= vmax) {
            return [128.0; 3];
        }
        let (x0, y0) = ((u as usize).min(width - 2), (v as usize).min(height - 2));
        let (fx, fy) = (u - x0 as f64, v - y0 as f64);
        let (a, b) = (3 * (y0 * width + x0), 3 * ((y0 + 1) * width + x0));
        std::array::from_fn(|c| {
            let top = rgb[a + c] as f64 * (1.0 - fx) + rgb[a + 3 + c] as f64 * fx;
            let bottom = rgb[b + c] as f64 * (1.0 - fx) + rgb[b + 3 + c] as f64 * fx;
            top * (1.0 - fy) + bottom * fy
        })
    };
    let mut out = Vec::with_capacity(out_width * out_height * 3);
    for j in 0..out_height {
        for i in 0..out_width {
            let mut acc = [0.0; 3];
            for (dx, dy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
                let (x, y) = (i as f64 + dx, j as f64 + dy);
                let w = m[2][0] * x + m[2][1] * y + m[2][2];
                let s = if w * front > 0.0 {
                    sample((m[0][0] * x + m[0][1] * y + m[0][2]) / w, (m[1][0] * x + m[1][1] * y + m[1][2]) / w)
                } else {
                    [128.0; 3]
                };
                for c in 0..3 {
                    acc[c] += s[c];
                }
            }
            out.extend(acc.map(|a| (a / 4.0).round().clamp(0.0, 255.0) as u8));
        }
    }
    out
}
