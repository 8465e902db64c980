//! Tracked markers drawn over a video's own frames, to check a tracking at a glance: the stick
//! figure between the chain's markers present in the frame, a ring around each marker (green;
//! magenta where its quality is below [`LOW_QUALITY`]; blue where placed by hand) with its
//! name, the ball's ring in orange, and the frame's number and time.
//!
//! Positions are in pixels with the tracker's convention (u right, v down, the centre of the
//! top-left pixel at 0, 0). Sizes scale with the frame's height (pixels at 360 px high).

use tiny_skia::{LineCap, PathBuilder, Pixmap, Stroke, Transform};

use crate::raster::{draw_text, paint, Anchor, Rgb, BALL_COLOR};

/// A sample's quality below this is drawn in [`LOW_COLOR`].
pub const LOW_QUALITY: f64 = 0.5;
/// A tracked sample of good quality.
pub const GOOD_COLOR: Rgb = [0x3d, 0xdc, 0x84];
/// A sample whose quality is below [`LOW_QUALITY`].
pub const LOW_COLOR: Rgb = [0xff, 0x2b, 0xd6];
/// A sample placed by hand.
pub const MANUAL_COLOR: Rgb = [0x2b, 0xa8, 0xff];

/// One marker in one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct OverlayPoint {
    pub name: String,
    pub u_px: f64,
    pub v_px: f64,
    /// 0–1, where the file gives one.
    pub quality: Option<f64>,
    /// Placed by hand (`manual`), not tracked.
    pub manual: bool,
}

impl OverlayPoint {
    /// The colour it is drawn in.
    pub fn colour(&self) -> Rgb {
        if self.manual {
            MANUAL_COLOR
        } else if self.quality.is_some_and(|q| q < LOW_QUALITY) {
            LOW_COLOR
        } else {
            GOOD_COLOR
        }
    }
}

/// What one frame shows.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OverlayFrame {
    /// The chain's markers in order, none where missing: a stick joins neighbours.
    pub chain: Vec<Option<OverlayPoint>>,
    /// Markers outside the chain.
    pub others: Vec<OverlayPoint>,
    pub ball: Option<OverlayPoint>,
    /// The top-left caption (the frame's number and time).
    pub label: String,
}

/// Draws `frame` over `pm` (the video frame).
pub fn draw_overlay(pm: &mut Pixmap, frame: &OverlayFrame) {
    let s = (pm.height() as f32 / 360.0).max(1.0);
    let at = |p: &OverlayPoint| (p.u_px as f32 + 0.5, p.v_px as f32 + 0.5);
    // The sticks, under the rings: a dark edge, then white.
    for (width, rgb, alpha) in [(3.0 * s, [0u8, 0, 0], 0.5), (1.5 * s, [255u8, 255, 255], 0.85)] {
        let mut pb = PathBuilder::new();
        for pair in frame.chain.windows(2) {
            if let [Some(a), Some(b)] = pair {
                let (a, b) = (at(a), at(b));
                pb.move_to(a.0, a.1);
                pb.line_to(b.0, b.1);
            }
        }
        if let Some(path) = pb.finish() {
            let stroke = Stroke { width, line_cap: LineCap::Round, ..Stroke::default() };
            pm.stroke_path(&path, &paint(rgb, alpha), &stroke, Transform::identity(), None);
        }
    }
    let ring = |pm: &mut Pixmap, p: &OverlayPoint, r: f32, rgb: Rgb| {
        let (x, y) = at(p);
        if let Some(path) = PathBuilder::from_circle(x, y, r) {
            for (width, c, alpha) in [(3.0 * s, [0u8, 0, 0], 0.5), (1.5 * s, rgb, 1.0)] {
                let stroke = Stroke { width, ..Stroke::default() };
                pm.stroke_path(&path, &paint(c, alpha), &stroke, Transform::identity(), None);
            }
        }
    };
    let text = 10.0 * s;
    for p in frame.chain.iter().flatten().chain(&frame.others) {
        ring(pm, p, 6.0 * s, p.colour());
        let (x, y) = at(p);
        let q = p.quality.map(|q| format!(" {q:.2}")).unwrap_or_default();
        let label = format!("{}{q}", p.name);
        draw_text(pm, &label, text, (x + 8.0 * s + 0.7 * s, y - 4.0 * s + 0.7 * s), Anchor::Start, [0, 0, 0], 0.8);
        draw_text(pm, &label, text, (x + 8.0 * s, y - 4.0 * s), Anchor::Start, p.colour(), 1.0);
    }
    if let Some(b) = &frame.ball {
        ring(pm, b, 9.0 * s, BALL_COLOR);
    }
    if !frame.label.is_empty() {
        let (x, y) = (8.0 * s, 16.0 * s);
        draw_text(pm, &frame.label, 12.0 * s, (x + 0.8 * s, y + 0.8 * s), Anchor::Start, [0, 0, 0], 0.8);
        draw_text(pm, &frame.label, 12.0 * s, (x, y), Anchor::Start, [255, 255, 255], 1.0);
    }
}

/// The even size a `width × height` frame is written at (H.264's yuv420p needs it).
pub fn even_size(width: u32, height: u32) -> (u32, u32) {
    (width + width % 2, height + height % 2)
}

/// A video frame (RGB bytes, `width × height`) with `frame` drawn over it: RGBA at
/// [`even_size`] (an odd width or height gains a black column or row); none for a frame of
/// the wrong size.
pub fn overlay_rgb(rgb: &[u8], width: u32, height: u32, frame: &OverlayFrame) -> Option<Vec<u8>> {
    let (w, h) = even_size(width, height);
    if width == 0 || height == 0 || rgb.len() != 3 * width as usize * height as usize {
        return None;
    }
    let mut pm = Pixmap::new(w, h)?;
    let data = pm.data_mut();
    for px in data.chunks_exact_mut(4) {
        px[3] = 255;
    }
    for (row, src) in rgb.chunks_exact(3 * width as usize).enumerate() {
        let start = 4 * row * w as usize;
        let dst = &mut data[start..start + 4 * width as usize];
        for (d, s) in dst.chunks_exact_mut(4).zip(src.chunks_exact(3)) {
            d[..3].copy_from_slice(s);
        }
    }
    draw_overlay(&mut pm, frame);
    Some(pm.take())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(name: &str, u: f64, v: f64, quality: Option<f64>) -> OverlayPoint {
        OverlayPoint { name: name.into(), u_px: u, v_px: v, quality, manual: false }
    }

    /// The ring is drawn where the sample is (its colour 6 px from the centre at 360 px high),
    /// a low-quality sample in the other colour, and nothing where a sample is missing.
    #[test]
    fn rings_sit_on_their_samples_in_their_colours() {
        let mut pm = Pixmap::new(200, 360).unwrap();
        let frame = OverlayFrame {
            chain: vec![Some(point("a", 50.0, 100.0, Some(0.9))), None, Some(point("c", 50.0, 250.0, Some(0.2)))],
            ..Default::default()
        };
        draw_overlay(&mut pm, &frame);
        let px = |x: u32, y: u32| {
            let c = pm.pixel(x, y).unwrap();
            [c.red(), c.green(), c.blue()]
        };
        // Left of the centre by the ring's radius (the ring's 1.5 px line covers the pixel).
        assert_eq!(px(44, 100), GOOD_COLOR);
        assert_eq!(px(44, 250), LOW_COLOR);
        // The missing middle sample draws no stick from a to c.
        assert_eq!(px(50, 175), [0, 0, 0]);
    }
}
