//! Woltring's generalized cross-validation smoothing spline (GCVSPL), for equally spaced samples.
//!
//! The smoothed series `f` minimizes `Σ (yᵢ − f(tᵢ))² + λ ∫ (f⁽ᵐ⁾(t))² dt` over all functions:
//! the minimizer is the natural spline of degree 2m − 1 with a knot at every sample (m = 3: the
//! quintic spline of Woltring 1986). λ is chosen by generalized cross-validation (Craven & Wahba
//! 1979): the minimum of `GCV(λ) = n · RSS / tr(I − A)²`, `A` the influence matrix, the same
//! function GCVSPL minimizes (its `WK(1)`).
//!
//! How it is computed, in the sample index (unit spacing):
//! - the Reinsch form for general m: with `D` the (n − m) × n matrix of m-th differences and `Σ`
//!   the Gram matrix of the cardinal B-splines of order m (the Peano kernels of those
//!   differences, so `D f = Σ γ` where `f⁽ᵐ⁾ = Σᵢ γᵢ Nₘ(t − i)`), the fit solves
//!   `(Σ + λ D Dᵀ) γ = D y` and `f = y − λ Dᵀ γ`; the matrix is banded (half-bandwidth m) and
//!   positive definite for every λ ≥ 0, so interpolation (λ → 0) is as well conditioned as
//!   smoothing;
//! - `tr(I − A) = λ tr((Σ + λ D Dᵀ)⁻¹ D Dᵀ)` from the band of the inverse (Hutchinson & de Hoog
//!   1985), so a GCV evaluation costs O(n m²);
//! - λ: the smallest GCV on a grid of 12 points per decade of the equivalent cutoff (from 0.49
//!   cycles per sample down to one cycle per run, at least 0.002), then a golden-section search
//!   in log λ between the grid neighbours. GCVSPL instead walks from λ giving about n/2 degrees
//!   of freedom to the first local minimum; where GCV has one minimum the two agree;
//! - derivatives: the natural spline of degree 2m − 1 through the smoothed values (it is the
//!   smoothing spline itself: a natural spline is fixed by its values at its knots), in the
//!   cardinal B-spline basis, differentiated exactly at the samples.
//!
//! Missing samples (NaN) split a series into runs, each fitted on its own with one λ for the
//! whole series (their residuals and traces summed); runs shorter than 2m samples (GCVSPL's
//! minimum) are left as they are, without derivatives.

use crate::{present_runs, SignalError};

/// The half order m of the spline (degree 2m − 1): 2 cubic, 3 quintic (GCVSPL's usual), 4 heptic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HalfOrder(usize);

impl HalfOrder {
    pub const CUBIC: HalfOrder = HalfOrder(2);
    pub const QUINTIC: HalfOrder = HalfOrder(3);

    /// 2, 3 or 4 (a linear spline, m = 1, has no second derivative).
    pub fn new(m: usize) -> Result<HalfOrder, SignalError> {
        if (2..=4).contains(&m) {
            Ok(HalfOrder(m))
        } else {
            Err(SignalError::HalfOrder { half_order: m })
        }
    }

    pub fn get(self) -> usize {
        self.0
    }
}

/// How much smoothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Smoothness {
    /// Chosen by generalized cross-validation.
    Gcv,
    /// A given λ in the sample index (unit spacing), ≥ 0.
    LambdaPerSample(f64),
}

/// The smoothing used, and what GCV saw there.
#[derive(Clone, Debug, PartialEq)]
pub struct SplineChoice {
    pub half_order: HalfOrder,
    /// λ with time in samples (`λ_SI = λ · h^(2m−1)`, h the sample interval in seconds).
    pub lambda_per_sample: f64,
    /// Where the spline's gain is one half (−6 dB, as scipy's `filtfilt(butter(2, fc))` at fc):
    /// `fs · λ^(−1/2m) / 2π`.
    pub equivalent_cutoff_hz: f64,
    /// `tr(A)`: the effective number of parameters, summed over runs.
    pub effective_dof: f64,
    /// `tr(I − A)`: GCVSPL's `WK(3)`.
    pub residual_dof: f64,
    /// `n · RSS / tr(I − A)²` (GCVSPL's `WK(1)`), in the data's units squared.
    pub gcv: f64,
    /// RSS / n (GCVSPL's `WK(2)`).
    pub mean_squared_residual: f64,
    /// The GCV minimum is at the end of the grid searched (the data want no or all smoothing).
    pub at_search_edge: bool,
    /// Samples fitted (in runs of at least 2m).
    pub samples: usize,
}

/// A smoothed series with its derivatives from the spline (per second, per second squared);
/// NaN where the input was missing or its run too short.
#[derive(Clone, Debug, PartialEq)]
pub struct SmoothedSeries {
    pub values: Vec<f64>,
    pub velocity: Vec<f64>,
    pub acceleration: Vec<f64>,
}

/// The outcome of [`smoothing_spline`]: one series per input, one λ for all.
#[derive(Clone, Debug, PartialEq)]
pub struct SplineFit {
    pub series: Vec<SmoothedSeries>,
    pub choice: SplineChoice,
}

/// Smooths every series with one λ (GCV over all of them together, as GCVSPL's K datasets).
/// `None` when no run has 2m samples.
pub fn smoothing_spline(
    xs: &[&[f64]],
    sample_rate_hz: f64,
    half_order: HalfOrder,
    smoothness: Smoothness,
) -> Result<Option<SplineFit>, SignalError> {
    if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
        return Err(SignalError::SampleRate { sample_rate_hz });
    }
    let m = half_order.0;
    let problem = Problem::new(xs, m);
    if problem.runs.is_empty() {
        return Ok(None);
    }
    let (lambda, at_search_edge) = match smoothness {
        Smoothness::LambdaPerSample(l) if l.is_finite() && l >= 0.0 => (l, false),
        Smoothness::LambdaPerSample(l) => return Err(SignalError::Lambda { lambda: l }),
        Smoothness::Gcv => problem.gcv_search(),
    };
    let eval = problem.evaluate(lambda, true);
    let h = 1.0 / sample_rate_hz;
    let mut series: Vec<SmoothedSeries> = xs
        .iter()
        .map(|x| SmoothedSeries {
            values: x.to_vec(),
            velocity: vec![f64::NAN; x.len()],
            acceleration: vec![f64::NAN; x.len()],
        })
        .collect();
    let basis = Basis::new(m);
    for (run, fitted) in problem.runs.iter().zip(&eval.fitted) {
        let out = &mut series[run.signal];
        out.values[run.start..run.start + fitted.len()].copy_from_slice(fitted);
        let Some((d1, d2)) = basis.derivatives(fitted) else { continue };
        for (i, (a, b)) in d1.iter().zip(&d2).enumerate() {
            out.velocity[run.start + i] = a / h;
            out.acceleration[run.start + i] = b / (h * h);
        }
    }
    let n = problem.samples as f64;
    let choice = SplineChoice {
        half_order,
        lambda_per_sample: lambda,
        equivalent_cutoff_hz: if lambda > 0.0 {
            sample_rate_hz * lambda.powf(-1.0 / (2 * m) as f64) / std::f64::consts::TAU
        } else {
            f64::INFINITY
        },
        effective_dof: n - eval.residual_dof,
        residual_dof: eval.residual_dof,
        gcv: eval.gcv(problem.samples),
        mean_squared_residual: eval.rss / n,
        at_search_edge,
        samples: problem.samples,
    };
    Ok(Some(SplineFit { series, choice }))
}

/// One contiguous run of present samples of one series.
struct Run {
    signal: usize,
    start: usize,
    y: Vec<f64>,
}

struct Problem {
    m: usize,
    runs: Vec<Run>,
    samples: usize,
    /// Σ's band: `N_2m(m + k)`, k = 0..m−1.
    sigma: Vec<f64>,
    /// D Dᵀ's band, k = 0..m.
    ddt: Vec<f64>,
    /// The m-th difference coefficients, `(−1)^(m−k) C(m, k)`.
    diff: Vec<f64>,
}

struct Evaluation {
    rss: f64,
    residual_dof: f64,
    fitted: Vec<Vec<f64>>,
}

impl Evaluation {
    fn gcv(&self, samples: usize) -> f64 {
        samples as f64 * self.rss / (self.residual_dof * self.residual_dof)
    }
}

impl Problem {
    fn new(xs: &[&[f64]], m: usize) -> Problem {
        let mut runs = Vec::new();
        for (signal, x) in xs.iter().enumerate() {
            for r in present_runs(x) {
                if r.len() >= 2 * m {
                    runs.push(Run { signal, start: r.start, y: x[r].to_vec() });
                }
            }
        }
        let samples = runs.iter().map(|r| r.y.len()).sum();
        let sigma = (0..m).map(|k| cardinal_bspline(2 * m, (m + k) as f64)).collect();
        let diff: Vec<f64> =
            (0..=m).map(|k| if (m - k) % 2 == 0 { 1.0 } else { -1.0 } * binomial(m, k) as f64).collect();
        let ddt = (0..=m).map(|k| (0..=m - k).map(|l| diff[l] * diff[l + k]).sum()).collect();
        Problem { m, runs, samples, sigma, ddt, diff }
    }

    /// The λ of least GCV, and whether it is at the grid's end.
    fn gcv_search(&self) -> (f64, bool) {
        let m = self.m as f64;
        let longest = self.runs.iter().map(|r| r.y.len()).max().unwrap_or(1) as f64;
        // λ from the equivalent cutoff f (cycles per sample): λ = (2π f)^(−2m).
        let lambda_at = |f: f64| (std::f64::consts::TAU * f).powf(-2.0 * m);
        // The smooth end stops at 0.002 cycles per sample: beyond it λ·DDᵀ's condition number
        // passes ~1e13 and the fit of a long run would lose its low-frequency digits.
        let (f_hi, f_lo) = (0.49_f64, (1.0 / longest).max(2e-3));
        let points = ((f_hi / f_lo).log10() * 12.0).ceil().max(2.0) as usize;
        // From the smoothest to the roughest: on ties (data GCV cannot tell apart, such as an
        // exact polynomial) the smoother wins.
        let grid: Vec<f64> =
            (0..=points).map(|i| (lambda_at(f_lo * (f_hi / f_lo).powf(i as f64 / points as f64))).ln()).collect();
        let score = |ln_lambda: f64| self.evaluate(ln_lambda.exp(), false).gcv(self.samples);
        let values: Vec<f64> = grid.iter().map(|&g| score(g)).collect();
        // The least finite value (a NaN never wins, even at the grid's start).
        let mut best = values.iter().position(|v| v.is_finite()).unwrap_or(0);
        for (i, v) in values.iter().enumerate() {
            if *v < values[best] {
                best = i;
            }
        }
        if best == 0 || best == grid.len() - 1 || !values[best].is_finite() {
            return (grid[best].exp(), true);
        }
        // Golden section on ln λ between the neighbours (GCV is unimodal there on a fine grid).
        let (mut a, mut b) = (grid[best + 1], grid[best - 1]);
        let r = (5f64.sqrt() - 1.0) / 2.0;
        let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
        let (mut fc, mut fd) = (score(c), score(d));
        while (b - a).abs() > 1e-9 {
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - r * (b - a);
                fc = score(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + r * (b - a);
                fd = score(d);
            }
        }
        (((a + b) / 2.0).exp(), false)
    }

    /// Fits every run at λ: the residual sum of squares, `tr(I − A)` and (if asked) the values.
    fn evaluate(&self, lambda: f64, keep: bool) -> Evaluation {
        let m = self.m;
        let (mut rss, mut residual_dof) = (0.0, 0.0);
        let mut fitted = Vec::new();
        let mut factored: Option<(usize, BandLdl, f64)> = None;
        for run in &self.runs {
            let n = run.y.len();
            let rows = n - m;
            if factored.as_ref().map(|f| f.0) != Some(rows) {
                let ldl = BandLdl::new(rows, m, |k| if k < m { self.sigma[k] } else { 0.0 } + lambda * self.ddt[k]);
                let trace = lambda * ldl.trace_of_inverse_times(&self.ddt);
                factored = Some((rows, ldl, trace));
            }
            // Set just above for this run's size.
            let Some((_, ldl, trace)) = factored.as_ref() else { continue };
            residual_dof += trace;
            // γ from (Σ + λ D Dᵀ) γ = D y.
            let mut gamma: Vec<f64> = (0..rows).map(|i| (0..=m).map(|k| self.diff[k] * run.y[i + k]).sum()).collect();
            ldl.solve(&mut gamma);
            // f = y − λ Dᵀ γ.
            let mut f = run.y.clone();
            for (i, g) in gamma.iter().enumerate() {
                for k in 0..=m {
                    f[i + k] -= lambda * self.diff[k] * g;
                }
            }
            rss += run.y.iter().zip(&f).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
            if keep {
                fitted.push(f);
            }
        }
        Evaluation { rss, residual_dof, fitted }
    }
}

/// `L D Lᵀ` of a symmetric positive definite band matrix (half-bandwidth `w`).
struct BandLdl {
    n: usize,
    w: usize,
    /// `l[i * w + (k − 1)]` = L[i][i − k], k = 1..=w.
    l: Vec<f64>,
    d: Vec<f64>,
}

impl BandLdl {
    /// `entry(k)` gives M[i][i − k] (k = 0..=w): the matrix is Toeplitz.
    #[allow(clippy::needless_range_loop)] // the band's indices are the algorithm
    fn new(n: usize, w: usize, entry: impl Fn(usize) -> f64) -> BandLdl {
        let mut l = vec![0.0; n * w.max(1)];
        let mut d = vec![0.0; n];
        let lij = |l: &[f64], i: usize, j: usize| if i == j { 1.0 } else { l[i * w + (i - j - 1)] };
        for i in 0..n {
            let lo = i.saturating_sub(w);
            for j in lo..i {
                // L[i][j] d[j] = M[i][j] − Σ_{k<j} L[i][k] L[j][k] d[k].
                let mut s = entry(i - j);
                for k in lo.max(j.saturating_sub(w))..j {
                    s -= lij(&l, i, k) * lij(&l, j, k) * d[k];
                }
                l[i * w + (i - j - 1)] = s / d[j];
            }
            let mut s = entry(0);
            for k in lo..i {
                let v = lij(&l, i, k);
                s -= v * v * d[k];
            }
            d[i] = s;
        }
        BandLdl { n, w, l, d }
    }

    fn at(&self, i: usize, j: usize) -> f64 {
        if i == j {
            1.0
        } else {
            self.l[i * self.w + (i - j - 1)]
        }
    }

    fn solve(&self, b: &mut [f64]) {
        let (n, w) = (self.n, self.w);
        for i in 0..n {
            for j in i.saturating_sub(w)..i {
                b[i] -= self.at(i, j) * b[j];
            }
        }
        for (v, d) in b.iter_mut().zip(&self.d) {
            *v /= d;
        }
        for i in (0..n).rev() {
            for j in i + 1..(i + w + 1).min(n) {
                b[i] -= self.at(j, i) * b[j];
            }
        }
    }

    /// `tr(M⁻¹ T)` for a symmetric Toeplitz band `T` (`t[k]` = T[i][i ± k], k ≤ w), from the
    /// band of M⁻¹ (Hutchinson & de Hoog 1985).
    fn trace_of_inverse_times(&self, t: &[f64]) -> f64 {
        let (n, w) = (self.n, self.w);
        // s[i * (w + 1) + k] = (M⁻¹)[i + k][i], k = 0..=w.
        let mut s = vec![0.0; n * (w + 1)];
        let get = |s: &[f64], i: usize, j: usize| {
            let (hi, lo) = if i >= j { (i, j) } else { (j, i) };
            s[lo * (w + 1) + (hi - lo)]
        };
        for i in (0..n).rev() {
            let top = (i + w).min(n - 1);
            for j in (i + 1..=top).rev() {
                let mut v = 0.0;
                for k in i + 1..=top {
                    v -= self.at(k, i) * get(&s, k, j);
                }
                s[i * (w + 1) + (j - i)] = v;
            }
            let mut v = 1.0 / self.d[i];
            for k in i + 1..=top {
                v -= self.at(k, i) * get(&s, k, i);
            }
            s[i * (w + 1)] = v;
        }
        let mut trace = 0.0;
        for i in 0..n {
            trace += s[i * (w + 1)] * t[0];
            for k in 1..=w.min(n - 1 - i) {
                trace += 2.0 * s[i * (w + 1) + k] * t[k];
            }
        }
        trace
    }
}

/// The cardinal B-spline of order `r` (degree r − 1) on [0, r], at x.
pub(crate) fn cardinal_bspline(r: usize, x: f64) -> f64 {
    if r == 1 {
        return if (0.0..1.0).contains(&x) { 1.0 } else { 0.0 };
    }
    if x <= 0.0 || x >= r as f64 {
        return 0.0;
    }
    (x * cardinal_bspline(r - 1, x) + (r as f64 - x) * cardinal_bspline(r - 1, x - 1.0)) / (r - 1) as f64
}

/// The k-th derivative of the cardinal B-spline of order r at x (k ≤ r − 2, where it is continuous).
fn cardinal_bspline_derivative(r: usize, k: usize, x: f64) -> f64 {
    (0..=k)
        .map(|l| if l % 2 == 0 { 1.0 } else { -1.0 } * binomial(k, l) as f64 * cardinal_bspline(r - k, x - l as f64))
        .sum()
}

fn binomial(n: usize, k: usize) -> u64 {
    (0..k).fold(1u64, |acc, i| acc * (n - i) as u64 / (i as u64 + 1))
}

/// The natural spline of degree 2m − 1 on unit-spaced knots, through given values, in the basis
/// `N_2m(t − u + 2m − 1)`, u = 0..n + 2m − 3.
struct Basis {
    m: usize,
    /// `N_2m^(k)(2m − 1 − q)`, q = 0..=2m − 2, for k = 0..=2m − 2.
    table: Vec<Vec<f64>>,
}

impl Basis {
    fn new(m: usize) -> Basis {
        let r = 2 * m;
        let table = (0..=r - 2)
            .map(|k| (0..=r - 2).map(|q| cardinal_bspline_derivative(r, k, (r - 1 - q) as f64)).collect())
            .collect();
        Basis { m, table }
    }

    /// First and second derivatives at the knots (per sample, per sample squared).
    fn derivatives(&self, values: &[f64]) -> Option<(Vec<f64>, Vec<f64>)> {
        let m = self.m;
        let n = values.len();
        let width = 2 * m - 1;
        let unknowns = n + 2 * m - 2;
        // Rows: m − 1 natural conditions f^(m..2m−2)(0) = 0, the n values, the conditions at n − 1.
        let mut rows: Vec<(usize, Vec<f64>, f64)> = Vec::with_capacity(unknowns);
        for k in m..=2 * m - 2 {
            rows.push((0, self.table[k].clone(), 0.0));
        }
        for (i, v) in values.iter().enumerate() {
            rows.push((i, self.table[0].clone(), *v));
        }
        for k in m..=2 * m - 2 {
            rows.push((n - 1, self.table[k].clone(), 0.0));
        }
        debug_assert_eq!(rows.len(), unknowns);
        let c = band_solve(rows, unknowns, width)?;
        let at = |k: usize, i: usize| (0..width).map(|q| self.table[k][q] * c[i + q]).sum::<f64>();
        Some(((0..n).map(|i| at(1, i)).collect(), (0..n).map(|i| at(2, i)).collect()))
    }
}

/// Solves a square system whose row r holds `width` coefficients from column `first`, by
/// Gaussian elimination with partial pivoting (the rows are kept dense over the columns they
/// can reach). `None` if singular.
fn band_solve(rows: Vec<(usize, Vec<f64>, f64)>, n: usize, width: usize) -> Option<Vec<f64>> {
    // Each row as (first column, dense coefficients up to `span`, right-hand side).
    let span = 3 * width;
    let mut a: Vec<(usize, Vec<f64>, f64)> = rows
        .into_iter()
        .map(|(first, coeffs, rhs)| {
            let mut dense = vec![0.0; span];
            dense[..coeffs.len()].copy_from_slice(&coeffs);
            (first, dense, rhs)
        })
        .collect();
    let coef = |row: &(usize, Vec<f64>, f64), col: usize| {
        if col < row.0 || col >= row.0 + span {
            0.0
        } else {
            row.1[col - row.0]
        }
    };
    for col in 0..n {
        // Pivot among the rows that can reach this column (they start at or before it).
        let mut piv = col;
        let mut best = coef(&a[col], col).abs();
        let mut r = col + 1;
        while r < n && a[r].0 <= col {
            let v = coef(&a[r], col).abs();
            if v > best {
                best = v;
                piv = r;
            }
            r += 1;
        }
        // Rows further down may start later but still be sorted; scan a window to be safe.
        for (rr, row) in a.iter().enumerate().take((col + 2 * width + 1).min(n)).skip(r) {
            let v = coef(row, col).abs();
            if v > best {
                best = v;
                piv = rr;
            }
        }
        if best == 0.0 || !best.is_finite() {
            return None;
        }
        a.swap(col, piv);
        // Re-base the pivot row at `col` so elimination works on aligned slices.
        rebase(&mut a[col], col, span);
        let (pivot_row, rest) = a.split_at_mut(col + 1);
        let p = &pivot_row[col];
        let pv = p.1[0];
        for row in rest.iter_mut().take(2 * width + 1) {
            let v = coef(row, col);
            if v == 0.0 {
                continue;
            }
            rebase(row, col, span);
            let f = v / pv;
            for j in 0..span {
                row.1[j] -= f * p.1[j];
            }
            row.1[0] = 0.0;
            row.2 -= f * p.2;
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let row = &a[r];
        let mut s = row.2;
        for j in 1..span {
            let col = row.0 + j;
            if col < n {
                s -= row.1[j] * x[col];
            }
        }
        x[r] = s / row.1[0];
    }
    Some(x)
}

/// Shifts a row's dense window to start at column `col` (≥ its start); what falls off the left
/// must be zero.
fn rebase(row: &mut (usize, Vec<f64>, f64), col: usize, span: usize) {
    if row.0 == col {
        return;
    }
    let shift = col - row.0;
    let mut dense = vec![0.0; span];
    dense[..span - shift].copy_from_slice(&row.1[shift..span]);
    row.1 = dense;
    row.0 = col;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cardinal_bsplines_at_integers_are_the_eulerian_numbers() {
        // N_6 at 1..5 is (1, 26, 66, 26, 1) / 120; N_4 at 1..3 is (1, 4, 1) / 6.
        for (x, v) in [(1.0, 1.0), (2.0, 26.0), (3.0, 66.0), (4.0, 26.0), (5.0, 1.0)] {
            assert!((cardinal_bspline(6, x) - v / 120.0).abs() < 1e-15);
        }
        for (x, v) in [(1.0, 1.0), (2.0, 4.0), (3.0, 1.0)] {
            assert!((cardinal_bspline(4, x) - v / 6.0).abs() < 1e-15);
        }
    }
}
