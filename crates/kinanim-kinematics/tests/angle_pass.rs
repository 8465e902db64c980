//! The one-pass angle computation of `analyze` against the definitions frame by frame
//! (`joint_angle`, `signed_angle`, the unwrappings, the clinical rules, all public), on long
//! trials with gaps, coincident markers and turns through ±π, at one thread and at several.

use kinanim_core::{LengthUnit, Marker, Trial};
use kinanim_kinematics::{
    analyze, joint_angle, signed_angle, unwrap_continuous, unwrap_paper, Kinematics, Model, Options,
    MIN_SEGMENT_LENGTH_M,
};

/// An arm chain whose joints swing through full turns (α passing ±π both ways), with runs of
/// missing samples, a few frames where two markers coincide, and noise.
fn trial(frames: usize, seed: u64) -> Trial {
    let mut rng = kinanim_core::rng::SplitMix64::new(seed);
    let lengths = [0.49, 0.32, 0.25, 0.18];
    let mut cols: Vec<Vec<[f64; 3]>> = (0..5).map(|_| Vec::with_capacity(frames)).collect();
    let mut gap_left = [0usize; 5];
    for i in 0..frames {
        let t = i as f64 / 100.0;
        let dirs = [1.45 + 0.4 * (t * 0.7).sin(), -1.57 + 3.5 * (t * 1.1).sin(), -1.4 + 0.9 * t, -1.3 - 1.3 * t];
        let mut p = [0.1 * (t * 0.3).sin(), 0.95, 0.0];
        cols[0].push(p);
        for (k, (d, l)) in dirs.iter().zip(lengths).enumerate() {
            // Every 997th frame the wrist sits on the elbow: a segment of length 0.
            let l = if k == 2 && i % 997 == 5 { 0.0 } else { l };
            let noise = if l > 0.0 { 1e-4 * (rng.uniform() - 0.5) } else { 0.0 };
            p = [p[0] + l * d.cos() + noise, p[1] + l * d.sin(), 0.0];
            cols[k + 1].push(p);
        }
        for (k, col) in cols.iter_mut().enumerate() {
            if gap_left[k] == 0 && rng.uniform() < 0.002 {
                gap_left[k] = 1 + (rng.uniform() * 40.0) as usize;
            }
            if gap_left[k] > 0 {
                gap_left[k] -= 1;
                if let Some(last) = col.last_mut() {
                    *last = [f64::NAN; 3];
                }
            }
        }
    }
    let names = ["hip", "shoulder", "elbow", "wrist", "finger"];
    Trial {
        dims: 2,
        sample_rate_hz: 100.0,
        frame_numbers: (1..=frames as i64).collect(),
        start_time_s: 0.0,
        markers: cols.into_iter().zip(names).map(|(c, n)| Marker::from_raw(n, n, c)).collect(),
        source_unit: LengthUnit::Metre,
        analog: None,
        warnings: vec![],
        up_axis: None,
        target_m: None,
    }
}

fn same_bits(what: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(x.to_bits() == y.to_bits() || (x.is_nan() && y.is_nan()), "{what} frame {i}: {x} against {y}");
    }
}

/// Every series of `k` recomputed from its points by the definitions, frame by frame.
fn check_against_definitions(k: &Kinematics, model: &Model) {
    let n = k.points_m[0].len();
    let lengths: Vec<Vec<f64>> = (0..k.segments.len())
        .map(|s| {
            (0..n)
                .map(|i| {
                    let v = k.segment_vector_m(s, i);
                    let l = (v[0] * v[0] + v[1] * v[1]).sqrt();
                    if l < MIN_SEGMENT_LENGTH_M {
                        f64::NAN
                    } else {
                        l
                    }
                })
                .collect()
        })
        .collect();
    for (s, seg) in k.segments.iter().enumerate() {
        same_bits(&format!("{} length", seg.name), &seg.lengths_m, &lengths[s]);
        let raw: Vec<f64> = (0..n)
            .map(|i| {
                let v = k.segment_vector_m(s, i);
                // The direction from the picture's right: the signed angle from (1, 0).
                if lengths[s][i].is_finite() {
                    kinanim_kinematics::atan2::atan2(v[1], v[0])
                } else {
                    f64::NAN
                }
            })
            .collect();
        same_bits(&format!("{} direction", seg.name), &seg.angle_rad, &unwrap_continuous(&raw));
    }
    for (j, joint) in k.joints.iter().enumerate() {
        let alpha: Vec<f64> =
            (0..n).map(|i| joint_angle(k.segment_vector_m(j, i), k.segment_vector_m(j + 1, i))).collect();
        same_bits(&format!("{} alpha", joint.name), &joint.alpha_rad, &alpha);
        same_bits(&format!("{} theta", joint.name), &joint.theta_rad, &unwrap_paper(&alpha));
        let rule = model.clinical[j];
        let clinical: Vec<f64> = alpha.iter().map(|&a| if a.is_nan() { a } else { rule.angle_rad(a) }).collect();
        same_bits(&format!("{} flexion", joint.name), &joint.flexion_rad, &unwrap_continuous(&clinical));
    }
    let first = (0..n).find(|&i| lengths[0][i].is_finite()).map(|i| k.segment_vector_m(0, i));
    let phi: Vec<f64> = (0..n)
        .map(|i| match first {
            Some(f) if lengths[0][i].is_finite() => signed_angle(f, k.segment_vector_m(0, i)),
            _ => f64::NAN,
        })
        .collect();
    same_bits("root rotation", &k.root.rotation_rad, &unwrap_paper(&phi));
    let root = k.root_position_m();
    let r0 = root.iter().find(|p| p[0].is_finite()).copied().unwrap_or([f64::NAN; 2]);
    let dx: Vec<f64> = root.iter().map(|p| p[0] - r0[0]).collect();
    let tx: Vec<f64> = k.root.translation_m.iter().map(|t| t[0]).collect();
    same_bits("root translation", &tx, &dx);
}

#[test]
fn the_pass_gives_the_definitions_bits_on_a_long_trial_with_gaps() {
    // Long enough to be shared over threads (2¹⁶ frames and more) and not a multiple of the
    // pass's blocks or of the threads' runs.
    let t = trial(70_001, 7);
    let model = Model::arm5();
    let k = kinanim_core::threads::with_budget(3, || analyze(&t, &model, &Options::default())).unwrap();
    check_against_definitions(&k, &model);
    // The trial does pass ±π and has coincident frames: the test exercises both.
    assert!(k.joints.iter().any(|j| j.theta_rad.iter().any(|a| a.abs() > 4.0)), "no joint turned past π");
    assert!(k.warnings.iter().any(|w| w.contains("shorter than 1e-9 m")), "{:?}", k.warnings);
}

#[test]
fn the_pass_gives_the_same_bits_at_any_thread_count() {
    let t = trial(140_003, 11);
    let model = Model::arm5();
    let runs: Vec<Kinematics> = [1, 2, 5]
        .iter()
        .map(|&n| kinanim_core::threads::with_budget(n, || analyze(&t, &model, &Options::default())).unwrap())
        .collect();
    for k in &runs[1..] {
        for (a, b) in k.segments.iter().zip(&runs[0].segments) {
            same_bits("length", &a.lengths_m, &b.lengths_m);
            same_bits("direction", &a.angle_rad, &b.angle_rad);
        }
        for (a, b) in k.joints.iter().zip(&runs[0].joints) {
            same_bits("alpha", &a.alpha_rad, &b.alpha_rad);
            same_bits("theta", &a.theta_rad, &b.theta_rad);
            same_bits("flexion", &a.flexion_rad, &b.flexion_rad);
        }
        same_bits("rotation", &k.root.rotation_rad, &runs[0].root.rotation_rad);
        let flat = |v: &[[f64; 2]]| -> Vec<f64> { v.iter().flatten().copied().collect() };
        same_bits("translation", &flat(&k.root.translation_m), &flat(&runs[0].root.translation_m));
        for (a, b) in k.points_m.iter().zip(&runs[0].points_m) {
            same_bits("points", &flat(a), &flat(b));
        }
        assert_eq!(k.warnings, runs[0].warnings);
    }
}

#[test]
fn a_short_trial_on_one_thread_gives_the_definitions_bits() {
    let t = trial(300, 3);
    let model = Model::arm5();
    let k = analyze(&t, &model, &Options::default()).unwrap();
    check_against_definitions(&k, &model);
}

#[test]
fn included_angles_in_space_are_the_definitions_bits() {
    // A 3-D chain: the short trial given depth that varies, and a frame where a marker sits on
    // the joint (a zero-length side: NaN).
    let mut t = trial(3_001, 5);
    t.dims = 3;
    for (k, m) in t.markers.iter_mut().enumerate() {
        for (i, p) in m.positions_m.iter_mut().enumerate() {
            p[2] = 0.1 * ((i as f64) * 0.01 + k as f64).sin();
        }
    }
    t.markers[2].positions_m[100] = t.markers[1].positions_m[100];
    let model = Model::arm5();
    let k = analyze(&t, &model, &Options::default()).unwrap();
    for (j, joint) in k.joints.iter().enumerate() {
        let [p, q, r] = [j, j + 1, j + 2].map(|m| &t.markers[m].positions_m);
        let want: Vec<f64> = (0..p.len())
            .map(|i| {
                let a = [p[i][0] - q[i][0], p[i][1] - q[i][1], p[i][2] - q[i][2]];
                let b = [r[i][0] - q[i][0], r[i][1] - q[i][1], r[i][2] - q[i][2]];
                kinanim_kinematics::included_angle(a, b)
            })
            .collect();
        same_bits(&format!("{} included", joint.name), joint.included_rad.as_deref().unwrap(), &want);
    }
    assert!(k.joints[0].included_rad.as_ref().unwrap()[100].is_nan());
}
