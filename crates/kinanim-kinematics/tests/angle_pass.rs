//! The one-pass angle computation of `analyze` against the definitions frame by frame
//! (`joint_angle`, `signed_angle`, the unwrappings, the clinical rules, all public), on long
//! trials with gaps, coincident markers and turns through ±π, at one thread and at several.

use kinanim_core::{LengthUnit, Marker, Trial};
use kinanim_kinematics::{
    analyze, joint_angle, reconstruct, signed_angle, unwrap_continuous, unwrap_paper, Chain, Kinematics, Model,
    Options, Want, MIN_SEGMENT_LENGTH_M,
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
    let markers = cols.into_iter().zip(names).map(|(c, n)| Marker::from_raw(n, n, c)).collect();
    Trial::new(2, 100.0, (1..=frames as i64).collect(), 0.0, markers, LengthUnit::Metre).unwrap()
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

/// A 3-D version of [`trial`]: depth that varies, and a frame where a marker sits on the joint.
fn trial_3d(frames: usize, seed: u64) -> Trial {
    let mut t = trial(frames, seed);
    t.dims = 3;
    for (k, m) in t.markers.iter_mut().enumerate() {
        for (i, p) in m.positions_m.iter_mut().enumerate() {
            p[2] = 0.1 * ((i as f64) * 0.01 + k as f64).sin();
        }
    }
    t.markers[2].positions_m[100] = t.markers[1].positions_m[100];
    t
}

/// Every series [`Chain::blocks`] gives, joined in frame order, against the kept series of
/// [`Chain::kinematics`]; `want` asks for some only (the rest are not compared, nor the points
/// and lengths unless all are asked for).
fn check_blocks(t: &Trial, chain: &Chain, k: &Kinematics, want: Want, parts: (&[usize], &[usize], bool)) {
    let (segs, joints, rotation) = parts;
    let n = t.n_frames();
    let flat = |v: &[[f64; 2]]| -> Vec<f64> { v.iter().flatten().copied().collect() };
    let (mut points, mut translation) = (vec![Vec::new(); k.points_m.len()], Vec::new());
    let (mut lengths, mut directions) = (vec![Vec::new(); k.segments.len()], vec![Vec::new(); k.segments.len()]);
    let mut lengths_3d = vec![Vec::new(); k.segments.len()];
    let mut joint: Vec<[Vec<f64>; 4]> = (0..k.joints.len()).map(|_| Default::default()).collect();
    let mut rot = Vec::new();
    let mut next = 0;
    chain.blocks(t, want, |b| {
        assert_eq!(b.first_frame(), next, "blocks in frame order");
        next += b.len();
        for (p, all) in points.iter_mut().enumerate() {
            all.extend(flat(b.points_m(p)));
        }
        translation.extend(flat(b.translation_m()));
        for s in 0..lengths.len() {
            lengths[s].extend_from_slice(b.lengths_m(s));
            directions[s].extend_from_slice(b.direction_rad(s));
            lengths_3d[s].extend_from_slice(b.length_3d_m(s));
        }
        for (j, v) in joint.iter_mut().enumerate() {
            v[0].extend_from_slice(b.alpha_rad(j));
            v[1].extend_from_slice(b.theta_rad(j));
            v[2].extend_from_slice(b.flexion_rad(j));
            v[3].extend_from_slice(b.included_rad(j));
        }
        rot.extend_from_slice(b.rotation_rad());
    });
    assert_eq!(next, n);
    let all_points = want == Want::ALL;
    for (a, b) in points.iter().zip(&k.points_m).filter(|_| all_points) {
        same_bits("points", a, &flat(b));
    }
    same_bits("translation", &translation, &flat(&k.root.translation_m));
    for (s, seg) in k.segments.iter().enumerate() {
        if all_points {
            same_bits("length", &lengths[s], &seg.lengths_m);
        }
        if segs.contains(&s) {
            same_bits(&format!("{} direction", seg.name), &directions[s], &seg.angle_rad);
        }
        if let Some(l3) = &seg.lengths_3d_m {
            same_bits("length in space", &lengths_3d[s], l3);
        }
    }
    for (j, jt) in k.joints.iter().enumerate() {
        if joints.contains(&j) {
            same_bits(&format!("{} alpha", jt.name), &joint[j][0], &jt.alpha_rad);
            same_bits(&format!("{} theta", jt.name), &joint[j][1], &jt.theta_rad);
            same_bits(&format!("{} flexion", jt.name), &joint[j][2], &jt.flexion_rad);
        }
        if let Some(inc) = &jt.included_rad {
            same_bits(&format!("{} included", jt.name), &joint[j][3], inc);
        }
    }
    if rotation {
        same_bits("rotation", &rot, &k.root.rotation_rad);
    }
}

#[test]
fn the_blocks_give_the_kept_series_bits() {
    let model = Model::arm5();
    for t in [trial(70_001, 13), trial_3d(3_001, 5)] {
        let chain = Chain::new(&t, &model, &Options::default(), None).unwrap();
        let k = kinanim_core::threads::with_budget(2, || chain.kinematics(&t)).unwrap();
        check_blocks(&t, &chain, &k, Want::ALL, (&[0, 1, 2, 3], &[0, 1, 2], true));
        // One series at a time, as the JSON is written.
        check_blocks(&t, &chain, &k, Want::NONE.direction(2).in_space(), (&[2], &[], false));
        check_blocks(&t, &chain, &k, Want::NONE.joint(1).in_space(), (&[], &[1], false));
        check_blocks(&t, &chain, &k, Want::NONE.rotation().in_space(), (&[], &[], true));
    }
}

#[test]
fn the_summary_is_the_kept_series_summary() {
    let model = Model::arm5();
    for t in [trial(70_001, 17), trial_3d(3_001, 5)] {
        let chain = Chain::new(&t, &model, &Options::default(), None).unwrap();
        let k = chain.kinematics(&t).unwrap();
        let summary = chain.summary(&t).unwrap();
        let bits = |(a, b): (f64, f64)| (a.to_bits(), b.to_bits());
        for (st, seg) in summary.segments.iter().zip(&k.segments) {
            assert_eq!(bits(st.length_m), bits(seg.length_stats_m()), "{}", seg.name);
            let in_space = seg.lengths_3d_m.as_ref().map(|l| bits(kinanim_kinematics::mean_sd(l.iter().copied())));
            assert_eq!(st.length_3d_m.map(bits), in_space, "{}", seg.name);
            // Present: both markers there, coincident ones included (their length is NaN).
            assert_eq!(st.present, seg.lengths_m.iter().filter(|l| !l.is_nan()).count() + st.coincident);
        }
        let range = |v: &[f64]| {
            v.iter().filter(|t| t.is_finite()).fold(None, |acc: Option<(f64, f64)>, &t| match acc {
                None => Some((t, t)),
                Some((lo, hi)) => Some((lo.min(t), hi.max(t))),
            })
        };
        for (st, j) in summary.joints.iter().zip(&k.joints) {
            assert_eq!(st.missing, j.alpha_rad.iter().filter(|a| a.is_nan()).count());
            assert_eq!(st.flexion_range_rad.map(bits), range(&j.flexion_rad).map(bits));
            assert_eq!(st.theta_range_rad.map(bits), range(&j.theta_rad).map(bits));
        }
        let rms: Vec<u64> = reconstruct(&k).rms_m.iter().map(|e| e.to_bits()).collect();
        assert_eq!(summary.reconstruction_rms_m.iter().map(|e| e.to_bits()).collect::<Vec<_>>(), rms);
        assert_eq!(summary.warnings, k.warnings);
        assert!(!summary.warnings.is_empty(), "the trial has coincident frames: a warning to compare");
    }
}

#[test]
fn a_fold_past_pi_is_warned_of_alike_kept_or_streamed() {
    // The elbow's clinical angle driven past a full fold: α turning the same way for frames.
    let model = Model::arm5();
    let frames = 2_000;
    let mut cols: Vec<Vec<[f64; 3]>> = (0..5).map(|_| Vec::new()).collect();
    for i in 0..frames {
        let turn = 0.004 * i as f64;
        let dirs = [1.5, -1.5, -1.5 + turn, -1.5 + 2.0 * turn];
        let mut p = [0.0, 1.0, 0.0];
        cols[0].push(p);
        for (k, d) in dirs.iter().enumerate() {
            p = [p[0] + 0.3 * d.cos(), p[1] + 0.3 * d.sin(), 0.0];
            cols[k + 1].push(p);
        }
    }
    let mut t = trial(frames, 1);
    for (m, c) in t.markers.iter_mut().zip(cols) {
        *m = Marker::from_raw(m.name.clone(), m.label.clone(), c);
    }
    let chain = Chain::new(&t, &model, &Options::default(), None).unwrap();
    let (k, summary) = (chain.kinematics(&t).unwrap(), chain.summary(&t).unwrap());
    assert!(summary.warnings.iter().any(|w| w.contains("past a full fold")), "{:?}", summary.warnings);
    assert_eq!(summary.warnings, k.warnings);
}

#[test]
fn values_drawn_ahead_on_another_thread_are_the_blocks_in_order() {
    let t = trial(70_001, 19);
    let chain = Chain::new(&t, &Model::arm5(), &Options::default(), None).unwrap();
    let fill = |b: &kinanim_kinematics::Block, out: &mut Vec<f64>| {
        out.extend_from_slice(b.theta_rad(1));
        out.push(b.first_frame() as f64);
    };
    let mut inline = Vec::new();
    chain.blocks(&t, Want::NONE.joint(1), |b| fill(b, &mut inline));
    for threads in [1, 2] {
        let mut got = Vec::new();
        let r: Result<(), ()> = kinanim_core::threads::with_budget(threads, || {
            chain.values_ahead(&t, Want::NONE.joint(1), fill, |v| {
                got.extend_from_slice(v);
                Ok(())
            })
        });
        assert!(r.is_ok());
        same_bits(&format!("{threads} thread(s)"), &got, &inline);
    }
    // A consumer's error ends it (and the thread computing ahead) and is the result.
    let mut calls = 0;
    let r = kinanim_core::threads::with_budget(2, || {
        chain.values_ahead(&t, Want::ALL, fill, |_| {
            calls += 1;
            Err("closed pipe")
        })
    });
    assert_eq!((r, calls), (Err("closed pipe"), 1));
}
