//! Text from the embedded DejaVu Sans, as glyph outlines filled by tiny-skia.
#![allow(unused_imports)]

use super::*;

// ---------------------------------------------------------------------------------------------
// Text from the embedded DejaVu Sans, as glyph outlines filled by tiny-skia.

pub(super) static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

pub(super) fn font() -> Option<&'static FontRef<'static>> {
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

pub(super) fn units_per_em(f: &FontRef<'static>) -> f32 {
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
