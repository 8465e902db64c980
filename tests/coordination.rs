//! Coordination on real-shaped sessions (issue "Release variables … reviewer", parts 5 and 8):
//! a leftover throw, a trial without a release, tiny blocks, the printed p at its floor.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn kinanim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_kinanim")).args(args).output().expect("run kinanim")
}

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join("coordination").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Regression: one leftover throw killed the analysis (61 trials in blocks of 30: exit 2,
/// nothing written), and `report` dropped the whole section, also when one trial lacked a release.
#[test]
fn every_complete_block_is_analysed() {
    let dir = scratch("leftover");
    let o = kinanim(&["synth", "--trials", "61", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    std::fs::remove_file(dir.join("truth.json")).unwrap();
    // Trial 45 loses its ball and its target: no release.
    let p = dir.join("trial_045.csv");
    let text = std::fs::read_to_string(&p).unwrap();
    let header_cells: Vec<&str> = text.lines().nth(1).unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header_cells.len()).filter(|&k| !header_cells[k].starts_with("ball_")).collect();
    let mut out = String::new();
    for (i, l) in text.lines().enumerate() {
        if i == 0 {
            out.push_str("# units=m sample_rate_hz=30\n");
            continue;
        }
        let cells: Vec<&str> = l.split(',').collect();
        out.push_str(&keep.iter().map(|&k| cells[k]).collect::<Vec<_>>().join(","));
        out.push('\n');
    }
    std::fs::write(&p, out).unwrap();
    let o = kinanim(&["coord", "--json", "--permutations", "100", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["blocks"].as_array().unwrap().len(), 1, "block 1 analysed");
    let skipped = j["skipped_blocks"].as_array().unwrap();
    assert_eq!(skipped.len(), 2, "{skipped:?}");
    assert!(skipped[0]["reason"].as_str().unwrap().contains("trial 45"), "{skipped:?}");
    assert!(skipped[1]["reason"].as_str().unwrap().contains("too short"), "{skipped:?}");
    assert!(stderr(&o).contains("block 3 (trials 61–61) not analysed"), "{}", stderr(&o));
    // The report keeps its coordination section for the block that could be analysed.
    let html = dir.join("r.html");
    let o = kinanim(&["report", "--permutations", "100", "--out", html.to_str().unwrap(), dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("class=\"extra\""), "the coordination section is there");
}

/// `coord` on tiny blocks warns; a block of 3 gets the exact permutation p; the printed p at the
/// Monte Carlo floor reads "p ≤ 0.001", not "p 0.001".
#[test]
fn small_blocks_warn_and_p_is_printed_honestly() {
    let dir = scratch("small");
    let o = kinanim(&["synth", "--trials", "6", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let o = kinanim(&["coord", "--json", "--block", "3", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("unreliable"), "{}", stderr(&o));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    let p = j["blocks"][0]["icrv"]["exact_p_value"].as_f64().unwrap();
    // A multiple of 1/36: (3!)² orderings.
    assert!(((p * 36.0) - (p * 36.0).round()).abs() < 1e-9, "{p}");
    assert!(j["blocks"][0]["icrv"]["exact_index"].is_number());
    let dir = scratch("floor");
    let o = kinanim(&["synth", "--trials", "150", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let o = kinanim(&["coord", dir.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("p ≤ 0.001") && !text.contains("(p 0.001)"), "{text}");
}

/// The JSON the issue asks for per block and at the top: intervals, ΔVz, UCM in both units, the
/// variables and the first-versus-last comparison with its correction.
#[test]
fn coord_json_reports_uncertainty_and_comparisons() {
    let dir = scratch("uncertainty");
    let o = kinanim(&["synth", "--trials", "60", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let o = kinanim(&["coord", "--json", "--bootstrap", "300", "--permutations", "300", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["variables"], serde_json::json!(["speed", "angle", "height"]));
    assert_eq!(j["hold_x"], "mean");
    for b in j["blocks"].as_array().unwrap() {
        let exact = b["icrv"]["exact_index"].as_f64().unwrap();
        let ci = b["icrv"]["ci95"].as_array().unwrap();
        let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
        assert!(lo < hi, "{ci:?}");
        // A percentile interval of a ratio is skewed, but holds its point estimate here.
        assert!(lo <= exact && exact <= hi, "{exact} outside {ci:?}");
        let dv = b["ucm"]["delta_v"].as_f64().unwrap();
        // ΔVz written out independently: the Fisher z over [−3, 1.5].
        let z = 0.5 * ((3.0 + dv) / (1.5 - dv)).ln();
        assert!((b["ucm"]["delta_v_z"].as_f64().unwrap() - z).abs() < 1e-12);
        assert!(b["ucm"]["raw_units"]["delta_v"].is_number());
        assert!(b["icrv"]["surrogate_ratio_null_region"].is_array());
        assert!(b["degenerate"].is_null());
    }
    let c = j["comparisons"].as_array().unwrap();
    assert_eq!(c.len(), 2);
    assert_eq!(c[0]["blocks"], serde_json::json!([1, 2]));
    for x in c {
        let (p, adj) = (x["p_value"].as_f64().unwrap(), x["p_adjusted"].as_f64().unwrap());
        assert!(p > 0.0 && p <= adj && adj <= 1.0, "{x}");
        assert!(x["correction"].as_str().unwrap().contains("Holm"));
    }
    // The cost intervals only on request.
    assert!(j["blocks"][0]["tnc"]["ci95"].is_null());
    let o = kinanim(&[
        "coord",
        "--json",
        "--ci-costs",
        "--bootstrap",
        "40",
        "--permutations",
        "100",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    for b in j["blocks"].as_array().unwrap() {
        for cost in ["t_cost_m", "n_cost_m", "c_cost_m"] {
            let ci = &b["tnc"]["ci95"][cost];
            let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
            assert!(0.0 <= lo && lo <= hi, "{cost}: {ci}");
        }
    }
}
