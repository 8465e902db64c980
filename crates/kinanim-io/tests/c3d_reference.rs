//! The C3D reader against what independent readers (ezc3d 1.7.2; py-c3d 0.6.0 for the SGI/MIPS
//! files) computed from the shared sample files: `shared/reference/c3d/`.

use std::path::{Path, PathBuf};

use kinanim_core::Trial;
use kinanim_io::{c3d, ReadError, ReadOptions};
use kinanim_testkit::testdata;

fn c3d_dir(shared: &Path) -> PathBuf {
    shared.join("data").join("c3d")
}

fn read(shared: &Path, file: &str) -> Trial {
    let path = c3d_dir(shared).join(file);
    let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    c3d::parse(&path, &bytes, &ReadOptions::default()).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn summary(shared: &Path) -> serde_json::Map<String, serde_json::Value> {
    let path = shared.join("reference").join("c3d").join("summary.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    match serde_json::from_str(&text) {
        Ok(serde_json::Value::Object(m)) => m,
        other => panic!("{}: not a JSON object: {other:?}", path.display()),
    }
}

/// `NAME.points.csv`: one row per frame, 3 columns per used point, file units, `nan` invalid.
fn reference_points(shared: &Path, file: &str) -> Vec<Vec<f64>> {
    let stem = file.trim_end_matches(".c3d");
    let path = shared.join("reference").join("c3d").join(format!("{stem}.points.csv"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|c| {
                    let c = c.trim();
                    if c.eq_ignore_ascii_case("nan") {
                        f64::NAN
                    } else {
                        c.parse().unwrap_or_else(|e| panic!("{}: {c:?}: {e}", path.display()))
                    }
                })
                .collect()
        })
        .collect()
}

fn invalid_samples(t: &Trial) -> usize {
    t.markers.iter().map(|m| t.n_frames() - m.present_count()).sum()
}

/// Every file in summary.json: counts, labels, frames, rates, units, analog and every point
/// sample as the reference readers read them.
#[test]
fn c3d_every_reference_file_matches_the_reference_readers() {
    let Some(shared) =
        testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), "c3d_every_reference_file_matches_the_reference_readers")
    else {
        return;
    };
    let summary = summary(&shared);
    assert!(summary.len() >= 8, "summary.json lists {} files", summary.len());
    let mut failures: Vec<String> = Vec::new();
    for (file, s) in &summary {
        let t = read(&shared, file);
        t.check().unwrap_or_else(|e| panic!("{file}: {e}"));
        let mut fail = |what: String| failures.push(format!("{file}: {what}"));
        let int = |k: &str| s[k].as_u64().unwrap_or_else(|| panic!("{file}: {k}")) as usize;
        let num = |k: &str| s[k].as_f64().unwrap_or_else(|| panic!("{file}: {k}"));

        let labels: Vec<&str> = s["point_labels"]
            .as_array()
            .unwrap_or_else(|| panic!("{file}: point_labels"))
            .iter()
            .map(|v| v.as_str().unwrap_or(""))
            .collect();
        let ours: Vec<&str> = t.markers.iter().map(|m| m.label.as_str()).collect();
        if ours != labels {
            fail(format!("labels {ours:?}, reference {labels:?}"));
        }
        if t.markers.len() != int("point_count") {
            fail(format!("{} points, reference {}", t.markers.len(), int("point_count")));
        }
        if t.n_frames() != int("frame_count") {
            fail(format!("{} frames, reference {}", t.n_frames(), int("frame_count")));
        }
        let first = t.frame_numbers.first().copied().unwrap_or(-1);
        let last = t.frame_numbers.last().copied().unwrap_or(-1);
        if first != int("first_frame") as i64 || last != int("last_frame") as i64 {
            fail(format!("frames {first}..={last}, reference {}..={}", int("first_frame"), int("last_frame")));
        }
        // Rates are f32 in the file; both sides read the same f32.
        if (t.sample_rate_hz - num("point_rate_hz")).abs() > 1e-9 {
            fail(format!("rate {}, reference {}", t.sample_rate_hz, num("point_rate_hz")));
        }
        if t.source_unit.symbol() != s["point_units"].as_str().unwrap_or("?") {
            fail(format!("units {}, reference {}", t.source_unit, s["point_units"]));
        }
        let (a_count, a_rate, a_samples) = match &t.analog {
            Some(a) => (a.channels.len(), a.sample_rate_hz, a.channels.first().map_or(0, |c| c.len())),
            None => (0, 0.0, 0),
        };
        if a_count != int("analog_count") {
            fail(format!("{a_count} analog channels, reference {}", int("analog_count")));
        }
        if (a_rate - num("analog_rate_hz")).abs() > 1e-9 {
            fail(format!("analog rate {a_rate}, reference {}", num("analog_rate_hz")));
        }
        if a_samples != int("analog_samples") {
            fail(format!("{a_samples} analog samples, reference {}", int("analog_samples")));
        }
        if let Some(a) = &t.analog {
            if a.channels.iter().any(|c| c.len() != a_samples) {
                fail("analog channels of different lengths".into());
            }
        }
        if invalid_samples(&t) != int("invalid_point_samples") {
            fail(format!("{} invalid samples, reference {}", invalid_samples(&t), int("invalid_point_samples")));
        }

        // Every sample, back in file units. The bound is 1e-3 file units (1 µm for these mm
        // files): the CSV is rounded to 6 decimals (±5e-7), and a reference reader may hold
        // coordinates in float32 — py-c3d stores integer × POINT:SCALE in a float32 array, and
        // float-stored files are float32 in the file itself — whose half-ulp at the largest
        // coordinates here (|x| < 16384 mm, the Xsens file's ~10 m) is 4.9e-4; 1e-3 covers both.
        // Seen: 5e-7 (rounding only) for the ezc3d files, which compute in double, and 1.2e-4
        // for py-c3d's sample 02 SGI integer file (float32 half-ulp at 2048–4096 mm). So the
        // ezc3d files are held to 1e-6 as well: the CSV's rounding, nothing more.
        let bound = if s["reader"].as_str().is_some_and(|r| r.starts_with("ezc3d")) { 1e-6 } else { 1e-3 };
        let reference = reference_points(&shared, file);
        let per_unit = t.source_unit.metres_per_unit();
        if reference.len() != t.n_frames() {
            fail(format!("CSV has {} rows for {} frames", reference.len(), t.n_frames()));
            continue;
        }
        let mut worst = (0.0f64, String::new());
        let mut mismatched_missing = 0usize;
        for (f, row) in reference.iter().enumerate() {
            if row.len() != 3 * t.markers.len() {
                fail(format!("CSV row {f} has {} columns", row.len()));
                break;
            }
            for (i, m) in t.markers.iter().enumerate() {
                for k in 0..3 {
                    let want = row[3 * i + k];
                    let got = m.positions_m[f][k] / per_unit;
                    if want.is_nan() || got.is_nan() {
                        if want.is_nan() != got.is_nan() {
                            mismatched_missing += 1;
                            if mismatched_missing <= 3 {
                                fail(format!("frame {f} point {i} ({}) axis {k}: {got}, reference {want}", m.label));
                            }
                        }
                        continue;
                    }
                    let d = (got - want).abs();
                    if d > worst.0 {
                        worst = (d, format!("frame {f} point {i} axis {k}: {got} vs {want}"));
                    }
                }
            }
        }
        if mismatched_missing > 0 {
            fail(format!("{mismatched_missing} samples missing on one side only"));
        }
        if worst.0 > bound {
            fail(format!("largest difference {} (bound {bound}) at {}", worst.0, worst.1));
        }
        eprintln!("{file}: largest difference from the reference {:.2e}; warnings {:?}", worst.0, t.warnings);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Sample 01 holds the same data as Intel integers, DEC floats and SGI floats: all three must
/// load alike, sample for sample, with the same missing samples.
#[test]
fn c3d_eb015_intel_int_dec_float_and_sgi_float_agree() {
    let Some(shared) =
        testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), "c3d_eb015_intel_int_dec_float_and_sgi_float_agree")
    else {
        return;
    };
    let pi = read(&shared, "c3dorg_sample_01_Eb015pi.c3d");
    let vr = read(&shared, "c3dorg_sample_01_Eb015vr.c3d");
    let sr = read(&shared, "c3dorg_sample_01_Eb015sr.c3d");
    for (name, other) in [("vr", &vr), ("sr", &sr)] {
        assert_eq!(pi.n_frames(), other.n_frames(), "{name}");
        assert_eq!(pi.marker_names(), other.marker_names(), "{name}");
        assert_eq!(pi.sample_rate_hz, other.sample_rate_hz, "{name}");
        let mut worst = 0.0f64;
        for (a, b) in pi.markers.iter().zip(&other.markers) {
            assert_eq!(a.provenance, b.provenance, "{name} {}: missing samples", a.name);
            for (p, q) in a.positions_m.iter().zip(&b.positions_m) {
                for k in 0..3 {
                    if p[k].is_nan() {
                        continue;
                    }
                    worst = worst.max((p[k] - q[k]).abs() * 1e3);
                }
            }
        }
        // 2e-4 mm: integers × POINT:SCALE (1/12 mm, itself an f32) against the floats the
        // same program wrote, f32 with a half-ulp of 6.1e-5 mm below 1024 mm and 1.2e-4 mm
        // below 2048 mm.
        assert!(worst <= 2e-4, "pi vs {name}: {worst} mm");
        let (a, b) = (pi.analog.as_ref(), other.analog.as_ref());
        let (a, b) = (a.expect("pi analog"), b.expect("other analog"));
        assert_eq!(a.labels, b.labels, "{name} analog labels");
        assert_eq!(a.channels.len(), b.channels.len());
    }
    // The DEC and SGI floats are the same numbers in two encodings: equal bit for bit (NaN,
    // missing, compared as NaN).
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    for (a, b) in vr.markers.iter().zip(&sr.markers) {
        let differ =
            a.positions_m.iter().zip(&b.positions_m).filter(|(p, q)| (0..3).any(|k| !same(p[k], q[k]))).count();
        assert_eq!(differ, 0, "vr vs sr {}: {differ} samples differ", a.name);
    }
    let (a, b) = (vr.analog.expect("vr analog"), sr.analog.expect("sr analog"));
    for (c, (x, y)) in a.channels.iter().zip(&b.channels).enumerate() {
        let differ = x.iter().zip(y).filter(|(p, q)| !same(**p, **q)).count();
        assert_eq!(differ, 0, "vr vs sr analog channel {c}: {differ} samples differ");
    }
}

/// Sample 02's SGI file has POINT:LABELS's offset-to-next written little-endian (16129 read
/// big-endian); the parameters after it (ANALOG:LABELS, POINT:DATA_START) must still be read.
#[test]
fn c3d_sample02_sgi_bad_parameter_offset_still_reads_later_parameters() {
    let Some(shared) = testdata::shared_or_skip(
        env!("CARGO_MANIFEST_DIR"),
        "c3d_sample02_sgi_bad_parameter_offset_still_reads_later_parameters",
    ) else {
        return;
    };
    let sgi = read(&shared, "c3dorg_sample_02_sgi_int.c3d");
    let pc = read(&shared, "c3dorg_sample_02_pc_real.c3d");
    assert!(sgi.warnings.iter().any(|w| w.contains("POINT:LABELS")), "{:?}", sgi.warnings);
    let (a, b) = (sgi.analog.expect("sgi analog"), pc.analog.expect("pc analog"));
    assert_eq!(a.labels, b.labels);
    assert_eq!(a.labels[0], "FX1");
    let path = c3d_dir(&shared).join("c3dorg_sample_02_sgi_int.c3d");
    let bytes = std::fs::read(&path).expect("read");
    let info = c3d::read_info(&path, &bytes).expect("info");
    assert_eq!(info.processor, c3d::Processor::Mips);
    assert!(info.parameter("POINT", "DATA_START").is_some());
}

/// Options: the rate and unit given from outside win over the file's.
#[test]
fn c3d_options_override_rate_and_units() {
    let Some(shared) = testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), "c3d_options_override_rate_and_units")
    else {
        return;
    };
    let path = c3d_dir(&shared).join("c3dorg_sample_03_gait-raw.c3d");
    let bytes = std::fs::read(&path).expect("read");
    let plain = c3d::parse(&path, &bytes, &ReadOptions::default()).expect("parse");
    let options = ReadOptions { rate_hz: Some(100.0), units: Some(kinanim_core::LengthUnit::Centimetre) };
    let t = c3d::parse(&path, &bytes, &options).expect("parse");
    assert_eq!(t.sample_rate_hz, 100.0);
    assert_eq!(t.source_unit, kinanim_core::LengthUnit::Centimetre);
    let (a, b) = (&plain.markers[0], &t.markers[0]);
    let f = (0..plain.n_frames()).find(|&f| a.is_present(f)).expect("a sample");
    assert!((b.positions_m[f][0] - 10.0 * a.positions_m[f][0]).abs() < 1e-12);
    // Samples per frame stay 16: the analog rate follows the point rate.
    assert_eq!(t.analog.expect("analog").sample_rate_hz, 1600.0);
}

/// A real file cut in half: an error at the first frame that is not all there.
#[test]
fn c3d_truncated_data_section_is_an_error_at_the_first_incomplete_frame() {
    let Some(shared) = testdata::shared_or_skip(
        env!("CARGO_MANIFEST_DIR"),
        "c3d_truncated_data_section_is_an_error_at_the_first_incomplete_frame",
    ) else {
        return;
    };
    let path = c3d_dir(&shared).join("c3dorg_sample_01_Eb015pi.c3d");
    let bytes = std::fs::read(&path).expect("read");
    let half = &bytes[..bytes.len() / 2];
    match c3d::parse(&path, half, &ReadOptions::default()) {
        Err(ReadError::Binary { offset, expected, .. }) => {
            // Data from block 11 (byte 5120), frames of 26×4×2 + 64×2 = 336 bytes.
            let whole = (half.len() as u64 - 5120) / 336;
            assert_eq!(offset, 5120 + whole * 336, "{expected}");
            assert!(expected.contains("of 450"), "{expected}");
        }
        other => panic!("{other:?}"),
    }
    // Every cut before the end of the last frame is an error, never a panic.
    for cut in (0..5120 + 450 * 336).step_by(997) {
        assert!(c3d::parse(&path, &bytes[..cut], &ReadOptions::default()).is_err());
    }
}

/// Flipping bytes of real files anywhere gives a trial or an error, never a panic or hang.
#[test]
fn c3d_corrupted_real_files_never_panic() {
    let Some(shared) = testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), "c3d_corrupted_real_files_never_panic")
    else {
        return;
    };
    for file in
        ["c3dorg_sample_01_Eb015vr.c3d", "c3dorg_sample_02_sgi_int.c3d", "c3dorg_sample_34_Basketball_xsens.c3d"]
    {
        let path = c3d_dir(&shared).join(file);
        let bytes = std::fs::read(&path).expect("read");
        // A small deterministic generator (xorshift) picks positions and values in the header
        // and parameter section, where corruption changes the structure.
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let head = bytes.len().min(6144);
        for _ in 0..300 {
            let mut b = bytes.clone();
            for _ in 0..4 {
                let at = (next() % head as u64) as usize;
                b[at] = next() as u8;
            }
            let _ = c3d::parse(&path, &b, &ReadOptions::default());
        }
    }
}

/// Part of a file read: the markers asked for (here every third) come out as the whole read
/// has them, bit for bit, in the file's order, from every storage and processor of the shared
/// files (Intel, DEC and SGI/MIPS; integer and float); the rest are left out of the trial.
#[test]
fn reading_some_markers_gives_the_whole_reads_bits_for_those() {
    let Some(shared) = testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), "reading_some_markers") else { return };
    let files = [
        "BMClab_Gait.c3d",
        "c3dorg_sample_01_Eb015pi.c3d",
        "c3dorg_sample_01_Eb015sr.c3d",
        "c3dorg_sample_01_Eb015vr.c3d",
        "c3dorg_sample_02_pc_real.c3d",
        "c3dorg_sample_02_sgi_int.c3d",
        "c3dorg_sample_03_gait-raw.c3d",
    ];
    for file in files {
        let path = c3d_dir(&shared).join(file);
        let whole = kinanim_io::read_trial(&path, &ReadOptions::default()).unwrap();
        let asked = std::sync::Mutex::new(None);
        let select = |names: &[String], labels: &[String]| {
            *asked.lock().unwrap() = Some((names.to_vec(), labels.to_vec()));
            (0..names.len()).map(|k| k % 3 == 1).collect()
        };
        let (part, names) = kinanim_io::read_trial_selecting(&path, &ReadOptions::default(), &select).unwrap();
        let all: Vec<String> = whole.markers.iter().map(|m| m.name.clone()).collect();
        assert_eq!(names, all, "{file}");
        let (asked_names, asked_labels) = asked.lock().unwrap().take().unwrap();
        assert_eq!(asked_names, all, "{file}");
        assert_eq!(asked_labels, whole.markers.iter().map(|m| m.label.clone()).collect::<Vec<_>>(), "{file}");
        let wanted: Vec<&kinanim_core::Marker> = whole.markers.iter().skip(1).step_by(3).collect();
        assert!(!wanted.is_empty() && wanted.len() < whole.markers.len(), "{file}");
        assert_eq!(part.markers.len(), wanted.len(), "{file}");
        for (got, want) in part.markers.iter().zip(wanted) {
            assert_eq!(got.name, want.name, "{file}");
            assert_eq!(got.provenance, want.provenance, "{file} {}", want.name);
            let bits = |m: &kinanim_core::Marker| -> Vec<u64> {
                m.positions_m.iter().flat_map(|p| p.map(f64::to_bits)).collect()
            };
            assert_eq!(bits(got), bits(want), "{file} {}", want.name);
        }
        assert_eq!(part.frame_numbers, whole.frame_numbers, "{file}");
        assert_eq!(part.sample_rate_hz.to_bits(), whole.sample_rate_hz.to_bits(), "{file}");
        assert_eq!(part.up_axis, whole.up_axis, "{file}");
    }
}
