//! The ICRV by randomization: actual miss variance against that of random recombinations.

use crate::rng::Rng;
use crate::{actual_misses, cloud, CoordError, ResultFunction};

/// The ICRV of a block (see the crate docs for the formulas).
#[derive(Clone, Debug, PartialEq)]
pub struct Icrv {
    /// Mean surrogate variance / actual variance; > 1 is compensating covariation.
    pub index: f64,
    /// (1 + #{surrogate variance ≤ actual variance}) / (K + 1), one-sided.
    pub p_value: f64,
    /// K.
    pub permutations: usize,
    pub seed: u64,
    /// Population variance of the miss of the actual throws, m².
    pub actual_variance_m2: f64,
    /// Mean over the K surrogates of their population miss variance, m².
    pub mean_surrogate_variance_m2: f64,
    /// 2.5 % and 97.5 % quantiles (R's type 7) of surrogate variance / actual variance. Under
    /// the null of no covariation 1 lies inside with probability ≈ 95 %.
    pub surrogate_ratio_quantiles: [f64; 2],
}

/// Quantile `p` of sorted values by linear interpolation between order statistics (R type 7).
pub(crate) fn quantile_sorted(sorted: &[f64], p: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = (n - 1) as f64 * p.clamp(0.0, 1.0);
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

/// The ICRV of the block `xs` (speed, angle, height per trial) under the result function `f`,
/// from `permutations` surrogates drawn with `seed`.
///
/// The permutation loop allocates nothing: three column buffers and the K surrogate variances
/// are allocated once, each surrogate shuffles the columns in place (a shuffle of a shuffle is
/// again a uniformly random permutation) and accumulates its variance in one pass, centred on
/// the actual mean miss for accuracy.
pub fn icrv<F: ResultFunction + ?Sized>(
    xs: &[[f64; 3]],
    f: &F,
    permutations: usize,
    seed: u64,
) -> Result<Icrv, CoordError> {
    cloud(xs)?;
    if permutations == 0 {
        return Err(CoordError::NoPermutations);
    }
    let misses = actual_misses(xs, f)?;
    let n = xs.len() as f64;
    let centre = misses.iter().sum::<f64>() / n;
    let actual = misses.iter().map(|m| (m - centre).powi(2)).sum::<f64>() / n;
    if actual.is_nan() || actual <= 0.0 {
        return Err(CoordError::ZeroVariance { what: "miss" });
    }

    let mut speed: Vec<f64> = xs.iter().map(|x| x[0]).collect();
    let mut angle: Vec<f64> = xs.iter().map(|x| x[1]).collect();
    let mut height: Vec<f64> = xs.iter().map(|x| x[2]).collect();
    let mut surrogate = Vec::with_capacity(permutations);
    let mut rng = Rng::new(seed);
    for _ in 0..permutations {
        rng.shuffle(&mut speed);
        rng.shuffle(&mut angle);
        rng.shuffle(&mut height);
        let (mut s1, mut s2) = (0.0, 0.0);
        for ((&v, &a), &h) in speed.iter().zip(&angle).zip(&height) {
            let d = f.miss([v, a, h]) - centre;
            s1 += d;
            s2 += d * d;
        }
        let var = ((s2 - s1 * s1 / n) / n).max(0.0);
        if !var.is_finite() {
            return Err(CoordError::NonFiniteSurrogate);
        }
        surrogate.push(var);
    }

    let k = permutations as f64;
    let mean_surrogate = surrogate.iter().sum::<f64>() / k;
    let at_most_actual = surrogate.iter().filter(|&&s| s <= actual).count();
    surrogate.sort_unstable_by(f64::total_cmp);
    let q = |p: f64| quantile_sorted(&surrogate, p) / actual;
    Ok(Icrv {
        index: mean_surrogate / actual,
        p_value: (1 + at_most_actual) as f64 / (k + 1.0),
        permutations,
        seed,
        actual_variance_m2: actual,
        mean_surrogate_variance_m2: mean_surrogate,
        surrogate_ratio_quantiles: [q(0.025), q(0.975)],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Linear;

    #[test]
    fn quantiles_type_7() {
        let xs = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile_sorted(&xs, 0.0), 1.0);
        assert_eq!(quantile_sorted(&xs, 1.0), 5.0);
        assert_eq!(quantile_sorted(&xs, 0.5), 3.0);
        assert!((quantile_sorted(&xs, 0.1) - 1.4).abs() < 1e-12);
        assert_eq!(quantile_sorted(&[2.0], 0.3), 2.0);
        assert!(quantile_sorted(&[], 0.3).is_nan());
    }

    #[test]
    fn same_seed_same_answer() {
        let xs: Vec<[f64; 3]> = (0..20).map(|i| [i as f64, ((i * 7) % 20) as f64, ((i * 3) % 20) as f64]).collect();
        let f = Linear { weights: [1.0, 1.0, 1.0], offset: 0.0 };
        let a = icrv(&xs, &f, 200, 9);
        let b = icrv(&xs, &f, 200, 9);
        assert!(a.is_ok());
        assert_eq!(a, b);
        assert_ne!(a, icrv(&xs, &f, 200, 10));
    }

    #[test]
    fn a_permutation_invariant_miss_has_index_one() {
        // miss depends on speed only: permuting changes nothing but the order.
        let xs: Vec<[f64; 3]> = (0..10).map(|i| [i as f64, (i * i) as f64, -(i as f64)]).collect();
        let f = Linear { weights: [2.0, 0.0, 0.0], offset: 1.0 };
        let r = icrv(&xs, &f, 100, 1).unwrap_or_else(|e| panic!("{e}"));
        assert!((r.index - 1.0).abs() < 1e-12, "{r:?}");
        // Every surrogate ties with the actual: p = 1.
        assert!((r.p_value - 1.0).abs() < 1e-12, "{r:?}");
    }

    #[test]
    fn errors() {
        let xs = vec![[1.0, 2.0, 3.0], [2.0, 1.0, 4.0], [3.0, 5.0, 1.0]];
        let flat = Linear { weights: [0.0; 3], offset: 0.5 };
        assert_eq!(icrv(&xs, &flat, 10, 1).err(), Some(CoordError::ZeroVariance { what: "miss" }));
        let f = Linear { weights: [1.0; 3], offset: 0.0 };
        assert_eq!(icrv(&xs, &f, 0, 1).err(), Some(CoordError::NoPermutations));
        assert_eq!(icrv(&xs[..2], &f, 10, 1).err(), Some(CoordError::TooFewTrials { trials: 2 }));
    }
}
