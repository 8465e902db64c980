//! Animation export of a synthetic throw: `cargo bench -p kinanim-export`.
use divan::Bencher;
use kinanim_export::Character;

fn main() {
    divan::main();
}

/// `n` throws of the built-in session as the program exports them (kinanim's pipeline).
fn characters(n: usize) -> Vec<Character> {
    let spec = kinanim_synth::SessionSpec { trials: n, ..Default::default() };
    let (throws, _) = kinanim_synth::session(&spec);
    let analyses = kinanim_pipeline::session::analyze_throws(&throws, &Default::default()).unwrap();
    analyses.iter().map(|a| a.character().unwrap()).collect()
}

#[divan::bench(args = [1, 30])]
fn glb(bencher: Bencher, n: usize) {
    let cs = characters(n);
    let opts = kinanim_export::gltf::GlbOptions { layout: kinanim_export::gltf::Layout::Overlay, ..Default::default() };
    bencher.bench(|| kinanim_export::gltf::to_glb(&cs, &opts).map(|b| b.len()));
}

#[divan::bench]
fn bvh(bencher: Bencher) {
    let cs = characters(1);
    bencher.bench(|| kinanim_export::bvh::from_character(&cs[0]).map(|b| b.to_text().len()));
}
