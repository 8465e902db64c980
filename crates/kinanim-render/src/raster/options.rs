//! What to draw and how big: layout, colouring, size, the GIF quantizer.
#![allow(unused_imports)]

use super::*;

/// How a GIF frame's colours are reduced to 256.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GifQuantizer {
    /// One fixed global palette (the renderer's colours and a colour cube), fast.
    #[default]
    FixedPalette,
    /// NeuQuant per frame at `speed` 1 (best) … 30 (fastest); 10 is the gif crate's compromise.
    NeuQuant { speed: i32 },
}

/// How several trials share the picture.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Layout {
    /// All trials in one scene, aligned at release.
    #[default]
    Overlay,
    /// One panel per trial in a grid, aligned at release, at one common scale.
    SideBySide,
}

impl std::str::FromStr for Layout {
    type Err = String;
    /// `overlay` or `side-by-side`.
    fn from_str(s: &str) -> Result<Layout, String> {
        match s.to_ascii_lowercase().as_str() {
            "overlay" => Ok(Layout::Overlay),
            "side-by-side" => Ok(Layout::SideBySide),
            _ => Err(format!("{s:?}: expected overlay or side-by-side")),
        }
    }
}

pub use crate::view::ColorBy;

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
    /// The direction the scene is seen from at the first frame (default: the side).
    pub view: crate::scene::ViewAngle,
    /// How far the camera turns about the vertical over the whole animation, radians
    /// (an orbit: 2π goes once around; 0 keeps the view).
    pub orbit_rad: f64,
}

impl RenderOptions {
    /// The view of output frame `k` of `n`: the yaw turned by `k / (n − 1)` of the orbit.
    pub fn view_at(&self, k: usize, n: usize) -> crate::scene::ViewAngle {
        if self.orbit_rad == 0.0 {
            return self.view;
        }
        let turned = self.orbit_rad * k as f64 / n.saturating_sub(1).max(1) as f64;
        crate::scene::ViewAngle::new(self.view.yaw_rad() + turned, self.view.pitch_rad()).unwrap_or(self.view)
    }

    /// Whether every frame is the side view (the background then is drawn once).
    pub fn is_side(&self) -> bool {
        self.view == crate::scene::ViewAngle::SIDE && self.orbit_rad == 0.0
    }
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
            view: crate::scene::ViewAngle::SIDE,
            orbit_rad: 0.0,
        }
    }
}
