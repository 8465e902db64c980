//! The pipeline's API called directly, as the program, the tests and a Python user call it: on
//! real files by others and on the built-in session against its truth.

use std::path::{Path, PathBuf};

use kinanim_pipeline::{analyze_file, AnalyzeSettings, InputError};

fn shared(test: &str) -> Option<PathBuf> {
    kinanim_testkit::testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), test)
}

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("pipeline_api").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A real gait C3D (BMClab, Z up, walking along −x): the plane comes from the data and the
/// thigh's length is steady, with a right-leg model given as a file.
#[test]
fn analyze_file_on_a_real_c3d() {
    let Some(s) = shared("analyze_file_on_a_real_c3d") else { return };
    let dir = scratch("c3d");
    let model = dir.join("leg.toml");
    std::fs::write(
        &model,
        "name = \"leg\"\nchain = [\"RASI\", \"RKNE_1\", \"RANK_1\", \"RTOE\"]\nsegments = [\"thigh\", \"shank\", \"foot\"]\n",
    )
    .unwrap();
    let settings = AnalyzeSettings {
        model: kinanim_kinematics::Model::load(model.to_str().unwrap()).unwrap(),
        auto_model: false,
        ..Default::default()
    };
    let a = analyze_file(&s.join("data/c3d/BMClab_Gait.c3d"), &settings).unwrap();
    assert_eq!(kinanim_kinematics::plane::axes_name(&a.chain.orientation()).as_deref(), Some("-x,z"));
    let (mean, sd) = a.summary.segments[0].length_m;
    // The summary is the kept series' (computed apart, a block of frames at a time).
    assert_eq!((mean, sd), a.kinematics().unwrap().segments[0].length_stats_m());
    // A real marker set: the ASIS-to-knee distance varies by a few per cent (measured 2.5 %).
    assert!(sd / mean < 0.05, "{mean} {sd}");
    // No ball, no release, no target: a gait trial is not a throw.
    assert!(a.release.is_none());
    let json = serde_json::to_value(a.report()).unwrap();
    assert!(json.get("release").is_none_or(|r| r.is_null()), "{json}");

    // Reading and cleaning only the model's markers (as `analyze` does) changes nothing of
    // the chain's kinematics, filtered at 6 Hz with gaps filled; the file's markers are still
    // listed, and the filter reports the chain's alone.
    let cleaning = kinanim_signal::trial::Cleaning {
        cutoff: kinanim_signal::trial::Cutoff::Hz(6.0),
        max_gap_frames: 10,
        ..Default::default()
    };
    let whole = AnalyzeSettings { cleaning, ..settings.clone() };
    let some = AnalyzeSettings { model_markers_only: true, ..whole.clone() };
    let path = s.join("data/c3d/BMClab_Gait.c3d");
    let (a, b) = (analyze_file(&path, &whole).unwrap(), analyze_file(&path, &some).unwrap());
    assert_eq!(b.trial.markers.len(), 4);
    assert_eq!(a.file_markers, b.file_markers);
    assert_eq!(a.file_markers.len(), a.trial.markers.len());
    let (ja, jb) = (serde_json::to_value(a.report()).unwrap(), serde_json::to_value(b.report()).unwrap());
    for key in ["segments", "joints", "root", "plane", "reconstruction_rms_m", "markers", "chain_labels"] {
        assert_eq!(ja[key], jb[key], "{key}");
    }
    let cutoffs = jb["filter"]["cutoffs_hz"].as_object().unwrap();
    assert_eq!(cutoffs.len(), 4, "{cutoffs:?}");
    assert!(ja["filter"]["cutoffs_hz"].as_object().unwrap().len() > 30);
}

/// The built-in session in memory: the release instant and speed within the bounds of
/// the truth, in input order, and the session's coordination from the library alone.
#[test]
fn the_built_in_session_through_the_library() {
    let spec = kinanim_synth::SessionSpec { trials: 30, ..Default::default() };
    let (throws, _) = kinanim_synth::session(&spec);
    let analyses = kinanim_pipeline::session::analyze_throws(&throws, &AnalyzeSettings::default()).unwrap();
    assert_eq!(analyses.len(), 30);
    for (a, t) in analyses.iter().zip(&throws) {
        assert_eq!(a.path, Path::new(&t.truth.file), "input order");
        let r = a.release.as_ref().unwrap();
        // 3 mm digitizing noise, unfiltered: the fit estimator's release speed within 0.1 m/s.
        assert!((r.state.speed_m_per_s() - t.truth.release_speed_m_per_s).abs() < 0.1);
    }
    let rows = kinanim_pipeline::session::session_rows(&analyses, 30).unwrap();
    let options = kinanim_coord::CoordOptions { permutations: 200, bootstrap: 0, ..Default::default() };
    let (blocks, skipped) = kinanim_pipeline::session::coordinate(&rows, &options).unwrap();
    assert_eq!((blocks.len(), skipped.len()), (1, 0));
    assert!(blocks[0].icrv.exact_index.is_finite());
    let view = kinanim_pipeline::view::session_view(&analyses, 30).unwrap();
    assert_eq!(view.trials[0].character.name, "trial_001");
}

/// A batch keeps its input order and sets a bad file aside with its error; its summary lists
/// both in order.
#[test]
fn a_batch_sets_bad_files_aside_in_order() {
    let dir = scratch("batch");
    kinanim_pipeline::demo::write_session(&kinanim_synth::SessionSpec { trials: 2, ..Default::default() }, &dir)
        .unwrap();
    std::fs::write(dir.join("trial_000.csv"), "not,a\ntrial\n").unwrap();
    let files = kinanim_pipeline::inputs::expand_inputs(&[dir.clone()]).unwrap();
    let names: Vec<_> = files.iter().map(|f| f.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["trial_000.csv", "trial_001.csv", "trial_002.csv"]);
    let batch = kinanim_pipeline::batch::analyze_batch(files, &AnalyzeSettings::default(), &|| {}).unwrap();
    assert_eq!((batch.analyses.len(), batch.failures.len()), (2, 1));
    assert!(matches!(batch.outcome(), Err(InputError::Batch { failed: 1, total: 3 })));
    let csv = kinanim_pipeline::batch::summary_csv(&batch);
    let status: Vec<&str> = csv.lines().skip(2).map(|l| l.split(',').nth(1).unwrap()).collect();
    assert_eq!(status, ["error", "ok", "ok"]);
}

/// Output names: colliding stems from two folders go in subfolders, from one folder keep their
/// extension; an output that is an input is refused before anything is written.
#[test]
fn output_names_and_the_input_guard() {
    use kinanim_pipeline::inputs::{check_outputs, output_names};
    let files =
        [PathBuf::from("/data/d1/trial.csv"), PathBuf::from("/data/d2/trial.csv"), PathBuf::from("/data/d2/trial.trc")];
    let names: Vec<String> = output_names(&files).iter().map(|p| p.to_string_lossy().replace('\\', "/")).collect();
    assert_eq!(names, ["d1/trial", "d2/trial.csv", "d2/trial.trc"]);
    let dir = scratch("guard");
    let input = dir.join("t.csv");
    std::fs::write(&input, "x").unwrap();
    let e = check_outputs(std::slice::from_ref(&input), "arm5", &[(input.clone(), "the export".into())]).unwrap_err();
    assert!(matches!(e, InputError::Output(kinanim_io::WriteError::WouldOverwriteInput { .. })), "{e}");
}

/// `filter`'s column smoothing from the library: Pezzack's bar by GCV, against the measured
/// acceleration in the file (the figure the README states).
#[test]
fn column_filter_on_pezzack() {
    let Some(s) = shared("column_filter_on_pezzack") else { return };
    let options = kinanim_pipeline::column::ColumnOptions {
        column: "Noisy".into(),
        time_column: None,
        rate_hz: None,
        cutoff: kinanim_signal::trial::Cutoff::Gcv,
        convention: kinanim_signal::Convention::Winter,
        compare_acceleration: Some("Accel".into()),
    };
    let r = kinanim_pipeline::column::filter_column(&s.join("data/text/Pezzack.txt"), &options).unwrap();
    // The time column's 9-digit rate against 1/0.0201: 1e-4 rad/s² (see tests/data_people_bring.rs).
    assert!((r.json.acceleration_rms_error.unwrap() - 4.3712).abs() < 1e-4, "{:?}", r.json);
    assert_eq!(r.csv().lines().count(), 2 + 142);
    let bad = kinanim_pipeline::column::ColumnOptions { column: "Nope".into(), ..options };
    let e = kinanim_pipeline::column::filter_column(&s.join("data/text/Pezzack.txt"), &bad).unwrap_err();
    assert!(e.to_string().contains("Pezzack.txt") && e.to_string().contains("Nope"), "{e}");
}

/// Exports built in memory, named as the batch names its outputs.
#[test]
fn exports_are_built_before_anything_is_written() {
    let dir = scratch("export");
    kinanim_pipeline::demo::write_session(&kinanim_synth::SessionSpec { trials: 2, ..Default::default() }, &dir)
        .unwrap();
    let files = kinanim_pipeline::inputs::expand_inputs(&[dir.clone()]).unwrap();
    let batch = kinanim_pipeline::batch::analyze_batch(files, &AnalyzeSettings::default(), &|| {}).unwrap();
    let out = dir.join("out");
    let options = kinanim_pipeline::export::ExportOptions {
        format: kinanim_pipeline::export::ExportFormat::Bvh,
        layout: kinanim_export::gltf::Layout::Overlay,
        markers: false,
        out: Some(out.clone()),
    };
    let e = kinanim_pipeline::export::build_exports(&batch, &options).unwrap();
    let names: Vec<_> = e.files.iter().map(|(p, _)| p.strip_prefix(&out).unwrap().to_path_buf()).collect();
    assert_eq!(names, [PathBuf::from("trial_001.bvh"), PathBuf::from("trial_002.bvh")]);
    assert!(e.files.iter().all(|(_, b)| b.starts_with(b"HIERARCHY")));
    assert!(!out.exists(), "nothing written");
}
