//! OpenSim TRC marker files, read and written.
//!
//! ```text
//! PathFileType\t4\t(X/Y/Z)\t<file name>
//! DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames
//! 60\t60\t151\t41\tmm\t60\t1\t151
//! Frame#\tTime\tM1\t\t\tM2\t\t\t…
//! \t\tX1\tY1\tZ1\tX2\tY2\tZ2\t…
//! (blank)
//! 1\t0\t617.24762\t1055.27502\t170.78198\t…
//! ```
//!
//! Reading: tab separated, LF or CRLF, cells trimmed of spaces. Units from the header's
//! `Units` (mm, cm, m; the options win; none stated → mm with a warning); rate from `DataRate`
//! (the options win). Markers are the labels of line 4, one per three columns — **the labels
//! decide**, not `NumMarkers` (a disagreement is a warning, as are `NumFrames` disagreeing with
//! the rows and line 5 naming a different number of coordinates). Repeated or empty labels are
//! kept, made unique with [`unique_names`] (its warnings go to the trial). A row may stop
//! early (the missing cells are missing samples), but more cells than `2 + 3 × labels` is an
//! error. Frame numbers come from `Frame#`, the start time from the first `Time`. Trials read
//! from TRC are 3-D. No header number sizes an allocation.
//!
//! Error columns are the 1-based character column of the offending cell's first character.
//!
//! Writing: [`to_bytes`] writes units `m`, every number in shortest round-trip form, so
//! reading it back gives bit-identical positions, names, frames, start time and rate.
//! [`to_bytes_in`] writes another unit (OpenSim users expect `mm`): values are metres × 1000
//! rounded once, so a round trip through mm is exact only to about one ulp. The layout follows
//! OpenSim's own files (each data and label row ends with a tab; line 6 is blank; LF). 2-D
//! trials are written with z = 0; missing samples as empty cells.

use std::path::Path;

use kinanim_core::{unique_names, LengthUnit, Marker, Trial};

use crate::lines::{self, Cell};
use crate::{fmt_f64, ReadError, ReadOptions};

/// The file name [`to_bytes`] and [`to_bytes_in`] write on line 1.
pub const DEFAULT_FILE_NAME: &str = "kinanim.trc";

/// Tab cells without trailing empty ones.
fn cells_of(line: &str) -> Vec<Cell<'_>> {
    let mut cells = lines::split_tabs(line);
    while cells.last().is_some_and(Cell::is_empty) {
        cells.pop();
    }
    cells
}

/// Parses a TRC trial from the bytes of `path`.
pub fn parse(path: &Path, bytes: &[u8], options: &ReadOptions) -> Result<Trial, ReadError> {
    if bytes.is_empty() {
        return Err(ReadError::Empty { path: path.to_path_buf() });
    }
    let text = lines::decode(path, bytes)?;
    let mut it = lines::numbered_lines(text);
    let mut last = 0usize;
    let mut header_line = |what: &str| -> Result<(usize, &str), ReadError> {
        match it.next() {
            Some((n, l)) => {
                last = n;
                Ok((n, l))
            }
            None => Err(lines::syntax(path, last + 1, 1, what, "end of file")),
        }
    };
    let (n1, l1) = header_line("PathFileType (an OpenSim TRC header)")?;
    let c1 = cells_of(l1);
    match c1.first() {
        Some(c) if c.text.eq_ignore_ascii_case("PathFileType") => {}
        other => {
            return Err(lines::syntax(
                path,
                n1,
                other.map_or(1, |c| c.col),
                "PathFileType (an OpenSim TRC header)",
                other.map_or(l1, |c| c.text.as_ref()),
            ))
        }
    }
    let (_, l2) = header_line("the header names DataRate, CameraRate, NumFrames, …")?;
    let (n3, l3) = header_line("the header values (60, 60, 151, …)")?;
    let (n4, l4) = header_line("the labels line Frame#, Time, marker labels")?;
    let (n5, l5) = header_line("the coordinates line X1, Y1, Z1, …")?;

    let keys = cells_of(l2);
    let values = lines::split_tabs(l3);
    let value_of = |key: &str| -> Option<&Cell> {
        let k = keys.iter().position(|c| c.text.eq_ignore_ascii_case(key))?;
        values.get(k).filter(|c| !c.is_empty())
    };
    let mut warnings = Vec::new();

    // Units.
    let file_units = match value_of("Units") {
        Some(c) => match LengthUnit::parse(&c.text) {
            Some(u) => Some(u),
            None if options.units.is_some() => {
                warnings.push(format!("ignored the header's unknown Units {:?}", c.text));
                None
            }
            None => return Err(lines::syntax(path, n3, c.col, "a length unit (mm, cm or m)", &c.text)),
        },
        None => None,
    };
    let units = match (options.units, file_units) {
        (Some(u), Some(f)) if u != f => {
            warnings.push(format!("the header says Units {f}; read it as {u} as told"));
            u
        }
        (Some(u), _) => u,
        (None, Some(f)) => f,
        (None, None) => {
            warnings.push("the header states no Units; assumed mm".to_string());
            LengthUnit::Millimetre
        }
    };
    let per_metre = lines::units_per_metre(units);

    // Rate: the option, else DataRate; a DataRate that is no rate (0, negative, empty, text)
    // gives way to the Time column's, with a warning naming the line.
    let given = lines::option_rate(options.rate_hz, &mut warnings);
    let mut bad_data_rate: Option<String> = None;
    let stated = keys.iter().any(|c| c.text.eq_ignore_ascii_case("DataRate"));
    let file_rate = match value_of("DataRate") {
        Some(c) => match lines::parse_finite(&c.text) {
            Some(r) if kinanim_core::SAMPLE_RATE_RANGE_HZ.contains(&r) => Some(r),
            _ => {
                bad_data_rate = Some(c.text.to_string());
                None
            }
        },
        // Named in the header but empty.
        None if stated => {
            bad_data_rate = Some(String::new());
            None
        }
        None => None,
    };
    let header_rate = match (given, file_rate) {
        (Some(g), Some(f)) if g != f => {
            warnings.push(format!("the header says DataRate {f}; used {g} Hz as told"));
            Some(g)
        }
        (Some(g), _) => Some(g),
        (None, Some(f)) => Some(f),
        (None, None) => None,
    };

    // Labels.
    let c4 = cells_of(l4);
    match c4.first() {
        Some(c) if c.text.eq_ignore_ascii_case("Frame#") || c.text.eq_ignore_ascii_case("Frame") => {}
        other => {
            return Err(lines::syntax(
                path,
                n4,
                other.map_or(1, |c| c.col),
                "Frame#",
                other.map_or("end of line", |c| c.text.as_ref()),
            ))
        }
    }
    match c4.get(1) {
        Some(c) if c.text.eq_ignore_ascii_case("Time") => {}
        other => {
            return Err(lines::syntax(
                path,
                n4,
                other.map_or(lines::end_col(l4), |c| c.col),
                "Time",
                other.map_or("end of line", |c| c.text.as_ref()),
            ))
        }
    }
    let n_markers = c4.len().saturating_sub(2).div_ceil(3);
    if n_markers == 0 {
        return Err(lines::syntax(path, n4, lines::end_col(l4), "marker labels after Frame# and Time", "end of line"));
    }
    let labels: Vec<String> =
        (0..n_markers).map(|k| c4.get(2 + 3 * k).map_or(String::new(), |c| c.text.to_string())).collect();
    let stray: Vec<&str> = c4
        .iter()
        .enumerate()
        .skip(2)
        .filter(|(i, c)| (i - 2) % 3 != 0 && !c.is_empty())
        .map(|(_, c)| c.text.as_ref())
        .collect();
    if !stray.is_empty() {
        warnings.push(format!(
            "line {n4}: ignored {} cell(s) between marker labels (first {:?})",
            stray.len(),
            stray[0]
        ));
    }
    match value_of("NumMarkers").map(|c| c.text.parse::<u64>()) {
        Some(Ok(k)) if k == n_markers as u64 => {}
        Some(Ok(k)) => warnings.push(format!(
            "the header's NumMarkers says {k} but line {n4} labels {n_markers} markers; kept all \
             {n_markers}"
        )),
        Some(Err(_)) => {
            warnings.push(format!("the header's NumMarkers is not a count; line {n4} labels {n_markers} markers"))
        }
        None => {}
    }
    let (names, rename_warnings) = unique_names(&labels);
    warnings.extend(rename_warnings);

    // Coordinates line.
    let c5 = cells_of(l5);
    if let Some(c) = c5.first().filter(|c| !c.is_empty()) {
        return Err(lines::syntax(
            path,
            n5,
            c.col,
            "the coordinates line (two empty cells, then X1, Y1, Z1, …)",
            &c.text,
        ));
    }
    let coord_groups = c5.len().saturating_sub(2).div_ceil(3);
    if coord_groups != n_markers {
        warnings.push(format!("line {n5} names coordinates for {coord_groups} markers, line {n4} labels {n_markers}"));
    }

    // Data rows.
    let width = 2 + 3 * n_markers;
    let mut positions: Vec<Vec<[f64; 3]>> = vec![Vec::new(); n_markers];
    let mut frames: Vec<i64> = Vec::new();
    let mut times: Vec<f64> = Vec::new();
    let mut row_lines: Vec<usize> = Vec::new();
    let mut blank_at: Option<usize> = None;
    for (n, l) in it {
        if lines::is_blank(l) {
            if !row_lines.is_empty() {
                blank_at.get_or_insert(n);
            }
            continue;
        }
        if let Some(b) = blank_at {
            return Err(lines::syntax(path, b, 1, "a data row", "a blank line"));
        }
        let cells = cells_of(l);
        if cells.len() > width {
            return Err(lines::syntax(
                path,
                n,
                cells[width].col,
                format!("at most {width} cells ({n_markers} markers labelled on line {n4})"),
                format!("{} cells", cells.len()),
            ));
        }
        let frame = match cells.first() {
            Some(c) => lines::frame_cell(path, n, c)?,
            None => return Err(lines::syntax(path, n, 1, "a whole frame number", "")),
        };
        let time = match cells.get(1) {
            Some(c) => lines::time_cell(path, n, c)?,
            None => return Err(lines::syntax(path, n, lines::end_col(l), "a time in seconds", "end of line")),
        };
        for (k, out) in positions.iter_mut().enumerate() {
            let mut p = [f64::NAN; 3];
            for (a, v) in p.iter_mut().enumerate() {
                if let Some(c) = cells.get(2 + 3 * k + a) {
                    *v = lines::value_cell(path, n, c)? / per_metre;
                }
            }
            out.push(p);
        }
        frames.push(frame);
        times.push(time);
        row_lines.push(n);
    }
    if row_lines.is_empty() {
        return Err(ReadError::NoData { path: path.to_path_buf(), line: n5 });
    }
    lines::check_increasing(path, &times, &row_lines)?;
    match value_of("NumFrames").map(|c| c.text.parse::<u64>()) {
        Some(Ok(k)) if k == row_lines.len() as u64 => {}
        Some(Ok(k)) => {
            warnings.push(format!("the header's NumFrames says {k} but the file has {} rows", row_lines.len()))
        }
        Some(Err(_)) => warnings.push("the header's NumFrames is not a count".to_string()),
        None => {}
    }
    let rate = match header_rate {
        Some(r) => {
            if let Some(w) = lines::span_warning(&times, r) {
                warnings.push(w);
            }
            r
        }
        None => {
            let from_times = lines::rate_from_times(&times, &mut warnings)
                .filter(|r| kinanim_core::SAMPLE_RATE_RANGE_HZ.contains(r));
            match (from_times, &bad_data_rate) {
                (Some(r), Some(bad)) => {
                    warnings.push(format!(
                        "line {n3}: DataRate {bad:?} is not a sample rate; used the Time column's {r} Hz"
                    ));
                    r
                }
                (Some(r), None) => r,
                (None, Some(bad)) => {
                    return Err(lines::syntax(
                        path,
                        n3,
                        1,
                        "a sample rate in Hz (DataRate), or a Time column that gives one (or --rate-hz)",
                        bad.as_str(),
                    ))
                }
                (None, None) => return Err(ReadError::NoRate { path: path.to_path_buf() }),
            }
        }
    };

    let markers = names
        .into_iter()
        .zip(labels)
        .zip(positions)
        .map(|((name, label), p)| Marker::from_raw(name, label, p))
        .collect();
    Ok(Trial {
        dims: 3,
        sample_rate_hz: rate,
        frame_numbers: frames,
        start_time_s: times[0],
        markers,
        source_unit: units,
        analog: None,
        warnings,
        up_axis: Some((kinanim_core::SignedAxis::Y, "TRC (OpenSim's convention: Y up)".into())),
        target_m: None,
    })
}

/// The file's bytes for `trial`, in metres (a bit-exact round trip).
pub fn to_bytes(trial: &Trial) -> Vec<u8> {
    to_bytes_in(trial, LengthUnit::Metre)
}

/// The file's bytes for `trial` in `unit` (metres × units per metre, rounded once).
pub fn to_bytes_in(trial: &Trial, unit: LengthUnit) -> Vec<u8> {
    to_bytes_named(trial, unit, DEFAULT_FILE_NAME)
}

/// Like [`to_bytes_in`], with `file_name` on line 1 (as OpenSim writes its own name there).
pub fn to_bytes_named(trial: &Trial, unit: LengthUnit, file_name: &str) -> Vec<u8> {
    use std::fmt::Write;
    let clean = |s: &str| s.replace(['\t', '\r', '\n'], " ");
    let scale = lines::units_per_metre(unit);
    let n = trial.n_frames();
    let m = trial.markers.len();
    let rate = fmt_f64(trial.sample_rate_hz);
    let first_frame = trial.frame_numbers.first().copied().unwrap_or(1);
    let mut out = String::new();
    let _ = writeln!(out, "PathFileType\t4\t(X/Y/Z)\t{}", clean(file_name));
    out.push_str(
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n",
    );
    let _ = writeln!(out, "{rate}\t{rate}\t{n}\t{m}\t{}\t{rate}\t{first_frame}\t{n}", unit.symbol());
    out.push_str("Frame#\tTime\t");
    for mk in &trial.markers {
        let _ = write!(out, "{}\t\t\t", clean(&mk.name));
    }
    out.push('\n');
    out.push_str("\t\t");
    for k in 1..=m {
        let _ = write!(out, "X{k}\tY{k}\tZ{k}\t");
    }
    out.push('\n');
    out.push('\n');
    // Exact where nothing was converted; else rounded to 1e-9 of the unit written.
    let exact = scale == 1.0 && trial.source_unit == LengthUnit::Metre;
    for i in 0..n {
        let _ = write!(out, "{}\t{}\t", trial.frame_numbers[i], fmt_f64(trial.time_s(i)));
        for mk in &trial.markers {
            let p = match mk.positions_m.get(i) {
                Some(p) if mk.is_present(i) => {
                    let z = if trial.dims == 2 { 0.0 } else { p[2] };
                    [p[0], p[1], z]
                }
                _ => [f64::NAN; 3],
            };
            for c in p {
                out.push_str(&if exact { fmt_f64(c) } else { crate::fmt_converted(c * scale) });
                out.push('\t');
            }
        }
        out.push('\n');
    }
    out.into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;
    use kinanim_core::Provenance;

    const SMALL: &str = "PathFileType\t4\t(X/Y/Z)\tx.trc\r\n\
        DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\r\n\
        100.00\t100.00\t       3\t1\tmm\t100.00\t1\t       3\r\n\
        Frame#\tTime\tA\t\t\tA\t\t\t\r\n\
        \t\tX1\tY1\tZ1\tX2\tY2\tZ2\t\r\n\
        \r\n\
        1\t0.000\t1000\t2000\t3000\t1\t2\t3\t\r\n\
        2\t0.010\t\t\t\t4\t5\t6\t\r\n\
        3\t0.020\t7\t8\r\n";

    #[test]
    fn reads_a_small_file() {
        let t = parse(Path::new("x.trc"), SMALL.as_bytes(), &ReadOptions::default()).unwrap();
        assert_eq!(t.sample_rate_hz, 100.0);
        assert_eq!(t.source_unit, LengthUnit::Millimetre);
        assert_eq!(t.marker_names(), ["A", "A_2"]);
        assert_eq!(t.markers[0].positions_m[0], [1.0, 2.0, 3.0]);
        assert_eq!(t.markers[0].provenance[1], Provenance::Missing);
        // Row 3 stops after A's y: A's z and all of A_2 are missing.
        assert_eq!(t.markers[0].provenance[2], Provenance::Missing);
        assert_eq!(t.markers[1].provenance[2], Provenance::Missing);
        assert_eq!(t.frame_numbers, [1, 2, 3]);
        assert!(t.warnings.iter().any(|w| w.contains("NumMarkers")));
        assert!(t.warnings.iter().any(|w| w.contains("\"A\" appears 2 times")));
        t.check().unwrap();
    }

    #[test]
    fn writes_two_d_with_zero_z() {
        let t = Trial {
            dims: 2,
            sample_rate_hz: 10.0,
            frame_numbers: vec![1, 2],
            start_time_s: 0.0,
            markers: vec![Marker::from_raw("p", "p", vec![[1.0, 2.0, 0.0], [f64::NAN, 0.0, 0.0]])],
            source_unit: LengthUnit::Metre,
            analog: None,
            warnings: vec![],
            up_axis: None,
            target_m: None,
        };
        let s = String::from_utf8(to_bytes(&t)).unwrap();
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(lines[2], "10\t10\t2\t1\tm\t10\t1\t2");
        assert_eq!(lines[3], "Frame#\tTime\tp\t\t\t");
        assert_eq!(lines[4], "\t\tX1\tY1\tZ1\t");
        assert_eq!(lines[5], "");
        assert_eq!(lines[6], "1\t0\t1\t2\t0\t");
        assert_eq!(lines[7], "2\t0.1\t\t\t\t");
        let back = parse(Path::new("p.trc"), s.as_bytes(), &ReadOptions::default()).unwrap();
        assert_eq!(back.dims, 3);
        assert_eq!(back.markers[0].positions_m[0], [1.0, 2.0, 0.0]);
        assert!(!back.markers[0].is_present(1));
    }
}
