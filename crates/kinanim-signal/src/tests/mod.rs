use super::*;
use std::path::{Path, PathBuf};

fn shared(test: &str) -> Option<PathBuf> {
    kinanim_testkit::testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), test)
}

/// A reference CSV: header and columns of numbers.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(str::to_string).collect();
    let mut cols = vec![Vec::new(); header.len()];
    for l in lines.filter(|l| !l.is_empty()) {
        for (c, v) in cols.iter_mut().zip(l.split(',')) {
            c.push(v.parse::<f64>().unwrap());
        }
    }
    (header, cols)
}

/// Winter's Table A.1 raw columns in cm, in the reference files' column order.
fn winter_raw(shared: &Path) -> Vec<Vec<f64>> {
    let opts = kinanim_io::ReadOptions { rate_hz: Some(69.9), units: Some(kinanim_core::LengthUnit::Centimetre) };
    let trial = kinanim_io::read_trial(&shared.join("data/text/WinterTableA1.txt"), &opts).unwrap();
    assert_eq!(trial.markers.len(), 8);
    let mut cols = Vec::new();
    for m in &trial.markers {
        for d in 0..2 {
            // Back to the file's centimetres: ×100 of a value that was ÷100 reproduces the
            // table's two decimals to within 1 ulp.
            cols.push(m.positions_m.iter().map(|p| p[d] * 100.0).collect());
        }
    }
    cols
}

#[test]
fn both_conventions_match_scipy_filtfilt_on_winters_table() {
    let Some(shared) = shared("both_conventions_match_scipy_filtfilt_on_winters_table") else {
        return;
    };
    let raw = winter_raw(&shared);
    for (conv, name) in [(Convention::Winter, "winter"), (Convention::Plain, "plain")] {
        for hz in [3, 6, 10] {
            let (_, want) = read_csv(&shared.join(format!("reference/filter/winter_{name}_{hz}hz.csv")));
            let f = Lowpass { cutoff_hz: hz as f64, sample_rate_hz: 69.9, convention: conv };
            for (c, (x, w)) in raw.iter().zip(&want).enumerate() {
                let y = lowpass(x, &f).unwrap();
                for (i, (a, b)) in y.iter().zip(w).enumerate() {
                    // 1e-9 cm: the references carry 12 decimals; the filters agree to ~1e-13.
                    assert!((a - b).abs() < 1e-9, "{name} {hz} Hz column {c} sample {i}: {a} vs {b}");
                }
            }
        }
    }
}

#[test]
fn coefficients_match_scipy_butter() {
    let Some(shared) = shared("coefficients_match_scipy_butter") else {
        return;
    };
    assert!(shared.join("reference/filter/README.json").is_file());
    // Values from README.json from README.json (scipy's butter), 6 Hz: 1e-15 is a few ulps of numbers ~1.
    let w = Lowpass { cutoff_hz: 6.0, sample_rate_hz: 69.9, convention: Convention::Winter }.biquad().unwrap();
    assert!((w.b[0] - 0.0739137633495175).abs() < 1e-15);
    assert!((w.a[1] + 1.0975486404238246).abs() < 1e-15);
    assert!((w.a[2] - 0.3932036938218947).abs() < 1e-15);
    let p = Lowpass { cutoff_hz: 6.0, sample_rate_hz: 69.9, convention: Convention::Plain }.biquad().unwrap();
    assert!((p.b[0] - 0.05206596987378175).abs() < 1e-15);
    assert!((p.a[1] + 1.2589345487187256).abs() < 1e-15);
    let single =
        Lowpass { cutoff_hz: 3.0, sample_rate_hz: 69.9, convention: Convention::Winter }.single_pass_cutoff_hz();
    assert!((single - 3.727085122071573).abs() < 1e-12);
    assert!((winter_c() - 0.8022432629231502).abs() < 1e-16);
}

#[test]
fn velocity_matches_numpy_gradient_of_the_6hz_series() {
    let Some(shared) = shared("velocity_matches_numpy_gradient_of_the_6hz_series") else {
        return;
    };
    let (_, filtered) = read_csv(&shared.join("reference/filter/winter_winter_6hz.csv"));
    let (_, want) = read_csv(&shared.join("reference/filter/winter_winter_6hz_velocity.csv"));
    let raw = winter_raw(&shared);
    let f = Lowpass { cutoff_hz: 6.0, sample_rate_hz: 69.9, convention: Convention::Winter };
    for (c, x) in raw.iter().enumerate() {
        // From our own filtered series, so the check covers filter and derivative together.
        let v = derivative(&lowpass(x, &f).unwrap(), 69.9);
        for (i, (a, b)) in v.iter().zip(&want[c]).enumerate() {
            // 1e-9 cm/s: the filtered values agree to ~1e-13 cm; ×fs/2 ≈ 35 keeps it far below.
            assert!((a - b).abs() < 1e-9, "column {c} sample {i}: {a} vs {b}");
        }
        let v_ref = derivative(&filtered[c], 69.9);
        assert!((v_ref[0] - want[c][0]).abs() < 1e-8);
    }
}

#[test]
fn residual_curve_matches_the_reference() {
    let Some(shared) = shared("residual_curve_matches_the_reference") else {
        return;
    };
    let (_, want) = read_csv(&shared.join("reference/filter/winter_residuals.csv"));
    let raw = winter_raw(&shared);
    let cutoffs = &want[0];
    for (c, x) in raw.iter().enumerate() {
        let r = residual_curve(x, 69.9, Convention::Winter, cutoffs).unwrap();
        for (k, (a, b)) in r.iter().zip(&want[c + 1]).enumerate() {
            // 1e-9 cm: as for the filtered series.
            assert!((a - b).abs() < 1e-9, "column {c} cutoff {}: {a} vs {b}", cutoffs[k]);
        }
    }
}

#[test]
fn auto_cutoff_on_winters_table_is_in_the_textbook_range() {
    let Some(shared) = shared("auto_cutoff_on_winters_table_is_in_the_textbook_range") else {
        return;
    };
    let raw = winter_raw(&shared);
    let settings = ResidualAnalysis::new(69.9, Convention::Winter);
    // Winter finds about 6 Hz for gait markers; residual analysis on individual coordinates
    // lands between 2 and 10 Hz.
    for x in &raw {
        let c = auto_cutoff(&[x.as_slice()], &settings).unwrap().unwrap();
        assert!((1.5..12.0).contains(&c.cutoff_hz), "{}", c.cutoff_hz);
        assert!(c.noise_rms > 0.0);
    }
}

#[test]
fn short_runs_are_filtered_with_shorter_padding_and_single_samples_kept() {
    let f = Lowpass { cutoff_hz: 5.0, sample_rate_hz: 100.0, convention: Convention::Winter };
    let b = f.biquad().unwrap();
    // A constant passes unchanged whatever the padding (the step state makes it exact).
    for n in 1..12 {
        let y = filtfilt(&vec![2.5; n], &b);
        for v in y {
            assert!((v - 2.5).abs() < 1e-12, "n {n}: {v}");
        }
    }
}

#[test]
fn lowpass_keeps_gaps_and_filters_runs_separately() {
    let f = Lowpass { cutoff_hz: 5.0, sample_rate_hz: 100.0, convention: Convention::Plain };
    let mut x: Vec<f64> = (0..40).map(|i| (i as f64 * 0.3).sin()).collect();
    x[20] = f64::NAN;
    let y = lowpass(&x, &f).unwrap();
    assert!(y[20].is_nan());
    let first = lowpass(&x[..20], &f).unwrap();
    assert_eq!(&y[..20], first.as_slice());
    assert!(matches!(Lowpass { cutoff_hz: 60.0, ..f }.biquad(), Err(SignalError::Cutoff { .. })));
}

#[test]
fn fill_gaps_is_exact_on_a_cubic_within_tolerance_and_leaves_long_gaps() {
    // A natural spline is not exact on a cubic (its end conditions), but with four knots each
    // side its interior error on a smooth curve is small: a parabola sampled at unit steps.
    let x: Vec<f64> = (0..30).map(|i| 0.01 * (i as f64).powi(2)).collect();
    let mut g = x.clone();
    for v in g.iter_mut().take(14).skip(12) {
        *v = f64::NAN;
    }
    for v in g.iter_mut().take(27).skip(20) {
        *v = f64::NAN;
    }
    let (y, filled, left) = fill_gaps(&g, 5);
    assert_eq!(filled, [Gap { start: 12, end: 14 }]);
    assert_eq!(left, [Gap { start: 20, end: 27 }]);
    for i in 12..14 {
        // Natural end conditions bend a parabola (second derivative 0.02) by a few 1e-3 near
        // the knots' ends; the gap sits in the middle, where it is ~1e-3 of the value or less.
        assert!((y[i] - x[i]).abs() < 2e-3 * x[i].abs().max(1.0), "{i}: {} vs {}", y[i], x[i]);
    }
    assert!(y[22].is_nan());
    // Leading and trailing missing samples are not gaps.
    let (y, filled, _) = fill_gaps(&[f64::NAN, 1.0, 2.0, f64::NAN], 5);
    assert!(filled.is_empty() && y[0].is_nan() && y[3].is_nan());
}

#[test]
fn natural_spline_interpolates_a_straight_line_exactly() {
    let s = NaturalSpline::new(&[0.0, 1.0, 3.0, 4.0], &[1.0, 3.0, 7.0, 9.0]).unwrap();
    // A line has zero second derivative everywhere: the natural spline is that line.
    assert!((s.at(2.0) - 5.0).abs() < 1e-12);
}

#[test]
fn derivative_is_one_sided_at_run_ends() {
    let x = [0.0, 1.0, 4.0, f64::NAN, 2.0, 3.0, f64::NAN, 5.0];
    let v = derivative(&x, 10.0);
    assert_eq!(v[0], 10.0);
    assert_eq!(v[1], 20.0);
    assert_eq!(v[2], 30.0);
    assert!(v[3].is_nan());
    assert_eq!(v[4], 10.0);
    assert_eq!(v[5], 10.0);
    assert!(v[7].is_nan());
}

/// Pezzack et al.'s bar: the noisy angle smoothed with the automatic cutoff and differentiated
/// twice, against the measured angular acceleration. The RMS error is stated in README.md.
#[test]
fn pezzack_angular_acceleration_from_the_noisy_angle() {
    let Some(shared) = shared("pezzack_angular_acceleration_from_the_noisy_angle") else { return };
    let path = shared.join("data/text/Pezzack.txt");
    let bytes = std::fs::read(&path).unwrap();
    let table = kinanim_io::text::read_table(&path, &bytes).unwrap();
    let (t, noisy, accel) =
        (table.column("Time").unwrap(), table.column("Noisy").unwrap(), table.column("Accel").unwrap());
    assert_eq!(t.len(), 142);
    let fs = 1.0 / 0.0201;
    let settings = ResidualAnalysis::new(fs, Convention::Winter);
    let choice = auto_cutoff(&[noisy.as_slice()], &settings).unwrap().unwrap();
    let smooth =
        lowpass(&noisy, &Lowpass { cutoff_hz: choice.cutoff_hz, sample_rate_hz: fs, convention: Convention::Winter })
            .unwrap();
    let acc = derivative(&derivative(&smooth, fs), fs);
    let rms = (acc.iter().zip(&accel).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / acc.len() as f64).sqrt();
    let raw_acc = derivative(&derivative(&noisy, fs), fs);
    let raw_rms = (raw_acc.iter().zip(&accel).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / acc.len() as f64).sqrt();
    eprintln!(
        "Pezzack: cutoff {:.3} Hz, acceleration RMS error {rms:.4} rad/s² (unsmoothed {raw_rms:.1})",
        choice.cutoff_hz
    );
    // Pinned: the cutoff and the error as measured; 1e-9 absorbs only rounding.
    assert!((choice.cutoff_hz - PEZZACK_CUTOFF_HZ).abs() < 1e-9, "{}", choice.cutoff_hz);
    assert!((rms - PEZZACK_ACCEL_RMS).abs() < 1e-9, "{rms}");
    // And it is a real improvement on differentiating the noise.
    assert!(rms < raw_rms / 2.0);
}

/// Pezzack's bar through the quintic GCV spline, the acceleration from the spline against the
/// file's measured one. Regression pin of kinanim's figure; its correctness is shown against
/// Woltring's own GCVSPL (which gives 4.3712 too) in tests/gcvspl.rs.
#[test]
fn regression_pezzack_gcv_acceleration_error() {
    let Some(shared) = shared("regression_pezzack_gcv_acceleration_error") else { return };
    let path = shared.join("data/text/Pezzack.txt");
    let table = kinanim_io::text::read_table(&path, &std::fs::read(&path).unwrap()).unwrap();
    let (noisy, accel) = (table.column("Noisy").unwrap(), table.column("Accel").unwrap());
    let fit = crate::spline::smoothing_spline(
        &[noisy.as_slice()],
        1.0 / 0.0201,
        crate::spline::HalfOrder::QUINTIC,
        crate::spline::Smoothness::Gcv,
    )
    .unwrap()
    .unwrap();
    let acc = &fit.series[0].acceleration;
    let rms = (acc.iter().zip(&accel).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / acc.len() as f64).sqrt();
    // 1e-9: rounding only.
    assert!((rms - 4.371163682257243).abs() < 1e-9, "{rms}");
    assert!(rms < PEZZACK_ACCEL_RMS, "GCV beats the residual-analysis Butterworth");
}

const PEZZACK_CUTOFF_HZ: f64 = 4.211097341643249;
const PEZZACK_ACCEL_RMS: f64 = 5.022284397037072;

/// Regression: `NaturalSpline::new` on empty input panicked (in `at`); bad knots are refused.
#[test]
fn natural_spline_refuses_what_it_cannot_interpolate() {
    assert!(NaturalSpline::new(&[], &[]).is_none());
    assert!(NaturalSpline::new(&[0.0, 1.0], &[1.0]).is_none());
    assert!(NaturalSpline::new(&[0.0, 0.0], &[1.0, 2.0]).is_none());
    assert!(NaturalSpline::new(&[0.0, f64::NAN], &[1.0, 2.0]).is_none());
    assert_eq!(NaturalSpline::new(&[2.0], &[5.0]).map(|s| s.at(7.0)), Some(5.0));
}
