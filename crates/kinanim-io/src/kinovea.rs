//! Kinovea's exports: the CSV of trajectories (File > Export to spreadsheet > CSV) and the
//! `.kva` annotation file (tracks in image pixels with the line calibration).
//!
//! Layouts, read from Kinovea's own exporters (`ExporterCSVTrajectory.cs`, `CSVHelper.cs`,
//! `MetadataSerializer.cs`, 0.9.5 to 2025.x; see `tests/data/anchors/README.md`):
//!
//! * **CSV trajectories** (2023.1 and later): one header line, `"Time"` then
//!   `"<track>/<point>/X"`, `"<track>/<point>/Y"` per series (the point key is `0` for a
//!   trajectory); every non-empty cell quoted, numbers too; a missing value an empty cell.
//!   Separators follow the Windows locale: `;` with decimal commas (fr, de …) or `,` with dots
//!   (en). The time is in seconds from the user's time origin (it can be negative; 2023.1 to
//!   2025.1 round it to whole milliseconds). The file does not state its length unit: it is the
//!   calibration's, given with `--units` (metres assumed, with a warning).
//! * **Angular / linear kinematics CSV** (`"Time (ms)"`, `"Zeit (ms)"` … then one column per
//!   angle or track): one quantity per file, not marker positions; refused with a hint.
//! * **KVA**: `<Track name=…>` with `<TrackPoint>x;y;t</TrackPoint>` (image pixels, y down;
//!   raw timestamps), and `<Calibration><CalibrationLine>` (a line of `Length` units from pixel
//!   `A` to `B`, the grid `Origin` and `Offset`) with `<Unit Abbreviation=…>`. Positions are
//!   calibrated here: with `u` the unit vector from A to B in the image and `n` the image's up
//!   across it, s = Length / |AB|, grid `gx = s·(p − A)·u`, `gy = Length − s·(p − A)·n`, world
//!   `(gx − Origin.x + Offset.x, Origin.y − gy + Offset.y)` — for a horizontal line and the
//!   default origin, `X = s·(px − Ax)`, `Y = s·(Ay − py)`, y up. Time:
//!   `(t − TimeOrigin) / (AverageTimeStampsPerFrame · UserFramerate)`; the rate is
//!   `UserFramerate`. A KVA without a calibration is in pixels: refused unless `--units` says
//!   what a pixel is not (kinanim does not guess a pixel size).

use std::path::Path;

use kinanim_core::{unique_names, LengthUnit, Marker, Trial};

use crate::lines::{self, Cell};
use crate::{ReadError, ReadOptions};

/// Whether the first line is a Kinovea export header: `"Time"` then `…/…/X` cells, or a
/// localized `… (ms)` time followed by quoted names.
pub(crate) fn is_kinovea_csv(first_line: &str) -> bool {
    let t = first_line.trim_start_matches('\u{feff}').trim_start();
    t.starts_with("\"Time\"") && (t.contains("/X\"") || t.contains("/Y\"")) || is_kinematics_header(t)
}

fn is_kinematics_header(t: &str) -> bool {
    let first = t.split([';', ',']).next().unwrap_or("").trim();
    first.starts_with('"') && first.ends_with(" (ms)\"")
}

fn separator(header: &str) -> u8 {
    // `;` where the locale's decimal separator is a comma; the header has no numbers.
    if header.contains("\";\"") {
        b';'
    } else {
        b','
    }
}

/// Reads Kinovea's angular or linear kinematics export (`"Time (ms)"` or its translation, then
/// one column per angle or track) as a table: the time column becomes `time_s` in seconds, the
/// others keep their names; an empty cell is NaN.
pub fn read_kinematics_table(path: &Path, bytes: &[u8]) -> Result<crate::text::Table, ReadError> {
    let text = lines::decode(path, bytes)?;
    let text = text.trim_start_matches('\u{feff}');
    let mut it = lines::numbered_lines(text).filter(|(_, l)| !lines::is_blank(l));
    let Some((header_no, header)) = it.next() else {
        return Err(ReadError::Empty { path: path.to_path_buf() });
    };
    if !is_kinematics_header(header.trim_start()) {
        return Err(lines::syntax(
            path,
            header_no,
            1,
            "a Kinovea kinematics header \"Time (ms)\", …",
            lines::shorten(header),
        ));
    }
    let sep = separator(header);
    let cells = lines::split_separated(path, header_no, header, sep)?;
    let mut columns: Vec<String> = cells.iter().map(|c| c.text.to_string()).collect();
    columns[0] = "time_s".into();
    let mut rows = Vec::new();
    let mut row_lines = Vec::new();
    for (n, l) in it {
        let cells = lines::split_separated(path, n, l, sep)?;
        if cells.len() != columns.len() {
            return Err(lines::syntax(
                path,
                n,
                lines::end_col(l),
                format!("{} cells, as in the header", columns.len()),
                format!("{} cells", cells.len()),
            ));
        }
        let mut row = Vec::with_capacity(cells.len());
        for (k, c) in cells.iter().enumerate() {
            let v = if c.is_empty() {
                f64::NAN
            } else {
                let t = if sep == b';' { c.text.replace(',', ".") } else { c.text.to_string() };
                lines::parse_finite(t.trim()).ok_or_else(|| lines::syntax(path, n, c.col, "a number", &c.text))?
            };
            // Milliseconds to seconds.
            row.push(if k == 0 { v / 1000.0 } else { v });
        }
        rows.push(row);
        row_lines.push(n);
    }
    Ok(crate::text::Table { columns, rows, preamble: Vec::new(), header_line: header_no, row_lines })
}

/// Parses Kinovea's CSV trajectory export.
pub fn parse_csv(path: &Path, bytes: &[u8], options: &ReadOptions) -> Result<Trial, ReadError> {
    let text = lines::decode(path, bytes)?;
    let text = text.trim_start_matches('\u{feff}');
    let mut it = lines::numbered_lines(text).filter(|(_, l)| !lines::is_blank(l));
    let Some((header_no, header)) = it.next() else {
        return Err(ReadError::Empty { path: path.to_path_buf() });
    };
    if is_kinematics_header(header.trim_start()) {
        return Err(lines::syntax(
            path,
            header_no,
            1,
            "marker trajectories (Kinovea: File > Export to spreadsheet > CSV trajectories); this is an angular \
             or linear kinematics export, one quantity per column: `kinanim filter FILE --column NAME` reads it",
            lines::shorten(header),
        ));
    }
    let sep = separator(header);
    let decimal_comma = sep == b';';
    let cells = lines::split_separated(path, header_no, header, sep)?;
    // Columns: Time, then X/Y pairs named `<track>/<point>/X`.
    let mut labels: Vec<String> = Vec::new();
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    let mut k = 1;
    while k < cells.len() {
        let x = &cells[k];
        let (name, axis) = split_name(&x.text);
        if axis != Some('X') {
            return Err(lines::syntax(path, header_no, x.col, "a \"<track>/<point>/X\" column", &x.text));
        }
        let Some(y) = cells.get(k + 1) else {
            return Err(lines::syntax(path, header_no, lines::end_col(header), "the Y column after it", "end of line"));
        };
        let (yname, yaxis) = split_name(&y.text);
        if yaxis != Some('Y') || yname != name {
            return Err(lines::syntax(path, header_no, y.col, format!("\"{name}/Y\""), &y.text));
        }
        labels.push(name);
        pairs.push((k, k + 1));
        k += 2;
    }
    if labels.is_empty() {
        return Err(lines::syntax(path, header_no, 1, "track columns after \"Time\"", lines::shorten(header)));
    }
    let number = |c: &Cell, line: usize| -> Result<f64, ReadError> {
        if c.is_empty() {
            return Ok(f64::NAN);
        }
        let s = if decimal_comma { c.text.replace(',', ".") } else { c.text.to_string() };
        lines::parse_finite(s.trim()).ok_or_else(|| lines::syntax(path, line, c.col, "a number", &c.text))
    };
    let mut times = Vec::new();
    let mut rows_at = Vec::new();
    let mut columns: Vec<Vec<[f64; 3]>> = vec![Vec::new(); labels.len()];
    for (n, l) in it {
        let cells = lines::split_separated(path, n, l, sep)?;
        if cells.len() != 1 + 2 * labels.len() {
            return Err(lines::syntax(
                path,
                n,
                cells.get(1 + 2 * labels.len()).map_or(lines::end_col(l), |c| c.col),
                format!("{} cells, as in the header", 1 + 2 * labels.len()),
                format!("{} cells", cells.len()),
            ));
        }
        let t = number(&cells[0], n)?;
        if t.is_nan() {
            return Err(lines::syntax(path, n, cells[0].col, "a time", "an empty cell"));
        }
        times.push(t);
        rows_at.push(n);
        for (m, (xi, yi)) in pairs.iter().enumerate() {
            let (x, y) = (number(&cells[*xi], n)?, number(&cells[*yi], n)?);
            columns[m].push([x, y, 0.0]);
        }
    }
    if times.is_empty() {
        return Err(ReadError::NoData { path: path.to_path_buf(), line: header_no });
    }
    lines::check_increasing(path, &times, &rows_at)?;
    let mut warnings = Vec::new();
    let units = match options.units {
        Some(u) => u,
        None => {
            warnings.push(
                "Kinovea's CSV does not state its length unit (it is the calibration's, often cm): assumed metres; \
                 give --units"
                    .to_string(),
            );
            LengthUnit::Metre
        }
    };
    let per_metre = lines::units_per_metre(units);
    let rate = match lines::option_rate(options.rate_hz, &mut warnings) {
        Some(r) => r,
        None => lines::rate_from_times(&times, &mut warnings).ok_or(ReadError::NoRate { path: path.to_path_buf() })?,
    };
    let (names, rename) = unique_names(&labels);
    warnings.extend(rename);
    let markers = names
        .into_iter()
        .zip(labels)
        .zip(columns)
        .map(|((name, label), pts)| {
            let pts = pts.into_iter().map(|p| [p[0] / per_metre, p[1] / per_metre, 0.0]).collect();
            Marker::from_raw(name, label, pts)
        })
        .collect();
    let frames = (1..=times.len() as i64).collect();
    let mut trial = Trial::new(2, rate, frames, times[0], markers, units)
        .map_err(|e| lines::syntax(path, header_no, 1, "a consistent trial", e.to_string()))?;
    trial.warnings = warnings;
    Ok(trial)
}

/// `"Hip/0/X"` → (`Hip`, X); a point key other than `0` is kept in the name (`Angle/o`).
fn split_name(s: &str) -> (String, Option<char>) {
    let Some((rest, axis)) = s.rsplit_once('/') else { return (s.to_string(), None) };
    let axis = match axis.trim() {
        "X" | "x" => Some('X'),
        "Y" | "y" => Some('Y'),
        _ => None,
    };
    let name = match rest.rsplit_once('/') {
        Some((track, "0")) => track.to_string(),
        Some((track, key)) => format!("{track}/{key}"),
        None => rest.to_string(),
    };
    (name, axis)
}

/// The first child element of `n` named `name`.
fn child<'a, 'input>(n: roxmltree::Node<'a, 'input>, name: &str) -> Option<roxmltree::Node<'a, 'input>> {
    n.children().find(|c| c.has_tag_name(name))
}

/// Parses a Kinovea `.kva` file's tracks, calibrated by its line calibration.
pub fn parse_kva(path: &Path, bytes: &[u8], options: &ReadOptions) -> Result<Trial, ReadError> {
    let text = lines::decode(path, bytes)?;
    let text = text.trim_start_matches('\u{feff}');
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let p = e.pos();
        lines::syntax(path, p.row as usize, p.col as usize, "well-formed KVA XML", e.to_string())
    })?;
    let root = doc.root_element();
    let at = |node: roxmltree::Node| doc.text_pos_at(node.range().start);
    let err = |node: roxmltree::Node, expected: &str, found: &str| {
        let p = at(node);
        lines::syntax(path, p.row as usize, p.col as usize, expected, found)
    };
    if root.tag_name().name() != "KinoveaVideoAnalysis" {
        return Err(err(root, "a <KinoveaVideoAnalysis> document", root.tag_name().name()));
    }
    let number = |n: roxmltree::Node, what: &str| -> Result<f64, ReadError> {
        let t = n.text().unwrap_or("").trim();
        lines::parse_finite(&t.replace(',', ".")).ok_or_else(|| err(n, what, t))
    };
    let pair = |n: roxmltree::Node, what: &str| -> Result<[f64; 2], ReadError> {
        let t = n.text().unwrap_or("").trim();
        let v: Vec<Option<f64>> = t.split(';').map(|s| lines::parse_finite(s.trim())).collect();
        match v.as_slice() {
            [Some(a), Some(b)] => Ok([*a, *b]),
            _ => Err(err(n, what, t)),
        }
    };
    let field = |name: &str| -> Result<Option<f64>, ReadError> {
        match child(root, name) {
            Some(n) => number(n, &format!("a number in <{name}>")).map(Some),
            None => Ok(None),
        }
    };
    let ts_per_frame = field("AverageTimeStampsPerFrame")?.filter(|v| *v > 0.0);
    let user_fps = field("UserFramerate")?.filter(|v| *v > 0.0);
    let time_origin = field("TimeOrigin")?.unwrap_or(0.0);
    let (Some(ts_per_frame), Some(fps)) = (ts_per_frame, user_fps) else {
        return Err(err(root, "<AverageTimeStampsPerFrame> and <UserFramerate> (positive numbers)", "none"));
    };
    // The calibration: a line.
    let calibration = child(root, "Calibration");
    let line = calibration.and_then(|c| child(c, "CalibrationLine"));
    let mut warnings = Vec::new();
    type ToWorld = Box<dyn Fn([f64; 2]) -> [f64; 2]>;
    let (to_world, unit): (ToWorld, LengthUnit) = match line {
        Some(l) => {
            let length = child(l, "Length").ok_or_else(|| err(l, "a <Length>", "none"))?;
            let length = number(length, "the line's length")?;
            let seg = child(l, "Segment").ok_or_else(|| err(l, "a <Segment>", "none"))?;
            let a = pair(child(seg, "A").ok_or_else(|| err(seg, "<A>", "none"))?, "a point x;y")?;
            let b = pair(child(seg, "B").ok_or_else(|| err(seg, "<B>", "none"))?, "a point x;y")?;
            let origin = match child(l, "Origin") {
                Some(o) => pair(o, "an origin x;y")?,
                None => [0.0, length],
            };
            let offset = match child(l, "Offset") {
                Some(o) => pair(o, "an offset x;y")?,
                None => [0.0, 0.0],
            };
            let d = [b[0] - a[0], b[1] - a[1]];
            let len_px = (d[0] * d[0] + d[1] * d[1]).sqrt();
            if !(len_px > 0.0 && length > 0.0) {
                return Err(err(l, "a calibration line of positive length", "a point or a zero length"));
            }
            let s = length / len_px;
            let u = [d[0] / len_px, d[1] / len_px];
            // The image's up across the line (image y points down).
            let n = [u[1], -u[0]];
            let abbreviation = calibration
                .and_then(|c| child(c, "Unit"))
                .and_then(|u| u.attribute("Abbreviation").map(str::to_string).or(u.text().map(str::to_string)));
            let unit = match (options.units, abbreviation.as_deref().and_then(LengthUnit::parse)) {
                (Some(u), _) => u,
                (None, Some(u)) => u,
                (None, None) => {
                    warnings.push(format!(
                        "the calibration's unit {:?} is not mm, cm or m: assumed metres (give --units)",
                        abbreviation.unwrap_or_default()
                    ));
                    LengthUnit::Metre
                }
            };
            let f = move |p: [f64; 2]| {
                let r = [p[0] - a[0], p[1] - a[1]];
                let gx = s * (r[0] * u[0] + r[1] * u[1]);
                let gy = length - s * (r[0] * n[0] + r[1] * n[1]);
                [gx - origin[0] + offset[0], origin[1] - gy + offset[1]]
            };
            (Box::new(f), unit)
        }
        None => {
            return Err(err(
                root,
                "a <Calibration><CalibrationLine> (the tracks are in image pixels; calibrate in Kinovea first)",
                "no calibration",
            ))
        }
    };
    let per_metre = lines::units_per_metre(unit);
    // Tracks.
    let mut labels = Vec::new();
    let mut tracks: Vec<Vec<(i64, [f64; 2])>> = Vec::new();
    for track in root.descendants().filter(|n| n.has_tag_name("Track")) {
        let name = track.attribute("name").unwrap_or("").to_string();
        let mut pts = Vec::new();
        for tp in track.descendants().filter(|n| n.has_tag_name("TrackPoint")) {
            let t = tp.text().unwrap_or("").trim();
            let v: Vec<Option<f64>> = t.split(';').map(|s| lines::parse_finite(s.trim())).collect();
            // x;y;t, and since 2025.1 x;y;t;r.
            let (x, y, ts) = match v.as_slice() {
                [Some(x), Some(y), Some(ts)] | [Some(x), Some(y), Some(ts), _] => (*x, *y, *ts),
                _ => return Err(err(tp, "a track point x;y;t", t)),
            };
            let frame = ((ts - time_origin) / ts_per_frame).round() as i64;
            pts.push((frame, [x, y]));
        }
        labels.push(name);
        tracks.push(pts);
    }
    let (Some(first), Some(last)) =
        (tracks.iter().flatten().map(|p| p.0).min(), tracks.iter().flatten().map(|p| p.0).max())
    else {
        return Err(err(root, "a <Track> with track points", "none"));
    };
    let n = (last - first + 1) as usize;
    if n > 10_000_000 {
        return Err(err(root, "track points within ten million frames of each other", "a wider span"));
    }
    let markers_pts: Vec<Vec<[f64; 3]>> = tracks
        .iter()
        .map(|pts| {
            let mut col = vec![[f64::NAN; 3]; n];
            for (frame, p) in pts {
                let w = to_world(*p);
                col[(frame - first) as usize] = [w[0] / per_metre, w[1] / per_metre, 0.0];
            }
            col
        })
        .collect();
    let (names, rename) = unique_names(&labels);
    warnings.extend(rename);
    let markers = names
        .into_iter()
        .zip(labels)
        .zip(markers_pts)
        .map(|((name, label), p)| Marker::from_raw(name, label, p))
        .collect();
    let rate = lines::option_rate(options.rate_hz, &mut warnings).unwrap_or(fps);
    let start = first as f64 / fps;
    let mut trial = Trial::new(2, rate, (first + 1..=last + 1).collect(), start, markers, unit)
        .map_err(|e| err(root, "a consistent trial", &e.to_string()))?;
    trial.warnings = warnings;
    Ok(trial)
}
