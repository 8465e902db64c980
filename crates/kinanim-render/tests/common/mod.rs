//! Shared by the render tests: synthetic sessions as [`SessionView`]s, made by kinanim's own
//! pipeline (the library the program uses: analysis with `analyze`'s defaults, then the view).
#![allow(dead_code)]

use kinanim_render::SessionView;

/// The first `n` throws of the built-in session (seed 1) with `noise_mm` digitizing noise, in
/// blocks of 30.
pub fn session_view(n: usize, noise_mm: f64) -> SessionView {
    let spec = kinanim_synth::SessionSpec { trials: n, noise_mm, ..Default::default() };
    let (throws, _) = kinanim_synth::session(&spec);
    let analyses = kinanim_pipeline::session::analyze_throws(&throws, &Default::default()).unwrap();
    kinanim_pipeline::view::session_view(&analyses, 30).unwrap()
}
