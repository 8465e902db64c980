//! Tab- or blank-separated text tables: Tracker exports, Winter's Table A.1, and plain numeric
//! tables such as Pezzack's benchmark.
//!
//! # Tables ([`read_table`])
//!
//! A table is: any lines of prose, then a header line naming the columns, then rows of numbers.
//! The **header is the last line before the first all-numeric line** that is neither blank nor
//! a line of dashes (`-----`, `=====`); the lines above it are kept as the
//! [`preamble`](Table::preamble). A file with no such line gets columns named `col1`, `col2`, ….
//!
//! Cells are separated by tabs when the header is tab-separated with no empty cell between
//! its names (then an empty data cell is a missing value, as Tracker writes one); otherwise by
//! runs of blanks (so `Time\t\tRaw\t\tNoisy` names four columns). A name may be quoted with `'`
//! or `"` (`'RIB CAGE'`); the quotes are stripped. Empty and `nan` cells are NaN. Rows must
//! have as many cells as the header; blank lines may end the file but not interrupt the data.
//! Error columns are the 1-based character column of the offending cell's first character.
//!
//! # Marker trials ([`parse`])
//!
//! On top of the table: leading columns are a frame column (`frame`, `n`, …) and/or a time
//! column (`t`, `time`, `s`, …); the rest are marker coordinates, either `NAME_x NAME_y [NAME_z]`
//! or bare `x y [z]` per marker. Bare markers are named from the line just above the header:
//!
//! * **Tracker** (`mass_A` / `t x y`): one marker, named after the Tracker object on the first
//!   line (`mass_A`). The `t` column gives the rate.
//! * **Winter** (`'FRAME' 'TIME' 'RIB CAGE' …` / `'N' 'S' 'X' 'Y' …`): the names line has one
//!   name per leading column and per marker; each marker has X and Y. This exact layout is
//!   recognized and then defaults to **cm and 69.9 Hz** (its TIME column is rounded to 1 ms, so
//!   the rate cannot be derived from it), with a warning saying so; [`ReadOptions`] override.
//! * Otherwise a names line with one name per marker names them; failing that they are
//!   `marker_1`, `marker_2`, … (with a warning).
//!
//! Units: the options, else (Winter's layout) cm, else metres with a warning that the file does
//! not say. Rate: the options, else (Winter's layout) 69.9 Hz, else one over the time column's
//! median step, else `NoRate`.

use std::path::Path;

use kinanim_core::{unique_names, LengthUnit, Marker, Trial};

use crate::lines::{self, Cell, ColKind, HeaderCol};
use crate::{ReadError, ReadOptions};

/// A numeric table read from text.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names from the header line, quotes stripped (`col1`, `col2`, … without one).
    pub columns: Vec<String>,
    /// One row per data line, one value per column; NaN where a cell is empty or `nan`.
    pub rows: Vec<Vec<f64>>,
    /// The non-blank, non-dash lines above the header: (1-based line number, text).
    pub preamble: Vec<(usize, String)>,
    /// The header's 1-based line number; 0 when the file has none.
    pub header_line: usize,
    /// Each row's 1-based line number.
    pub row_lines: Vec<usize>,
}

impl Table {
    /// The index of the column named `name` (case-insensitive).
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c.trim().eq_ignore_ascii_case(name.trim()))
    }

    /// The values of the column named `name` (case-insensitive).
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.column_index(name)?;
        Some(self.rows.iter().map(|r| r.get(k).copied().unwrap_or(f64::NAN)).collect())
    }
}

/// Reads a numeric table (see the [module documentation](self)).
pub fn read_table(path: &Path, bytes: &[u8]) -> Result<Table, ReadError> {
    Ok(scan(path, bytes)?.table)
}

/// A table with what [`parse`] needs to place errors and name markers.
struct Scanned<'a> {
    table: Table,
    header_cells: Vec<Cell<'a>>,
    header_text: &'a str,
    /// The line just above the header, split like the header: (line number, cells).
    names: Option<(usize, Vec<Cell<'a>>)>,
    /// Character column of each row's cells.
    cell_cols: Vec<Vec<usize>>,
}

fn is_dash_line(line: &str) -> bool {
    let t = line.trim();
    t.len() >= 2 && t.chars().all(|c| c == '-' || c == '=')
}

/// Whether every word of the line is a number (or `nan`) and one at least is a number.
fn is_numeric_line(line: &str) -> bool {
    let words = lines::split_blanks(line);
    !words.is_empty()
        && words.iter().all(|w| !w.quoted && lines::parse_value(&w.text).is_some())
        && words.iter().any(|w| lines::parse_finite(&w.text).is_some())
}

/// Tab cells with trailing empty cells removed.
fn tab_cells_trimmed(line: &str) -> Vec<Cell<'_>> {
    let mut cells = lines::split_tabs(line);
    while cells.last().is_some_and(|c| c.text.is_empty() && !c.quoted) {
        cells.pop();
    }
    cells
}

/// Whether a line is tab-separated with no empty cell between its words.
fn is_clean_tab_line(line: &str) -> bool {
    line.contains('\t') && {
        let cells = tab_cells_trimmed(line);
        !cells.is_empty() && cells.iter().all(|c| !c.text.is_empty() || c.quoted)
    }
}

fn scan<'a>(path: &Path, bytes: &'a [u8]) -> Result<Scanned<'a>, ReadError> {
    if bytes.is_empty() {
        return Err(ReadError::Empty { path: path.to_path_buf() });
    }
    let text = lines::decode(path, bytes)?;
    let all: Vec<(usize, &str)> = lines::numbered_lines(text).collect();
    let Some(data_start) = all.iter().position(|(_, l)| is_numeric_line(l)) else {
        let last = all.iter().rev().find(|(_, l)| !lines::is_blank(l)).map_or(1, |(n, _)| *n);
        return Err(ReadError::NoData { path: path.to_path_buf(), line: last });
    };
    let above: Vec<(usize, &str)> =
        all[..data_start].iter().filter(|(_, l)| !lines::is_blank(l) && !is_dash_line(l)).copied().collect();
    let header = above.last().copied();
    let first_data = all[data_start].1;
    let tab_mode = match header {
        Some((_, h)) => is_clean_tab_line(h),
        None => is_clean_tab_line(first_data),
    };
    let split = |line: &'a str| -> Vec<Cell<'a>> {
        if tab_mode {
            tab_cells_trimmed(line)
        } else {
            lines::split_blanks(line)
        }
    };
    let (header_line, header_text, header_cells) = match header {
        Some((n, h)) => (n, h, split(h)),
        None => (0, "", Vec::new()),
    };
    let columns: Vec<String> = if header.is_some() {
        header_cells.iter().map(|c| c.text.to_string()).collect()
    } else {
        (1..=split(first_data).len()).map(|k| format!("col{k}")).collect()
    };
    let names =
        above.len().checked_sub(2).map(|k| above[k]).filter(|(n, _)| *n + 1 == header_line).map(|(n, l)| (n, split(l)));
    let preamble = above[..above.len().saturating_sub(1)].iter().map(|(n, l)| (*n, l.trim().to_string())).collect();

    let ncols = columns.len();
    let mut rows = Vec::new();
    let mut row_lines = Vec::new();
    let mut cell_cols = Vec::new();
    let mut blank_at: Option<usize> = None;
    for &(n, l) in &all[data_start..] {
        if lines::is_blank(l) {
            blank_at.get_or_insert(n);
            continue;
        }
        if let Some(b) = blank_at {
            return Err(lines::syntax(path, b, 1, "a data row", "a blank line"));
        }
        let mut cells = if tab_mode { lines::split_tabs(l) } else { lines::split_blanks(l) };
        while cells.len() > ncols && cells.last().is_some_and(|c| c.text.is_empty()) {
            cells.pop();
        }
        if cells.len() != ncols {
            let column = cells.get(ncols).map_or(lines::end_col(l), |c| c.col);
            let expected = if header_line > 0 {
                format!("{ncols} cells, as in the header on line {header_line}")
            } else {
                format!("{ncols} cells, as in the first row")
            };
            return Err(lines::syntax(path, n, column, expected, format!("{} cells", cells.len())));
        }
        let mut row = Vec::with_capacity(ncols);
        for c in &cells {
            if c.quoted {
                return Err(lines::syntax(path, n, c.col, "a number", &c.text));
            }
            row.push(lines::value_cell(path, n, c)?);
        }
        rows.push(row);
        row_lines.push(n);
        cell_cols.push(cells.iter().map(|c| c.col).collect());
    }
    Ok(Scanned {
        table: Table { columns, rows, preamble, header_line, row_lines },
        header_cells,
        header_text,
        names,
        cell_cols,
    })
}

#[derive(Clone, Copy, PartialEq, Debug)]
enum Role {
    Frame,
    Time,
}

fn role_of(word: &str) -> Option<Role> {
    match word.trim().to_ascii_lowercase().as_str() {
        "frame" | "frames" | "frame#" | "frame #" | "frame_no" | "n" | "#" | "no" | "nr" => Some(Role::Frame),
        "t" | "time" | "time_s" | "time(s)" | "time (s)" | "t(s)" | "t (s)" | "s" | "sec" | "secs" | "seconds" => {
            Some(Role::Time)
        }
        _ => None,
    }
}

/// Parses a marker trial from Tracker/Winter-style text (see the [module documentation](self)).
pub fn parse(path: &Path, bytes: &[u8], options: &ReadOptions) -> Result<Trial, ReadError> {
    let s = scan(path, bytes)?;
    let t = &s.table;
    if t.header_line == 0 {
        let first = t.row_lines.first().copied().unwrap_or(1);
        return Err(lines::syntax(
            path,
            first,
            1,
            "a header line naming the columns (t x y, or frame time NAME_x NAME_y …)",
            "numbers",
        ));
    }
    let hl = t.header_line;
    let mut warnings = Vec::new();

    // Leading columns, then coordinates.
    let lead =
        s.header_cells.iter().position(|c| lines::axis_of(&c.text, true).is_some()).unwrap_or(s.header_cells.len());
    let mut header_cols = Vec::with_capacity(s.header_cells.len());
    for (i, c) in s.header_cells.iter().enumerate() {
        let kind = match lines::axis_of(&c.text, true) {
            Some((name, axis)) if i >= lead => ColKind::Axis { name, axis },
            _ if i < lead => ColKind::Other,
            _ => {
                return Err(lines::syntax(
                    path,
                    hl,
                    c.col,
                    "a marker coordinate column (x, y, z or NAME_x, NAME_y, NAME_z)",
                    &c.text,
                ))
            }
        };
        header_cols.push(HeaderCol { kind, col: c.col, text: c.text.to_string() });
    }
    let groups = lines::group_axes(path, hl, lines::end_col(s.header_text), &header_cols, false)?;
    let Some(dims) = groups.first().map(|g| g.dims) else {
        let at = s.header_cells.iter().find(|c| role_of(&c.text).is_none());
        return Err(lines::syntax(
            path,
            hl,
            at.map_or(1, |c| c.col),
            "marker coordinate columns (x y [z] per marker) after the frame and time columns \
             (a table of other numbers, such as an angle over time, goes through `kinanim filter`)",
            at.map_or(s.header_text, |c| c.text.as_ref()),
        ));
    };

    // The names line: aligned with every column (Winter), or one name per marker.
    let names_words: Vec<String> = s
        .names
        .as_ref()
        .map(|(_, cells)| cells.iter().map(|c| c.text.trim().to_string()).collect())
        .unwrap_or_default();
    let aligned = !names_words.is_empty() && names_words.len() == lead + groups.len();
    // Tracker's multi-track export puts each name over its track's x column, leaving the time
    // column's and the y columns' cells empty (`\thip\t\tknee\t\t`): the non-empty words.
    let names_words: Vec<String> = if aligned || names_words.len() == groups.len() {
        names_words
    } else {
        let filled: Vec<String> = names_words.iter().filter(|w| !w.is_empty()).cloned().collect();
        if filled.len() == groups.len() {
            filled
        } else {
            names_words
        }
    };
    let per_marker = !aligned && !names_words.is_empty() && names_words.len() == groups.len();

    // Roles of the leading columns.
    let mut frame_col = None;
    let mut time_col = None;
    for (i, c) in s.header_cells.iter().enumerate().take(lead) {
        let role = role_of(&c.text).or_else(|| aligned.then(|| names_words.get(i).and_then(|w| role_of(w))).flatten());
        let slot = match role {
            Some(Role::Frame) => &mut frame_col,
            Some(Role::Time) => &mut time_col,
            None => {
                return Err(lines::syntax(
                    path,
                    hl,
                    c.col,
                    "a frame or time column, or marker coordinates x y [z]",
                    &c.text,
                ))
            }
        };
        if slot.is_some() {
            return Err(lines::syntax(
                path,
                hl,
                c.col,
                format!("one {} column", if role == Some(Role::Frame) { "frame" } else { "time" }),
                &c.text,
            ));
        }
        *slot = Some(i);
    }

    let winter = aligned
        && lead == 2
        && dims == 2
        && names_words[0].eq_ignore_ascii_case("FRAME")
        && names_words[1].eq_ignore_ascii_case("TIME")
        && s.header_cells[0].text.eq_ignore_ascii_case("N")
        && s.header_cells[1].text.eq_ignore_ascii_case("S");

    // Marker labels.
    let mut unnamed = false;
    let labels: Vec<String> = groups
        .iter()
        .enumerate()
        .map(|(k, g)| match &g.name {
            Some(n) => n.clone(),
            None if aligned => names_words[lead + k].clone(),
            None if per_marker => names_words[k].clone(),
            None => {
                unnamed = true;
                format!("marker_{}", k + 1)
            }
        })
        .collect();
    if unnamed {
        warnings.push(format!(
            "no names line above the header on line {hl} matches the {} markers; named them \
             marker_1, marker_2, …",
            groups.len()
        ));
    }
    let (names, rename_warnings) = unique_names(&labels);
    warnings.extend(rename_warnings);

    // Units and rate.
    let mut assumed: Vec<&str> = Vec::new();
    let units = match options.units {
        Some(u) => u,
        None if winter => {
            assumed.push("cm");
            LengthUnit::Centimetre
        }
        None => {
            warnings.push("the file does not state its length unit; assumed metres (give --units)".to_string());
            LengthUnit::Metre
        }
    };
    let per_metre = lines::units_per_metre(units);

    let n = t.rows.len();
    let cell = |r: usize, k: usize| (t.rows[r][k], s.cell_cols[r].get(k).copied().unwrap_or(1));
    let shown = |x: f64| lines::shorten(&crate::fmt_f64(x));
    let mut times = Vec::new();
    if let Some(k) = time_col {
        for r in 0..n {
            let (x, col) = cell(r, k);
            if x.is_nan() {
                return Err(lines::syntax(path, t.row_lines[r], col, "a time in seconds", shown(x)));
            }
            times.push(x);
        }
        lines::check_increasing(path, &times, &t.row_lines)?;
    }
    let mut frames = Vec::with_capacity(n);
    match frame_col {
        Some(k) => {
            for r in 0..n {
                let (x, col) = cell(r, k);
                let f = (x.fract() == 0.0 && x.abs() < 9.223_372_036_854_776e18).then_some(x as i64);
                match f {
                    Some(f) => frames.push(f),
                    None => return Err(lines::syntax(path, t.row_lines[r], col, "a whole frame number", shown(x))),
                }
            }
        }
        None => frames.extend(1..=n as i64),
    }

    let stated = match lines::option_rate(options.rate_hz, &mut warnings) {
        Some(r) => Some(r),
        None if winter => {
            assumed.push("69.9 Hz");
            Some(69.9)
        }
        None => None,
    };
    let rate = match stated {
        Some(r) => {
            if let Some(w) = lines::span_warning(&times, r) {
                warnings.push(w);
            }
            r
        }
        None => lines::rate_from_times(&times, &mut warnings)
            .ok_or_else(|| ReadError::NoRate { path: path.to_path_buf() })?,
    };
    if !assumed.is_empty() {
        warnings.push(format!(
            "recognized the layout of Winter's Table A.1 ('FRAME' 'TIME' / 'N' 'S' 'X' 'Y'): \
             read it as {} (its TIME column is rounded to 1 ms); give --units and --rate-hz to \
             override",
            assumed.join(" and ")
        ));
    }

    let markers = groups
        .iter()
        .zip(names)
        .zip(labels)
        .map(|((g, name), label)| {
            let p = t
                .rows
                .iter()
                .map(|row| {
                    let c = |a: usize| row.get(g.first + a).copied().unwrap_or(f64::NAN) / per_metre;
                    [c(0), c(1), if dims == 3 { c(2) } else { 0.0 }]
                })
                .collect();
            Marker::from_raw(name, label, p)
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
        up_axis: None,
        target_m: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use kinanim_core::Provenance;

    fn read(s: &str) -> Result<Trial, ReadError> {
        parse(Path::new("t.txt"), s.as_bytes(), &ReadOptions::default())
    }

    #[test]
    fn tracker_layout_names_the_marker_after_the_object() {
        let t = read("mass_A\nt\tx\ty\n0\t1\t2\n0.5\t\t\n1.0\t3\t4\n").unwrap();
        assert_eq!(t.marker_names(), ["mass_A"]);
        assert_eq!(t.sample_rate_hz, 2.0);
        assert_eq!(t.markers[0].provenance[1], Provenance::Missing);
        assert_eq!(t.markers[0].positions_m[2], [3.0, 4.0, 0.0]);
        assert_eq!(t.dims, 2);
    }

    #[test]
    fn winter_layout_defaults_to_cm_and_69_9_hz() {
        let s = "'FRAME' 'TIME' 'RIB CAGE' 'HIP'\n 'N' 'S' 'X' 'Y' 'X' 'Y'\n\
                 1 0 100 200 1 2\n2 0.014 100 200 1 2\n3 0.029 100 200 1 2\n";
        let t = read(s).unwrap();
        assert_eq!(t.marker_names(), ["RIB CAGE", "HIP"]);
        assert_eq!(t.sample_rate_hz, 69.9);
        assert_eq!(t.source_unit, LengthUnit::Centimetre);
        assert_eq!(t.markers[0].positions_m[0], [1.0, 2.0, 0.0]);
        assert!(t.warnings.iter().any(|w| w.contains("Winter")));
        let opts = ReadOptions { rate_hz: Some(70.0), units: Some(LengthUnit::Millimetre) };
        let t = parse(Path::new("w.txt"), s.as_bytes(), &opts).unwrap();
        assert_eq!(t.sample_rate_hz, 70.0);
        assert_eq!(t.source_unit, LengthUnit::Millimetre);
        assert!(!t.warnings.iter().any(|w| w.contains("Winter")));
    }

    #[test]
    fn named_columns_and_three_d() {
        let t = read("time A_x A_y A_z B_x B_y B_z\n0 1 2 3 4 5 6\n0.01 1 2 3 4 5 nan\n").unwrap();
        assert_eq!(t.dims, 3);
        assert_eq!(t.marker_names(), ["A", "B"]);
        assert!((t.sample_rate_hz - 100.0).abs() < 1e-9);
        assert_eq!(t.markers[1].provenance[1], Provenance::Missing);
    }

    #[test]
    fn table_header_is_the_last_line_before_numbers() {
        let s = "Some prose, 1996.\n\nTime\t\tRaw\t\tNoisy\n-------\n0.0\t1\t2\n0.1\t3\t4\n";
        let t = read_table(Path::new("p.txt"), s.as_bytes()).unwrap();
        assert_eq!(t.columns, ["Time", "Raw", "Noisy"]);
        assert_eq!(t.rows, [[0.0, 1.0, 2.0], [0.1, 3.0, 4.0]]);
        assert_eq!(t.preamble, [(1, "Some prose, 1996.".to_string())]);
        assert_eq!(t.header_line, 3);
        assert_eq!(t.row_lines, [5, 6]);
        assert_eq!(t.column("raw"), Some(vec![1.0, 3.0]));
        // Not marker data.
        match parse(Path::new("p.txt"), s.as_bytes(), &ReadOptions::default()) {
            Err(ReadError::Syntax { line, column, found, .. }) => {
                assert_eq!((line, column, found.as_str()), (3, 7, "Raw"))
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn headerless_table_gets_numbered_columns() {
        let t = read_table(Path::new("p.txt"), b"1 2\n3 4\n").unwrap();
        assert_eq!(t.columns, ["col1", "col2"]);
        assert_eq!(t.header_line, 0);
        assert!(matches!(read("1 2\n3 4\n"), Err(ReadError::Syntax { line: 1, .. })));
    }
}
