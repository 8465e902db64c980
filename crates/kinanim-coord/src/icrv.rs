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
    /// The index over every independent shuffle of the three variables, exactly: the expected
    /// surrogate variance (from the n³ grid of results, see [`exact_expected_surrogate_variance`])
    /// over the actual variance. The Monte Carlo `index` estimates it.
    pub exact_index: f64,
    /// For blocks of at most [`EXACT_P_MAX_TRIALS`] trials: the exact permutation p, the share of
    /// all (n!)² relative orderings of angle and height against speed (the identity included)
    /// whose variance is at most the actual one (ties within a relative 1e-9).
    pub exact_p_value: Option<f64>,
}

/// Blocks up to this size get an exact permutation p ((6!)² = 518 400 orderings).
pub const EXACT_P_MAX_TRIALS: usize = 6;
/// The same limit where the miss depends on the trial (each throw's own release x): then the
/// speeds are permuted too, (n!)³ orderings.
pub const EXACT_P_PER_SLOT_MAX_TRIALS: usize = 4;

/// Two variances this close (relative) are a tie: computed the same way, a surrogate that holds
/// the actual throws in another order differs only by rounding.
pub const TIE_TOLERANCE: f64 = 1e-9;

/// The population variance of `f` over the rows (v[i], a[j(i)], h[k(i)]), centred on `centre`.
fn variance_of(n: usize, miss: impl Fn(usize) -> f64, centre: f64) -> f64 {
    let (mut s1, mut s2) = (0.0, 0.0);
    for i in 0..n {
        let d = miss(i) - centre;
        s1 += d;
        s2 += d * d;
    }
    let nf = n as f64;
    ((s2 - s1 * s1 / nf) / nf).max(0.0)
}

/// A slot basis whose three grids factor: g₀[a][b][c] = `c_only[c]`, g₁[a][b][c] = `b_only[b]`,
/// g₂[a][b][c] = `ab[a·n + b]` (the ballistic miss: the height above the target, tan θ, and
/// −g/(2v²cos²θ)). Their sums and cell-wise products have closed forms in n² steps.
#[derive(Clone, Debug, PartialEq)]
pub struct FactoredBasis {
    pub c_only: Vec<f64>,
    pub b_only: Vec<f64>,
    pub ab: Vec<f64>,
}

impl FactoredBasis {
    /// Each grid's [`GridSums`] and Σ over the cells of gₖ·gₗ, for `n` values a variable.
    fn sums(&self, n: usize) -> Option<([GridSums; 3], [[f64; 3]; 3])> {
        let (u, t, q) = (&self.c_only, &self.b_only, &self.ab);
        if u.len() != n || t.len() != n || q.len() != n * n || n == 0 {
            return None;
        }
        let nf = n as f64;
        let (su, st) = (sum(u), sum(t));
        let rows: Vec<f64> = q.chunks_exact(n).map(sum).collect();
        let mut cols = vec![0.0; n];
        for row in q.chunks_exact(n) {
            for (c, v) in cols.iter_mut().zip(row) {
                *c += v;
            }
        }
        let sq = sum(&rows);
        let scaled = |x: &[f64], k: f64| -> Vec<f64> { x.iter().map(|v| v * k).collect() };
        let tiled = |x: &[f64]| -> Vec<f64> { (0..n).flat_map(|_| x.iter().copied()).collect() };
        let each = |v: f64| vec![v; n];
        let repeated = |x: &[f64]| -> Vec<f64> { x.iter().flat_map(|&v| std::iter::repeat(v).take(n)).collect() };
        // g₀ = u[c]: fixing a, b or (a, b) sums over c; fixing c leaves the n or n² other cells.
        let g0 = GridSums {
            total: nf * nf * su,
            sa: each(nf * su),
            sb: each(nf * su),
            sc: scaled(u, nf * nf),
            sab: vec![su; n * n],
            sac: tiled(&scaled(u, nf)),
            sbc: tiled(&scaled(u, nf)),
        };
        // g₁ = t[b].
        let g1 = GridSums {
            total: nf * nf * st,
            sa: each(nf * st),
            sb: scaled(t, nf * nf),
            sc: each(nf * st),
            sab: tiled(&scaled(t, nf)),
            sac: vec![st; n * n],
            sbc: repeated(&scaled(t, nf)),
        };
        // g₂ = q[a][b].
        let g2 = GridSums {
            total: nf * sq,
            sa: scaled(&rows, nf),
            sb: scaled(&cols, nf),
            sc: each(sq),
            sab: scaled(q, nf),
            sac: repeated(&rows),
            sbc: repeated(&cols),
        };
        let tq = nf * dot(t, &cols);
        let cells = [
            [nf * nf * dot(u, u), nf * su * st, su * sq],
            [nf * su * st, nf * nf * dot(t, t), tq],
            [su * sq, tq, nf * dot(q, q)],
        ];
        Some(([g0, g1, g2], cells))
    }
}

/// A grid's sums over none, one and two fixed indices, for the inclusion–exclusion.
struct GridSums {
    total: f64,
    sa: Vec<f64>,
    sb: Vec<f64>,
    sc: Vec<f64>,
    sab: Vec<f64>,
    sac: Vec<f64>,
    sbc: Vec<f64>,
}

/// The sums of a grid of `n`³ cells (`(a·n + b)·n + c`): rows along c summed in lanes
/// ([`sum`]), added element-wise into the (a, c) and (b, c) sums, the one-index sums from the
/// two-index ones. (Cell by cell, seven running sums in memory made each cell wait on the last
/// one's: most of a coordination bootstrap's time.)
fn grid_sums(grid: &[f64], n: usize) -> GridSums {
    let mut g = GridSums {
        total: 0.0,
        sa: vec![0.0; n],
        sb: vec![0.0; n],
        sc: vec![0.0; n],
        sab: vec![0.0; n * n],
        sac: vec![0.0; n * n],
        sbc: vec![0.0; n * n],
    };
    if n == 0 {
        return g;
    }
    for (r, row) in grid.chunks_exact(n).take(n * n).enumerate() {
        let (a, b) = (r / n, r % n);
        g.sab[r] = sum(row);
        for (s, v) in g.sac[a * n..(a + 1) * n].iter_mut().zip(row) {
            *s += v;
        }
        for (s, v) in g.sbc[b * n..(b + 1) * n].iter_mut().zip(row) {
            *s += v;
        }
    }
    for (a, ab) in g.sab.chunks_exact(n).enumerate() {
        g.sa[a] = sum(ab);
        for (s, v) in g.sb.iter_mut().zip(ab) {
            *s += v;
        }
    }
    for ac in g.sac.chunks_exact(n) {
        for (s, v) in g.sc.iter_mut().zip(ac) {
            *s += v;
        }
    }
    g.total = sum(&g.sa);
    g
}

/// Lanes of partial sums: eight independent running sums the compiler keeps in SIMD registers
/// (one running sum is a chain of dependent additions, four cycles each), added pairwise.
const SUM_LANES: usize = 8;

fn fold_lanes(acc: [f64; SUM_LANES], tail: f64) -> f64 {
    (((acc[0] + acc[4]) + (acc[2] + acc[6])) + ((acc[1] + acc[5]) + (acc[3] + acc[7]))) + tail
}

/// Σ x, in lanes.
fn sum(x: &[f64]) -> f64 {
    let mut acc = [0.0; SUM_LANES];
    let chunks = x.chunks_exact(SUM_LANES);
    let tail: f64 = chunks.remainder().iter().sum();
    for c in chunks {
        for l in 0..SUM_LANES {
            acc[l] += c[l];
        }
    }
    fold_lanes(acc, tail)
}

/// Σ x·y over the shorter's length, in lanes.
fn dot(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    let (x, y) = (&x[..n], &y[..n]);
    let mut acc = [0.0; SUM_LANES];
    let (xc, yc) = (x.chunks_exact(SUM_LANES), y.chunks_exact(SUM_LANES));
    let tail: f64 = xc.remainder().iter().zip(yc.remainder()).map(|(a, b)| a * b).sum();
    for (a, b) in xc.zip(yc) {
        for l in 0..SUM_LANES {
            acc[l] += a[l] * b[l];
        }
    }
    fold_lanes(acc, tail)
}

/// Σ of G[a][b][c]·H[a′][b′][c′] over the cells with a ≠ a′, b ≠ b′, c ≠ c′ (bilinear in G, H),
/// by inclusion–exclusion from the sums with fixed indices and the cell-wise product.
fn distinct_pairs(g: &GridSums, h: &GridSums, cellwise: f64) -> f64 {
    g.total * h.total - dot(&g.sa, &h.sa) - dot(&g.sb, &h.sb) - dot(&g.sc, &h.sc)
        + dot(&g.sab, &h.sab)
        + dot(&g.sac, &h.sac)
        + dot(&g.sbc, &h.sbc)
        - cellwise
}

/// The grid F[a][b][c] = value(v_a, θ_b, h_c), or `None` where a value is not finite.
fn grid_of(xs: &[[f64; 3]], value: impl Fn([f64; 3]) -> f64) -> Option<Vec<f64>> {
    let n = xs.len();
    let mut grid = vec![0.0; n * n * n];
    for a in 0..n {
        for b in 0..n {
            for c in 0..n {
                let m = value([xs[a][0], xs[b][1], xs[c][2]]);
                if !m.is_finite() {
                    return None;
                }
                grid[(a * n + b) * n + c] = m;
            }
        }
    }
    Some(grid)
}

/// The expected population variance of the miss over independent uniform shuffles of each
/// variable, exactly, from the grid F[a][b][c] = f(v_a, θ_b, h_c) (n³ evaluations).
///
/// A surrogate row takes one value of each variable; two different rows never share an index
/// of the same variable. So E[m²] is the grid's mean square, and for two rows E[m_i·m_j] is the
/// mean of F[a][b][c]·F[a′][b′][c′] over a ≠ a′, b ≠ b′, c ≠ c′, found by inclusion–exclusion
/// from the grid's total and its sums over one and two fixed indices. Then
/// E[variance] = (n − 1)/n · (E[m²] − E[m_i·m_j]).
///
/// Where the miss depends on the row (each throw's own release x, [`ResultFunction::per_slot`]),
/// row i's grid is Gᵢ and, with H = Σᵢ Gᵢ, D(G, H) the sum over distinct-index pairs,
/// E[variance] = (n − 1)/n² · Σᵢ E[mᵢ²] − (D(H, H) − Σᵢ D(Gᵢ, Gᵢ)) / (n²·(n(n − 1))³). With a
/// slot basis (Gᵢ = Σₖ wᵢₖ·gₖ) every term is a combination of the three grids gₖ: still n³;
/// without one, the n grids Gᵢ are built one at a time (n⁴ evaluations, n³ memory).
pub fn exact_expected_surrogate_variance<F: ResultFunction + ?Sized>(xs: &[[f64; 3]], f: &F) -> Option<f64> {
    let n = xs.len();
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let pairs = (nf * (nf - 1.0)).powi(3);
    if !f.per_slot() {
        let grid = grid_of(xs, |x| f.miss(x))?;
        let sums = grid_sums(&grid, n);
        let squares = dot(&grid, &grid);
        let distinct = distinct_pairs(&sums, &sums, squares);
        let e_m2 = squares / (nf * nf * nf);
        let e_mm = distinct / pairs;
        return Some((nf - 1.0) / nf * (e_m2 - e_mm));
    }
    // Σᵢ Σ_cells Gᵢ², D(H, H) and Σᵢ D(Gᵢ, Gᵢ).
    let (sum_sq, d_hh, d_ii) = match (0..n).map(|i| f.slot_weights(i)).collect::<Option<Vec<[f64; 3]>>>() {
        // The basis grids hold every combination's basis, so the miss is defined throughout.
        Some(w) => {
            let (sums, cells) = match f.slot_basis_factored(xs).and_then(|b| b.sums(n)) {
                Some((sums, cells)) => (sums.into_iter().collect::<Vec<_>>(), cells),
                None => {
                    let basis = f.slot_basis_grids(xs)?;
                    let cells: [[f64; 3]; 3] =
                        std::array::from_fn(|k| std::array::from_fn(|l| dot(&basis[k], &basis[l])));
                    (basis.iter().map(|g| grid_sums(g, n)).collect(), cells)
                }
            };
            let (mut m, mut s) = ([[0.0; 3]; 3], [0.0; 3]);
            for wi in &w {
                for k in 0..3 {
                    s[k] += wi[k];
                    for l in 0..3 {
                        m[k][l] += wi[k] * wi[l];
                    }
                }
            }
            let (mut sum_sq, mut d_hh, mut d_ii) = (0.0, 0.0, 0.0);
            // Symmetric in (k, l): the pairs k < l count twice.
            for k in 0..3 {
                for l in k..3 {
                    let twice = if k == l { 1.0 } else { 2.0 };
                    let cell = cells[k][l];
                    let q = distinct_pairs(&sums[k], &sums[l], cell);
                    sum_sq += twice * m[k][l] * cell;
                    d_hh += twice * s[k] * s[l] * q;
                    d_ii += twice * m[k][l] * q;
                }
            }
            (sum_sq, d_hh, d_ii)
        }
        _ => {
            let mut h = vec![0.0; n * n * n];
            let (mut sum_sq, mut d_ii) = (0.0, 0.0);
            for i in 0..n {
                let g = grid_of(xs, |x| f.miss_at(x, i))?;
                let sums = grid_sums(&g, n);
                let sq = dot(&g, &g);
                sum_sq += sq;
                d_ii += distinct_pairs(&sums, &sums, sq);
                for (hv, gv) in h.iter_mut().zip(&g) {
                    *hv += gv;
                }
            }
            let sums = grid_sums(&h, n);
            (sum_sq, distinct_pairs(&sums, &sums, dot(&h, &h)), d_ii)
        }
    };
    let e_sum_m2 = sum_sq / (nf * nf * nf);
    Some((nf - 1.0) / (nf * nf) * e_sum_m2 - (d_hh - d_ii) / (nf * nf * pairs))
}

/// The exact permutation p for a small block: all (n!)² orderings of angle and height relative
/// to speed (row order does not change a variance).
fn exact_p<F: ResultFunction + ?Sized>(xs: &[[f64; 3]], f: &F, actual: f64, centre: f64) -> Option<f64> {
    let n = xs.len();
    if n > if f.per_slot() { EXACT_P_PER_SLOT_MAX_TRIALS } else { EXACT_P_MAX_TRIALS } {
        return None;
    }
    let (perms, speeds) = crate::orderings(n, f.per_slot());
    let (mut at_most, mut count) = (0usize, 0usize);
    for pv in &speeds {
        for pa in &perms {
            for ph in &perms {
                let v = variance_of(n, |i| f.miss_at([xs[pv[i]][0], xs[pa[i]][1], xs[ph[i]][2]], i), centre);
                if !v.is_finite() {
                    return None;
                }
                count += 1;
                if v <= actual * (1.0 + TIE_TOLERANCE) {
                    at_most += 1;
                }
            }
        }
    }
    Some(at_most as f64 / count as f64)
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
    // The actual variance by the same formula and order as every surrogate's, so a surrogate
    // holding the same throws in another order ties with it up to rounding.
    let actual = variance_of(xs.len(), |i| misses[i], centre);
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
        let var = variance_of(xs.len(), |i| f.miss_at([speed[i], angle[i], height[i]], i), centre);
        if !var.is_finite() {
            return Err(CoordError::NonFiniteSurrogate);
        }
        surrogate.push(var);
    }

    let k = permutations as f64;
    let mean_surrogate = surrogate.iter().sum::<f64>() / k;
    let at_most_actual = surrogate.iter().filter(|&&s| s <= actual * (1.0 + TIE_TOLERANCE)).count();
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
        exact_index: exact_expected_surrogate_variance(xs, f).map_or(f64::NAN, |e| e / actual),
        exact_p_value: exact_p(xs, f, actual, centre),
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

    /// Every ordering of angle and height against speed, averaged by brute force.
    fn enumerated_mean_variance(xs: &[[f64; 3]], f: &dyn ResultFunction) -> f64 {
        fn perms(n: usize) -> Vec<Vec<usize>> {
            if n == 0 {
                return vec![vec![]];
            }
            let mut out = Vec::new();
            for p in perms(n - 1) {
                for k in 0..=p.len() {
                    let mut q = p.clone();
                    q.insert(k, n - 1);
                    out.push(q);
                }
            }
            out
        }
        let n = xs.len();
        let ps = perms(n);
        let mut sum = 0.0;
        for pa in &ps {
            for ph in &ps {
                let m: Vec<f64> = (0..n).map(|i| f.miss([xs[i][0], xs[pa[i]][1], xs[ph[i]][2]])).collect();
                let mean = m.iter().sum::<f64>() / n as f64;
                sum += m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64;
            }
        }
        sum / (ps.len() * ps.len()) as f64
    }

    #[test]
    fn exact_index_equals_full_enumeration_and_monte_carlo_agrees() {
        // A nonlinear result function and small blocks (n ≤ 6).
        struct Curved;
        impl ResultFunction for Curved {
            fn miss(&self, x: [f64; 3]) -> f64 {
                x[0] * x[1] - 0.3 * x[2] * x[2] + (0.5 * x[0]).sin()
            }
        }
        for n in 3..=6 {
            let xs: Vec<[f64; 3]> = (0..n)
                .map(|i| [i as f64 * 0.7 + 1.0, ((i * 5) % n) as f64 * 0.3 - 0.2, ((i * 2) % n) as f64 * 0.5])
                .collect();
            let exact = exact_expected_surrogate_variance(&xs, &Curved).unwrap();
            let brute = enumerated_mean_variance(&xs, &Curved);
            // Both sum the same products in different orders: 1e-12 relative.
            assert!((exact - brute).abs() <= 1e-12 * brute.abs().max(1e-300), "n {n}: {exact} vs {brute}");
        }
        // The Monte Carlo index lies within a few of its standard errors of the exact one.
        let xs: Vec<[f64; 3]> =
            (0..20).map(|i| [i as f64 * 0.1, ((i * 7) % 20) as f64 * 0.05, ((i * 3) % 20) as f64 * 0.02]).collect();
        let f = Linear { weights: [1.0, -2.0, 0.5], offset: 0.0 };
        let r = icrv(&xs, &f, 20_000, 3).unwrap();
        // SE of a mean of 20 000 surrogate ratios; their SD is below the mean here, so
        // 4·mean/√K bounds 4 SE.
        let se_bound = 4.0 * r.index / (20_000f64).sqrt();
        assert!((r.index - r.exact_index).abs() < se_bound, "{} vs {}", r.index, r.exact_index);
    }

    /// Regression: blocks of 3 gave p = 0.018 where the exact permutation p is 1/36.
    #[test]
    fn exact_p_of_a_perfectly_compensating_block_of_three() {
        // miss = v + θ + h, the actual block lying near the manifold (sums 6, 6.01, 6.02) while
        // every other of the 36 orderings mixes values that do not compensate.
        let xs = vec![[1.0, 2.0, 3.0], [4.0, 7.0, -4.99], [9.0, 3.0, -5.98]];
        let f = Linear { weights: [1.0, 1.0, 1.0], offset: 0.0 };
        let r = icrv(&xs, &f, 1000, 1).unwrap();
        assert_eq!(r.exact_p_value, Some(1.0 / 36.0), "{r:?}");
        // Ties: a miss of speed alone gives every ordering the actual variance: p = 1.
        let g = Linear { weights: [1.0, 0.0, 0.0], offset: 0.0 };
        assert_eq!(icrv(&xs, &g, 100, 1).unwrap().exact_p_value, Some(1.0));
        // Large blocks get none.
        let big: Vec<[f64; 3]> = (0..7).map(|i| [i as f64, (i * 3 % 7) as f64, (i * 5 % 7) as f64]).collect();
        assert_eq!(icrv(&big, &f, 10, 1).unwrap().exact_p_value, None);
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
