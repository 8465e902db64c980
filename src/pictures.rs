//! `kinanim render` and `kinanim report`, and the pictures `demo` writes.

use std::path::PathBuf;

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use kinanim_render::raster::RenderOptions;
use kinanim_render::SessionView;

pub use kinanim_pipeline::pictures::RenderTarget;

/// A progress bar on a terminal; hidden when stderr is piped.
pub fn progress(len: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{prefix:>10} [{bar:30}] {pos}/{len} {msg}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(what.to_string());
    bar
}

/// Renders with a progress bar (hidden when stderr is piped); see
/// [`kinanim_pipeline::pictures::render_to`].
pub fn render_to(session: &SessionView, opts: &RenderOptions, target: &RenderTarget) -> Result<Vec<PathBuf>> {
    let n = kinanim_render::raster::frame_count(session, opts) as u64;
    let bar = progress(n, "render");
    let written =
        kinanim_pipeline::pictures::render_to(session, opts, target, &|done, _| bar.set_position(done as u64))
            .map_err(picture_error)?;
    bar.finish_and_clear();
    Ok(written)
}

/// Each error keeps its own kind (the exit code reads it).
fn picture_error(e: kinanim_pipeline::pictures::PictureError) -> anyhow::Error {
    use kinanim_pipeline::pictures::PictureError as P;
    match e {
        P::Input(e) => e.into(),
        P::Render(e) => e.into(),
        P::Write(e) => e.into(),
        P::Other(m) => anyhow::anyhow!(m),
    }
}
