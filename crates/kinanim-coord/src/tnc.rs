//! TNC: the tolerance, noise and covariation costs of a block (Müller & Sternad 2004; the cost
//! form of Cohen & Sternad 2009). Grids and rules are in the crate docs.

use crate::rng::Rng;
use crate::{actual_misses, cloud, gradient, Cloud, CoordError, Model};

/// How the TNC searches are bounded and repeated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TncOptions {
    /// The tolerance search's box: shifts of at most this many SDs of each variable (Cohen &
    /// Sternad search a fixed, bounded execution space).
    pub t_bound_sd: f64,
    /// The covariation search: this many runs of the pairwise swaps, the first in the fixed
    /// order, the others in seeded random orders; the best is C, all give the spread.
    pub c_restarts: usize,
    pub seed: u64,
}

impl Default for TncOptions {
    fn default() -> Self {
        TncOptions { t_bound_sd: 3.0, c_restarts: 20, seed: 1 }
    }
}

/// Blocks up to this size get C from an exhaustive search over every re-pairing ((6!)²).
pub const EXHAUSTIVE_C_MAX_TRIALS: usize = 6;
/// The same where the miss depends on the trial (each throw's own release x): the speeds are
/// re-paired too, (4!)³.
pub const EXHAUSTIVE_C_PER_SLOT_MAX_TRIALS: usize = 4;

/// Coarse shift grid: 2·20 + 1 = 41 values per variable (21 with four variables, 41⁴ being
/// 2.8 million shifts) ...
const COARSE_HALF: i32 = 20;
const COARSE_HALF_4D: i32 = 10;
/// ... over ±3 SD.
const COARSE_RANGE_SD: f64 = 3.0;
/// The pattern search stops after this many halvings of the coarse step (0.15·2⁻²⁰ SD).
const HALVINGS: u32 = 20;
/// ... or after this many moves.
const MAX_MOVES: usize = 10_000;
/// Shrink grid: 101 values on [0, 1], then 101 on ± one step around the best.
const SHRINK_STEPS: usize = 100;
/// Swaps: at most this many sweeps, each swap lowering the pair's Σ|miss| by more than this
/// relative amount.
const MAX_SWEEPS: usize = 1000;
const SWAP_TOLERANCE: f64 = 1e-12;
/// A shift or shrink replaces the best so far only when it lowers Σ|miss| by more than this
/// relative amount, so rounding cannot make the search drift along the manifold.
const ACCEPT_TOLERANCE: f64 = 1e-12;

/// The bound a candidate must beat to replace a best Σ|miss| of `best`.
#[inline]
fn to_beat(best: f64) -> f64 {
    best * (1.0 - ACCEPT_TOLERANCE)
}

/// The TNC costs of a block, metres of mean |miss|.
#[derive(Clone, Debug, PartialEq)]
pub struct Tnc {
    /// P = mean |miss| of the actual throws.
    pub performance_m: f64,
    pub t_cost_m: f64,
    pub n_cost_m: f64,
    pub c_cost_m: f64,
    /// The best rigid shift Δ found (speed m/s, angle rad, height m[, release x m]) and P there.
    pub best_shift: Vec<f64>,
    pub shifted_performance_m: f64,
    /// The best shrink factor s found and P there.
    pub best_shrink: f64,
    pub shrunk_performance_m: f64,
    /// P after the pairwise swaps, and how many swaps were made.
    pub swapped_performance_m: f64,
    pub swaps: usize,
    /// The best shift in SDs of each variable, and the bound it was searched within.
    pub best_shift_sd: Vec<f64>,
    pub t_bound_sd: f64,
    /// C over the restarts: [least, greatest], metres (the reported C is the least, or the
    /// exhaustive optimum for small blocks).
    pub c_spread_m: [f64; 2],
    /// Whether C came from the exhaustive search.
    pub c_exhaustive: bool,
}

/// Σ|miss(xᵢ + Δ)|, or ∞ once the running sum reaches `bound` or a miss is not finite.
#[inline]
fn shifted_sum<const D: usize, F: Model<D> + ?Sized>(xs: &[[f64; D]], f: &F, d: [f64; D], bound: f64) -> f64 {
    let mut s = 0.0;
    for (i, x) in xs.iter().enumerate() {
        let m = f.result_at(std::array::from_fn(|j| x[j] + d[j]), i);
        if !m.is_finite() {
            return f64::INFINITY;
        }
        s += m.abs();
        if s >= bound {
            return f64::INFINITY;
        }
    }
    s
}

/// Σ|miss(mean + s·(xᵢ − mean))|, or ∞ as for [`shifted_sum`].
#[inline]
fn shrunk_sum<const D: usize, F: Model<D> + ?Sized>(xs: &[[f64; D]], f: &F, mean: [f64; D], k: f64, bound: f64) -> f64 {
    let mut s = 0.0;
    for (i, x) in xs.iter().enumerate() {
        let m = f.result_at(std::array::from_fn(|j| mean[j] + k * (x[j] - mean[j])), i);
        if !m.is_finite() {
            return f64::INFINITY;
        }
        s += m.abs();
        if s >= bound {
            return f64::INFINITY;
        }
    }
    s
}

/// Every offset in {−half, …, half}^D, the first variable slowest (the grid order of the 3-D
/// search: speed, then angle, then height).
fn lattice<const D: usize>(half: i32) -> impl Iterator<Item = [i32; D]> {
    let side = (2 * half + 1) as usize;
    (0..side.pow(D as u32)).map(move |mut k| {
        let mut o = [0i32; D];
        for j in (0..D).rev() {
            o[j] = (k % side) as i32 - half;
            k /= side;
        }
        o
    })
}

/// The best rigid shift and its Σ|miss|: coarse grid, linearised candidate, pattern search.
fn best_shift<const D: usize, F: Model<D> + ?Sized>(
    xs: &[[f64; D]],
    f: &F,
    c: &Cloud<D>,
    actual_sum: f64,
    bound_sd: f64,
) -> ([f64; D], f64) {
    let half = if D > 3 { COARSE_HALF_4D } else { COARSE_HALF };
    let step = c.sd.map(|s| s * COARSE_RANGE_SD / f64::from(half));
    let inside = |d: [f64; D]| (0..D).all(|j| d[j].abs() <= bound_sd * c.sd[j] * (1.0 + 1e-12));
    let (mut best, mut best_sum) = ([0.0; D], actual_sum);
    for o in lattice::<D>(half) {
        let d: [f64; D] = std::array::from_fn(|j| f64::from(o[j]) * step[j]);
        if !inside(d) {
            continue;
        }
        let s = shifted_sum(xs, f, d, to_beat(best_sum));
        if s < to_beat(best_sum) {
            (best, best_sum) = (d, s);
        }
    }
    // The minimum-norm shift (in SD units) that puts the mean on the linearised manifold.
    let m0 = f.result(c.mean);
    if let (Some(g), true) = (gradient(f, c.mean, c.sd), m0.is_finite()) {
        let gz: [f64; D] = std::array::from_fn(|j| g[j] * c.sd[j]);
        let norm2: f64 = gz.iter().map(|v| v * v).sum();
        if norm2 > 0.0 {
            let d: [f64; D] = std::array::from_fn(|j| -m0 * gz[j] * c.sd[j] / norm2);
            if inside(d) {
                let s = shifted_sum(xs, f, d, to_beat(best_sum));
                if s < to_beat(best_sum) {
                    (best, best_sum) = (d, s);
                }
            }
        }
    }
    // Pattern search on ever finer 3^D stencils.
    let mut h = step;
    let (mut halvings, mut moves) = (0, 0);
    while halvings < HALVINGS && moves < MAX_MOVES {
        let centre = best;
        let mut improved = false;
        for o in lattice::<D>(1) {
            if o.iter().all(|&v| v == 0) {
                continue;
            }
            let d: [f64; D] = std::array::from_fn(|j| centre[j] + f64::from(o[j]) * h[j]);
            // The search stays in its box (it once walked to +8 SD of speed).
            if !inside(d) {
                continue;
            }
            let s = shifted_sum(xs, f, d, to_beat(best_sum));
            if s < to_beat(best_sum) {
                (best, best_sum, improved) = (d, s, true);
            }
        }
        if improved {
            moves += 1;
        } else {
            h = h.map(|v| v / 2.0);
            halvings += 1;
        }
    }
    (best, best_sum)
}

/// The best shrink factor and its Σ|miss|: 101 values on [0, 1], then 101 around the best.
fn best_shrink<const D: usize, F: Model<D> + ?Sized>(
    xs: &[[f64; D]],
    f: &F,
    mean: [f64; D],
    actual_sum: f64,
) -> (f64, f64) {
    let (mut best, mut best_sum) = (1.0, actual_sum);
    let steps = SHRINK_STEPS as f64;
    for k in (0..=SHRINK_STEPS).rev() {
        let s = k as f64 / steps;
        let v = shrunk_sum(xs, f, mean, s, to_beat(best_sum));
        if v < to_beat(best_sum) {
            (best, best_sum) = (s, v);
        }
    }
    let (lo, hi) = ((best - 1.0 / steps).max(0.0), (best + 1.0 / steps).min(1.0));
    for k in 0..=SHRINK_STEPS {
        let s = lo + (hi - lo) * k as f64 / steps;
        let v = shrunk_sum(xs, f, mean, s, to_beat(best_sum));
        if v < to_beat(best_sum) {
            (best, best_sum) = (s, v);
        }
    }
    (best, best_sum)
}

/// Greedy pairwise swaps of one variable's values between two trials; returns Σ|miss| after
/// and the number of swaps.
fn swapped<const D: usize, F: Model<D> + ?Sized>(xs: &[[f64; D]], f: &F, misses: &[f64]) -> (f64, usize) {
    let order: Vec<usize> = (0..xs.len()).collect();
    let vars: Vec<usize> = (0..D).collect();
    swapped_in_order(xs, f, misses, &vars, &order)
}

/// The swaps with the variables and the trials visited in the given orders.
fn swapped_in_order<const D: usize, F: Model<D> + ?Sized>(
    xs: &[[f64; D]],
    f: &F,
    misses: &[f64],
    vars: &[usize],
    order: &[usize],
) -> (f64, usize) {
    let mut ys = xs.to_vec();
    let mut abs: Vec<f64> = misses.iter().map(|m| m.abs()).collect();
    let mut swaps = 0;
    for _ in 0..MAX_SWEEPS {
        let mut any = false;
        for &var in vars {
            for (oi, &i) in order.iter().enumerate() {
                for &j in &order[oi + 1..] {
                    let (vi, vj) = (ys[i][var], ys[j][var]);
                    if vi == vj {
                        continue;
                    }
                    let limit = (abs[i] + abs[j]) * (1.0 - SWAP_TOLERANCE);
                    let mut xi = ys[i];
                    xi[var] = vj;
                    let mi = f.result_at(xi, i).abs();
                    // An undefined throw (NaN) is never swapped in.
                    if mi.is_nan() || mi >= limit {
                        continue;
                    }
                    let mut xj = ys[j];
                    xj[var] = vi;
                    let mj = f.result_at(xj, j).abs();
                    if mi + mj < limit {
                        ys[i] = xi;
                        ys[j] = xj;
                        abs[i] = mi;
                        abs[j] = mj;
                        swaps += 1;
                        any = true;
                    }
                }
            }
        }
        if !any {
            break;
        }
    }
    (abs.iter().sum(), swaps)
}

/// The least Σ|miss| over every re-pairing of the block's values (each variable permuted
/// across the trials; row order aside: (n!)^(D−1) orderings of the others against the first,
/// all D permuted where the miss depends on the trial).
fn exhaustive_pairing<const D: usize, F: Model<D> + ?Sized>(xs: &[[f64; D]], f: &F) -> f64 {
    let n = xs.len();
    let (ps, firsts) = crate::orderings(n, f.depends_on_slot());
    let mut best = f64::INFINITY;
    // An odometer over the D permutations: variable 0 from `firsts`, the others from `ps`.
    let sizes: [usize; D] = std::array::from_fn(|j| if j == 0 { firsts.len() } else { ps.len() });
    let mut idx = [0usize; D];
    loop {
        let perm = |j: usize| if j == 0 { &firsts[idx[0]] } else { &ps[idx[j]] };
        let mut s = 0.0;
        for i in 0..n {
            let x: [f64; D] = std::array::from_fn(|j| xs[perm(j)[i]][j]);
            s += f.result_at(x, i).abs();
            if !(s < best) {
                break;
            }
        }
        if s < best {
            best = s;
        }
        let mut j = D;
        loop {
            if j == 0 {
                return best;
            }
            j -= 1;
            idx[j] += 1;
            if idx[j] < sizes[j] {
                break;
            }
            idx[j] = 0;
        }
    }
}

/// The TNC costs of the block `xs` under `f` with the default bounds and restarts.
pub fn tnc<const D: usize, F: Model<D> + ?Sized>(xs: &[[f64; D]], f: &F) -> Result<Tnc, CoordError> {
    tnc_with(xs, f, &TncOptions::default())
}

/// The TNC costs of the block `xs` under `f` (see the crate docs): T within ±`t_bound_sd` SDs,
/// C as the best of `c_restarts` swap runs (exhaustive for blocks of at most six).
pub fn tnc_with<const D: usize, F: Model<D> + ?Sized>(
    xs: &[[f64; D]],
    f: &F,
    options: &TncOptions,
) -> Result<Tnc, CoordError> {
    let c = cloud(xs)?;
    let misses = actual_misses(xs, f)?;
    let n = xs.len() as f64;
    let actual_sum: f64 = misses.iter().map(|m| m.abs()).sum();
    let p = actual_sum / n;
    let bound = if options.t_bound_sd.is_finite() && options.t_bound_sd >= 0.0 { options.t_bound_sd } else { 3.0 };
    let (shift, shift_sum) = best_shift(xs, f, &c, actual_sum, bound);
    let (shrink, shrink_sum) = best_shrink(xs, f, c.mean, actual_sum);
    let cost = |sum: f64| (p - sum / n).max(0.0);
    // C: the fixed order first, then seeded random orders of the variables and the trials.
    let (mut swap_sum, mut swaps) = swapped(xs, f, &misses);
    let mut spread = [cost(swap_sum), cost(swap_sum)];
    let mut rng = Rng::new(options.seed);
    for _ in 1..options.c_restarts.max(1) {
        let mut order: Vec<usize> = (0..xs.len()).collect();
        rng.shuffle(&mut order);
        let mut vars: Vec<usize> = (0..D).collect();
        rng.shuffle(&mut vars);
        let (s, k) = swapped_in_order(xs, f, &misses, &vars, &order);
        spread = [spread[0].max(cost(s)), spread[1].min(cost(s))];
        if s < swap_sum {
            (swap_sum, swaps) = (s, k);
        }
    }
    let spread = [spread[1], spread[0]];
    // (n!)^(D−1) re-pairings, or (n!)^D with a slot-dependent miss.
    let free = if f.depends_on_slot() { D } else { D - 1 };
    let exhaustive = xs.len()
        <= match free {
            0..=2 => EXHAUSTIVE_C_MAX_TRIALS,
            _ => EXHAUSTIVE_C_PER_SLOT_MAX_TRIALS,
        };
    if exhaustive {
        swap_sum = swap_sum.min(exhaustive_pairing(xs, f));
    }
    Ok(Tnc {
        performance_m: p,
        t_cost_m: cost(shift_sum),
        n_cost_m: cost(shrink_sum),
        c_cost_m: cost(swap_sum),
        best_shift: shift.to_vec(),
        shifted_performance_m: shift_sum / n,
        best_shrink: shrink,
        shrunk_performance_m: shrink_sum / n,
        swapped_performance_m: swap_sum / n,
        swaps,
        best_shift_sd: (0..D).map(|j| if c.sd[j] > 0.0 { shift[j] / c.sd[j] } else { 0.0 }).collect(),
        t_bound_sd: bound,
        c_spread_m: spread,
        c_exhaustive: exhaustive,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Linear, ResultFunction};

    #[test]
    fn bounded_sums_stop_early_and_reject_undefined_throws() {
        let xs = [[1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]];
        let f = Linear { weights: [1.0, 0.0, 0.0], offset: 0.0 };
        assert_eq!(shifted_sum(&xs, &f, [0.0; 3], f64::INFINITY), 6.0);
        assert_eq!(shifted_sum(&xs, &f, [0.0; 3], 2.5), f64::INFINITY);
        assert_eq!(shrunk_sum(&xs, &f, [2.0, 0.0, 0.0], 0.0, f64::INFINITY), 6.0);
        let nan = Linear { weights: [f64::NAN, 0.0, 0.0], offset: 0.0 };
        assert_eq!(shifted_sum(&xs, &nan, [0.0; 3], f64::INFINITY), f64::INFINITY);
    }

    #[test]
    fn swaps_pair_up_compensating_values() {
        // miss = x1 + x2: pairing each x1 with its negative in x2 gives zero miss everywhere.
        let xs = [[1.0, 2.0, 0.0], [2.0, -3.0, 1.0], [3.0, 1.0, 2.0], [-1.0, -2.0, 0.5], [-2.0, -1.0, 0.1]];
        let f = Linear { weights: [1.0, 1.0, 0.0], offset: 0.0 };
        let misses: Vec<f64> = xs.iter().map(|x| f.miss(*x)).collect();
        let (sum, swaps) = swapped(&xs, &f, &misses);
        assert!(swaps > 0);
        assert!(sum < 1e-12, "{sum}");
    }
}
