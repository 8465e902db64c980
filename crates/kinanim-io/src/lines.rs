//! Line and cell tokenizing shared by the text readers (`csv`, `text`, `trc`).
//!
//! Positions in errors are 1-based: the line number, and the **character column of the
//! offending cell's first character** (counting Unicode scalar values from the start of the
//! line; for a quoted cell, the column of its opening quote; for a cell that is missing at the
//! end of a line, the column just past the line's last character).

use std::borrow::Cow;
use std::path::Path;

use kinanim_core::LengthUnit;

use crate::ReadError;

/// One cell of a line: its text (quotes removed, surrounding blanks trimmed unless quoted) and
/// the 1-based character column where it starts.
#[derive(Clone, Debug)]
pub(crate) struct Cell<'a> {
    pub text: Cow<'a, str>,
    pub col: usize,
    pub quoted: bool,
}

impl Cell<'_> {
    pub fn is_empty(&self) -> bool {
        self.text.is_empty() && !self.quoted
    }
}

/// A `Syntax` error.
pub(crate) fn syntax(
    path: &Path,
    line: usize,
    column: usize,
    expected: impl Into<String>,
    found: impl AsRef<str>,
) -> ReadError {
    ReadError::Syntax {
        path: path.to_path_buf(),
        line,
        column,
        expected: expected.into(),
        found: shorten(found.as_ref()),
    }
}

/// At most 60 characters of `s` for an error message.
pub(crate) fn shorten(s: &str) -> String {
    const MAX: usize = 60;
    if s.chars().count() <= MAX {
        s.to_string()
    } else {
        let mut out: String = s.chars().take(MAX).collect();
        out.push('…');
        out
    }
}

/// The bytes as UTF-8 text (a leading byte-order mark removed), or a `Syntax` error at the
/// first byte that is not UTF-8. Text that is empty or only whitespace is `Empty`.
pub(crate) fn decode<'a>(path: &Path, bytes: &'a [u8]) -> Result<&'a str, ReadError> {
    let text = match std::str::from_utf8(bytes) {
        Ok(t) => t,
        Err(e) => {
            let good = &bytes[..e.valid_up_to()];
            // `good` is valid UTF-8 by construction; fall back to a lossy count otherwise.
            let good = String::from_utf8_lossy(good);
            let line = good.matches('\n').count() + 1;
            let line_start = good.rfind('\n').map_or(0, |i| i + 1);
            let column = good[line_start..].chars().count() + 1;
            let bad = bytes.get(e.valid_up_to()).copied().unwrap_or(0);
            return Err(syntax(path, line, column, "UTF-8 text", format!("byte 0x{bad:02X}")));
        }
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.trim().is_empty() {
        return Err(ReadError::Empty { path: path.to_path_buf() });
    }
    Ok(text)
}

/// The lines of `text` with their 1-based numbers, a trailing `\r` removed (so LF and CRLF
/// files read the same). A final newline does not start another line.
pub(crate) fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let body = text.strip_suffix('\n').unwrap_or(text);
    body.split('\n').enumerate().map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
}

pub(crate) fn is_blank(line: &str) -> bool {
    line.trim().is_empty()
}

/// The 1-based character column just past the end of `line`.
pub(crate) fn end_col(line: &str) -> usize {
    line.chars().count() + 1
}

/// Character columns (1-based) of each byte offset's character, computed lazily in one pass.
struct Columns<'a> {
    line: &'a str,
    byte: usize,
    col: usize,
}

impl<'a> Columns<'a> {
    fn new(line: &'a str) -> Self {
        Columns { line, byte: 0, col: 1 }
    }

    /// The column of byte offset `at` (offsets must be asked in increasing order).
    fn at(&mut self, at: usize) -> usize {
        if at > self.byte {
            let stop = at.min(self.line.len());
            self.col += self.line.get(self.byte..stop).map_or(0, |s| s.chars().count());
            self.byte = stop;
        }
        self.col
    }
}

/// Splits a CSV line at commas. A cell whose first non-blank character is `"` is quoted: it
/// runs to the closing quote, `""` inside standing for one `"`, and only blanks may follow it
/// before the next comma. Unquoted cells are trimmed of blanks. Quoted cells may not span lines.
pub(crate) fn split_csv<'a>(path: &Path, line_no: usize, line: &'a str) -> Result<Vec<Cell<'a>>, ReadError> {
    split_separated(path, line_no, line, b',')
}

/// [`split_csv`] with another separator byte (`;` in Kinovea's exports under a decimal-comma
/// locale).
pub(crate) fn split_separated<'a>(
    path: &Path,
    line_no: usize,
    line: &'a str,
    sep: u8,
) -> Result<Vec<Cell<'a>>, ReadError> {
    let mut cells = Vec::new();
    let mut cols = Columns::new(line);
    let bytes = line.as_bytes();
    let mut start = 0usize;
    loop {
        // Skip leading blanks to see whether the cell is quoted.
        let mut i = start;
        while i < bytes.len() && (bytes[i] == b' ' || bytes[i] == b'\t') {
            i += 1;
        }
        if i < bytes.len() && bytes[i] == b'"' {
            let col = cols.at(i);
            let mut text = String::new();
            let mut j = i + 1;
            let mut closed = false;
            while j < bytes.len() {
                if bytes[j] == b'"' {
                    if bytes.get(j + 1) == Some(&b'"') {
                        text.push('"');
                        j += 2;
                        continue;
                    }
                    closed = true;
                    j += 1;
                    break;
                }
                // Copy one whole character.
                let ch_len = line[j..].chars().next().map_or(1, char::len_utf8);
                text.push_str(&line[j..j + ch_len]);
                j += ch_len;
            }
            if !closed {
                return Err(syntax(
                    path,
                    line_no,
                    end_col(line),
                    format!("a closing quote for the cell opened at column {col}"),
                    "end of line",
                ));
            }
            while j < bytes.len() && (bytes[j] == b' ' || bytes[j] == b'\t') {
                j += 1;
            }
            cells.push(Cell { text: Cow::Owned(text), col, quoted: true });
            if j >= bytes.len() {
                break;
            }
            if bytes[j] != sep {
                let c = cols.at(j);
                let rest: String = line[j..].chars().take(1).collect();
                let what = format!("a {:?} after the closing quote", sep as char);
                return Err(syntax(path, line_no, c, what, rest));
            }
            start = j + 1;
        } else {
            let end = line[start..].find(sep as char).map_or(line.len(), |k| start + k);
            let raw = &line[start..end];
            let trimmed_start = raw.len() - raw.trim_start().len();
            let text = raw.trim();
            let col = if text.is_empty() { cols.at(start) } else { cols.at(start + trimmed_start) };
            cells.push(Cell { text: Cow::Borrowed(text), col, quoted: false });
            if end >= line.len() {
                break;
            }
            start = end + 1;
        }
    }
    Ok(cells)
}

/// Splits a line at every tab; cells are trimmed of spaces. A cell wrapped in matching `'` or
/// `"` quotes loses them.
pub(crate) fn split_tabs(line: &str) -> Vec<Cell<'_>> {
    let mut cells = Vec::new();
    let mut cols = Columns::new(line);
    let mut start = 0usize;
    for piece in line.split('\t') {
        let lead = piece.len() - piece.trim_start().len();
        let text = piece.trim();
        let col = if text.is_empty() { cols.at(start) } else { cols.at(start + lead) };
        let (text, quoted) = unquote(text);
        cells.push(Cell { text: Cow::Borrowed(text), col, quoted });
        start += piece.len() + 1;
    }
    cells
}

fn unquote(s: &str) -> (&str, bool) {
    for q in ['\'', '"'] {
        if s.len() >= 2 && s.starts_with(q) && s.ends_with(q) {
            return (&s[1..s.len() - 1], true);
        }
    }
    (s, false)
}

/// Splits a line at runs of blanks (spaces and tabs). A token starting with `'` or `"` runs to
/// the matching quote (blanks inside kept, the quotes removed); an unclosed quote runs to the
/// end of the line. Never fails: prose lines go through here too.
pub(crate) fn split_blanks(line: &str) -> Vec<Cell<'_>> {
    let mut cells = Vec::new();
    let mut col = 1usize;
    let mut chars = line.char_indices().peekable();
    while let Some(&(i, c)) = chars.peek() {
        if c == ' ' || c == '\t' {
            chars.next();
            col += 1;
            continue;
        }
        let start_col = col;
        if c == '\'' || c == '"' {
            chars.next();
            col += 1;
            let content_start = i + c.len_utf8();
            let mut content_end = line.len();
            let mut after = line.len();
            for (j, d) in chars.by_ref() {
                col += 1;
                if d == c {
                    content_end = j;
                    after = j + d.len_utf8();
                    break;
                }
            }
            // Anything glued to the closing quote belongs to the token.
            let mut tail_end = after;
            while let Some(&(j, d)) = chars.peek() {
                if d == ' ' || d == '\t' {
                    break;
                }
                chars.next();
                col += 1;
                tail_end = j + d.len_utf8();
            }
            let text = if tail_end > after {
                Cow::Owned(format!("{}{}", &line[content_start..content_end], &line[after..tail_end]))
            } else {
                Cow::Borrowed(&line[content_start..content_end])
            };
            cells.push(Cell { text, col: start_col, quoted: true });
        } else {
            let mut end = line.len();
            while let Some(&(j, d)) = chars.peek() {
                if d == ' ' || d == '\t' {
                    end = j;
                    break;
                }
                chars.next();
                col += 1;
            }
            cells.push(Cell { text: Cow::Borrowed(&line[i..end]), col: start_col, quoted: false });
        }
    }
    cells
}

/// A number cell: empty or `nan` (any case) is a missing sample (NaN); otherwise a finite
/// number.
pub(crate) fn parse_value(s: &str) -> Option<f64> {
    let s = s.trim();
    if s.is_empty() || s.eq_ignore_ascii_case("nan") {
        return Some(f64::NAN);
    }
    parse_finite(s)
}

/// A finite number, or `None`. Rust's grammar (`1`, `-1.5e3`, `.5`), not `inf`.
pub(crate) fn parse_finite(s: &str) -> Option<f64> {
    let s = s.trim();
    // Keep to plain decimal notation: digits, sign, point, exponent.
    if !s.bytes().all(|b| b.is_ascii_digit() || matches!(b, b'+' | b'-' | b'.' | b'e' | b'E')) {
        return None;
    }
    s.parse::<f64>().ok().filter(|x| x.is_finite())
}

/// A coordinate cell, or a `Syntax` error naming it.
pub(crate) fn value_cell(path: &Path, line: usize, cell: &Cell) -> Result<f64, ReadError> {
    parse_value(&cell.text).ok_or_else(|| syntax(path, line, cell.col, "a number", &cell.text))
}

/// A time cell (seconds, required), or a `Syntax` error naming it.
pub(crate) fn time_cell(path: &Path, line: usize, cell: &Cell) -> Result<f64, ReadError> {
    parse_finite(&cell.text).ok_or_else(|| syntax(path, line, cell.col, "a time in seconds", &cell.text))
}

/// A frame number cell: an integer (`12` or `12.0`), or a `Syntax` error naming it.
pub(crate) fn frame_cell(path: &Path, line: usize, cell: &Cell) -> Result<i64, ReadError> {
    frame_number(&cell.text).ok_or_else(|| syntax(path, line, cell.col, "a whole frame number", &cell.text))
}

pub(crate) fn frame_number(s: &str) -> Option<i64> {
    let s = s.trim();
    if let Ok(n) = s.parse::<i64>() {
        return Some(n);
    }
    let x = parse_finite(s)?;
    // 2^63 is exactly representable; anything at or past it does not fit.
    (x.fract() == 0.0 && x.abs() < 9.223_372_036_854_776e18).then_some(x as i64)
}

/// How many file units make one metre: dividing by this (rather than multiplying by
/// `metres_per_unit`) gives the correctly rounded metre value of the file's number.
pub(crate) fn units_per_metre(unit: LengthUnit) -> f64 {
    match unit {
        LengthUnit::Millimetre => 1000.0,
        LengthUnit::Centimetre => 100.0,
        LengthUnit::Metre => 1.0,
    }
}

/// A usable sample rate from the options (positive, finite), with a warning if one was given
/// but is not usable.
pub(crate) fn option_rate(rate: Option<f64>, warnings: &mut Vec<String>) -> Option<f64> {
    match rate {
        Some(r) if r.is_finite() && r > 0.0 => Some(r),
        Some(r) => {
            warnings.push(format!("ignored the given sample rate {r} Hz: not a positive number"));
            None
        }
        None => None,
    }
}

/// `TimeBackwards` at the first time that does not increase on the one before.
pub(crate) fn check_increasing(path: &Path, times: &[f64], lines: &[usize]) -> Result<(), ReadError> {
    for (k, w) in times.windows(2).enumerate() {
        if w[1] <= w[0] {
            return Err(ReadError::TimeBackwards {
                path: path.to_path_buf(),
                line: lines.get(k + 1).copied().unwrap_or(0),
                time_s: w[1],
                previous_s: w[0],
            });
        }
    }
    Ok(())
}

/// Frame rates cameras record at, for times written too coarsely to give the rate exactly.
const CAMERA_RATES_HZ: [f64; 22] = [
    23.976, 24.0, 25.0, 29.97, 30.0, 48.0, 50.0, 59.94, 60.0, 90.0, 100.0, 119.88, 120.0, 150.0, 180.0, 200.0, 240.0,
    250.0, 300.0, 480.0, 500.0, 1000.0,
];

/// The finest decimal step the times are written at (1e-3 for whole milliseconds), 0 when they
/// use more than 9 decimals.
fn written_resolution_s(times: &[f64]) -> f64 {
    for d in 0..=9 {
        let scale = 10f64.powi(d);
        if times.iter().all(|t| {
            let v = t * scale;
            (v - v.round()).abs() <= 1e-6 * v.abs().max(1.0)
        }) {
            return 1.0 / scale;
        }
    }
    0.0
}

/// The sample rate from increasing times: (n − 1) over the span when every step is within 1 %
/// of the median step (or within the resolution the times are written at), else one over the median step with a warning; rounded to 9 significant
/// digits. `None` with fewer than two times.
pub(crate) fn rate_from_times(times: &[f64], warnings: &mut Vec<String>) -> Option<f64> {
    let mut steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return None;
    }
    let original = steps.clone();
    steps.sort_by(f64::total_cmp);
    let n = steps.len();
    let median = if n % 2 == 1 { steps[n / 2] } else { (steps[n / 2 - 1] + steps[n / 2]) / 2.0 };
    if !(median.is_finite() && median > 0.0) {
        return None;
    }
    // A step may differ from the median by 1 %, or by the resolution the times are written at
    // (Kinovea's whole milliseconds make 1/30 s steps of 33 and 34 ms).
    // Only a resolution well below the step counts: 0.1 s steps written to 0.1 s say nothing.
    let resolution = written_resolution_s(times);
    let tolerance = if resolution < 0.25 * median { (0.01 * median).max(1.01 * resolution) } else { 0.01 * median };
    let off: Vec<f64> = original.iter().map(|s| (s - median).abs()).filter(|d| *d > tolerance).collect();
    if !off.is_empty() {
        let worst = off.iter().copied().fold(0.0, f64::max);
        warnings.push(format!(
            "the time column is irregular: {} of {n} steps differ from the median step {median} s \
             by more than 1 % (at most by {worst} s); used {} Hz",
            off.len(),
            crate::round_rate_hz(1.0 / median)
        ));
    }
    // Regular steps: the whole span, which averages the rounding of each written time (7
    // digits in Tracker's 3.333333E-2, whole ms in Kinovea's), over the median step.
    let span = times[times.len() - 1] - times[0];
    if off.is_empty() && span.is_finite() && span > 0.0 {
        let from_span = (times.len() - 1) as f64 / span;
        // Times written coarsely (whole ms): a common camera rate that reproduces every
        // written time within its rounding is the rate they were written from.
        let r = resolution;
        if r >= 1e-4 && r < 0.25 * median {
            let fits = |rate: f64| {
                let (lo, hi) = times.iter().enumerate().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (i, t)| {
                    let e = t - i as f64 / rate;
                    (lo.min(e), hi.max(e))
                });
                hi - lo <= r * (1.0 + 1e-6)
            };
            let best = CAMERA_RATES_HZ
                .iter()
                .copied()
                .filter(|&c| (c - from_span).abs() <= 0.01 * c && fits(c))
                .min_by(|a, b| (a - from_span).abs().total_cmp(&(b - from_span).abs()));
            if let Some(c) = best {
                return Some(c);
            }
        }
        return Some(crate::round_rate_hz(from_span));
    }
    Some(crate::round_rate_hz(1.0 / median))
}

/// A warning when a time column's span disagrees with `rate_hz` by more than half a step.
pub(crate) fn span_warning(times: &[f64], rate_hz: f64) -> Option<String> {
    let (first, last) = (*times.first()?, *times.last()?);
    let expected = (times.len() - 1) as f64 / rate_hz;
    let span = last - first;
    ((span - expected).abs() > 0.5 / rate_hz)
        .then(|| format!("the time column spans {span} s but {} frames at {rate_hz} Hz span {expected} s", times.len()))
}

/// What one header column holds, for grouping marker coordinates.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum ColKind {
    /// Not a coordinate (frame, time, …): ends any open marker.
    Other,
    /// Coordinate `axis` (0 = x, 1 = y, 2 = z) of marker `name` (`None` for a bare `x`).
    Axis { name: Option<String>, axis: usize },
}

/// A header column: its kind, where it starts and its text.
pub(crate) struct HeaderCol {
    pub kind: ColKind,
    pub col: usize,
    pub text: String,
}

/// A marker's columns: `x` at header index `first`, then `y` and, for `dims == 3`, `z`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Group {
    pub name: Option<String>,
    pub first: usize,
    pub dims: usize,
    /// Character column of its `x` header cell.
    pub col: usize,
}

/// The marker a header cell names: `NAME_x` (split at the last underscore, axis letter in
/// either case) gives `Some(NAME)`; a bare `x`/`y`/`z` gives `None` when `bare` is allowed.
pub(crate) fn axis_of(text: &str, bare: bool) -> Option<(Option<String>, usize)> {
    let axis = |c: &str| match c {
        "x" | "X" => Some(0),
        "y" | "Y" => Some(1),
        "z" | "Z" => Some(2),
        _ => None,
    };
    if bare {
        if let Some(a) = axis(text.trim()) {
            return Some((None, a));
        }
    }
    let k = text.rfind('_')?;
    Some((Some(text[..k].to_string()), axis(&text[k + 1..])?))
}

/// Groups coordinate columns into markers, in order: each marker is `x`, `y` and optionally
/// `z`, consecutive and of one name; every marker has the dimension of the first. With
/// `duplicates_are_errors`, a named marker whose columns appear again is `DuplicateName`.
pub(crate) fn group_axes(
    path: &Path,
    line_no: usize,
    line_end: usize,
    cols: &[HeaderCol],
    duplicates_are_errors: bool,
) -> Result<Vec<Group>, ReadError> {
    use std::collections::HashSet;
    let label = |name: &Option<String>, axis: usize| {
        let a = ["x", "y", "z"][axis.min(2)];
        match name {
            Some(n) => format!("{n}_{a}"),
            None => a.to_string(),
        }
    };
    // What is at header index `i` (for "found"), with its column.
    let at = |i: usize| -> (usize, String) {
        match cols.get(i) {
            Some(c) => (c.col, c.text.clone()),
            None => (line_end, "end of line".to_string()),
        }
    };
    let mut groups: Vec<Group> = Vec::new();
    let mut seen: HashSet<String> = HashSet::new();
    let mut open: Option<Group> = None;
    let close = |open: &mut Option<Group>, next: usize, groups: &mut Vec<Group>| -> Result<(), ReadError> {
        let Some(g) = open.take() else {
            return Ok(());
        };
        if g.dims < 2 {
            let (c, found) = at(next);
            return Err(syntax(path, line_no, c, format!("{} after {}", label(&g.name, 1), label(&g.name, 0)), found));
        }
        if let Some(first) = groups.first() {
            if g.dims == 2 && first.dims == 3 {
                let (c, found) = at(next);
                return Err(syntax(
                    path,
                    line_no,
                    c,
                    format!("{} (the first marker has 3 coordinates)", label(&g.name, 2)),
                    found,
                ));
            }
        }
        groups.push(g);
        Ok(())
    };
    for (i, hc) in cols.iter().enumerate() {
        match &hc.kind {
            ColKind::Other => close(&mut open, i, &mut groups)?,
            ColKind::Axis { name, axis } => {
                let is_dup = |seen: &HashSet<String>, open: &Option<Group>| {
                    duplicates_are_errors
                        && name.as_ref().is_some_and(|n| {
                            seen.contains(n) || open.as_ref().is_some_and(|g| g.name.as_ref() == Some(n))
                        })
                };
                let dup_err = || ReadError::DuplicateName {
                    path: path.to_path_buf(),
                    line: line_no,
                    column: hc.col,
                    name: name.clone().unwrap_or_default(),
                };
                match axis {
                    0 => {
                        if is_dup(&seen, &open) {
                            return Err(dup_err());
                        }
                        close(&mut open, i, &mut groups)?;
                        if let Some(n) = name {
                            seen.insert(n.clone());
                        }
                        open = Some(Group { name: name.clone(), first: i, dims: 1, col: hc.col });
                    }
                    _ => {
                        let fits = open.as_ref().is_some_and(|g| g.name == *name && g.dims == *axis);
                        if !fits {
                            if is_dup(&seen, &open) {
                                return Err(dup_err());
                            }
                            let expected = match &open {
                                Some(g) if g.dims < 3 => label(&g.name, g.dims),
                                _ => label(name, 0),
                            };
                            return Err(syntax(path, line_no, hc.col, expected, &hc.text));
                        }
                        if let Some(g) = open.as_mut() {
                            g.dims += 1;
                            if g.dims == 3 && groups.first().is_some_and(|f| f.dims == 2) {
                                return Err(syntax(
                                    path,
                                    line_no,
                                    hc.col,
                                    "only x and y (the first marker has 2 coordinates)",
                                    &hc.text,
                                ));
                            }
                        }
                    }
                }
            }
        }
    }
    close(&mut open, cols.len(), &mut groups)?;
    Ok(groups)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texts<'a>(cells: &'a [Cell<'a>]) -> Vec<&'a str> {
        cells.iter().map(|c| c.text.as_ref()).collect()
    }

    #[test]
    fn csv_cells_keep_quoted_commas_and_character_columns() {
        let p = Path::new("x.csv");
        let cells = split_csv(p, 1, r#"a, "b,""c"" " ,,é,d"#).unwrap();
        assert_eq!(texts(&cells), ["a", "b,\"c\" ", "", "é", "d"]);
        let cols: Vec<usize> = cells.iter().map(|c| c.col).collect();
        assert_eq!(cols, [1, 4, 16, 17, 19]);
        assert!(split_csv(p, 3, r#"a,"b"#).is_err());
        match split_csv(p, 3, r#""b"x,c"#) {
            Err(ReadError::Syntax { line, column, .. }) => assert_eq!((line, column), (3, 4)),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn blank_split_strips_quotes_and_keeps_inner_spaces() {
        let cells = split_blanks(" 'FRAME' 'RIB CAGE'  x\t'open");
        assert_eq!(texts(&cells), ["FRAME", "RIB CAGE", "x", "open"]);
        let cols: Vec<usize> = cells.iter().map(|c| c.col).collect();
        assert_eq!(cols, [2, 10, 22, 24]);
    }

    #[test]
    fn tab_split_keeps_empty_cells() {
        let cells = split_tabs("1\t\t 2 \t");
        assert_eq!(texts(&cells), ["1", "", "2", ""]);
        let cols: Vec<usize> = cells.iter().map(|c| c.col).collect();
        assert_eq!(cols, [1, 3, 5, 8]);
    }

    #[test]
    fn numbers_missing_and_frames() {
        assert!(parse_value("").is_some_and(f64::is_nan));
        assert!(parse_value("NaN").is_some_and(f64::is_nan));
        assert_eq!(parse_value("-1.5e-3"), Some(-1.5e-3));
        assert_eq!(parse_value("inf"), None);
        assert_eq!(parse_value("1,5"), None);
        assert_eq!(frame_number("12.0"), Some(12));
        assert_eq!(frame_number("1.5"), None);
        assert_eq!(frame_number("1e30"), None);
    }

    #[test]
    fn non_utf8_is_located() {
        match decode(Path::new("a"), b"ab\ncd\xffe") {
            Err(ReadError::Syntax { line, column, .. }) => assert_eq!((line, column), (2, 3)),
            other => panic!("{other:?}"),
        }
        assert!(matches!(decode(Path::new("a"), b" \r\n\t\n"), Err(ReadError::Empty { .. })));
    }

    #[test]
    fn rate_is_one_over_the_median_step() {
        let mut w = Vec::new();
        let r = rate_from_times(&[0.0, 0.1, 0.2, 0.3, 0.5], &mut w).unwrap();
        assert!((r - 10.0).abs() < 1e-9);
        assert_eq!(w.len(), 1);
    }
}
