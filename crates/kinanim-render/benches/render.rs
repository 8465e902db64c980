//! Frames per second at 640×360: one trial and 30 overlaid trials; rendering alone, GIF
//! quantization alone (fixed palette, NeuQuant), and rendering plus GIF encoding of a frame.
//! Run: `cargo bench -p kinanim-render` (the "items/s" column is frames per second).

#[path = "../tests/common/mod.rs"]
mod common;

use std::sync::OnceLock;

use divan::counter::ItemsCount;
use divan::Bencher;
use kinanim_render::anim::{gif_frame, quantize_fixed, GifQuantizer};
use kinanim_render::raster::{ColorBy, RenderOptions, Renderer};
use kinanim_render::SessionView;

fn main() {
    divan::main();
}

fn one() -> &'static SessionView {
    static S: OnceLock<SessionView> = OnceLock::new();
    S.get_or_init(|| common::session_view(1, 0.0))
}

fn thirty() -> &'static SessionView {
    static S: OnceLock<SessionView> = OnceLock::new();
    S.get_or_init(|| {
        // Six trials from each of the five blocks.
        let mut s = common::session_view(150, 0.0);
        s.trials = s.trials.into_iter().enumerate().filter(|(i, _)| i % 30 < 6).map(|(_, t)| t).collect();
        s
    })
}

fn session(n: usize) -> &'static SessionView {
    if n == 1 {
        one()
    } else {
        thirty()
    }
}

fn opts() -> RenderOptions {
    RenderOptions { color_by: ColorBy::Block, ..Default::default() }
}

/// Rendering only: every frame in turn into one reused pixmap.
#[divan::bench(args = [1, 30])]
fn render(bencher: Bencher, trials: usize) {
    let s = session(trials);
    let opts = opts();
    let Ok(r) = Renderer::new(s, &opts) else { return };
    let Ok(mut pm) = r.render(0) else { return };
    let n = r.frame_count();
    let mut k = 0;
    bencher.counter(ItemsCount::new(1usize)).bench_local(|| {
        k = (k + 1) % n;
        r.render_into(k, &mut pm);
    });
}

/// GIF quantization only, of a frame after release: the fixed palette.
#[divan::bench(args = [1, 30])]
fn quantize_fixed_palette(bencher: Bencher, trials: usize) {
    let s = session(trials);
    let Ok(r) = Renderer::new(s, &opts()) else { return };
    let Ok(pm) = r.render(r.frame_count() / 2) else { return };
    bencher.counter(ItemsCount::new(1usize)).bench_local(|| quantize_fixed(divan::black_box(pm.data())));
}

/// GIF quantization only: NeuQuant at speed 10 (the gif crate's `Frame::from_rgba_speed`).
#[divan::bench(args = [1, 30], sample_count = 20)]
fn quantize_neuquant(bencher: Bencher, trials: usize) {
    let s = session(trials);
    let Ok(r) = Renderer::new(s, &opts()) else { return };
    let Ok(pm) = r.render(r.frame_count() / 2) else { return };
    bencher
        .counter(ItemsCount::new(1usize))
        .with_inputs(|| pm.clone())
        .bench_local_refs(|pm| gif_frame(pm, 640, 360, GifQuantizer::NeuQuant { speed: 10 }));
}

/// Rendering, fixed-palette quantization and LZW encoding of one GIF frame.
#[divan::bench(args = [1, 30])]
fn render_and_gif_frame(bencher: Bencher, trials: usize) {
    let s = session(trials);
    let opts = opts();
    let Ok(r) = Renderer::new(s, &opts) else { return };
    let Ok(mut pm) = r.render(0) else { return };
    let n = r.frame_count();
    let mut k = 0;
    let mut out = Vec::new();
    let palette = kinanim_render::anim::fixed_palette_rgb();
    bencher.counter(ItemsCount::new(1usize)).bench_local(|| {
        k = (k + 1) % n;
        r.render_into(k, &mut pm);
        let frame = gif_frame(&mut pm, 640, 360, GifQuantizer::FixedPalette);
        out.clear();
        if let Ok(mut enc) = gif::Encoder::new(&mut out, 640, 360, palette) {
            let _ = enc.write_frame(&frame);
        }
    });
}
