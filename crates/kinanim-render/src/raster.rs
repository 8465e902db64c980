//! Anti-aliased frames of the animation (tiny-skia), one trial or several.
//!
//! A frame, back to front: the sky, the ground below the floor line (y = 0), the target (a wall
//! at x = target x with the target's extent and centre marked on its face, or a mark on the
//! floor), each trial's faint whole flight path, the bodies as skinned silhouettes
//! (semi-transparent, round-capped tapered capsules along the segments), the stick figures
//! (thin lines, joint dots) with marker dots, the ball's path so far (one dot per frame), the
//! balls (opaque orange), then the frame/time label, a scale bar and a legend.
//!
//! The camera looks from +z: lab x to the right, lab y up (pixel y down), the same scale in x
//! and y, fitting every trial's joints, markers and ball positions over all frames plus the
//! target and the floor, with a margin. Line widths and fonts scale with the picture's height
//! (the sizes are in pixels at 360 px high).
//!
//! Several trials share one time line aligned at release: output frame k shows trial t's frame
//! `release_t + (k − K0)`, where K0 is the largest release index, held at the trial's first or
//! last frame outside it (see [`trial_frame`]). [`Layout::Overlay`] draws them over each other,
//! one colour per trial or per block ([`ColorBy`], a fixed categorical palette without the ball's
//! orange); [`Layout::SideBySide`] gives each its own panel in a grid, at one common scale.

use std::sync::OnceLock;

use ab_glyph::{Font as _, FontRef, OutlineCurve};
use tiny_skia::{FillRule, LineCap, LineJoin, Paint, Path, PathBuilder, Pixmap, Rect, Stroke, StrokeDash, Transform};

use crate::anim::{GifQuantizer, RenderError};
use crate::view::{SessionView, TrialView};

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// The ball: opaque, the same in every trial.
pub const BALL_COLOR: Rgb = [0xff, 0x7f, 0x0e];
/// The ball's outline.
pub const BALL_EDGE_COLOR: Rgb = [0x9a, 0x45, 0x00];
/// The sky (the background above the floor).
pub const SKY_COLOR: Rgb = [0xee, 0xf3, 0xf8];
/// The ground below the floor line.
pub const GROUND_COLOR: Rgb = [0xe4, 0xdf, 0xd3];
/// The floor line, y = 0.
pub const FLOOR_COLOR: Rgb = [0x55, 0x4e, 0x44];
/// The target's wall.
pub const WALL_COLOR: Rgb = [0xcc, 0xc5, 0xb8];
/// The wall's face, the plane the ball crosses.
pub const WALL_EDGE_COLOR: Rgb = [0x7c, 0x72, 0x64];
/// The target's extent and centre.
pub const TARGET_COLOR: Rgb = [0xb0, 0x10, 0x30];
/// Labels and the scale bar.
pub const TEXT_COLOR: Rgb = [0x22, 0x22, 0x22];
/// Marker dots' fill.
pub const MARKER_COLOR: Rgb = [0xff, 0xff, 0xff];

/// The hues trials and blocks take (see [`kinanim_export::palette`]: one palette for every
/// picture and file).
pub const PALETTE: [Rgb; 9] = kinanim_export::palette::HUES;

/// The ball's radius in the picture, metres (at least 4 px at 360 px high).
pub const BALL_RADIUS_M: f64 = 0.035;

/// How several trials share the picture.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Layout {
    /// All trials in one scene, aligned at release.
    #[default]
    Overlay,
    /// One panel per trial in a grid, aligned at release, at one common scale.
    SideBySide,
}

/// What picks a trial's colour.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ColorBy {
    /// Trial k gets `kinanim_export::palette::trial_rgb(k)` (27 distinct colours).
    #[default]
    Trial,
    /// A trial of block b gets `PALETTE[(b − 1) % 9]`.
    Block,
}

/// What to draw and how big.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOptions {
    pub width_px: u32,
    pub height_px: u32,
    pub layout: Layout,
    pub color_by: ColorBy,
    /// Dots at the model's markers.
    pub show_markers: bool,
    /// The ball's whole path faintly, and its path so far as one dot per frame.
    pub show_flight_path: bool,
    /// The skinned silhouette under the stick figure.
    pub show_skin: bool,
    /// The frame/time label, the scale bar and the legend.
    pub show_labels: bool,
    /// How GIF frames get their 256 colours.
    pub gif_quantizer: GifQuantizer,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            width_px: 640,
            height_px: 360,
            layout: Layout::Overlay,
            color_by: ColorBy::Trial,
            show_markers: true,
            show_flight_path: true,
            show_skin: true,
            show_labels: true,
            gif_quantizer: GifQuantizer::default(),
        }
    }
}

/// A rectangle of the picture, pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PanelRect {
    pub x: f32,
    pub y: f32,
    pub width: f32,
    pub height: f32,
}

/// Lab metres (x, y) to pixels of one panel: `px = origin_x + s·x`, `py = origin_y − s·y`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub scale_px_per_m: f64,
    /// The pixel of the lab origin.
    pub origin_px: [f64; 2],
    /// The panel this camera draws in (the whole picture for an overlay).
    pub panel: PanelRect,
}

impl Camera {
    /// The camera of the first panel (the only one of an overlay).
    pub fn new(session: &SessionView, opts: &RenderOptions) -> Camera {
        let panels = Camera::panels(session, opts);
        match panels.first() {
            Some(c) => *c,
            None => fit(scene_bounds(session), full_panel(opts), &Insets::for_panel(opts.height_px as f32)).0,
        }
    }

    /// One camera per panel: one for an overlay, one per trial side by side (row by row).
    pub fn panels(session: &SessionView, opts: &RenderOptions) -> Vec<Camera> {
        let bounds = scene_bounds(session);
        let full = full_panel(opts);
        match opts.layout {
            Layout::Overlay => vec![fit(bounds, full, &Insets::for_panel(full.height)).0],
            Layout::SideBySide => {
                let n = session.trials.len().max(1);
                let (cols, rows) = grid(n, full, bounds);
                let (pw, ph) = (full.width / cols as f32, full.height / rows as f32);
                let insets = Insets::for_panel(ph);
                (0..n)
                    .map(|i| {
                        let (c, r) = (i % cols, i / cols);
                        let panel = PanelRect { x: c as f32 * pw, y: r as f32 * ph, width: pw, height: ph };
                        fit(bounds, panel, &insets).0
                    })
                    .collect()
            }
        }
    }

    /// The pixel (x right, y down) of a lab point (metres, y up).
    pub fn project(&self, p: [f64; 2]) -> (f32, f32) {
        (
            (self.origin_px[0] + self.scale_px_per_m * p[0]) as f32,
            (self.origin_px[1] - self.scale_px_per_m * p[1]) as f32,
        )
    }

    fn project_pt(&self, p: [f64; 2]) -> Option<(f32, f32)> {
        if p[0].is_finite() && p[1].is_finite() {
            Some(self.project(p))
        } else {
            None
        }
    }

    /// Sizes in this panel: 1.0 at 360 px high.
    fn unit(&self) -> f32 {
        (self.panel.height / 360.0).max(0.35)
    }
}

fn full_panel(opts: &RenderOptions) -> PanelRect {
    PanelRect { x: 0.0, y: 0.0, width: opts.width_px as f32, height: opts.height_px as f32 }
}

/// Pixels kept free around the scene: the label on top, the scale bar and legend below.
struct Insets {
    top: f32,
    bottom: f32,
    side: f32,
}

impl Insets {
    fn for_panel(height: f32) -> Insets {
        let font = font_px(height);
        Insets { top: font * 1.9, bottom: font * 2.3, side: font * 0.8 }
    }
}

/// The label font size in a panel `height` px high: 13 px at 360 px, never under 9 px.
fn font_px(height: f32) -> f32 {
    (13.0 * height / 360.0).max(9.0)
}

/// Lab bounds: x min, x max, y min, y max.
#[derive(Clone, Copy, Debug)]
struct Bounds([f64; 4]);

impl Bounds {
    fn add(&mut self, p: [f64; 2]) {
        if p[0].is_finite() && p[1].is_finite() {
            let b = &mut self.0;
            b[0] = b[0].min(p[0]);
            b[1] = b[1].max(p[0]);
            b[2] = b[2].min(p[1]);
            b[3] = b[3].max(p[1]);
        }
    }
}

/// The head drawn on top of a trunk: its centre this far along the trunk beyond the shoulder,
/// and its radius, metres.
const HEAD_OFFSET_M: f64 = 0.24;
const HEAD_RADIUS_M: f64 = 0.11;

/// Everything any frame may draw, over all trials and frames, plus the target and the floor.
fn scene_bounds(session: &SessionView) -> Bounds {
    let mut b = Bounds([f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY]);
    match &session.target {
        Some(t) if t.plane == kinanim_ball::TargetPlane::Vertical => {
            b.add([t.x_m, t.y_m + 0.3]);
            b.add([t.x_m + 0.1, 0.0]);
        }
        Some(t) => {
            b.add([t.x_m - 0.3, t.y_m]);
            b.add([t.x_m + 0.3, t.y_m + 0.1]);
        }
        None => {}
    }
    for trial in &session.trials {
        for f in 0..trial.n_frames() {
            let joints = trial.joints_at(f);
            for p in &joints {
                b.add(*p);
            }
            if let Some((c, _)) = head(trial, &joints) {
                b.add([c[0] - HEAD_RADIUS_M, c[1] + HEAD_RADIUS_M]);
                b.add([c[0] + HEAD_RADIUS_M, c[1] + HEAD_RADIUS_M]);
            }
        }
        if let Some(ball) = &trial.character.ball_m {
            for p in ball {
                b.add([p[0], p[1]]);
            }
        }
        for (_, pts) in &trial.character.markers_m {
            for p in pts {
                b.add([p[0], p[1]]);
            }
        }
    }
    let mut r = b.0;
    if !r.iter().all(|v| v.is_finite()) {
        r = [-1.0, 6.0, 0.0, 2.0];
    }
    // The floor in view with a strip of ground; at least 1 m each way.
    r[2] = r[2].min(0.0);
    r[3] = r[3].max(0.0);
    for (lo, hi) in [(0, 1), (2, 3)] {
        let d = r[hi] - r[lo];
        if d < 1.0 {
            r[lo] -= (1.0 - d) / 2.0;
            r[hi] += (1.0 - d) / 2.0;
        }
    }
    let margin = 0.04 * (r[1] - r[0]).max(r[3] - r[2]);
    Bounds([r[0] - margin, r[1] + margin, r[2] - 0.03, r[3] + margin])
}

/// The camera fitting `bounds` into `panel` less the insets, centred; and its scale.
fn fit(bounds: Bounds, panel: PanelRect, insets: &Insets) -> (Camera, f64) {
    let [x0, x1, y0, y1] = bounds.0;
    let (dx, dy) = ((x1 - x0).max(1e-6), (y1 - y0).max(1e-6));
    let aw = (panel.width - 2.0 * insets.side).max(1.0) as f64;
    let ah = (panel.height - insets.top - insets.bottom).max(1.0) as f64;
    let s = (aw / dx).min(ah / dy);
    let ox = panel.x as f64 + insets.side as f64 + (aw - s * dx) / 2.0 - s * x0;
    let oy = panel.y as f64 + insets.top as f64 + (ah - s * dy) / 2.0 + s * y1;
    (Camera { scale_px_per_m: s, origin_px: [ox, oy], panel }, s)
}

/// Columns and rows for `n` panels: the grid giving the largest common scale.
fn grid(n: usize, full: PanelRect, bounds: Bounds) -> (usize, usize) {
    let mut best = (n, 1, f64::NEG_INFINITY);
    for cols in 1..=n {
        let rows = n.div_ceil(cols);
        let panel = PanelRect { x: 0.0, y: 0.0, width: full.width / cols as f32, height: full.height / rows as f32 };
        let (_, s) = fit(bounds, panel, &Insets::for_panel(panel.height));
        if s > best.2 {
            best = (cols, rows, s);
        }
    }
    (best.0, best.1)
}

/// The release index of a trial (0 without a release), within its frames.
fn release_of(trial: &TrialView) -> usize {
    trial.release.as_ref().map_or(0, |r| r.index).min(trial.n_frames().saturating_sub(1))
}

/// K0, the output frame of the release, and the number of output frames.
fn alignment(session: &SessionView) -> (usize, usize) {
    let k0 = session.trials.iter().map(release_of).max().unwrap_or(0);
    let after = session.trials.iter().filter(|t| t.n_frames() > 0).map(|t| t.n_frames() - 1 - release_of(t)).max();
    match after {
        Some(a) => (k0, k0 + a + 1),
        None => (0, 0),
    }
}

/// The number of frames of the animation: from the earliest start to the latest end of the
/// trials aligned at release.
pub fn frame_count(session: &SessionView, _opts: &RenderOptions) -> usize {
    alignment(session).1
}

/// The trial's own frame index shown at output frame `k`: `release + (k − K0)`, held at its
/// first or last frame outside its range.
pub fn trial_frame(session: &SessionView, trial: usize, k: usize) -> usize {
    let (k0, _) = alignment(session);
    let Some(t) = session.trials.get(trial) else { return 0 };
    let f = release_of(t) as i64 + k as i64 - k0 as i64;
    f.clamp(0, t.n_frames().saturating_sub(1) as i64) as usize
}

/// Whether joint `j`'s marker has a sample at frame `f` (true where the character carries no
/// marker tracks).
fn marker_present(trial: &TrialView, j: usize, f: usize) -> bool {
    match trial.character.markers_m.get(j) {
        Some((_, m)) => m.get(f).is_some_and(|p| p[0].is_finite() && p[1].is_finite()),
        None => true,
    }
}

/// The output frame that shows trial `trial`'s own frame index `frame` (the inverse of
/// [`trial_frame`] inside the trial's range).
pub fn output_frame(session: &SessionView, trial: usize, frame: usize) -> usize {
    let (k0, n) = alignment(session);
    let Some(t) = session.trials.get(trial) else { return 0 };
    let k = frame as i64 - release_of(t) as i64 + k0 as i64;
    k.clamp(0, n.saturating_sub(1) as i64) as usize
}

/// The animation's frame rate: the first trial's (30 frames/s when it has none).
pub fn fps(session: &SessionView) -> f64 {
    session.trials.first().map(|t| t.sample_rate_hz).filter(|r| r.is_finite() && *r > 0.0).unwrap_or(30.0)
}

/// The colour of trial `i` under `opts.color_by`.
pub fn trial_color(session: &SessionView, opts: &RenderOptions, i: usize) -> Rgb {
    match opts.color_by {
        ColorBy::Trial => kinanim_export::palette::trial_rgb(i),
        ColorBy::Block => {
            let b = session.trials.get(i).map_or(1, |t| t.block.max(1));
            block_color(b)
        }
    }
}

/// The colour of block `b` (1-based) in every picture.
pub fn block_color(b: usize) -> Rgb {
    kinanim_export::palette::block_rgb(b)
}

/// Renders frame `frame` (0-based, of [`frame_count`]) of the session.
pub fn render_frame(session: &SessionView, frame: usize, opts: &RenderOptions) -> Result<Pixmap, RenderError> {
    Renderer::new(session, opts)?.render(frame)
}

/// Renders the frames of one session: the cameras and the static background are made once.
pub struct Renderer<'a> {
    session: &'a SessionView,
    opts: RenderOptions,
    cameras: Vec<Camera>,
    background: Pixmap,
    k0: usize,
    n_frames: usize,
    colors: Vec<Rgb>,
}

impl<'a> Renderer<'a> {
    pub fn new(session: &'a SessionView, opts: &RenderOptions) -> Result<Renderer<'a>, RenderError> {
        let (w, h) = (opts.width_px, opts.height_px);
        let mut background = Pixmap::new(w, h).ok_or(RenderError::Size { width: w, height: h, reason: "empty" })?;
        let cameras = Camera::panels(session, opts);
        let colors = (0..session.trials.len()).map(|i| trial_color(session, opts, i)).collect();
        let (k0, n_frames) = alignment(session);
        let r = Renderer { session, opts: opts.clone(), cameras, background: background.clone(), k0, n_frames, colors };
        r.draw_background(&mut background);
        Ok(Renderer { background, ..r })
    }

    pub fn frame_count(&self) -> usize {
        self.n_frames
    }

    pub fn width(&self) -> u32 {
        self.background.width()
    }

    pub fn height(&self) -> u32 {
        self.background.height()
    }

    /// The camera of panel `i` (the overlay's only one is 0).
    pub fn camera(&self, panel: usize) -> Option<&Camera> {
        self.cameras.get(panel)
    }

    /// Frame `k` in a new pixmap.
    pub fn render(&self, k: usize) -> Result<Pixmap, RenderError> {
        let mut pm = self.background.clone();
        self.draw_frame(&mut pm, k);
        Ok(pm)
    }

    /// Frame `k` into `pm`, which must be this renderer's size (else it is left unchanged).
    pub fn render_into(&self, k: usize, pm: &mut Pixmap) {
        if pm.width() != self.width() || pm.height() != self.height() {
            return;
        }
        pm.data_mut().copy_from_slice(self.background.data());
        self.draw_frame(pm, k);
    }

    /// The trials drawn in panel `p`: all of them in an overlay, trial p side by side.
    fn panel_trials(&self, p: usize) -> std::ops::Range<usize> {
        match self.opts.layout {
            Layout::Overlay => 0..self.session.trials.len(),
            Layout::SideBySide => p.min(self.session.trials.len())..(p + 1).min(self.session.trials.len()),
        }
    }

    fn draw_background(&self, pm: &mut Pixmap) {
        pm.fill(color(SKY_COLOR, 1.0));
        for (p, cam) in self.cameras.iter().enumerate() {
            let u = cam.unit();
            let panel = cam.panel;
            let clip = Rect::from_xywh(panel.x, panel.y, panel.width, panel.height);
            // The ground and the floor line, snapped to whole pixels.
            let (_, fy) = cam.project([0.0, 0.0]);
            let lw = (2.0 * u).round().max(2.0);
            let fy = fy.round();
            if let Some(r) = Rect::from_ltrb(panel.x, fy, panel.x + panel.width, panel.y + panel.height) {
                pm.fill_rect(r, &paint(GROUND_COLOR, 1.0), Transform::identity(), None);
            }
            if let Some(r) = Rect::from_ltrb(panel.x, fy - lw / 2.0, panel.x + panel.width, fy + lw / 2.0) {
                pm.fill_rect(r, &paint(FLOOR_COLOR, 1.0), Transform::identity(), None);
            }
            self.draw_target(pm, cam);
            if self.opts.show_flight_path {
                for t in self.panel_trials(p) {
                    let trial = &self.session.trials[t];
                    let (Some(ball), Some(rel)) = (&trial.character.ball_m, &trial.release) else { continue };
                    let pts: Vec<(f32, f32)> =
                        ball.iter().skip(rel.index).filter_map(|b| cam.project_pt([b[0], b[1]])).collect();
                    // One trial: the ball's colour, dashed; an overlay: the trial's colour, thin.
                    let (c, a, s) = if self.multi() {
                        (self.colors[t], 0.4, stroke(0.9 * u))
                    } else {
                        let mut s = stroke(1.2 * u);
                        s.dash = StrokeDash::new(vec![4.0 * u, 3.0 * u], 0.0);
                        (BALL_COLOR, 0.45, s)
                    };
                    if let Some(path) = polyline(&pts) {
                        pm.stroke_path(&path, &paint(c, a), &s, Transform::identity(), None);
                    }
                }
            }
            if self.opts.show_labels {
                self.draw_scale_bar(pm, cam);
                if self.opts.layout == Layout::Overlay {
                    self.draw_legend(pm, cam);
                }
            }
            if self.opts.layout == Layout::SideBySide {
                if let Some(path) = clip.map(PathBuilder::from_rect) {
                    let s = stroke(1.0);
                    pm.stroke_path(&path, &paint(WALL_EDGE_COLOR, 0.8), &s, Transform::identity(), None);
                }
            }
        }
    }

    fn draw_target(&self, pm: &mut Pixmap, cam: &Camera) {
        let Some(t) = &self.session.target else { return };
        let u = cam.unit();
        let s = cam.scale_px_per_m as f32;
        let panel = cam.panel;
        match t.plane {
            kinanim_ball::TargetPlane::Vertical => {
                let (x, fy) = cam.project([t.x_m, 0.0]);
                let (_, cy) = cam.project([t.x_m, t.y_m]);
                let thick = (0.08 * s).max(4.0 * u);
                if let Some(r) = Rect::from_ltrb(x, panel.y, x + thick, fy) {
                    pm.fill_rect(r, &paint(WALL_COLOR, 1.0), Transform::identity(), None);
                }
                if let Some(r) = Rect::from_ltrb(x - 0.75 * u, panel.y, x + 0.75 * u, fy) {
                    pm.fill_rect(r, &paint(WALL_EDGE_COLOR, 1.0), Transform::identity(), None);
                }
                // The target's extent (±15 cm) as a bar on the face, its centre a tick and a dot.
                let half = (0.15 * s).max(6.0 * u);
                let bw = (0.035 * s).max(3.0 * u);
                if let Some(r) = Rect::from_ltrb(x - bw / 2.0, cy - half, x + bw / 2.0, cy + half) {
                    pm.fill_rect(r, &paint(TARGET_COLOR, 1.0), Transform::identity(), None);
                }
                if let Some(path) = polyline(&[(x - 7.0 * u, cy), (x + thick, cy)]) {
                    pm.stroke_path(&path, &paint(TARGET_COLOR, 1.0), &stroke(1.5 * u), Transform::identity(), None);
                }
                fill_circle(pm, (x, cy), 2.2 * u, MARKER_COLOR, 1.0);
            }
            kinanim_ball::TargetPlane::Horizontal => {
                let (x, y) = cam.project([t.x_m, t.y_m]);
                let (_, fy) = cam.project([t.x_m, 0.0]);
                if (fy - y).abs() > 1.0 {
                    if let Some(path) = polyline(&[(x, y), (x, fy)]) {
                        let st = stroke(1.5 * u);
                        pm.stroke_path(&path, &paint(WALL_EDGE_COLOR, 1.0), &st, Transform::identity(), None);
                    }
                }
                let half = (0.15 * s).max(6.0 * u);
                let bh = (0.035 * s).max(3.0 * u);
                if let Some(r) = Rect::from_ltrb(x - half, y - bh, x + half, y) {
                    pm.fill_rect(r, &paint(TARGET_COLOR, 1.0), Transform::identity(), None);
                }
                if let Some(path) = polyline(&[(x, y - bh - 6.0 * u), (x, y)]) {
                    pm.stroke_path(&path, &paint(TARGET_COLOR, 1.0), &stroke(1.5 * u), Transform::identity(), None);
                }
            }
        }
    }

    fn draw_scale_bar(&self, pm: &mut Pixmap, cam: &Camera) {
        let u = cam.unit();
        let font = font_px(cam.panel.height);
        let s = cam.scale_px_per_m;
        let max_px = 0.22 * cam.panel.width as f64;
        let len = [10.0, 5.0, 2.0, 1.0, 0.5, 0.2, 0.1, 0.05].into_iter().find(|l| l * s <= max_px).unwrap_or(0.05);
        let x0 = cam.panel.x + font;
        let y = cam.panel.y + cam.panel.height - font * 0.8;
        let x1 = x0 + (len * s) as f32;
        let tick = 4.0 * u;
        let mut pb = PathBuilder::new();
        pb.move_to(x0, y - tick);
        pb.line_to(x0, y);
        pb.line_to(x1, y);
        pb.line_to(x1, y - tick);
        if let Some(path) = pb.finish() {
            let mut st = stroke(1.5 * u);
            st.line_cap = LineCap::Butt;
            st.line_join = LineJoin::Miter;
            pm.stroke_path(&path, &paint(TEXT_COLOR, 1.0), &st, Transform::identity(), None);
        }
        let label = if len >= 1.0 { format!("{len} m") } else { format!("{} cm", (len * 100.0).round()) };
        draw_text(pm, &label, font, (x1 + font * 0.4, y), Anchor::Start, TEXT_COLOR, 1.0);
    }

    /// The legend, along the bottom at the right: the trial (one trial), the blocks (colour by
    /// block), the trials' names (colour by trial, when they fit) or their number.
    fn draw_legend(&self, pm: &mut Pixmap, cam: &Camera) {
        let font = font_px(cam.panel.height);
        let trials = &self.session.trials;
        let entries: Vec<(Option<Rgb>, String)> = if trials.len() == 1 {
            // A block means something in a session of throws; one trial of a walk has none.
            let throws = self.session.target.is_some() || trials[0].release.is_some();
            let label = if throws {
                format!("{} · block {}", trials[0].character.name, trials[0].block)
            } else {
                trials[0].character.name.clone()
            };
            vec![(Some(self.colors[0]), label)]
        } else {
            match self.opts.color_by {
                ColorBy::Block => {
                    let mut blocks: Vec<usize> = trials.iter().map(|t| t.block.max(1)).collect();
                    blocks.sort_unstable();
                    blocks.dedup();
                    blocks.into_iter().map(|b| (Some(block_color(b)), format!("block {b}"))).collect()
                }
                ColorBy::Trial => {
                    trials.iter().zip(&self.colors).map(|(t, c)| (Some(*c), t.character.name.clone())).collect()
                }
            }
        };
        let sw = font * 0.8;
        let gap = font * 0.9;
        let width = |e: &[(Option<Rgb>, String)]| -> f32 {
            e.iter().map(|(c, s)| text_width(s, font) + if c.is_some() { sw + font * 0.3 } else { 0.0 } + gap).sum()
        };
        let room = cam.panel.width * 0.62;
        let entries = if width(&entries) <= room || trials.is_empty() {
            entries
        } else {
            let what = if self.opts.color_by == ColorBy::Block { "colour by block" } else { "colour by trial" };
            vec![(None, format!("{} trials, {what}", trials.len()))]
        };
        let y = cam.panel.y + cam.panel.height - font * 0.8;
        let mut x = cam.panel.x + cam.panel.width - width(&entries) - font * 0.3;
        for (c, label) in &entries {
            if let Some(c) = c {
                if let Some(r) = Rect::from_xywh(x, y - sw, sw, sw) {
                    pm.fill_rect(r, &paint(*c, 1.0), Transform::identity(), None);
                }
                x += sw + font * 0.3;
            }
            x += draw_text(pm, label, font, (x, y), Anchor::Start, TEXT_COLOR, 1.0) + gap;
        }
    }

    /// Several trials in one scene.
    fn multi(&self) -> bool {
        self.session.trials.len() > 1 && self.opts.layout == Layout::Overlay
    }

    fn draw_frame(&self, pm: &mut Pixmap, k: usize) {
        let n = self.session.trials.len();
        let multi = self.multi();
        // An overlay: fainter skins, sticks in the trials' own colours, smaller markers.
        let (skin_alpha, stick_alpha, stick_w, marker_r) =
            if multi { (0.16, 0.8, 1.3, 1.8) } else { (0.42, 0.95, 1.6, 2.6) };
        let frames: Vec<usize> = (0..n).map(|t| self.trial_frame(t, k)).collect();
        for (p, cam) in self.cameras.iter().enumerate() {
            let u = cam.unit();
            // A trial without frames has nothing to draw.
            let range: Vec<usize> = self.panel_trials(p).filter(|&t| self.session.trials[t].n_frames() > 0).collect();
            if self.opts.show_skin {
                for &t in &range {
                    let trial = &self.session.trials[t];
                    // No skin over a gap: the body is not where the held pose would put it.
                    if (0..trial.character.skeleton.joints.len()).any(|j| !marker_present(trial, j, frames[t])) {
                        continue;
                    }
                    let joints = trial.joints_at(frames[t]);
                    if let Some(path) = skin_path(cam, trial, &joints) {
                        pm.fill_path(
                            &path,
                            &paint(self.colors[t], skin_alpha),
                            FillRule::Winding,
                            Transform::identity(),
                            None,
                        );
                    }
                }
            }
            for &t in &range {
                let trial = &self.session.trials[t];
                let f = frames[t];
                let dark = if multi { self.colors[t] } else { darker(self.colors[t], 0.55) };
                // Joints whose marker is missing are not drawn, nor the segments at them: a gap
                // is a gap, not the last pose held while the live markers move on.
                // A frame with every marker: the skeleton's pose. A frame with a gap: the markers
                // that are there, where they are (the skeleton's pose is held from the last whole
                // frame and would put them elsewhere).
                let joints = trial.joints_at(f);
                let whole = (0..joints.len()).all(|j| marker_present(trial, j, f));
                let pts: Vec<Option<(f32, f32)>> = joints
                    .iter()
                    .enumerate()
                    .map(|(j, p)| {
                        if whole {
                            cam.project_pt(*p)
                        } else if marker_present(trial, j, f) {
                            let m = trial.character.markers_m[j].1[f];
                            cam.project_pt([m[0], m[1]])
                        } else {
                            None
                        }
                    })
                    .collect();
                for w in pts.windows(2) {
                    if let [Some(a), Some(b)] = w {
                        if let Some(path) = polyline(&[*a, *b]) {
                            let st = stroke(stick_w * u);
                            pm.stroke_path(&path, &paint(dark, stick_alpha), &st, Transform::identity(), None);
                        }
                    }
                }
                for p in pts.iter().flatten() {
                    fill_circle(pm, *p, stick_w * 1.25 * u, dark, stick_alpha);
                }
                if self.opts.show_markers {
                    let st = stroke(0.9 * u);
                    for (_, m) in &trial.character.markers_m {
                        if let Some(c) = m.get(f).and_then(|q| cam.project_pt([q[0], q[1]])) {
                            if let Some(path) = circle_path(c, marker_r * u) {
                                pm.fill_path(
                                    &path,
                                    &paint(MARKER_COLOR, 1.0),
                                    FillRule::Winding,
                                    Transform::identity(),
                                    None,
                                );
                                pm.stroke_path(&path, &paint(dark, stick_alpha), &st, Transform::identity(), None);
                            }
                        }
                    }
                }
            }
            if self.opts.show_flight_path {
                for &t in &range {
                    let trial = &self.session.trials[t];
                    let (Some(ball), Some(rel)) = (&trial.character.ball_m, &trial.release) else { continue };
                    let f = frames[t];
                    if f > rel.index {
                        let mut pb = PathBuilder::new();
                        for b in ball.iter().take(f).skip(rel.index + 1) {
                            if let Some(c) = cam.project_pt([b[0], b[1]]) {
                                push_circle(&mut pb, c, 1.5 * u);
                            }
                        }
                        let c = if multi { self.colors[t] } else { BALL_COLOR };
                        if let Some(path) = pb.finish() {
                            pm.fill_path(&path, &paint(c, 0.75), FillRule::Winding, Transform::identity(), None);
                        }
                    }
                }
            }
            for &t in &range {
                let trial = &self.session.trials[t];
                let Some(b) = trial.character.ball_m.as_ref().and_then(|b| b.get(frames[t])) else { continue };
                if let Some(c) = cam.project_pt([b[0], b[1]]) {
                    let r = ((BALL_RADIUS_M * cam.scale_px_per_m) as f32).max(4.0 * u);
                    if let Some(path) = circle_path(c, r) {
                        // Coloured by block, the balls take their block's colour too.
                        let fill = if self.opts.color_by == ColorBy::Block { self.colors[t] } else { BALL_COLOR };
                        pm.fill_path(&path, &paint(fill, 1.0), FillRule::Winding, Transform::identity(), None);
                        let st = stroke((0.8 * u).min(r / 4.0));
                        pm.stroke_path(&path, &paint(BALL_EDGE_COLOR, 1.0), &st, Transform::identity(), None);
                    }
                }
            }
            if self.opts.show_labels {
                self.draw_label(pm, cam, p, k, &frames);
            }
        }
    }

    fn trial_frame(&self, t: usize, k: usize) -> usize {
        let trial = &self.session.trials[t];
        let f = release_of(trial) as i64 + k as i64 - self.k0 as i64;
        f.clamp(0, trial.n_frames().saturating_sub(1) as i64) as usize
    }

    fn draw_label(&self, pm: &mut Pixmap, cam: &Camera, p: usize, k: usize, frames: &[usize]) {
        let font = font_px(cam.panel.height);
        let dt = (k as f64 - self.k0 as f64) / fps(self.session);
        // Without a release (a gait trial, say) the clock runs from the first frame.
        let any_release = self.session.trials.iter().any(|t| t.release.is_some());
        let time = if any_release { format!("t = {:+.3} s from release", dt) } else { format!("t = {dt:.3} s") };
        let text = match (self.opts.layout, self.session.trials.len()) {
            (Layout::SideBySide, _) => match self.session.trials.get(p) {
                Some(t) => format!("{}  frame {}  {}", t.character.name, frames[p] + 1, time),
                None => time,
            },
            (Layout::Overlay, 1) => format!("frame {}/{}  {}", frames[0] + 1, self.session.trials[0].n_frames(), time),
            (Layout::Overlay, _) => format!("frame {}/{}  {}", k + 1, self.n_frames, time),
        };
        let pos = (cam.panel.x + font * 0.8, cam.panel.y + font * 1.4);
        draw_text(pm, &text, font, pos, Anchor::Start, TEXT_COLOR, 1.0);
    }
}

/// The head above arm5's trunk (hip → shoulder, pointing up): centre and radius in metres. Other
/// models get none (a leg chain's "trunk" rib → hip points down: a head there would sit on the
/// knee).
fn head(trial: &TrialView, joints: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    if trial.character.skeleton.name != "arm5" {
        return None;
    }
    let k = trial.character.skeleton.joints.iter().position(|j| j.segment.as_deref() == Some("trunk"))?;
    let (a, b) = (joints.get(k)?, joints.get(k + 1)?);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l = dx.hypot(dy);
    if l.is_nan() || l <= 1e-9 {
        return None;
    }
    Some(([b[0] + dx / l * HEAD_OFFSET_M, b[1] + dy / l * HEAD_OFFSET_M], HEAD_RADIUS_M))
}

/// Half-widths of a segment at its near and far joint, metres: arm5's trunk as drawn before (a
/// torso seen from the side), every other segment by body proportion as the .glb sizes it (a
/// thigh thicker than a shank whatever their lengths), a little wider for the picture.
fn segment_radii(name: Option<&str>, length_m: f64) -> (f64, f64) {
    match name {
        Some("trunk") => (0.13, 0.11),
        other => {
            let (a, b) = kinanim_export::gltf::capsule_radii(other, length_m);
            (1.2 * a, 1.2 * b)
        }
    }
}

/// The silhouette: one path of capsules (a circle at each end and the outer tangents between),
/// all wound the same way so a non-zero fill paints their union once.
fn skin_path(cam: &Camera, trial: &TrialView, joints: &[[f64; 2]]) -> Option<Path> {
    let s = cam.scale_px_per_m;
    let mut pb = PathBuilder::new();
    let mut capsule = |a: [f64; 2], b: [f64; 2], ra: f64, rb: f64| {
        let (Some(pa), Some(pb_)) = (cam.project_pt(a), cam.project_pt(b)) else { return };
        let (ra, rb) = ((ra * s) as f32, (rb * s) as f32);
        push_circle(&mut pb, pa, ra);
        push_circle(&mut pb, pb_, rb);
        let (dx, dy) = (pb_.0 - pa.0, pb_.1 - pa.1);
        let l = dx.hypot(dy);
        if l <= (ra - rb).abs() || l < 1e-3 {
            return;
        }
        let (d, n) = ((dx / l, dy / l), (-dy / l, dx / l));
        let sin = (ra - rb) / l;
        let cos = (1.0 - sin * sin).max(0.0).sqrt();
        let u1 = (n.0 * cos - d.0 * sin, n.1 * cos - d.1 * sin);
        let u2 = (-n.0 * cos - d.0 * sin, -n.1 * cos - d.1 * sin);
        let quad = [
            (pa.0 + ra * u1.0, pa.1 + ra * u1.1),
            (pb_.0 + rb * u1.0, pb_.1 + rb * u1.1),
            (pb_.0 + rb * u2.0, pb_.1 + rb * u2.1),
            (pa.0 + ra * u2.0, pa.1 + ra * u2.1),
        ];
        push_polygon_positive(&mut pb, &quad);
    };
    let names = &trial.character.skeleton.joints;
    for k in 0..joints.len().saturating_sub(1) {
        let (a, b) = (joints[k], joints[k + 1]);
        let length = (b[0] - a[0]).hypot(b[1] - a[1]);
        let (ra, rb) = segment_radii(names.get(k).and_then(|j| j.segment.as_deref()), length);
        capsule(a, b, ra, rb);
    }
    if let Some((c, r)) = head(trial, joints) {
        if let Some(k) = names.iter().position(|j| j.segment.as_deref() == Some("trunk")) {
            if let Some(neck) = joints.get(k + 1) {
                capsule(*neck, c, 0.05, 0.045);
            }
        }
        if let Some(pc) = cam.project_pt(c) {
            push_circle(&mut pb, pc, (r * s) as f32);
        }
    }
    pb.finish()
}

/// A circle of four cubic arcs, wound with a positive shoelace area in pixel coordinates.
fn push_circle(pb: &mut PathBuilder, c: (f32, f32), r: f32) {
    if !(r > 0.0 && c.0.is_finite() && c.1.is_finite()) {
        return;
    }
    let k = 0.552_284_8 * r;
    let (x, y) = c;
    pb.move_to(x + r, y);
    pb.cubic_to(x + r, y + k, x + k, y + r, x, y + r);
    pb.cubic_to(x - k, y + r, x - r, y + k, x - r, y);
    pb.cubic_to(x - r, y - k, x - k, y - r, x, y - r);
    pb.cubic_to(x + k, y - r, x + r, y - k, x + r, y);
    pb.close();
}

fn push_polygon_positive(pb: &mut PathBuilder, pts: &[(f32, f32)]) {
    if pts.len() < 3 || !pts.iter().all(|p| p.0.is_finite() && p.1.is_finite()) {
        return;
    }
    let area: f32 = (0..pts.len())
        .map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum();
    let ordered: Vec<(f32, f32)> = if area >= 0.0 { pts.to_vec() } else { pts.iter().rev().copied().collect() };
    pb.move_to(ordered[0].0, ordered[0].1);
    for p in &ordered[1..] {
        pb.line_to(p.0, p.1);
    }
    pb.close();
}

fn circle_path(c: (f32, f32), r: f32) -> Option<Path> {
    let mut pb = PathBuilder::new();
    push_circle(&mut pb, c, r);
    pb.finish()
}

fn fill_circle(pm: &mut Pixmap, c: (f32, f32), r: f32, rgb: Rgb, alpha: f32) {
    if let Some(path) = circle_path(c, r) {
        pm.fill_path(&path, &paint(rgb, alpha), FillRule::Winding, Transform::identity(), None);
    }
}

/// An open path through the points (none for fewer than two).
pub(crate) fn polyline(pts: &[(f32, f32)]) -> Option<Path> {
    let mut it = pts.iter().filter(|p| p.0.is_finite() && p.1.is_finite());
    let first = it.next()?;
    let mut pb = PathBuilder::new();
    pb.move_to(first.0, first.1);
    for p in it {
        pb.line_to(p.0, p.1);
    }
    pb.finish()
}

pub(crate) fn color(rgb: Rgb, alpha: f32) -> tiny_skia::Color {
    tiny_skia::Color::from_rgba8(rgb[0], rgb[1], rgb[2], (alpha.clamp(0.0, 1.0) * 255.0).round() as u8)
}

pub(crate) fn paint(rgb: Rgb, alpha: f32) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(color(rgb, alpha));
    p.anti_alias = true;
    p
}

pub(crate) fn stroke(width: f32) -> Stroke {
    Stroke { width: width.max(0.1), line_cap: LineCap::Round, line_join: LineJoin::Round, ..Stroke::default() }
}

/// The colour mixed toward black: `f` = 1 keeps it.
pub(crate) fn darker(c: Rgb, f: f32) -> Rgb {
    c.map(|v| (v as f32 * f).round() as u8)
}

// ---------------------------------------------------------------------------------------------
// Text from the embedded DejaVu Sans, as glyph outlines filled by tiny-skia.

static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn font() -> Option<&'static FontRef<'static>> {
    static FONT: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).ok()).as_ref()
}

/// Where a text's anchor point is along its line.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Anchor {
    Start,
    Middle,
    End,
}

fn units_per_em(f: &FontRef<'static>) -> f32 {
    f.units_per_em().filter(|u| *u > 0.0).unwrap_or(2048.0)
}

/// The advance width of `s` at `size_px` (the em size), pixels.
pub(crate) fn text_width(s: &str, size_px: f32) -> f32 {
    let Some(f) = font() else { return 0.6 * size_px * s.chars().count() as f32 };
    let mut w = 0.0;
    let mut prev = None;
    for c in s.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            w += f.kern_unscaled(p, id);
        }
        w += f.h_advance_unscaled(id);
        prev = Some(id);
    }
    w * size_px / units_per_em(f)
}

/// The outline of `s` with its baseline through `at`, reading left to right or (`vertical`)
/// bottom to top.
pub(crate) fn text_path(s: &str, size_px: f32, at: (f32, f32), anchor: Anchor, vertical: bool) -> Option<Path> {
    let f = font()?;
    let scale = size_px / units_per_em(f);
    let width = text_width(s, size_px) / scale;
    let mut pen = match anchor {
        Anchor::Start => 0.0,
        Anchor::Middle => -width / 2.0,
        Anchor::End => -width,
    };
    let mut pb = PathBuilder::new();
    let mut prev = None;
    for c in s.chars() {
        let id = f.glyph_id(c);
        if let Some(p) = prev {
            pen += f.kern_unscaled(p, id);
        }
        if let Some(outline) = f.outline(id) {
            let mut last: Option<(f32, f32)> = None;
            let mut open = false;
            for curve in &outline.curves {
                let start = match curve {
                    OutlineCurve::Line(a, _) | OutlineCurve::Quad(a, _, _) | OutlineCurve::Cubic(a, _, _, _) => *a,
                };
                let start = (start.x + pen, start.y);
                let moved = last.is_none_or(|l| (l.0 - start.0).abs() > 1e-3 || (l.1 - start.1).abs() > 1e-3);
                if moved {
                    if open {
                        pb.close();
                    }
                    pb.move_to(start.0, start.1);
                    open = true;
                }
                match curve {
                    OutlineCurve::Line(_, b) => {
                        pb.line_to(b.x + pen, b.y);
                        last = Some((b.x + pen, b.y));
                    }
                    OutlineCurve::Quad(_, c1, b) => {
                        pb.quad_to(c1.x + pen, c1.y, b.x + pen, b.y);
                        last = Some((b.x + pen, b.y));
                    }
                    OutlineCurve::Cubic(_, c1, c2, b) => {
                        pb.cubic_to(c1.x + pen, c1.y, c2.x + pen, c2.y, b.x + pen, b.y);
                        last = Some((b.x + pen, b.y));
                    }
                }
            }
            if open {
                pb.close();
            }
        }
        pen += f.h_advance_unscaled(id);
        prev = Some(id);
    }
    let path = pb.finish()?;
    // Font units (y up) to pixels.
    let ts = if vertical {
        Transform::from_row(0.0, -scale, -scale, 0.0, at.0, at.1)
    } else {
        Transform::from_row(scale, 0.0, 0.0, -scale, at.0, at.1)
    };
    path.transform(ts)
}

/// Draws `s` and returns its width, pixels.
pub(crate) fn draw_text(
    pm: &mut Pixmap,
    s: &str,
    size_px: f32,
    at: (f32, f32),
    anchor: Anchor,
    rgb: Rgb,
    alpha: f32,
) -> f32 {
    draw_text_dir(pm, s, size_px, at, anchor, rgb, alpha, false)
}

#[allow(clippy::too_many_arguments)]
pub(crate) fn draw_text_dir(
    pm: &mut Pixmap,
    s: &str,
    size_px: f32,
    at: (f32, f32),
    anchor: Anchor,
    rgb: Rgb,
    alpha: f32,
    vertical: bool,
) -> f32 {
    if let Some(path) = text_path(s, size_px, at, anchor, vertical) {
        pm.fill_path(&path, &paint(rgb, alpha), FillRule::Winding, Transform::identity(), None);
    }
    text_width(s, size_px)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_has_width_and_outline() {
        assert!(text_width("frame 1", 13.0) > 30.0);
        assert!(text_path("frame 1", 13.0, (0.0, 20.0), Anchor::Start, false).is_some());
    }

    #[test]
    fn capsule_union_is_painted_once() {
        // Two overlapping circles in one path with a non-zero fill: the overlap is no darker.
        let mut pm = Pixmap::new(40, 20).unwrap();
        let mut pb = PathBuilder::new();
        push_circle(&mut pb, (15.0, 10.0), 8.0);
        push_circle(&mut pb, (25.0, 10.0), 8.0);
        push_polygon_positive(&mut pb, &[(15.0, 2.0), (25.0, 2.0), (25.0, 18.0), (15.0, 18.0)]);
        push_polygon_positive(&mut pb, &[(15.0, 18.0), (25.0, 18.0), (25.0, 2.0), (15.0, 2.0)]);
        let path = pb.finish().unwrap();
        pm.fill_path(&path, &paint([0, 0, 0], 0.5), FillRule::Winding, Transform::identity(), None);
        let a = pm.pixel(12, 10).unwrap().alpha();
        let b = pm.pixel(20, 10).unwrap().alpha();
        assert_eq!(a, b);
    }
}
