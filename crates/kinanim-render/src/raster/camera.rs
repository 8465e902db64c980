//! Lab metres to pixels: panels, the fitted camera, the scene's bounds, the side-by-side grid.
#![allow(unused_imports)]

use super::*;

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
            None => fit(scene_bounds(session, opts), full_panel(opts), &Insets::for_panel(opts.height_px as f32)).0,
        }
    }

    /// One camera per panel: one for an overlay, one per trial side by side (row by row).
    pub fn panels(session: &SessionView, opts: &RenderOptions) -> Vec<Camera> {
        let bounds = scene_bounds(session, opts);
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

    pub(super) fn project_pt(&self, p: [f64; 2]) -> Option<(f32, f32)> {
        if p[0].is_finite() && p[1].is_finite() {
            Some(self.project(p))
        } else {
            None
        }
    }

    /// Sizes in this panel: 1.0 at 360 px high.
    pub(super) fn unit(&self) -> f32 {
        (self.panel.height / 360.0).max(0.35)
    }
}

pub(super) fn full_panel(opts: &RenderOptions) -> PanelRect {
    PanelRect { x: 0.0, y: 0.0, width: opts.width_px as f32, height: opts.height_px as f32 }
}

/// Pixels kept free around the scene: the label on top, the scale bar and legend below.
pub(super) struct Insets {
    top: f32,
    bottom: f32,
    side: f32,
}

impl Insets {
    pub(super) fn for_panel(height: f32) -> Insets {
        let font = font_px(height);
        Insets { top: font * 1.9, bottom: font * 2.3, side: font * 0.8 }
    }
}

/// The label font size in a panel `height` px high: 13 px at 360 px, never under 9 px.
pub(super) fn font_px(height: f32) -> f32 {
    (13.0 * height / 360.0).max(9.0)
}

/// Lab bounds: x min, x max, y min, y max.
#[derive(Clone, Copy, Debug)]
pub(super) struct Bounds([f64; 4]);

impl Bounds {
    pub(super) fn add(&mut self, p: [f64; 2]) {
        if p[0].is_finite() && p[1].is_finite() {
            let b = &mut self.0;
            b[0] = b[0].min(p[0]);
            b[1] = b[1].max(p[0]);
            b[2] = b[2].min(p[1]);
            b[3] = b[3].max(p[1]);
        }
    }
}

/// The views a picture's frames are seen from, for fitting them all: the one view, or along
/// an orbit one every 5° (at most a whole turn's 72: beyond, the views repeat); between two
/// of them an orthographic extent grows by at most 1 − cos 2.5° = 0.1 %, inside the margin.
pub(super) fn fitted_views(opts: &RenderOptions) -> Vec<crate::scene::ViewAngle> {
    if opts.orbit_rad == 0.0 {
        return vec![opts.view];
    }
    let turned = opts.orbit_rad.abs().min(std::f64::consts::TAU);
    let steps = (turned / 5f64.to_radians()).ceil().max(1.0) as usize;
    (0..=steps)
        .filter_map(|j| {
            let yaw = opts.view.yaw_rad() + opts.orbit_rad.signum() * turned * j as f64 / steps as f64;
            crate::scene::ViewAngle::new(yaw, opts.view.pitch_rad())
        })
        .collect()
}

/// Everything any frame may draw, over all trials and frames and every view the frames are
/// seen from, plus the target and the floor (beneath everything, in a view from above).
pub(super) fn scene_bounds(session: &SessionView, opts: &RenderOptions) -> Bounds {
    let mut b = Bounds([f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY]);
    let views = fitted_views(opts);
    let side = opts.is_side();
    let add = |b: &mut Bounds, p: [f64; 3]| {
        for v in &views {
            b.add(v.project(p));
            if !side {
                b.add(v.project([p[0], 0.0, p[2]]));
            }
        }
    };
    match &session.target {
        Some(t) if t.plane == kinanim_ball::TargetPlane::Vertical => {
            add(&mut b, [t.x_m, t.y_m + 0.3, 0.0]);
            add(&mut b, [t.x_m + 0.1, 0.0, 0.0]);
        }
        Some(t) => {
            add(&mut b, [t.x_m - 0.3, t.y_m, 0.0]);
            add(&mut b, [t.x_m + 0.3, t.y_m + 0.1, 0.0]);
        }
        None => {}
    }
    for trial in &session.trials {
        for f in 0..trial.n_frames() {
            let joints = trial.character.skeleton.world_positions(&trial.character.motion, f);
            for p in &joints {
                add(&mut b, *p);
            }
            for v in &views {
                let seen: Vec<[f64; 2]> = joints.iter().map(|p| v.project(*p)).collect();
                if let Some((c, _)) = head(trial, &seen) {
                    b.add([c[0] - HEAD_RADIUS_M, c[1] + HEAD_RADIUS_M]);
                    b.add([c[0] + HEAD_RADIUS_M, c[1] + HEAD_RADIUS_M]);
                }
            }
        }
        if let Some(ball) = &trial.character.ball_m {
            for p in ball {
                add(&mut b, *p);
            }
        }
        for (_, pts) in &trial.character.markers_m {
            for p in pts {
                add(&mut b, *p);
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
pub(super) fn fit(bounds: Bounds, panel: PanelRect, insets: &Insets) -> (Camera, f64) {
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
pub(super) fn grid(n: usize, full: PanelRect, bounds: Bounds) -> (usize, usize) {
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
