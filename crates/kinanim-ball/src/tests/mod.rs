use super::release::*;
use super::*;

/// Samples of a noiseless projectile at `fs`, released at index `r` from `state`; before
/// release the "ball" sits still at the release point (in hand).
fn projectile_series(state: ReleaseState, r: usize, n: usize, fs: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|i| if i <= r { state.position_m } else { state.position_after((i - r) as f64 / fs, G_M_PER_S2) })
        .collect()
}

fn close(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    (a[0] - b[0]).abs() < tol && (a[1] - b[1]).abs() < tol
}

#[test]
fn fit_and_paper_recover_a_noiseless_projectile_exactly() {
    let truth = ReleaseState::from_polar([0.4, 0.8], 7.0, 38f64.to_radians());
    let fs = 30.0;
    let ball = projectile_series(truth, 10, 40, fs);
    let fit = fit_estimate(&ball, 10, 10, fs, Gravity::Fixed(G_M_PER_S2)).unwrap();
    // Exact model, exact data: only rounding (positions ~1 m, velocities ~7 m/s).
    assert!(close(fit.state.position_m, truth.position_m, 1e-12), "{fit:?}");
    assert!(close(fit.state.velocity_m_per_s, truth.velocity_m_per_s, 1e-9), "{fit:?}");
    let free = fit_estimate(&ball, 10, 10, fs, Gravity::Free).unwrap();
    assert!((free.g_m_per_s2 - G_M_PER_S2).abs() < 1e-9);
    let paper = paper_estimate(&ball, 10, fs, G_M_PER_S2).unwrap();
    // The corrected paper formula is exact at a release on a frame.
    assert!(close(paper.velocity_m_per_s, truth.velocity_m_per_s, 1e-9), "{paper:?}");
    assert_eq!(paper.position_m, truth.position_m);
}

#[test]
fn finger_estimate_is_exact_on_a_parabola_and_within_the_filters_bias_when_filtered() {
    // A finger moving on the projectile's parabola through frame R: a central difference of a
    // quadratic is exact.
    let truth = ReleaseState::from_polar([0.4, 0.8], 7.0, 38f64.to_radians());
    let fs = 30.0;
    let finger: Vec<[f64; 2]> = (0..40).map(|i| truth.position_after((i as f64 - 10.0) / fs, G_M_PER_S2)).collect();
    let f = finger_estimate(&finger, 10, fs).unwrap();
    assert!(close(f.velocity_m_per_s, truth.velocity_m_per_s, 1e-9), "{f:?}");
    // Filtered at 6 Hz (Winter): a zero-phase filter shifts a quadratic by a constant in the
    // interior, so the velocity is unbiased there; the stated bias bound is 1 % of the speed
    // at R = 10 (ten samples from the edge, where the odd extension's transient has decayed).
    let lp =
        kinanim_signal::Lowpass { cutoff_hz: 6.0, sample_rate_hz: fs, convention: kinanim_signal::Convention::Winter };
    let xs: Vec<f64> = finger.iter().map(|p| p[0]).collect();
    let ys: Vec<f64> = finger.iter().map(|p| p[1]).collect();
    let (fx, fy) = (kinanim_signal::lowpass(&xs, &lp).unwrap(), kinanim_signal::lowpass(&ys, &lp).unwrap());
    let filtered: Vec<[f64; 2]> = fx.into_iter().zip(fy).map(|(a, b)| [a, b]).collect();
    let ff = finger_estimate(&filtered, 10, fs).unwrap();
    let err =
        (ff.velocity_m_per_s[0] - truth.velocity_m_per_s[0]).hypot(ff.velocity_m_per_s[1] - truth.velocity_m_per_s[1]);
    assert!(err < 0.01 * 7.0, "{err}");
}

#[test]
fn real_ball_toss_free_fit_matches_the_reference() {
    let Some(shared) = kinanim_testkit::testdata::shared_or_skip(
        env!("CARGO_MANIFEST_DIR"),
        "real_ball_toss_free_fit_matches_the_reference",
    ) else {
        return;
    };
    let path = shared.join("data/text/balltoss_tracker.txt");
    let bytes = std::fs::read(&path).unwrap();
    let table = kinanim_io::text::read_table(&path, &bytes).unwrap();
    let (t, x, y) = (table.column("t").unwrap(), table.column("x").unwrap(), table.column("y").unwrap());
    let samples: Vec<(f64, [f64; 2])> = t.iter().zip(x.iter().zip(&y)).map(|(t, (x, y))| (*t, [*x, *y])).collect();
    assert_eq!(samples.len(), 22);
    let fit = fit_projectile(&samples, 0.0, Gravity::Free).unwrap();
    let r: serde_like::Ref = serde_like::read(&shared.join("reference/balltoss_fit.json"));
    // 1e-6: the brief's bound; normal equations on 22 well-spread samples are good to ~1e-12.
    assert!((fit.g_m_per_s2 - r.g).abs() < 1e-6, "{} vs {}", fit.g_m_per_s2, r.g);
    assert!((fit.state.velocity_m_per_s[0] - r.vx0).abs() < 1e-6);
    assert!((fit.state.velocity_m_per_s[1] - r.vy0).abs() < 1e-6);
    assert!((fit.state.position_m[0] - r.x0).abs() < 1e-6);
    assert!((fit.state.position_m[1] - r.y0).abs() < 1e-6);
}

/// Reads the five numbers of `balltoss_fit.json` without a JSON dependency.
mod serde_like {
    pub struct Ref {
        pub g: f64,
        pub vx0: f64,
        pub vy0: f64,
        pub x0: f64,
        pub y0: f64,
    }
    fn number(text: &str, key: &str) -> f64 {
        let at = text.find(&format!("\"{key}\"")).unwrap();
        let rest = &text[at + key.len() + 2..];
        let rest = rest.trim_start().trim_start_matches(':').trim_start();
        let end = rest.find([',', '\n', '}']).unwrap();
        rest[..end].trim().parse().unwrap()
    }
    pub fn read(path: &std::path::Path) -> Ref {
        let text = std::fs::read_to_string(path).unwrap();
        Ref {
            g: number(&text, "g_m_per_s2"),
            vx0: number(&text, "vx0_m_per_s"),
            vy0: number(&text, "vy0_m_per_s"),
            x0: number(&text, "x0_m"),
            y0: number(&text, "y0_m"),
        }
    }
}

#[test]
fn release_from_ball_finds_the_start_of_separation() {
    let truth = ReleaseState::from_polar([0.4, 0.8], 7.0, 38f64.to_radians());
    let fs = 30.0;
    let ball = projectile_series(truth, 12, 30, fs);
    // The finger slows after release and stays near the release point.
    let finger: Vec<[f64; 2]> =
        (0..30).map(|i| if i <= 12 { truth.position_m } else { [0.4 + 0.01 * (i - 12) as f64, 0.8] }).collect();
    assert_eq!(release_from_ball(&ball, &finger, fs), Some(12));
    // Never separating: no release.
    assert_eq!(release_from_ball(&finger, &finger, fs), None);
}

#[test]
fn outcome_on_wall_and_floor_targets() {
    let s = ReleaseState { position_m: [0.0, 1.0], velocity_m_per_s: [5.0, 0.0] };
    let wall = outcome(&s, &Target { x_m: 5.0, y_m: 1.0, plane: TargetPlane::Vertical }, G_M_PER_S2).unwrap();
    assert!((wall.flight_time_s - 1.0).abs() < 1e-15);
    assert!((wall.miss_m + 0.5 * G_M_PER_S2).abs() < 1e-12);
    let floor = outcome(&s, &Target { x_m: 2.0, y_m: 0.0, plane: TargetPlane::Horizontal }, G_M_PER_S2).unwrap();
    let t = (2.0 / G_M_PER_S2).sqrt();
    assert!((floor.flight_time_s - t).abs() < 1e-12);
    assert!((floor.miss_m - (5.0 * t - 2.0)).abs() < 1e-12);
    // Thrown away from the wall: no crossing.
    let back = ReleaseState { velocity_m_per_s: [-1.0, 1.0], ..s };
    assert!(outcome(&back, &Target::default(), G_M_PER_S2).is_none());
}

#[test]
fn a_trial_in_cm_read_as_metres_or_at_a_wrong_rate_trips_the_gravity_warning() {
    let truth = ReleaseState::from_polar([0.4, 0.8], 7.0, 38f64.to_radians());
    let fs = 30.0;
    let ball = projectile_series(truth, 5, 30, fs);
    let ok = gravity_check(&ball, 5, fs).unwrap();
    assert!(ok.warning.is_none());
    assert!((ok.g_fit_m_per_s2 - G_M_PER_S2).abs() < 1e-9);
    // Stored in cm, read as metres: g looks 100 times larger.
    let cm: Vec<[f64; 2]> = ball.iter().map(|p| [p[0] * 100.0, p[1] * 100.0]).collect();
    let bad = gravity_check(&cm, 5, fs).unwrap();
    assert!(bad.warning.is_some() && (bad.g_fit_m_per_s2 - 981.0).abs() < 1e-6, "{bad:?}");
    // Filmed at 30 Hz but read as 60 Hz (a wrong rate): the same fall in half the time, g
    // looks 4 times larger.
    let slow = gravity_check(&ball, 5, 60.0).unwrap();
    assert!(slow.warning.is_some() && (slow.g_fit_m_per_s2 - 4.0 * G_M_PER_S2).abs() < 1e-9);
    // Both at once, as the brief puts it: cm at a wrong rate.
    let both = gravity_check(&cm, 5, 60.0).unwrap();
    assert!(both.warning.is_some());
}

#[test]
fn analyze_release_defaults_to_fit_with_a_ball_and_finger_without() {
    let truth = ReleaseState::from_polar([0.4, 0.8], 7.0, 38f64.to_radians());
    let fs = 30.0;
    let ball = projectile_series(truth, 12, 40, fs);
    let finger: Vec<[f64; 2]> = (0..40).map(|i| truth.position_after((i as f64 - 12.0) / fs, G_M_PER_S2)).collect();
    let finger: Vec<[f64; 2]> =
        finger.iter().enumerate().map(|(i, p)| if i <= 12 { *p } else { [p[0] * 0.1 + 0.36, 0.8] }).collect();
    let input = ReleaseInput { sample_rate_hz: fs, ball: Some(&ball), finger: &finger, chain: None };
    let a = analyze_release(&input, &wall_options()).unwrap();
    assert_eq!((a.index, a.detection, a.method), (12, Detection::Ball, Method::Fit));
    assert!(close(a.state.velocity_m_per_s, truth.velocity_m_per_s, 1e-9));
    let o = a.outcome.unwrap();
    assert!(o.flight_time_s > 0.0);
    assert!(a.gravity.unwrap().warning.is_none());
    let no_ball = ReleaseInput { ball: None, ..input };
    let b = analyze_release(&no_ball, &ReleaseOptions::default()).unwrap();
    assert_eq!((b.detection, b.method), (Detection::Finger, Method::Finger));
    assert_eq!(
        analyze_release(&no_ball, &ReleaseOptions { method: Some(Method::Fit), ..ReleaseOptions::default() }),
        Err(ReleaseError::NeedsBall { method: "fit" })
    );
    assert!(matches!(
        analyze_release(&input, &ReleaseOptions { release_index: Some(99), ..ReleaseOptions::default() }),
        Err(ReleaseError::FrameOutOfRange { .. })
    ));
}

mod session {
    use super::*;
    use kinanim_synth::{session, SessionSpec};

    fn planar(m: &kinanim_core::Marker) -> Vec<[f64; 2]> {
        m.positions_m.iter().map(|p| [p[0], p[1]]).collect()
    }

    fn filtered(m: &kinanim_core::Marker, fs: f64) -> Vec<[f64; 2]> {
        let settings = kinanim_signal::ResidualAnalysis::new(fs, kinanim_signal::Convention::Winter);
        let cols: Vec<Vec<f64>> = (0..2).map(|d| m.positions_m.iter().map(|p| p[d]).collect()).collect();
        let out: Vec<Vec<f64>> = cols
            .iter()
            .map(|c| {
                let fc = kinanim_signal::auto_cutoff(&[c.as_slice()], &settings).unwrap().unwrap().cutoff_hz;
                kinanim_signal::lowpass(
                    c,
                    &kinanim_signal::Lowpass { cutoff_hz: fc, sample_rate_hz: fs, convention: settings.convention },
                )
                .unwrap()
            })
            .collect();
        out[0].iter().zip(&out[1]).map(|(x, y)| [*x, *y]).collect()
    }

    #[test]
    fn noiseless_session_fit_is_exact_and_ball_detection_finds_every_release() {
        // Releases exactly on frames (the between-frames case: tests/release_between_frames.rs
        // in the workspace), estimators at frame R's time.
        let spec = SessionSpec { noise_mm: 0.0, release_between_frames: false, ..SessionSpec::default() };
        let (throws, truth) = session(&spec);
        for (t, tt) in throws.iter().zip(&truth.trials) {
            let fs = t.trial.sample_rate_hz;
            let ball = planar(t.trial.marker("ball").unwrap());
            let finger = planar(t.trial.marker("finger").unwrap());
            let input = ReleaseInput { sample_rate_hz: fs, ball: Some(&ball), finger: &finger, chain: None };
            let on_frames = ReleaseOptions { sub_frame: false, ..wall_options() };
            let a = analyze_release(&input, &on_frames).unwrap();
            assert_eq!(a.index as i64 + 1, tt.release_frame, "trial {}", tt.trial);
            // With the instant searched between frames, an on-frame release is found on its frame.
            let b = analyze_release(&input, &wall_options()).unwrap();
            assert_eq!(b.index as i64 + 1, tt.release_frame, "trial {}", tt.trial);
            // 1 ms: the bar for noiseless releases (here without the chain's angles).
            assert!(
                (b.time_s - tt.release_time_s).abs() < 1e-3,
                "trial {}: {} vs {}",
                tt.trial,
                b.time_s,
                tt.release_time_s
            );
            let v = tt.release_velocity_m_per_s;
            // Noiseless projectile samples and an exact model: rounding only.
            assert!(close(a.state.velocity_m_per_s, v, 1e-9), "trial {}: {:?} vs {v:?}", tt.trial, a.state);
            assert!(close(a.state.position_m, tt.release_position_m, 1e-9));
            let paper = a.paper.unwrap().0;
            assert!(close(paper.velocity_m_per_s, v, 1e-9));
            let o = a.outcome.unwrap();
            assert!((o.miss_m - tt.miss_m).abs() < 1e-9 && (o.flight_time_s - tt.flight_time_s).abs() < 1e-9);
            assert!((a.gravity.unwrap().g_fit_m_per_s2 - G_M_PER_S2).abs() < 1e-6);
        }
    }

    /// The numbers README.md states for the built-in session (seed 1, 3 mm noise, filter auto
    /// for the finger). Bounds sit just above the measured values so a regression shows.
    #[test]
    fn noisy_session_release_errors_per_estimator() {
        // On-frame releases, estimators at frame R (the between-frames numbers: the demo).
        let (throws, truth) = session(&SessionSpec { release_between_frames: false, ..SessionSpec::default() });
        let mut err = [[0.0f64; 3]; 3];
        let mut exact_ball = 0;
        let mut finger_offsets = std::collections::BTreeMap::<i64, usize>::new();
        for (t, tt) in throws.iter().zip(&truth.trials) {
            let fs = t.trial.sample_rate_hz;
            let ball = planar(t.trial.marker("ball").unwrap());
            let finger = filtered(t.trial.marker("finger").unwrap(), fs);
            let input = ReleaseInput { sample_rate_hz: fs, ball: Some(&ball), finger: &finger, chain: None };
            let a = analyze_release(&input, &ReleaseOptions { sub_frame: false, ..wall_options() }).unwrap();
            if a.index as i64 + 1 == tt.release_frame {
                exact_ball += 1;
            }
            for (k, st) in [a.paper.map(|p| p.0), a.fit.map(|f| f.state), a.finger].iter().enumerate() {
                let st = st.unwrap();
                err[k][0] += (st.speed_m_per_s() - tt.release_speed_m_per_s).powi(2);
                err[k][1] += (st.angle_rad().to_degrees() - tt.release_angle_deg).powi(2);
                err[k][2] += (st.position_m[1] - tt.release_height_m).powi(2);
            }
            let no_ball = ReleaseInput { ball: None, ..input };
            let b = analyze_release(&no_ball, &ReleaseOptions::default()).unwrap();
            *finger_offsets.entry(b.index as i64 + 1 - tt.release_frame).or_default() += 1;
        }
        let n = throws.len() as f64;
        let rms: Vec<[f64; 3]> = err.iter().map(|e| e.map(|v| (v / n).sqrt())).collect();
        eprintln!("ball detection exact: {exact_ball}/150; finger detection offsets {finger_offsets:?}");
        for (k, name) in ["paper", "fit", "finger"].iter().enumerate() {
            eprintln!(
                "{name}: speed {:.4} m/s, angle {:.3} deg, height {:.2} mm",
                rms[k][0],
                rms[k][1],
                rms[k][2] * 1e3
            );
        }
        assert_eq!(exact_ball, 150);
        // paper: two one-frame differences of 3 mm noise at 30 Hz.
        assert!(rms[0][0] < 0.12 && rms[0][1] < 1.0 && rms[0][2] < 0.004, "{:?}", rms[0]);
        // fit: up to 11 samples, g known.
        assert!(rms[1][0] < 0.015 && rms[1][1] < 0.12 && rms[1][2] < 0.0025, "{:?}", rms[1]);
        // finger: the low-pass flattens the speed peak at release (the filter's bias).
        assert!(rms[2][0] < 0.4 && rms[2][1] < 0.5 && rms[2][2] < 0.009, "{:?}", rms[2]);
        // Finger-speed detection lands within a frame of the true release in most throws.
        let within_one: usize = finger_offsets.iter().filter(|(k, _)| k.abs() <= 1).map(|(_, v)| v).sum();
        assert!(within_one >= 100, "{finger_offsets:?}");
    }
}

/// The built-in session's wall target at x = 5 m, 1 m high.
fn wall_options() -> ReleaseOptions {
    ReleaseOptions { target: Some(Target::default()), ..ReleaseOptions::default() }
}

#[test]
fn no_target_no_outcome() {
    let s = ReleaseState::from_polar([0.3, 0.8], 7.0, 0.5);
    let fs = 30.0;
    let ball: Vec<[f64; 2]> = (0..20).map(|i| s.position_after(i as f64 / fs, G_M_PER_S2)).collect();
    let input = ReleaseInput { sample_rate_hz: fs, ball: Some(&ball), finger: &ball, chain: None };
    let a = analyze_release(&input, &ReleaseOptions { release_index: Some(0), ..ReleaseOptions::default() }).unwrap();
    assert!(a.outcome.is_none());
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
}

/// Regression: `r + k + 1` overflowed for a huge number of fit frames.
#[test]
fn fit_frames_near_the_top_of_usize() {
    let s = ReleaseState::from_polar([0.3, 0.8], 7.0, 0.5);
    let ball: Vec<[f64; 2]> = (0..20).map(|i| s.position_after(i as f64 / 30.0, G_M_PER_S2)).collect();
    let fit = fit_estimate(&ball, 3, usize::MAX, 30.0, Gravity::Fixed(G_M_PER_S2)).expect("a fit over what there is");
    assert_eq!(fit.samples, 17);
}
