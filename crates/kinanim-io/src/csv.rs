//! Wide CSV: one row per frame, three (or two) columns per marker.
//!
//! ```text
//! # units=cm sample_rate_hz=69.9
//! frame,time_s,RKNE_x,RKNE_y,RKNE_z,LKNE_x,LKNE_y,LKNE_z
//! 1,0,1.5,2.5,3.5,,,
//! ```
//!
//! * The optional leading `#` lines hold `key=value` words: `units=` (mm, cm, m) and
//!   `sample_rate_hz=`; other words become warnings.
//! * The header's `frame` and `time_s` (or `time`) columns are optional and recognized by name,
//!   case-insensitively. Every other column is `NAME_x`, `NAME_y` and optionally `NAME_z`,
//!   consecutive per marker, the name being everything before the **last** underscore
//!   (`RKNE_2_x` is marker `RKNE_2`); all markers have the dimension of the first.
//! * Beside a marker's coordinates, `NAME_q` (a tracker's quality, 0–1, empty where none) and
//!   `NAME_src` (each sample's source: `tracked`, `manual`, `interpolated`, `raw`, `filtered`;
//!   empty where missing) are kept: [`kinanim_core::Marker::quality`] and its provenance.
//! * Cells may be quoted with `"` (`""` inside for a quote); unquoted cells are trimmed.
//!   Empty and `nan` cells are missing samples. Blank lines may end the file but not interrupt
//!   the data.
//! * Rate: the options, else `sample_rate_hz=`, else one over the time column's median step.
//!   Units: the options, else `units=`, else metres.
//!
//! Error columns are the 1-based character column of the offending cell's first character.
//!
//! [`to_bytes`] writes `# units=m sample_rate_hz=…`, the header, and the numbers in their
//! shortest round-trip form, so [`parse`] reads back bit-identical positions (negative zero
//! included), names, frame numbers, start time and rate.

use std::path::Path;

use kinanim_core::{unique_names, LengthUnit, Marker, Provenance, Trial};

use crate::lines::{self, ColKind, HeaderCol};
use crate::{fmt_f64, ReadError, ReadOptions};

/// A tracker's column beside a marker's coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Extra {
    /// `NAME_q`: quality 0–1, empty where missing.
    Quality,
    /// `NAME_src`: `tracked`, `manual`, `interpolated` … per sample.
    Source,
}

/// `NAME_q` or `NAME_src` (the suffix in any case).
fn extra_of(text: &str) -> Option<(String, Extra)> {
    let k = text.rfind('_')?;
    let which = match text[k + 1..].to_ascii_lowercase().as_str() {
        "q" => Extra::Quality,
        "src" => Extra::Source,
        _ => return None,
    };
    (k > 0).then(|| (text[..k].to_string(), which))
}

/// What a non-coordinate header column is.
#[derive(Clone, Copy, PartialEq)]
enum Role {
    Frame,
    Time,
}

/// Parses a wide CSV trial from the bytes of `path`.
pub fn parse(path: &Path, bytes: &[u8], options: &ReadOptions) -> Result<Trial, ReadError> {
    if bytes.is_empty() {
        return Err(ReadError::Empty { path: path.to_path_buf() });
    }
    let text = lines::decode(path, bytes)?;
    // Kinovea's exports are CSV of another layout.
    let first = lines::numbered_lines(text).map(|(_, l)| l).find(|l| !lines::is_blank(l)).unwrap_or("");
    if crate::kinovea::is_kinovea_csv(first) {
        return crate::kinovea::parse_csv(path, bytes, options);
    }
    let mut meta = Meta::default();
    let mut it = lines::numbered_lines(text);
    let mut last_line = 0;

    // Leading blank and `#` lines, then the header.
    let (header_no, header) = loop {
        match it.next() {
            None => {
                return Err(lines::syntax(
                    path,
                    last_line + 1,
                    1,
                    "a header line frame,time_s,NAME_x,NAME_y,…",
                    "end of file",
                ))
            }
            Some((n, l)) => {
                last_line = n;
                if lines::is_blank(l) {
                    continue;
                }
                if l.trim_start().starts_with('#') {
                    read_meta(path, n, l, &mut meta)?;
                    continue;
                }
                break (n, l);
            }
        }
    };

    let Meta { units: file_units, rate: file_rate, up, target: target_m, mut warnings } = meta;
    let up_axis = up.map(|a| (a, format!("the file's # up={a}")));

    // Header.
    let cells = lines::split_csv(path, header_no, header)?;
    let mut header_cols = Vec::with_capacity(cells.len());
    let mut frame_col = None;
    let mut time_col = None;
    let mut extras: Vec<(usize, String, Extra, usize, String)> = Vec::new();
    for (i, c) in cells.iter().enumerate() {
        let lower = c.text.trim().to_ascii_lowercase();
        let role = match lower.as_str() {
            "frame" => Some(Role::Frame),
            "time_s" | "time" => Some(Role::Time),
            _ => None,
        };
        // A tracker's quality and source columns (`NAME_q`, `NAME_src`), matched to markers
        // below.
        if role.is_none() {
            if let Some((name, which)) = extra_of(&c.text) {
                extras.push((i, name, which, c.col, c.text.to_string()));
                header_cols.push(HeaderCol { kind: ColKind::Other, col: c.col, text: c.text.to_string() });
                continue;
            }
        }
        let kind = match role {
            Some(r) => {
                let slot = if r == Role::Frame { &mut frame_col } else { &mut time_col };
                if slot.is_some() {
                    return Err(ReadError::DuplicateName {
                        path: path.to_path_buf(),
                        line: header_no,
                        column: c.col,
                        name: c.text.to_string(),
                    });
                }
                *slot = Some(i);
                ColKind::Other
            }
            None => match lines::axis_of(&c.text, false) {
                Some((name, axis)) => ColKind::Axis { name, axis },
                None => {
                    return Err(lines::syntax(
                        path,
                        header_no,
                        c.col,
                        "frame, time_s or a marker coordinate NAME_x, NAME_y, NAME_z",
                        &c.text,
                    ))
                }
            },
        };
        header_cols.push(HeaderCol { kind, col: c.col, text: c.text.to_string() });
    }
    let groups = lines::group_axes(path, header_no, lines::end_col(header), &header_cols, true)?;
    let Some(dims) = groups.first().map(|g| g.dims) else {
        return Err(lines::syntax(path, header_no, 1, "marker coordinate columns NAME_x,NAME_y[,NAME_z]", header));
    };
    let labels: Vec<String> = groups.iter().map(|g| g.name.clone().unwrap_or_default()).collect();
    // Each extra column's marker (by the label its coordinates carry), once.
    let mut extra_cols: Vec<(usize, usize, Extra)> = Vec::new();
    for (i, name, which, col, text) in &extras {
        let Some(g) = labels.iter().position(|l| l == name) else {
            return Err(lines::syntax(
                path,
                header_no,
                *col,
                "a quality or source column of a marker in the file",
                text,
            ));
        };
        if extra_cols.iter().any(|(_, g2, w2)| *g2 == g && w2 == which) {
            return Err(ReadError::DuplicateName {
                path: path.to_path_buf(),
                line: header_no,
                column: *col,
                name: text.clone(),
            });
        }
        extra_cols.push((*i, g, *which));
    }
    let (names, rename_warnings) = unique_names(&labels);
    warnings.extend(rename_warnings);

    let units = match (options.units, file_units) {
        (Some(u), Some(f)) if u != f => {
            warnings.push(format!("the file says units={f}; read it as {u} as told"));
            u
        }
        (Some(u), _) => u,
        (None, Some(f)) => f,
        (None, None) => LengthUnit::Metre,
    };
    let per_metre = lines::units_per_metre(units);

    // Data rows.
    let ncols = cells.len();
    let mut positions: Vec<Vec<[f64; 3]>> = vec![Vec::new(); groups.len()];
    let mut quality: Vec<Option<Vec<f64>>> = vec![None; groups.len()];
    let mut source: Vec<Option<Vec<Option<kinanim_core::Provenance>>>> = vec![None; groups.len()];
    let mut frames: Vec<i64> = Vec::new();
    let mut times: Vec<f64> = Vec::new();
    let mut row_lines: Vec<usize> = Vec::new();
    let mut blank_at: Option<usize> = None;
    for (n, l) in it {
        if lines::is_blank(l) {
            blank_at.get_or_insert(n);
            continue;
        }
        if let Some(b) = blank_at {
            return Err(lines::syntax(path, b, 1, "a data row", "a blank line"));
        }
        let row = lines::split_csv(path, n, l)?;
        if row.len() != ncols {
            let column = row.get(ncols).map_or(lines::end_col(l), |c| c.col);
            return Err(lines::syntax(
                path,
                n,
                column,
                format!("{ncols} cells, as in the header on line {header_no}"),
                format!("{} cells", row.len()),
            ));
        }
        if let Some(k) = frame_col {
            frames.push(lines::frame_cell(path, n, &row[k])?);
        }
        if let Some(k) = time_col {
            times.push(lines::time_cell(path, n, &row[k])?);
        }
        for &(k, g, which) in &extra_cols {
            let cell = &row[k];
            let text = cell.text.trim();
            match which {
                Extra::Quality => {
                    let q = if text.is_empty() || text.eq_ignore_ascii_case("nan") {
                        f64::NAN
                    } else {
                        match lines::parse_finite(text).filter(|q| (0.0..=1.0).contains(q)) {
                            Some(q) => q,
                            None => {
                                return Err(lines::syntax(path, n, cell.col, "a quality from 0 to 1, or nothing", text))
                            }
                        }
                    };
                    quality[g].get_or_insert_with(Vec::new).push(q);
                }
                Extra::Source => {
                    let p = if text.is_empty() {
                        None
                    } else {
                        match text.parse::<kinanim_core::Provenance>() {
                            Ok(p) => Some(p),
                            Err(_) => {
                                return Err(lines::syntax(
                                    path,
                                    n,
                                    cell.col,
                                    "tracked, manual, interpolated, raw or filtered",
                                    text,
                                ))
                            }
                        }
                    };
                    source[g].get_or_insert_with(Vec::new).push(p);
                }
            }
        }
        for (g, out) in groups.iter().zip(positions.iter_mut()) {
            let coord = |a: usize| -> Result<f64, ReadError> {
                match row.get(g.first + a) {
                    Some(c) => Ok(lines::value_cell(path, n, c)? / per_metre),
                    None => Ok(f64::NAN),
                }
            };
            let x = coord(0)?;
            let y = coord(1)?;
            let z = if dims == 3 { coord(2)? } else { 0.0 };
            out.push([x, y, z]);
        }
        row_lines.push(n);
    }
    let n_frames = row_lines.len();
    if n_frames == 0 {
        return Err(ReadError::NoData { path: path.to_path_buf(), line: header_no });
    }
    if time_col.is_some() {
        lines::check_increasing(path, &times, &row_lines)?;
    }

    let stated = lines::option_rate(options.rate_hz, &mut warnings).or(file_rate);
    let rate = match stated {
        Some(r) => {
            if let Some(w) = lines::span_warning(&times, r) {
                warnings.push(w);
            }
            r
        }
        None => match lines::rate_from_times(&times, &mut warnings) {
            Some(r) => r,
            None => return Err(ReadError::NoRate { path: path.to_path_buf() }),
        },
    };
    if frame_col.is_none() {
        frames = (1..=n_frames as i64).collect();
    }
    let markers = names
        .into_iter()
        .zip(labels)
        .zip(positions)
        .zip(quality.into_iter().zip(source))
        .map(|(((name, label), p), (q, src))| {
            let mut m = Marker::from_raw(name, label, p);
            // A present sample keeps the source the file names; a missing one stays missing.
            if let Some(src) = src {
                for (pr, s) in m.provenance.iter_mut().zip(src) {
                    if let (true, Some(s)) = (*pr != kinanim_core::Provenance::Missing, s) {
                        if s != kinanim_core::Provenance::Missing {
                            *pr = s;
                        }
                    }
                }
            }
            m.quality = q;
            m
        })
        .collect();
    Ok(Trial {
        dims,
        sample_rate_hz: rate,
        frame_numbers: frames,
        start_time_s: times.first().copied().unwrap_or(0.0),
        markers,
        source_unit: units,
        analog: None,
        warnings,
        up_axis,
        target_m,
    })
}

/// What the leading `#` lines say.
#[derive(Default)]
struct Meta {
    units: Option<LengthUnit>,
    rate: Option<f64>,
    up: Option<kinanim_core::SignedAxis>,
    target: Option<[f64; 2]>,
    warnings: Vec<String>,
}

/// Reads the `key=value` words of a leading `#` line (a bare word `kinanim`, which kinanim's
/// own files carry, is passed over).
fn read_meta(path: &Path, line_no: usize, line: &str, meta: &mut Meta) -> Result<(), ReadError> {
    let Meta { units, rate, up, target, warnings } = meta;
    let mut ignored: Vec<String> = Vec::new();
    for word in lines::split_blanks(line) {
        let w: &str = &word.text;
        let w = if word.col == first_non_blank_col(line) { w.trim_start_matches('#') } else { w };
        if w.is_empty() {
            continue;
        }
        let Some((key, value)) = w.split_once('=') else {
            if w != "kinanim" {
                ignored.push(w.to_string());
            }
            continue;
        };
        // Column of the value: the word's column plus the key, the `=` and any `#` cut off.
        let value_col = word.col + (word.text.chars().count() - value.chars().count());
        match key.trim().to_ascii_lowercase().as_str() {
            "units" => {
                *units =
                    Some(LengthUnit::parse(value).ok_or_else(|| {
                        lines::syntax(path, line_no, value_col, "a length unit (mm, cm or m)", value)
                    })?);
            }
            "sample_rate_hz" => {
                let r = lines::parse_finite(value).filter(|r| *r > 0.0);
                *rate =
                    Some(r.ok_or_else(|| {
                        lines::syntax(path, line_no, value_col, "a positive sample rate in Hz", value)
                    })?);
            }
            "up" => {
                let a = kinanim_core::SignedAxis::parse(value);
                *up = Some(a.ok_or_else(|| lines::syntax(path, line_no, value_col, "an axis like +z or -y", value))?);
            }
            "target_m" => {
                let xy: Vec<Option<f64>> = value.split(',').map(lines::parse_finite).collect();
                let t = match xy.as_slice() {
                    [Some(x), Some(y)] => Some([*x, *y]),
                    _ => None,
                };
                *target = Some(t.ok_or_else(|| {
                    lines::syntax(path, line_no, value_col, "a target X,Y in metres like 5,1", value)
                })?);
            }
            _ => ignored.push(w.to_string()),
        }
    }
    if !ignored.is_empty() {
        warnings.push(format!(
            "line {line_no}: ignored {} in the # line (known keys: units=, sample_rate_hz=, up=, target_m=)",
            ignored.iter().map(|w| format!("{w:?}")).collect::<Vec<_>>().join(", ")
        ));
    }
    Ok(())
}

fn first_non_blank_col(line: &str) -> usize {
    line.chars().take_while(|c| *c == ' ' || *c == '\t').count() + 1
}

/// One CSV header cell, quoted when it holds a comma, a quote or surrounding blanks. Line
/// breaks (which a cell cannot hold here) become spaces.
fn csv_cell(s: &str) -> String {
    let s = s.replace(['\r', '\n'], " ");
    if s.contains([',', '"']) || s.trim() != s {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s
    }
}

/// The file's bytes for `trial`: `# kinanim units=m sample_rate_hz=<rate>` (with `up=` and
/// `target_m=` where the trial has them), then
/// `frame,time_s,NAME_x,NAME_y[,NAME_z],…` (z only for 3-D trials), then one row per frame,
/// numbers in shortest round-trip form (rounded to 1e-9 m where the trial was converted from
/// another unit, see [`crate::fmt_converted`]), missing samples as empty cells, LF line endings.
/// A marker with a quality has a `NAME_q` column after its coordinates, one with tracked or
/// hand-placed samples a `NAME_src` column (empty where missing).
pub fn to_bytes(trial: &Trial) -> Vec<u8> {
    to_bytes_timed(trial, None)
}

/// As [`to_bytes`], with each frame's own time (a variable-rate video's) in `time_s` where
/// given.
pub fn to_bytes_timed(trial: &Trial, times_s: Option<&[f64]>) -> Vec<u8> {
    use std::fmt::Write;
    let dims = if trial.dims == 2 { 2 } else { 3 };
    let axes = &["x", "y", "z"][..dims];
    let mut out = String::new();
    let _ = write!(out, "# kinanim units=m sample_rate_hz={}", fmt_f64(trial.sample_rate_hz));
    if let Some((a, _)) = trial.up_axis {
        let _ = write!(out, " up={a}");
    }
    if let Some([x, y]) = trial.target_m {
        let _ = write!(out, " target_m={},{}", fmt_f64(x), fmt_f64(y));
    }
    out.push('\n');
    let converted = trial.source_unit != LengthUnit::Metre;
    // A marker from a video or the studio carries its quality and each sample's source.
    let has_src = |m: &Marker| m.provenance.iter().any(|p| matches!(p, Provenance::Tracked | Provenance::Manual));
    out.push_str("frame,time_s");
    for m in &trial.markers {
        for a in axes {
            out.push(',');
            out.push_str(&csv_cell(&format!("{}_{a}", m.name)));
        }
        if m.quality.is_some() {
            out.push(',');
            out.push_str(&csv_cell(&format!("{}_q", m.name)));
        }
        if has_src(m) {
            out.push(',');
            out.push_str(&csv_cell(&format!("{}_src", m.name)));
        }
    }
    out.push('\n');
    for i in 0..trial.n_frames() {
        let t = times_s.and_then(|t| t.get(i).copied()).unwrap_or_else(|| trial.time_s(i));
        let _ = write!(out, "{},{}", trial.frame_numbers[i], fmt_f64(t));
        for m in &trial.markers {
            let present = m.is_present(i);
            let p = match m.positions_m.get(i) {
                Some(p) if present => *p,
                _ => [f64::NAN; 3],
            };
            for c in &p[..dims] {
                out.push(',');
                out.push_str(&if converted { crate::fmt_converted(*c) } else { fmt_f64(*c) });
            }
            if let Some(q) = &m.quality {
                out.push(',');
                if let Some(q) = q.get(i).filter(|q| present && q.is_finite()) {
                    out.push_str(&fmt_f64(*q));
                }
            }
            if has_src(m) {
                out.push(',');
                if present {
                    out.push_str(m.provenance[i].name());
                }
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

    fn read(s: &str) -> Result<Trial, ReadError> {
        parse(Path::new("t.csv"), s.as_bytes(), &ReadOptions::default())
    }

    fn syntax_at(r: Result<Trial, ReadError>) -> (usize, usize, String, String) {
        match r {
            Err(ReadError::Syntax { line, column, expected, found, .. }) => (line, column, expected, found),
            other => panic!("expected a syntax error, got {other:?}"),
        }
    }

    /// A tracker's file (Kinovea and Tracker users get one from `kinanim track`): quality and
    /// source columns are kept, and written back byte for byte.
    #[test]
    fn quality_and_source_columns_round_trip() {
        let text = "# kinanim units=m sample_rate_hz=30\n\
                    frame,time_s,hip_x,hip_y,hip_q,hip_src,elbow_x,elbow_y\n\
                    0,0,0.5,1,0.93,tracked,1,1\n\
                    1,0.0333,,,,,1,1.5\n\
                    2,0.0667,0.52,1.01,,manual,1.1,1.4\n";
        let t = read(text).unwrap();
        t.check().unwrap();
        let hip = &t.markers[0];
        assert_eq!(hip.provenance, [Provenance::Tracked, Provenance::Missing, Provenance::Manual]);
        let q = hip.quality.as_ref().unwrap();
        assert_eq!(q[0], 0.93);
        assert!(q[1].is_nan() && q[2].is_nan());
        assert_eq!(t.markers[1].quality, None);
        assert_eq!(t.markers[1].provenance, [Provenance::Raw; 3]);
        let back = String::from_utf8(to_bytes(&t)).unwrap();
        assert!(back.contains("hip_x,hip_y,hip_q,hip_src,elbow_x,elbow_y\n"), "{back}");
        // (NaN ≠ NaN: the trials compare by their bytes.)
        let again = read(&back).unwrap();
        assert_eq!(again.markers[0].provenance, hip.provenance);
        assert_eq!(to_bytes(&again), back.as_bytes());
    }

    #[test]
    fn bad_quality_and_source_cells_say_where() {
        let (l, c, e, f) = syntax_at(read("A_x,A_y,A_q\n1,1,1.5\n"));
        assert_eq!((l, c, f.as_str()), (2, 5, "1.5"));
        assert!(e.contains("quality"));
        let (l, c, _, f) = syntax_at(read("A_x,A_y,A_src\n1,1,guessed\n"));
        assert_eq!((l, c, f.as_str()), (2, 5, "guessed"));
        let (l, c, _, f) = syntax_at(read("A_x,A_y,B_q\n1,1,0.5\n"));
        assert_eq!((l, c, f.as_str()), (1, 9, "B_q"));
    }

    #[test]
    fn reads_units_rate_names_and_gaps() {
        let t = read(
            "# sample_rate_hz=50 units=cm foo=1\r\n\
             Frame,Time_s,RKNE_2_x,RKNE_2_y,RKNE_2_z,\"a,b_x\",\"a,b_y\",\"a,b_z\"\r\n\
             10,0.5,100,200,300,1,NaN,3\r\n\
             11,0.52,,,,4,5,6\r\n\r\n",
        )
        .unwrap();
        assert_eq!(t.dims, 3);
        assert_eq!(t.sample_rate_hz, 50.0);
        assert_eq!(t.source_unit, LengthUnit::Centimetre);
        assert_eq!(t.frame_numbers, [10, 11]);
        assert_eq!(t.start_time_s, 0.5);
        assert_eq!(t.marker_names(), ["RKNE_2", "a,b"]);
        assert_eq!(t.markers[0].positions_m[0], [1.0, 2.0, 3.0]);
        assert_eq!(t.markers[0].provenance[1], Provenance::Missing);
        assert_eq!(t.markers[1].provenance[0], Provenance::Missing);
        assert_eq!(t.markers[1].positions_m[1], [0.04, 0.05, 0.06]);
        assert!(t.warnings.iter().any(|w| w.contains("foo=1")));
        t.check().unwrap();
    }

    #[test]
    fn two_d_without_frame_column_rate_from_time() {
        let t = read("time,A_x,A_y\n0,1,2\n0.1,3,4\n0.2,5,6\n").unwrap();
        assert_eq!(t.dims, 2);
        assert!((t.sample_rate_hz - 10.0).abs() < 1e-9);
        assert_eq!(t.frame_numbers, [1, 2, 3]);
        assert_eq!(t.markers[0].positions_m[2], [5.0, 6.0, 0.0]);
        assert!(t.warnings.is_empty(), "{:?}", t.warnings);
    }

    #[test]
    fn irregular_time_warns() {
        let t = read("time,A_x,A_y\n0,1,2\n0.1,3,4\n0.2,5,6\n0.35,1,1\n").unwrap();
        assert!(t.warnings.iter().any(|w| w.contains("irregular")));
    }

    #[test]
    fn options_win() {
        let opts = ReadOptions { rate_hz: Some(100.0), units: Some(LengthUnit::Millimetre) };
        let t = parse(Path::new("t.csv"), b"# units=cm sample_rate_hz=10\nA_x,A_y\n1000,2000\n", &opts).unwrap();
        assert_eq!(t.sample_rate_hz, 100.0);
        assert_eq!(t.source_unit, LengthUnit::Millimetre);
        assert_eq!(t.markers[0].positions_m[0], [1.0, 2.0, 0.0]);
        assert_eq!(t.start_time_s, 0.0);
    }

    #[test]
    fn header_errors_are_located() {
        let (l, c, e, f) = syntax_at(read("frame,A_x,A_y,A_z,B_x,B_y\n1,1,1,1,1,1\n"));
        assert_eq!((l, c), (1, 26));
        assert!(e.contains("B_z"), "{e}");
        assert_eq!(f, "end of line");
        let (l, c, _, f) = syntax_at(read("A_x,A_y,B_x,B_y,B_z\n"));
        assert_eq!((l, c, f.as_str()), (1, 17, "B_z"));
        let (l, c, _, f) = syntax_at(read("A_x,A_y,weight\n"));
        assert_eq!((l, c, f.as_str()), (1, 9, "weight"));
        let (l, c, _, _) = syntax_at(read("# units=furlong\nA_x,A_y\n"));
        assert_eq!((l, c), (1, 9));
        let (l, c, e, _) = syntax_at(read("A_y,A_x\n"));
        assert_eq!((l, c, e.as_str()), (1, 1, "A_x"));
    }

    #[test]
    fn duplicate_names_are_errors() {
        for (s, col) in [
            ("frame,A_x,A_y,B_x,B_y,A_x,A_y\n1,1,1,1,1,1,1\n", 23),
            ("A_x,A_x,A_y\n", 5),
            ("A_x,A_y,A_y\n", 9),
            ("time,A_x,A_y,TIME\n", 14),
        ] {
            match read(s) {
                Err(ReadError::DuplicateName { line, column, .. }) => {
                    assert_eq!((line, column), (1, col), "{s}")
                }
                other => panic!("{s}: {other:?}"),
            }
        }
    }

    #[test]
    fn writer_quotes_awkward_names() {
        assert_eq!(csv_cell("a,b_x"), "\"a,b_x\"");
        assert_eq!(csv_cell("q\"_x"), "\"q\"\"_x\"");
        assert_eq!(csv_cell(" s_x"), "\" s_x\"");
        assert_eq!(csv_cell("plain_x"), "plain_x");
    }
}
