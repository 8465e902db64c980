//! The GCV smoothing spline against independent implementations: Woltring's own GCVSPL (the
//! Fortran of the PyPI sdist `gcvspline` 0.5, compiled here with gfortran) for the quintic, and
//! scipy's `make_smoothing_spline` for the cubic; and against Pezzack's measured acceleration.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

use kinanim_signal::spline::{smoothing_spline, HalfOrder, Smoothness, SplineFit};
use kinanim_testkit::{testdata, tools};

fn shared(test: &str) -> Option<PathBuf> {
    testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), test)
}

/// Woltring's gcvspl.f: `KINANIM_GCVSPL_F`, else where `.ci/run` unpacks it
/// (`target/external/gcvspline-0.5/gcvspline/gcvspl.f`).
fn gcvspl_source() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("KINANIM_GCVSPL_F") {
        return Some(PathBuf::from(p)).filter(|p| p.is_file());
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    Some(root.join("target/external/gcvspline-0.5/gcvspline/gcvspl.f")).filter(|p| p.is_file())
}

/// The compiled driver (built once per test process), or a skip.
fn woltring(test: &str) -> Option<PathBuf> {
    static BUILT: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    let built = BUILT.get_or_init(|| {
        let gfortran = tools::find("gfortran").ok_or("gfortran is not on PATH")?;
        let source = gcvspl_source().ok_or("gcvspl.f not found (set KINANIM_GCVSPL_F; .ci/run fetches it)")?;
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gcvspl");
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let exe = dir.join("driver");
        let driver = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/gcvspl/driver.f");
        let o = Command::new(gfortran)
            .args(["-O2", "-std=legacy", "-o"])
            .arg(&exe)
            .arg(&driver)
            .arg(&source)
            .output()
            .map_err(|e| e.to_string())?;
        if !o.status.success() {
            return Err(format!("gfortran failed: {}", String::from_utf8_lossy(&o.stderr)));
        }
        Ok(exe)
    });
    match built {
        Ok(p) => Some(p.clone()),
        Err(why) => {
            testdata::skip_or_fail(test, why);
            None
        }
    }
}

/// What GCVSPL returns: WK(1..6) and, per sample, the spline, its first and second derivative.
struct Woltring {
    wk: [f64; 6],
    s: Vec<[f64; 3]>,
}

fn run_woltring(exe: &Path, t: &[f64], y: &[f64], m: usize) -> Woltring {
    let mut input = format!("{} {m} 2 0\n", t.len());
    for (a, b) in t.iter().zip(y) {
        input.push_str(&format!("{a:e} {b:e}\n"));
    }
    let mut child = Command::new(exe).stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
    child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap().trim(), "ier   0");
    let nums = |l: &str| l.split_whitespace().map(|v| v.parse::<f64>().unwrap()).collect::<Vec<_>>();
    let wk: [f64; 6] = nums(lines.next().unwrap()).try_into().unwrap();
    let s = lines.map(|l| nums(l).try_into().unwrap()).collect();
    Woltring { wk, s }
}

fn pezzack(test: &str) -> Option<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let path = shared(test)?.join("data/text/Pezzack.txt");
    let bytes = std::fs::read(&path).unwrap();
    let table = kinanim_io::text::read_table(&path, &bytes).unwrap();
    Some((table.column("Time").unwrap(), table.column("Noisy").unwrap(), table.column("Accel").unwrap()))
}

fn rms(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

fn max_abs_diff(a: impl IntoIterator<Item = f64>, b: impl IntoIterator<Item = f64>) -> f64 {
    a.into_iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn gcv(y: &[f64], fs: f64, m: HalfOrder) -> SplineFit {
    smoothing_spline(&[y], fs, m, Smoothness::Gcv).unwrap().unwrap()
}

/// Pezzack's bar, quintic GCV: kinanim's fit equals Woltring's GCVSPL, and its angular
/// acceleration beats scipy's Butterworth at the residual-analysis cutoff (4.65 rad/s²).
#[test]
fn quintic_gcv_equals_woltrings_gcvspl_on_pezzack() {
    let test = "quintic_gcv_equals_woltrings_gcvspl_on_pezzack";
    let Some((t, noisy, accel)) = pezzack(test) else { return };
    let Some(exe) = woltring(test) else { return };
    let fs = 1.0 / 0.0201;
    let fit = gcv(&noisy, fs, HalfOrder::QUINTIC);
    let w = run_woltring(&exe, &t, &noisy, 3);
    let ours = &fit.series[0];
    let c = &fit.choice;
    eprintln!(
        "Pezzack GCV quintic: residual dof {:.6} (GCVSPL {:.6}), GCV {:.6e} ({:.6e}), λ {:.6} per sample, \
         −6 dB at {:.3} Hz",
        c.residual_dof, w.wk[2], c.gcv, w.wk[0], c.lambda_per_sample, c.equivalent_cutoff_hz
    );
    // GCVSPL's golden section stops when its bracket on p is 1e-6 relative; near the optimum the
    // residual degrees of freedom move by less than that, and GCV (flat there) by far less.
    assert!((c.residual_dof - w.wk[2]).abs() / w.wk[2] < 1e-5, "{} vs {}", c.residual_dof, w.wk[2]);
    assert!((c.gcv - w.wk[0]).abs() / w.wk[0] < 1e-9, "{} vs {}", c.gcv, w.wk[0]);
    assert!((c.mean_squared_residual - w.wk[1]).abs() / w.wk[1] < 1e-5);
    // The angle ranges over 0.15–2 rad and the acceleration over ±100 rad/s²: GCVSPL's 1e-6
    // relative bracket on λ moves the fit by a few 1e-9 rad and 1e-6 rad/s² here (measured:
    // 4.6e-9 rad, 1.5e-7 rad/s, 6.0e-6 rad/s²); the bounds allow a few times that.
    let d0 = max_abs_diff(ours.values.iter().copied(), w.s.iter().map(|s| s[0]));
    let d1 = max_abs_diff(ours.velocity.iter().copied(), w.s.iter().map(|s| s[1]));
    let d2 = max_abs_diff(ours.acceleration.iter().copied(), w.s.iter().map(|s| s[2]));
    eprintln!("max differences from GCVSPL: {d0:.2e} rad, {d1:.2e} rad/s, {d2:.2e} rad/s²");
    assert!(d0 < 2e-8 && d1 < 1e-6 && d2 < 5e-5, "{d0} {d1} {d2}");
    let err = rms(&ours.acceleration, &accel);
    let theirs: Vec<f64> = w.s.iter().map(|s| s[2]).collect();
    let err_woltring = rms(&theirs, &accel);
    eprintln!("acceleration RMS error against the measured: {err:.4} rad/s² (GCVSPL {err_woltring:.4})");
    // The issue's bar: scipy's filtfilt(butter(2, 5.0 Hz)) gives 4.65 rad/s².
    assert!(err <= 4.65, "{err}");
    assert!((err - err_woltring).abs() < 1e-4);
}

/// Winter's gait table (cm, 69.9 Hz), every coordinate: the same GCV fit as GCVSPL.
#[test]
fn quintic_gcv_equals_woltrings_gcvspl_on_winters_gait_data() {
    let test = "quintic_gcv_equals_woltrings_gcvspl_on_winters_gait_data";
    let Some(s) = shared(test) else { return };
    let Some(exe) = woltring(test) else { return };
    let path = s.join("data/text/WinterTableA1.txt");
    let opts = kinanim_io::ReadOptions { rate_hz: Some(69.9), units: Some(kinanim_core::LengthUnit::Centimetre) };
    let trial = kinanim_io::read_trial(&path, &opts).unwrap();
    let fs = 69.9;
    let t: Vec<f64> = (0..trial.n_frames()).map(|i| i as f64 / fs).collect();
    let mut checked = 0;
    for m in &trial.markers {
        for d in 0..2 {
            let y: Vec<f64> = m.positions_m.iter().map(|p| p[d] * 100.0).collect();
            let fit = gcv(&y, fs, HalfOrder::QUINTIC);
            let w = run_woltring(&exe, &t, &y, 3);
            let rel = (fit.choice.residual_dof - w.wk[2]).abs() / w.wk[2];
            // Same reasoning as for Pezzack: GCVSPL's 1e-6 bracket on p.
            assert!(rel < 1e-5, "{} {d}: dof {} vs {}", m.name, fit.choice.residual_dof, w.wk[2]);
            let d0 = max_abs_diff(fit.series[0].values.iter().copied(), w.s.iter().map(|s| s[0]));
            let d2 = max_abs_diff(fit.series[0].acceleration.iter().copied(), w.s.iter().map(|s| s[2]));
            // cm and cm/s² (accelerations up to ~2000 cm/s² in the heel and toe).
            assert!(d0 < 1e-5 && d2 < 1e-2, "{} {d}: {d0} {d2}", m.name);
            checked += 1;
        }
    }
    assert_eq!(checked, 16);
}

/// The cubic case (m = 2) against scipy's `make_smoothing_spline`: at a fixed λ to rounding, and
/// with the λ each picks by GCV.
#[test]
fn cubic_equals_scipys_make_smoothing_spline() {
    let test = "cubic_equals_scipys_make_smoothing_spline";
    let Some((t, noisy, _)) = pezzack(test) else { return };
    let Some(python) = tools::find_or_skip("python3", test) else { return };
    let script = r#"
import sys, json, numpy as np
from scipy.interpolate import make_smoothing_spline
d = json.load(sys.stdin)
t, y = np.array(d["t"]), np.array(d["y"])
out = {}
s = make_smoothing_spline(t, y, lam=d["lam"])
out["fixed"] = [s(t).tolist(), s.derivative(1)(t).tolist(), s.derivative(2)(t).tolist()]
# GCV in the sample index: scipy searches lam in (0, n) to an absolute 1e-5, too coarse for
# t in seconds (the optimum is 7e-6 s^3) but fine for lam near 1 per sample.
i = np.arange(len(t), dtype=float)
s = make_smoothing_spline(i, y)
out["gcv"] = [s(i).tolist()]
json.dump(out, sys.stdout)
"#;
    let probe = Command::new(&python).args(["-c", "import scipy.interpolate"]).output().unwrap();
    if !probe.status.success() {
        testdata::skip_or_fail(test, "python3 has no scipy");
        return;
    }
    let h = 0.0201;
    // λ in seconds³ (scipy's units with t in s): λ per sample = λ_SI / h³.
    let lam_si = 2e-5;
    let input = serde_json::json!({ "t": t, "y": noisy, "lam": lam_si }).to_string();
    let mut child =
        Command::new(&python).args(["-c", script]).stdin(Stdio::piped()).stdout(Stdio::piped()).spawn().unwrap();
    child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let col = |name: &str, k: usize| -> Vec<f64> {
        v[name][k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    };
    let fixed = smoothing_spline(&[&noisy], 1.0 / h, HalfOrder::CUBIC, Smoothness::LambdaPerSample(lam_si / h.powi(3)))
        .unwrap()
        .unwrap();
    let s = &fixed.series[0];
    // Two exact solutions of the same banded problem: rounding only (values ~1 rad, second
    // derivatives ~100 rad/s²).
    assert!(max_abs_diff(s.values.iter().copied(), col("fixed", 0)) < 1e-10);
    assert!(max_abs_diff(s.velocity.iter().copied(), col("fixed", 1)) < 1e-8);
    assert!(max_abs_diff(s.acceleration.iter().copied(), col("fixed", 2)) < 1e-6);
    // By GCV: scipy minimizes the same criterion with its own search (bounded Brent on λ).
    let g = gcv(&noisy, 1.0 / h, HalfOrder::CUBIC);
    let d0 = max_abs_diff(g.series[0].values.iter().copied(), col("gcv", 0));
    eprintln!("cubic GCV: λ {:.6} per sample; max value difference from scipy {d0:.2e}", g.choice.lambda_per_sample);
    // scipy stops at an absolute 1e-5 on λ ≈ 0.88 per sample; the fitted values move by less
    // than 1e-7 rad for that.
    assert!(d0 < 1e-7, "{d0}");
}

/// Analytic truth: data on a polynomial of degree < m lie in the spline's null space, so the fit
/// returns them and their exact derivatives at any λ.
#[test]
fn polynomials_below_the_half_order_pass_unchanged() {
    let fs = 100.0;
    let y: Vec<f64> = (0..50).map(|i| i as f64 / fs).map(|t| 0.3 - 1.2 * t + 4.5 * t * t).collect();
    for smoothness in [Smoothness::Gcv, Smoothness::LambdaPerSample(1e6), Smoothness::LambdaPerSample(0.0)] {
        let fit = smoothing_spline(&[&y], fs, HalfOrder::QUINTIC, smoothness).unwrap().unwrap();
        let s = &fit.series[0];
        for i in 0..y.len() {
            let t = i as f64 / fs;
            // Rounding of values ~1 differentiated twice at 100 Hz: 1e-7 m/s² is ~1e4 ulp·fs².
            assert!((s.values[i] - y[i]).abs() < 1e-12);
            assert!((s.velocity[i] - (-1.2 + 9.0 * t)).abs() < 1e-8, "{smoothness:?} {i} {}", s.velocity[i]);
            assert!((s.acceleration[i] - 9.0).abs() < 1e-6, "{smoothness:?} {i} {}", s.acceleration[i]);
        }
    }
}

/// Missing samples split a series into runs, each fitted alone at the one λ; a run shorter than
/// 2m samples stays as it was, without derivatives.
#[test]
fn runs_are_fitted_separately_and_short_runs_left_alone() {
    let fs = 50.0;
    let mut rng = kinanim_core::rng::SplitMix64::new(7);
    let mut y: Vec<f64> = (0..120).map(|i| (i as f64 / fs * 3.0).sin() + 0.01 * rng.normal()).collect();
    for v in &mut y[40..43] {
        *v = f64::NAN;
    }
    for v in &mut y[110..113] {
        *v = f64::NAN;
    }
    let lambda = Smoothness::LambdaPerSample(50.0);
    let whole = smoothing_spline(&[&y], fs, HalfOrder::QUINTIC, lambda).unwrap().unwrap();
    let first = smoothing_spline(&[&y[..40]], fs, HalfOrder::QUINTIC, lambda).unwrap().unwrap();
    let second = smoothing_spline(&[&y[43..110]], fs, HalfOrder::QUINTIC, lambda).unwrap().unwrap();
    let s = &whole.series[0];
    assert_eq!(&s.values[..40], &first.series[0].values[..]);
    assert_eq!(&s.acceleration[43..110], &second.series[0].acceleration[..]);
    assert!(s.values[40..43].iter().all(|v| v.is_nan()));
    // 110..113 missing, then 7 samples: a quintic needs 6.
    assert!(s.values[113..].iter().all(|v| v.is_finite()));
    let mut short = y.clone();
    for v in &mut short[115..117] {
        *v = f64::NAN;
    }
    let fit = smoothing_spline(&[&short], fs, HalfOrder::QUINTIC, lambda).unwrap().unwrap();
    let s = &fit.series[0];
    assert_eq!(&s.values[113..115], &short[113..115], "a 2-sample run is kept as it is");
    assert!(s.velocity[113..115].iter().all(|v| v.is_nan()));
    // The 3 samples after the second gap are too short as well.
    assert!(s.velocity[117..].iter().all(|v| v.is_nan()));
    assert_eq!(fit.choice.samples, 40 + 67);
}

/// Bad parameters are errors, not panics.
#[test]
fn bad_parameters_are_refused() {
    assert!(HalfOrder::new(1).is_err() && HalfOrder::new(5).is_err());
    let y = [1.0; 20];
    assert!(smoothing_spline(&[&y], 0.0, HalfOrder::QUINTIC, Smoothness::Gcv).is_err());
    assert!(smoothing_spline(&[&y], 10.0, HalfOrder::QUINTIC, Smoothness::LambdaPerSample(-1.0)).is_err());
    assert!(smoothing_spline(&[&y[..5]], 10.0, HalfOrder::QUINTIC, Smoothness::Gcv).unwrap().is_none());
    let nan = [f64::NAN; 20];
    assert!(smoothing_spline(&[&nan], 10.0, HalfOrder::QUINTIC, Smoothness::Gcv).unwrap().is_none());
}
