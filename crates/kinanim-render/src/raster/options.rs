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
