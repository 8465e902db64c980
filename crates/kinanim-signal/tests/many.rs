//! `lowpass_many` against `lowpass`, channel by channel: bit for bit, whatever the grouping,
//! the lengths, the gaps and the number of threads.

use kinanim_signal::{lowpass, lowpass_many, Convention, Lowpass};

/// A seeded mix of channels: smooth signals with noise, of lengths that share groups or not,
/// some with gaps (NaN runs) or a missing start, some shorter than the filter's padding.
fn channels(seed: u64) -> Vec<Vec<f64>> {
    let mut state = seed;
    let mut uniform = move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let lengths = [1000, 1000, 1000, 1000, 1000, 1000, 1000, 37, 1000, 5, 10, 1000, 2000, 2000, 2000, 2000, 1];
    lengths
        .iter()
        .enumerate()
        .map(|(k, &n)| {
            let (f, ph) = (0.3 + 3.0 * uniform(), 6.28 * uniform());
            let mut x: Vec<f64> =
                (0..n).map(|i| (f * i as f64 / 100.0 + ph).sin() + 0.01 * (uniform() - 0.5)).collect();
            if k == 3 {
                for v in &mut x[400..430] {
                    *v = f64::NAN;
                }
            }
            if k == 11 {
                x[0] = f64::NAN;
            }
            x
        })
        .collect()
}

#[test]
fn many_channels_filter_bit_for_bit_as_one_at_a_time() {
    for convention in [Convention::Plain, Convention::Winter] {
        let filter = Lowpass { cutoff_hz: 6.0, sample_rate_hz: 100.0, convention };
        let xs = channels(7);
        let want: Vec<Vec<f64>> = xs.iter().map(|x| lowpass(x, &filter).unwrap()).collect();
        for threads in [1, 2, 3, 8] {
            let mut got = xs.clone();
            lowpass_many(&mut got, &filter, threads).unwrap();
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                assert_eq!(g.len(), w.len());
                for (i, (a, b)) in g.iter().zip(w).enumerate() {
                    assert!(
                        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                        "{threads} threads, channel {k} sample {i}: {a} vs {b}"
                    );
                }
            }
        }
    }
    // A bad cutoff is the same error.
    let bad = Lowpass { cutoff_hz: 80.0, sample_rate_hz: 100.0, convention: Convention::Plain };
    assert!(lowpass_many(&mut channels(1), &bad, 2).is_err());
}
