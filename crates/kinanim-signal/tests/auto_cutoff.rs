//! `auto_cutoff` evaluates the residual curve only where it decides something (the fitted part,
//! then upwards from the lowest cutoff to the crossing). Its choice must be the one made on the
//! whole curve, bit for bit: checked here against Winter's selection written out from its
//! definition over `residual_curve`'s whole grid, on recordings modelled as a digitizer makes
//! them (movement, noise, the digitizer's resolution, hidden markers), and on signals without a
//! crossing.

use kinanim_signal::{auto_cutoff, residual_curve_multi, Convention, CutoffChoice, ResidualAnalysis};

/// A seeded uniform in [0, 1) (a linear congruential generator: the test owns its randomness).
struct Uniform(u64);

impl Uniform {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// A standard normal (Box–Muller).
    fn normal(&mut self) -> f64 {
        let (u, v) = (1.0 - self.next(), self.next());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// One coordinate of a marker as digitized: a movement of a few harmonics (0.3–8 Hz), noise of
/// 0.5–5 mm, rounded to the digitizer's resolution (0.1–1 mm), and, in some recordings, the
/// marker hidden for a stretch (NaN) or missing at the start.
fn digitized(u: &mut Uniform, n: usize, sample_rate_hz: f64) -> Vec<f64> {
    let harmonics: Vec<(f64, f64, f64)> =
        (0..3).map(|_| (0.3 + 7.7 * u.next(), 0.02 + 0.3 * u.next(), std::f64::consts::TAU * u.next())).collect();
    let (noise_m, resolution_m) = (0.0005 + 0.0045 * u.next(), 0.0001 + 0.0009 * u.next());
    let mut x: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / sample_rate_hz;
            let clean: f64 = harmonics.iter().map(|(f, a, ph)| a * (std::f64::consts::TAU * f * t + ph).sin()).sum();
            ((clean + noise_m * u.normal()) / resolution_m).round() * resolution_m
        })
        .collect();
    if u.next() < 0.5 {
        let start = (u.next() * 0.8 * n as f64) as usize;
        let end = (start + 1 + (u.next() * 0.1 * n as f64) as usize).min(n);
        x[start..end].fill(f64::NAN);
    }
    if u.next() < 0.2 {
        x[0] = f64::NAN;
    }
    x
}

/// Winter's selection over the whole grid, from its definition: the line fitted by least
/// squares to the residuals at cutoffs ≥ `fit_from`·fs, its intercept, and the first grid point
/// (from the lowest) whose residual is at most the intercept, interpolated linearly from the
/// point before. No choice with fewer than 4 grid points, 8 present samples or 2 fitted
/// points.
fn whole_curve_choice(xs: &[&[f64]], settings: &ResidualAnalysis) -> Option<(f64, f64, f64, Vec<f64>, Vec<f64>)> {
    let fs = settings.sample_rate_hz;
    let steps = (settings.fit_to * fs / settings.step_hz).floor() as usize;
    let grid: Vec<f64> = (1..=steps).map(|k| k as f64 * settings.step_hz).collect();
    if grid.len() < 4 || xs.iter().flat_map(|x| x.iter()).filter(|v| v.is_finite()).count() < 8 {
        return None;
    }
    let curve = residual_curve_multi(xs, fs, settings.convention, &grid).unwrap();
    let fitted: Vec<(f64, f64)> = grid
        .iter()
        .zip(&curve)
        .filter(|(f, r)| **f >= settings.fit_from * fs && r.is_finite())
        .map(|(f, r)| (*f, *r))
        .collect();
    if fitted.len() < 2 {
        return None;
    }
    let n = fitted.len() as f64;
    let mean_f = fitted.iter().map(|p| p.0).sum::<f64>() / n;
    let mean_r = fitted.iter().map(|p| p.1).sum::<f64>() / n;
    let s_fr: f64 = fitted.iter().map(|p| (p.0 - mean_f) * (p.1 - mean_r)).sum();
    let s_ff: f64 = fitted.iter().map(|p| (p.0 - mean_f) * (p.0 - mean_f)).sum();
    let slope = s_fr / s_ff;
    let intercept = mean_r - slope * mean_f;
    let k = curve.iter().position(|r| *r <= intercept)?;
    let cutoff = if k == 0 {
        grid[0]
    } else {
        grid[k - 1] + (curve[k - 1] - intercept) / (curve[k - 1] - curve[k]) * (grid[k] - grid[k - 1])
    };
    Some((cutoff, intercept, slope, grid, curve))
}

fn assert_same_choice(xs: &[&[f64]], settings: &ResidualAnalysis, what: &str) -> Option<CutoffChoice> {
    let got = auto_cutoff(xs, settings).unwrap();
    let want = whole_curve_choice(xs, settings);
    match (&got, want) {
        (None, None) => {}
        (Some(c), Some((cutoff, intercept, slope, grid, curve))) => {
            assert_eq!(c.cutoff_hz.to_bits(), cutoff.to_bits(), "{what}: cutoff {} vs {cutoff}", c.cutoff_hz);
            assert_eq!(c.noise_rms.to_bits(), intercept.to_bits(), "{what}: intercept");
            assert_eq!(c.slope_per_hz.to_bits(), slope.to_bits(), "{what}: slope");
            // The points evaluated are grid points with the whole curve's residuals; they hold
            // the fitted part and every point from the lowest up to the crossing.
            assert_eq!(c.cutoffs_hz.len(), c.residuals.len(), "{what}");
            assert!(c.cutoffs_hz.windows(2).all(|w| w[0] < w[1]), "{what}: ascending");
            let mut at = 0;
            for (f, r) in c.cutoffs_hz.iter().zip(&c.residuals) {
                at += grid[at..].iter().position(|g| g == f).unwrap_or_else(|| panic!("{what}: {f} Hz off the grid"));
                assert_eq!(r.to_bits(), curve[at].to_bits(), "{what}: residual at {f} Hz");
            }
            let crossing = grid.iter().position(|g| *g >= cutoff).unwrap();
            for g in grid
                .iter()
                .take(crossing + 1)
                .chain(grid.iter().filter(|g| **g >= settings.fit_from * settings.sample_rate_hz))
            {
                assert!(c.cutoffs_hz.contains(g), "{what}: {g} Hz not evaluated");
            }
        }
        (got, want) => panic!(
            "{what}: got {:?}, the whole curve's choice {:?}",
            got.as_ref().map(|c| c.cutoff_hz),
            want.map(|w| w.0)
        ),
    }
    got
}

#[test]
fn the_cutoff_chosen_from_part_of_the_curve_is_the_whole_curves_bit_for_bit() {
    let mut u = Uniform(2026);
    let mut found = 0;
    let mut evaluated_fewer = 0;
    let mut evaluated = std::collections::BTreeSet::new();
    for case in 0..48 {
        let sample_rate_hz = [30.0, 69.9, 100.0, 250.0][case % 4];
        let convention = if case % 3 == 0 { Convention::Plain } else { Convention::Winter };
        let n = 200 + (u.next() * 3000.0) as usize;
        // Every fourth case one cutoff for a marker's three coordinates together.
        let xs: Vec<Vec<f64>> =
            (0..if case % 4 == 1 { 3 } else { 1 }).map(|_| digitized(&mut u, n, sample_rate_hz)).collect();
        let refs: Vec<&[f64]> = xs.iter().map(|x| x.as_slice()).collect();
        let settings = ResidualAnalysis::new(sample_rate_hz, convention);
        if let Some(c) = assert_same_choice(&refs, &settings, &format!("case {case} at {sample_rate_hz} Hz")) {
            found += 1;
            let grid = (settings.fit_to / settings.step_hz * sample_rate_hz).floor() as usize;
            evaluated_fewer += usize::from(c.cutoffs_hz.len() < grid);
            evaluated.insert(c.cutoffs_hz.len());
        }
    }
    // The test must reach crossings in the first round, in later rounds and in none (the
    // whole curve evaluated), or it checks little.
    assert!(found >= 40, "{found} of 48 recordings found a cutoff");
    assert!(evaluated_fewer >= 24, "{evaluated_fewer} choices evaluated part of the curve");
    assert!(evaluated.len() >= 4, "points evaluated: {evaluated:?}");
}

/// Without noise, or without a crossing, there is no cutoff, as on the whole curve: a smooth
/// ramp, a constant, a pure sinusoid, white noise alone, too few samples.
#[test]
fn signals_without_a_crossing_have_no_cutoff_as_on_the_whole_curve() {
    let mut u = Uniform(7);
    let fs = 100.0;
    let settings = ResidualAnalysis::new(fs, Convention::Winter);
    let ramp: Vec<f64> = (0..2000).map(|i| 0.001 * i as f64).collect();
    let constant = vec![1.25; 2000];
    let sine: Vec<f64> = (0..2000).map(|i| (i as f64 / fs * 2.0).sin()).collect();
    let noise: Vec<f64> = (0..2000).map(|_| u.normal()).collect();
    let short = vec![0.5, 0.6, 0.4];
    for (what, x) in
        [("ramp", ramp), ("constant", constant), ("sinusoid", sine), ("white noise", noise), ("3 samples", short)]
    {
        assert_same_choice(&[x.as_slice()], &settings, what);
    }
}

/// Long enough for the evaluation's rounds to be shared over threads (samples × cutoffs ≥
/// 2²²): the same choice and the same points evaluated at a budget of 1, 2 and 3 threads.
#[test]
fn the_points_evaluated_do_not_depend_on_the_thread_budget() {
    let mut u = Uniform(99);
    let x = digitized(&mut u, 300_000, 100.0);
    let settings = ResidualAnalysis::new(100.0, Convention::Winter);
    let run = |threads: usize| {
        kinanim_core::threads::with_budget(threads, || auto_cutoff(&[x.as_slice()], &settings).unwrap()).unwrap()
    };
    let one = run(1);
    for threads in [2, 3] {
        let other = run(threads);
        assert_eq!(one.cutoff_hz.to_bits(), other.cutoff_hz.to_bits(), "{threads} threads");
        assert_eq!(one.cutoffs_hz, other.cutoffs_hz, "{threads} threads");
        let bits = |c: &CutoffChoice| c.residuals.iter().map(|r| r.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&one), bits(&other), "{threads} threads");
    }
}
