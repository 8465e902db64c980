use super::*;
use kinanim_core::{LengthUnit, Marker, Trial};
use proptest::prelude::*;

fn trial_from_points(names: &[&str], points: Vec<Vec<[f64; 2]>>) -> Trial {
    let n = points[0].len();
    Trial {
        dims: 2,
        sample_rate_hz: 30.0,
        frame_numbers: (1..=n as i64).collect(),
        start_time_s: 0.0,
        markers: names
            .iter()
            .zip(points)
            .map(|(name, pts)| Marker::from_raw(*name, *name, pts.into_iter().map(|p| [p[0], p[1], 0.0]).collect()))
            .collect(),
        source_unit: LengthUnit::Metre,
        analog: None,
        warnings: vec![],
        up_axis: None,
        target_m: None,
    }
}

fn deg(x: f64) -> f64 {
    x.to_radians()
}

/// The paper's formula as printed (corrected dot product): sign(cross)·arccos(dot/(|a||b|)).
fn paper_alpha(v_in: [f64; 2], v_out: [f64; 2]) -> f64 {
    let cross = -v_in[0] * v_out[1] + v_in[1] * v_out[0];
    let dot = -(v_in[0] * v_out[0] + v_in[1] * v_out[1]);
    let c = dot / (len(v_in) * len(v_out));
    cross.signum() * c.clamp(-1.0, 1.0).acos()
}

#[test]
fn joint_angle_matches_papers_arccos_form_away_from_the_cut() {
    for (a, b) in [([1.0, 0.0], [0.0, 1.0]), ([0.3, -2.0], [1.5, 0.2]), ([-1.0, -1.0], [-0.2, 0.9])] {
        // 1e-12 rad: arccos loses digits near 0 and π; these pairs are far from both.
        assert!((joint_angle(a, b) - paper_alpha(a, b)).abs() < 1e-12);
    }
}

#[test]
fn joint_angle_is_counterclockwise_positive_and_straight_is_plus_pi() {
    // Incoming along +x, outgoing turning left (counterclockwise): seen from +z the angle
    // from the reversed incoming (−x) to +y is −90°.
    assert!((joint_angle([1.0, 0.0], [0.0, 1.0]) - deg(-90.0)).abs() < 1e-15);
    assert!((joint_angle([1.0, 0.0], [0.0, -1.0]) - deg(90.0)).abs() < 1e-15);
    // A straight chain sits on the cut, reported as +π (the interval is (−π, π]).
    assert_eq!(joint_angle([1.0, 0.0], [2.0, 0.0]), PI);
    assert_eq!(joint_angle([1.0, -0.0], [2.0, 0.0]), PI);
}

#[test]
fn unwrap_paper_passes_through_the_cut_both_ways() {
    let a = [deg(170.0), deg(-170.0), deg(-150.0), deg(175.0)];
    let t = unwrap_paper(&a);
    let want = [0.0, 20.0, 40.0, 5.0];
    for (got, w) in t.iter().zip(want) {
        // 1e-12°: sums of a few doubles of order π.
        assert!((got.to_degrees() - w).abs() < 1e-12, "{t:?}");
    }
}

#[test]
fn unwrap_paper_carries_on_across_a_gap_and_counts_from_the_first_present_frame() {
    let a = [f64::NAN, deg(10.0), f64::NAN, deg(30.0), deg(-179.0)];
    let t = unwrap_paper(&a);
    assert!(t[0].is_nan() && t[2].is_nan());
    assert_eq!(t[1], 0.0);
    assert!((t[3] - deg(20.0)).abs() < 1e-12);
    assert!((t[4] - deg(20.0 + 151.0)).abs() < 1e-12);
}

#[test]
fn missing_marker_gives_missing_angles_not_a_panic() {
    let mut pts = vec![
        vec![[0.0, 0.0]; 3],
        vec![[0.0, 0.5]; 3],
        vec![[0.2, 0.3], [f64::NAN, f64::NAN], [0.25, 0.3]],
        vec![[0.4, 0.4]; 3],
    ];
    pts[3][1] = [0.45, 0.4];
    let trial = trial_from_points(&["hip", "shoulder", "elbow", "wrist"], pts);
    let model =
        Model::from_toml(std::path::Path::new("m.toml"), r#"chain = ["hip", "shoulder", "elbow", "wrist"]"#).unwrap();
    let kin = analyze(&trial, &model, &Options::default()).unwrap();
    assert!(kin.joints[0].alpha_rad[1].is_nan() && kin.joints[1].alpha_rad[1].is_nan());
    assert!(kin.joints[0].theta_rad[2].is_finite());
}

#[test]
fn coincident_markers_in_some_frames_warn_and_in_all_frames_fail() {
    let model = Model::from_toml(std::path::Path::new("m.toml"), r#"chain = ["a", "b", "c"]"#).unwrap();
    let some = trial_from_points(
        &["a", "b", "c"],
        vec![vec![[0.0, 0.0]; 2], vec![[0.0, 0.0], [0.0, 1.0]], vec![[1.0, 1.0]; 2]],
    );
    let kin = analyze(&some, &model, &Options::default()).unwrap();
    assert!(kin.joints[0].alpha_rad[0].is_nan());
    assert!(kin.joints[0].alpha_rad[1].is_finite());
    assert_eq!(kin.warnings.iter().filter(|w| w.contains("shorter than 1e-9 m")).count(), 1, "{:?}", kin.warnings);
    let all = trial_from_points(&["a", "b", "c"], vec![vec![[0.0, 0.0]; 2], vec![[0.0, 0.0]; 2], vec![[1.0, 1.0]; 2]]);
    assert!(matches!(analyze(&all, &model, &Options::default()), Err(KinematicsError::CoincidentEverywhere { .. })));
}

#[test]
fn arm5_matches_aliases_case_insensitively() {
    let pts = vec![vec![[0.0, 0.0]], vec![[0.0, 0.5]], vec![[0.1, 0.2]], vec![[0.2, 0.0]], vec![[0.3, -0.1]]];
    let trial = trial_from_points(&["WAIST", "L.Shoulder", "Elbow", "wrist", "Index"], pts);
    // "L.Shoulder" is the left shoulder: the chain is the left one, midline markers beside it.
    let r = Model::arm5().resolve_side(&trial, None).unwrap();
    assert_eq!(r.indices, [0, 1, 2, 3, 4]);
    assert_eq!(r.side, Some(Side::Left));
    let pts = vec![vec![[0.0, 0.0]], vec![[0.0, 0.5]], vec![[0.1, 0.2]], vec![[0.2, 0.0]], vec![[0.3, -0.1]]];
    let trial = trial_from_points(&["WAIST", "Schulter", "Elbow", "wrist", "Index"], pts);
    let err = Model::arm5().resolve(&trial).unwrap_err();
    assert!(matches!(err, ModelError::MissingMarker { ref marker, .. } if marker == "shoulder"), "{err}");
    let pts = vec![vec![[0.0, 0.0]], vec![[0.0, 0.5]], vec![[0.1, 0.2]], vec![[0.2, 0.0]], vec![[0.3, -0.1]]];
    let trial = trial_from_points(&["WAIST", "LSHO", "Elbow", "wrist", "Index"], pts);
    assert_eq!(Model::arm5().resolve(&trial).unwrap(), [0, 1, 2, 3, 4]);
}

#[test]
fn repeated_label_is_ambiguous_but_its_suffixed_name_resolves() {
    let mut trial = trial_from_points(&["a", "b", "b_2"], vec![vec![[0.0, 0.0]], vec![[1.0, 0.0]], vec![[2.0, 0.0]]]);
    trial.markers[2].label = "b".into();
    let model = Model::from_toml(std::path::Path::new("m.toml"), r#"chain = ["a", "b"]"#).unwrap();
    let err = model.resolve(&trial).unwrap_err();
    assert!(matches!(err, ModelError::AmbiguousMarker { .. }));
    // The message says which is which by position and what to write; not "name it exactly".
    let msg = err.to_string();
    assert!(msg.contains("marker 2 (named \"b\")") && msg.contains("marker 3 (named \"b_2\")"), "{msg}");
    assert!(msg.contains("\"b_1\" or \"b_2\""), "{msg}");
    assert!(!msg.contains("exactly"), "{msg}");
    let model = Model::from_toml(std::path::Path::new("m.toml"), r#"chain = ["a", "b_2"]"#).unwrap();
    assert_eq!(model.resolve(&trial).unwrap(), [0, 2]);
    // The k-th marker with a repeated label, as the error suggests.
    let model = Model::from_toml(std::path::Path::new("m.toml"), r#"chain = ["a", "b_1"]"#).unwrap();
    assert_eq!(model.resolve(&trial).unwrap(), [0, 1]);
}

#[test]
fn model_toml_errors_name_the_problem() {
    let p = std::path::Path::new("bad.toml");
    assert!(Model::from_toml(p, r#"chain = ["a"]"#).is_err());
    assert!(Model::from_toml(p, r#"chain = ["a", "A"]"#).is_err());
    assert!(Model::from_toml(p, "chain = [\"a\", \"b\"]\nsegments = [\"x\", \"y\"]").is_err());
    assert!(Model::from_toml(p, "chain = [\"a\", \"b\"]\n[aliases]\nq = [\"z\"]").is_err());
    assert!(Model::from_toml(p, "chain = [\"a\", \"b\"]\nbogus = 1").is_err());
    let m =
        Model::from_toml(p, "name = \"leg\"\nchain = [\"rib\", \"hip\", \"knee\"]\n[aliases]\nrib = [\"rib cage\"]")
            .unwrap();
    assert_eq!(m.segments, ["rib_hip", "hip_knee"]);
    assert_eq!(m.joints(), ["hip"]);
}

#[test]
fn plane_fit_recovers_a_tilted_plane() {
    // Points in the plane spanned by x and (0, cos 20°, sin 20°): the fit must find that plane,
    // with up = the tilted y.
    let t = 20f64.to_radians();
    let v = [0.0, t.cos(), t.sin()];
    let mk = |a: f64, b: f64| [a, b * v[1], b * v[2]];
    let markers: Vec<Marker> = (0..3)
        .map(|k| {
            let pts = (0..10).map(|i| mk(i as f64 * 0.1 + k as f64, (i * i) as f64 * 0.01 - k as f64 * 0.3)).collect();
            Marker::from_raw(format!("m{k}"), format!("m{k}"), pts)
        })
        .collect();
    let trial = Trial {
        dims: 3,
        sample_rate_hz: 100.0,
        frame_numbers: (1..=10).collect(),
        start_time_s: 0.0,
        markers,
        source_unit: LengthUnit::Metre,
        analog: None,
        warnings: vec![],
        up_axis: None,
        target_m: None,
    };
    let o = plane::fit_plane(&trial, &[0, 1, 2]).unwrap();
    // The data lie exactly in the plane; 1e-9 allows the Jacobi iteration's rounding.
    for d in 0..3 {
        assert!((o.v[d] - v[d]).abs() < 1e-9, "{o:?}");
    }
    assert!((o.h[0] - 1.0).abs() < 1e-9, "{o:?}");
}

/// Builds a planar chain from absolute segment directions per frame.
fn chain_from_directions(root: &[[f64; 2]], dirs: &[Vec<f64>], lengths: &[f64]) -> Vec<Vec<[f64; 2]>> {
    let n = root.len();
    let mut pts = vec![root.to_vec()];
    for (k, l) in lengths.iter().enumerate() {
        let prev = pts[k].clone();
        pts.push((0..n).map(|i| [prev[i][0] + l * dirs[k][i].cos(), prev[i][1] + l * dirs[k][i].sin()]).collect());
    }
    pts
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// θ equals the true continuous relative rotation for any motion turning less than 180°
    /// between frames, including several full turns; reconstruction is exact for rigid segments.
    #[test]
    fn theta_is_the_true_continuous_rotation(
        start in prop::collection::vec(-10.0f64..10.0, 4),
        steps in prop::collection::vec(prop::collection::vec(-3.0f64..3.0, 4), 2..60),
        lengths in prop::collection::vec(0.05f64..2.0, 4),
    ) {
        let n = steps.len() + 1;
        // Absolute directions ψ_k; relative rotations r_k = ψ_(k+1) − ψ_k change by
        // |Δψ_(k+1) − Δψ_k| which can exceed π, so build from relative steps instead.
        let mut rel = vec![vec![0.0; n]; 3];
        let mut trunk = vec![start[0]; n];
        for (j, r) in rel.iter_mut().enumerate() {
            r[0] = start[j + 1];
        }
        for i in 1..n {
            trunk[i] = trunk[i - 1] + steps[i - 1][0];
            for (j, r) in rel.iter_mut().enumerate() {
                r[i] = r[i - 1] + steps[i - 1][j + 1];
            }
        }
        let mut dirs = vec![trunk.clone()];
        for r in &rel {
            let prev = dirs.last().unwrap().clone();
            dirs.push((0..n).map(|i| prev[i] + r[i]).collect());
        }
        let root: Vec<[f64; 2]> = (0..n).map(|i| [0.1 * i as f64, 1.0 - 0.05 * i as f64]).collect();
        let pts = chain_from_directions(&root, &dirs, &lengths);
        let trial = trial_from_points(&["a", "b", "c", "d", "e"], pts);
        let model = Model::from_toml(std::path::Path::new("m.toml"), r#"chain = ["a", "b", "c", "d", "e"]"#).unwrap();
        let kin = analyze(&trial, &model, &Options::default()).unwrap();
        for (j, joint) in kin.joints.iter().enumerate() {
            for i in 0..n {
                let truth = rel[j][i] - rel[j][0];
                // Coordinates up to ~10 m with lengths down to 5 cm: atan2 of differences of
                // such numbers is good to ~1e-13 rad per frame, summed over < 60 frames.
                prop_assert!((joint.theta_rad[i] - truth).abs() < 1e-9, "joint {j} frame {i}: {} vs {truth}", joint.theta_rad[i]);
            }
        }
        for i in 0..n {
            prop_assert!((kin.root.rotation_rad[i] - (trunk[i] - trunk[0])).abs() < 1e-9);
        }
        let rec = reconstruct(&kin);
        for e in rec.rms_m {
            // Rigid segments: only rounding remains (metres, coordinates of order 10).
            prop_assert!(e < 1e-9, "rms {e}");
        }
    }
}

fn one_frame(names: &[&str]) -> Trial {
    let pts = names.iter().enumerate().map(|(k, _)| vec![[k as f64 * 0.1, k as f64 * 0.2]]).collect();
    trial_from_points(names, pts)
}

#[test]
fn both_sides_in_the_file_never_mix() {
    // The case that was analysed as LHIP → LSHO → LELB → RWRI → RFIN.
    let trial = one_frame(&["LHIP", "RHIP", "LSHO", "RSHO", "LELB", "RELB", "RWRI", "RFIN"]);
    let r = Model::arm5().resolve_side(&trial, None).unwrap();
    assert_eq!(r.side, Some(Side::Right));
    let labels: Vec<&str> = r.indices.iter().map(|&k| trial.markers[k].label.as_str()).collect();
    assert_eq!(labels, ["RHIP", "RSHO", "RELB", "RWRI", "RFIN"]);
    // Asking for the left side, which lacks a wrist, says so.
    let err = Model::arm5().resolve_side(&trial, Some(Side::Left)).unwrap_err();
    assert!(matches!(err, ModelError::SideIncomplete { ref marker, .. } if marker == "wrist"), "{err}");

    // Both sides complete: an error listing both chains, with the hint.
    let trial = one_frame(&[
        "L_Hip",
        "R_Hip",
        "l_shoulder",
        "r_shoulder",
        "LeftElbow",
        "RightElbow",
        "wrist.L",
        "wrist.R",
        "LFIN",
        "RFIN",
    ]);
    let err = Model::arm5().resolve_side(&trial, None).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, ModelError::BothSides { .. }), "{msg}");
    assert!(msg.contains("L_Hip → l_shoulder → LeftElbow → wrist.L → LFIN"), "{msg}");
    assert!(msg.contains("R_Hip → r_shoulder → RightElbow → wrist.R → RFIN"), "{msg}");
    assert!(msg.contains("--side left|right"), "{msg}");
    let r = Model::arm5().resolve_side(&trial, Some(Side::Left)).unwrap();
    let labels: Vec<&str> = r.indices.iter().map(|&k| trial.markers[k].label.as_str()).collect();
    assert_eq!(labels, ["L_Hip", "l_shoulder", "LeftElbow", "wrist.L", "LFIN"]);

    // A midline root with one side's arm.
    let trial = one_frame(&["Sacrum", "RSHO", "RELB", "RWRI", "RFIN"]);
    let model = Model::from_toml(
        std::path::Path::new("m.toml"),
        "chain = [\"hip\", \"shoulder\", \"elbow\", \"wrist\", \"finger\"]\n[aliases]\nhip = [\"sacrum\"]\nshoulder = [\"sho\"]\nelbow = [\"elb\"]\nwrist = [\"wri\"]\nfinger = [\"fin\"]",
    )
    .unwrap();
    let r = model.resolve_side(&trial, None).unwrap();
    assert_eq!((r.indices.as_slice(), r.side), (&[0, 1, 2, 3, 4][..], Some(Side::Right)));
}

/// An independent statement of the clinical angle from the paper's α, in degrees: the issue's
/// `180° − α` for a straight joint flexing clockwise, wrapped into (−180°, 180°].
fn clinical_reference_deg(alpha_deg: f64, straight: bool, clockwise: bool) -> f64 {
    let ccw = if straight { alpha_deg - 180.0 } else { alpha_deg };
    let v = if clockwise { -ccw } else { ccw };
    let mut w = v % 360.0;
    if w <= -180.0 {
        w += 360.0;
    }
    if w > 180.0 {
        w -= 360.0;
    }
    w
}

#[test]
fn clinical_angle_matches_the_stated_rule() {
    let rules = [
        (Clinical { neutral: Neutral::Straight, flexion: Turn::Clockwise }, true, true),
        (Clinical { neutral: Neutral::Straight, flexion: Turn::Counterclockwise }, true, false),
        (Clinical { neutral: Neutral::Aligned, flexion: Turn::Counterclockwise }, false, false),
        (Clinical { neutral: Neutral::Aligned, flexion: Turn::Clockwise }, false, true),
    ];
    for k in 0..=3600 {
        let a = -180.0 + 0.1 * k as f64 + 1e-7;
        if a > 180.0 {
            continue;
        }
        for (rule, straight, cw) in rules {
            let got = rule.angle_rad(a.to_radians()).to_degrees();
            let want = clinical_reference_deg(a, straight, cw);
            // Degrees ↔ radians round trips lose a few ulps of 180°: 1e-9° is far above that.
            let d = (got - want + 540.0) % 360.0 - 180.0;
            assert!(d.abs() < 1e-9, "α {a}: {got} vs {want} ({rule:?})");
        }
    }
}

#[test]
fn clinical_angle_is_continuous_through_full_extension_and_alpha_is_not() {
    // A knee (thigh straight down, shank swinging through straight) seen with the walk to the
    // right: the shank turns clockwise as the knee flexes.
    let n = 41;
    let mut hip = Vec::new();
    let mut knee = Vec::new();
    let mut ankle = Vec::new();
    for i in 0..n {
        let flex = (-10.0 + i as f64) * 1f64.to_radians(); // −10° (hyperextended) … 30°
        hip.push([0.0, 1.0]);
        knee.push([0.0, 0.5]);
        // Down is −90°; flexion turns the shank clockwise (toward −x).
        let dir = -std::f64::consts::FRAC_PI_2 - flex;
        ankle.push([0.4 * dir.cos(), 0.5 + 0.4 * dir.sin()]);
    }
    let trial = trial_from_points(&["hip", "knee", "ankle"], vec![hip, knee, ankle]);
    let model = Model::from_toml(std::path::Path::new("leg.toml"), r#"chain = ["hip", "knee", "ankle"]"#).unwrap();
    let kin = analyze(&trial, &model, &Options::default()).unwrap();
    let j = &kin.joints[0];
    let alpha_jump = j.alpha_rad.windows(2).map(|w| (w[1] - w[0]).abs()).fold(0.0, f64::max);
    assert!(alpha_jump > 6.0, "α should wrap through ±180° here: {alpha_jump}");
    for (i, f) in j.flexion_rad.iter().enumerate() {
        let want = (-10.0 + i as f64).to_radians();
        // Built from cos/sin of the angle: 1e-12 rad is far above their rounding.
        assert!((f - want).abs() < 1e-12, "frame {i}: {f} vs {want}");
    }
    // The shank's absolute angle: −90° − flexion, continuous.
    for (i, a) in kin.segments[1].angle_rad.iter().enumerate() {
        let want = (-90.0 - (-10.0 + i as f64)).to_radians();
        assert!((a - want).abs() < 1e-12, "frame {i}: {a} vs {want}");
    }
}

#[test]
fn segment_angle_is_unwrapped_counterclockwise_from_plus_x() {
    // A segment spinning counterclockwise through two turns in 100 frames.
    let n = 100;
    let a: Vec<[f64; 2]> = vec![[0.0, 0.0]; n];
    let b: Vec<[f64; 2]> = (0..n)
        .map(|i| {
            let t = 4.0 * std::f64::consts::PI * i as f64 / n as f64 + 0.1;
            [t.cos(), t.sin()]
        })
        .collect();
    let trial = trial_from_points(&["a", "b"], vec![a, b]);
    let model = Model::from_toml(std::path::Path::new("m.toml"), r#"chain = ["a", "b"]"#).unwrap();
    let kin = analyze(&trial, &model, &Options::default()).unwrap();
    for (i, got) in kin.segments[0].angle_rad.iter().enumerate() {
        let want = 4.0 * std::f64::consts::PI * i as f64 / n as f64 + 0.1;
        // atan2 of cos/sin: a few ulps; 1e-12 rad is generous.
        assert!((got - want).abs() < 1e-12, "frame {i}: {got} vs {want}");
    }
}

/// A 3-D trial: a walker along −x (Z up) whose leg lies in the x,z plane, with sway in y.
fn walker(up: Option<SignedAxis>) -> Trial {
    let n = 100;
    let mut hip = Vec::new();
    let mut knee = Vec::new();
    let mut ankle = Vec::new();
    for i in 0..n {
        let x = 2.0 - 0.03 * i as f64; // 3 m along −x
        let y = 0.02 * (i as f64 * 0.3).sin();
        let swing = 0.4 * (i as f64 * 0.2).sin();
        hip.push([x, y, 0.9]);
        knee.push([x + 0.45 * swing.sin(), y, 0.9 - 0.45 * swing.cos()]);
        ankle.push([
            x + 0.45 * swing.sin() + 0.4 * (swing * 0.5).sin(),
            y,
            0.9 - 0.45 * swing.cos() - 0.4 * (swing * 0.5).cos(),
        ]);
    }
    let markers = ["hip", "knee", "ankle"]
        .iter()
        .zip([hip, knee, ankle])
        .map(|(name, p)| Marker::from_raw(*name, *name, p))
        .collect();
    let mut t = Trial::new(3, 100.0, (1..=n as i64).collect(), 0.0, markers, LengthUnit::Metre).unwrap();
    t.up_axis = up.map(|a| (a, "test".to_string()));
    t
}

#[test]
fn auto_plane_takes_up_from_the_file_and_right_from_the_walk() {
    let trial = walker(Some(SignedAxis::Z));
    let model = Model::from_toml(std::path::Path::new("leg.toml"), r#"chain = ["hip", "knee", "ankle"]"#).unwrap();
    let kin = analyze(&trial, &model, &Options::default()).unwrap();
    assert_eq!(kin.orientation.v, [0.0, 0.0, 1.0]);
    assert_eq!(kin.orientation.h, [-1.0, 0.0, 0.0]);
    assert!(kin.plane_rule.contains("travels 2.97 m along -x"), "{}", kin.plane_rule);
    for s in &kin.segments {
        let (mean, sd) = s.length_stats_m();
        assert!(sd / mean < 1e-12, "{}: {mean} ± {sd}", s.name);
    }
    assert!(kin.warnings.is_empty(), "{:?}", kin.warnings);
    // x,y on these Z-up data: the thigh's length is not constant, and a warning says so.
    let xy = Options { plane: PlaneSpec::Axes { h: SignedAxis::X, v: SignedAxis::Y }, ..Options::default() };
    let kin = analyze(&trial, &model, &xy).unwrap();
    assert!(
        kin.warnings.iter().any(|w| w.contains("segment hip_knee") && w.contains("wrong plane")),
        "{:?}",
        kin.warnings
    );
}

/// Regression: public functions panicked on programmatic input: `analyze` on a Trial that fails
/// `check()`, `forward` with fewer angles than joints, `resolve` on a hand-built model with
/// short alias lists.
#[test]
fn library_functions_return_errors_on_inconsistent_input() {
    let mut t =
        trial_from_points(&["a", "b", "c"], vec![vec![[0.0, 0.0]; 3], vec![[1.0, 0.0]; 3], vec![[1.0, 1.0]; 2]]);
    let model = Model::from_toml(std::path::Path::new("m.toml"), r#"chain = ["a", "b", "c"]"#).unwrap();
    assert!(matches!(analyze(&t, &model, &Options::default()), Err(KinematicsError::Trial(_))));
    t.markers[2].positions_m.push([1.0, 1.0, 0.0]);
    t.markers[2].provenance.push(kinanim_core::Provenance::Raw);
    assert!(analyze(&t, &model, &Options::default()).is_ok());
    let pts = forward([0.0, 0.0], 0.0, &[], &[1.0, 1.0, 1.0]);
    assert_eq!(pts.len(), 4);
    assert!(pts[3][0].is_nan(), "a missing angle gives NaN, not a panic");
    let short = Model { aliases: vec![], ..model.clone() };
    assert_eq!(short.resolve(&t).unwrap(), [0, 1, 2]);
    let broken = Model { segments: vec![], ..model };
    assert!(matches!(analyze(&t, &broken, &Options::default()), Err(KinematicsError::ShortChain { .. })));
}

/// Regressions: TOML errors came squashed onto one line with their source snippet and caret;
/// a marker with no aliases was reported as "(or one of [])".
#[test]
fn model_errors_read_cleanly() {
    let err = Model::from_toml(std::path::Path::new("bad.toml"), "chain = [\"a\", \"b\"\nfoo").unwrap_err();
    let msg = err.to_string();
    assert!(msg.starts_with("bad.toml: TOML parse error at line 2, column 1: "), "{msg}");
    assert!(!msg.contains('|') && !msg.contains('^') && !msg.contains('\n'), "{msg}");
    let model = Model::from_toml(std::path::Path::new("m.toml"), r#"chain = ["a", "b"]"#).unwrap();
    let trial = one_frame(&["x", "y"]);
    let msg = model.resolve(&trial).unwrap_err().to_string();
    assert!(msg.contains("needs marker \"a\"; the file has") && !msg.contains("one of []"), "{msg}");
}

#[test]
fn wrap_pi_gives_the_general_formulas_bits_inside_its_shortcut_and_its_floor() {
    // The general formula with the standard library's floor, as wrap_pi was before its
    // shortcut for |a| < 3 and its inline floor.
    let general = |a: f64| {
        let w = a - 2.0 * PI * ((a + PI) / (2.0 * PI)).floor();
        if w <= -PI {
            w + 2.0 * PI
        } else if w > PI {
            w - 2.0 * PI
        } else {
            w
        }
    };
    let mut a = -40.0f64;
    while a < 40.0 {
        for x in [a, a + 1e-15, a - 1e-15, PI, -PI, 3.0, -3.0, 3.0 - 4.5e-16, 1e17, -1e300] {
            assert_eq!(model::wrap_pi(x).to_bits(), general(x).to_bits(), "wrap_pi({x})");
        }
        a += 0.001_234_567;
    }
    assert!(model::wrap_pi(f64::NAN).is_nan());
}
