//! Speed of the coordination analyses on the synthetic session's true release variables.
//!
//! - `icrv_one_block_150_trials_10000_permutations`: one block of all 150 trials, K = 10 000.
//! - `tnc_five_blocks_of_30`: T, N and C costs of the five blocks of 30.
//! - `ucm_five_blocks_of_30`: standardized UCM of the five blocks.
//! - `analyze_blocks_session_defaults`: everything per block with the defaults (K = 1000).

use std::sync::OnceLock;

use kinanim_ball::Target;
use kinanim_coord::{analyze_blocks, blocks, icrv, tnc, ucm, Ballistic, CoordOptions, Throw};
use kinanim_synth::{session, SessionSpec};

fn main() {
    divan::main();
}

fn throws() -> &'static [Throw] {
    static THROWS: OnceLock<Vec<Throw>> = OnceLock::new();
    THROWS.get_or_init(|| {
        let (_, truth) = session(&SessionSpec::default());
        truth
            .trials
            .iter()
            .map(|t| Throw {
                speed_m_per_s: t.release_speed_m_per_s,
                angle_rad: t.release_angle_deg.to_radians(),
                height_m: t.release_height_m,
                x_m: t.release_position_m[0],
                miss_m: t.miss_m,
            })
            .collect()
    })
}

fn model(throws: &[Throw]) -> Ballistic {
    let x = throws.iter().map(|t| t.x_m).sum::<f64>() / throws.len() as f64;
    Ballistic { release_x_m: x, target: Target::default() }
}

fn execution(throws: &[Throw]) -> Vec<[f64; 3]> {
    throws.iter().map(Throw::execution).collect()
}

#[divan::bench(sample_count = 10)]
fn icrv_one_block_150_trials_10000_permutations(bencher: divan::Bencher) {
    let t = throws();
    let (xs, f) = (execution(t), model(t));
    bencher.bench(|| icrv(divan::black_box(&xs), &f, 10_000, 1));
}

#[divan::bench(sample_count = 10)]
fn tnc_five_blocks_of_30(bencher: divan::Bencher) {
    let t = throws();
    let data: Vec<(Vec<[f64; 3]>, Ballistic)> =
        blocks(t.len(), 30).into_iter().map(|r| (execution(&t[r.clone()]), model(&t[r]))).collect();
    bencher.bench(|| data.iter().map(|(xs, f)| tnc(divan::black_box(xs), f)).collect::<Vec<_>>());
}

#[divan::bench(sample_count = 10)]
fn ucm_five_blocks_of_30(bencher: divan::Bencher) {
    let t = throws();
    let data: Vec<(Vec<[f64; 3]>, Ballistic)> =
        blocks(t.len(), 30).into_iter().map(|r| (execution(&t[r.clone()]), model(&t[r]))).collect();
    bencher.bench(|| data.iter().map(|(xs, f)| ucm(divan::black_box(xs), f, true)).collect::<Vec<_>>());
}

#[divan::bench(sample_count = 10)]
fn analyze_blocks_session_defaults(bencher: divan::Bencher) {
    let t = throws();
    bencher.bench(|| analyze_blocks(divan::black_box(t), &CoordOptions::default()));
}
