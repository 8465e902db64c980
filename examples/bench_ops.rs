//! Times one kinanim operation for bench/compare.py, which times numpy/scipy and ezc3d doing
//! the same in the same run and prints the ratios. Prints the best of REPEAT runs in seconds.
//!
//! `bench_ops filter SAMPLES REPEAT` · `bench_ops filter_many SAMPLES×CHANNELS REPEAT` ·
//! `bench_ops angles FRAMES REPEAT` · `bench_ops c3d FILE REPEAT` · `bench_ops residual SAMPLES REPEAT`
//! (one residual curve, `--filter auto`'s 90 cutoffs at 100 Hz; threads from `KINANIM_THREADS`)

use std::time::Instant;

use kinanim_core::{LengthUnit, Marker, Trial};

fn best<F: FnMut()>(repeat: usize, mut f: F) -> f64 {
    (0..repeat.max(1))
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The same signal bench/compare.py builds: a sum of two sines plus a deterministic ripple.
fn signal(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let t = i as f64 / 100.0;
            (t * 1.3).sin() + 0.3 * (t * 7.1).cos() + 0.01 * ((i * 7919) % 1000) as f64 / 1000.0
        })
        .collect()
}

fn chain_trial(frames: usize) -> Result<Trial, kinanim_core::InvariantError> {
    let names = ["hip", "shoulder", "elbow", "wrist", "finger"];
    let lengths = [0.49, 0.32, 0.25, 0.18];
    let mut cols: Vec<Vec<[f64; 3]>> = (0..5).map(|_| Vec::with_capacity(frames)).collect();
    for i in 0..frames {
        let t = i as f64 / 100.0;
        let s = (t * 2.0).sin();
        let dirs = [1.45, -1.57 + 1.2 * s, -1.4 + 1.3 * s, -1.3 + 1.5 * s];
        let mut p = [0.0, 0.95, 0.0];
        cols[0].push(p);
        for (k, (d, l)) in dirs.iter().zip(lengths).enumerate() {
            p = [p[0] + l * d.cos(), p[1] + l * d.sin(), 0.0];
            cols[k + 1].push(p);
        }
    }
    let markers = cols.into_iter().zip(names).map(|(c, n)| Marker::from_raw(n, n, c)).collect();
    Trial::new(2, 100.0, (1..=frames as i64).collect(), 0.0, markers, LengthUnit::Metre)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: bench_ops filter|filter_many|angles|c3d N|NxC|FILE REPEAT";
    let op = args.get(1).ok_or(usage)?;
    let repeat: usize = args.get(3).ok_or(usage)?.parse()?;
    let seconds = match op.as_str() {
        "filter" => {
            let x = signal(args[2].parse()?);
            let f = kinanim_signal::Lowpass {
                cutoff_hz: 6.0,
                sample_rate_hz: 100.0,
                convention: kinanim_signal::Convention::Plain,
            };
            best(repeat, || {
                let y = kinanim_signal::lowpass(&x, &f).unwrap_or_default();
                std::hint::black_box(y);
            })
        }
        "filter_many" => {
            // SAMPLESxCHANNELS: every channel the same signal shifted by its index (scipy's
            // filtfilt(axis=0) gets the same array in bench/compare.py).
            let (n, c) = args[2].split_once('x').ok_or(usage)?;
            let (n, c): (usize, usize) = (n.parse()?, c.parse()?);
            let base = signal(n + c);
            let xs: Vec<Vec<f64>> = (0..c).map(|k| base[k..k + n].to_vec()).collect();
            let f = kinanim_signal::Lowpass {
                cutoff_hz: 6.0,
                sample_rate_hz: 100.0,
                convention: kinanim_signal::Convention::Plain,
            };
            // Every core, unless BENCH_THREADS says how many.
            let threads = std::env::var("BENCH_THREADS")
                .ok()
                .and_then(|t| t.parse().ok())
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |t| t.get()));
            // In place (scipy returns a new array): each run filters the last run's output,
            // the same work on a signal as smooth.
            let mut ys = xs.clone();
            best(repeat, || {
                let ok = kinanim_signal::lowpass_many(&mut ys, &f, threads).is_ok();
                std::hint::black_box(ok);
            })
        }
        "residual" => {
            let x = signal(args[2].parse()?);
            let cutoffs_hz: Vec<f64> = (1..=90).map(|k| k as f64 * 0.5).collect();
            best(repeat, || {
                let r = kinanim_signal::residual_curve(&x, 100.0, kinanim_signal::Convention::Winter, &cutoffs_hz);
                std::hint::black_box(r.is_ok());
            })
        }
        "angles" => {
            let trial = chain_trial(args[2].parse()?)?;
            let model = kinanim_kinematics::Model::arm5();
            let options = kinanim_kinematics::Options::default();
            let seconds = best(repeat, || {
                let k = kinanim_kinematics::analyze(&trial, &model, &options);
                std::hint::black_box(k.is_ok());
            });
            // Each series' sum over the frames, for bench/compare.py to check that its numpy
            // script computes the same.
            let k = kinanim_kinematics::analyze(&trial, &model, &options)?;
            // Compensated (Neumaier) sums: the order of adding does not matter to ~1 ulp, so
            // numpy's pairwise sums (math.fsum there) compare.
            let sum = |v: &[f64]| {
                let (mut s, mut c) = (0.0f64, 0.0f64);
                for &x in v {
                    let t = s + x;
                    c += if s.abs() >= x.abs() { (s - t) + x } else { (x - t) + s };
                    s = t;
                }
                s + c
            };
            let mut sums: Vec<f64> = k.segments.iter().map(|s| sum(&s.lengths_m)).collect();
            sums.extend(k.segments.iter().map(|s| sum(&s.angle_rad)));
            for j in &k.joints {
                sums.extend([sum(&j.alpha_rad), sum(&j.theta_rad), sum(&j.flexion_rad)]);
            }
            sums.extend([0, 1].map(|c| sum(&k.root.translation_m.iter().map(|t| t[c]).collect::<Vec<_>>())));
            sums.push(sum(&k.root.rotation_rad));
            eprintln!("{}", sums.iter().map(|s| format!("{s:e}")).collect::<Vec<_>>().join(" "));
            seconds
        }
        "c3d" => {
            let path = std::path::PathBuf::from(&args[2]);
            best(repeat, || {
                let t = kinanim_io::read_trial(&path, &kinanim_io::ReadOptions::default());
                std::hint::black_box(t.is_ok());
            })
        }
        _ => return Err(usage.into()),
    };
    println!("{seconds}");
    Ok(())
}
