//! Coordination on real-shaped sessions (issue "Release variables … reviewer", parts 5 and 8):
//! a leftover throw, a trial without a release, tiny blocks, the printed p at its floor.

mod common;
use common::{kinanim, stderr};
use std::path::PathBuf;

use serde_json::Value;

fn scratch(name: &str) -> PathBuf {
    common::scratch("coordination", name)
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
    // Regression: the report printed p at the Monte Carlo floor as "0.010" and had no intervals.
    assert!(page.contains("exact ICRV [95 % CI]") && page.contains("ΔV [95 % CI]"));
    assert!(!page.contains("<td>0.010</td>"), "p at the floor (1/101) printed as a value");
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
    // Each throw from its own x: speed is permuted too, a multiple of 1/216 ((3!)³ orderings).
    assert!(((p * 216.0) - (p * 216.0).round()).abs() < 1e-9, "{p}");
    assert!(j["blocks"][0]["icrv"]["exact_index"].is_number());
    // x at the block's mean: row order is free, (3!)² orderings, a multiple of 1/36.
    let o = kinanim(&["coord", "--json", "--block", "3", "--hold-x", "mean", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["hold_x"], "mean");
    let p = j["blocks"][0]["icrv"]["exact_p_value"].as_f64().unwrap();
    assert!(((p * 36.0) - (p * 36.0).round()).abs() < 1e-9, "{p}");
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
    assert_eq!(j["hold_x"], "own");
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
    // The cost intervals only on request: no key without it.
    assert!(j["blocks"][0]["tnc"].get("ci95").is_none());
    let o = kinanim(&[
        "coord",
        "--json",
        "--ci-costs",
        "--bootstrap",
        "100",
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

/// Part 9: `coord --sensitivity` gives every block under the three estimators, the fit run
/// being the main table's (same computation: 1e-12), the others different estimators.
#[test]
fn coord_sensitivity_compares_the_estimators() {
    let dir = scratch("sensitivity");
    let o = kinanim(&["synth", "--trials", "60", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let o = kinanim(&[
        "coord",
        "--json",
        "--sensitivity",
        "--bootstrap",
        "0",
        "--permutations",
        "100",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    let runs = j["sensitivity"].as_array().unwrap();
    let names: Vec<&str> = runs.iter().map(|r| r["estimator"].as_str().unwrap()).collect();
    assert_eq!(names, ["paper", "fit", "finger"]);
    for (b, fit) in j["blocks"].as_array().unwrap().iter().zip(runs[1]["blocks"].as_array().unwrap()) {
        let exact = b["icrv"]["exact_index"].as_f64().unwrap();
        assert!((fit["icrv_exact_index"].as_f64().unwrap() - exact).abs() < 1e-12);
        assert!((fit["miss_sd_m"].as_f64().unwrap() - b["miss_sd_m"].as_f64().unwrap()).abs() < 1e-12);
        for other in [&runs[0], &runs[2]] {
            let v = other["blocks"][b["block"].as_u64().unwrap() as usize - 1]["icrv_exact_index"].as_f64().unwrap();
            assert!(v.is_finite() && (v - exact).abs() > 1e-6, "{} equals fit", other["estimator"]);
        }
    }
    // Without the flag, no key.
    let o = kinanim(&["coord", "--json", "--bootstrap", "0", "--permutations", "100", dir.to_str().unwrap()]);
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(j.get("sensitivity").is_none());
}

/// The result function written out here on its own: the projectile from (x, h) with (v, θ) to
/// the wall x = 5 m, miss = arrival height − 1 m, g = 9.81 m/s² (truth.json's).
fn miss(v: f64, theta_deg: f64, h: f64, x: f64) -> f64 {
    let th = theta_deg.to_radians();
    let t = (5.0 - x) / (v * th.cos());
    h + v * th.sin() * t - 0.5 * 9.81 * t * t - 1.0
}

/// Part 9: `demo --sensitivity`'s noise study. The truth row against an ICRV computed here from
/// truth.json by this file's own miss and Monte Carlo shuffles (4000, a xorshift of its own):
/// within 4 standard errors of the Monte Carlo mean. The fit estimator on noiseless
/// digitizing recovers the release to < 0.001 m/s and < 0.01° (tests/release_between_frames.rs),
/// so its ICRV is the truth's to 1 %; the paper's two-frame difference loses (ICRV − 1) to noise:
/// less kept at 5 mm than at 0 mm.
#[test]
fn demo_noise_study_matches_an_independent_icrv() {
    let dir = scratch("noise_study");
    let o = kinanim(&["demo", "--sensitivity", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: Value = serde_json::from_slice(&std::fs::read(dir.join("sensitivity.json")).unwrap()).unwrap();
    let truth: Value = serde_json::from_slice(&std::fs::read(dir.join("session/truth.json")).unwrap()).unwrap();
    let runs = s["noise_study"].as_array().unwrap();
    let run = |name: &str| runs.iter().find(|r| r["estimator"] == name).unwrap_or_else(|| panic!("no run {name}"));
    let icrv = |r: &Value, b: usize| r["blocks"][b]["icrv_exact_index"].as_f64().unwrap();
    let trials = truth["trials"].as_array().unwrap();
    let mut state = 0x2545_F491_4F6C_DD1D_u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    for b in 0..5 {
        let block: Vec<[f64; 4]> = trials[30 * b..30 * (b + 1)]
            .iter()
            .map(|t| {
                [
                    t["release_speed_m_per_s"].as_f64().unwrap(),
                    t["release_angle_deg"].as_f64().unwrap(),
                    t["release_height_m"].as_f64().unwrap(),
                    t["release_position_m"][0].as_f64().unwrap(),
                ]
            })
            .collect();
        let var = |m: &[f64]| {
            let mean = m.iter().sum::<f64>() / m.len() as f64;
            m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m.len() as f64
        };
        // Each throw from its own release x (the default `--hold-x own`).
        let actual = var(&block.iter().map(|r| miss(r[0], r[1], r[2], r[3])).collect::<Vec<_>>());
        let mut cols: [Vec<f64>; 3] = [0, 1, 2].map(|k| block.iter().map(|r| r[k]).collect());
        let mut ratios = Vec::new();
        for _ in 0..4000 {
            for c in cols.iter_mut() {
                for i in (1..c.len()).rev() {
                    c.swap(i, (next() % (i as u64 + 1)) as usize);
                }
            }
            let m: Vec<f64> = (0..30).map(|i| miss(cols[0][i], cols[1][i], cols[2][i], block[i][3])).collect();
            ratios.push(var(&m) / actual);
        }
        let k = ratios.len() as f64;
        let mean = ratios.iter().sum::<f64>() / k;
        let se = (ratios.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (k - 1.0)).sqrt() / k.sqrt();
        let got = icrv(run("truth"), b);
        assert!((got - mean).abs() < 4.0 * se, "block {}: truth ICRV {got} vs independent {mean} ± {se}", b + 1);
        let fit0 = icrv(run("fit, 0 mm"), b);
        assert!((fit0 - got).abs() < 0.01 * got, "block {}: fit at 0 mm {fit0} vs truth {got}", b + 1);
    }
    let kept = |r: &Value| (0..5).map(|b| icrv(r, b) - 1.0).sum::<f64>();
    assert!(kept(run("paper, 5 mm")) < kept(run("paper, 0 mm")), "no attenuation of the paper estimator");
}

/// `--variables speed,angle,height,x`: the JSON names four variables and no hold-x rule; the
/// ICRV is the own-x one (the same index), T's shift has an x, ΔVz is over [−4, 4/3]; `--hold-x`
/// with x among the variables is refused, as is an unknown list.
#[test]
fn release_x_as_a_fourth_variable_from_the_command_line() {
    let dir = scratch("with_x");
    let o = kinanim(&["synth", "--trials", "60", "--out", dir.to_str().unwrap()]);
    assert!(o.status.success());
    let base = ["coord", "--json", "--bootstrap", "0", "--permutations", "200", dir.to_str().unwrap()];
    let o = kinanim(&[&base[..], &["--variables", "speed,angle,height,x"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let x: Value = serde_json::from_slice(&o.stdout).unwrap();
    let o = kinanim(&base);
    let own: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(x["variables"], serde_json::json!(["speed", "angle", "height", "x"]));
    assert!(x["hold_x"].is_null());
    let (bx, bo) = (&x["blocks"][0], &own["blocks"][0]);
    assert_eq!(bx["icrv"]["exact_index"], bo["icrv"]["exact_index"]);
    assert!(bx["tnc"]["t_shift"]["x_m"].is_number() && bx["tnc"]["t_shift_sd"]["x"].is_number(), "{bx}");
    assert!(bo["tnc"]["t_shift"].get("x_m").is_none());
    let dv = bx["ucm"]["delta_v"].as_f64().unwrap();
    // Written out independently: the Fisher z over [−4, 4/3].
    let z = 0.5 * ((4.0 + dv) / (4.0 / 3.0 - dv)).ln();
    assert!((bx["ucm"]["delta_v_z"].as_f64().unwrap() - z).abs() < 1e-12, "{bx}");
    // Regression: the block comparison's ΔV was the three-variable one.
    let dv_last = x["blocks"][1]["ucm"]["delta_v"].as_f64().unwrap();
    let cmp = x["comparisons"].as_array().unwrap().iter().find(|c| c["statistic"] == "ΔV").unwrap();
    // The same numbers, subtracted: rounding only.
    assert!((cmp["difference"].as_f64().unwrap() - (dv_last - dv)).abs() < 1e-12, "{cmp} {dv} {dv_last}");
    let o = kinanim(&[&base[..], &["--variables", "speed,angle,height,x", "--hold-x", "mean"]].concat());
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--hold-x") && stderr(&o).lines().count() == 1, "{}", stderr(&o));
    let o = kinanim(&[&base[..], &["--variables", "speed,x"]].concat());
    assert_eq!(o.status.code(), Some(2));
}
