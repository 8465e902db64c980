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
use tiny_skia::{
    FillRule, LineCap, LineJoin, Mask, Paint, Path, PathBuilder, Pixmap, Rect, Stroke, StrokeDash, Transform,
};

use crate::error::RenderError;
use crate::scene::{TARGET_BAR_M, TARGET_HALF_M, WALL_THICKNESS_M};
use crate::view::{SessionView, TrialView};

mod camera;
mod colours;
mod options;
mod skin;
mod text;

pub(crate) use camera::*;
pub use camera::{Camera, PanelRect};
pub use colours::*;
pub use options::{ColorBy, GifQuantizer, Layout, RenderOptions};
pub(crate) use skin::*;
pub use skin::{skin_shape, SkinShape};
pub(crate) use text::*;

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
    crate::view::trial_colour(session, opts.color_by, i)
}

/// The colour of block `b` (1-based) in every picture.
pub fn block_color(b: usize) -> Rgb {
    kinanim_skeleton::palette::block_rgb(b)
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
    /// Each panel's clip, for a stage drawn with the frame (side by side, another view).
    masks: Vec<Option<Mask>>,
    /// The stage drawn with each frame in another view than the side.
    stage: Option<crate::scene::Stage>,
}

impl<'a> Renderer<'a> {
    pub fn new(session: &'a SessionView, opts: &RenderOptions) -> Result<Renderer<'a>, RenderError> {
        let (w, h) = (opts.width_px, opts.height_px);
        let mut background = Pixmap::new(w, h).ok_or(RenderError::Size { width: w, height: h, reason: "empty" })?;
        let cameras = Camera::panels(session, opts);
        let colors = (0..session.trials.len()).map(|i| trial_color(session, opts, i)).collect();
        let (k0, n_frames) = alignment(session);
        let masks = if opts.is_side() || opts.layout == Layout::Overlay {
            Vec::new()
        } else {
            cameras
                .iter()
                .map(|c| {
                    let mut m = Mask::new(w, h)?;
                    let r = Rect::from_xywh(c.panel.x, c.panel.y, c.panel.width, c.panel.height)?;
                    m.fill_path(&PathBuilder::from_rect(r), FillRule::Winding, false, Transform::identity());
                    Some(m)
                })
                .collect()
        };
        let r = Renderer {
            session,
            opts: opts.clone(),
            cameras,
            background: background.clone(),
            k0,
            n_frames,
            colors,
            masks,
            stage: (!opts.is_side()).then(|| crate::scene::stage(session)),
        };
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
            if !self.opts.is_side() {
                // Another view: the stage and the labels over it are drawn with each frame (an
                // orbit turns it).
                continue;
            }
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
            self.draw_flight_paths(pm, cam, p, crate::scene::ViewAngle::SIDE, None);
            self.draw_panel_labels(pm, cam, clip);
        }
    }

    /// The scale bar, the legend (an overlay's) and a side-by-side panel's border.
    fn draw_panel_labels(&self, pm: &mut Pixmap, cam: &Camera, clip: Option<Rect>) {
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

    /// The stage seen from `view` (any but the plain side view, which the background holds):
    /// the ground's top (below the floor line when seen level), the wall as the outline of its
    /// box, the target's bar, each trial's faint whole flight path; clipped to the panel.
    fn draw_stage(&self, pm: &mut Pixmap, cam: &Camera, p: usize, view: crate::scene::ViewAngle, mask: Option<&Mask>) {
        let u = cam.unit();
        let panel = cam.panel;
        let pt = |q: [f64; 3]| cam.project(view.project(q));
        let fill = |pm: &mut Pixmap, pts: &[(f32, f32)], c: Rgb, a: f32| {
            if let Some(path) = polygon(pts) {
                pm.fill_path(&path, &paint(c, a), FillRule::Winding, Transform::identity(), mask);
            }
        };
        let Some(stage) = &self.stage else { return };
        let ground = stage.ground;
        let (x0, x1, z0, z1) = (ground.min_m[0], ground.max_m[0], ground.min_m[2], ground.max_m[2]);
        if view.pitch_rad().abs() < 1e-9 {
            let (_, fy) = pt([0.0, 0.0, 0.0]);
            let fy = fy.round();
            if let Some(r) = Rect::from_ltrb(panel.x, fy, panel.x + panel.width, panel.y + panel.height) {
                pm.fill_rect(r, &paint(GROUND_COLOR, 1.0), Transform::identity(), mask);
            }
            let lw = (2.0 * u).round().max(2.0);
            if let Some(r) = Rect::from_ltrb(panel.x, fy - lw / 2.0, panel.x + panel.width, fy + lw / 2.0) {
                pm.fill_rect(r, &paint(FLOOR_COLOR, 1.0), Transform::identity(), mask);
            }
        } else {
            let top = [pt([x0, 0.0, z0]), pt([x1, 0.0, z0]), pt([x1, 0.0, z1]), pt([x0, 0.0, z1])];
            fill(pm, &top, GROUND_COLOR, 1.0);
            if let Some(path) = polygon(&top) {
                pm.stroke_path(&path, &paint(FLOOR_COLOR, 1.0), &stroke(1.5 * u), Transform::identity(), mask);
            }
        }
        if let Some(w) = &stage.wall {
            let mut corners = Vec::with_capacity(8);
            for x in [w.min_m[0], w.max_m[0]] {
                for y in [w.min_m[1], w.max_m[1]] {
                    for z in [w.min_m[2], w.max_m[2]] {
                        corners.push(pt([x, y, z]));
                    }
                }
            }
            let hull = convex_hull(&corners);
            fill(pm, &hull, WALL_COLOR, 1.0);
            if let Some(path) = polygon(&hull) {
                pm.stroke_path(&path, &paint(WALL_EDGE_COLOR, 1.0), &stroke(1.0 * u), Transform::identity(), mask);
            }
        }
        if let Some(t) = &stage.target {
            let h = TARGET_HALF_M;
            let c = t.centre_m;
            let a = pt([c[0] - h * t.along[0], c[1] - h * t.along[1], c[2] - h * t.along[2]]);
            let b = pt([c[0] + h * t.along[0], c[1] + h * t.along[1], c[2] + h * t.along[2]]);
            let bw = ((TARGET_BAR_M * cam.scale_px_per_m) as f32).max(3.0 * u);
            if let Some(path) = polyline(&[a, b]) {
                let mut st = stroke(bw);
                st.line_cap = LineCap::Butt;
                pm.stroke_path(&path, &paint(TARGET_COLOR, 1.0), &st, Transform::identity(), mask);
            }
            fill_circle(pm, pt(c), 2.2 * u, MARKER_COLOR, 1.0);
        }
        self.draw_flight_paths(pm, cam, p, view, mask);
    }

    /// Each trial's whole flight path from its release, faint, seen from `view`.
    fn draw_flight_paths(
        &self,
        pm: &mut Pixmap,
        cam: &Camera,
        p: usize,
        view: crate::scene::ViewAngle,
        mask: Option<&Mask>,
    ) {
        if !self.opts.show_flight_path {
            return;
        }
        let u = cam.unit();
        for t in self.panel_trials(p) {
            let trial = &self.session.trials[t];
            let (Some(ball), Some(rel)) = (&trial.character.ball_m, &trial.release) else { continue };
            let pts: Vec<(f32, f32)> =
                ball.iter().skip(rel.index).filter_map(|b| cam.project_pt(view.project(*b))).collect();
            // One trial: the ball's colour, dashed; an overlay: the trial's colour, thin.
            let (c, a, s) = if self.multi() {
                (self.colors[t], 0.4, stroke(0.9 * u))
            } else {
                let mut s = stroke(1.2 * u);
                s.dash = StrokeDash::new(vec![4.0 * u, 3.0 * u], 0.0);
                (BALL_COLOR, 0.45, s)
            };
            if let Some(path) = polyline(&pts) {
                pm.stroke_path(&path, &paint(c, a), &s, Transform::identity(), mask);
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
                let thick = (WALL_THICKNESS_M as f32 * s).max(4.0 * u);
                if let Some(r) = Rect::from_ltrb(x, panel.y, x + thick, fy) {
                    pm.fill_rect(r, &paint(WALL_COLOR, 1.0), Transform::identity(), None);
                }
                if let Some(r) = Rect::from_ltrb(x - 0.75 * u, panel.y, x + 0.75 * u, fy) {
                    pm.fill_rect(r, &paint(WALL_EDGE_COLOR, 1.0), Transform::identity(), None);
                }
                // The target's extent (±15 cm) as a bar on the face, its centre a tick and a dot.
                let half = (TARGET_HALF_M as f32 * s).max(6.0 * u);
                let bw = (TARGET_BAR_M as f32 * s).max(3.0 * u);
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
                let half = (TARGET_HALF_M as f32 * s).max(6.0 * u);
                let bh = (TARGET_BAR_M as f32 * s).max(3.0 * u);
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
        // The scene's figures (`scene::figure`: the pose, or over a gap the markers there are),
        // once per frame for every panel, seen from this frame's view.
        let view = self.opts.view_at(k, self.n_frames);
        let figures: Vec<crate::scene::Figure> =
            (0..n).map(|t| crate::scene::figure(&self.session.trials[t], frames[t])).collect();
        for (p, cam) in self.cameras.iter().enumerate() {
            let u = cam.unit();
            if !self.opts.is_side() {
                let mask = self.masks.get(p).and_then(Option::as_ref);
                self.draw_stage(pm, cam, p, view, mask);
                let panel = cam.panel;
                self.draw_panel_labels(pm, cam, Rect::from_xywh(panel.x, panel.y, panel.width, panel.height));
            }
            // A trial without frames has nothing to draw.
            let range: Vec<usize> = self.panel_trials(p).filter(|&t| self.session.trials[t].n_frames() > 0).collect();
            if self.opts.show_skin {
                for &t in &range {
                    let trial = &self.session.trials[t];
                    let fig = &figures[t];
                    if !fig.skin {
                        continue;
                    }
                    let joints: Vec<[f64; 2]> = fig.points_m.iter().flatten().map(|p| view.project(*p)).collect();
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
                let pts: Vec<Option<(f32, f32)>> =
                    figures[t].points_m.iter().map(|p| p.and_then(|p| cam.project_pt(view.project(p)))).collect();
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
                        if let Some(c) = m.get(f).and_then(|q| cam.project_pt(view.project(*q))) {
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
                            if let Some(c) = cam.project_pt(view.project(*b)) {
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
                if let Some(c) = cam.project_pt(view.project(*b)) {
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
