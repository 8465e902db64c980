//! The 11-parameter direct linear transformation (Abdel-Aziz & Karara 1971):
//!
//! ```text
//! u = (L1 x + L2 y + L3 z + L4) / (L9 x + L10 y + L11 z + 1)
//! v = (L5 x + L6 y + L7 z + L8) / (L9 x + L10 y + L11 z + 1)
//! ```
//!
//! found linearly from six or more known points not all in a plane, and its decomposition into
//! a camera (`K [R | t]`, RQ of its left 3 × 3). The linear solve is the homogeneous one on
//! coordinates normalized as Hartley recommends (centroid at the origin, mean distance √2 in the
//! image and √3 in the world), which is the same model as Abdel-Aziz & Karara's with L12 = 1
//! and conditions it far better.

use nalgebra::{DMatrix, Matrix3, Matrix3x4, Vector3};

use crate::camera::{Camera, Distortion};

/// The 11 coefficients of a 3 × 4 projection: divided by its last element.
pub fn coefficients(p: &[[f64; 4]; 3]) -> [f64; 11] {
    let s = p[2][3];
    let mut l = [0.0; 11];
    for k in 0..4 {
        l[k] = p[0][k] / s;
        l[4 + k] = p[1][k] / s;
    }
    for k in 0..3 {
        l[8 + k] = p[2][k] / s;
    }
    l
}

/// The projection of 11 coefficients.
pub fn projection(l: &[f64; 11]) -> [[f64; 4]; 3] {
    [[l[0], l[1], l[2], l[3]], [l[4], l[5], l[6], l[7]], [l[8], l[9], l[10], 1.0]]
}

/// Where the 11 coefficients put a world point.
pub fn project(l: &[f64; 11], x: [f64; 3]) -> Option<[f64; 2]> {
    let d = l[8] * x[0] + l[9] * x[1] + l[10] * x[2] + 1.0;
    let u = (l[0] * x[0] + l[1] * x[1] + l[2] * x[2] + l[3]) / d;
    let v = (l[4] * x[0] + l[5] * x[1] + l[6] * x[2] + l[7]) / d;
    (u.is_finite() && v.is_finite()).then_some([u, v])
}

fn normalizer<const N: usize>(points: &[[f64; N]]) -> ([f64; N], f64) {
    let n = points.len() as f64;
    let mut c = [0.0; N];
    for p in points {
        for k in 0..N {
            c[k] += p[k] / n;
        }
    }
    let mean_dist = points.iter().map(|p| (0..N).map(|k| (p[k] - c[k]).powi(2)).sum::<f64>().sqrt()).sum::<f64>() / n;
    (c, (N as f64).sqrt() / mean_dist)
}

/// The linear DLT from world points and their pixels (six or more, not all in one plane).
pub fn solve(world_m: &[[f64; 3]], pixels: &[[f64; 2]]) -> Result<[[f64; 4]; 3], String> {
    let n = world_m.len();
    if n != pixels.len() {
        return Err("as many pixels as points".into());
    }
    if n < 6 {
        return Err(format!("{n} points: the DLT needs six or more, not all in one plane"));
    }
    let (cw, sw) = normalizer(world_m);
    let (ci, si) = normalizer(pixels);
    if !(sw.is_finite() && si.is_finite()) {
        return Err("the points (or their pixels) are all one point".into());
    }
    let mut a = DMatrix::<f64>::zeros(2 * n, 12);
    for (k, (x, p)) in world_m.iter().zip(pixels).enumerate() {
        let xn = [(x[0] - cw[0]) * sw, (x[1] - cw[1]) * sw, (x[2] - cw[2]) * sw, 1.0];
        let (u, v) = ((p[0] - ci[0]) * si, (p[1] - ci[1]) * si);
        for j in 0..4 {
            a[(2 * k, j)] = xn[j];
            a[(2 * k, 8 + j)] = -u * xn[j];
            a[(2 * k + 1, 4 + j)] = xn[j];
            a[(2 * k + 1, 8 + j)] = -v * xn[j];
        }
    }
    // The right singular vector of the smallest singular value, through the 12 × 12 normal
    // matrix's eigenvectors (AᵀA is small; its smallest eigenvalue's vector is that vector).
    let ata = a.transpose() * &a;
    let eig = nalgebra::SymmetricEigen::new(ata);
    let (k_min, _) =
        eig.eigenvalues
            .iter()
            .enumerate()
            .fold((0, f64::INFINITY), |best, (k, &e)| if e < best.1 { (k, e) } else { best });
    let h = eig.eigenvectors.column(k_min);
    let pn = Matrix3x4::from_row_slice(h.as_slice());
    // Undo the normalization: P = Ti⁻¹ Pn Tw.
    let ti_inv = Matrix3::new(1.0 / si, 0.0, ci[0], 0.0, 1.0 / si, ci[1], 0.0, 0.0, 1.0);
    let mut tw = nalgebra::Matrix4::<f64>::identity() * sw;
    tw[(3, 3)] = 1.0;
    for k in 0..3 {
        tw[(k, 3)] = -sw * cw[k];
    }
    let p = ti_inv * pn * tw;
    // Rank: the points must not lie in one plane (then the 3 × 3 part is singular).
    let m = p.fixed_view::<3, 3>(0, 0).into_owned();
    let sv = m.singular_values();
    if !(sv.min() > 1e-9 * sv.max()) {
        return Err("the points lie in one plane (or a line): the DLT needs them spread in 3-D".into());
    }
    if !(p[(2, 3)].is_finite() && p[(2, 3)].abs() > 1e-12 * p.abs().max()) {
        return Err("the world's origin lies in the camera's focal plane: the 11 coefficients cannot describe it (move the calibration object's origin in front of the camera)".into());
    }
    let mut out = [[0.0; 4]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, c) in row.iter_mut().enumerate() {
            *c = p[(i, j)] / p[(2, 3)];
        }
    }
    Ok(out)
}

/// The camera a projection describes, `K [R | t]` with K upper triangular (positive diagonal)
/// and R a rotation; K's skew is returned beside the camera, which drops it (a real camera has
/// none: the modified DLT's constraint).
pub fn decompose(p: &[[f64; 4]; 3], width_px: u32, height_px: u32) -> Result<(Camera, f64), String> {
    let mut pm = Matrix3x4::from_row_slice(&p.concat());
    let mut m = pm.fixed_view::<3, 3>(0, 0).into_owned();
    if m.determinant() < 0.0 {
        pm = -pm;
        m = -m;
    }
    // RQ through QR of the flipped transpose: M = K R.
    let flip = Matrix3::new(0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
    let qr = (flip * m).transpose().qr();
    let (q, r) = (qr.q(), qr.r());
    let mut k = flip * r.transpose() * flip;
    let mut rot = flip * q.transpose();
    // Make K's diagonal positive.
    for i in 0..3 {
        if k[(i, i)] < 0.0 {
            for row in 0..3 {
                k[(row, i)] = -k[(row, i)];
            }
            for col in 0..3 {
                rot[(i, col)] = -rot[(i, col)];
            }
        }
    }
    if rot.determinant() < 0.0 {
        return Err("the projection is not a camera's (its rotation is a reflection)".into());
    }
    let t = k.try_inverse().ok_or("the projection is singular")? * Vector3::new(pm[(0, 3)], pm[(1, 3)], pm[(2, 3)]);
    // K is the projection's scale times the camera's; t is the camera's already.
    let k = k / k[(2, 2)];
    let camera = Camera {
        width_px,
        height_px,
        fx_px: k[(0, 0)],
        fy_px: k[(1, 1)],
        cx_px: k[(0, 2)],
        cy_px: k[(1, 2)],
        distortion: Distortion::default(),
        rotation: Camera::rows(&rot),
        translation_m: [t.x, t.y, t.z],
    };
    camera.check()?;
    Ok((camera, k[(0, 1)]))
}

/// Coefficients in kinanim's pixels (u right, v down, the top-left pixel's centre at (0, 0))
/// as DLTdv and easyWand use them: the origin at the bottom left, y up, the bottom-left pixel's
/// centre at (1, 1) (MATLAB's) — `x = u + 1`, `y = H − v` for an image H pixels high.
pub fn to_dltdv(l: &[f64; 11], height_px: u32) -> [f64; 11] {
    let h = f64::from(height_px);
    let mut o = *l;
    for k in 0..3 {
        o[k] = l[k] + l[8 + k];
        o[4 + k] = h * l[8 + k] - l[4 + k];
    }
    o[3] = l[3] + 1.0;
    o[7] = h - l[7];
    o
}

/// [`to_dltdv`]'s inverse.
pub fn from_dltdv(o: &[f64; 11], height_px: u32) -> [f64; 11] {
    let h = f64::from(height_px);
    let mut l = *o;
    for k in 0..3 {
        l[k] = o[k] - o[8 + k];
        l[4 + k] = h * o[8 + k] - o[4 + k];
    }
    l[3] = o[3] - 1.0;
    l[7] = h - o[7];
    l
}
