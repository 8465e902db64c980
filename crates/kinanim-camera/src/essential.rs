//! Cameras from a wand alone, without a calibration object: each camera's pose relative to the
//! first from the essential matrix of the wand's ends seen by both (Hartley's normalized
//! eight-point algorithm on the guessed intrinsics' normalized points, the rank-2 constraint
//! with equal singular values, the one of the four decompositions that puts the points in
//! front of both cameras), scaled by the wand's known length; then [`crate::wand::refine`]
//! adjusts them all together (intrinsics, lens and poses), and the result is expressed in the
//! first camera's frame turned to be y up: lab x along its image's right, y up its image, z
//! toward it (right-handed), its centre the origin.
//!
//! This is how easyWand and Argus start without a frame; the lab's orientation is then the
//! first camera's (level it, or give a calibration object for a lab frame of your own).

use nalgebra::{Matrix3, Vector3, SVD};

use crate::camera::{Camera, Distortion};
use crate::triangulate::{linear, View};
use crate::wand::{refine, WandOptions, WandReport, WandView};
use crate::CameraError;

/// What the first guess of every camera's intrinsics is: a focal length and the image's size
/// (the principal point its centre, no lens distortion).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Guess {
    pub focal_px: f64,
    pub width_px: u32,
    pub height_px: u32,
}

impl Guess {
    fn camera(&self, r: Matrix3<f64>, t: Vector3<f64>) -> Camera {
        Camera {
            width_px: self.width_px,
            height_px: self.height_px,
            fx_px: self.focal_px,
            fy_px: self.focal_px,
            cx_px: (f64::from(self.width_px) - 1.0) / 2.0,
            cy_px: (f64::from(self.height_px) - 1.0) / 2.0,
            distortion: Distortion::default(),
            rotation: Camera::rows(&r),
            translation_m: [t.x, t.y, t.z],
        }
    }
}

/// The pose `(R, t)` of camera B relative to camera A (`X_b = R X_a + t`, |t| = 1) from the
/// normalized image points both see, `None` with fewer than 8 or a degenerate set.
pub fn relative_pose(a: &[[f64; 2]], b: &[[f64; 2]]) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    if a.len() != b.len() || a.len() < 8 {
        return None;
    }
    // Hartley's normalization: centroid at the origin, mean distance √2.
    let normalize = |pts: &[[f64; 2]]| {
        let n = pts.len() as f64;
        let (mx, my) = pts.iter().fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
        let d = pts.iter().map(|p| (p[0] - mx).hypot(p[1] - my)).sum::<f64>() / n;
        let s = if d > 0.0 { std::f64::consts::SQRT_2 / d } else { 1.0 };
        Matrix3::new(s, 0.0, -s * mx, 0.0, s, -s * my, 0.0, 0.0, 1.0)
    };
    let (ta, tb) = (normalize(a), normalize(b));
    // At least 9 rows (zero rows added): a thin SVD of fewer would not give the null vector.
    let mut m = nalgebra::DMatrix::<f64>::zeros(a.len().max(9), 9);
    for (k, (p, q)) in a.iter().zip(b).enumerate() {
        let x = ta * Vector3::new(p[0], p[1], 1.0);
        let y = tb * Vector3::new(q[0], q[1], 1.0);
        // yᵀ E x = 0, E row-major.
        for i in 0..3 {
            for j in 0..3 {
                m[(k, 3 * i + j)] = y[i] * x[j];
            }
        }
    }
    let svd = m.svd(false, true);
    let vt = svd.v_t?;
    let (k, _) =
        svd.singular_values.iter().enumerate().fold((0, f64::INFINITY), |b, (k, &s)| if s < b.1 { (k, s) } else { b });
    let e = vt.row(k);
    let en = Matrix3::new(e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7], e[8]);
    let e = tb.transpose() * en * ta;
    // The nearest essential matrix: singular values (1, 1, 0).
    let svd = SVD::new(e, true, true);
    let (mut u, mut v_t) = (svd.u?, svd.v_t?);
    if u.determinant() < 0.0 {
        u = -u;
    }
    if v_t.determinant() < 0.0 {
        v_t = -v_t;
    }
    let w = Matrix3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let t = u.column(2).into_owned();
    let candidates = [(u * w * v_t, t), (u * w * v_t, -t), (u * w.transpose() * v_t, t), (u * w.transpose() * v_t, -t)];
    // The decomposition that puts most points in front of both cameras.
    let in_front = |r: &Matrix3<f64>, t: &Vector3<f64>| {
        a.iter()
            .zip(b)
            .filter(|(p, q)| {
                let (x, y) = (Vector3::new(p[0], p[1], 1.0), Vector3::new(q[0], q[1], 1.0));
                // Depths λa, λb with λb y = λa R x + t, by least squares.
                let rx = r * x;
                let m = nalgebra::Matrix3x2::from_columns(&[rx, -y]);
                let Some(l) = (m.transpose() * m).try_inverse().map(|i| i * m.transpose() * (-t)) else {
                    return false;
                };
                l[0] > 0.0 && l[1] > 0.0
            })
            .count()
    };
    candidates.into_iter().max_by_key(|(r, t)| in_front(r, t)).filter(|(r, t)| in_front(r, t) > a.len() / 2)
}

/// Every camera from the wand alone (see the module's notes), then adjusted together with
/// `o` (its `length_m` the wand's length), in the first camera's y-up frame. Each camera must
/// share 8 wand positions or more with the first.
pub fn from_wand(
    wand: &[Vec<WandView>],
    guesses: &[Guess],
    o: WandOptions,
) -> Result<(Vec<Camera>, WandReport), CameraError> {
    let bad = |message: String| CameraError::Calibration { message };
    if wand.len() < 2 || guesses.len() != wand.len() {
        return Err(bad("a wand calibration without an object needs two cameras or more, a guess for each".into()));
    }
    if guesses.iter().any(|g| !(g.focal_px.is_finite() && g.focal_px > 0.0 && g.width_px > 0 && g.height_px > 0)) {
        return Err(bad("the focal length's guess and the image size must be positive".into()));
    }
    if !(o.length_m.is_finite() && o.length_m > 0.0) {
        return Err(bad("the wand's length must be positive".into()));
    }
    let normalized = |g: &Guess, p: [f64; 2]| {
        let c = g.camera(Matrix3::identity(), Vector3::zeros());
        [(p[0] - c.cx_px) / c.fx_px, (p[1] - c.cy_px) / c.fy_px]
    };
    let mut cameras = vec![guesses[0].camera(Matrix3::identity(), Vector3::zeros())];
    for k in 1..wand.len() {
        // The wand positions both see: both ends of each.
        let (mut a, mut b, mut pairs) = (Vec::new(), Vec::new(), Vec::new());
        for v in &wand[k] {
            if let Some(f) = wand[0].iter().find(|w| w.frame == v.frame) {
                let ok = [f.a_px, f.b_px, v.a_px, v.b_px].iter().flatten().all(|x| x.is_finite());
                if ok {
                    a.extend([normalized(&guesses[0], f.a_px), normalized(&guesses[0], f.b_px)]);
                    b.extend([normalized(&guesses[k], v.a_px), normalized(&guesses[k], v.b_px)]);
                    pairs.push((*f, *v));
                }
            }
        }
        if pairs.len() < 8 {
            return Err(bad(format!(
                "camera {} sees the wand with camera 1 in {} frames: 8 or more are needed to place it",
                k + 1,
                pairs.len()
            )));
        }
        let (r, t) = relative_pose(&a, &b)
            .ok_or_else(|| bad(format!("camera {}: no pose fits the wand it shares with camera 1", k + 1)))?;
        // The scale: the wand's length, triangulated by the two at unit baseline (the median).
        let cam = guesses[k].camera(r, t);
        let mut lengths: Vec<f64> = pairs
            .iter()
            .filter_map(|(f, v)| {
                let end = |p: [f64; 2], q: [f64; 2]| {
                    linear(&[
                        View { index: 0, camera: &cameras[0], pixel: p },
                        View { index: 1, camera: &cam, pixel: q },
                    ])
                };
                let (x, y) = (end(f.a_px, v.a_px)?, end(f.b_px, v.b_px)?);
                Some(((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt())
            })
            .filter(|l| l.is_finite() && *l > 0.0)
            .collect();
        if lengths.is_empty() {
            return Err(bad(format!("camera {}: the wand cannot be triangulated with camera 1", k + 1)));
        }
        lengths.sort_by(f64::total_cmp);
        let scale = o.length_m / lengths[lengths.len() / 2];
        cameras.push(guesses[k].camera(r, t * scale));
    }
    let object = vec![Vec::new(); cameras.len()];
    let (adjusted, report) = refine(&cameras, &object, wand, o)?;
    // The first camera's frame, y up and z toward it: X_lab = F · X_cam1, F = diag(1, −1, −1).
    let first = &adjusted[0];
    let (r0, t0) = (first.r(), Vector3::from(first.translation_m));
    let f = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0));
    let out = adjusted
        .iter()
        .map(|c| {
            // X_c = R X_w + t, X_w = R0ᵀ (X_cam1 − t0), X_cam1 = F X_lab.
            let r = c.r() * r0.transpose() * f;
            let t = Vector3::from(c.translation_m) - c.r() * r0.transpose() * t0;
            Camera { rotation: Camera::rows(&r), translation_m: [t.x, t.y, t.z], ..c.clone() }
        })
        .collect();
    Ok((out, report))
}
