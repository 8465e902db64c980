//! Filtering: `cargo bench -p kinanim-signal`. Samples per second.
use divan::counter::ItemsCount;
use divan::Bencher;
use kinanim_signal::{auto_cutoff, lowpass, Convention, Lowpass, ResidualAnalysis};

fn main() {
    divan::main();
}

fn signal(n: usize) -> Vec<f64> {
    (0..n).map(|i| (i as f64 / 77.0).sin() + 0.01 * ((i * 7919) % 1000) as f64 / 1000.0).collect()
}

#[divan::bench(args = [1_000, 1_000_000])]
fn lowpass_winter(bencher: Bencher, n: usize) {
    let x = signal(n);
    let f = Lowpass { cutoff_hz: 6.0, sample_rate_hz: 100.0, convention: Convention::Winter };
    bencher.counter(ItemsCount::new(n)).bench(|| lowpass(&x, &f).map(|y| y.len()));
}

#[divan::bench(args = [72, 1_000])]
fn residual_analysis(bencher: Bencher, n: usize) {
    let x = signal(n);
    let settings = ResidualAnalysis::new(30.0, Convention::Winter);
    bencher.counter(ItemsCount::new(n)).bench(|| auto_cutoff(&[x.as_slice()], &settings).map(|c| c.is_some()));
}

/// Woltring's quintic spline with λ by GCV (search and fit) and its derivatives.
#[divan::bench(args = [142, 1_000, 10_000])]
fn gcv_quintic(bencher: Bencher, n: usize) {
    use kinanim_signal::spline::{smoothing_spline, HalfOrder, Smoothness};
    let x = signal(n);
    bencher
        .counter(ItemsCount::new(n))
        .bench(|| smoothing_spline(&[x.as_slice()], 100.0, HalfOrder::QUINTIC, Smoothness::Gcv).map(|f| f.is_some()));
}
