//! A camera: the pinhole with lens distortion, as OpenCV models it.
//!
//! A world point `X` (metres, the calibration object's axes) is seen at `X_c = R X + t` in the
//! camera's axes (x right, y down, z forward along the optical axis); its normalized image point
//! `(x, y) = (X_c.x / X_c.z, X_c.y / X_c.z)` is distorted,
//!
//! ```text
//! r² = x² + y²,  radial = 1 + k1 r² + k2 r⁴
//! x_d = x · radial + 2 p1 x y + p2 (r² + 2 x²)
//! y_d = y · radial + p1 (r² + 2 y²) + 2 p2 x y
//! ```
//!
//! and lands at pixel `u = fx x_d + cx`, `v = fy y_d + cy` — kinanim's pixels: u right, v down,
//! the top-left pixel's centre at (0, 0).

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

/// Lens distortion: radial `k1`, `k2` and tangential `p1`, `p2` (OpenCV's first four).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Distortion {
    pub k1: f64,
    pub k2: f64,
    pub p1: f64,
    pub p2: f64,
}

impl Distortion {
    /// The distorted normalized point of `(x, y)`.
    pub fn apply(&self, x: f64, y: f64) -> [f64; 2] {
        let r2 = x * x + y * y;
        let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
        [
            x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x),
            y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y,
        ]
    }

    /// The undistorted normalized point that [`Distortion::apply`] takes to `(xd, yd)`, by
    /// Newton's method from `(xd, yd)`; `None` where it does not converge (far outside the
    /// image, where the polynomial folds back).
    pub fn remove(&self, xd: f64, yd: f64) -> Option<[f64; 2]> {
        if *self == Distortion::default() {
            return Some([xd, yd]);
        }
        let (mut x, mut y) = (xd, yd);
        for _ in 0..50 {
            let [fx, fy] = self.apply(x, y);
            let (ex, ey) = (fx - xd, fy - yd);
            if ex.abs() < 1e-15 && ey.abs() < 1e-15 {
                return Some([x, y]);
            }
            // The Jacobian of `apply`.
            let r2 = x * x + y * y;
            let radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2;
            let d_radial = 2.0 * self.k1 + 4.0 * self.k2 * r2; // ∂radial/∂(r²) · 2
            let a = radial + x * d_radial * x + 2.0 * self.p1 * y + 6.0 * self.p2 * x;
            let b = x * d_radial * y + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
            let c = y * d_radial * x + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
            let d = radial + y * d_radial * y + 6.0 * self.p1 * y + 2.0 * self.p2 * x;
            let det = a * d - b * c;
            if !(det.is_finite() && det.abs() > 1e-12) {
                return None;
            }
            x -= (d * ex - b * ey) / det;
            y -= (a * ey - c * ex) / det;
            if !(x.is_finite() && y.is_finite()) {
                return None;
            }
        }
        let [fx, fy] = self.apply(x, y);
        ((fx - xd).hypot(fy - yd) < 1e-12).then_some([x, y])
    }
}

/// A calibrated camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// The image's size, pixels.
    pub width_px: u32,
    pub height_px: u32,
    /// Focal lengths and principal point, pixels.
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    pub distortion: Distortion,
    /// `camera_from_world`: X_c = R X + t (rows of R).
    pub rotation: [[f64; 3]; 3],
    pub translation_m: [f64; 3],
}

impl Camera {
    pub(crate) fn r(&self) -> Matrix3<f64> {
        Matrix3::from_row_slice(&self.rotation.concat())
    }

    /// A rotation matrix as the rows `rotation` holds ([`Camera::r`]'s inverse).
    pub(crate) fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
    }

    /// The camera's centre in the world, metres: `−Rᵀ t`.
    pub fn centre_m(&self) -> [f64; 3] {
        let c = -(self.r().transpose() * Vector3::from(self.translation_m));
        [c.x, c.y, c.z]
    }

    /// The optical axis in the world (unit): the third row of R.
    pub fn looking_along(&self) -> [f64; 3] {
        self.rotation[2]
    }

    /// The point in the camera's axes.
    pub fn to_camera(&self, x: [f64; 3]) -> [f64; 3] {
        let c = self.r() * Vector3::from(x) + Vector3::from(self.translation_m);
        [c.x, c.y, c.z]
    }

    /// Where the world point is seen, pixels; `None` behind the camera.
    pub fn project(&self, x: [f64; 3]) -> Option<[f64; 2]> {
        let c = self.to_camera(x);
        if !(c[2] > 0.0) {
            return None;
        }
        let [xd, yd] = self.distortion.apply(c[0] / c[2], c[1] / c[2]);
        Some([self.fx_px * xd + self.cx_px, self.fy_px * yd + self.cy_px])
    }

    /// The pixel with the lens's distortion removed: where a distortion-free camera with the
    /// same focal lengths and principal point would see the point.
    pub fn undistort(&self, u: f64, v: f64) -> Option<[f64; 2]> {
        let [x, y] = self.distortion.remove((u - self.cx_px) / self.fx_px, (v - self.cy_px) / self.fy_px)?;
        Some([self.fx_px * x + self.cx_px, self.fy_px * y + self.cy_px])
    }

    /// The linear part, `K [R | t]` (the 3 × 4 projection without distortion).
    pub fn projection(&self) -> [[f64; 4]; 3] {
        let k = Matrix3::new(self.fx_px, 0.0, self.cx_px, 0.0, self.fy_px, self.cy_px, 0.0, 0.0, 1.0);
        let kr = k * self.r();
        let kt = k * Vector3::from(self.translation_m);
        let mut p = [[0.0; 4]; 3];
        for (i, row) in p.iter_mut().enumerate() {
            *row = [kr[(i, 0)], kr[(i, 1)], kr[(i, 2)], kt[i]];
        }
        p
    }

    /// The 11 DLT coefficients of the linear part (`L1 … L11`, the projection divided by its
    /// last element), in kinanim's pixels.
    pub fn dlt11(&self) -> [f64; 11] {
        crate::dlt::coefficients(&self.projection())
    }

    /// Whether every number is finite, the focal lengths positive and R a rotation.
    pub fn check(&self) -> Result<(), String> {
        let numbers = [self.fx_px, self.fy_px, self.cx_px, self.cy_px]
            .into_iter()
            .chain([self.distortion.k1, self.distortion.k2, self.distortion.p1, self.distortion.p2])
            .chain(self.rotation.concat())
            .chain(self.translation_m);
        if numbers.into_iter().any(|x| !x.is_finite()) {
            return Err("a camera's numbers must all be finite".into());
        }
        if !(self.fx_px > 0.0 && self.fy_px > 0.0) {
            return Err("a camera's focal lengths must be positive".into());
        }
        let r = self.r();
        let off = (r * r.transpose() - Matrix3::identity()).abs().max();
        if off > 1e-6 || (r.determinant() - 1.0).abs() > 1e-6 {
            return Err(format!("a camera's rotation is not a rotation (|R Rᵀ − I| = {off:.1e})"));
        }
        Ok(())
    }

    /// The camera from its parameter vector (see [`Params`]): its rotation is `exp(ω) · R₀`,
    /// a small turn ω (the vector's 5th to 7th numbers) on top of this camera's own R₀, so the
    /// parameters stay well-conditioned whatever R₀ is (a level camera's is a half-turn, where
    /// an axis-angle vector of R itself is ill-defined).
    pub(crate) fn from_params(&self, p: &Params) -> Camera {
        let turn = Rotation3::from_scaled_axis(Vector3::new(p.0[4], p.0[5], p.0[6]));
        let m = turn.matrix() * self.r();
        Camera {
            fx_px: p.0[0],
            fy_px: p.0[1],
            cx_px: p.0[2],
            cy_px: p.0[3],
            rotation: Camera::rows(&m),
            translation_m: [p.0[7], p.0[8], p.0[9]],
            distortion: Distortion { k1: p.0[10], k2: p.0[11], p1: p.0[12], p2: p.0[13] },
            ..self.clone()
        }
    }

    /// Its parameter vector, the turn ω zero (see [`Camera::from_params`]).
    pub(crate) fn params(&self) -> Params {
        let d = self.distortion;
        Params([
            self.fx_px,
            self.fy_px,
            self.cx_px,
            self.cy_px,
            0.0,
            0.0,
            0.0,
            self.translation_m[0],
            self.translation_m[1],
            self.translation_m[2],
            d.k1,
            d.k2,
            d.p1,
            d.p2,
        ])
    }
}

/// A camera's 14 parameters: fx, fy, cx, cy, a turn ω on top of the camera's rotation (an axis
/// times its angle, 3), t (3), k1, k2, p1, p2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Params(pub [f64; 14]);
