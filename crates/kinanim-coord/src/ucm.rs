//! The uncontrolled manifold of the miss at the block mean (Scholz & Schöner 1999).

use crate::{cloud, gradient, CoordError, ResultFunction};

/// The name of the normalisation used, as reported in [`Ucm::normalisation`].
pub const UCM_NORMALISATION: &str = "per-dof, ΔV = (V_UCM − V_ORT)/V_TOT";

/// The UCM variances of a block (see the crate docs). Units: SD units² when standardized
/// (V_TOT = 1), else the raw units² of the variables (meaningful only when they share units).
#[derive(Clone, Debug, PartialEq)]
pub struct Ucm {
    /// Variance along the UCM per degree of freedom (2 of them).
    pub v_ucm: f64,
    /// Variance across it, along J (1 degree of freedom).
    pub v_ort: f64,
    /// Σ|dᵢ|² / (3n).
    pub v_tot: f64,
    /// (V_UCM − V_ORT) / V_TOT, in [−3, 1.5].
    pub delta_v: f64,
    pub normalisation: &'static str,
    pub standardized: bool,
    /// ∂miss/∂x at the mean in the units used (per SD when standardized).
    pub jacobian: [f64; 3],
    pub dim_ucm: usize,
    pub dim_ort: usize,
}

/// The UCM analysis of the block `xs` under `f` at its mean, standardized (each variable over
/// its population SD) or in raw units.
pub fn ucm<F: ResultFunction + ?Sized>(xs: &[[f64; 3]], f: &F, standardize: bool) -> Result<Ucm, CoordError> {
    let c = cloud(xs)?;
    let g = gradient(f, c.mean, c.sd).ok_or(CoordError::BadGradient)?;
    let scale = if standardize { c.sd } else { [1.0; 3] };
    let j = [g[0] * scale[0], g[1] * scale[1], g[2] * scale[2]];
    let norm = (j[0] * j[0] + j[1] * j[1] + j[2] * j[2]).sqrt();
    if norm.is_nan() || norm <= 0.0 || !norm.is_finite() {
        return Err(CoordError::BadGradient);
    }
    let u = j.map(|v| v / norm);
    let (mut along, mut total) = (0.0, 0.0);
    for x in xs {
        let d = [0, 1, 2].map(|k| (x[k] - c.mean[k]) / scale[k]);
        let p = d[0] * u[0] + d[1] * u[1] + d[2] * u[2];
        along += p * p;
        total += d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    }
    let n = xs.len() as f64;
    let (dim_ucm, dim_ort) = (2, 1);
    let v_ucm = (total - along).max(0.0) / (n * dim_ucm as f64);
    let v_ort = along / (n * dim_ort as f64);
    let v_tot = total / (n * 3.0);
    Ok(Ucm {
        v_ucm,
        v_ort,
        v_tot,
        delta_v: (v_ucm - v_ort) / v_tot,
        normalisation: UCM_NORMALISATION,
        standardized: standardize,
        jacobian: j,
        dim_ucm,
        dim_ort,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Linear;

    #[test]
    fn all_along_the_manifold_or_all_across_it() {
        let f = Linear { weights: [1.0, 1.0, 0.0], offset: 0.0 };
        // Along: (1, −1, 0) and (0, 0, 1) only.
        let along: Vec<[f64; 3]> = (0..12).map(|i| [i as f64, -(i as f64), ((i * 5) % 12) as f64]).collect();
        let r = ucm(&along, &f, false).unwrap_or_else(|e| panic!("{e}"));
        assert!(r.v_ort < 1e-20 && (r.delta_v - 1.5).abs() < 1e-12, "{r:?}");
        assert_eq!(r.normalisation, "per-dof, ΔV = (V_UCM − V_ORT)/V_TOT");
        // Standardized, V_TOT is 1.
        let s = ucm(&along, &f, true).unwrap_or_else(|e| panic!("{e}"));
        assert!((s.v_tot - 1.0).abs() < 1e-12 && s.standardized, "{s:?}");
    }

    #[test]
    fn flat_function_has_no_ucm() {
        let xs = vec![[1.0, 2.0, 3.0], [2.0, 1.0, 4.0], [3.0, 5.0, 1.0]];
        let f = Linear { weights: [0.0; 3], offset: 1.0 };
        assert_eq!(ucm(&xs, &f, true).err(), Some(CoordError::BadGradient));
    }
}

/// ΔV on an unbounded scale: the Fisher z-transform of ΔV over its bounds [−3, 1.5] for a 2-D UCM
/// in a 3-D space (per-dof normalisation), ΔVz = ½·ln((3 + ΔV)/(1.5 − ΔV)), as UCM studies
/// transform ΔV before statistics (e.g. Solnik, Furmanek, Piscitelli 2020, *Front. Hum.
/// Neurosci.*). ±∞ at the bounds.
pub fn delta_v_z(delta_v: f64) -> f64 {
    0.5 * ((3.0 + delta_v) / (1.5 - delta_v)).ln()
}
