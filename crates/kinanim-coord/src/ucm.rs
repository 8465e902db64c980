//! The uncontrolled manifold of the miss at the block mean (Scholz & Schöner 1999).

use crate::{cloud, gradient, CoordError, Model};

/// The name of the normalisation used, as reported in [`Ucm::normalisation`].
pub const UCM_NORMALISATION: &str = "per-dof, ΔV = (V_UCM − V_ORT)/V_TOT";

/// The UCM variances of a block (see the crate docs). Units: SD units² when standardized
/// (V_TOT = 1), else the raw units² of the variables (meaningful only when they share units).
#[derive(Clone, Debug, PartialEq)]
pub struct Ucm {
    /// Variance along the UCM per degree of freedom (D − 1 of them).
    pub v_ucm: f64,
    /// Variance across it, along J (1 degree of freedom).
    pub v_ort: f64,
    /// Σ|dᵢ|² / (D·n).
    pub v_tot: f64,
    /// (V_UCM − V_ORT) / V_TOT, in [−D, D/(D − 1)]: [−3, 1.5] for three variables.
    pub delta_v: f64,
    pub normalisation: &'static str,
    pub standardized: bool,
    /// ∂miss/∂x at the mean in the units used (per SD when standardized), one per variable.
    pub jacobian: Vec<f64>,
    pub dim_ucm: usize,
    pub dim_ort: usize,
}

/// The UCM analysis of the block `xs` under `f` at its mean, standardized (each variable over
/// its population SD) or in raw units.
pub fn ucm<const D: usize, F: Model<D> + ?Sized>(xs: &[[f64; D]], f: &F, standardize: bool) -> Result<Ucm, CoordError> {
    let c = cloud(xs)?;
    let g = gradient(f, c.mean, c.sd).ok_or(CoordError::BadGradient)?;
    let scale = if standardize { c.sd } else { [1.0; D] };
    let j: [f64; D] = std::array::from_fn(|k| g[k] * scale[k]);
    let norm = j.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm.is_nan() || norm <= 0.0 || !norm.is_finite() {
        return Err(CoordError::BadGradient);
    }
    let u = j.map(|v| v / norm);
    let (mut along, mut total) = (0.0, 0.0);
    for x in xs {
        let d: [f64; D] = std::array::from_fn(|k| (x[k] - c.mean[k]) / scale[k]);
        let p: f64 = d.iter().zip(&u).map(|(a, b)| a * b).sum();
        along += p * p;
        total += d.iter().map(|v| v * v).sum::<f64>();
    }
    let n = xs.len() as f64;
    let (dim_ucm, dim_ort) = (D - 1, 1);
    let v_ucm = (total - along).max(0.0) / (n * dim_ucm as f64);
    let v_ort = along / (n * dim_ort as f64);
    let v_tot = total / (n * D as f64);
    Ok(Ucm {
        v_ucm,
        v_ort,
        v_tot,
        delta_v: (v_ucm - v_ort) / v_tot,
        normalisation: UCM_NORMALISATION,
        standardized: standardize,
        jacobian: j.to_vec(),
        dim_ucm,
        dim_ort,
    })
}

impl Ucm {
    /// ΔV's Fisher z over its bounds for this UCM's dimensions ([`delta_v_z_in`]).
    pub fn delta_v_z(&self) -> f64 {
        delta_v_z_in(self.delta_v, self.dim_ucm + self.dim_ort)
    }
}

/// ΔV on an unbounded scale: the Fisher z-transform of ΔV over its bounds [−3, 1.5] for a 2-D UCM
/// in a 3-D space (per-dof normalisation), ΔVz = ½·ln((3 + ΔV)/(1.5 − ΔV)), as UCM studies
/// transform ΔV before statistics (e.g. Solnik, Furmanek, Piscitelli 2020, *Front. Hum.
/// Neurosci.*). ±∞ at the bounds.
pub fn delta_v_z(delta_v: f64) -> f64 {
    delta_v_z_in(delta_v, 3)
}

/// The same for a (D − 1)-dimensional UCM in D variables: bounds [−D, D/(D − 1)],
/// ΔVz = ½·ln((D + ΔV)/(D/(D − 1) − ΔV)).
pub fn delta_v_z_in(delta_v: f64, dims: usize) -> f64 {
    let d = dims as f64;
    0.5 * ((d + delta_v) / (d / (d - 1.0) - delta_v)).ln()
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
