//! Files in the exact layouts Kinovea and Tracker write (tests/data/anchors: the layouts read
//! from their exporters' source, the values from analytic movements, both made apart from these
//! readers; see its README.md), read against the expected values in its expected.json.

use std::path::{Path, PathBuf};

use kinanim_core::{LengthUnit, Trial};
use kinanim_io::{read_trial, ReadError, ReadOptions};
use serde_json::Value;

fn anchors() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/anchors")
}

fn expected() -> Value {
    serde_json::from_slice(&std::fs::read(anchors().join("expected.json")).unwrap()).unwrap()
}

fn read(file: &str, e: &Value) -> Trial {
    let units = e["length_unit"].as_str().and_then(LengthUnit::parse);
    let options = ReadOptions { units, ..ReadOptions::default() };
    read_trial(&anchors().join(file), &options).unwrap_or_else(|err| panic!("{file}: {err}"))
}

fn check_common(file: &str, t: &Trial, e: &Value) {
    let want: Vec<&str> = e["markers"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
    let labels: Vec<&str> = t.markers.iter().map(|m| m.label.as_str()).collect();
    assert_eq!(labels, want, "{file}");
    assert_eq!(t.n_frames() as u64, e["n_frames"].as_u64().unwrap(), "{file}");
    // Rates from time columns are rounded to 9 digits; the fixtures' rates are whole numbers.
    assert!((t.sample_rate_hz - e["sample_rate_hz"].as_f64().unwrap()).abs() < 1e-6, "{file}: {}", t.sample_rate_hz);
    // Kinovea 2023.1–2025.1 writes whole milliseconds: 5e-4 s is that rounding.
    let first = e["first_time_s"].as_f64().unwrap();
    assert!((t.start_time_s - first).abs() <= 5e-4, "{file}: starts at {} s, not {first}", t.start_time_s);
    let last = e["last_time_s"].as_f64().unwrap();
    let got_last = t.time_s(t.n_frames() - 1);
    assert!((got_last - last).abs() <= 5e-4, "{file}: ends at {got_last} s, not {last}");
}

fn check_samples(file: &str, t: &Trial, e: &Value) {
    let tol = e["tolerance_m"].as_f64().unwrap();
    for s in e["samples"].as_array().unwrap() {
        let name = s["marker"].as_str().unwrap();
        let m = t.markers.iter().find(|m| m.label == name).unwrap();
        let i = s["row"].as_u64().or(s["frame"].as_u64()).unwrap() as usize;
        let i = if s["frame"].is_u64() { i - (t.frame_numbers[0] - 1) as usize } else { i };
        let p = m.positions_m[i];
        assert!((p[0] - s["x_m"].as_f64().unwrap()).abs() <= tol, "{file} {name} {i}: x {}", p[0]);
        assert!((p[1] - s["y_m"].as_f64().unwrap()).abs() <= tol, "{file} {name} {i}: y {}", p[1]);
    }
    for miss in e["missing"].as_array().unwrap() {
        let name = miss["marker"].as_str().unwrap();
        let m = t.markers.iter().find(|m| m.label == name).unwrap();
        let rows = miss["rows"].as_array().or(miss["frames_without_point"].as_array()).unwrap();
        let rows: Vec<usize> = rows.iter().map(|r| r.as_u64().unwrap() as usize).collect();
        for i in 0..t.n_frames() {
            assert_eq!(m.is_present(i), !rows.contains(&i), "{file} {name} frame index {i}");
        }
    }
}

#[test]
fn kinovea_csv_trajectories_in_both_locales() {
    let e = expected();
    for file in ["kinovea_trajectories_fr.csv", "kinovea_trajectories_en.csv"] {
        let t = read(file, &e[file]);
        check_common(file, &t, &e[file]);
        check_samples(file, &t, &e[file]);
        assert_eq!(t.dims, 2);
        assert_eq!(t.source_unit, LengthUnit::Centimetre);
    }
    // Without --units: metres, and the user is told the file does not say.
    let t = read_trial(&anchors().join("kinovea_trajectories_fr.csv"), &ReadOptions::default()).unwrap();
    assert!(t.warnings.iter().any(|w| w.contains("does not state its length unit")), "{:?}", t.warnings);
}

#[test]
fn kinovea_kva_tracks_are_calibrated() {
    let e = expected();
    for file in ["kinovea_2024_two_tracks_line_calibration.kva", "kinovea_095_two_tracks_line_calibration_fr.kva"] {
        let t =
            read_trial(&anchors().join(file), &ReadOptions::default()).unwrap_or_else(|err| panic!("{file}: {err}"));
        check_common(file, &t, &e[file]);
        check_samples(file, &t, &e[file]);
        assert_eq!(Some(t.source_unit), e[file]["length_unit"].as_str().and_then(LengthUnit::parse), "{file}");
    }
}

#[test]
fn kinovea_kinematics_exports_are_refused_with_a_hint() {
    for file in ["kinovea_angular_kinematics_de.csv", "kinovea_linear_kinematics_horizontal_en.csv"] {
        match read_trial(&anchors().join(file), &ReadOptions::default()) {
            Err(ReadError::Syntax { line: 1, expected, .. }) => {
                assert!(expected.contains("CSV trajectories") && expected.contains("kinanim filter"), "{expected}")
            }
            other => panic!("{file}: {other:?}"),
        }
    }
}

#[test]
fn kinovea_kinematics_exports_read_as_tables() {
    let e = expected();
    for file in ["kinovea_angular_kinematics_de.csv", "kinovea_linear_kinematics_horizontal_en.csv"] {
        let bytes = std::fs::read(anchors().join(file)).unwrap();
        let t = kinanim_io::kinovea::read_kinematics_table(&anchors().join(file), &bytes).unwrap();
        let e = &e[file];
        let want: Vec<&str> = e["markers"].as_array().unwrap().iter().map(|m| m.as_str().unwrap()).collect();
        assert_eq!(&t.columns[1..], want.as_slice(), "{file}");
        assert_eq!(t.rows.len() as u64, e["n_frames"].as_u64().unwrap());
        for s in e["samples"].as_array().unwrap() {
            let k = t.columns.iter().position(|c| c == s["marker"].as_str().unwrap()).unwrap();
            let row = &t.rows[s["row"].as_u64().unwrap() as usize];
            // Whole milliseconds in the file.
            assert!((row[0] - s["time_in_file_ms"].as_f64().unwrap() / 1000.0).abs() < 1e-12, "{file}");
            let (got, want) = match (s.get("value_deg"), s.get("x_m")) {
                (Some(d), _) => (row[k], d.as_f64().unwrap()),
                // The linear export is in the calibration's cm.
                (_, Some(x)) => (row[k] / 100.0, x.as_f64().unwrap()),
                _ => panic!("{s}"),
            };
            // The exporter writes 7 significant digits.
            assert!((got - want).abs() <= 1e-6 * want.abs().max(1.0), "{file}: {got} vs {want}");
        }
    }
}

#[test]
fn tracker_exports_one_and_many_tracks() {
    let e = expected();
    for file in ["tracker_multi_hip_knee_ankle.txt", "tracker_single_mass_B.txt"] {
        let t = read(file, &e[file]);
        check_common(file, &t, &e[file]);
        check_samples(file, &t, &e[file]);
    }
}
