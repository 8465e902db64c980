//! The vectorizable `atan2`'s error and speed against the standard library's.
//!
//! `cargo run --release -p kinanim-kinematics --example atan2_error -- [PAIRS]` (default 10⁸):
//! pairs with log-uniform magnitudes over 2⁻⁶⁰…2⁶⁰ and random signs, plus a tenth of them with
//! |y|/|x| within 1e-12 of the reduction's branch points (tan 3π/8, 0.66) and of 1; prints the
//! largest difference in ulp of the standard library's result, how many differ at all, and
//! the time a pair of each.

use std::time::Instant;

use kinanim_kinematics::atan2::{atan2, atan2_many};

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(100_000_000);
    let mut rng = kinanim_core::rng::SplitMix64::new(0x2545_F491_4F6C_DD1D);
    let mut next = move || rng.next_u64();
    let unit = |r: u64| (r >> 11) as f64 / (1u64 << 53) as f64;
    let block = 1 << 16;
    let (mut ys, mut xs) = (vec![0.0; block], vec![0.0; block]);
    let (mut ours, mut theirs) = (vec![0.0; block], vec![0.0; block]);
    let (mut worst, mut worst_at, mut differ) = (0.0f64, (0.0, 0.0), 0u64);
    let (mut t_ours, mut t_std) = (0.0, 0.0);
    let mut done = 0;
    while done < n {
        let m = block.min(n - done);
        for i in 0..m {
            let r = next();
            let sy = if r & 1 == 0 { 1.0 } else { -1.0 };
            let sx = if r & 2 == 0 { 1.0 } else { -1.0 };
            let x = sx * ((unit(next()) - 0.5) * 120.0).exp2();
            let y = if (done + i) % 10 == 0 {
                let ratio = [2.414_213_562_373_095, 0.66, 1.0][(r >> 2) as usize % 3];
                sy * x.abs() * ratio * (1.0 + (unit(next()) - 0.5) * 2e-12)
            } else {
                sy * ((unit(next()) - 0.5) * 120.0).exp2()
            };
            ys[i] = y;
            xs[i] = x;
        }
        let t = Instant::now();
        atan2_many(&ys[..m], &xs[..m], &mut ours[..m]);
        t_ours += t.elapsed().as_secs_f64();
        let t = Instant::now();
        for i in 0..m {
            theirs[i] = ys[i].atan2(xs[i]);
        }
        t_std += t.elapsed().as_secs_f64();
        for i in 0..m {
            let (a, b) = (ours[i], theirs[i]);
            assert_eq!(a.to_bits(), atan2(ys[i], xs[i]).to_bits());
            if a != b {
                differ += 1;
                let ulp = f64::from_bits(b.abs().to_bits() + 1) - b.abs();
                let e = ((a - b) / ulp).abs();
                if e > worst {
                    worst = e;
                    worst_at = (ys[i], xs[i]);
                }
            }
        }
        done += m;
    }
    println!(
        "{n} pairs: largest error {worst} ulp (at y = {:e}, x = {:e}); {differ} differ from std ({:.3} %); \
         {:.2} ns a pair against std's {:.2} ns",
        worst_at.0,
        worst_at.1,
        100.0 * differ as f64 / n as f64,
        t_ours / n as f64 * 1e9,
        t_std / n as f64 * 1e9
    );
}
