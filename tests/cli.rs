//! The binary end to end: demo, analyze, convert, synth, and the catalogue of bad input.

mod common;
use common::{kinanim, stderr};
use std::path::PathBuf;
use std::process::{Command, Output};

use serde_json::Value;

fn scratch(name: &str) -> PathBuf {
    common::scratch("cli", name)
}

fn shared() -> Option<PathBuf> {
    kinanim_testkit::testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), "cli")
}

#[test]
fn demo_writes_the_session_kinematics_and_summary() {
    let dir = scratch("demo");
    let out = dir.join("out");
    let o = kinanim(&["demo", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("150 underhand throws"), "{text}");
    assert!(text.contains("wrote:"));
    assert!(out.join("session/trial_150.csv").is_file());
    assert!(out.join("session/truth.json").is_file());
    assert!(out.join("kinematics/trial_001.json").is_file());
    assert!(out.join("kinematics/trial_001.angles.csv").is_file());
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    assert_eq!(summary.lines().count(), 152);
}

#[test]
fn synth_is_byte_identical_for_the_same_seed() {
    let dir = scratch("synth_seed");
    let (a, b) = (dir.join("a"), dir.join("b"));
    for d in [&a, &b] {
        let o = kinanim(&["synth", "--trials", "3", "--seed", "7", "--out", d.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    for f in ["trial_001.csv", "trial_003.csv", "truth.json"] {
        assert_eq!(std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap(), "{f}");
    }
}

#[test]
fn analyze_json_has_the_documented_fields_and_matches_truth_on_noiseless_data() {
    let dir = scratch("analyze_json");
    let o = kinanim(&["synth", "--trials", "2", "--noise-mm", "0", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = kinanim(&["analyze", "--json", dir.join("trial_002.csv").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let truth: Value = serde_json::from_slice(&std::fs::read(dir.join("truth.json")).unwrap()).unwrap();
    let t = &truth["trials"][1];
    assert_eq!(v["frames"], 72);
    assert_eq!(v["sample_rate_hz"], 30.0);
    assert_eq!(v["markers"].as_array().unwrap().len(), 6);
    assert_eq!(v["segments"].as_array().unwrap().len(), 4);
    assert_eq!(v["segments"][1]["name"], "upper_arm");
    let len = v["segments"][1]["length_mean_m"].as_f64().unwrap();
    // The CSV holds shortest round-trip decimals, so the read-back is exact and only the
    // length arithmetic rounds.
    assert!((len - t["segment_lengths_m"][1].as_f64().unwrap()).abs() < 1e-12);
    assert!(v["segments"][1]["length_sd_m"].as_f64().unwrap() < 1e-12);
    let joints = v["joints"].as_array().unwrap();
    assert_eq!(joints.iter().map(|j| j["name"].as_str().unwrap()).collect::<Vec<_>>(), ["shoulder", "elbow", "wrist"]);
    for (j, jt) in joints.iter().zip(t["joints"].as_array().unwrap()) {
        for (a, b) in j["theta_deg"].as_array().unwrap().iter().zip(jt["theta_deg"].as_array().unwrap()) {
            // 1e-9°: see the synth crate's noiseless test; JSON keeps every digit.
            assert!((a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-9);
        }
    }
    assert_eq!(v["root"]["marker"], "hip");
    assert_eq!(v["root"]["translation_m"][0], serde_json::json!([0.0, 0.0]));
    assert_eq!(v["root"]["rotation_deg"].as_array().unwrap().len(), 72);
    assert!(v["reconstruction_rms_m"]["finger"].as_f64().unwrap() < 1e-9);

    // Several files: an array.
    let o = kinanim(&["analyze", "--json", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 2);
}

#[test]
fn analyze_out_writes_json_and_angles_csv() {
    let dir = scratch("analyze_out");
    let o = kinanim(&["synth", "--trials", "1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let out = dir.join("k");
    let o = kinanim(&["analyze", dir.join("trial_001.csv").to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("trial_001.angles.csv")).unwrap();
    assert!(
        csv.starts_with("# kinanim angles\nframe,time_s,shoulder_alpha_deg,shoulder_theta_deg,shoulder_flexion_deg,")
    );
    assert!(csv
        .lines()
        .nth(1)
        .unwrap()
        .contains(",trunk_angle_deg,upper_arm_angle_deg,forearm_angle_deg,hand_angle_deg,root_dx_m"));
    assert_eq!(csv.lines().count(), 74);
    assert!(out.join("trial_001.json").is_file());
}

#[test]
fn winter_leg_with_a_toml_model_and_c3d_convert() {
    let Some(shared) = shared() else { return };
    let dir = scratch("winter");
    let model = dir.join("leg.toml");
    std::fs::write(
        &model,
        "name = \"winter_leg\"\nchain = [\"rib\", \"hip\", \"knee\", \"ankle\", \"toe\"]\nsegments = [\"trunk\", \"thigh\", \"leg\", \"foot\"]\n[aliases]\nrib = [\"rib cage\"]\nhip = [\"right hip\"]\nknee = [\"right knee\"]\nankle = [\"right ankle\"]\ntoe = [\"right toe\"]\n",
    )
    .unwrap();
    let winter = shared.join("data/text/WinterTableA1.txt");
    let o = kinanim(&["analyze", "--json", "--model", model.to_str().unwrap(), winter.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"], 106);
    assert_eq!(v["sample_rate_hz"], 69.9);
    assert_eq!(v["joints"].as_array().unwrap().len(), 3);
    // Thigh length (hip to knee): about 0.31–0.32 m in Winter's subject.
    let thigh = v["segments"][1]["length_mean_m"].as_f64().unwrap();
    assert!((0.28..0.36).contains(&thigh), "{thigh}");

    let c3d = shared.join("data/c3d/c3dorg_sample_01_Eb015pi.c3d");
    let csv = dir.join("eb015.csv");
    let o = kinanim(&["convert", c3d.to_str().unwrap(), csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 2 + 450);
}

/// Each bad input: exit code 2, one line on stderr naming the file, nothing written.
fn assert_rejected(name: &str, file_name: &str, contents: &[u8], extra: &[&str], expect: &str) {
    let dir = scratch(&format!("bad_{name}"));
    let file = dir.join(file_name);
    std::fs::write(&file, contents).unwrap();
    let out = dir.join("out");
    let mut args = vec!["analyze", file.to_str().unwrap(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = kinanim(&args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.contains("warning")).collect();
    assert_eq!(lines.len(), 1, "{name}: {err}");
    assert!(lines[0].contains(file_name), "{name}: {err}");
    assert!(lines[0].contains(expect), "{name}: expected {expect:?} in {err}");
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(), "{name}: output written");
}

#[test]
fn bad_input_catalogue() {
    let hdr = "frame,time_s,hip_x,hip_y,shoulder_x,shoulder_y,elbow_x,elbow_y,wrist_x,wrist_y,finger_x,finger_y\n";
    let row = |f: usize, t: f64| format!("{f},{t},0,1,0,1.5,0.1,1.2,0.2,1,0.3,0.9\n");
    assert_rejected("empty", "empty.csv", b"", &[], "empty");
    assert_rejected("header_only", "header.csv", hdr.as_bytes(), &[], "no data");
    let ragged = format!("{hdr}{}1,0.1,0,1\n", row(0, 0.0));
    assert_rejected("ragged", "ragged.csv", ragged.as_bytes(), &[], ":3");
    let text = format!("{hdr}{}", row(0, 0.0).replace("0.3", "abc"));
    assert_rejected("text_cell", "text.csv", text.as_bytes(), &[], "abc");
    let dup = "frame,time_s,hip_x,hip_y,hip_x,hip_y\n0,0,1,1,1,1\n".to_string();
    assert_rejected("repeated_name", "dup.csv", dup.as_bytes(), &[], "hip");
    let missing = "frame,time_s,hip_x,hip_y,knee_x,knee_y\n0,0,1,1,1,0.5\n1,0.1,1,1,1,0.5\n";
    assert_rejected("missing_marker", "nomarker.csv", missing.as_bytes(), &[], "shoulder");
    let back = format!("{hdr}{}{}{}", row(0, 0.0), row(1, 0.1), row(2, 0.05));
    assert_rejected("time_backwards", "back.csv", back.as_bytes(), &[], "backwards");
    assert_rejected("corrupt_c3d", "bad.c3d", &[0x02, 0x50, 1, 2, 3], &[], "byte");
    let coincident = format!("{hdr}0,0,0,1,0,1,0.1,1.2,0.2,1,0.3,0.9\n1,0.1,0,1,0,1,0.1,1.2,0.2,1,0.3,0.9\n");
    assert_rejected("coincident_everywhere", "coincident.csv", coincident.as_bytes(), &[], "coincident");
}

#[test]
fn truncated_real_c3d_is_rejected_with_an_offset() {
    let Some(shared) = shared() else { return };
    let bytes = std::fs::read(shared.join("data/c3d/c3dorg_sample_03_gait-raw.c3d")).unwrap();
    assert_rejected("truncated_c3d", "cut.c3d", &bytes[..bytes.len() / 2], &[], "byte");
}

#[test]
fn internal_and_usage_errors_do_not_panic() {
    let o = kinanim(&["analyze", "/nonexistent/file.csv"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = kinanim(&["analyze", "--plane", "q,y", "x.csv"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!stderr(&o).contains("panicked"));
}

#[test]
fn analyze_json_reports_filter_release_and_outcome() {
    let dir = scratch("analyze_release");
    let o = kinanim(&["synth", "--trials", "1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let file = dir.join("trial_001.csv");
    let o = kinanim(&["analyze", "--json", "--filter", "auto", "--max-gap", "5", file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let truth: Value = serde_json::from_slice(&std::fs::read(dir.join("truth.json")).unwrap()).unwrap();
    let t = &truth["trials"][0];
    assert_eq!(v["filter"]["mode"], "auto");
    assert_eq!(v["filter"]["convention"], "winter");
    let fc = v["filter"]["cutoffs_hz"]["elbow"]["x"].as_f64().unwrap();
    assert!(fc > 0.5 && fc < 15.0, "{fc}");
    // The ball is never low-passed (its flight kinks at release).
    assert!(v["filter"]["cutoffs_hz"]["ball"]["x"].is_null());
    let r = &v["release"];
    assert_eq!(r["frame"], t["release_frame"]);
    assert_eq!(r["detection"], "ball");
    assert_eq!(r["method"], "fit");
    // 3 mm noise: the fit recovers speed to about 1 % (see the ball crate's session test).
    let speed = r["speed_m_per_s"].as_f64().unwrap();
    assert!((speed - t["release_speed_m_per_s"].as_f64().unwrap()).abs() < 0.1, "{speed}");
    for k in ["paper", "fit", "finger"] {
        assert!(r["estimators"][k]["speed_m_per_s"].is_number(), "{k}");
    }
    assert_eq!(r["estimators"]["finger"]["positions"], "filtered");
    assert_eq!(r["estimators"]["paper"]["marker"], "ball");
    let out = &v["outcome"];
    assert!((out["miss_m"].as_f64().unwrap() - t["miss_m"].as_f64().unwrap()).abs() < 0.1);
    assert!(out["flight_time_s"].as_f64().unwrap() > 0.3);
    // g fitted freely to the tracked flight: 3 mm noise over ~20 samples, within a few %.
    assert!((out["g_fit_m_per_s2"].as_f64().unwrap() - 9.81).abs() < 0.5);

    // The paper's estimator on request, at a given frame.
    let frame = t["release_frame"].as_i64().unwrap().to_string();
    let o =
        kinanim(&["analyze", "--json", "--release-method", "paper", "--release-frame", &frame, file.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["release"]["method"], "paper");
    assert_eq!(v["release"]["detection"], "given");
    assert_eq!(v["filter"]["mode"], "none");
    assert_eq!(v["release"]["estimators"]["finger"]["positions"], "raw");
}

#[test]
fn wrong_rate_trips_the_gravity_warning() {
    let dir = scratch("gravity_warning");
    let o = kinanim(&["synth", "--trials", "1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let o = kinanim(&["analyze", "--rate-hz", "60", dir.join("trial_001.csv").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("warning") && err.contains("g = 39."), "{err}");
}

#[test]
fn release_frame_outside_the_trial_is_a_usage_error() {
    let dir = scratch("release_frame_bad");
    let o = kinanim(&["synth", "--trials", "1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let o = kinanim(&["analyze", "--release-frame", "500", dir.join("trial_001.csv").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--release-frame 500"), "{}", stderr(&o));
    let o = kinanim(&["analyze", "--filter", "abc", dir.join("trial_001.csv").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn short_gaps_are_filled_and_long_ones_reported() {
    let dir = scratch("gaps");
    let o = kinanim(&["synth", "--trials", "1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let file = dir.join("trial_001.csv");
    let text = std::fs::read_to_string(&file).unwrap();
    // Blank the elbow (columns 7 and 8) in frames 10–12 (a 3-frame gap) and 20–29 (10 frames).
    let mut out = String::new();
    for (k, line) in text.lines().enumerate() {
        let frame = k as i64 - 1;
        if (10..=12).contains(&frame) || (20..=29).contains(&frame) {
            let mut cells: Vec<&str> = line.split(',').collect();
            cells[6] = "";
            cells[7] = "nan";
            out.push_str(&cells.join(","));
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    let gappy = dir.join("gappy.csv");
    std::fs::write(&gappy, out).unwrap();
    let o = kinanim(&["analyze", "--json", "--max-gap", "5", gappy.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let filled = v["filter"]["filled_gaps"].as_array().unwrap();
    assert_eq!(filled.len(), 1, "{filled:?}");
    assert_eq!(
        (filled[0]["marker"].as_str(), filled[0]["first_frame"].as_i64(), filled[0]["frames"].as_i64()),
        (Some("elbow"), Some(10), Some(3))
    );
    let left = v["filter"]["unfilled_gaps"].as_array().unwrap();
    assert_eq!((left[0]["first_frame"].as_i64(), left[0]["last_frame"].as_i64()), (Some(20), Some(29)));
    // Filled frames have angles; the long gap's frames do not.
    let alpha = v["joints"][1]["alpha_deg"].as_array().unwrap();
    assert!(alpha[10].is_number() && alpha[20].is_null());
    // Without --max-gap nothing is filled.
    let o = kinanim(&["analyze", "--json", gappy.to_str().unwrap()]);
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["filter"]["filled_gaps"].as_array().unwrap().len(), 0);
    assert_eq!(v["filter"]["unfilled_gaps"].as_array().unwrap().len(), 2);
}

#[test]
fn export_writes_every_format() {
    let dir = scratch("export_formats");
    let o = kinanim(&["synth", "--trials", "2", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let t1 = dir.join("trial_001.csv");
    let out = dir.join("out");
    for format in ["bvh", "asf", "c3d", "trc"] {
        let o = kinanim(&[
            "export",
            t1.to_str().unwrap(),
            "--format",
            format,
            "--filter",
            "auto",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{format}: {}", stderr(&o));
        assert!(out.join(format!("trial_001.{format}")).is_file(), "{format}");
    }
    assert!(out.join("trial_001.amc").is_file());
    let bvh = std::fs::read_to_string(out.join("trial_001.bvh")).unwrap();
    assert!(bvh.starts_with("HIERARCHY\nROOT hip\n"));
    // A named output file, and one .glb holding both trials.
    let glb = dir.join("both.glb");
    let o = kinanim(&[
        "export",
        dir.to_str().unwrap(),
        "--format",
        "glb",
        "--layout",
        "side-by-side",
        "--markers",
        "--out",
        glb.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&glb).unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    // The processed markers read back: C3D through our reader keeps names and frames.
    let o = kinanim(&["analyze", "--json", out.join("trial_001.c3d").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"], 72);
    assert_eq!(v["markers"].as_array().unwrap().len(), 6);
}

#[test]
fn export_of_a_bad_file_writes_nothing() {
    let dir = scratch("export_bad");
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, "frame,time_s,hip_x,hip_y\n1,0,abc,1\n").unwrap();
    let out = dir.join("out");
    let o = kinanim(&["export", bad.to_str().unwrap(), "--format", "bvh", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!out.exists() || std::fs::read_dir(&out).unwrap().next().is_none());
}

#[test]
fn glb_files_the_binary_writes_pass_the_khronos_validator() {
    let dir = scratch("glb_validate");
    let o = kinanim(&["synth", "--trials", "3", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let mut files = Vec::new();
    for layout in ["clips", "overlay", "side-by-side"] {
        let glb = dir.join(format!("{layout}.glb"));
        let o = kinanim(&[
            "export",
            dir.to_str().unwrap(),
            "--format",
            "glb",
            "--layout",
            layout,
            "--markers",
            "--filter",
            "auto",
            "--out",
            glb.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{layout}: {}", stderr(&o));
        files.push(glb);
    }
    let demo = dir.join("demo");
    let o = kinanim(&["demo", "--out", demo.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    files.push(demo.join("early_late.glb"));
    common::validate_glb("glb_files_the_binary_writes_pass_the_khronos_validator", &files);
}

#[test]
fn coord_json_has_blocks_with_every_index() {
    let dir = scratch("coord_json");
    let o = kinanim(&["synth", "--trials", "12", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let out = dir.join("out");
    let o = kinanim(&[
        "coord",
        dir.to_str().unwrap(),
        "--block",
        "6",
        "--permutations",
        "200",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    let blocks = v["blocks"].as_array().unwrap();
    assert_eq!(blocks.len(), 2);
    let b = &blocks[0];
    assert_eq!(b["block"], 1);
    assert_eq!(b["trials"].as_array().unwrap().len(), 6);
    assert_eq!(b["trials"][0], "trial_001.csv");
    assert!(b["miss_sd_m"].as_f64().unwrap() > 0.0);
    assert_eq!(b["icrv"]["permutations"], 200);
    for k in ["index", "p_value"] {
        assert!(b["icrv"][k].is_number(), "{k}");
    }
    for k in ["t_cost_m", "n_cost_m", "c_cost_m"] {
        assert!(b["tnc"][k].as_f64().unwrap() >= 0.0, "{k}");
    }
    for k in ["v_ucm", "v_ort", "delta_v"] {
        assert!(b["ucm"][k].is_number(), "{k}");
    }
    assert!(b["ucm"]["normalisation"].as_str().unwrap().contains("V_TOT"));
    assert_eq!(b["ucm"]["units"], "standardized");
    assert!(b["ucm"]["raw_units"]["delta_v"].is_number() && b["ucm"]["standardized_units"]["delta_v"].is_number());
    let csv = std::fs::read_to_string(out.join("session.csv")).unwrap();
    assert_eq!(csv.lines().count(), 14);
    assert!(csv.starts_with(
        "# kinanim session\ntrial,file,block,release_frame,speed_m_per_s,angle_deg,height_m,x_m,miss_m\n"
    ));
    // The same seed gives the same numbers.
    let again = kinanim(&["coord", dir.to_str().unwrap(), "--block", "6", "--permutations", "200", "--json"]);
    assert_eq!(again.stdout, o.stdout);
}

/// The paper's finding on the built-in session, from what `demo` writes: from the first block
/// to the last the miss falls, ICRV and ΔV rise and the TNC covariation cost falls.
#[test]
fn demo_session_shows_the_papers_finding() {
    let dir = scratch("demo_finding");
    let o = kinanim(&["demo", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&std::fs::read(dir.join("coord.json")).unwrap()).unwrap();
    let b = v["blocks"].as_array().unwrap();
    let (first, last) = (&b[0], &b[b.len() - 1]);
    let f = |x: &Value, a: &str, k: &str| x[a][k].as_f64().unwrap();
    assert!(last["miss_sd_m"].as_f64().unwrap() < first["miss_sd_m"].as_f64().unwrap());
    assert!(f(last, "icrv", "index") > 2.0 * f(first, "icrv", "index"));
    assert!(f(last, "ucm", "delta_v") > f(first, "ucm", "delta_v"));
    assert!(f(last, "tnc", "c_cost_m") < f(first, "tnc", "c_cost_m"));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("ICRV"), "{text}");
}

#[test]
fn render_writes_gif_png_frames_and_mp4() {
    let dir = scratch("render_cli");
    let o = kinanim(&["synth", "--trials", "2", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let gif = dir.join("throws.gif");
    let o = kinanim(&["render", dir.to_str().unwrap(), "--out", gif.to_str().unwrap(), "--color-by", "block"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&gif).unwrap();
    assert_eq!(&bytes[..6], b"GIF89a");
    // Logical screen size in the header: 640×360, little-endian.
    assert_eq!((u16::from_le_bytes([bytes[6], bytes[7]]), u16::from_le_bytes([bytes[8], bytes[9]])), (640, 360));
    let frames = dir.join("frames");
    let o = kinanim(&[
        "render",
        dir.join("trial_001.csv").to_str().unwrap(),
        "--out",
        frames.to_str().unwrap(),
        "--size",
        "320x180",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_dir(&frames).unwrap().count(), 72);
    let o = kinanim(&[
        "render",
        dir.to_str().unwrap(),
        "--out",
        dir.join("odd.mp4").to_str().unwrap(),
        "--size",
        "321x180",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    if kinanim_testkit::tools::find_or_skip("ffmpeg", "render_writes_gif_png_frames_and_mp4").is_some() {
        let mp4 = dir.join("throws.mp4");
        let o = kinanim(&["render", dir.to_str().unwrap(), "--out", mp4.to_str().unwrap(), "--layout", "side-by-side"]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(std::fs::metadata(&mp4).unwrap().len() > 1000);
    }
}

#[test]
fn report_is_one_self_contained_file_with_a_coordination_section() {
    let dir = scratch("report_cli");
    let o = kinanim(&["synth", "--trials", "6", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let html = dir.join("r.html");
    let o = kinanim(&[
        "report",
        dir.to_str().unwrap(),
        "--block",
        "3",
        "--permutations",
        "100",
        "--out",
        html.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&html).unwrap();
    assert!(text.contains("id=\"kinanim-data\""));
    assert!(text.contains("Coordination across throws"));
    assert!(!text.contains("src=\"http") && !text.contains("href=\"http"));
}

fn kinanim_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_kinanim"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run kinanim")
}

#[test]
fn batch_carries_on_past_a_bad_file_and_lists_it() {
    let dir = scratch("batch_bad");
    let o = kinanim(&["synth", "--trials", "4", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    std::fs::remove_file(dir.join("truth.json")).unwrap();
    std::fs::write(dir.join("trial_002.csv"), "frame,time_s,hip_x,hip_y\n1,0,abc,1\n").unwrap();
    let out = dir.join("out");
    let o = kinanim(&["analyze", dir.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("trial_002.csv:2:") && err.contains("1 of 4 files failed"), "{err}");
    for k in [1, 3, 4] {
        assert!(out.join(format!("trial_00{k}.json")).is_file(), "trial {k}");
    }
    assert!(!out.join("trial_002.json").exists());
    let summary = std::fs::read_to_string(out.join("session_summary.csv")).unwrap();
    let lines: Vec<&str> = summary.lines().collect();
    // After the `# kinanim summary` line a folder scan recognizes.
    assert_eq!(lines[0], "# kinanim summary");
    assert_eq!(lines.len(), 6, "{summary}");
    assert!(lines[3].contains("trial_002.csv") && lines[3].contains(",error,"), "{summary}");
    assert!(lines[2].contains(",ok,72,30,6,"), "{summary}");
}

#[test]
fn batch_output_is_identical_whatever_the_thread_count() {
    let dir = scratch("batch_threads");
    let o = kinanim(&["synth", "--trials", "8", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    std::fs::remove_file(dir.join("truth.json")).unwrap();
    let mut outputs = Vec::new();
    for threads in ["1", "4"] {
        let out = dir.join(format!("out{threads}"));
        let o = kinanim_env(
            &["analyze", "--json", "--filter", "auto", dir.to_str().unwrap(), "--out", out.to_str().unwrap()],
            &[("RAYON_NUM_THREADS", threads)],
        );
        assert!(o.status.success(), "{}", stderr(&o));
        let files: Vec<Vec<u8>> = ["trial_003.json", "trial_008.angles.csv", "session_summary.csv"]
            .iter()
            .map(|f| std::fs::read(out.join(f)).unwrap())
            .collect();
        outputs.push((o.stdout, files));
    }
    assert!(outputs[0] == outputs[1], "output differs between 1 and 4 threads");
}

#[test]
fn internal_failure_exits_1() {
    let dir = scratch("internal_failure");
    let o = kinanim(&["synth", "--trials", "1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    // The output folder's path is an existing file: not the input's fault.
    let blocker = dir.join("blocker");
    std::fs::write(&blocker, "x").unwrap();
    let o = kinanim(&["analyze", dir.join("trial_001.csv").to_str().unwrap(), "--out", blocker.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
}

#[test]
fn bad_input_catalogue_other_formats_and_options() {
    // TRC whose header stops early.
    assert_rejected(
        "trc_truncated_header",
        "short.trc",
        b"PathFileType\t4\t(X/Y/Z)\tshort.trc\nDataRate\tCameraRate\n",
        &[],
        "short.trc:",
    );
    // Tracker-style text with a word among the numbers.
    assert_rejected("text_word_in_numbers", "toss.txt", b"mass_A\nt\tx\ty\n0\t1\t2\n0.1\tabc\t3\n", &[], "abc");
    // A model file that is not TOML, and one that names no chain.
    let dir = scratch("bad_models");
    let broken = dir.join("broken.toml");
    std::fs::write(&broken, "chain = [\"a\", ").unwrap();
    let csv = dir.join("t.csv");
    std::fs::write(&csv, "frame,time_s,a_x,a_y\n1,0,0,0\n2,0.1,0,0\n").unwrap();
    for model in [broken.to_str().unwrap(), "/nonexistent/model.toml"] {
        let o = kinanim(&["analyze", "--model", model, csv.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{model}: {}", stderr(&o));
        assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
    }
    // Options out of range.
    let o = kinanim(&["analyze", "--rate-hz", "-5", csv.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = kinanim(&["analyze", "--units", "furlong", csv.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let o = kinanim(&["render", csv.to_str().unwrap(), "--out", "x.gif", "--size", "5x5"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn c3d_claiming_a_billion_frames_is_an_error_not_an_allocation() {
    let Some(shared) = shared() else { return };
    let mut bytes = std::fs::read(shared.join("data/c3d/c3dorg_sample_01_Eb015pi.c3d")).unwrap();
    // The header's last-frame word (bytes 8–9, Intel) and TRIAL:ACTUAL_END_FIELD are what a
    // reader sizes the data by; claim 65535 frames in the header of a 450-frame file.
    bytes[8] = 0xff;
    bytes[9] = 0xff;
    let dir = scratch("c3d_huge");
    let file = dir.join("huge.c3d");
    std::fs::write(&file, &bytes).unwrap();
    let o = kinanim(&["analyze", file.to_str().unwrap()]);
    // Either the parameters win (POINT:FRAMES says 450) and it reads, or it is a clean error:
    // never a crash or an allocation the file cannot back.
    assert!(matches!(o.status.code(), Some(0) | Some(2)), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"));
}

#[test]
fn coordination_of_too_few_throws_is_an_input_error() {
    let dir = scratch("coord_few");
    let o = kinanim(&["synth", "--trials", "2", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    std::fs::remove_file(dir.join("truth.json")).unwrap();
    let o = kinanim(&["coord", dir.to_str().unwrap(), "--block", "3"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("block 1"), "{}", stderr(&o));
}

/// A setting in the environment that means nothing is said, once, and the run goes on as
/// without it; one that means something is not remarked on.
#[test]
fn an_environment_setting_that_means_nothing_is_said_and_ignored() {
    let dir = scratch("env_settings");
    let o = kinanim(&["synth", "--trials", "1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let trial = dir.join("trial_001.csv");
    let plain = kinanim(&["analyze", "--json", trial.to_str().unwrap()]);
    assert!(plain.status.success(), "{}", stderr(&plain));
    for (var, bad, good) in [("KINANIM_SIMD", "sse9", "avx2"), ("KINANIM_THREADS", "zero", "1")] {
        let o = kinanim_env(&["analyze", "--json", trial.to_str().unwrap()], &[(var, bad)]);
        assert!(o.status.success(), "{}", stderr(&o));
        let said = stderr(&o);
        assert_eq!(said.matches(&format!("kinanim: warning: {var}=\"{bad}\"")).count(), 1, "{said}");
        assert_eq!(o.stdout, plain.stdout, "{var}={bad} changed the output");
        let o = kinanim_env(&["analyze", "--json", trial.to_str().unwrap()], &[(var, good)]);
        assert!(!stderr(&o).contains(var), "{}", stderr(&o));
    }
}
