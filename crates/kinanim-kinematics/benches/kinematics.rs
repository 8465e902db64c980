//! Planar kinematics of a 5-marker chain: `cargo bench -p kinanim-kinematics`. Frames per second.
use divan::counter::ItemsCount;
use divan::Bencher;
use kinanim_core::{LengthUnit, Marker, Trial};

fn main() {
    divan::main();
}

fn chain(frames: usize) -> Trial {
    let names = ["hip", "shoulder", "elbow", "wrist", "finger"];
    let lengths = [0.49, 0.32, 0.25, 0.18];
    let mut cols: Vec<Vec<[f64; 3]>> = (0..5).map(|_| Vec::with_capacity(frames)).collect();
    for i in 0..frames {
        let s = (i as f64 / 50.0).sin();
        let dirs = [1.45, -1.57 + 1.2 * s, -1.4 + 1.3 * s, -1.3 + 1.5 * s];
        let mut p = [0.0, 0.95, 0.0];
        cols[0].push(p);
        for (k, (d, l)) in dirs.iter().zip(lengths).enumerate() {
            p = [p[0] + l * d.cos(), p[1] + l * d.sin(), 0.0];
            cols[k + 1].push(p);
        }
    }
    let markers = cols.into_iter().zip(names).map(|(c, n)| Marker::from_raw(n, n, c)).collect();
    Trial::new(2, 100.0, (1..=frames as i64).collect(), 0.0, markers, LengthUnit::Metre).expect("a valid trial")
}

#[divan::bench(args = [72, 100_000])]
fn analyze(bencher: Bencher, frames: usize) {
    let trial = chain(frames);
    let model = kinanim_kinematics::Model::arm5();
    bencher
        .counter(ItemsCount::new(frames))
        .bench(|| kinanim_kinematics::analyze(&trial, &model, &kinanim_kinematics::Options::default()).is_ok());
}

#[divan::bench(args = [100_000])]
fn analyze_and_reconstruct(bencher: Bencher, frames: usize) {
    let trial = chain(frames);
    let model = kinanim_kinematics::Model::arm5();
    bencher.counter(ItemsCount::new(frames)).bench(|| {
        kinanim_kinematics::analyze(&trial, &model, &kinanim_kinematics::Options::default())
            .map(|k| kinanim_kinematics::reconstruct(&k).rms_m.len())
    });
}
