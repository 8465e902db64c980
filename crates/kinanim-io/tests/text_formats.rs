//! The text formats against the real files in `shared/data/`, round trips, and bad input.

use std::path::{Path, PathBuf};

use kinanim_core::{LengthUnit, Marker, Provenance, Trial};
use kinanim_io::{csv, text, trc, ReadError, ReadOptions};

fn shared(test: &str) -> Option<PathBuf> {
    kinanim_testkit::testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), test)
}

fn read_file(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn no_options() -> ReadOptions {
    ReadOptions::default()
}

/// Asserts two trials hold the same data bit for bit: dims, rate, frames, start time, names,
/// positions (NaN where missing) and provenance.
fn assert_same(a: &Trial, b: &Trial) {
    assert_eq!(a.dims, b.dims, "dims");
    assert_eq!(
        a.sample_rate_hz.to_bits(),
        b.sample_rate_hz.to_bits(),
        "rate {} vs {}",
        a.sample_rate_hz,
        b.sample_rate_hz
    );
    assert_eq!(a.frame_numbers, b.frame_numbers, "frames");
    assert_eq!(a.start_time_s.to_bits(), b.start_time_s.to_bits(), "start {} vs {}", a.start_time_s, b.start_time_s);
    assert_eq!(a.marker_names(), b.marker_names(), "names");
    for (ma, mb) in a.markers.iter().zip(&b.markers) {
        assert_eq!(ma.provenance, mb.provenance, "provenance of {}", ma.name);
        for (i, (pa, pb)) in ma.positions_m.iter().zip(&mb.positions_m).enumerate() {
            for k in 0..3 {
                let same = (pa[k].is_nan() && pb[k].is_nan()) || pa[k].to_bits() == pb[k].to_bits();
                assert!(same, "{} frame {i} axis {k}: {} vs {}", ma.name, pa[k], pb[k]);
            }
        }
    }
}

/// Like [`assert_same`], but positions within half of the 1e-9 m that a writer rounds converted
/// coordinates to (the conversion noise `0.49219999999999997` for 49.22 cm goes), and the
/// rewritten trial must write the same bytes again.
fn assert_same_at_writer_precision(a: &Trial, b: &Trial, rewrite: impl Fn(&Trial) -> Vec<u8>) {
    assert_eq!(a.dims, b.dims, "dims");
    assert_eq!(a.frame_numbers, b.frame_numbers, "frames");
    assert_eq!(a.marker_names(), b.marker_names(), "names");
    for (ma, mb) in a.markers.iter().zip(&b.markers) {
        assert_eq!(ma.provenance, mb.provenance, "provenance of {}", ma.name);
        for (i, (pa, pb)) in ma.positions_m.iter().zip(&mb.positions_m).enumerate() {
            for k in 0..3 {
                // 5e-10 m: half the rounding step; the conversion's own error is ~1e-16 m.
                let same = (pa[k].is_nan() && pb[k].is_nan()) || (pa[k] - pb[k]).abs() <= 5e-10;
                assert!(same, "{} frame {i} axis {k}: {} vs {}", ma.name, pa[k], pb[k]);
            }
        }
    }
    assert_eq!(rewrite(a), rewrite(b), "a second round trip writes the same bytes");
}

fn syntax(r: Result<Trial, ReadError>) -> (usize, usize, String, String) {
    match r {
        Err(ReadError::Syntax { line, column, expected, found, .. }) => (line, column, expected, found),
        other => panic!("expected a syntax error, got {other:?}"),
    }
}

// ---------------------------------------------------------------------------------------------
// Real files.

#[test]
fn winter_table_a1_reads_as_cm_at_69_9_hz() {
    let Some(s) = shared("winter_table_a1_reads_as_cm_at_69_9_hz") else {
        return;
    };
    let path = s.join("data/text/WinterTableA1.txt");
    let t = text::parse(&path, &read_file(&path), &no_options()).unwrap();
    t.check().unwrap();
    assert_eq!(t.dims, 2);
    assert_eq!(t.markers.len(), 8);
    assert_eq!(t.n_frames(), 106);
    assert_eq!(t.sample_rate_hz, 69.9);
    assert_eq!(t.source_unit, LengthUnit::Centimetre);
    assert_eq!(
        t.marker_names(),
        ["RIB CAGE", "RIGHT HIP", "RIGHT KNEE", "RIGHT FIBULA", "RIGHT ANKLE", "RIGHT HEEL", "RIGHT MT5", "RIGHT TOE"]
    );
    assert_eq!(t.frame_numbers.first(), Some(&1));
    assert_eq!(t.frame_numbers.last(), Some(&106));
    assert_eq!(t.start_time_s, 0.0);
    // First row: 46.98 104.41 (rib cage) … 11.73 3.63 (toe), cm.
    assert_eq!(t.markers[0].positions_m[0], [0.4698, 1.0441, 0.0]);
    assert_eq!(t.markers[7].positions_m[0], [0.1173, 0.0363, 0.0]);
    assert!(t.markers.iter().all(|m| m.present_count() == 106));
    assert!(t.warnings.iter().any(|w| w.contains("Winter") && w.contains("69.9 Hz")), "{:?}", t.warnings);

    // Options override the layout's defaults, and then no note is needed.
    let opts = ReadOptions { rate_hz: Some(69.9), units: Some(LengthUnit::Centimetre) };
    let t2 = text::parse(&path, &read_file(&path), &opts).unwrap();
    assert!(!t2.warnings.iter().any(|w| w.contains("Winter")));
    assert_same(&t, &t2);
}

#[test]
fn tracker_balltoss_reads_one_marker_at_30_hz() {
    let Some(s) = shared("tracker_balltoss_reads_one_marker_at_30_hz") else {
        return;
    };
    let path = s.join("data/text/balltoss_tracker.txt");
    let t = text::parse(&path, &read_file(&path), &no_options()).unwrap();
    t.check().unwrap();
    assert_eq!(t.marker_names(), ["mass_A"]);
    assert_eq!(t.dims, 2);
    assert_eq!(t.n_frames(), 22);
    assert!((t.sample_rate_hz - 30.0).abs() < 1e-6, "{}", t.sample_rate_hz);
    assert_eq!(t.start_time_s, 0.0);
    assert_eq!(t.frame_numbers, (1..=22).collect::<Vec<i64>>());
    assert_eq!(t.markers[0].positions_m[0], [-5.261958998E-1, -2.277904328E-3, 0.0]);
    assert_eq!(t.markers[0].positions_m[21], [6.844543425E-1, -5.731189029E-1, 0.0]);
    assert_eq!(t.source_unit, LengthUnit::Metre);
    assert!(!t.warnings.iter().any(|w| w.contains("irregular")));
}

#[test]
fn pezzack_reads_as_a_table_not_as_markers() {
    let Some(s) = shared("pezzack_reads_as_a_table_not_as_markers") else {
        return;
    };
    let path = s.join("data/text/Pezzack.txt");
    let bytes = read_file(&path);
    let t = text::read_table(&path, &bytes).unwrap();
    assert_eq!(t.columns, ["Time", "Raw", "Noisy", "Accel"]);
    assert_eq!(t.rows.len(), 142);
    assert_eq!(t.header_line, 5);
    assert_eq!(t.preamble.len(), 3);
    assert_eq!(t.rows[0], [0.0, 0.1517, 0.1458, 0.0]);
    assert_eq!(t.rows[141], [2.8341, 0.1356, 0.1270, 4.7378]);
    let time = t.column("time").unwrap();
    assert!((time[1] - 0.0201).abs() < 1e-12);
    // As marker data it is a located error pointing at the first non-time column.
    let (line, column, _, found) = syntax(text::parse(&path, &bytes, &no_options()));
    assert_eq!((line, column, found.as_str()), (5, 7, "Raw"));
}

#[test]
fn trc_gait2354_reads_41_markers_151_frames() {
    let Some(s) = shared("trc_gait2354_reads_41_markers_151_frames") else {
        return;
    };
    let path = s.join("data/trc/opensim-models_Gait2354_subject01_walk1.trc");
    let t = trc::parse(&path, &read_file(&path), &no_options()).unwrap();
    t.check().unwrap();
    assert_eq!(t.markers.len(), 41);
    assert_eq!(t.n_frames(), 151);
    assert_eq!(t.sample_rate_hz, 60.0);
    assert_eq!(t.source_unit, LengthUnit::Millimetre);
    assert_eq!(t.dims, 3);
    assert_eq!(t.markers[0].name, "R.ASIS");
    assert_eq!(t.markers[40].name, "Top.Head");
    assert_eq!(t.frame_numbers[0], 1);
    assert_eq!(t.frame_numbers[150], 151);
    assert_eq!(t.start_time_s, 0.0);
    assert_eq!(t.markers[0].positions_m[0], [617.247620 / 1000.0, 1055.275020 / 1000.0, 170.781980 / 1000.0]);
    assert!(t.warnings.is_empty(), "{:?}", t.warnings);
}

#[test]
fn trc_bmclab_keeps_55_labels_and_warns() {
    let Some(s) = shared("trc_bmclab_keeps_55_labels_and_warns") else {
        return;
    };
    let path = s.join("data/trc/BMClab_walk.trc");
    let t = trc::parse(&path, &read_file(&path), &no_options()).unwrap();
    t.check().unwrap();
    assert_eq!(t.markers.len(), 55);
    assert_eq!(t.n_frames(), 184);
    assert_eq!(t.sample_rate_hz, 150.0);
    assert_eq!(t.source_unit, LengthUnit::Millimetre);
    assert!(
        t.warnings.iter().any(|w| w.contains("NumMarkers") && w.contains("28") && w.contains("55")),
        "{:?}",
        t.warnings
    );
    // `V_R.TT` appears twice: both kept, the second renamed, the label kept as written.
    let tt: Vec<&Marker> = t.markers.iter().filter(|m| m.label == "V_R.TT").collect();
    assert_eq!(tt.len(), 2);
    assert_eq!(tt[0].name, "V_R.TT");
    assert_eq!(tt[1].name, "V_R.TT_2");
    assert!(t.warnings.iter().any(|w| w.contains("V_R.TT")));
    // The first 28 have data, the last 27 only empty cells.
    assert!(t.markers[..28].iter().all(|m| m.present_count() > 0));
    assert!(t.markers[28..].iter().all(|m| m.present_count() == 0));
    assert_eq!(t.markers[0].positions_m[0][0], 516.54236 / 1000.0);
}

// ---------------------------------------------------------------------------------------------
// Round trips.

#[test]
fn trc_real_files_round_trip_in_metres_at_the_files_precision() {
    let Some(s) = shared("trc_real_files_round_trip_in_metres_at_the_files_precision") else {
        return;
    };
    for name in ["opensim-models_Gait2354_subject01_walk1.trc", "BMClab_walk.trc"] {
        let path = s.join("data/trc").join(name);
        let t = trc::parse(&path, &read_file(&path), &no_options()).unwrap();
        let bytes = trc::to_bytes(&t);
        assert_eq!(bytes, trc::to_bytes(&t), "deterministic");
        let back = trc::parse(Path::new("back.trc"), &bytes, &no_options()).unwrap();
        assert_same_at_writer_precision(&t, &back, trc::to_bytes);
        assert_eq!(back.source_unit, LengthUnit::Metre);
        assert!(back.warnings.is_empty(), "{name}: {:?}", back.warnings);
    }
}

#[test]
fn trc_written_in_mm_keeps_opensim_layout() {
    let Some(s) = shared("trc_written_in_mm_keeps_opensim_layout") else {
        return;
    };
    let path = s.join("data/trc/opensim-models_Gait2354_subject01_walk1.trc");
    let original = String::from_utf8(read_file(&path)).unwrap();
    let t = trc::parse(&path, original.as_bytes(), &no_options()).unwrap();
    let written = String::from_utf8(trc::to_bytes_named(&t, LengthUnit::Millimetre, "subject01_walk1.trc")).unwrap();
    let a: Vec<&str> = original.lines().collect();
    let b: Vec<&str> = written.lines().collect();
    assert_eq!(a.len(), b.len(), "line count");
    let fields = |l: &str| l.split('\t').count();
    for (k, (la, lb)) in a.iter().zip(&b).enumerate() {
        assert_eq!(fields(la), fields(lb), "fields on line {}", k + 1);
    }
    // Lines 1, 2, 4, 5 and 6 are identical; line 3 differs only in number spelling.
    for k in [0, 1, 3, 4, 5] {
        assert_eq!(a[k], b[k], "line {}", k + 1);
    }
    let v3: Vec<&str> = b[2].split('\t').collect();
    assert_eq!(v3, ["60", "60", "151", "41", "mm", "60", "1", "151"]);
    assert!(original.ends_with("\t\n") && written.ends_with("\t\n"));
    // Through mm the values come back to within an ulp or so.
    let back = trc::parse(Path::new("mm.trc"), written.as_bytes(), &no_options()).unwrap();
    assert_eq!(back.source_unit, LengthUnit::Millimetre);
    for (ma, mb) in t.markers.iter().zip(&back.markers) {
        for (pa, pb) in ma.positions_m.iter().zip(&mb.positions_m) {
            for k in 0..3 {
                assert!((pa[k] - pb[k]).abs() <= 2.0 * f64::EPSILON * pa[k].abs());
            }
        }
    }
}

fn awkward_trial(dims: usize) -> Trial {
    let z = |v: f64| if dims == 3 { v } else { 0.0 };
    let a = vec![
        [1e-300, 0.1 + 0.2, z(-0.0)],
        [f64::NAN, f64::NAN, f64::NAN],
        [5e-324, -1.7976931348623157e308, z(f64::MIN_POSITIVE)],
        [123456.789, -0.0, z(1.0 / 3.0)],
    ];
    let b = vec![
        [1.0, 2.0, z(3.0)],
        [2.0 / 3.0, 1e21, z(1e-7)],
        [f64::NAN, f64::NAN, f64::NAN],
        [0.30000000000000004, 9007199254740993.0, z(-2.5e-10)],
    ];
    Trial {
        dims,
        sample_rate_hz: 69.9,
        frame_numbers: vec![7, 8, 9, 10],
        start_time_s: 0.1 + 0.2,
        markers: vec![Marker::from_raw("RKNE_2", "RKNE_2", a), Marker::from_raw("odd, \"name\"", "odd", b)],
        source_unit: LengthUnit::Metre,
        analog: None,
        warnings: vec![],
        up_axis: None,
        target_m: None,
    }
}

#[test]
fn csv_round_trip_is_bit_exact_2d_and_3d() {
    for dims in [2, 3] {
        let t = awkward_trial(dims);
        let bytes = csv::to_bytes(&t);
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.starts_with("# kinanim units=m sample_rate_hz=69.9\nframe,time_s,RKNE_2_x,RKNE_2_y"));
        assert!(!text.contains('\r'));
        assert_eq!(dims == 3, text.lines().nth(1).unwrap().contains("RKNE_2_z"));
        let back = csv::parse(Path::new("t.csv"), &bytes, &no_options()).unwrap();
        assert_same(&t, &back);
        assert!(back.warnings.is_empty(), "{:?}", back.warnings);
        // Negative zero survives (Rust writes it `-0`).
        assert!(back.markers[0].positions_m[3][1].is_sign_negative());
        assert_eq!(back.markers[0].provenance[1], Provenance::Missing);
        assert_eq!(back.markers[1].name, "odd, \"name\"");
        // And TRC in metres round-trips the same values (as 3-D).
        let tb = trc::to_bytes(&t);
        let back = trc::parse(Path::new("t.trc"), &tb, &no_options()).unwrap();
        assert_eq!(back.dims, 3);
        assert_eq!(back.markers[1].positions_m[3][1].to_bits(), 9007199254740993.0f64.to_bits());
        if dims == 3 {
            assert_same(&t, &back);
        }
    }
}

#[test]
fn csv_round_trip_of_real_files() {
    let Some(s) = shared("csv_round_trip_of_real_files") else {
        return;
    };
    let winter = s.join("data/text/WinterTableA1.txt");
    let gait = s.join("data/trc/opensim-models_Gait2354_subject01_walk1.trc");
    let bmc = s.join("data/trc/BMClab_walk.trc");
    let trials = [
        text::parse(&winter, &read_file(&winter), &no_options()).unwrap(),
        trc::parse(&gait, &read_file(&gait), &no_options()).unwrap(),
        trc::parse(&bmc, &read_file(&bmc), &no_options()).unwrap(),
    ];
    for t in &trials {
        let bytes = csv::to_bytes(t);
        let back = csv::parse(Path::new("r.csv"), &bytes, &no_options()).unwrap();
        assert_same_at_writer_precision(t, &back, csv::to_bytes);
        assert!(back.warnings.is_empty(), "{:?}", back.warnings);
    }
}

/// Regression: cm → m wrote `0.44939999999999997` for Winter's 44.94 cm, and mm → m
/// `0.6202922399999999` for OpenSim's 620.29224 mm.
#[test]
fn converted_coordinates_are_written_at_the_precision_the_input_carries() {
    let Some(s) = shared("converted_coordinates_are_written_at_the_precision_the_input_carries") else {
        return;
    };
    let winter = s.join("data/text/WinterTableA1.txt");
    let t = text::parse(&winter, &read_file(&winter), &no_options()).unwrap();
    let out = String::from_utf8(csv::to_bytes(&t)).unwrap();
    let row = out.lines().nth(2).unwrap();
    assert!(row.contains(",0.4494,"), "{row}");
    assert!(!out.contains("99999999"), "conversion noise in the CSV");
    let gait = s.join("data/trc/opensim-models_Gait2354_subject01_walk1.trc");
    let t = trc::parse(&gait, &read_file(&gait), &no_options()).unwrap();
    let out = String::from_utf8(trc::to_bytes(&t)).unwrap();
    assert!(out.contains("\t0.61724762\t"), "{}", &out[..600]);
    assert!(!out.contains("99999999"), "conversion noise in the TRC");
}

// ---------------------------------------------------------------------------------------------
// Bad input, for each reader.

type Parse = fn(&Path, &[u8], &ReadOptions) -> Result<Trial, ReadError>;

const READERS: [(&str, Parse); 3] = [("bad.csv", csv::parse), ("bad.txt", text::parse), ("bad.trc", trc::parse)];

fn run(reader: usize, s: &[u8]) -> Result<Trial, ReadError> {
    let (name, f) = READERS[reader];
    f(Path::new(name), s, &no_options())
}

const TRC_HEAD: &str = "PathFileType\t4\t(X/Y/Z)\tbad.trc\n\
    DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n\
    100\t100\t2\t1\tmm\t100\t1\t2\n\
    Frame#\tTime\tA\t\t\t\n\
    \t\tX1\tY1\tZ1\t\n\
    \n";

#[test]
fn bad_empty_and_whitespace_only() {
    for (r, (name, _)) in READERS.iter().enumerate() {
        for s in ["", "  \n\t\r\n\n"] {
            assert!(matches!(run(r, s.as_bytes()), Err(ReadError::Empty { .. })), "{name} {s:?}");
        }
    }
}

#[test]
fn bad_header_only_is_no_data() {
    let cases: [(usize, String, usize); 3] = [
        (0, "# units=m\nframe,time_s,A_x,A_y\n\n".into(), 2),
        (1, "mass_A\nt\tx\ty\n".into(), 2),
        (2, TRC_HEAD.into(), 5),
    ];
    for (r, s, want) in cases {
        match run(r, s.as_bytes()) {
            Err(ReadError::NoData { line, .. }) => assert_eq!(line, want, "{}", READERS[r].0),
            other => panic!("{}: {other:?}", READERS[r].0),
        }
    }
}

#[test]
fn bad_ragged_rows() {
    // Too few cells: the column just past the end; too many: the first extra cell.
    let (l, c, e, f) = syntax(run(0, b"time_s,A_x,A_y\n0,1,2\n0.1,1\n"));
    assert_eq!((l, c), (3, 6));
    assert!(e.contains("3 cells"), "{e}");
    assert_eq!(f, "2 cells");
    let (l, c, _, f) = syntax(run(0, b"time_s,A_x,A_y\n0,1,2,9\n"));
    assert_eq!((l, c, f.as_str()), (2, 7, "4 cells"));
    let (l, c, _, _) = syntax(run(1, b"t\tx\ty\n0\t1\t2\n0.1\t1\t2\t3\n"));
    assert_eq!((l, c), (3, 9));
    let (l, c, _, _) = syntax(run(1, b"t x y\n0 1 2\n0.1 1\n"));
    assert_eq!((l, c), (3, 6));
    // TRC rows may stop early, but not run long.
    let trc = format!("{TRC_HEAD}1\t0\t1\t2\t3\n2\t0.01\t1\t2\t3\t4\n");
    let (l, c, e, _) = syntax(run(2, trc.as_bytes()));
    assert_eq!((l, c), (8, 14));
    assert!(e.contains("at most 5 cells"), "{e}");
    let short = format!("{TRC_HEAD}1\t0\t1\n2\t0.01\n");
    let t = run(2, short.as_bytes()).unwrap();
    assert_eq!(t.markers[0].present_count(), 0);
}

#[test]
fn bad_text_in_a_number_cell() {
    let (l, c, e, f) = syntax(run(0, b"frame,A_x,A_y\n1,1.5,2\n2,abc,2\n"));
    assert_eq!((l, c, e.as_str(), f.as_str()), (3, 3, "a number", "abc"));
    let (l, c, e, f) = syntax(run(1, b"t x y\n0 1 2\n0.1 1 two\n"));
    assert_eq!((l, c, e.as_str(), f.as_str()), (3, 7, "a number", "two"));
    let trc = format!("{TRC_HEAD}1\t0\t1\t2\t3\n2\t0.01\t1\t2mm\t3\n");
    let (l, c, e, f) = syntax(run(2, trc.as_bytes()));
    assert_eq!((l, c, e.as_str(), f.as_str()), (8, 10, "a number", "2mm"));
    // Frame and time cells too.
    let (l, c, e, _) = syntax(run(0, b"frame,A_x,A_y\n1.5,1,2\n"));
    assert_eq!((l, c, e.as_str()), (2, 1, "a whole frame number"));
    let (l, c, e, _) = syntax(run(0, b"time_s,A_x,A_y\n,1,2\n"));
    assert_eq!((l, c, e.as_str()), (2, 1, "a time in seconds"));
}

#[test]
fn bad_repeated_name_in_csv_header() {
    match run(0, b"frame,time_s,A_x,A_y,B_x,B_y,A_x,A_y\n1,0,1,2,3,4,5,6\n") {
        Err(ReadError::DuplicateName { line, column, name, .. }) => {
            assert_eq!((line, column, name.as_str()), (1, 30, "A"))
        }
        other => panic!("{other:?}"),
    }
    // The text reader and TRC keep repeats, renamed, with a warning.
    let t = run(1, b"t A_x A_y A_x A_y\n0 1 2 3 4\n0.1 1 2 3 4\n").unwrap();
    assert_eq!(t.marker_names(), ["A", "A_2"]);
    assert!(!t.warnings.is_empty());
}

#[test]
fn bad_time_going_backwards() {
    for (r, s, want) in [
        (0, "time_s,A_x,A_y\n0,1,2\n0.1,1,2\n0.05,1,2\n".to_string(), 4),
        (0, "time_s,A_x,A_y\n0,1,2\n0,1,2\n".to_string(), 3),
        (1, "t x y\n0 1 2\n0.1 1 2\n0.1 1 2\n".to_string(), 4),
        (2, format!("{TRC_HEAD}1\t0.02\t1\t2\t3\n2\t0.01\t1\t2\t3\n"), 8),
    ] {
        match run(r, s.as_bytes()) {
            Err(ReadError::TimeBackwards { line, .. }) => assert_eq!(line, want, "{s:?}"),
            other => panic!("{s:?}: {other:?}"),
        }
    }
}

#[test]
fn bad_non_utf8_byte() {
    let mut csv = b"frame,A_x,A_y\n1,1,2\n2,1,".to_vec();
    csv.push(0xFF);
    csv.extend_from_slice(b"\n");
    let mut txt = b"t x y\n0 1 2\n0.1 1 \xe9t\n".to_vec();
    let mut trc = TRC_HEAD.as_bytes().to_vec();
    trc.extend_from_slice(b"1\t0\t1\t\xc0\t3\n");
    for (r, bytes, want) in [(0, &mut csv, (3, 5)), (1, &mut txt, (3, 7)), (2, &mut trc, (7, 7))] {
        let (l, c, e, f) = syntax(run(r, bytes));
        assert_eq!((l, c), want, "{}", READERS[r].0);
        assert_eq!(e, "UTF-8 text");
        assert!(f.starts_with("byte 0x"), "{f}");
    }
}

#[test]
fn bad_no_rate() {
    for (r, s) in [
        (0, "frame,A_x,A_y\n1,1,2\n2,1,2\n".to_string()),
        (0, "time_s,A_x,A_y\n0,1,2\n".to_string()),
        (1, "x y\n1 2\n3 4\n".to_string()),
        (2, TRC_HEAD.replace("100\t100\t2", "\t\t2") + "1\t0\t1\t2\t3\n"),
    ] {
        // (A TRC whose DataRate is empty and whose Time column gives no rate: an error at line 3.)
        assert!(
            matches!(run(r, s.as_bytes()), Err(ReadError::NoRate { .. }) | Err(ReadError::Syntax { line: 3, .. })),
            "{s:?}: {:?}",
            run(r, s.as_bytes())
        );
        // With a rate given it reads.
        let (name, f) = READERS[r];
        let opts = ReadOptions { rate_hz: Some(50.0), units: None };
        let t = f(Path::new(name), s.as_bytes(), &opts).unwrap();
        assert_eq!(t.sample_rate_hz, 50.0);
    }
}

#[test]
fn huge_header_counts_do_not_allocate() {
    let s = TRC_HEAD.replace("100\t100\t2\t1", "100\t100\t1000000000000\t1000000000000") + "1\t0\t1\t2\t3\n";
    let t = run(2, s.as_bytes()).unwrap();
    assert_eq!(t.n_frames(), 1);
    assert!(t.warnings.iter().any(|w| w.contains("NumFrames")));
    assert!(t.warnings.iter().any(|w| w.contains("NumMarkers")));
}

#[test]
fn bad_trc_header_lines_are_located() {
    let (l, c, e, _) = syntax(run(2, b"Frame#\tTime\n"));
    assert_eq!((l, c), (1, 1));
    assert!(e.contains("PathFileType"));
    let s = TRC_HEAD.replace("\tmm\t", "\tfurlong\t") + "1\t0\t1\t2\t3\n";
    let (l, c, _, f) = syntax(run(2, s.as_bytes()));
    assert_eq!((l, c, f.as_str()), (3, 13, "furlong"));
    let (l, _, _, f) = syntax(run(2, b"PathFileType\t4\n"));
    assert_eq!((l, f.as_str()), (2, "end of file"));
}

#[test]
fn mangled_input_never_panics() {
    // Inputs built from the characters the formats care about, plus truncations of valid files.
    let alphabet: &[u8] = b"0123456789.-+eE,\t \n\r\"'#=_xyzXYZnaNtime_sframe\xff\xc3\xa9";
    let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let mut inputs: Vec<Vec<u8>> = Vec::new();
    for _ in 0..3000 {
        let len = (next() % 80) as usize;
        inputs.push((0..len).map(|_| alphabet[(next() % alphabet.len() as u64) as usize]).collect());
    }
    let t = awkward_trial(3);
    for valid in [csv::to_bytes(&t), trc::to_bytes(&t)] {
        for cut in 0..valid.len() {
            inputs.push(valid[..cut].to_vec());
            let mut flipped = valid.clone();
            flipped[cut] = alphabet[(next() % alphabet.len() as u64) as usize];
            inputs.push(flipped);
        }
    }
    let opts = ReadOptions { rate_hz: None, units: None };
    for bytes in &inputs {
        for (name, f) in READERS {
            if let Ok(t) = f(Path::new(name), bytes, &opts) {
                assert!(t.check().is_ok(), "{name}: {:?}", String::from_utf8_lossy(bytes));
            }
        }
        let _ = text::read_table(Path::new("m.txt"), bytes);
    }
}
