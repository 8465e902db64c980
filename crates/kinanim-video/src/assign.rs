//! The Hungarian method: the assignment of rows to columns of least total cost.
//!
//! The shortest-augmenting-path form with row and column potentials (Kuhn 1955, Munkres 1957,
//! as Jonker & Volgenant arrange it), O(n² m) for n rows and m ≥ n columns.

/// For a cost matrix of `rows × cols` (row-major, finite costs), the column each row gets
/// (every row one column, no column twice) minimizing the total; `None` for a row only when
/// there are more rows than columns. A non-finite cost is forbidden: never chosen when an
/// assignment of finite costs exists.
pub fn assign(cost: &[f64], rows: usize, cols: usize) -> Vec<Option<usize>> {
    if rows == 0 || cols == 0 || cost.len() != rows * cols {
        return vec![None; rows];
    }
    if rows > cols {
        // Transposed: columns take rows.
        let t: Vec<f64> = (0..cols * rows).map(|k| cost[(k % rows) * cols + k / rows]).collect();
        let by_col = assign(&t, cols, rows);
        let mut out = vec![None; rows];
        for (c, r) in by_col.into_iter().enumerate() {
            if let Some(r) = r {
                out[r] = Some(c);
            }
        }
        return out;
    }
    // A forbidden entry costs more than any assignment of finite ones (rows × the largest), and
    // no more: a huge constant would swamp the potentials' small differences.
    let max_finite = cost.iter().filter(|c| c.is_finite()).fold(0.0f64, |m, c| m.max(c.abs()));
    let big = (max_finite + 1.0) * (rows as f64 + 1.0) * 10.0;
    let a = |i: usize, j: usize| {
        let c = cost[i * cols + j];
        if c.is_finite() {
            c
        } else {
            big
        }
    };
    // 1-based potentials u (rows), v (columns); p[j] the row holding column j (0: none).
    let (n, m) = (rows, cols);
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; m + 1];
    let mut p = vec![0usize; m + 1];
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        let mut minv = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=m {
                if !used[j] {
                    let cur = a(i0 - 1, j - 1) - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut out = vec![None; n];
    for j in 1..=m {
        if p[j] != 0 {
            out[p[j] - 1] = Some(j - 1);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn total(cost: &[f64], cols: usize, a: &[Option<usize>]) -> f64 {
        a.iter().enumerate().filter_map(|(i, j)| j.map(|j| cost[i * cols + j])).sum()
    }

    /// Every permutation's total, the least of them: the truth for small matrices.
    fn brute(cost: &[f64], rows: usize, cols: usize) -> f64 {
        fn go(cost: &[f64], rows: usize, cols: usize, i: usize, used: &mut Vec<bool>) -> f64 {
            if i == rows {
                return 0.0;
            }
            let mut best = f64::INFINITY;
            for j in 0..cols {
                if !used[j] {
                    used[j] = true;
                    best = best.min(cost[i * cols + j] + go(cost, rows, cols, i + 1, used));
                    used[j] = false;
                }
            }
            best
        }
        go(cost, rows, cols, 0, &mut vec![false; cols])
    }

    /// Against exhaustive search on 500 random matrices up to 6 × 7 (a linear congruential
    /// generator: the test needs no crate). Totals agree to 1e-9: sums of six numbers below 100.
    #[test]
    fn equals_exhaustive_search() {
        let mut state = 12345u64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..500 {
            let rows = 1 + (next() * 6.0) as usize;
            let cols = rows + (next() * 2.0) as usize;
            let cost: Vec<f64> = (0..rows * cols).map(|_| (next() * 100.0).round()).collect();
            let a = assign(&cost, rows, cols);
            let mut seen = std::collections::HashSet::new();
            assert!(a.iter().all(|j| j.is_some_and(|j| seen.insert(j))));
            assert!((total(&cost, cols, &a) - brute(&cost, rows, cols)).abs() < 1e-9);
        }
    }

    /// Regression: forbidden entries (∞) once cost 1e18, whose potentials swamped the finite
    /// costs' differences and returned a worse assignment. Tracks with a private "missing"
    /// column each, as the tracker builds them.
    #[test]
    fn forbidden_entries_do_not_swamp_small_costs() {
        let inf = f64::INFINITY;
        // Two tracks, two detections, then a missing column per track.
        let cost = [100.0, 325.0, 10404.0, inf, 325.0, 100.0, inf, 10404.0];
        assert_eq!(assign(&cost, 2, 4), vec![Some(0), Some(1)]);
        let cost = [inf, 3.0, 9.0, inf, 1.0, inf, inf, 9.0];
        assert_eq!(assign(&cost, 2, 4), vec![Some(1), Some(0)]);
    }

    #[test]
    fn more_rows_than_columns() {
        let cost = [1.0, 9.0, 2.0, 0.5, 9.0, 9.0];
        assert_eq!(assign(&cost, 3, 2), vec![Some(0), Some(1), None]);
    }
}
