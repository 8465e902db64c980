//! `auto_cutoff` evaluates the residual curve only where it decides something (the fitted part,
//! then upwards from the lowest cutoff to the crossing). Its choice must be the one made on the
//! whole curve, bit for bit: checked here against Winter's selection written out from its
//! definition over `residual_curve`'s whole grid, on recordings modelled as a digitizer makes
//! them (movement, noise, the digitizer's resolution, hidden markers), and on signals without a
//! crossing.

use kinanim_signal::{auto_cutoff, residual_curve_multi, Convention, CutoffChoice, ResidualAnalysis, SignalError};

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
type WholeCurveChoice = (f64, f64, f64, Vec<f64>, Vec<f64>);

fn whole_curve_choice(xs: &[&[f64]], settings: &ResidualAnalysis) -> Result<Option<WholeCurveChoice>, SignalError> {
    let fs = settings.sample_rate_hz;
    let grid = self::grid(settings);
    if grid.len() < 4 || xs.iter().flat_map(|x| x.iter()).filter(|v| v.is_finite()).count() < 8 {
        return Ok(None);
    }
    let curve = residual_curve_multi(xs, fs, settings.convention, &grid)?;
    let fitted: Vec<(f64, f64)> = grid
        .iter()
        .zip(&curve)
        .filter(|(f, r)| **f >= settings.fit_from * fs && r.is_finite())
        .map(|(f, r)| (*f, *r))
        .collect();
    if fitted.len() < 2 {
        return Ok(None);
    }
    let n = fitted.len() as f64;
    let mean_f = fitted.iter().map(|p| p.0).sum::<f64>() / n;
    let mean_r = fitted.iter().map(|p| p.1).sum::<f64>() / n;
    let s_fr: f64 = fitted.iter().map(|p| (p.0 - mean_f) * (p.1 - mean_r)).sum();
    let s_ff: f64 = fitted.iter().map(|p| (p.0 - mean_f) * (p.0 - mean_f)).sum();
    let slope = s_fr / s_ff;
    let intercept = mean_r - slope * mean_f;
    let Some(k) = curve.iter().position(|r| *r <= intercept) else { return Ok(None) };
    let cutoff = if k == 0 {
        grid[0]
    } else {
        grid[k - 1] + (curve[k - 1] - intercept) / (curve[k - 1] - curve[k]) * (grid[k] - grid[k - 1])
    };
    Ok(Some((cutoff, intercept, slope, grid, curve)))
}

/// The grid of cutoffs the settings ask for: one step up to `fit_to`·fs.
fn grid(settings: &ResidualAnalysis) -> Vec<f64> {
    let steps = (settings.fit_to * settings.sample_rate_hz / settings.step_hz).floor() as usize;
    (1..=steps).map(|k| k as f64 * settings.step_hz).collect()
}

fn assert_same_choice(xs: &[&[f64]], settings: &ResidualAnalysis, what: &str) -> Option<CutoffChoice> {
    let (got, want) = match (auto_cutoff(xs, settings), whole_curve_choice(xs, settings)) {
        (Ok(got), Ok(want)) => (got, want),
        (Err(e), Err(f)) => {
            assert_eq!(e, f, "{what}: another error than the whole curve's");
            return None;
        }
        (got, want) => panic!(
            "{what}: {:?} against the whole curve's {:?}",
            got.map(|c| c.map(|c| c.cutoff_hz)),
            want.map(|w| w.map(|w| w.0))
        ),
    };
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
            evaluated_fewer += usize::from(c.cutoffs_hz.len() < grid(&settings).len());
            evaluated.insert(c.cutoffs_hz.len());
        }
    }
    // The test must reach crossings in the first round, in later rounds and in none (the
    // whole curve evaluated), or it checks little.
    assert!(found >= 40, "{found} of 48 recordings found a cutoff");
    assert!(evaluated_fewer >= 24, "{evaluated_fewer} choices evaluated part of the curve");
    assert!(evaluated.len() >= 4, "points evaluated: {evaluated:?}");
}

/// Signals without noise choose as the whole curve does: a smooth ramp, a constant and too few
/// samples have no cutoff; a pure sinusoid whatever the whole curve gives (white noise crosses
/// at once: below).
#[test]
fn signals_without_noise_choose_as_the_whole_curve() {
    let fs = 100.0;
    let settings = ResidualAnalysis::new(fs, Convention::Winter);
    let ramp: Vec<f64> = (0..2000).map(|i| 0.001 * i as f64).collect();
    let constant = vec![1.25; 2000];
    let short = vec![0.5, 0.6, 0.4];
    for (what, x) in [("ramp", ramp), ("constant", constant), ("3 samples", short)] {
        assert!(assert_same_choice(&[x.as_slice()], &settings, what).is_none(), "{what}");
    }
    let sine: Vec<f64> = (0..2000).map(|i| (i as f64 / fs * 2.0).sin()).collect();
    assert_same_choice(&[sine.as_slice()], &settings, "sinusoid");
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

/// Settings other than the defaults: the fitted part from 0 Hz, a crossing at the first grid
/// point, a fitted part the grid never reaches, a fitted part above its end, a grid reaching
/// the Nyquist frequency (an error wherever the crossing falls, as for the whole curve), a grid
/// of a few points.
#[test]
fn other_settings_choose_as_the_whole_curve_does() {
    let mut u = Uniform(31);
    let x = digitized(&mut u, 1500, 100.0);
    let base = ResidualAnalysis::new(100.0, Convention::Winter);
    let cases = [
        ("fitted from 0 Hz", ResidualAnalysis { fit_from: 0.0, ..base }),
        ("fitted part beyond the grid", ResidualAnalysis { fit_from: 0.6, fit_to: 0.45, ..base }),
        ("fitted part above its end", ResidualAnalysis { fit_from: 0.4, fit_to: 0.3, ..base }),
        ("grid up to Nyquist", ResidualAnalysis { fit_to: 0.55, ..base }),
        ("grid beyond Nyquist, nothing fitted", ResidualAnalysis { fit_from: 0.6, fit_to: 0.55, ..base }),
        ("four points", ResidualAnalysis { step_hz: 10.0, ..base }),
        ("three points", ResidualAnalysis { step_hz: 12.0, ..base }),
        ("a coarse grid", ResidualAnalysis { step_hz: 2.5, fit_from: 0.2, ..base }),
    ];
    for (what, settings) in cases {
        assert_same_choice(&[x.as_slice()], &settings, what);
    }
    // A crossing at the first point: white noise, whose curve bends down (σ·√(1 − f/f_N)), so
    // the line through its high part meets 0 Hz above every residual.
    let noise: Vec<f64> = (0..1500).map(|_| u.normal()).collect();
    let c = assert_same_choice(&[noise.as_slice()], &base, "white noise").unwrap();
    assert_eq!(c.cutoff_hz, base.step_hz, "white noise crosses at the first grid point");
    // Grids no analysis can walk are errors, not an allocation of the whole memory.
    for step_hz in [0.0, -1.0, f64::NAN, 1e-9] {
        let e = auto_cutoff(&[x.as_slice()], &ResidualAnalysis { step_hz, ..base }).unwrap_err();
        assert!(matches!(e, SignalError::Grid { .. }), "step {step_hz}: {e}");
    }
}
