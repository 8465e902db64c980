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

/// The residual curve's definition: each cutoff's `lowpass`, the squared residuals summed
/// signal by signal, run of present samples by run, each run from its last sample to its first.
fn residual_definition(refs: &[&[f64]], convention: Convention, cutoffs: &[f64]) -> Vec<f64> {
    cutoffs
        .iter()
        .map(|&cutoff_hz| {
            let filter = Lowpass { cutoff_hz, sample_rate_hz: 100.0, convention };
            let (mut sum, mut n) = (0.0, 0usize);
            for x in refs {
                let y = lowpass(x, &filter).unwrap();
                let mut i = 0;
                while i < x.len() {
                    if !x[i].is_finite() {
                        i += 1;
                        continue;
                    }
                    let start = i;
                    while i < x.len() && x[i].is_finite() {
                        i += 1;
                    }
                    for k in (start..i).rev() {
                        sum += (x[k] - y[k]) * (x[k] - y[k]);
                        n += 1;
                    }
                }
            }
            (sum / n as f64).sqrt()
        })
        .collect()
}

fn same_curve(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert_eq!(g.to_bits(), w.to_bits(), "{what}, cutoff {k}: {g} vs {w}");
    }
}

/// The residual curve, its cutoffs eight at a time (the last group made up with copies),
/// equals its definition bit for bit, over signals with gaps and short runs, for a grid of a
/// length no multiple of eight.
#[test]
fn the_residual_curve_tried_eight_cutoffs_at_a_time_is_its_definition() {
    use kinanim_signal::residual_curve_multi;
    let xs = channels(11);
    let refs: Vec<&[f64]> = xs.iter().map(|x| x.as_slice()).collect();
    let cutoffs: Vec<f64> = (1..=45).map(|k| k as f64 * 0.5).collect();
    for convention in [Convention::Plain, Convention::Winter] {
        let got = residual_curve_multi(&refs, 100.0, convention, &cutoffs).unwrap();
        same_curve(&got, &residual_definition(&refs, convention, &cutoffs), &format!("{convention:?}"));
    }
}

/// Long enough for the residual curve's groups to be shared over threads (samples × cutoffs ≥
/// 2²²): the same bits at a budget of 1, 2 and 3 threads.
#[test]
fn the_residual_curve_gives_the_same_bits_at_any_thread_budget() {
    use kinanim_signal::residual_curve_multi;
    let xs: Vec<Vec<f64>> = (0..3)
        .map(|k| {
            let mut x: Vec<f64> = (0..40_000)
                .map(|i| (i as f64 * 0.013 * (k + 1) as f64).sin() + 0.001 * ((i * 7919 + k) % 101) as f64)
                .collect();
            for v in &mut x[1000 + 500 * k..1040 + 500 * k] {
                *v = f64::NAN;
            }
            x
        })
        .collect();
    let refs: Vec<&[f64]> = xs.iter().map(|x| x.as_slice()).collect();
    let cutoffs: Vec<f64> = (1..=90).map(|k| k as f64 * 0.5).collect();
    let run = |threads: usize| {
        kinanim_core::threads::with_budget(threads, || {
            residual_curve_multi(&refs, 100.0, Convention::Winter, &cutoffs).unwrap()
        })
    };
    // Runs longer than the forward pass's 256-sample checkpoints, none a multiple of them; the
    // grid cut into as many parts as threads, each part's last group made up with copies.
    let want = residual_definition(&refs, Convention::Winter, &cutoffs);
    for threads in [1, 2, 3] {
        same_curve(&run(threads), &want, &format!("{threads} threads"));
    }
}
