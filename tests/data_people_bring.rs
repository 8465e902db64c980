//! The binary on the data people bring (issue "Right answers on the data people bring"): real
//! gait files, both body sides, clinical angles, non-throw trials, Tracker files, `info`.

mod common;
use common::{kinanim, stderr};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn scratch(name: &str) -> PathBuf {
    common::scratch("data_people_bring", name)
}

fn shared(test: &str) -> Option<PathBuf> {
    kinanim_testkit::testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), test)
}

fn json(o: &Output) -> Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// SD/mean of every segment's length.
fn length_variation(report: &Value) -> Vec<(String, f64)> {
    report["segments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let mean = s["length_mean_m"].as_f64().unwrap();
            let sd = s["length_sd_m"].as_f64().unwrap();
            (s["name"].as_str().unwrap().to_string(), sd / mean)
        })
        .collect()
}

/// Regression: `--model leg.toml` on Z-up gait C3D files used the x,y plane (thigh 0.087 m,
/// SD 0.051 m, knee θ −430°) with exit 0 and no word.
#[test]
fn gait_c3d_files_get_their_plane_from_the_data() {
    let Some(s) = shared("gait_c3d_files_get_their_plane_from_the_data") else { return };
    let dir = scratch("gait_plane");
    // sample 03 has both sides: a side-free model with --side; BMClab_Gait repeats RKNE and
    // RANK: its labels named by position, as the ambiguity error explains.
    let generic = write(
        &dir,
        "leg.toml",
        "name = \"leg\"\nchain = [\"asi\", \"kne\", \"ank\", \"toe\"]\nsegments = [\"thigh\", \"shank\", \"foot\"]\n",
    );
    let bmc = write(&dir, "bmc.toml", "name = \"leg\"\nchain = [\"RASI\", \"RKNE_1\", \"RANK_1\", \"RTOE\"]\nsegments = [\"thigh\", \"shank\", \"foot\"]\n");
    let cases = [
        ("c3dorg_sample_03_gait-raw.c3d", &generic, Some("right"), "x,z"),
        ("c3dorg_sample_03_gait-raw.c3d", &generic, Some("left"), "x,z"),
        // The subject walks 2.8 m along −x although POINT:X_SCREEN says +Y.
        ("BMClab_Gait.c3d", &bmc, None, "-x,z"),
    ];
    for (file, model, side, axes) in cases {
        let path = s.join("data/c3d").join(file);
        let mut args = vec!["analyze", "--json", "--model", model.to_str().unwrap(), path.to_str().unwrap()];
        if let Some(side) = side {
            args.extend(["--side", side]);
        }
        let r = json(&kinanim(&args));
        assert_eq!(r["plane"]["axes"], axes, "{file}: {}", r["plane"]);
        assert!(r["plane"]["rule"].as_str().unwrap().contains("POINT:Y_SCREEN = +Z"), "{}", r["plane"]);
        for (name, v) in length_variation(&r) {
            // The bar: every segment within 5 % (SD/mean); x,y gave 58 %.
            assert!(v < 0.05, "{file} {side:?}: {name} varies {:.1} %", 100.0 * v);
        }
        assert!(!r["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("varies in length")));
    }
    // The old default on these data now warns, naming the segment and the causes.
    let path = s.join("data/c3d/c3dorg_sample_03_gait-raw.c3d");
    let o = kinanim(&[
        "analyze",
        "--plane",
        "x,y",
        "--side",
        "right",
        "--model",
        generic.to_str().unwrap(),
        path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains("segment thigh") && err.contains("wrong plane"), "{err}");
    // Both sides without --side: an error listing both chains.
    let o = kinanim(&["analyze", "--model", generic.to_str().unwrap(), path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    assert!(err.contains("LASI → LKNE → LANK → LTOE") && err.contains("RASI → RKNE → RANK → RTOE"), "{err}");
    assert!(err.contains("--side left|right"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
}

/// Regression: the ambiguity error told the user to name the label exactly, which still failed.
#[test]
fn a_repeated_label_is_explained_by_position() {
    let Some(s) = shared("a_repeated_label_is_explained_by_position") else { return };
    let dir = scratch("repeated_label");
    let m = write(&dir, "m.toml", "chain = [\"RASI\", \"RKNE\", \"RANK\"]\n");
    let path = s.join("data/c3d/BMClab_Gait.c3d");
    let o = kinanim(&["analyze", "--model", m.to_str().unwrap(), path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = stderr(&o);
    let last = err.lines().last().unwrap();
    assert!(last.contains("marker 12 (named \"RKNE\") and marker 23 (named \"RKNE_2\")"), "{last}");
    assert!(last.contains("\"RKNE_1\" or \"RKNE_2\""), "{last}");
    assert!(!last.contains("exactly"), "{last}");
}

/// A hand-made file with LHIP/RHIP, LSHO/RSHO, LELB/RELB, RWRI, RFIN (analysed as
/// LHIP → LSHO → LELB → RWRI → RFIN before), and one with both sides complete.
#[test]
fn arm5_takes_one_side() {
    let dir = scratch("one_side");
    let mut header = String::from("frame,time_s");
    let names = ["LHIP", "RHIP", "LSHO", "RSHO", "LELB", "RELB", "RWRI", "RFIN"];
    for n in names {
        header.push_str(&format!(",{n}_x,{n}_y"));
    }
    // The right arm hangs at x = 0.1, the left at x = −0.1 (different numbers, so a mix shows).
    let row = |f: usize| {
        let mut r = format!("{f},{}", (f - 1) as f64 / 30.0);
        for n in names {
            let x = if n.starts_with('R') { 0.1 } else { -0.1 } + 0.001 * f as f64;
            let y = match &n[1..] {
                "HIP" => 1.0,
                "SHO" => 1.5,
                "ELB" => 1.2,
                "WRI" => 0.95,
                _ => 0.8,
            };
            r.push_str(&format!(",{x},{y}"));
        }
        r
    };
    let text = format!("{header}\n{}\n{}\n{}\n", row(1), row(2), row(3));
    let p = write(&dir, "sides.csv", &text);
    let r = json(&kinanim(&["analyze", "--json", p.to_str().unwrap()]));
    assert_eq!(r["side"], "right");
    assert_eq!(r["chain_labels"], serde_json::json!(["RHIP", "RSHO", "RELB", "RWRI", "RFIN"]));
    let o = kinanim(&["analyze", "--side", "left", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("left side needs marker \"wrist\""), "{}", stderr(&o));

    // Now only the left side is whole; an unsided finger marker serves it.
    let left = text.replace("LHIP", "L_Hip").replace("RWRI", "LWRI").replace("RFIN", "FIN");
    let p = write(&dir, "left.csv", &left);
    let r = json(&kinanim(&["analyze", "--json", p.to_str().unwrap()]));
    assert_eq!(r["chain_labels"], serde_json::json!(["L_Hip", "LSHO", "LELB", "LWRI", "FIN"]));
    assert_eq!(r["side"], "left");
    for v in r["chain_labels"].as_array().unwrap() {
        assert!(!v.as_str().unwrap().starts_with('R'), "mixed sides: {}", r["chain_labels"]);
    }
}

/// The clinical angle from the paper's α, computed here independently: `180° − α` for a
/// straight joint flexing clockwise, `α − 180°` counterclockwise, α itself for an aligned one,
/// the straight joint's turn minus 90° for a perpendicular one.
fn flexion_from_alpha(alpha: f64, neutral: &str, sense: &str) -> f64 {
    let sign = if sense == "clockwise" { -1.0 } else { 1.0 };
    let v = match neutral {
        "straight" => sign * (alpha - 180.0),
        "perpendicular" => sign * (alpha - 180.0) - 90.0,
        _ => sign * alpha,
    };
    let w = (v + 180.0).rem_euclid(360.0) - 180.0;
    if w == -180.0 {
        180.0
    } else {
        w
    }
}

fn check_flexion(r: &Value, what: &str) {
    for j in r["joints"].as_array().unwrap() {
        let (neutral, sense) = (j["neutral"].as_str().unwrap(), j["flexion_sense"].as_str().unwrap());
        let alpha = j["alpha_deg"].as_array().unwrap();
        let flex = j["flexion_deg"].as_array().unwrap();
        let mut prev: Option<f64> = None;
        for (a, f) in alpha.iter().zip(flex) {
            let (Some(a), Some(f)) = (a.as_f64(), f.as_f64()) else {
                assert!(a.is_null() && f.is_null(), "{what}: α and flexion missing together");
                continue;
            };
            let want = flexion_from_alpha(a, neutral, sense);
            // Continuous, so possibly whole turns away from the wrapped value; 1e-9° covers the
            // degree/radian round trips.
            let turns = ((f - want) / 360.0).round();
            assert!((f - want - 360.0 * turns).abs() < 1e-9, "{what} {}: {f} vs {want}", j["name"]);
            if let Some(p) = prev {
                // A wrap would be ~360°; the fastest swing at 30 Hz moves ~25° a frame.
                assert!((f - p).abs() < 90.0, "{what} {}: step {p} → {f}", j["name"]);
            }
            prev = Some(f);
        }
    }
}

/// Regression: α jumps by ~360° at a straight elbow in every demo throw and at Winter's knee.
#[test]
fn clinical_angles_are_continuous_on_the_session_and_winters_leg() {
    let dir = scratch("clinical");
    let o = kinanim(&["synth", "--trials", "150", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = kinanim(&["analyze", "--json", dir.to_str().unwrap()]);
    let all = json(&o);
    let mut elbow_jumps = 0;
    for r in all.as_array().unwrap() {
        check_flexion(r, r["file"].as_str().unwrap());
        let elbow = r["joints"].as_array().unwrap().iter().find(|j| j["name"] == "elbow").unwrap();
        let a: Vec<f64> = elbow["alpha_deg"].as_array().unwrap().iter().filter_map(Value::as_f64).collect();
        if a.windows(2).any(|w| (w[1] - w[0]).abs() > 180.0) {
            elbow_jumps += 1;
        }
    }
    assert!(elbow_jumps > 100, "the α of most throws should wrap at the elbow ({elbow_jumps})");
    let Some(s) = shared("clinical_angles_are_continuous_on_the_session_and_winters_leg") else { return };
    let leg = write(
        &dir,
        "winter_leg.toml",
        "name = \"winter_leg\"\nchain = [\"rib cage\", \"right hip\", \"right knee\", \"right ankle\", \"right mt5\"]\n\
         segments = [\"trunk\", \"thigh\", \"shank\", \"foot\"]\n[joints.\"right hip\"]\nneutral = \"straight\"\nflexion = \"counterclockwise\"\n\
         [joints.\"right ankle\"]\nneutral = \"perpendicular\"\n",
    );
    let path = s.join("data/text/WinterTableA1.txt");
    let r = json(&kinanim(&["analyze", "--json", "--model", leg.to_str().unwrap(), path.to_str().unwrap()]));
    check_flexion(&r, "Winter");
    let knee = r["joints"].as_array().unwrap().iter().find(|j| j["name"] == "right knee").unwrap();
    let f: Vec<f64> = knee["flexion_deg"].as_array().unwrap().iter().filter_map(Value::as_f64).collect();
    let (lo, hi) = f.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
    // Winter's walk (to the right) flexes the knee to about 60–70° in swing and near 0 at
    // heel strike: flexion positive, clockwise.
    assert!(lo > -15.0 && hi > 50.0 && hi < 80.0, "knee flexion {lo}..{hi}");
    // The hip flexes forward (counterclockwise here) about 25–30° and extends 5–15°.
    let hip = r["joints"].as_array().unwrap().iter().find(|j| j["name"] == "right hip").unwrap();
    let f: Vec<f64> = hip["flexion_deg"].as_array().unwrap().iter().filter_map(Value::as_f64).collect();
    let (lo, hi) = f.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| (l.min(v), h.max(v)));
    assert!((-20.0..0.0).contains(&lo) && (15.0..40.0).contains(&hi), "hip flexion {lo}..{hi}");
    let ankle = r["joints"].as_array().unwrap().iter().find(|j| j["name"] == "right ankle").unwrap();
    assert_eq!(ankle["neutral"], "perpendicular");
}

/// Regression: a gait trial was rendered with a wall and target, its .glb had a `target` node
/// and its report said "thrown at a wall target" with "Throws" and "t − t_release".
#[test]
fn a_gait_trial_is_not_a_throw() {
    let Some(s) = shared("a_gait_trial_is_not_a_throw") else { return };
    let dir = scratch("gait_not_throw");
    let leg = write(
        &dir,
        "leg.toml",
        "name = \"leg\"\nchain = [\"right hip\", \"right knee\", \"right ankle\", \"right mt5\"]\nsegments = [\"thigh\", \"shank\", \"foot\"]\n",
    );
    let c3d_leg = write(&dir, "c3d_leg.toml", "name = \"leg\"\nchain = [\"RASI\", \"RKNE\", \"RANK\", \"RTOE\"]\n");
    let inputs = [
        (s.join("data/text/WinterTableA1.txt"), leg.clone()),
        (s.join("data/c3d/c3dorg_sample_03_gait-raw.c3d"), c3d_leg.clone()),
    ];
    for (k, (path, model)) in inputs.iter().enumerate() {
        let (p, m) = (path.to_str().unwrap(), model.to_str().unwrap());
        let r = json(&kinanim(&["analyze", "--json", "--model", m, p]));
        assert!(r["release"].is_null() && r["outcome"].is_null(), "{p}: {}", r["release"]);
        let glb = dir.join(format!("g{k}.glb"));
        let o = kinanim(&["export", "--format", "glb", "--model", m, "--out", glb.to_str().unwrap(), p]);
        assert!(o.status.success(), "{}", stderr(&o));
        let bytes = std::fs::read(&glb).unwrap();
        let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        let gltf: Value = serde_json::from_slice(&bytes[20..20 + json_len]).unwrap();
        let names: Vec<&str> = gltf["nodes"].as_array().unwrap().iter().filter_map(|n| n["name"].as_str()).collect();
        assert!(!names.contains(&"target"), "{p}: {names:?}");
        let html = dir.join(format!("r{k}.html"));
        let o = kinanim(&["report", "--model", m, "--title", "Gait", "--out", html.to_str().unwrap(), p]);
        assert!(o.status.success(), "{}", stderr(&o));
        let page = std::fs::read_to_string(&html).unwrap();
        // The page's own words (the script's text strings aside).
        let body = &page[..page.find("<script type=\"application/json\"").unwrap()];
        for word in ["thrown", "Throws", "throws", "Miss per trial", "no release found", "t \u{2212} t_release"] {
            assert!(!body.contains(word), "{p}: the report says {word:?}");
        }
        assert!(body.contains("<h1>Gait</h1>"), "--title names the report");
        assert!(body.contains("<h2>Trials</h2>"));
        // What a reader sees in a browser, the script's own text included.
        if let Some(seen) = common::in_chromium(
            "page_text.mjs",
            &[&html, &dir.join(format!("r{k}.png"))],
            "a_gait_trial_is_not_a_throw",
        ) {
            let text = seen["text"].as_str().unwrap();
            for word in ["throw", "Throw", "release", "miss", "target"] {
                assert!(!text.contains(word), "{p}: the page shows {word:?}:\n{text}");
            }
            assert!(text.contains("t (s)"), "{p}: time axes read t (s)");
            assert!(seen["errors"].as_array().unwrap().is_empty(), "{p}: {}", seen["errors"]);
            assert!(seen["foreign"].as_array().unwrap().is_empty(), "{p}: {}", seen["foreign"]);
            // The switch between the clinical angle, θ and α.
            let kinds = &seen["kinds"];
            assert!(kinds["flexion"].as_str().unwrap().contains("flexion"), "{kinds}");
            assert!(kinds["theta"].as_str().unwrap().contains('\u{3b8}'), "{kinds}");
            assert!(kinds["alpha"].as_str().unwrap().contains('\u{3b1}'), "{kinds}");
        }
        let gif = dir.join(format!("v{k}.gif"));
        let o = kinanim(&["render", "--model", m, "--out", gif.to_str().unwrap(), p]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
}

/// Regression: `balltoss_tracker.txt` could not be analysed; the `ball` model fits its flight.
#[test]
fn the_tracker_ball_toss_fits_like_the_reference() {
    let Some(s) = shared("the_tracker_ball_toss_fits_like_the_reference") else { return };
    let path = s.join("data/text/balltoss_tracker.txt");
    let reference: Value =
        serde_json::from_slice(&std::fs::read(s.join("reference/balltoss_fit.json")).unwrap()).unwrap();
    let r = json(&kinanim(&["analyze", "--json", "--model", "ball", "--gravity", "free", path.to_str().unwrap()]));
    let fit = &r["release"]["estimators"]["fit"];
    let free = &reference["free_fit"];
    // The bar: 1e-6. The rate from the time column is 30 Hz after rounding to 9
    // digits where the file's steps are 0.0333333333 s: a 1e-9 relative change.
    let close = |a: &Value, b: &Value| (a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-6;
    assert!(close(&fit["g_m_per_s2"], &free["g_m_per_s2"]), "{fit}");
    assert!(close(&fit["velocity_m_per_s"][0], &free["vx0_m_per_s"]), "{fit}");
    assert!(close(&fit["velocity_m_per_s"][1], &free["vy0_m_per_s"]), "{fit}");
    assert!(close(&fit["x_m"], &free["x0_m"]) && close(&fit["height_m"], &free["y0_m"]), "{fit}");
    assert!(r["outcome"].is_null(), "no target, no outcome");
    // Regression: the rate printed as 30.000000029999985.
    assert_eq!(r["sample_rate_hz"].as_f64(), Some(30.0));
    // Image coordinates (y down): the flight curves up; the user is told to flip.
    let dir = scratch("balltoss_down");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut flipped = String::new();
    for (k, line) in text.lines().enumerate() {
        if k < 2 {
            flipped.push_str(line);
        } else {
            let c: Vec<&str> = line.split('\t').collect();
            let y: f64 = c[2].parse().unwrap();
            flipped.push_str(&format!("{}\t{}\t{}", c[0], c[1], -y));
        }
        flipped.push('\n');
    }
    let down = write(&dir, "down.txt", &flipped);
    let o = kinanim(&["analyze", "--model", "ball", "--gravity", "free", down.to_str().unwrap()]);
    assert!(stderr(&o).contains("y points down") && stderr(&o).contains("--flip-y"), "{}", stderr(&o));
    let r = json(&kinanim(&[
        "analyze",
        "--json",
        "--flip-y",
        "--model",
        "ball",
        "--gravity",
        "free",
        down.to_str().unwrap(),
    ]));
    assert!(close(&r["release"]["estimators"]["fit"]["g_m_per_s2"], &free["g_m_per_s2"]));
}

/// Tracker's multi-track export (`#multi:`, track names over their x columns, trailing tabs),
/// in the layout its ExportDataDialog writes (fixture and expected values made apart from the
/// readers, see tests/data/anchors/README.md in kinanim-io).
#[test]
fn tracker_multi_track_files_name_their_markers() {
    let anchors = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/kinanim-io/tests/data/anchors");
    let expected: Value = serde_json::from_slice(&std::fs::read(anchors.join("expected.json")).unwrap()).unwrap();
    for file in ["tracker_multi_hip_knee_ankle.txt", "tracker_single_mass_B.txt"] {
        let e = &expected[file];
        let path = anchors.join(file);
        let info = json(&kinanim(&["info", "--json", "--units", "m", path.to_str().unwrap()]));
        let names: Vec<&str> =
            info["markers"].as_array().unwrap().iter().map(|m| m["name"].as_str().unwrap()).collect();
        let want: Vec<&str> = e["markers"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
        assert_eq!(names, want, "{file}");
        assert_eq!(info["frames"].as_u64(), e["n_frames"].as_u64(), "{file}");
        assert!((info["sample_rate_hz"].as_f64().unwrap() - e["sample_rate_hz"].as_f64().unwrap()).abs() < 1e-6);
        // Missing samples: present = frames − the rows the fixture leaves empty.
        if let Some(missing) = e["missing"].as_array() {
            for m in missing {
                let name = m["marker"].as_str().unwrap();
                let got = info["markers"].as_array().unwrap().iter().find(|x| x["name"] == name).unwrap();
                let want = e["n_frames"].as_u64().unwrap() - m["rows"].as_array().unwrap().len() as u64;
                assert_eq!(got["present"].as_u64(), Some(want), "{file} {name}");
            }
        }
        // Samples, through a CSV conversion (the values in metres).
        let dir = scratch(&format!("tracker_{file}"));
        let csv = dir.join("t.csv");
        let o = kinanim(&["convert", "--units", "m", path.to_str().unwrap(), csv.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = std::fs::read_to_string(&csv).unwrap();
        let rows: Vec<Vec<&str>> = text.lines().skip(2).map(|l| l.split(',').collect()).collect();
        let header: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        for sample in e["samples"].as_array().unwrap() {
            let (name, row) = (sample["marker"].as_str().unwrap(), sample["row"].as_u64().unwrap() as usize);
            let col = header.iter().position(|h| *h == format!("{name}_x")).unwrap();
            let x: f64 = rows[row][col].parse().unwrap();
            let y: f64 = rows[row][col + 1].parse().unwrap();
            let tol = e["tolerance_m"].as_f64().unwrap_or(1e-6);
            assert!((x - sample["x_m"].as_f64().unwrap()).abs() <= tol, "{file} {name} row {row}: x {x}");
            assert!((y - sample["y_m"].as_f64().unwrap()).abs() <= tol, "{file} {name} row {row}: y {y}");
        }
    }
}

/// `info` says what a file holds, as text and JSON.
#[test]
fn info_lists_markers_plane_and_models() {
    let Some(s) = shared("info_lists_markers_plane_and_models") else { return };
    let path = s.join("data/c3d/BMClab_Gait.c3d");
    let r = json(&kinanim(&["info", "--json", path.to_str().unwrap()]));
    assert_eq!(r["frames"], 487);
    assert_eq!(r["sample_rate_hz"], 100.0);
    assert_eq!(r["units"], "mm");
    assert_eq!(r["markers"].as_array().unwrap().len(), 33);
    assert_eq!(r["markers"][22]["name"], "RKNE_2");
    assert_eq!(r["markers"][22]["label"], "RKNE");
    assert_eq!(r["analog_channels"].as_array().unwrap().len(), 28);
    assert_eq!(r["plane"]["axes"], "-x,z");
    assert!(r["models"]["arm5"].is_null() && r["models"]["ball"].is_null());
    let o = kinanim(&["info", path.to_str().unwrap()]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("\"RKNE_2\"") && text.contains("(label \"RKNE\")"), "{text}");
    let balltoss = s.join("data/text/balltoss_tracker.txt");
    let r = json(&kinanim(&["info", "--json", balltoss.to_str().unwrap()]));
    assert_eq!(r["models"]["ball"], serde_json::json!(["mass_A"]));
}

/// Regression: `render --out x.png` made a folder named `x.png`; an unknown extension made a
/// folder too.
#[test]
fn render_writes_a_still_for_a_png_path_and_refuses_unknown_extensions() {
    let dir = scratch("render_still");
    let o = kinanim(&["synth", "--trials", "1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let trial = dir.join("trial_001.csv");
    let png = dir.join("x.png");
    let o = kinanim(&["render", "--out", png.to_str().unwrap(), trial.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&png).expect("a file, not a folder");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let other = dir.join("y.png");
    let o = kinanim(&["render", "--frame", "1", "--out", other.to_str().unwrap(), trial.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_ne!(std::fs::read(&other).unwrap(), bytes, "frame 1 is not the release frame");
    let o = kinanim(&["render", "--frame", "999", "--out", other.to_str().unwrap(), trial.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let bmp = dir.join("z.bmp");
    let o = kinanim(&["render", "--out", bmp.to_str().unwrap(), trial.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown picture format .bmp"), "{}", stderr(&o));
    assert_eq!(stderr(&o).lines().count(), 1);
    assert!(!bmp.exists());
}

/// Regression: the Pezzack result could not be reproduced from the command line (`Pezzack.txt`
/// was rejected). `kinanim filter` gives the cutoff and the acceleration error the library test
/// pins (crates/kinanim-signal: 4.211097341643249 Hz, 5.022284397037072 rad/s²).
#[test]
fn pezzack_from_the_command_line() {
    let Some(s) = shared("pezzack_from_the_command_line") else { return };
    let path = s.join("data/text/Pezzack.txt");
    let dir = scratch("pezzack");
    let out = dir.join("p.csv");
    let r = json(&kinanim(&[
        "filter",
        path.to_str().unwrap(),
        "--column",
        "Noisy",
        "--compare-acceleration",
        "Accel",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]));
    // The library uses fs = 1/0.0201 exactly, the command the time column's 9-digit rate
    // (1e-9 relative apart): 1e-6 covers what that moves.
    assert!((r["cutoff_hz"].as_f64().unwrap() - 4.211097341643249).abs() < 1e-6, "{r}");
    assert!((r["acceleration_rms_error"].as_f64().unwrap() - 5.022284397037072).abs() < 1e-6, "{r}");
    assert!(r["unfiltered_acceleration_rms_error"].as_f64().unwrap() > 10.0);
    let csv = std::fs::read_to_string(&out).unwrap();
    assert_eq!(csv.lines().count(), 2 + 142);
    // Regression: `--out -` wrote a file named "-"; it is standard output, the same table.
    let o = Command::new(env!("CARGO_BIN_EXE_kinanim"))
        .current_dir(&dir)
        .args(["filter", path.to_str().unwrap(), "--column", "Noisy", "--out", "-"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8_lossy(&o.stdout), csv);
    assert!(!dir.join("-").exists());
    let o = kinanim(&["filter", path.to_str().unwrap(), "--column", "Noisy", "--out", "-", "--json"]);
    assert_eq!(o.status.code(), Some(2));
    // A table that is not markers, given to analyze, points to filter.
    let o = kinanim(&["analyze", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("kinanim filter") && !stderr(&o).contains("read_table"), "{}", stderr(&o));
}

/// `filter --filter gcv`: Woltring's quintic spline on Pezzack's bar beats every Butterworth
/// setting the issue names (4.65 rad/s² at 5 Hz; 4.58 at the best fixed cutoff), with its
/// derivatives from the spline. 4.371163680984 is GCVSPL's own figure (crates/kinanim-signal
/// tests/gcvspl.rs runs Woltring's Fortran), against the acceleration measured in the file.
#[test]
fn pezzack_by_gcv_from_the_command_line() {
    let Some(s) = shared("pezzack_by_gcv_from_the_command_line") else { return };
    let path = s.join("data/text/Pezzack.txt");
    let dir = scratch("pezzack_gcv");
    let out = dir.join("gcv.csv");
    let args = ["filter", path.to_str().unwrap(), "--column", "Noisy", "--compare-acceleration", "Accel", "--filter"];
    let r = json(&kinanim(&[&args[..], &["gcv", "--json", "--out", out.to_str().unwrap()]].concat()));
    assert_eq!(r["method"], "gcv");
    assert_eq!(r["derivatives"], "spline");
    assert!(r["convention"].is_null(), "{r}");
    let err = r["acceleration_rms_error"].as_f64().unwrap();
    // The time column's 9-digit rate against GCVSPL's exact times, and GCVSPL's 1e-6 search
    // bracket: 1e-4 rad/s² covers both.
    assert!((err - 4.371163680984).abs() < 1e-4, "{r}");
    assert!(err <= 4.65);
    assert!((r["spline"]["effective_dof"].as_f64().unwrap() - (142.0 - 101.1775)).abs() < 1e-3, "{r}");
    // The CSV's acceleration column is the spline's, so its RMS error against Accel is the same.
    let csv = std::fs::read_to_string(&out).unwrap();
    let table = kinanim_io::text::read_table(&path, &std::fs::read(&path).unwrap()).unwrap();
    let accel = table.column("Accel").unwrap();
    let acc: Vec<f64> = csv.lines().skip(2).map(|l| l.split(',').nth(4).unwrap().parse().unwrap()).collect();
    let rms = (acc.iter().zip(&accel).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / acc.len() as f64).sqrt();
    assert!((rms - err).abs() < 1e-9, "{rms} {err}");
    // The summary names the method, not a Butterworth convention.
    let o = kinanim(&[&args[..], &["gcv"]].concat());
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("GCV quintic spline") && !text.contains("convention"), "{text}");
}

/// `analyze --filter gcv` on Winter's gait table: each coordinate of the model's markers gets
/// the λ the library's GCV picks for that column of the file, and the JSON says so.
#[test]
fn gcv_spline_through_the_pipeline_on_winters_gait_data() {
    let Some(s) = shared("gcv_spline_through_the_pipeline_on_winters_gait_data") else { return };
    let path = s.join("data/text/WinterTableA1.txt");
    let dir = scratch("gcv_winter");
    let leg = write(
        &dir,
        "leg.toml",
        "name = \"leg\"\nchain = [\"right hip\", \"right knee\", \"right ankle\", \"right mt5\"]\nsegments = [\"thigh\", \"shank\", \"foot\"]\n",
    );
    let r = json(&kinanim(&[
        "analyze",
        "--json",
        "--filter",
        "gcv",
        "--model",
        leg.to_str().unwrap(),
        path.to_str().unwrap(),
    ]));
    assert_eq!(r["filter"]["mode"], "gcv");
    assert!(r["filter"]["convention"].is_null());
    let trial = kinanim_io::read_trial(&path, &kinanim_io::ReadOptions::default()).unwrap();
    let fs = trial.sample_rate_hz;
    let mut checked = 0;
    for (name, g) in r["filter"]["gcv"].as_object().unwrap() {
        let marker = trial.markers.iter().find(|m| &m.name == name).unwrap();
        for (d, axis) in ["x", "y"].iter().enumerate() {
            let col: Vec<f64> = marker.positions_m.iter().map(|p| p[d]).collect();
            let want = kinanim_signal::spline::smoothing_spline(
                &[&col],
                fs,
                kinanim_signal::spline::HalfOrder::QUINTIC,
                kinanim_signal::spline::Smoothness::Gcv,
            )
            .unwrap()
            .unwrap()
            .choice;
            let got = &g[axis];
            // Same columns, same code: only serde_json's default float parsing, which can be one
            // ulp off (it is not built with `float_roundtrip`).
            let same = |a: f64, b: f64| (a - b).abs() <= 2e-16 * b.abs().max(f64::MIN_POSITIVE) * 2.0;
            assert!(same(got["lambda_per_sample"].as_f64().unwrap(), want.lambda_per_sample), "{name} {axis}");
            assert_eq!(got["half_order"], 3);
            let fc = r["filter"]["cutoffs_hz"][name][axis].as_f64().unwrap();
            assert!(same(fc, want.equivalent_cutoff_hz), "{fc} {}", want.equivalent_cutoff_hz);
            // Gait markers at 69.9 Hz: GCV lands between 2 and 15 Hz (Winter filtered at 6 Hz).
            assert!((2.0..15.0).contains(&fc), "{name} {axis}: {fc} Hz");
            checked += 1;
        }
    }
    // analyze cleans the markers it analyses: the leg's four, each x and y.
    assert_eq!(checked, 8, "{checked}");
}

/// Regression: the README said the BVH reader loads real files, but every command rejected
/// .bvh. `convert` writes a BVH's joints as markers; Blender's own importer puts its bones'
/// heads at the same places.
#[test]
fn convert_reads_real_bvh_files_as_blender_does() {
    let test = "convert_reads_real_bvh_files_as_blender_does";
    let Some(s) = shared(test) else { return };
    let dir = scratch("bvh_convert");
    let frames = [0usize, 22, 60];
    for (file, unit) in [("bvh-python_test_mocapbank.bvh", "cm"), ("bvh11_CMU_131_01.bvh", "cm")] {
        let path = s.join("data/bvh").join(file);
        let csv = dir.join(format!("{file}.csv"));
        let o = kinanim(&["convert", "--units", unit, path.to_str().unwrap(), csv.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = std::fs::read_to_string(&csv).unwrap();
        let header: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
        let rows: Vec<Vec<f64>> =
            text.lines().skip(2).map(|l| l.split(',').map(|c| c.parse().unwrap_or(f64::NAN)).collect()).collect();
        let Some(blender) = kinanim_testkit::tools::find_or_skip("blender", test) else { return };
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/blender/bvh_heads.py");
        let list = frames.map(|f| f.to_string()).join(",");
        let out = Command::new(blender)
            .args(["-b", "--factory-startup", "--python-exit-code", "3", "--python"])
            .arg(&script)
            .arg("--")
            .arg(&path)
            .arg(&list)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "blender: {stdout}\n{}", String::from_utf8_lossy(&out.stderr));
        let line = stdout.lines().find_map(|l| l.strip_prefix("bvh_heads ")).unwrap_or_else(|| panic!("{stdout}"));
        let heads: Value = serde_json::from_str(line).unwrap();
        let mut worst: f64 = 0.0;
        let mut compared = 0;
        for f in frames {
            for (bone, p) in heads[f.to_string()].as_object().unwrap() {
                let Some(col) = header.iter().position(|h| *h == format!("{bone}_x")) else {
                    panic!("{file}: no marker for bone {bone}")
                };
                for a in 0..3 {
                    // Metres in the CSV, the file's cm in Blender.
                    let d = (rows[f][col + a] * 100.0 - p[a].as_f64().unwrap()).abs();
                    worst = worst.max(d);
                }
                compared += 1;
            }
        }
        eprintln!("{file}: {compared} joint positions, worst {worst:.2e} file units from Blender's");
        // Blender keeps bones in f32: 1e-3 file units (10 µm) is far above its rounding and far
        // below any error in the kinematics (a wrong rotation order moves joints by cm).
        assert!(worst < 1e-3, "{file}: worst {worst}");
        assert!(compared > 40);
    }
}

/// Regressions from a code review, each named after what broke.
#[test]
fn report_release_frame_is_numbered_as_in_the_file() {
    // A CSV numbered from 101: the report said frame 40 where the JSON said 140.
    let dir = scratch("report_frame_numbers");
    let o = kinanim(&["synth", "--trials", "1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(dir.join("trial_001.csv")).unwrap();
    let shifted: String = text
        .lines()
        .enumerate()
        .map(|(k, l)| {
            if k < 2 {
                format!("{l}\n")
            } else {
                let (frame, rest) = l.split_once(',').unwrap();
                format!("{},{rest}\n", frame.parse::<i64>().unwrap() + 100)
            }
        })
        .collect();
    let p = write(&dir, "numbered.csv", &shifted);
    let r = json(&kinanim(&["analyze", "--json", p.to_str().unwrap()]));
    let frame = r["release"]["frame"].as_i64().unwrap();
    assert!(frame > 100, "{frame}");
    let html = dir.join("r.html");
    let o = kinanim(&["report", "--out", html.to_str().unwrap(), p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    let table = &page[page.find("id=\"release-table\"").unwrap()..];
    let row = &table[table.find("<tbody>").unwrap()..table.find("</tbody>").unwrap()];
    assert!(row.contains(&format!("<td>{frame}</td>")), "the table's R should be {frame}: {row}");
}

#[test]
fn miss_sd_is_the_sample_sd_everywhere_and_ucm_says_its_units() {
    // The block table used the sample SD and the coordination table the population SD for
    // the same miss (0.221 vs 0.217); the UCM plot said "standardized" under --raw-units.
    let dir = scratch("sd_convention");
    let session = dir.join("s");
    let o = kinanim(&["synth", "--trials", "12", "--out", session.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.join("c");
    let r = json(&kinanim(&[
        "coord",
        "--block",
        "6",
        "--permutations",
        "50",
        "--raw-units",
        "--json",
        "--out",
        out.to_str().unwrap(),
        session.to_str().unwrap(),
    ]));
    let misses: Vec<f64> = (1..=6)
        .map(|k| {
            let t = json(&kinanim(&["analyze", "--json", session.join(format!("trial_{k:03}.csv")).to_str().unwrap()]));
            t["outcome"]["miss_m"].as_f64().unwrap()
        })
        .collect();
    let mean = misses.iter().sum::<f64>() / 6.0;
    let sample_sd = (misses.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / 5.0).sqrt();
    let got = r["blocks"][0]["miss_sd_m"].as_f64().unwrap();
    // The same numbers through the same arithmetic up to summation order: 1e-12 m.
    assert!((got - sample_sd).abs() < 1e-12, "coord says {got}, the sample SD is {sample_sd}");
    let svg = std::fs::read_to_string(out.join("coord_ucm.svg")).unwrap();
    assert!(svg.contains("raw units") && !svg.contains("standardized variables"), "UCM subtitle");
}

#[test]
fn analyze_with_every_chain_marker_empty_is_an_input_error() {
    // It printed NaN lengths and θ from inf° to −inf° with exit 0.
    let dir = scratch("empty_chain");
    let mut text = String::from(
        "frame,time_s,hip_x,hip_y,shoulder_x,shoulder_y,elbow_x,elbow_y,wrist_x,wrist_y,finger_x,finger_y\n",
    );
    for f in 1..=5 {
        text.push_str(&format!("{f},{},,,,,,,,,,\n", (f - 1) as f64 / 30.0));
    }
    let p = write(&dir, "empty.csv", &text);
    let o = kinanim(&["analyze", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("nothing to analyse"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
}

#[test]
fn a_huge_fit_frames_does_not_overflow() {
    // r + k + 1 overflowed for --fit-frames near u64::MAX.
    let dir = scratch("fit_frames");
    let o = kinanim(&["synth", "--trials", "1", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    // Now out of the option's stated range (refused by the parser); the library's sum
    // saturates (crates/kinanim-ball: fit_frames_near_the_top_of_usize).
    let o = kinanim(&["analyze", "--fit-frames", "18446744073709551615", dir.join("trial_001.csv").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!stderr(&o).contains("panicked"));
    let o = kinanim(&["analyze", "--fit-frames", "1000000", dir.join("trial_001.csv").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn every_package_inherits_the_rust_version_the_code_needs() {
    // rust-version said 1.80 though the code needs 1.82, and no package inherited it. The code
    // now needs 1.89 (`target_feature(enable = "avx512f")`, in `kinanim_core::widest_simd!`).
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let top = std::fs::read_to_string(root.join("Cargo.toml")).unwrap();
    assert!(top.contains("rust-version = \"1.89\""));
    let mut manifests = vec![root.join("Cargo.toml")];
    for e in std::fs::read_dir(root.join("crates")).unwrap() {
        manifests.push(e.unwrap().path().join("Cargo.toml"));
    }
    for m in manifests {
        let text = std::fs::read_to_string(&m).unwrap();
        assert!(text.contains("rust-version.workspace = true"), "{}", m.display());
    }
}

/// Regression: the .glb named its mesh "arm" for every model and its end joint after the file's
/// label (`RIGHT TOE`, `RKNE_2`) instead of the model's name.
#[test]
fn glb_names_come_from_the_model() {
    let Some(s) = shared("glb_names_come_from_the_model") else { return };
    let dir = scratch("glb_names");
    let model = write(
        &dir,
        "leg.toml",
        "name = \"winter_leg\"\nchain = [\"hip\", \"knee\", \"ankle\", \"toe\"]\nsegments = [\"thigh\", \"shank\", \"foot\"]\n\
         [aliases]\nhip = [\"right hip\"]\nknee = [\"right knee\"]\nankle = [\"right ankle\"]\ntoe = [\"right toe\"]\n",
    );
    let glb = dir.join("w.glb");
    let path = s.join("data/text/WinterTableA1.txt");
    let o = kinanim(&[
        "export",
        "--format",
        "glb",
        "--model",
        model.to_str().unwrap(),
        "--out",
        glb.to_str().unwrap(),
        path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&glb).unwrap();
    let n = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let g: Value = serde_json::from_slice(&bytes[20..20 + n]).unwrap();
    let names: Vec<&str> = g["nodes"].as_array().unwrap().iter().filter_map(|n| n["name"].as_str()).collect();
    for want in ["hip", "knee", "ankle", "toe", "winter_leg"] {
        assert!(names.contains(&want), "{want} not in {names:?}");
    }
    assert!(!names.iter().any(|n| n.contains("RIGHT") || *n == "arm"), "{names:?}");
    assert_eq!(g["asset"]["extras"]["sample_rate_hz"], 69.9);
}

/// Found by a new user: `--side left` with a model naming right-side labels reported "left";
/// `KNE_1` did not match by side where RKNE repeats; a chain tens of metres long passed without
/// a word; a file with one marker needed `--model ball`; `info` on a folder said "unknown
/// format".
#[test]
fn what_a_new_user_tripped_on() {
    let Some(s) = shared("what_a_new_user_tripped_on") else { return };
    let dir = scratch("new_user");
    let gait = s.join("data/c3d/BMClab_Gait.c3d");
    let explicit = write(&dir, "r.toml", "chain = [\"RASI\", \"RKNE_1\", \"RANK_1\", \"RTOE\"]\n");
    let o = kinanim(&[
        "analyze",
        "--json",
        "--side",
        "left",
        "--model",
        explicit.to_str().unwrap(),
        gait.to_str().unwrap(),
    ]);
    let r = json(&o);
    assert!(r["side"].is_null(), "{}", r["side"]);
    assert!(stderr(&o).contains("--side left was given, but no label of the chain carries a side"), "{}", stderr(&o));
    // Sided, with the k-th of a repeated label: the left side's first LKNE and LANK.
    let sided = write(&dir, "leg.toml", "chain = [\"asi\", \"kne_1\", \"ank_1\", \"toe\"]\n");
    let r = json(&kinanim(&[
        "analyze",
        "--json",
        "--side",
        "left",
        "--model",
        sided.to_str().unwrap(),
        gait.to_str().unwrap(),
    ]));
    assert_eq!(r["side"], "left");
    assert_eq!(r["chain_labels"], serde_json::json!(["LASI", "LKNE", "LANK", "LTOE"]));
    let names: Vec<&str> = r["markers"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
    let first_lkne = names.iter().position(|n| *n == "LKNE").unwrap();
    assert_eq!(r["segments"][0]["to"], names[first_lkne]);
    // A Kinovea file in cm read as metres: the body is 40 m tall, and the user hears of it.
    let kinovea =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/kinanim-io/tests/data/anchors/kinovea_trajectories_fr.csv");
    let model = write(&dir, "k.toml", "chain = [\"Hanche\", \"Genou\", \"Cheville\"]\n");
    let o = kinanim(&["analyze", "--model", model.to_str().unwrap(), kinovea.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a body's size: check the length unit"), "{}", stderr(&o));
    // One marker: the ball model without being asked.
    let r = json(&kinanim(&["analyze", "--json", s.join("data/text/balltoss_tracker.txt").to_str().unwrap()]));
    assert_eq!(r["model"], "ball");
    assert_eq!(r["release"]["detection"], "whole track");
    // info on a folder.
    let o = kinanim(&["info", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("is a folder"), "{}", stderr(&o));
}

/// Regression: two inputs with one stem (`d1/trial.csv`, `d2/trial.csv`) were both labelled
/// "trial" in pictures and the report, while their outputs were already named `d1/trial` and
/// `d2/trial`; the labels now follow the output names.
#[test]
fn trials_with_one_stem_are_labelled_apart() {
    let dir = scratch("one_stem_labels");
    let o = kinanim(&["synth", "--trials", "2", "--out", dir.join("s").to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for (k, d) in ["d1", "d2"].iter().enumerate() {
        std::fs::create_dir_all(dir.join(d)).unwrap();
        std::fs::copy(dir.join(format!("s/trial_00{}.csv", k + 1)), dir.join(d).join("trial.csv")).unwrap();
    }
    let html = dir.join("r.html");
    let (a, b) = (dir.join("d1/trial.csv"), dir.join("d2/trial.csv"));
    let o = kinanim(&["report", "--out", html.to_str().unwrap(), a.to_str().unwrap(), b.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("\"d1/trial\"") && page.contains("\"d2/trial\""), "labels missing");
    // No trial is named bare "trial", in the data or the picker (`"colour_by":"trial"` is the
    // colour rule, not a label).
    assert!(
        !page.contains("\"name\":\"trial\"") && !page.contains("title=\"trial\""),
        "a bare \"trial\" label is left"
    );
}
