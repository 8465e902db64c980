//! Same input, same bytes, at any number of threads: a long 3-D trial (long enough that the C3D
//! decoding, the filtering and the angle pass all share their work over threads) analysed with
//! `KINANIM_THREADS` 1, 2 and 3 prints the same JSON, and its chain's kinematics are those of a
//! read of every marker (the 40-marker file read for the model's five alone).
//! Every copy of the vector loops prints the same bytes too.

use std::path::PathBuf;
use std::process::Command;

use kinanim_core::{LengthUnit, Marker, Trial};

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("same_bytes").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// 70 000 frames at 200 Hz of an arm swinging in a tilted plane with 35 other markers, a few
/// gaps, in millimetres: 45 MB of C3D floats.
fn long_trial() -> Trial {
    arm_trial(70_000)
}

/// `frames` frames of that arm (its gaps from frame 1000 on, every 9000 frames).
fn arm_trial(frames: usize) -> Trial {
    let names: Vec<String> = ["hip", "shoulder", "elbow", "wrist", "finger"]
        .iter()
        .map(|s| s.to_string())
        .chain((5..40).map(|k| format!("extra{k}")))
        .collect();
    let mut cols: Vec<Vec<[f64; 3]>> = vec![Vec::with_capacity(frames); names.len()];
    for i in 0..frames {
        let t = i as f64 / 200.0;
        let s = (t * 2.1).sin();
        let dirs = [1.5, -1.4 + 1.1 * s, -1.2 + 1.3 * s, -1.0 + 1.4 * s];
        let lengths = [0.5, 0.3, 0.25, 0.18];
        let mut p = [0.02 * (t * 0.3).sin(), 0.9, 0.05 * (t * 0.7).cos()];
        cols[0].push(p);
        for (k, (d, l)) in dirs.iter().zip(lengths).enumerate() {
            p = [p[0] + l * d.cos(), p[1] + l * d.sin(), p[2] + 0.1 * l * d.sin()];
            cols[k + 1].push(p);
        }
        for (k, col) in cols.iter_mut().enumerate().skip(5) {
            col.push([k as f64 * 0.01, (t + k as f64).sin(), 0.3]);
        }
    }
    for (k, col) in cols.iter_mut().enumerate() {
        for i in (1000 + 37 * k..frames).step_by(9000).take(3) {
            for p in &mut col[i..i + 4] {
                *p = [f64::NAN; 3];
            }
        }
    }
    Trial {
        dims: 3,
        sample_rate_hz: 200.0,
        frame_numbers: (1..=frames as i64).collect(),
        start_time_s: 0.0,
        markers: cols.into_iter().zip(&names).map(|(c, n)| Marker::from_raw(n.as_str(), n.as_str(), c)).collect(),
        source_unit: LengthUnit::Millimetre,
        analog: None,
        warnings: vec![],
        up_axis: None,
        target_m: None,
    }
}

/// Every copy of the vector loops (`KINANIM_SIMD` none, avx2, avx512: as wide as the processor
/// allows) prints the same bytes: the long trial filtered at 6 Hz (the filters, the angle pass,
/// atan2), a shorter one and a real gait recording through the residual analysis.
#[test]
fn every_vector_width_prints_the_same_bytes() {
    let dir = scratch("widths");
    let long = dir.join("long.c3d");
    kinanim_io::write_trial(&long, &long_trial()).unwrap();
    let shared = kinanim_testkit::testdata::shared_or_skip(
        env!("CARGO_MANIFEST_DIR"),
        "every_vector_width_prints_the_same_bytes",
    );
    let leg = dir.join("leg.toml");
    std::fs::write(&leg, "name = \"leg\"\nchain = [\"RASI\", \"RKNE_1\", \"RANK_1\", \"RTOE\"]\n").unwrap();
    // The residual analysis on a shorter arm (it tries up to 90 filters a coordinate; its
    // thread counts are kinanim-signal's tests/auto_cutoff.rs).
    let short = dir.join("short.c3d");
    kinanim_io::write_trial(&short, &arm_trial(12_000)).unwrap();
    let mut runs: Vec<Vec<String>> = vec![
        ["analyze", "--json", "--filter", "6", "--max-gap", "5", long.to_str().unwrap()].map(String::from).to_vec(),
        ["analyze", "--json", "--filter", "auto", "--max-gap", "5", short.to_str().unwrap()].map(String::from).to_vec(),
    ];
    if let Some(shared) = &shared {
        let gait = shared.join("data/c3d/BMClab_Gait.c3d");
        runs.push(
            ["analyze", "--json", "--filter", "auto", "--model", leg.to_str().unwrap(), gait.to_str().unwrap()]
                .map(String::from)
                .to_vec(),
        );
    }
    for args in &runs {
        let run = |cap: &str| {
            let o = Command::new(env!("CARGO_BIN_EXE_kinanim")).args(args).env("KINANIM_SIMD", cap).output().unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            o.stdout
        };
        let baseline = run("none");
        for cap in ["avx2", "avx512"] {
            assert!(run(cap) == baseline, "KINANIM_SIMD={cap} printed other bytes than none: {args:?}");
        }
    }
}

#[test]
fn a_long_trial_gives_the_same_json_at_any_thread_count() {
    let dir = scratch("threads");
    let path = dir.join("long.c3d");
    kinanim_io::write_trial(&path, &long_trial()).unwrap();
    let run = |threads: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_kinanim"))
            .args(["analyze", "--json", "--filter", "6", "--max-gap", "5"])
            .arg(&path)
            .env("KINANIM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        o.stdout
    };
    let one = run("1");
    for threads in ["2", "3"] {
        assert!(run(threads) == one, "KINANIM_THREADS={threads} printed other bytes than 1");
    }
    // Reading the model's markers alone changed nothing of what is reported: the library's
    // analysis of a read of every marker gives the same segments, joints and root.
    let v: serde_json::Value = serde_json::from_slice(&one).unwrap();
    assert_eq!(v["markers"].as_array().unwrap().len(), 40);
    let settings = kinanim_pipeline::AnalyzeSettings {
        cleaning: kinanim_signal::trial::Cleaning {
            cutoff: kinanim_signal::trial::Cutoff::Hz(6.0),
            max_gap_frames: 5,
            ..Default::default()
        },
        ..Default::default()
    };
    let whole = kinanim_pipeline::analyze_file(&path, &settings).unwrap();
    assert_eq!(whole.trial.markers.len(), 40);
    let w = serde_json::to_value(whole.report()).unwrap();
    for key in ["segments", "joints", "root", "plane", "reconstruction_rms_m"] {
        assert!(w[key] == v[key], "{key} differs between the whole read and the model's markers");
    }
}
