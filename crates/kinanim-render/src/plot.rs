//! Plots of a session, as SVG text or PNG, with the same layout.
//!
//! A [`Plot`] is data: a title, axis labels with units, series (lines with an optional mean ± SD
//! band, or points with their own colours), reference lines and an optional colour bar. Built by
//! [`theta_plot`] (θ against time from release, mean ± SD per block), [`release_scatter`]
//! (release speed against angle, coloured by the miss), [`learning_curve`] (miss per trial and
//! the block means) and [`segment_lengths`] (each segment's measured length over time, mean ±
//! SD across trials). [`Plot::to_svg`] writes hand-made SVG in which every data series is a
//! `<g class="series" data-name="…">` (points are its `<circle>`s) and every number is finite;
//! [`Plot::to_png`] draws the same with tiny-skia and the embedded DejaVu Sans.
//!
//! Curves over time are aligned at release (t = 0), one sample per frame offset; a time's mean
//! and SD use the trials present there, and only times that at least half of the group's trials
//! reach are drawn, so the ends do not rest on one or two trials.

use std::fmt::Write as _;

use tiny_skia::{FillRule, Pixmap, Rect, StrokeDash, Transform};

use crate::raster::{self, block_color, Anchor, Rgb};
use crate::view::{SessionView, TrialView};

/// What a series draws.
#[derive(Clone, Debug, PartialEq)]
pub enum SeriesKind {
    /// A line through the points (broken at non-finite values), with an optional band of
    /// (x, low, high) drawn under it, and optional dots at the points.
    Line { points: Vec<[f64; 2]>, band: Vec<[f64; 3]>, dashed: bool, dots: bool },
    /// Points; `colors` (one per point) override the series colour.
    Points { points: Vec<[f64; 2]>, colors: Option<Vec<Rgb>> },
}

/// One data series.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub name: String,
    pub color: Rgb,
    pub kind: SeriesKind,
    /// Listed in the legend.
    pub in_legend: bool,
}

/// A diverging colour scale from −limit (blue) through 0 (light) to +limit (red).
#[derive(Clone, Debug, PartialEq)]
pub struct ColorBar {
    pub label: String,
    pub limit: f64,
}

impl ColorBar {
    /// The colour of `v` (grey when not finite).
    pub fn color(&self, v: f64) -> Rgb {
        if !v.is_finite() {
            return [0x99, 0x99, 0x99];
        }
        diverging(if self.limit > 0.0 { v / self.limit } else { 0.0 })
    }
}

/// ColorBrewer RdBu (7 classes) reversed, interpolated: −1 blue, 0 near white, +1 red.
pub fn diverging(t: f64) -> Rgb {
    const STOPS: [Rgb; 7] = [
        [0x21, 0x66, 0xac],
        [0x67, 0xa9, 0xcf],
        [0xd1, 0xe5, 0xf0],
        [0xf7, 0xf7, 0xf7],
        [0xfd, 0xdb, 0xc7],
        [0xef, 0x8a, 0x62],
        [0xb2, 0x18, 0x2b],
    ];
    let t = if t.is_finite() { t.clamp(-1.0, 1.0) } else { 0.0 };
    let x = (t + 1.0) / 2.0 * 6.0;
    let i = (x.floor() as usize).min(5);
    let f = x - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|k| (a[k] as f64 + (b[k] as f64 - a[k] as f64) * f).round() as u8)
}

/// A plot, ready to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    pub title: String,
    /// A line under the title (may be empty).
    pub subtitle: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Horizontal reference lines at these y values (e.g. zero miss), kept in range.
    pub h_lines: Vec<f64>,
    /// Vertical reference lines at these x values (e.g. release), kept in range.
    pub v_lines: Vec<f64>,
    pub color_bar: Option<ColorBar>,
}

/// The default size of an SVG plot, pixels.
pub const SVG_SIZE: (u32, u32) = (800, 500);

// ---------------------------------------------------------------------------------------------
// The plots of a session.

/// A value per offset from release: (time s, mean, SD, n) where at least `min_n` values exist.
fn aligned_stats<'a>(
    trials: &[&'a TrialView],
    series: impl Fn(&'a TrialView) -> Option<&'a [f64]>,
    min_n: usize,
) -> Vec<(f64, f64, f64, usize)> {
    let rel = |t: &TrialView| t.release.as_ref().map_or(0, |r| r.index) as i64;
    let with: Vec<(&TrialView, &[f64])> = trials.iter().filter_map(|t| series(t).map(|s| (*t, s))).collect();
    let Some(lo) = with.iter().map(|(t, _)| -rel(t)).min() else { return Vec::new() };
    let Some(hi) = with.iter().map(|(t, s)| s.len() as i64 - 1 - rel(t)).max() else { return Vec::new() };
    let fs = trials.first().map(|t| t.sample_rate_hz).filter(|r| r.is_finite() && *r > 0.0).unwrap_or(30.0);
    let mut out = Vec::new();
    for o in lo..=hi {
        let vals: Vec<f64> = with
            .iter()
            .filter_map(|(t, s)| usize::try_from(rel(t) + o).ok().and_then(|i| s.get(i)).copied())
            .filter(|v| v.is_finite())
            .collect();
        if vals.len() < min_n.max(1) {
            continue;
        }
        let n = vals.len() as f64;
        let mean = vals.iter().sum::<f64>() / n;
        let sd = if vals.len() > 1 {
            (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            f64::NAN
        };
        out.push((o as f64 / fs, mean, sd, vals.len()));
    }
    out
}

/// A mean line with its ± SD band from aligned stats.
fn band_series(name: String, color: Rgb, stats: &[(f64, f64, f64, usize)]) -> Series {
    let points = stats.iter().map(|s| [s.0, s.1]).collect();
    let band = stats.iter().filter(|s| s.2.is_finite()).map(|s| [s.0, s.1 - s.2, s.1 + s.2]).collect();
    Series { name, color, kind: SeriesKind::Line { points, band, dashed: false, dots: false }, in_legend: true }
}

fn blocks(session: &SessionView) -> Vec<usize> {
    let mut b: Vec<usize> = session.trials.iter().map(|t| t.block).collect();
    b.sort_unstable();
    b.dedup();
    b
}

/// The joints that have angles, in the order of the first trial that has each.
pub fn joint_names(session: &SessionView) -> Vec<String> {
    let mut names: Vec<String> = Vec::new();
    for t in &session.trials {
        for n in &t.joint_names {
            if !names.contains(n) {
                names.push(n.clone());
            }
        }
    }
    names
}

/// θ of `joint` (degrees) against time from release, mean ± SD per block; `None` when no trial
/// has the joint.
pub fn theta_plot(session: &SessionView, joint: &str) -> Option<Plot> {
    angle_plot(session, joint, AngleKind::Theta)
}

/// Which angle an angle plot shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AngleKind {
    /// The paper's rotation since the first frame.
    Theta,
    /// The clinical angle: zero at the joint's neutral posture, positive in flexion.
    Flexion,
}

/// An angle of `joint` (degrees) against time (from release, when the trials have one), mean ±
/// SD per block; `None` when no trial has the joint.
pub fn angle_plot(session: &SessionView, joint: &str, kind: AngleKind) -> Option<Plot> {
    let index = |t: &TrialView| -> Option<usize> { t.joint_names.iter().position(|n| n == joint) };
    if !session.trials.iter().any(|t| index(t).is_some()) {
        return None;
    }
    fn values(t: &TrialView, k: usize, kind: AngleKind) -> Option<&Vec<f64>> {
        match kind {
            AngleKind::Theta => t.theta_deg.get(k),
            AngleKind::Flexion => t.flexion_deg.get(k),
        }
    }
    let released = session.trials.iter().any(|t| t.release.is_some());
    let mut series = Vec::new();
    for b in blocks(session) {
        let trials: Vec<&TrialView> = session.trials.iter().filter(|t| t.block == b && index(t).is_some()).collect();
        if trials.is_empty() {
            continue;
        }
        let min_n = trials.len().div_ceil(2);
        let stats = aligned_stats(&trials, |t| index(t).and_then(|k| values(t, k, kind)).map(|v| v.as_slice()), min_n);
        series.push(band_series(format!("block {b} (n = {})", trials.len()), block_color(b), &stats));
    }
    let (title, symbol) = match kind {
        AngleKind::Theta => (format!("Joint angle θ at the {joint}"), "θ"),
        AngleKind::Flexion => (format!("Flexion at the {joint} (0° at its neutral posture)"), "flexion"),
    };
    Some(Plot {
        title,
        subtitle: if released {
            "mean ± SD per block, aligned at release".into()
        } else {
            "mean ± SD per block".into()
        },
        x_label: if released { "time from release (s)".into() } else { "time (s)".into() },
        y_label: format!("{symbol} {joint} (°)"),
        series,
        h_lines: Vec::new(),
        v_lines: if released { vec![0.0] } else { Vec::new() },
        color_bar: None,
    })
}

/// One flexion plot per joint ([`angle_plot`] with [`AngleKind::Flexion`]).
pub fn flexion_plots(session: &SessionView) -> Vec<Plot> {
    joint_names(session).iter().filter_map(|j| angle_plot(session, j, AngleKind::Flexion)).collect()
}

/// One [`theta_plot`] per joint.
pub fn theta_plots(session: &SessionView) -> Vec<Plot> {
    joint_names(session).iter().filter_map(|j| theta_plot(session, j)).collect()
}

/// Release speed (m/s) against release angle (°), one point per trial with a release, coloured
/// by its miss on a diverging scale (grey: the flight never reaches the target).
pub fn release_scatter(session: &SessionView) -> Plot {
    let releases: Vec<_> = session.trials.iter().filter_map(|t| t.release.as_ref()).collect();
    let limit = releases.iter().map(|r| r.miss_m.abs()).filter(|v| v.is_finite()).fold(0.0, f64::max);
    let limit = if limit > 0.0 { round_up_to_tick(limit) } else { 1.0 };
    let bar = ColorBar { label: "miss (m)".into(), limit };
    let points = releases.iter().map(|r| [r.speed_m_per_s, r.angle_deg]).collect();
    let colors = releases.iter().map(|r| bar.color(r.miss_m)).collect();
    Plot {
        title: "Release speed and angle".into(),
        subtitle: format!("{} throws, coloured by the miss at the target (+ above, − below)", releases.len()),
        x_label: "release speed (m/s)".into(),
        y_label: "release angle (°)".into(),
        series: vec![Series {
            name: "throws".into(),
            color: [0x55, 0x55, 0x55],
            kind: SeriesKind::Points { points, colors: Some(colors) },
            in_legend: false,
        }],
        h_lines: Vec::new(),
        v_lines: Vec::new(),
        color_bar: Some(bar),
    }
}

/// The learning curve: the miss (m) of each trial in session order (points coloured by block),
/// the block means (a line) and the block means of |miss| (dashed), with the zero line.
pub fn learning_curve(session: &SessionView) -> Plot {
    let miss = |t: &TrialView| t.release.as_ref().map_or(f64::NAN, |r| r.miss_m);
    let points: Vec<[f64; 2]> = session.trials.iter().enumerate().map(|(i, t)| [(i + 1) as f64, miss(t)]).collect();
    let colors = session.trials.iter().map(|t| block_color(t.block)).collect();
    let mut mean = Vec::new();
    let mut mean_abs = Vec::new();
    for b in blocks(session) {
        let pts: Vec<[f64; 2]> = session
            .trials
            .iter()
            .enumerate()
            .filter(|(_, t)| t.block == b)
            .map(|(i, t)| [(i + 1) as f64, miss(t)])
            .filter(|p| p[1].is_finite())
            .collect();
        if pts.is_empty() {
            continue;
        }
        let n = pts.len() as f64;
        let x = pts.iter().map(|p| p[0]).sum::<f64>() / n;
        mean.push([x, pts.iter().map(|p| p[1]).sum::<f64>() / n]);
        mean_abs.push([x, pts.iter().map(|p| p[1].abs()).sum::<f64>() / n]);
    }
    let line = |name: &str, color, points, dashed| Series {
        name: name.into(),
        color,
        kind: SeriesKind::Line { points, band: Vec::new(), dashed, dots: true },
        in_legend: true,
    };
    Plot {
        title: "Learning curve".into(),
        subtitle: "miss at the target per trial (points coloured by block) and per block".into(),
        x_label: "trial".into(),
        y_label: "miss (m)".into(),
        series: vec![
            Series {
                name: "trials".into(),
                color: [0x77, 0x77, 0x77],
                kind: SeriesKind::Points { points, colors: Some(colors) },
                in_legend: false,
            },
            line("block mean", [0x22, 0x22, 0x22], mean, false),
            line("block mean |miss|", [0xb0, 0x10, 0x30], mean_abs, true),
        ],
        h_lines: vec![0.0],
        v_lines: Vec::new(),
        color_bar: None,
    }
}

/// Each segment's measured length (m) against time from release, mean ± SD across trials: a
/// rigid segment would be a flat line without a band (the paper ignored this error).
pub fn segment_lengths(session: &SessionView) -> Plot {
    let mut names: Vec<String> = Vec::new();
    for t in &session.trials {
        for n in &t.segment_names {
            if !names.contains(n) {
                names.push(n.clone());
            }
        }
    }
    let trials: Vec<&TrialView> = session.trials.iter().collect();
    let min_n = trials.len().div_ceil(2);
    let mut series = Vec::new();
    let mut worst: f64 = 0.0;
    for (k, name) in names.iter().enumerate() {
        let stats = aligned_stats(
            &trials,
            |t| {
                t.segment_names
                    .iter()
                    .position(|n| n == name)
                    .and_then(|i| t.segment_lengths_m.get(i))
                    .map(|v| v.as_slice())
            },
            min_n,
        );
        // The spread of every sample around the segment's mean length.
        let all: Vec<f64> = trials
            .iter()
            .filter_map(|t| t.segment_names.iter().position(|n| n == name).and_then(|i| t.segment_lengths_m.get(i)))
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        if all.len() > 1 {
            let m = all.iter().sum::<f64>() / all.len() as f64;
            let sd = (all.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (all.len() - 1) as f64).sqrt();
            worst = worst.max(sd);
        }
        series.push(band_series(name.clone(), raster::PALETTE[k % raster::PALETTE.len()], &stats));
    }
    Plot {
        title: "Segment lengths over time".into(),
        subtitle: format!(
            "mean ± SD across {} trials; a rigid segment is flat (largest SD {:.1} mm)",
            trials.len(),
            worst * 1000.0
        ),
        x_label: "time from release (s)".into(),
        y_label: "segment length (m)".into(),
        series,
        h_lines: Vec::new(),
        v_lines: vec![0.0],
        color_bar: None,
    }
}

// ---------------------------------------------------------------------------------------------
// Axes.

/// `v` (> 0) rounded up to a multiple of the tick step of 0..v (0.73 → 0.8).
fn round_up_to_tick(v: f64) -> f64 {
    let raw = v / 4.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * mag).find(|c| *c >= raw).unwrap_or(10.0 * mag);
    (v / step * (1.0 - 1e-12)).ceil() * step
}

/// Tick positions and the number of decimals for a range, about `target` ticks.
pub(crate) fn ticks(lo: f64, hi: f64, target: usize) -> (Vec<f64>, usize) {
    let raw = (hi - lo) / target.max(1) as f64;
    if !(raw > 0.0 && raw.is_finite()) {
        return (vec![lo], 0);
    }
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * mag).find(|c| *c >= raw).unwrap_or(10.0 * mag);
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    let ticks = (first..=last).map(|i| i as f64 * step).collect();
    (ticks, decimals)
}

pub(crate) fn fmt_tick(v: f64, decimals: usize) -> String {
    let s = format!("{:.*}", decimals, v);
    let s = if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').into()
    } else {
        s
    };
    s.replacen('-', "−", 1)
}

/// The data range, padded by 4 % (a flat range gets ±0.5 or ±5 %).
pub(crate) fn padded(mut lo: f64, mut hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * hi.abs().max(1.0) {
        let d = if lo.abs() > 0.0 { 0.05 * lo.abs() } else { 0.5 };
        lo -= d;
        hi += d;
    }
    let p = 0.04 * (hi - lo);
    (lo - p, hi + p)
}

impl Plot {
    fn data_ranges(&self) -> ((f64, f64), (f64, f64)) {
        let mut x = (f64::INFINITY, f64::NEG_INFINITY);
        let mut y = (f64::INFINITY, f64::NEG_INFINITY);
        let mut add = |px: f64, py: f64| {
            if px.is_finite() && py.is_finite() {
                x = (x.0.min(px), x.1.max(px));
                y = (y.0.min(py), y.1.max(py));
            }
        };
        for s in &self.series {
            match &s.kind {
                SeriesKind::Line { points, band, .. } => {
                    points.iter().for_each(|p| add(p[0], p[1]));
                    for b in band {
                        add(b[0], b[1]);
                        add(b[0], b[2]);
                    }
                }
                SeriesKind::Points { points, .. } => points.iter().for_each(|p| add(p[0], p[1])),
            }
        }
        if x.0 > x.1 {
            x = (0.0, 1.0);
            y = (0.0, 1.0);
        }
        // Reference lines are kept in view.
        for v in &self.h_lines {
            if v.is_finite() {
                y = (y.0.min(*v), y.1.max(*v));
            }
        }
        for v in &self.v_lines {
            if v.is_finite() {
                x = (x.0.min(*v), x.1.max(*v));
            }
        }
        (padded(x.0, x.1), padded(y.0, y.1))
    }

    /// The plot as SVG at the default 800 × 500 px.
    pub fn to_svg(&self) -> String {
        self.to_svg_sized(SVG_SIZE.0, SVG_SIZE.1)
    }

    /// The plot as SVG of `width` × `height` px.
    pub fn to_svg_sized(&self, width: u32, height: u32) -> String {
        let mut c = SvgCanvas { out: String::new() };
        let (w, h) = (width.max(1), height.max(1));
        let _ = write!(
            c.out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Verdana, Arial, sans-serif">"#
        );
        let _ = write!(c.out, "<title>{}</title>", escape(&self.title));
        self.draw(&mut c, w as f32, h as f32);
        c.out.push_str("</svg>\n");
        c.out
    }

    /// The plot as a PNG of `width` × `height` px (empty when the size is zero).
    pub fn to_png(&self, width: u32, height: u32) -> Vec<u8> {
        self.to_pixmap(width, height).and_then(|pm| pm.encode_png().ok()).unwrap_or_default()
    }

    /// The plot drawn into a pixmap.
    pub fn to_pixmap(&self, width: u32, height: u32) -> Option<Pixmap> {
        let mut c = PngCanvas { pm: Pixmap::new(width, height)? };
        self.draw(&mut c, width as f32, height as f32);
        Some(c.pm)
    }

    fn draw(&self, c: &mut dyn Canvas, w: f32, h: f32) {
        let k = (w / 800.0).min(h / 500.0).max(0.5);
        let (f_tick, f_label, f_title, f_sub) = (13.0 * k, 15.0 * k, 18.0 * k, 12.5 * k);
        let white = [0xff, 0xff, 0xff];
        let ink = [0x22, 0x22, 0x22];
        let grid = [0xe4, 0xe4, 0xe4];
        c.rect(0.0, 0.0, w, h, white, 1.0);

        let ((x0, x1), (y0, y1)) = self.data_ranges();
        let (xt, xd) = ticks(x0, x1, 7);
        let (yt, yd) = ticks(y0, y1, 6);
        let ytick_w = yt.iter().map(|v| raster::text_width(&fmt_tick(*v, yd), f_tick)).fold(0.0, f32::max);

        let legend: Vec<&Series> = self.series.iter().filter(|s| s.in_legend).collect();
        let sw = 22.0 * k;
        let legend_w = if legend.is_empty() {
            0.0
        } else {
            legend.iter().map(|s| raster::text_width(&s.name, f_tick)).fold(0.0, f32::max) + sw + 24.0 * k
        };
        let bar_w = if self.color_bar.is_some() {
            let (bt, bd) = self.color_bar.as_ref().map_or((vec![], 0), |b| ticks(-b.limit, b.limit, 4));
            let tw = bt.iter().map(|v| raster::text_width(&fmt_tick(*v, bd), f_tick)).fold(0.0, f32::max);
            18.0 * k + 6.0 * k + tw + f_label * 1.6 + 10.0 * k
        } else {
            0.0
        };
        let left = 14.0 * k + f_label * 1.2 + ytick_w + 10.0 * k;
        let right = w - (16.0 * k).max(legend_w.max(bar_w) + 8.0 * k);
        let top = 12.0 * k + f_title * 1.2 + if self.subtitle.is_empty() { 0.0 } else { f_sub * 1.4 } + 6.0 * k;
        let bottom = h - (12.0 * k + f_label * 1.3 + f_tick * 1.4 + 6.0 * k);
        let (pw, ph) = ((right - left).max(10.0), (bottom - top).max(10.0));
        let px = |x: f64| left + ((x - x0) / (x1 - x0)) as f32 * pw;
        let py = |y: f64| bottom - ((y - y0) / (y1 - y0)) as f32 * ph;

        // Grid and ticks.
        c.begin_group("grid", "");
        for v in &xt {
            c.line(&[(px(*v), top), (px(*v), bottom)], grid, 1.0, 1.0 * k, false);
        }
        for v in &yt {
            c.line(&[(left, py(*v)), (right, py(*v))], grid, 1.0, 1.0 * k, false);
        }
        c.end_group();
        for v in &self.h_lines {
            if v.is_finite() {
                c.line(&[(left, py(*v)), (right, py(*v))], [0x66, 0x66, 0x66], 1.0, 1.2 * k, true);
            }
        }
        for v in &self.v_lines {
            if v.is_finite() {
                c.line(&[(px(*v), top), (px(*v), bottom)], [0x66, 0x66, 0x66], 1.0, 1.2 * k, true);
            }
        }

        // The data.
        for s in &self.series {
            c.begin_group("series", &s.name);
            match &s.kind {
                SeriesKind::Line { points, band, dashed, dots } => {
                    for run in runs(band, |b| b.iter().all(|v| v.is_finite())) {
                        let mut poly: Vec<(f32, f32)> = run.iter().map(|b| (px(b[0]), py(b[2]))).collect();
                        poly.extend(run.iter().rev().map(|b| (px(b[0]), py(b[1]))));
                        c.polygon(&poly, s.color, 0.2);
                    }
                    for run in runs(points, |p| p.iter().all(|v| v.is_finite())) {
                        let pts: Vec<(f32, f32)> = run.iter().map(|p| (px(p[0]), py(p[1]))).collect();
                        c.line(&pts, s.color, 1.0, 2.2 * k, *dashed);
                        if *dots {
                            for p in &pts {
                                c.circle(*p, 4.0 * k, s.color, 1.0, Some(white));
                            }
                        }
                    }
                }
                SeriesKind::Points { points, colors } => {
                    for (i, p) in points.iter().enumerate() {
                        if p[0].is_finite() && p[1].is_finite() {
                            let col = colors.as_ref().and_then(|cs| cs.get(i)).copied().unwrap_or(s.color);
                            c.circle((px(p[0]), py(p[1])), 4.2 * k, col, 0.9, Some([0x44, 0x44, 0x44]));
                        }
                    }
                }
            }
            c.end_group();
        }

        // Axes, tick labels, axis labels, title.
        c.line(&[(left, top), (left, bottom), (right, bottom)], ink, 1.0, 1.2 * k, false);
        for v in &xt {
            c.line(&[(px(*v), bottom), (px(*v), bottom + 5.0 * k)], ink, 1.0, 1.0 * k, false);
            c.text(&fmt_tick(*v, xd), (px(*v), bottom + 6.0 * k + f_tick), f_tick, Anchor::Middle, ink, false);
        }
        for v in &yt {
            c.line(&[(left - 5.0 * k, py(*v)), (left, py(*v))], ink, 1.0, 1.0 * k, false);
            c.text(&fmt_tick(*v, yd), (left - 8.0 * k, py(*v) + 0.36 * f_tick), f_tick, Anchor::End, ink, false);
        }
        c.text(&self.x_label, (left + pw / 2.0, h - 12.0 * k), f_label, Anchor::Middle, ink, false);
        c.text(&self.y_label, (14.0 * k + f_label * 0.85, top + ph / 2.0), f_label, Anchor::Middle, ink, true);
        c.text(&self.title, (left, 12.0 * k + f_title), f_title, Anchor::Start, ink, false);
        if !self.subtitle.is_empty() {
            let y = 12.0 * k + f_title * 1.2 + f_sub * 1.15;
            c.text(&self.subtitle, (left, y), f_sub, Anchor::Start, [0x55, 0x55, 0x55], false);
        }

        // Legend, right of the plot area.
        let lx = right + 16.0 * k;
        for (i, s) in legend.iter().enumerate() {
            let y = top + 8.0 * k + i as f32 * f_tick * 1.7;
            if let SeriesKind::Line { band, dashed, dots, .. } = &s.kind {
                if !band.is_empty() {
                    c.rect(lx, y - 5.0 * k, sw, 10.0 * k, s.color, 0.2);
                }
                c.line(&[(lx, y), (lx + sw, y)], s.color, 1.0, 2.2 * k, *dashed);
                if *dots {
                    c.circle((lx + sw / 2.0, y), 4.0 * k, s.color, 1.0, Some(white));
                }
            }
            c.text(&s.name, (lx + sw + 6.0 * k, y + 0.36 * f_tick), f_tick, Anchor::Start, ink, false);
        }

        // Colour bar, right of the plot area.
        if let Some(bar) = &self.color_bar {
            let bx = right + 16.0 * k;
            let bw = 18.0 * k;
            let steps = 48;
            let hstep = ph / steps as f32;
            c.begin_group("colorbar", &bar.label);
            for i in 0..steps {
                let v = bar.limit * (1.0 - 2.0 * (i as f64 + 0.5) / steps as f64);
                c.rect(bx, top + i as f32 * hstep, bw, hstep + 0.6, bar.color(v), 1.0);
            }
            c.end_group();
            c.line(&[(bx, top), (bx + bw, top), (bx + bw, bottom), (bx, bottom), (bx, top)], ink, 1.0, 1.0 * k, false);
            let (bt, bd) = ticks(-bar.limit, bar.limit, 4);
            let by = |v: f64| top + ((bar.limit - v) / (2.0 * bar.limit)) as f32 * ph;
            let mut tw: f32 = 0.0;
            for v in &bt {
                c.line(&[(bx + bw, by(*v)), (bx + bw + 4.0 * k, by(*v))], ink, 1.0, 1.0 * k, false);
                let label = fmt_tick(*v, bd);
                tw = tw.max(raster::text_width(&label, f_tick));
                c.text(&label, (bx + bw + 6.0 * k, by(*v) + 0.36 * f_tick), f_tick, Anchor::Start, ink, false);
            }
            let lx = bx + bw + 6.0 * k + tw + 6.0 * k + f_label * 0.85;
            c.text(&bar.label, (lx, top + ph / 2.0), f_label, Anchor::Middle, ink, true);
        }
    }
}

/// Contiguous runs of items that pass `ok`.
fn runs<T>(items: &[T], ok: impl Fn(&T) -> bool) -> Vec<&[T]> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, it) in items.iter().enumerate() {
        match (ok(it), start) {
            (true, None) => start = Some(i),
            (false, Some(s)) => {
                out.push(&items[s..i]);
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push(&items[s..]);
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Canvases: SVG text and a tiny-skia pixmap, drawing the same primitives.

trait Canvas {
    fn begin_group(&mut self, class: &str, name: &str);
    fn end_group(&mut self);
    fn line(&mut self, pts: &[(f32, f32)], color: Rgb, alpha: f32, width: f32, dashed: bool);
    fn polygon(&mut self, pts: &[(f32, f32)], color: Rgb, alpha: f32);
    fn circle(&mut self, c: (f32, f32), r: f32, fill: Rgb, alpha: f32, stroke: Option<Rgb>);
    fn rect(&mut self, x: f32, y: f32, w: f32, h: f32, fill: Rgb, alpha: f32);
    fn text(&mut self, s: &str, at: (f32, f32), size: f32, anchor: Anchor, color: Rgb, vertical: bool);
}

fn finite(pts: &[(f32, f32)]) -> bool {
    pts.iter().all(|p| p.0.is_finite() && p.1.is_finite())
}

fn hex(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

struct SvgCanvas {
    out: String,
}

impl SvgCanvas {
    fn path_d(pts: &[(f32, f32)], close: bool) -> String {
        let mut d = String::new();
        for (i, p) in pts.iter().enumerate() {
            let _ = write!(d, "{}{:.2},{:.2}", if i == 0 { "M" } else { "L" }, p.0, p.1);
        }
        if close {
            d.push('Z');
        }
        d
    }
}

impl Canvas for SvgCanvas {
    fn begin_group(&mut self, class: &str, name: &str) {
        let _ = write!(self.out, r#"<g class="{}" data-name="{}">"#, escape(class), escape(name));
    }
    fn end_group(&mut self) {
        self.out.push_str("</g>");
    }
    fn line(&mut self, pts: &[(f32, f32)], color: Rgb, alpha: f32, width: f32, dashed: bool) {
        if pts.len() < 2 || !finite(pts) {
            return;
        }
        let dash = if dashed {
            format!(r#" stroke-dasharray="{:.1} {:.1}""#, 3.0 * width, 2.0 * width)
        } else {
            String::new()
        };
        let _ = write!(
            self.out,
            r#"<path d="{}" fill="none" stroke="{}" stroke-opacity="{:.2}" stroke-width="{:.2}" stroke-linejoin="round" stroke-linecap="round"{dash}/>"#,
            Self::path_d(pts, false),
            hex(color),
            alpha,
            width
        );
    }
    fn polygon(&mut self, pts: &[(f32, f32)], color: Rgb, alpha: f32) {
        if pts.len() < 3 || !finite(pts) {
            return;
        }
        let _ = write!(
            self.out,
            r#"<path d="{}" fill="{}" fill-opacity="{:.2}" stroke="none"/>"#,
            Self::path_d(pts, true),
            hex(color),
            alpha
        );
    }
    fn circle(&mut self, c: (f32, f32), r: f32, fill: Rgb, alpha: f32, stroke: Option<Rgb>) {
        if !finite(&[c]) || !r.is_finite() {
            return;
        }
        let st = stroke.map_or(String::new(), |s| format!(r#" stroke="{}" stroke-width="0.8""#, hex(s)));
        let _ = write!(
            self.out,
            r#"<circle cx="{:.2}" cy="{:.2}" r="{:.2}" fill="{}" fill-opacity="{:.2}"{st}/>"#,
            c.0,
            c.1,
            r,
            hex(fill),
            alpha
        );
    }
    fn rect(&mut self, x: f32, y: f32, w: f32, h: f32, fill: Rgb, alpha: f32) {
        if !finite(&[(x, y), (w, h)]) {
            return;
        }
        let _ = write!(
            self.out,
            r#"<rect x="{x:.2}" y="{y:.2}" width="{:.2}" height="{:.2}" fill="{}" fill-opacity="{alpha:.2}"/>"#,
            w.max(0.0),
            h.max(0.0),
            hex(fill)
        );
    }
    fn text(&mut self, s: &str, at: (f32, f32), size: f32, anchor: Anchor, color: Rgb, vertical: bool) {
        if !finite(&[at]) {
            return;
        }
        let a = match anchor {
            Anchor::Start => "start",
            Anchor::Middle => "middle",
            Anchor::End => "end",
        };
        let rot = if vertical { format!(r#" transform="rotate(-90 {:.2} {:.2})""#, at.0, at.1) } else { String::new() };
        let _ = write!(
            self.out,
            r#"<text x="{:.2}" y="{:.2}" font-size="{:.1}" text-anchor="{a}" fill="{}"{rot}>{}</text>"#,
            at.0,
            at.1,
            size,
            hex(color),
            escape(s)
        );
    }
}

struct PngCanvas {
    pm: Pixmap,
}

impl Canvas for PngCanvas {
    fn begin_group(&mut self, _class: &str, _name: &str) {}
    fn end_group(&mut self) {}
    fn line(&mut self, pts: &[(f32, f32)], color: Rgb, alpha: f32, width: f32, dashed: bool) {
        if pts.len() < 2 || !finite(pts) {
            return;
        }
        let mut st = raster::stroke(width);
        if dashed {
            st.dash = StrokeDash::new(vec![3.0 * width, 2.0 * width], 0.0);
        }
        if let Some(path) = raster::polyline(pts) {
            self.pm.stroke_path(&path, &raster::paint(color, alpha), &st, Transform::identity(), None);
        }
    }
    fn polygon(&mut self, pts: &[(f32, f32)], color: Rgb, alpha: f32) {
        if pts.len() < 3 || !finite(pts) {
            return;
        }
        let mut pb = tiny_skia::PathBuilder::new();
        pb.move_to(pts[0].0, pts[0].1);
        for p in &pts[1..] {
            pb.line_to(p.0, p.1);
        }
        pb.close();
        if let Some(path) = pb.finish() {
            self.pm.fill_path(&path, &raster::paint(color, alpha), FillRule::EvenOdd, Transform::identity(), None);
        }
    }
    fn circle(&mut self, c: (f32, f32), r: f32, fill: Rgb, alpha: f32, stroke: Option<Rgb>) {
        if !finite(&[c]) {
            return;
        }
        if let Some(path) = tiny_skia::PathBuilder::from_circle(c.0, c.1, r) {
            self.pm.fill_path(&path, &raster::paint(fill, alpha), FillRule::Winding, Transform::identity(), None);
            if let Some(s) = stroke {
                let k = (self.pm.height() as f32 / 500.0).max(0.5);
                self.pm.stroke_path(
                    &path,
                    &raster::paint(s, 1.0),
                    &raster::stroke(0.8 * k),
                    Transform::identity(),
                    None,
                );
            }
        }
    }
    fn rect(&mut self, x: f32, y: f32, w: f32, h: f32, fill: Rgb, alpha: f32) {
        if let Some(r) = Rect::from_xywh(x, y, w, h) {
            self.pm.fill_rect(r, &raster::paint(fill, alpha), Transform::identity(), None);
        }
    }
    fn text(&mut self, s: &str, at: (f32, f32), size: f32, anchor: Anchor, color: Rgb, vertical: bool) {
        raster::draw_text_dir(&mut self.pm, s, size, at, anchor, color, 1.0, vertical);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_numbers() {
        let (t, d) = ticks(-0.43, 1.27, 6);
        assert_eq!(d, 1);
        assert_eq!(t, [0.0, 0.5, 1.0]);
        assert_eq!(fmt_tick(-0.0, 1), "0.0");
        assert_eq!(fmt_tick(-0.5, 1), "−0.5");
        assert!((round_up_to_tick(0.73) - 0.8).abs() < 1e-12);
        assert!((round_up_to_tick(0.4) - 0.4).abs() < 1e-12);
    }

    #[test]
    fn diverging_scale_ends() {
        assert_eq!(diverging(-1.0), [0x21, 0x66, 0xac]);
        assert_eq!(diverging(0.0), [0xf7, 0xf7, 0xf7]);
        assert_eq!(diverging(1.0), [0xb2, 0x18, 0x2b]);
        assert_eq!(diverging(f64::NAN), [0xf7, 0xf7, 0xf7]);
    }

    #[test]
    fn runs_split_at_gaps() {
        let v = [1.0, f64::NAN, 2.0, 3.0, f64::NAN];
        let r = runs(&v, |x| x.is_finite());
        assert_eq!(r.len(), 2);
        assert_eq!(r[1], &[2.0, 3.0]);
    }

    #[test]
    fn empty_plot_is_finite_svg() {
        let p = Plot {
            title: "t & <x>".into(),
            subtitle: String::new(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series {
                name: "nan".into(),
                color: [0, 0, 0],
                kind: SeriesKind::Points { points: vec![[f64::NAN, 1.0]], colors: None },
                in_legend: true,
            }],
            h_lines: vec![f64::NAN],
            v_lines: vec![],
            color_bar: None,
        };
        let svg = p.to_svg();
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
        assert!(svg.contains("t &amp; &lt;x&gt;"));
        assert!(!p.to_png(200, 100).is_empty());
        assert!(p.to_png(0, 100).is_empty());
    }
}
