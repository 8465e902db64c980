//! One self-contained HTML report of a session: a canvas viewer that overlays any set of
//! throws aligned at their release frames, the joint-angle plots with a cursor that follows the
//! viewer, the misses per trial, and the release and block tables.
//!
//! The file needs nothing but a browser: no network, no framework. All data sit in one JSON
//! object in `<script type="application/json" id="kinanim-data">`, serialized by serde from the
//! structs `ReportData` … below and described by `report.schema.json` beside this file (JSON
//! Schema 2020-12; pytest validates generated reports against it with jsonschema); the script
//! and the style sheet (`report.js`, `report.css` beside this file) are inlined. The
//! tables are written here as HTML, so they read without JavaScript too.
//!
//! The embedded JSON (`"format": "kinanim-report/2"`), lab metres (x toward the target, y up,
//! z toward the side view's viewer; the scene is `crate::scene`'s: the page only projects it),
//! degrees, seconds, `null` for missing values:
//!
//! ```text
//! { "format", "title", "plane" (the picture's axes in the lab, in words),
//!   "scene": { "colours", the plots' axes ("time_s", "angles", "miss_m"), "colour_by",
//!              "stage": { "ground", "wall" (boxes), "target", "ball_radius_m",
//!                         "views": { "scene" | "thrower": { "extent", "floor_ticks" } } } },
//!   "target": null | { "x_m", "y_m", "plane": "vertical" | "horizontal" },
//!   "trials": [ { "name", "block", "colour", "rate_hz", "n_frames",
//!       "release": null | { "index" (0-based), "frame" (as the file numbers it), "speed_m_per_s", "angle_deg", "height_m", "x_m",
//!                           "miss_m", "flight_time_s" },
//!       "joints": [names],   "figure_m": [per frame [x0, y0, z0, x1, …]], "skin_frames": [bool],
//!       "markers": [names],  "markers_m": [per frame [x0, y0, z0, …]],
//!       "ball_m": [per frame [x, y, z]] | null,
//!       "angles": [names],   "theta_deg", "alpha_deg", "flexion_deg": [per angle [per frame]],
//!       "segments": [names], "segment_lengths_m": [per segment [per frame]],
//!       "video": null | { "source", "width_px", "height_px", "min_m": [x, y], "max_m": [x, y],
//!                         "frames": [per frame "data:image/jpeg;base64,…" | null] } } ] }
//! ```
//!
//! Positions are rounded to 0.1 mm, angles to 0.01°, speeds to 1 mm/s, times to 0.1 ms.

use std::fmt::Write as _;

use kinanim_ball::TargetPlane;

use crate::view::{SessionView, TrialView};

const JS: &str = include_str!("report.js");
const CSS: &str = include_str!("report.css");

/// What the report says besides the session.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportOptions {
    /// The page's title and heading.
    pub title: String,
    /// `(heading, HTML fragment)` sections appended after the tables, in order. The heading is
    /// text (escaped); the fragment is HTML put in as it is.
    pub extra_sections: Vec<(String, String)>,
    /// What picks a trial's colour: the same rule as the GIF's `ColorBy` gives the same colour.
    pub color_by: crate::view::ColorBy,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            title: "kinanim report".to_string(),
            extra_sections: Vec::new(),
            color_by: crate::view::ColorBy::Trial,
        }
    }
}

/// The whole report as one HTML document.
pub fn report_html(session: &SessionView, options: &ReportOptions) -> String {
    let json = session_json(session, &options.title, options.color_by);
    let mut h = String::with_capacity(json.len() + JS.len() + CSS.len() + 64 * 1024);
    let title = html_escape(&options.title);
    let n = session.trials.len();
    let blocks = session.n_blocks();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <meta name=\"generator\" content=\"kinanim {version}\">\n<title>{title}</title>\n\
         <style>\n{CSS}</style>\n</head>\n<body>\n<header>\n<h1>{title}</h1>\n<p class=\"summary\">{summary}</p>\n</header>\n<main>\n",
        version = env!("CARGO_PKG_VERSION"),
        summary = html_escape(&summary_line(session, n, blocks)),
    );

    let throws = is_throwing(session);
    let noun = if throws { "throws" } else { "trials" };
    // The viewer and the picker.
    h.push_str(&format!(
        "<section id=\"viewer-section\" aria-label=\"viewer\">\n<div class=\"viewer\">\n\
         <canvas id=\"viewer\" width=\"960\" height=\"420\" aria-label=\"stick figures of the selected {noun}{aligned}\"></canvas>\n\
         <div class=\"controls\">\n\
         <button id=\"play\" type=\"button\" title=\"play / pause (space)\">\u{25b6} play</button>\n\
         <input id=\"frame\" type=\"range\" min=\"0\" max=\"0\" value=\"0\" step=\"1\" aria-label=\"frame\">\n\
         <label class=\"speed\">speed <select id=\"speed\">\
         <option value=\"0.25\">0.25\u{d7}</option><option value=\"0.5\">0.5\u{d7}</option>\
         <option value=\"1\" selected>1\u{d7}</option><option value=\"2\">2\u{d7}</option></select></label>\n\
         <label class=\"speed\">view <select id=\"zoom\">\
         <option value=\"scene\" selected>{whole}</option><option value=\"thrower\">{subject}</option></select></label>\n\
         <label class=\"speed\">seen from <select id=\"view-angle\">\
         <option value=\"side\" selected>the side</option><option value=\"behind\">behind, above</option>\
         <option value=\"above\">above</option><option value=\"dragged\" disabled>as dragged</option></select></label>\n\
         {video_toggle}\
         <span id=\"frame-label\" class=\"frame-label\">frame \u{2013}</span>\n\
         </div>\n<p class=\"hint\">\u{2190} \u{2192} step one frame \u{b7} space plays or pauses \u{b7} \
         {hint}; a faded figure is holding its first or last frame</p>\n\
         <div id=\"readout\" class=\"readout\"></div>\n</div>\n",
        aligned = if throws { ", aligned at release" } else { "" },
        video_toggle = if session.trials.iter().any(|t| t.video.is_some()) {
            "<label class=\"speed\"><input id=\"show-video\" type=\"checkbox\" checked> video</label>\n"
        } else {
            ""
        },
        whole = if throws { "whole throw" } else { "whole scene" },
        subject = if throws { "thrower" } else { "subject" },
        hint = if throws { "throws are aligned at their release frame (t = 0)" } else { "trials start together (t = 0 at each trial's first frame)" },
    ));
    picker_html(&mut h, session, throws, options.color_by);
    h.push_str("</section>\n");

    // The plots: filled in by the script.
    let _ = write!(
        h,
        "<section id=\"plots-section\">\n<h2>Joint angles</h2>\n\
         <p class=\"note\"><label>show <select id=\"angle-kind\">\
         <option value=\"flexion\" selected>flexion (clinical: 0\u{b0} at the neutral posture)</option>\
         <option value=\"theta\">\u{3b8} (the paper's rotation since the first frame)</option>\
         <option value=\"alpha\">\u{3b1} (the paper's signed joint angle)</option></select></label> \
         against time{}, one line per selected {}; the vertical line follows the viewer's frame. \
         Click a plot to move there.</p>\n\
         <div id=\"angle-plots\" class=\"plots\"></div>\n",
        if throws { " relative to release" } else { "" },
        &noun[..noun.len() - 1]
    );
    let has_outcome = session.target.is_some()
        && session.trials.iter().any(|t| t.release.as_ref().is_some_and(|r| r.miss_m.is_finite()));
    if let (true, Some(target)) = (has_outcome, &session.target) {
        h.push_str("<h2>Miss per trial</h2>\n<p class=\"note\">");
        h.push_str(match target.plane {
            TargetPlane::Vertical => "Signed miss at the wall (arrival height \u{2212} target height)",
            TargetPlane::Horizontal => "Signed miss on the floor (landing x \u{2212} target x)",
        });
        h.push_str(
            "; coloured points are the selected throws. Click a point to add or remove it.</p>\n\
             <div id=\"miss-plot\" class=\"plot wide\"></div>\n",
        );
    }
    h.push_str("</section>\n");

    // The tables, for trials with a release.
    if session.trials.iter().any(|t| t.release.is_some()) {
        h.push_str("<section id=\"tables-section\">\n<h2>Release and miss per trial</h2>\n");
        release_table_html(&mut h, session, options.color_by);
        h.push_str("<h2>Blocks</h2>\n<p class=\"note\">SD: the sample standard deviation (n \u{2212} 1).</p>\n");
        block_table_html(&mut h, session);
        h.push_str("</section>\n");
    }

    for (heading, fragment) in &options.extra_sections {
        let _ = write!(h, "<section class=\"extra\">\n<h2>{}</h2>\n{fragment}\n</section>\n", html_escape(heading));
    }

    h.push_str("</main>\n<footer>written by kinanim ");
    h.push_str(env!("CARGO_PKG_VERSION"));
    h.push_str(" \u{b7} a self-contained file: it needs no network</footer>\n");
    h.push_str("<script type=\"application/json\" id=\"kinanim-data\">");
    h.push_str(&json);
    h.push_str("</script>\n<script>\n");
    h.push_str(JS);
    h.push_str("</script>\n</body>\n</html>\n");
    h
}

/// Whether the session is one of throws: a target, or a trial with a release.
fn is_throwing(session: &SessionView) -> bool {
    session.target.is_some() || session.trials.iter().any(|t| t.release.is_some())
}

fn summary_line(session: &SessionView, n: usize, blocks: usize) -> String {
    let target = match &session.target {
        Some(t) => match t.plane {
            TargetPlane::Vertical => {
                format!(", thrown at a wall target at x = {:.2} m, centre {:.2} m high", t.x_m, t.y_m)
            }
            TargetPlane::Horizontal => {
                format!(", thrown at a floor target at x = {:.2} m, {:.2} m high", t.x_m, t.y_m)
            }
        },
        None => String::new(),
    };
    let trials = if n == 1 { "1 trial".to_string() } else { format!("{n} trials") };
    // Blocks are named where there are several.
    let in_blocks = if blocks > 1 { format!(" in {blocks} blocks") } else { String::new() };
    format!("{trials}{in_blocks}{target}. The picture: {}.", session.plane)
}

/// Trial `i`'s colour, `#rrggbb`: the one it has in every picture under the same rule
/// ([`crate::view::trial_colour`]).
fn colour(session: &SessionView, by: crate::view::ColorBy, i: usize) -> String {
    let [r, g, b] = crate::view::trial_colour(session, by, i);
    format!("#{r:02x}{g:02x}{b:02x}")
}

fn picker_html(h: &mut String, session: &SessionView, throws: bool, by: crate::view::ColorBy) {
    h.push_str(if throws {
        "<aside id=\"picker\" class=\"picker\" aria-label=\"trial picker\">\n<h2>Throws</h2>\n"
    } else {
        "<aside id=\"picker\" class=\"picker\" aria-label=\"trial picker\">\n<h2>Trials</h2>\n"
    });
    h.push_str(
        "\
         <div class=\"pick-buttons\">\
         <button type=\"button\" id=\"pick-first-block\" data-pick=\"first-block\">first block</button>\
         <button type=\"button\" id=\"pick-last-block\" data-pick=\"last-block\">last block</button>\
         <button type=\"button\" id=\"pick-all\" data-pick=\"all\">all</button>\
         <button type=\"button\" id=\"pick-none\" data-pick=\"none\">none</button></div>\n\
         <p id=\"pick-count\" class=\"note\"></p>\n<div class=\"pick-list\">\n",
    );
    let mut current: Option<usize> = None;
    for (i, t) in session.trials.iter().enumerate() {
        if current != Some(t.block) {
            if current.is_some() {
                h.push_str("</div>\n");
            }
            current = Some(t.block);
            let _ = write!(
                h,
                "<button type=\"button\" class=\"block-head\" data-block=\"{b}\" title=\"show only block {b}\">block {b}</button>\n<div class=\"block-trials\">\n",
                b = t.block
            );
        }
        let name = html_escape(&t.character.name);
        let _ = writeln!(
            h,
            "<label style=\"--c: {c}\" title=\"{name}\"><input type=\"checkbox\" data-trial=\"{name}\" data-index=\"{i}\">\
             <span class=\"swatch\"></span>{short}</label>",
            c = colour(session, by, i),
            short = html_escape(&short_name(&t.character.name)),
        );
    }
    if current.is_some() {
        h.push_str("</div>\n");
    }
    h.push_str("</div>\n</aside>\n");
}

/// `trial_001` → `001`: the picker has little room.
fn short_name(name: &str) -> String {
    match name.rsplit_once('_') {
        Some((_, tail)) if !tail.is_empty() && tail.chars().all(|c| c.is_ascii_digit()) => tail.to_string(),
        _ => name.to_string(),
    }
}

fn fixed(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}").replace('-', "\u{2212}")
    } else {
        "\u{2013}".to_string()
    }
}

fn signed(v: f64, decimals: usize) -> String {
    if v.is_finite() && v > 0.0 {
        format!("+{v:.decimals$}")
    } else {
        fixed(v, decimals)
    }
}

fn release_table_html(h: &mut String, session: &SessionView, by: crate::view::ColorBy) {
    h.push_str(
        "<div class=\"table-wrap\">\n<table id=\"release-table\" class=\"data\">\n<thead><tr>\
         <th>trial</th><th>block</th><th title=\"release frame, numbered as in the file\">R</th>\
         <th>speed<br><small>m/s</small></th><th>angle<br><small>\u{b0}</small></th>\
         <th>height<br><small>m</small></th><th>x<br><small>m</small></th>\
         <th>miss<br><small>m</small></th><th>|miss|<br><small>m</small></th>\
         <th>flight<br><small>s</small></th></tr></thead>\n<tbody>\n",
    );
    for (i, t) in session.trials.iter().enumerate() {
        let _ = write!(
            h,
            "<tr data-index=\"{i}\" data-trial=\"{name}\" style=\"--c: {c}\"><td class=\"name\"><span class=\"swatch\"></span>{name}</td><td>{b}</td>",
            name = html_escape(&t.character.name),
            c = colour(session, by, i),
            b = t.block
        );
        match &t.release {
            Some(r) => {
                let _ = writeln!(
                    h,
                    "<td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                    r.frame,
                    fixed(r.speed_m_per_s, 2),
                    fixed(r.angle_deg, 1),
                    fixed(r.height_m, 3),
                    fixed(r.x_m, 3),
                    signed(r.miss_m, 3),
                    fixed(r.miss_m.abs(), 3),
                    fixed(r.flight_time_s, 3),
                );
            }
            None => h.push_str("<td colspan=\"8\" class=\"missing\">no release found</td></tr>\n"),
        }
    }
    h.push_str("</tbody>\n</table>\n</div>\n");
}

/// Mean and sample standard deviation of the finite values, and how many there were.
fn mean_sd(values: impl Iterator<Item = f64>) -> (f64, f64, usize) {
    let v: Vec<f64> = values.filter(|v| v.is_finite()).collect();
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, 0);
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 { (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt() } else { f64::NAN };
    (mean, sd, n)
}

fn pm(ms: (f64, f64, usize), decimals: usize, sign: bool) -> String {
    let (m, sd, n) = ms;
    if n == 0 {
        return "\u{2013}".to_string();
    }
    let m = if sign { signed(m, decimals) } else { fixed(m, decimals) };
    if sd.is_finite() {
        format!("{m} \u{b1} {}", fixed(sd, decimals))
    } else {
        m
    }
}

fn block_table_html(h: &mut String, session: &SessionView) {
    h.push_str(
        "<table id=\"block-table\" class=\"data\">\n<thead><tr><th>block</th><th>trials</th>\
         <th>with a miss</th><th>miss<br><small>m, mean \u{b1} SD</small></th>\
         <th>|miss|<br><small>m, mean \u{b1} SD</small></th>\
         <th>speed<br><small>m/s, mean \u{b1} SD</small></th>\
         <th>angle<br><small>\u{b0}, mean \u{b1} SD</small></th></tr></thead>\n<tbody>\n",
    );
    let mut blocks: Vec<usize> = session.trials.iter().map(|t| t.block).collect();
    blocks.sort_unstable();
    blocks.dedup();
    for b in blocks {
        let ts: Vec<&TrialView> = session.trials.iter().filter(|t| t.block == b).collect();
        let rel = || ts.iter().filter_map(|t| t.release.as_ref());
        let miss = mean_sd(rel().map(|r| r.miss_m));
        let _ = writeln!(
            h,
            "<tr data-block=\"{b}\"><td>{b}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            ts.len(),
            miss.2,
            pm(miss, 3, true),
            pm(mean_sd(rel().map(|r| r.miss_m.abs())), 3, false),
            pm(mean_sd(rel().map(|r| r.speed_m_per_s)), 2, false),
            pm(mean_sd(rel().map(|r| r.angle_deg)), 1, false),
        );
    }
    h.push_str("</tbody>\n</table>\n");
}

/// Text for HTML content and attribute values.
fn html_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

// ---- JSON -------------------------------------------------------------------------------

/// A number written with at most `D` decimals, trailing zeros dropped (`2`, `1.5`); `null`
/// when not finite. The text is the same as `format!("{v:.D$}")` trimmed, and parses back to
/// the nearest double of it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Fixed<const D: usize>(f64);

impl<const D: usize> Fixed<D> {
    fn text(self) -> Option<String> {
        let v = self.0;
        if !v.is_finite() {
            return None;
        }
        let mut t = format!("{v:.D$}");
        if t.contains('.') {
            let keep = t.trim_end_matches('0').trim_end_matches('.').len();
            t.truncate(keep);
        }
        if t == "-0" {
            t = "0".into();
        }
        Some(t)
    }
}

impl<const D: usize> Fixed<D> {
    /// The nearest double of the rounded decimal, without text, where the rounding is not in
    /// doubt: v·10^D is computed to a relative 2⁻⁵³, so a fraction clear of ½ by more than that
    /// rounds as the exact decimal expansion does, and r/10^D (both exact) is then the double
    /// nearest the decimal r·10^−D. `None`: in doubt, or too large; the text decides.
    fn quick(self) -> Option<f64> {
        const SCALE: [f64; 7] = [1.0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6];
        let scale = *SCALE.get(D)?;
        let t = self.0 * scale;
        if !(t.abs() < 1e12) {
            return None;
        }
        let r = t.round();
        let margin = 1e-9 + t.abs() * 1e-15;
        ((t - r).abs() < 0.5 - margin).then_some(r / scale)
    }
}

impl<const D: usize> serde::Serialize for Fixed<D> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if let Some(q) = self.quick() {
            // As the text gives it: a whole number as an integer (−0 as 0).
            return if q == q.trunc() { s.serialize_i64(q as i64) } else { s.serialize_f64(q) };
        }
        match self.text() {
            None => s.serialize_none(),
            Some(t) if !t.contains('.') => match t.parse::<i64>() {
                Ok(i) => s.serialize_i64(i),
                Err(_) => s.serialize_f64(self.0),
            },
            // A decimal of at most 15 significant digits round-trips through its double.
            Some(t) => s.serialize_f64(t.parse().unwrap_or(self.0)),
        }
    }
}

fn rounded<const D: usize>(values: impl Iterator<Item = f64>) -> Vec<Fixed<D>> {
    values.map(Fixed).collect()
}

/// 0.1 mm in metres.
const POS: usize = 4;
/// 0.01°.
const DEG: usize = 2;

/// The embedded data (`"format": "kinanim-report/2"`): what `report.js` reads, nothing more.
/// The schema is `report.schema.json` beside this file (checked in the tests).
#[derive(serde::Serialize)]
struct ReportData<'a> {
    format: &'static str,
    title: &'a str,
    plane: &'a str,
    target: Option<TargetData>,
    /// What the pictures share with the renderer: its colours, the plots' axes and ticks.
    scene: SceneData,
    trials: Vec<TrialData<'a>>,
}

/// The scene's colours (the renderer's, `raster::colours`) and the plots' axes, computed here
/// with the SVG plots' tick rule (`plot::ticks`), so the page draws what the program draws.
#[derive(serde::Serialize)]
struct SceneData {
    colours: std::collections::BTreeMap<&'static str, String>,
    /// The time axis of the angle plots, seconds from release.
    time_s: AxisData,
    /// Per angle name: the axes of its flexion, θ and α plots.
    angles: std::collections::BTreeMap<String, AngleAxes>,
    /// The miss per trial plot (null without misses).
    miss_m: Option<AxisData>,
    /// `trial` or `block`: the colour rule (by block the balls take their trial's colour too, as
    /// in the renderer).
    colour_by: &'static str,
    /// The ground, the wall, the target and the views' extents (`scene::stage`), lab metres.
    stage: StageData,
}

/// A box, lab metres.
#[derive(serde::Serialize)]
struct BoxData {
    min_m: [Fixed<POS>; 3],
    max_m: [Fixed<POS>; 3],
}

fn box_data(c: &crate::scene::Cuboid) -> BoxData {
    BoxData { min_m: c.min_m.map(Fixed), max_m: c.max_m.map(Fixed) }
}

#[derive(serde::Serialize)]
struct StageData {
    ground: BoxData,
    wall: Option<BoxData>,
    target: Option<TargetMarkData>,
    ball_radius_m: Fixed<POS>,
    /// `scene` and `thrower`: the box each view fits, and the floor's ticks in it.
    views: std::collections::BTreeMap<&'static str, ViewData>,
}

#[derive(serde::Serialize)]
struct TargetMarkData {
    centre_m: [Fixed<POS>; 3],
    /// The bar: `centre ± half_m · along`, `bar_m` wide.
    along: [Fixed<6>; 3],
    half_m: Fixed<POS>,
    bar_m: Fixed<POS>,
    vertical: bool,
}

#[derive(serde::Serialize)]
struct ViewData {
    extent: BoxData,
    floor_ticks: Vec<TickData>,
}

#[derive(serde::Serialize)]
struct TickData {
    x_m: Fixed<POS>,
    label: String,
}

fn stage_data(session: &SessionView) -> StageData {
    use crate::scene as sc;
    let stage = sc::stage(session);
    StageData {
        ground: box_data(&stage.ground),
        wall: stage.wall.as_ref().map(box_data),
        target: stage.target.map(|t| TargetMarkData {
            centre_m: t.centre_m.map(Fixed),
            along: t.along.map(Fixed),
            half_m: Fixed(sc::TARGET_HALF_M),
            bar_m: Fixed(sc::TARGET_BAR_M),
            vertical: t.vertical,
        }),
        ball_radius_m: Fixed(sc::BALL_RADIUS_M),
        views: stage
            .views
            .iter()
            .map(|v| {
                let floor_ticks =
                    v.floor_ticks.iter().map(|(x, label)| TickData { x_m: Fixed(*x), label: label.clone() }).collect();
                (v.name, ViewData { extent: box_data(&v.extent), floor_ticks })
            })
            .collect(),
    }
}

#[derive(serde::Serialize)]
struct AngleAxes {
    flexion_deg: AxisData,
    theta_deg: AxisData,
    alpha_deg: AxisData,
}

/// An axis: its range and its ticks with their labels.
#[derive(serde::Serialize)]
struct AxisData {
    lo: Fixed<6>,
    hi: Fixed<6>,
    ticks: Vec<Fixed<6>>,
    labels: Vec<String>,
}

fn axis(lo: f64, hi: f64, count: usize) -> AxisData {
    let (ticks, decimals) = crate::plot::ticks(lo, hi, count);
    let labels = ticks.iter().map(|v| crate::plot::fmt_tick(*v, decimals)).collect();
    AxisData { lo: Fixed(lo), hi: Fixed(hi), ticks: ticks.into_iter().map(Fixed).collect(), labels }
}

fn hex([r, g, b]: [u8; 3]) -> String {
    format!("#{r:02x}{g:02x}{b:02x}")
}

fn scene_data(session: &SessionView, by: crate::view::ColorBy) -> SceneData {
    use crate::raster as r;
    let colours = [
        ("sky", r::SKY_COLOR),
        ("ground", r::GROUND_COLOR),
        ("floor", r::FLOOR_COLOR),
        ("wall", r::WALL_COLOR),
        ("wall_edge", r::WALL_EDGE_COLOR),
        ("target", r::TARGET_COLOR),
        ("text", r::TEXT_COLOR),
        ("marker", r::MARKER_COLOR),
        ("ball", r::BALL_COLOR),
        ("ball_edge", r::BALL_EDGE_COLOR),
    ]
    .into_iter()
    .map(|(k, c)| (k, hex(c)))
    .collect();
    // The timeline: every trial aligned at its release (t = 0), as the viewer plays it.
    let rate =
        |t: &TrialView| if t.sample_rate_hz.is_finite() && t.sample_rate_hz > 0.0 { t.sample_rate_hz } else { 30.0 };
    let rel = |t: &TrialView| t.release.as_ref().map_or(0, |r| r.index) as f64;
    let (mut t_lo, mut t_hi) = (0.0f64, 0.0f64);
    for t in &session.trials {
        t_lo = t_lo.min(-rel(t) / rate(t));
        t_hi = t_hi.max((t.n_frames().max(1) as f64 - 1.0 - rel(t)) / rate(t));
    }
    if t_hi <= t_lo {
        t_hi = t_lo + 1.0;
    }
    let mut names: Vec<String> = Vec::new();
    for t in &session.trials {
        for n in &t.joint_names {
            if !names.contains(n) {
                names.push(n.clone());
            }
        }
    }
    let range_of = |name: &str, pick: fn(&TrialView) -> &Vec<Vec<f64>>| {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for t in &session.trials {
            let Some(k) = t.joint_names.iter().position(|n| n == name) else { continue };
            for v in pick(t).get(k).into_iter().flatten().filter(|v| v.is_finite()) {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
        }
        let (lo, hi) = crate::plot::padded(lo, hi);
        axis(lo, hi, 5)
    };
    let angles = names
        .iter()
        .map(|n| {
            (
                n.clone(),
                AngleAxes {
                    flexion_deg: range_of(n, |t| &t.flexion_deg),
                    theta_deg: range_of(n, |t| &t.theta_deg),
                    alpha_deg: range_of(n, |t| &t.alpha_deg),
                },
            )
        })
        .collect();
    let misses: Vec<f64> =
        session.trials.iter().filter_map(|t| t.release.as_ref().map(|r| r.miss_m)).filter(|m| m.is_finite()).collect();
    let miss_m = (!misses.is_empty()).then(|| {
        // Zero always shown: the target.
        let lo = misses.iter().copied().fold(0.0, f64::min);
        let hi = misses.iter().copied().fold(0.0, f64::max);
        let (lo, hi) = crate::plot::padded(lo, hi);
        axis(lo, hi, 5)
    });
    let colour_by = match by {
        crate::view::ColorBy::Trial => "trial",
        crate::view::ColorBy::Block => "block",
    };
    SceneData { colours, time_s: axis(t_lo, t_hi, 6), angles, miss_m, colour_by, stage: stage_data(session) }
}

#[derive(serde::Serialize)]
struct TargetData {
    x_m: Fixed<POS>,
    y_m: Fixed<POS>,
    plane: &'static str,
}

#[derive(serde::Serialize)]
struct SkinData {
    /// Per segment (joint k to k + 1): its radii at both ends, metres.
    radii_m: Vec<[Fixed<POS>; 2]>,
    /// The head (arm5): beyond joint `joint + 1` along the segment from `joint`, `offset_m` away,
    /// `radius_m` round, joined by a neck of `neck_radii_m`.
    head: Option<HeadData>,
}

#[derive(serde::Serialize)]
struct HeadData {
    joint: usize,
    offset_m: Fixed<POS>,
    radius_m: Fixed<POS>,
    neck_radii_m: [Fixed<POS>; 2],
}

#[derive(serde::Serialize)]
struct ReleaseData {
    index: usize,
    frame: i64,
    speed_m_per_s: Fixed<3>,
    angle_deg: Fixed<DEG>,
    height_m: Fixed<POS>,
    x_m: Fixed<POS>,
    miss_m: Fixed<POS>,
    flight_time_s: Fixed<4>,
}

#[derive(serde::Serialize)]
struct TrialData<'a> {
    name: &'a str,
    block: usize,
    colour: String,
    rate_hz: Fixed<6>,
    n_frames: usize,
    release: Option<ReleaseData>,
    joints: Vec<&'a str>,
    /// The silhouette the renderer draws around the pose (`raster::skin_shape`).
    skin: SkinData,
    /// Per frame the stick figure (`scene::figure`) `[x0, y0, z0, x1, …]`, null where a point
    /// is not drawn.
    figure_m: Vec<Vec<Fixed<POS>>>,
    /// Per frame whether the silhouette is drawn around the figure.
    skin_frames: Vec<bool>,
    markers: Vec<&'a str>,
    markers_m: Vec<Vec<Fixed<POS>>>,
    ball_m: Option<Vec<Vec<Fixed<POS>>>>,
    angles: Vec<&'a str>,
    theta_deg: Vec<Vec<Fixed<DEG>>>,
    alpha_deg: Vec<Vec<Fixed<DEG>>>,
    flexion_deg: Vec<Vec<Fixed<DEG>>>,
    segments: Vec<&'a str>,
    segment_lengths_m: Vec<Vec<Fixed<POS>>>,
    video: Option<VideoData<'a>>,
}

#[derive(serde::Serialize)]
struct VideoData<'a> {
    source: &'a str,
    width_px: u32,
    height_px: u32,
    min_m: [Fixed<POS>; 2],
    max_m: [Fixed<POS>; 2],
    /// Per trial frame a `data:image/jpeg;base64,…` URI, null where the video has no frame.
    frames: Vec<Option<String>>,
}

/// `bytes` as standard base64 (RFC 4648 §4, padded).
fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [chunk[0], chunk.get(1).copied().unwrap_or(0), chunk.get(2).copied().unwrap_or(0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ABC[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The data as JSON safe inside `<script>`: `<`, `>` and `&` (only ever inside strings) and
/// the line separators written as `\u00XX` escapes, so no `</` can close the element.
fn session_json(session: &SessionView, title: &str, by: crate::view::ColorBy) -> String {
    let data = ReportData {
        format: "kinanim-report/2",
        title,
        plane: &session.plane,
        target: session.target.as_ref().map(|t| TargetData {
            x_m: Fixed(t.x_m),
            y_m: Fixed(t.y_m),
            plane: match t.plane {
                TargetPlane::Vertical => "vertical",
                TargetPlane::Horizontal => "horizontal",
            },
        }),
        scene: scene_data(session, by),
        trials: session.trials.iter().enumerate().map(|(i, t)| trial_data(t, colour(session, by, i))).collect(),
    };
    let text = serde_json::to_string(&data).unwrap_or_else(|_| "null".into());
    script_safe(&text)
}

/// `<`, `>`, `&`, U+2028 and U+2029 as `\uXXXX` escapes (valid inside JSON strings, where alone
/// they can occur).
fn script_safe(json: &str) -> String {
    let mut out = String::with_capacity(json.len());
    for c in json.chars() {
        match c {
            '<' | '>' | '&' | '\u{2028}' | '\u{2029}' => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out
}

fn trial_data(t: &TrialView, colour: String) -> TrialData<'_> {
    let n = t.n_frames();
    let per_frame = |series: &Vec<Vec<f64>>, k: usize| -> Vec<f64> {
        let s = series.get(k).map(Vec::as_slice).unwrap_or(&[]);
        (0..n).map(|f| s.get(f).copied().unwrap_or(f64::NAN)).collect()
    };
    let angles = |series: &Vec<Vec<f64>>| -> Vec<Vec<Fixed<DEG>>> {
        (0..t.joint_names.len()).map(|k| rounded(per_frame(series, k).into_iter())).collect()
    };
    let markers = &t.character.markers_m;
    let figures: Vec<crate::scene::Figure> = (0..n).map(|f| crate::scene::figure(t, f)).collect();
    TrialData {
        name: &t.character.name,
        block: t.block,
        colour,
        rate_hz: Fixed(t.sample_rate_hz),
        n_frames: n,
        release: t.release.as_ref().map(|r| ReleaseData {
            index: r.index,
            frame: r.frame,
            speed_m_per_s: Fixed(r.speed_m_per_s),
            angle_deg: Fixed(r.angle_deg),
            height_m: Fixed(r.height_m),
            x_m: Fixed(r.x_m),
            miss_m: Fixed(r.miss_m),
            flight_time_s: Fixed(r.flight_time_s),
        }),
        joints: t.character.skeleton.joints.iter().map(|j| j.name.as_str()).collect(),
        skin: {
            let shape = crate::raster::skin_shape(t);
            SkinData {
                radii_m: shape.radii_m.iter().map(|&(a, b)| [Fixed(a), Fixed(b)]).collect(),
                head: shape.head.map(|(joint, offset, radius)| HeadData {
                    joint,
                    offset_m: Fixed(offset),
                    radius_m: Fixed(radius),
                    neck_radii_m: [Fixed(shape.neck_radii_m.0), Fixed(shape.neck_radii_m.1)],
                }),
            }
        },
        figure_m: figures
            .iter()
            .map(|fig| rounded(fig.points_m.iter().flat_map(|p| p.unwrap_or([f64::NAN; 3]))))
            .collect(),
        skin_frames: figures.iter().map(|fig| fig.skin).collect(),
        markers: markers.iter().map(|(name, _)| name.as_str()).collect(),
        markers_m: (0..n)
            .map(|f| rounded(markers.iter().flat_map(|(_, ps)| ps.get(f).copied().unwrap_or([f64::NAN; 3]))))
            .collect(),
        ball_m: t
            .character
            .ball_m
            .as_ref()
            .map(|ball| (0..n).map(|f| rounded(ball.get(f).copied().unwrap_or([f64::NAN; 3]).into_iter())).collect()),
        angles: t.joint_names.iter().map(String::as_str).collect(),
        theta_deg: angles(&t.theta_deg),
        alpha_deg: angles(&t.alpha_deg),
        flexion_deg: angles(&t.flexion_deg),
        segments: t.segment_names.iter().map(String::as_str).collect(),
        segment_lengths_m: (0..t.segment_names.len())
            .map(|k| rounded(per_frame(&t.segment_lengths_m, k).into_iter()))
            .collect(),
        video: t.video.as_ref().map(|v| VideoData {
            source: &v.source,
            width_px: v.width_px,
            height_px: v.height_px,
            min_m: v.min_m.map(Fixed),
            max_m: v.max_m.map(Fixed),
            frames: (0..n)
                .map(|f| {
                    let jpeg = v.frames_jpeg.get(f)?.as_ref()?;
                    Some(format!("data:image/jpeg;base64,{}", base64(jpeg)))
                })
                .collect(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rounded values without text are the text's, on values near every rounding edge.
    #[test]
    fn fixed_decimals_without_text_are_the_texts() {
        fn both<const D: usize>(v: f64) {
            let quick = serde_json::to_string(&Fixed::<D>(v)).unwrap();
            let text = match Fixed::<D>(v).text() {
                None => "null".to_string(),
                Some(t) if !t.contains('.') => t.parse::<i64>().map(|i| i.to_string()).unwrap(),
                Some(t) => serde_json::to_string(&t.parse::<f64>().unwrap()).unwrap(),
            };
            assert_eq!(quick, text, "{v:e} at {D} decimals");
        }
        let mut x = 0x1234_5678_9abc_def0u64;
        for _ in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let u = (x >> 11) as f64 / (1u64 << 53) as f64;
            let v = (u - 0.5) * 10f64.powi((x % 9) as i32);
            both::<2>(v);
            both::<4>(v);
            // Halfway cases and their neighbours.
            let h = ((v * 100.0).trunc() + 0.5) / 100.0;
            both::<2>(h);
            both::<2>(f64::from_bits(h.to_bits() + 1));
            both::<2>(f64::from_bits(h.to_bits().saturating_sub(1)));
        }
        for v in [0.0, -0.0, 1.0, -1.0, 0.00005, -0.00005, 2.5e-5, 1e13, f64::NAN] {
            both::<4>(v);
        }
    }

    fn num<const D: usize>(v: f64) -> String {
        serde_json::to_string(&Fixed::<D>(v)).unwrap()
    }

    #[test]
    fn numbers_are_rounded_and_trimmed() {
        assert_eq!(num::<4>(1.23456), "1.2346");
        assert_eq!(num::<4>(1.5), "1.5");
        assert_eq!(num::<4>(2.0), "2");
        assert_eq!(num::<4>(-0.00001), "0");
        assert_eq!(num::<2>(-12.3456), "-12.35");
        assert_eq!(num::<2>(f64::NAN), "null");
        assert_eq!(num::<2>(f64::INFINITY), "null");
        assert_eq!(num::<6>(30.0), "30");
        assert_eq!(num::<4>(0.1), "0.1");
    }

    #[test]
    fn strings_cannot_close_the_script() {
        let json = serde_json::to_string("a</script>\"\\\n\u{1}&\u{2028}").unwrap();
        assert_eq!(script_safe(&json), "\"a\\u003c/script\\u003e\\\"\\\\\\n\\u0001\\u0026\\u2028\"");
    }

    #[test]
    fn base64_is_rfc_4648() {
        // RFC 4648 §10's test vectors.
        for (plain, coded) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(plain.as_bytes()), coded);
        }
        assert_eq!(base64(&[0xff, 0xfe, 0xfd]), "//79");
    }

    #[test]
    fn short_names() {
        assert_eq!(short_name("trial_007"), "007");
        assert_eq!(short_name("throw"), "throw");
        assert_eq!(short_name("a_b"), "a_b");
    }
}
