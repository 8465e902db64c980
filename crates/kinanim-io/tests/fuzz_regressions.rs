//! Regression tests for what fuzzing the readers found (`fuzz/README.md` tells how it was run
//! and what each finding was). Each input is the smallest that showed the problem: it must now
//! be read, or refused with an error, quickly and without a panic or a huge allocation.

use std::path::Path;
use std::time::{Duration, Instant};

use kinanim_io::{c3d, ReadOptions};

/// Far more than these inputs take now (milliseconds, debug build), a third of what the slowest
/// took before the fix (15 s in a debug build, 12 s optimized).
const QUICK: Duration = Duration::from_secs(5);

/// A minimal Intel C3D with no data (header frames 1..0, so none) whose parameter section is
/// group POINT (id 1) and then `params`: (name, type, dimensions, values).
fn c3d_with(params: &[(String, i8, Vec<u8>, Vec<u8>)]) -> Vec<u8> {
    let mut records: Vec<(Vec<u8>, Vec<u8>)> = vec![(b"POINT".to_vec(), vec![0])];
    let mut ids = vec![-1i8];
    for (name, kind, dims, values) in params {
        let mut body = vec![*kind as u8, dims.len() as u8];
        body.extend(dims);
        body.extend(values);
        body.push(0); // description length
        records.push((name.as_bytes().to_vec(), body));
        ids.push(1);
    }
    let mut section = vec![1u8, 0x50, 0, 84]; // Intel
    let n = records.len();
    for (k, ((name, body), id)) in records.into_iter().zip(ids).enumerate() {
        section.push(name.len() as u8);
        section.push(id as u8);
        section.extend(&name);
        let next: i16 = if k + 1 == n { 0 } else { 2 + body.len() as i16 };
        section.extend(next.to_le_bytes());
        section.extend(body);
    }
    let mut b = vec![0u8; 512];
    b[0] = 2; // parameter block
    b[1] = 0x50;
    b[6..8].copy_from_slice(&1u16.to_le_bytes()); // first frame 1, last frame 0: no frames
    b[12..16].copy_from_slice(&1.0f32.to_le_bytes()); // scale
    b[16..18].copy_from_slice(&3u16.to_le_bytes()); // data start block
    b[20..24].copy_from_slice(&50.0f32.to_le_bytes()); // frame rate
    b.extend(section);
    b.resize(b.len().div_ceil(512) * 512, 0);
    b
}

/// The parameter section (block 2) of the input, after the header block `\x02\x50` and 510
/// zero bytes: MIPS numbers, a group, a parameter of unknown type (skipped), then a locked
/// character parameter of 142 dimensions, the first 0 (width) and the next nine 0x5d…0xff.
const CHAR_142_DIMS_PARAMETERS: &[u8] =
    b"\x00\x00\x00\x56\x05\xff\x00\x00\x00\x00\x00\x00\x17\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\
      \x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\xfa\x01\x00\x00\x00\x00\x00\x00\x00\x1f\x00\x00\x00\x00\
      \x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\
      \x00\xfb\x01\x00\x00\x00\x00\x00\x00\x00\xff\x8e\x00\xb8\xff\xa7\xff\x5d\xff\xe0\xff\xd9\x00\x00\
      \x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\
      \x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\
      \x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\
      \x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\
      \x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\
      \x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00";

/// Fuzz finding (target `c3d`, 73 551 executions): a character parameter of width 0 whose other
/// dimensions multiply past `usize::MAX` made `Parameter::strings` overflow — a panic wherever
/// overflow is checked (debug builds, the fuzzer), a wrapped count otherwise. `cargo fuzz tmin`
/// left 739 bytes; every byte the crash did not need was then set to zero by hand.
#[test]
fn c3d_zero_width_char_parameter_of_142_dimensions_does_not_overflow() {
    let mut b = vec![0u8; 512];
    b[..2].copy_from_slice(b"\x02\x50");
    b.extend_from_slice(CHAR_142_DIMS_PARAMETERS);
    assert_eq!(b.len(), 739);
    let path = Path::new("crash.c3d");
    let info = c3d::read_info(path, &b).expect("read_info");
    assert_eq!(info.processor, c3d::Processor::Mips);
    let p = info.parameters.last().expect("a parameter");
    assert_eq!(p.dims.len(), 142);
    assert_eq!(p.strings().len(), 65_536, "the empty strings are capped");
    for p in &info.parameters {
        let _ = (p.numbers(), p.count(), p.strings());
    }
    assert!(c3d::parse(path, &b, &ReadOptions::default()).is_err(), "no rate, no points");
}

/// The same overflow reached from `c3d::parse` itself, through POINT:UNITS: width 0 and nine
/// more dimensions of 255 (255⁹ strings), in a file of no frames.
#[test]
fn c3d_parse_of_zero_width_point_units_with_huge_dimensions_does_not_overflow() {
    let mut dims = vec![0u8];
    dims.extend([255u8; 9]);
    let b = c3d_with(&[("UNITS".to_string(), -1, dims, Vec::new())]);
    let path = Path::new("dims.c3d");
    let trial = c3d::parse(path, &b, &ReadOptions::default()).expect("a trial of no frames");
    assert_eq!(trial.n_frames(), 0);
    assert!(trial.check().is_ok());
    let info = c3d::read_info(path, &b).expect("read_info");
    let units = info.parameter("POINT", "UNITS").expect("POINT:UNITS");
    assert_eq!(units.strings().len(), 65_536, "the empty strings are capped");
}

/// Review finding: POINT:LABELS continued by 2000 zero-width LABELS2 … LABELS2000 records
/// (40 KB) took 12 s and 3 GB: each continuation gave 65536 empty strings, all collected before
/// being cut to POINT:USED, and each was found by a search of all parameters.
#[test]
fn c3d_thousands_of_label_continuations_neither_allocate_nor_hang() {
    let mut params = vec![("USED".to_string(), 2i8, Vec::new(), 1i16.to_le_bytes().to_vec())];
    params.push(("LABELS".to_string(), -1, vec![0, 255, 255], Vec::new()));
    for k in 2..=2000 {
        params.push((format!("LABELS{k}"), -1, vec![0, 255, 255], Vec::new()));
    }
    let b = c3d_with(&params);
    assert!(b.len() < 64 * 1024);
    let start = Instant::now();
    let trial = c3d::parse(Path::new("labels.c3d"), &b, &ReadOptions::default()).expect("a trial of no frames");
    assert!(start.elapsed() < QUICK, "took {:?}", start.elapsed());
    assert_eq!(trial.markers.len(), 1);
    assert_eq!(trial.markers[0].name, "unnamed_1");
}

/// Review finding, not fixed here: `kinanim_core::unique_names` restarts its suffix search at
/// `_2` for every repeat of a label, so n repeats cost n²/2 lookups. A 64 KB TRC whose labels
/// line names 16 000 markers `A` (one short data row) takes 10 s in an optimized build. The fix
/// belongs in kinanim-core (remember the next free suffix per label; see fuzz/README.md).
#[test]
fn trc_sixteen_thousand_repeated_labels_read_quickly() {
    let mut s = String::from("PathFileType\t4\t(X/Y/Z)\tx.trc\nDataRate\tUnits\n60\tmm\nFrame#\tTime");
    for _ in 0..16_000 {
        s.push_str("\tA\t\t");
    }
    s.push_str("\n\t\tX1\n\n1\t0\n");
    assert!(s.len() <= 65_536);
    let start = Instant::now();
    let trial = kinanim_io::trc::parse(Path::new("labels.trc"), s.as_bytes(), &ReadOptions::default()).expect("trc");
    assert!(start.elapsed() < QUICK, "took {:?}", start.elapsed());
    assert_eq!(trial.markers.len(), 16_000);
    assert_eq!(trial.markers[15_999].name, "A_16000");
}
