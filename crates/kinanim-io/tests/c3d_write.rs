//! The C3D writer: round trips through our reader, the layout it writes, what it refuses, and
//! ezc3d reading what it writes (`tests/ezc3d_check.py`).
//!
//! Precision: samples are `f32` in the file's unit, so a coordinate reads back within the
//! rounding to `f32` (2^-24 ≈ 6e-8 relative) plus a few `f64` ulps of unit conversion: the
//! tolerance is 1e-7 × |value|. Missing samples read back missing exactly; zero reads back zero.

use std::path::{Path, PathBuf};
use std::process::Command;

use kinanim_core::{Analog, LengthUnit, Marker, Provenance, Trial};
use kinanim_io::{c3d, c3d_write, write_trial, ReadOptions, WriteError};
use kinanim_testkit::{testdata, tools};

/// Relative tolerance of a sample written as `f32` in the file's unit and read back in metres.
const REL: f64 = 1e-7;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= REL * a.abs().max(b.abs())
}

fn parse(bytes: &[u8]) -> Trial {
    c3d::parse(Path::new("written.c3d"), bytes, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn info(bytes: &[u8]) -> c3d::C3dInfo {
    c3d::read_info(Path::new("written.c3d"), bytes).unwrap_or_else(|e| panic!("{e}"))
}

fn read_shared(shared: &Path, file: &str) -> Trial {
    let path = shared.join("data").join("c3d").join(file);
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    c3d::parse(&path, &bytes, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// A folder for this test's files under cargo's target tmp dir, emptied.
fn scratch(test: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(test);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    dir
}

/// `n` markers × `frames` frames of varied coordinates (metres, up to ±15 m, some tiny), at
/// 69.9 Hz from frame 7; `missing(f, i)` samples missing, every 5th present one interpolated.
fn synthetic(dims: usize, n: usize, frames: usize, missing: impl Fn(usize, usize) -> bool) -> Trial {
    let markers = (0..n)
        .map(|i| {
            let pos = (0..frames)
                .map(|f| {
                    if missing(f, i) {
                        return [f64::NAN; 3];
                    }
                    let t = f as f64 / 69.9;
                    let z = if dims == 3 { -0.25 + 1e-6 * i as f64 - 0.01 * t } else { 0.0 };
                    [(1.0 + t + i as f64).sin() * 15.0, 0.1 + 0.2 + 1e-5 * f as f64, z]
                })
                .collect();
            let mut m = Marker::from_raw(format!("M{i}_{}", "x".repeat(i % 4)), format!("M{i}"), pos);
            for (f, p) in m.provenance.iter_mut().enumerate() {
                if *p == Provenance::Raw && f % 5 == 4 {
                    *p = Provenance::Interpolated;
                }
            }
            m
        })
        .collect();
    Trial {
        dims,
        sample_rate_hz: 69.9,
        frame_numbers: (7..7 + frames as i64).collect(),
        start_time_s: 0.0,
        markers,
        source_unit: LengthUnit::Metre,
        analog: None,
        warnings: vec![],
        up_axis: None,
        target_m: None,
    }
}

fn with_analog(mut t: Trial, channels: usize, per_frame: usize) -> Trial {
    let samples = t.n_frames() * per_frame;
    t.analog = Some(Analog {
        sample_rate_hz: t.sample_rate_hz * per_frame as f64,
        labels: (0..channels).map(|c| format!("CH{c}")).collect(),
        units: (0..channels).map(|c| if c % 2 == 0 { "N".to_string() } else { "V".to_string() }).collect(),
        channels: (0..channels)
            .map(|c| (0..samples).map(|s| (s as f64 * 0.37 + c as f64).cos() * 10f64.powi(c as i32 - 1)).collect())
            .collect(),
    });
    t
}

/// `back` (read from what was written of `t`) holds `t`'s names, frames, rate (as `f32`) and
/// every sample within [`REL`] (2-D: z = 0), missing exactly where `t`'s are, and its analog
/// channels within `f32`.
#[track_caller]
fn assert_round_trip(t: &Trial, back: &Trial, unit: LengthUnit) {
    back.check().unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(back.dims, 3);
    assert_eq!(back.source_unit, unit);
    assert_eq!(back.sample_rate_hz, t.sample_rate_hz as f32 as f64, "rate");
    assert_eq!(back.frame_numbers, t.frame_numbers, "frames");
    assert_eq!(back.marker_names(), t.marker_names(), "names");
    let labels: Vec<&str> = back.markers.iter().map(|m| m.label.as_str()).collect();
    assert_eq!(labels, t.marker_names(), "the labels are the names");
    assert!(back.warnings.is_empty(), "{:?}", back.warnings);
    for (a, b) in t.markers.iter().zip(&back.markers) {
        for f in 0..t.n_frames() {
            assert_eq!(a.is_present(f), b.is_present(f), "{} frame {f}", a.name);
            let (p, q) = (a.positions_m[f], b.positions_m[f]);
            if !a.is_present(f) {
                assert!(q.iter().all(|c| c.is_nan()), "{} frame {f}: {q:?}", a.name);
                continue;
            }
            assert_eq!(b.provenance[f], Provenance::Raw);
            let want = if t.dims == 2 { [p[0], p[1], 0.0] } else { p };
            for k in 0..3 {
                assert!(close(want[k], q[k]), "{} frame {f} axis {k}: {} vs {}", a.name, want[k], q[k]);
            }
        }
    }
    match (&t.analog, &back.analog) {
        (None, None) => {}
        (Some(a), Some(b)) => {
            assert_eq!(b.sample_rate_hz, a.sample_rate_hz as f32 as f64);
            assert_eq!(b.labels, a.labels);
            assert_eq!(b.units, a.units);
            assert_eq!(b.channels.len(), a.channels.len());
            for (c, (x, y)) in a.channels.iter().zip(&b.channels).enumerate() {
                assert_eq!(x.len(), y.len(), "channel {c}");
                for (s, (u, v)) in x.iter().zip(y).enumerate() {
                    assert_eq!(*v, *u as f32 as f64, "channel {c} sample {s}");
                }
            }
        }
        (a, b) => panic!("analog {:?} vs {:?}", a.is_some(), b.is_some()),
    }
}

#[test]
fn c3d_round_trip_3d_in_mm_cm_and_m() {
    let t = synthetic(3, 4, 50, |_, _| false);
    let b = c3d_write::to_bytes(&t);
    assert_round_trip(&t, &parse(&b), LengthUnit::Millimetre);
    let i = info(&b);
    assert_eq!(i.parameter("POINT", "UNITS").expect("units").strings(), ["mm"]);
    assert_eq!(i.parameter("ANALOG", "USED").and_then(|p| p.first_number()), Some(0.0));
    for unit in [LengthUnit::Centimetre, LengthUnit::Metre] {
        let b = c3d_write::to_bytes_in(&t, unit);
        assert_round_trip(&t, &parse(&b), unit);
        assert_eq!(info(&b).parameter("POINT", "UNITS").expect("units").strings(), [unit.symbol()]);
    }
}

/// A long file (38 MB of points) is decoded by every core, each a run of frames: it reads back
/// as written, samples missing on either side of the runs' boundary (frame 100 000 of 200 000
/// on two cores) too. (Regression guard for the split decoding; the file's interleaving is the
/// same for every run.)
#[test]
fn a_long_c3d_decoded_on_every_core_reads_back_as_written() {
    let t = synthetic(3, 12, 200_000, |f, i| (99_998..100_003).contains(&f) && i % 3 == 0 || f == 199_999 && i == 5);
    assert_round_trip(&t, &parse(&c3d_write::to_bytes(&t)), LengthUnit::Millimetre);
}

#[test]
fn c3d_round_trip_2d_writes_z_0() {
    let mut t = synthetic(2, 3, 20, |f, i| f == i);
    // z of a 2-D trial is 0 by convention; the writer writes 0 whatever is stored.
    t.markers[0].positions_m[5][2] = 7.0;
    let back = parse(&c3d_write::to_bytes(&t));
    assert_round_trip(&t, &back, LengthUnit::Millimetre);
    assert!(back.markers.iter().all(|m| m.positions_m.iter().all(|p| p[2] == 0.0 || p[2].is_nan())));
}

#[test]
fn c3d_round_trip_keeps_gaps_missing() {
    // Gaps at the start, in the middle, at the end, and a marker missing throughout.
    let t = synthetic(3, 4, 40, |f, i| match i {
        0 => f < 3,
        1 => (10..17).contains(&f),
        2 => f >= 35,
        _ => true,
    });
    let b = c3d_write::to_bytes(&t);
    let back = parse(&b);
    assert_round_trip(&t, &back, LengthUnit::Millimetre);
    assert_eq!(back.markers[3].present_count(), 0);
    assert_eq!(back.markers[1].present_count(), 40 - 7);
    // A missing sample is written (0, 0, 0) with residual −1; a present one with residual 0.
    let at = (info(&b).header.data_start_block as usize - 1) * 512;
    let word = |k: usize| f32::from_le_bytes([b[at + 4 * k], b[at + 4 * k + 1], b[at + 4 * k + 2], b[at + 4 * k + 3]]);
    assert_eq!([word(0), word(1), word(2), word(3)], [0.0, 0.0, 0.0, -1.0]);
    assert_eq!(word(7), 0.0);
}

#[test]
fn c3d_round_trip_analog_channels() {
    let t = with_analog(synthetic(3, 2, 30, |f, _| f == 3), 3, 4);
    let b = c3d_write::to_bytes(&t);
    assert_round_trip(&t, &parse(&b), LengthUnit::Millimetre);
    let i = info(&b);
    let h = &i.header;
    assert_eq!((h.analog_values_per_frame, h.analog_samples_per_frame), (12, 4));
    let num = |n: &str| i.parameter("ANALOG", n).expect(n).numbers();
    assert_eq!(num("USED"), [3.0]);
    assert_eq!(num("SCALE"), [1.0; 3]);
    assert_eq!(num("OFFSET"), [0.0; 3]);
    assert_eq!(num("GEN_SCALE"), [1.0]);
    assert_eq!(num("RATE"), [(69.9 * 4.0) as f32 as f64]);
    assert_eq!(i.parameter("ANALOG", "FORMAT").expect("format").strings(), ["SIGNED"]);
    // Analog only, no markers.
    let mut t = with_analog(synthetic(3, 0, 5, |_, _| false), 1, 2);
    t.markers.clear();
    assert_round_trip(&t, &parse(&c3d_write::to_bytes(&t)), LengthUnit::Millimetre);
}

#[test]
fn c3d_round_trip_of_bmclab_gait() {
    let Some(shared) = testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), "c3d_round_trip_of_bmclab_gait") else {
        return;
    };
    let t = read_shared(&shared, "BMClab_Gait.c3d");
    assert_eq!(t.markers.len(), 33);
    assert!(t.markers.iter().any(|m| m.present_count() < t.n_frames()), "the file has gaps");
    let a = t.analog.as_ref().expect("analog");
    assert_eq!(a.channels.len(), 28);
    let b = c3d_write::to_bytes(&t);
    c3d_write::check(&t).unwrap_or_else(|e| panic!("{e}"));
    let back = parse(&b);
    let mut want = t.clone();
    want.warnings.clear();
    assert_round_trip(&want, &back, LengthUnit::Millimetre);
    // What was read back is already f32: writing it again gives the same bytes.
    assert_eq!(c3d_write::to_bytes(&back), b);
}

#[test]
fn c3d_more_than_255_markers_continue_into_labels2() {
    let t = synthetic(3, 300, 3, |f, i| (f + i) % 7 == 0);
    let b = c3d_write::to_bytes(&t);
    let i = info(&b);
    assert_eq!(i.parameter("POINT", "LABELS").expect("LABELS").strings().len(), 255);
    assert_eq!(i.parameter("POINT", "LABELS2").expect("LABELS2").strings().len(), 45);
    assert_eq!(i.parameter("POINT", "DESCRIPTIONS2").expect("DESCRIPTIONS2").strings().len(), 45);
    assert!(i.parameter("POINT", "LABELS3").is_none());
    assert_eq!(i.header.point_count, 300);
    assert_round_trip(&t, &parse(&b), LengthUnit::Millimetre);
    // Long names: fewer per parameter, so that a record stays under 32767 bytes.
    let mut t = synthetic(3, 300, 1, |_, _| false);
    for (k, m) in t.markers.iter_mut().enumerate() {
        m.name = format!("{k:03}{}", "n".repeat(200));
    }
    let b = c3d_write::to_bytes(&t);
    let i = info(&b);
    assert!(i.warnings.is_empty(), "{:?}", i.warnings);
    let per = i.parameter("POINT", "LABELS").expect("LABELS").strings().len();
    assert!(per < 255 && per * 203 < 32767, "{per}");
    assert_round_trip(&t, &parse(&b), LengthUnit::Millimetre);
}

#[test]
fn c3d_more_than_65535_frames_use_trial_fields_and_long_frames() {
    let t = synthetic(3, 1, 70_000, |f, _| f % 1000 == 0);
    let b = c3d_write::to_bytes(&t);
    let i = info(&b);
    // POINT:FRAMES saturates (65535, written −1), so do the header's frames.
    assert_eq!(i.parameter("POINT", "FRAMES").expect("FRAMES").value, c3d::ParamValue::Int(vec![-1]));
    assert_eq!(i.parameter("POINT", "LONG_FRAMES").expect("LONG_FRAMES").numbers(), [70_000.0]);
    assert_eq!((i.header.first_frame, i.header.last_frame), (7, 65535));
    let field = |n: &str| {
        let v = i.parameter("TRIAL", n).expect(n).numbers();
        v[0] as u32 | (v[1] as u32) << 16
    };
    assert_eq!((field("ACTUAL_START_FIELD"), field("ACTUAL_END_FIELD")), (7, 70_006));
    // Not padded: ezc3d reads frames to the end of the file when POINT:FRAMES is 65535.
    assert_eq!(b.len(), (i.header.data_start_block as usize - 1) * 512 + 70_000 * 16);
    assert_round_trip(&t, &parse(&b), LengthUnit::Millimetre);
}

#[test]
fn c3d_bytes_are_deterministic() {
    let t = with_analog(synthetic(3, 5, 25, |f, i| f % (i + 2) == 0), 2, 3);
    let b = c3d_write::to_bytes(&t);
    assert_eq!(b, c3d_write::to_bytes(&t.clone()));
    assert_eq!(b.len() % 512, 0, "padded to whole blocks");
    // write_trial writes the same bytes.
    let dir = scratch("c3d_bytes_are_deterministic");
    let path = dir.join("t.c3d");
    write_trial(&path, &t).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(std::fs::read(&path).unwrap_or_else(|e| panic!("{e}")), b);
    let _ = std::fs::remove_dir_all(&dir);
}

fn empty_trial() -> Trial {
    Trial {
        dims: 3,
        sample_rate_hz: 120.0,
        frame_numbers: vec![],
        start_time_s: 0.0,
        markers: vec![],
        source_unit: LengthUnit::Millimetre,
        analog: None,
        warnings: vec![],
        up_axis: None,
        target_m: None,
    }
}

/// Zero markers and zero frames: written (header, parameters, no data) and read back empty.
#[test]
fn c3d_zero_markers_and_zero_frames_write_a_readable_empty_file() {
    let t = empty_trial();
    c3d_write::check(&t).unwrap_or_else(|e| panic!("{e}"));
    let b = c3d_write::to_bytes(&t);
    let i = info(&b);
    assert_eq!((i.header.point_count, i.header.first_frame, i.header.last_frame), (0, 1, 0));
    assert_eq!(b.len(), 512 * (i.header.data_start_block as usize - 1), "no data blocks");
    let back = parse(&b);
    assert_eq!((back.markers.len(), back.n_frames(), back.sample_rate_hz), (0, 0, 120.0));
    assert!(back.analog.is_none());
    assert!(back.warnings.is_empty(), "{:?}", back.warnings);
}

#[test]
fn c3d_write_trial_refuses_what_c3d_cannot_hold() {
    let dir = scratch("c3d_write_trial_refuses_what_c3d_cannot_hold");
    let mut frames_only = empty_trial();
    frames_only.frame_numbers = vec![1, 2, 3];
    let mut odd_rate = with_analog(synthetic(3, 1, 4, |_, _| false), 1, 2);
    if let Some(a) = odd_rate.analog.as_mut() {
        a.sample_rate_hz = 100.0;
    }
    let mut huge = synthetic(3, 1, 2, |_, _| false);
    huge.markers[0].positions_m[1] = [1e40, 0.0, 0.0];
    let cases = [
        (frames_only, "3 frames without any marker or analog channel"),
        (odd_rate, "not a whole number of samples per frame"),
        (huge, "does not fit a 32-bit float"),
    ];
    for (t, what) in cases {
        let path = dir.join("refused.c3d");
        match write_trial(&path, &t) {
            Err(e @ WriteError::Unsupported { .. }) => {
                let msg = e.to_string();
                assert!(msg.contains("C3D cannot hold") && msg.contains(what), "{msg}");
            }
            other => panic!("expected Unsupported ({what}), got {other:?}"),
        }
        assert!(!path.exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------------
// ezc3d.

/// What the script compares for one file, in the file's unit (`null` where missing).
fn expected(file: &Path, t: &Trial, unit: LengthUnit) -> serde_json::Value {
    use serde_json::{json, Value};
    let per = unit.metres_per_unit();
    let points: Vec<Value> = t
        .markers
        .iter()
        .map(|m| {
            let frames: Vec<Value> = (0..t.n_frames())
                .map(|f| {
                    if !m.is_present(f) {
                        return Value::Null;
                    }
                    let p = m.positions_m[f];
                    let z = if t.dims == 2 { 0.0 } else { p[2] / per };
                    json!([p[0] / per, p[1] / per, z])
                })
                .collect();
            Value::Array(frames)
        })
        .collect();
    let analog = t
        .analog
        .as_ref()
        .filter(|a| !a.channels.is_empty())
        .map(|a| json!({ "labels": a.labels, "units": a.units, "rate": a.sample_rate_hz, "channels": a.channels }));
    json!({
        "file": file.to_string_lossy(),
        "labels": t.marker_names(),
        "rate": t.sample_rate_hz,
        "frames": t.n_frames(),
        "unit": unit.symbol(),
        "points": points,
        "analog": analog,
    })
}

/// ezc3d reads every file we write as we meant it: labels, rate, frame count, units, every
/// sample (NaN with residual −1 where missing), analog channels.
#[test]
fn c3d_ezc3d_reads_what_we_write() {
    let test = "c3d_ezc3d_reads_what_we_write";
    let Some(python) = tools::find_or_skip("python3", test) else {
        return;
    };
    let has_ezc3d = Command::new(&python).args(["-c", "import ezc3d"]).output().is_ok_and(|o| o.status.success());
    if !has_ezc3d {
        testdata::skip_or_fail(test, "python module ezc3d missing");
        return;
    }
    let mut cases: Vec<(&str, Trial, LengthUnit)> = vec![
        (
            "gaps",
            synthetic(3, 4, 40, |f, i| (i == 0 && f < 3) || (i == 1 && (10..17).contains(&f)) || i == 3),
            LengthUnit::Millimetre,
        ),
        ("gaps_in_m", synthetic(3, 2, 10, |f, _| f == 4), LengthUnit::Metre),
        ("planar", synthetic(2, 2, 15, |f, i| f == i), LengthUnit::Millimetre),
        ("analog", with_analog(synthetic(3, 2, 30, |f, _| f == 3), 3, 4), LengthUnit::Millimetre),
        ("labels2", synthetic(3, 300, 3, |f, i| (f + i) % 7 == 0), LengthUnit::Millimetre),
        ("long", synthetic(3, 1, 70_000, |f, _| f % 1000 == 0), LengthUnit::Millimetre),
        ("frames_65535", with_analog(synthetic(3, 1, 65_535, |f, _| f == 65_534), 1, 2), LengthUnit::Millimetre),
        ("frames_65534", synthetic(3, 1, 65_534, |_, _| false), LengthUnit::Millimetre),
        ("no_frames", synthetic(3, 2, 0, |_, _| false), LengthUnit::Millimetre),
        ("empty", empty_trial(), LengthUnit::Millimetre),
    ];
    if let Some(shared) = testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), &format!("{test} (BMClab_Gait)")) {
        cases.push(("BMClab_Gait", read_shared(&shared, "BMClab_Gait.c3d"), LengthUnit::Millimetre));
    }
    let dir = scratch(test);
    let mut manifest = Vec::new();
    for (name, t, unit) in &cases {
        let path = dir.join(format!("{name}.c3d"));
        c3d_write::check_in(t, *unit).unwrap_or_else(|e| panic!("{name}: {e}"));
        std::fs::write(&path, c3d_write::to_bytes_in(t, *unit)).unwrap_or_else(|e| panic!("{e}"));
        manifest.push(expected(&path, t, *unit));
    }
    let manifest_path = dir.join("expected.json");
    let text = serde_json::to_string(&manifest).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(&manifest_path, text).unwrap_or_else(|e| panic!("{e}"));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join("ezc3d_check.py");
    let out = Command::new(&python).arg(&script).arg(&manifest_path).output().unwrap_or_else(|e| panic!("{e}"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    assert!(out.status.success(), "ezc3d_check.py failed ({}):\n{stdout}\n{stderr}", out.status);
    assert_eq!(stdout.lines().filter(|l| l.starts_with("ok ")).count(), cases.len(), "{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}
