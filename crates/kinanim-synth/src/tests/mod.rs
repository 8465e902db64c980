use super::*;
use kinanim_kinematics::{analyze, reconstruct, Model, Options};

fn noiseless(trials: usize) -> (Vec<Throw>, SessionTruth) {
    session(&SessionSpec { trials, noise_mm: 0.0, ..SessionSpec::default() })
}

#[test]
fn same_seed_gives_identical_trials_and_another_seed_does_not() {
    let spec = SessionSpec { trials: 5, ..SessionSpec::default() };
    let (a, _) = session(&spec);
    let (b, _) = session(&spec);
    for (x, y) in a.iter().zip(&b) {
        // Bitwise: PartialEq on f64 would accept 0.0 == -0.0 and reject NaN == NaN.
        for (mx, my) in x.trial.markers.iter().zip(&y.trial.markers) {
            let bits = |m: &Marker| m.positions_m.iter().flat_map(|p| p.map(f64::to_bits)).collect::<Vec<_>>();
            assert_eq!(bits(mx), bits(my));
        }
    }
    let (c, _) = session(&SessionSpec { seed: 2, ..spec });
    assert_ne!(a[0].trial.markers[0].positions_m, c[0].trial.markers[0].positions_m);
}

#[test]
fn noiseless_kinematics_equal_ground_truth() {
    let (throws, truth) = noiseless(150);
    let model = Model::arm5();
    for (t, tt) in throws.iter().zip(&truth.trials) {
        let kin = analyze(&t.trial, &model, &Options::default()).unwrap();
        for (j, jt) in kin.joints.iter().zip(&tt.joints) {
            assert_eq!(j.name, jt.name);
            for i in 0..t.trial.n_frames() {
                // α compared modulo 360° (a straight joint sits on the ±180° cut). 1e-9°:
                // coordinates of order 1 m give atan2 of differences good to ~1e-15 rad.
                let d = (j.alpha_rad[i].to_degrees() - jt.alpha_deg[i]).rem_euclid(360.0);
                assert!(d.min(360.0 - d) < 1e-9, "trial {} {} frame {i}: {d}", tt.trial, jt.name);
                assert!(
                    (j.theta_rad[i].to_degrees() - jt.theta_deg[i]).abs() < 1e-9,
                    "trial {} {} frame {i}",
                    tt.trial,
                    jt.name
                );
            }
        }
        for i in 0..t.trial.n_frames() {
            assert!((kin.root.rotation_rad[i].to_degrees() - tt.root_rotation_deg[i]).abs() < 1e-9);
        }
        let rec = reconstruct(&kin);
        for e in &rec.rms_m {
            // Rigid segments by construction: only rounding is left.
            assert!(*e < 1e-9, "trial {} rms {e}", tt.trial);
        }
        for (l, want) in rec.lengths_m.iter().zip(tt.segment_lengths_m) {
            assert!((l - want).abs() < 1e-12);
        }
    }
}

#[test]
fn ball_rides_the_fingertip_until_release_then_flies_under_g() {
    // On frames, so the finger's central difference at R is the release velocity's estimate.
    let (throws, truth) =
        session(&SessionSpec { trials: 10, noise_mm: 0.0, release_between_frames: false, ..SessionSpec::default() });
    for (t, tt) in throws.iter().zip(&truth.trials) {
        let r = (tt.release_frame - 1) as usize;
        let (ball, finger) = (t.trial.marker("ball").unwrap(), t.trial.marker("finger").unwrap());
        for i in 0..=r {
            assert_eq!(ball.positions_m[i], finger.positions_m[i]);
        }
        assert_ne!(ball.positions_m[r + 1], finger.positions_m[r + 1]);
        let fs = t.trial.sample_rate_hz;
        let mut checked = 0;
        // From r + 2: the second difference at r + 1 reaches back to r, still in hand.
        for i in r + 2..t.trial.n_frames() - 1 {
            if !(ball.is_present(i - 1) && ball.is_present(i + 1)) {
                continue;
            }
            let acc =
                (ball.positions_m[i + 1][1] - 2.0 * ball.positions_m[i][1] + ball.positions_m[i - 1][1]) * fs * fs;
            // A parabola's second difference is exact; 1e-9 m/s² absorbs rounding of positions
            // (~1e-16 m) multiplied by fs² = 900.
            assert!((acc + G_M_PER_S2).abs() < 1e-9, "{acc}");
            checked += 1;
        }
        assert!(checked > 10);
        // The fingertip's velocity at release is the ball's: a central difference of the
        // fingertip at 30 Hz agrees to the O(Δt²) truncation, a few percent of 7 m/s.
        let v = tt.release_velocity_m_per_s;
        let fd = [
            (finger.positions_m[r + 1][0] - finger.positions_m[r - 1][0]) * fs / 2.0,
            (finger.positions_m[r + 1][1] - finger.positions_m[r - 1][1]) * fs / 2.0,
        ];
        assert!(
            ((fd[0] - v[0]).powi(2) + (fd[1] - v[1]).powi(2)).sqrt() < 0.05 * tt.release_speed_m_per_s,
            "{fd:?} {v:?}"
        );
        // The ball reaches the wall and is then out of the picture.
        let last = t.trial.n_frames() - 1;
        assert!(r as f64 + tt.flight_time_s * fs < last as f64, "trial {} too short for the flight", tt.trial);
        assert!(!ball.is_present(last));
        let b = ReleaseState { position_m: tt.release_position_m, velocity_m_per_s: v };
        let (y, tf) = wall_arrival(&b, 5.0, G_M_PER_S2).unwrap();
        assert!((y - 1.0 - tt.miss_m).abs() < 1e-12 && (tf - tt.flight_time_s).abs() < 1e-12);
    }
}

#[test]
fn release_variables_are_realistic_and_learning_shrinks_the_miss() {
    let (_, truth) = noiseless(150);
    for t in &truth.trials {
        assert!((5.5..8.5).contains(&t.release_speed_m_per_s), "{}", t.release_speed_m_per_s);
        assert!((25.0..52.0).contains(&t.release_angle_deg));
        assert!((0.5..1.1).contains(&t.release_height_m));
    }
    let sd = |b: usize| {
        let m: Vec<f64> = truth.trials.iter().filter(|t| t.block == b).map(|t| t.miss_m).collect();
        let mean = m.iter().sum::<f64>() / m.len() as f64;
        (m.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / m.len() as f64).sqrt()
    };
    assert!(sd(5) < 0.6 * sd(1), "block 1 {} block 5 {}", sd(1), sd(5));
}

#[test]
fn noise_is_a_few_millimetres() {
    let (noisy, _) = session(&SessionSpec { trials: 3, ..SessionSpec::default() });
    let (clean, _) = noiseless(3);
    let mut sum = 0.0;
    let mut n = 0;
    for (a, b) in noisy.iter().zip(&clean) {
        for (ma, mb) in a.trial.markers.iter().zip(&b.trial.markers) {
            for (p, q) in ma.positions_m.iter().zip(&mb.positions_m) {
                if p[0].is_finite() {
                    sum += (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
                    n += 2;
                }
            }
        }
    }
    let rms_mm = (sum / n as f64).sqrt() * 1e3;
    // ~1100 draws: the sample SD of N(0, 3 mm) is within ±10 % with overwhelming probability.
    assert!((rms_mm - 3.0).abs() < 0.3, "{rms_mm}");
}

#[test]
fn wrap_pi_lands_in_the_half_open_interval() {
    assert_eq!(wrap_pi(PI), PI);
    assert_eq!(wrap_pi(-PI), PI);
    assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-15);
    assert!((wrap_pi(-0.5) + 0.5).abs() < 1e-15);
}

/// The session releases at random fractions of a frame: the instant lies in (t_R, t_(R+1)), the
/// ball at frame R is still at the finger, and at R + 1 it is on the projectile from the instant.
#[test]
fn releases_fall_between_frames() {
    let (throws, truth) = noiseless(20);
    let mut fractions = Vec::new();
    for (t, tt) in throws.iter().zip(&truth.trials) {
        let fs = t.trial.sample_rate_hz;
        let r = (tt.release_frame - 1) as usize;
        let u = tt.release_time_s * fs - r as f64;
        assert!((0.0..1.0).contains(&u), "trial {}: fraction {u}", tt.trial);
        fractions.push(u);
        let b = ReleaseState { position_m: tt.release_position_m, velocity_m_per_s: tt.release_velocity_m_per_s };
        let dt = (r + 1) as f64 / fs - tt.release_time_s;
        let want = [
            b.position_m[0] + b.velocity_m_per_s[0] * dt,
            b.position_m[1] + b.velocity_m_per_s[1] * dt - 0.5 * G_M_PER_S2 * dt * dt,
        ];
        let got = t.trial.marker("ball").unwrap().positions_m[r + 1];
        // The same formula in the generator: rounding only.
        assert!((got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12);
    }
    // Not all on one frame's edge.
    let spread = fractions.iter().fold(0.0f64, |m, u| m.max(*u)) - fractions.iter().fold(1.0f64, |m, u| m.min(*u));
    assert!(spread > 0.5, "{fractions:?}");
}
