//! C3D files whose parts disagree (issue "Never damage a recording", part 6): a real file with
//! POINT:USED, the header's point count or the data's start changed, read by the rule in
//! `c3d::parse` and checked against the untouched file's samples as ezc3d read them
//! (`shared/reference/c3d/NAME.points.csv`). ezc3d itself reads POINT:USED − 1 with a 25-point
//! stride (frame 2's first marker is then frame 1's last): kinanim takes the count whose frames
//! fill the data section, and says so.

use std::path::Path;

use kinanim_io::{c3d, ReadError, ReadOptions};
use kinanim_testkit::testdata;

const FILE: &str = "c3dorg_sample_01_Eb015pi.c3d";

fn original(test: &str) -> Option<(std::path::PathBuf, Vec<u8>)> {
    let shared = testdata::shared_or_skip(env!("CARGO_MANIFEST_DIR"), test)?;
    let path = shared.join("data/c3d").join(FILE);
    Some((shared, std::fs::read(path).unwrap()))
}

fn reference_row(shared: &Path, frame: usize) -> Vec<f64> {
    let text = std::fs::read_to_string(shared.join("reference/c3d/c3dorg_sample_01_Eb015pi.points.csv")).unwrap();
    let line = text.lines().filter(|l| !l.starts_with('#')).nth(1 + frame).unwrap();
    line.split(',').map(|c| c.trim().parse::<f64>().unwrap_or(f64::NAN)).collect()
}

fn set_i16(bytes: &mut [u8], at: u64, v: i16) {
    bytes[at as usize..at as usize + 2].copy_from_slice(&v.to_le_bytes());
}

fn parse(bytes: &[u8]) -> Result<kinanim_core::Trial, ReadError> {
    c3d::parse(Path::new("changed.c3d"), bytes, &ReadOptions::default())
}

#[test]
fn point_counts_that_disagree_are_settled_by_the_data() {
    let Some((shared, bytes)) = original("point_counts_that_disagree_are_settled_by_the_data") else { return };
    let info = c3d::read_info(Path::new(FILE), &bytes).unwrap();
    let used_at = info.parameter("POINT", "USED").unwrap().data_offset;
    // POINT:USED 25 while the header and the data hold 26.
    let mut b = bytes.clone();
    set_i16(&mut b, used_at, 25);
    let t = parse(&b).unwrap();
    assert_eq!(t.markers.len(), 26);
    assert!(t.warnings.iter().any(|w| w.contains("POINT:USED says 25 points, the header 26")), "{:?}", t.warnings);
    // Frame 2's first marker is frame 2's, as the untouched file has it (1e-3 mm: the
    // reference's 6 decimals).
    let want = reference_row(&shared, 1);
    let got = t.markers[0].positions_m[1];
    for a in 0..3 {
        assert!((got[a] * 1e3 - want[a]).abs() < 1e-3, "{got:?} vs {want:?}");
    }
    // The header's count one too many (27): the parameter's 26 holds.
    let mut b = bytes.clone();
    set_i16(&mut b, 2, 27);
    let t = parse(&b).unwrap();
    assert_eq!(t.markers.len(), 26);
}

#[test]
fn a_data_start_inside_the_header_or_parameters_is_refused() {
    let Some((_, bytes)) = original("a_data_start_inside_the_header_or_parameters_is_refused") else { return };
    let info = c3d::read_info(Path::new(FILE), &bytes).unwrap();
    let ds_at = info.parameter("POINT", "DATA_START").unwrap().data_offset;
    for block in [1i16, 2, 5] {
        let mut b = bytes.clone();
        set_i16(&mut b, 16, block);
        set_i16(&mut b, ds_at, block);
        match parse(&b) {
            Err(ReadError::Binary { offset: 16, expected, .. }) => {
                assert!(expected.contains("header or parameter bytes"), "{expected}")
            }
            other => panic!("block {block}: {other:?}"),
        }
    }
    // Only the parameter wrong: the header's block is used, with a warning.
    let mut b = bytes.clone();
    set_i16(&mut b, ds_at, 1);
    let t = parse(&b).unwrap();
    assert!(t.warnings.iter().any(|w| w.contains("used the header's block 11")), "{:?}", t.warnings);
}
