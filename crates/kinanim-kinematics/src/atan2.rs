//! A branch-free `atan2` that the compiler vectorizes, for the angle pass.
//!
//! Cephes' `atan` (S. L. Moshier): the argument reduced to |t| ≤ 0.66 by the identities
//! `atan(a) = π/2 − atan(1/a)` (a > tan 3π/8) and `atan(a) = π/4 + atan((a − 1)/(a + 1))`,
//! then a (4, 5) rational approximation in t², with the low bits of π/2 and π/4 added back.
//! Unlike Cephes' `atan2` the reduction works on |y| and |x| directly, so each branch divides
//! once (`−|x|/|y|`, `(|y| − |x|)/(|y| + |x|)`, `|y|/|x|`) instead of rounding `y/x` first.
//! Every branch is computed and the right one selected, so a block of frames runs in SIMD
//! lanes; [`atan2_many`] compiles the same code for AVX-512 and AVX2 too, found at run time. No
//! multiply and add is fused (Rust does not contract), so the lanes give the scalar function's
//! bits exactly.
//!
//! Accuracy, against the standard library's `atan2` (glibc's, correctly rounded in practice):
//! `cargo run --release --example atan2_error -p kinanim-kinematics -- 100000000` draws 10⁸
//! pairs (log-uniform magnitudes over 2⁻⁶⁰…2⁶⁰, random signs, and near the branch points)
//! and reports the largest difference in units in the last place; BENCHMARKS.md has the figure.
//! Special values follow C99: ±0 and ±∞ in either argument give the standard's angles, NaN
//! gives NaN.

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

/// tan(3π/8).
const T3P8: f64 = 2.414_213_562_373_095_048_80;
/// π/2 − `FRAC_PI_2` (the double nearest π/2 falls short of it by this).
const MOREBITS: f64 = 6.123_233_995_736_765_886_130e-17;
/// 2⁻⁶⁰⁰.
const TINY: f64 = 2.409_919_865_102_884e-181;
/// π − `PI`.
const PI_LO: f64 = 1.224_646_799_147_353_177_226e-16;

const P: [f64; 5] = [
    -8.750_608_600_031_904_122_785e-1,
    -1.615_753_718_733_365_076_637e1,
    -7.500_855_792_314_704_667_340e1,
    -1.228_866_684_490_136_173_410e2,
    -6.485_021_904_942_025_371_773e1,
];
const Q: [f64; 5] = [
    2.485_846_490_142_306_297_962e1,
    1.650_270_098_316_988_542_046e2,
    4.328_810_604_912_902_668_951e2,
    4.853_903_996_359_136_964_868e2,
    1.945_506_571_482_613_964_425e2,
];

/// `atan2(y, x)` in [−π, π], within a few ulp of the standard library's (see the module).
#[inline(always)]
pub fn atan2(y: f64, x: f64) -> f64 {
    // Near the top of the range |y| + |x| would overflow: both scaled by 2⁻⁶⁰⁰ there (exact;
    // the smaller may flush towards zero, where its share of the angle is below an ulp).
    let s = if y.abs().max(x.abs()) > 1e300 { TINY } else { 1.0 };
    let (ay, ax) = (y.abs() * s, x.abs() * s);
    let big = ay > T3P8 * ax;
    let mid = !big && ay > 0.66 * ax;
    let num = if big {
        -ax
    } else if mid {
        ay - ax
    } else {
        ay
    };
    let den = if big {
        ay
    } else if mid {
        ay + ax
    } else {
        ax
    };
    let base = if big {
        FRAC_PI_2
    } else if mid {
        FRAC_PI_4
    } else {
        0.0
    };
    let low = if big {
        MOREBITS
    } else if mid {
        0.5 * MOREBITS
    } else {
        0.0
    };
    let t = num / den;
    let z = t * t;
    let p = (((P[0] * z + P[1]) * z + P[2]) * z + P[3]) * z + P[4];
    let q = ((((z + Q[0]) * z + Q[1]) * z + Q[2]) * z + Q[3]) * z + Q[4];
    let mut r = base + ((t * (z * p / q) + t) + low);
    // 0/0 and ∞/∞ have angles of their own (C99 F.9.1.4).
    if ay == 0.0 && ax == ax {
        r = 0.0;
    }
    if ay == f64::INFINITY && ax == f64::INFINITY {
        r = FRAC_PI_4;
    }
    // The left half-plane: π − r, with π's low bits; −0 counts as left, as in C.
    if x.is_sign_negative() {
        r = (PI - r) + PI_LO;
    }
    r.copysign(y)
}

kinanim_core::widest_simd!(
    /// `out[i] = atan2(y[i], x[i])` over the shortest of the three, in the widest SIMD lanes
    /// the processor has; the same bits as [`atan2`] either way.
    pub fn atan2_many(y: &[f64], x: &[f64], out: &mut [f64]) => atan2_many_plain
);

/// [`atan2_many`] without the processor check, for callers compiled for wider lanes themselves
/// (inlined into them, it is vectorized for what they were compiled for).
#[inline(always)]
pub(crate) fn atan2_many_plain(y: &[f64], x: &[f64], out: &mut [f64]) {
    for ((o, &y), &x) in out.iter_mut().zip(y).zip(x) {
        *o = atan2(y, x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Units in the last place between `a` and the reference `b`, both finite.
    fn ulps(a: f64, b: f64) -> f64 {
        let ulp = f64::from_bits(b.abs().to_bits() + 1) - b.abs();
        ((a - b) / ulp).abs()
    }

    /// A reproducible stream of pairs over many magnitudes.
    fn pairs(n: usize) -> Vec<(f64, f64)> {
        let mut rng = kinanim_core::rng::SplitMix64::new(0x9E37_79B9_7F4A_7C15);
        let mut next = move || rng.next_u64();
        (0..n)
            .map(|_| {
                let mut v = || {
                    let r = next();
                    let mag = ((r >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 80.0;
                    let sign = if r & 1 == 0 { 1.0 } else { -1.0 };
                    sign * mag.exp2()
                };
                (v(), v())
            })
            .collect()
    }

    #[test]
    fn within_two_ulp_of_the_standard_library() {
        // 2 ulp: the reduction's division and the final additions each round once (the
        // measured maximum over 10⁸ pairs is in BENCHMARKS.md); a wrong coefficient or branch
        // would be off by millions of ulp.
        let mut worst = 0.0f64;
        for (y, x) in pairs(200_000) {
            worst = worst.max(ulps(atan2(y, x), y.atan2(x)));
        }
        assert!(worst <= 2.0, "worst {worst} ulp");
    }

    #[test]
    fn near_the_branch_points_and_axes() {
        // 2 ulp as above. Ratios at tan(3π/8) and 0.66 where the reduction switches.
        let mut worst = 0.0f64;
        for k in -2000..2000 {
            for ratio in [T3P8, 0.66, 1.0] {
                let y = ratio * (1.0 + k as f64 * 1e-16);
                for (sy, sx) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                    worst = worst.max(ulps(atan2(sy * y, sx), (sy * y).atan2(sx)));
                }
            }
        }
        assert!(worst <= 2.0, "worst {worst} ulp");
    }

    #[test]
    fn special_values_as_c99() {
        let inf = f64::INFINITY;
        let cases = [
            (0.0, 0.0),
            (-0.0, 0.0),
            (0.0, -0.0),
            (-0.0, -0.0),
            (1.0, 0.0),
            (-1.0, -0.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (inf, inf),
            (-inf, inf),
            (inf, -inf),
            (-inf, -inf),
            (inf, 1.0),
            (1.0, inf),
            (1.0, -inf),
            (-1.0, -inf),
        ];
        for (y, x) in cases {
            let (a, b) = (atan2(y, x), y.atan2(x));
            assert!(a.to_bits() == b.to_bits() || ulps(a, b) <= 1.0, "atan2({y}, {x}) = {a}, std {b}");
            assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "atan2({y}, {x})");
        }
        // Near the top of the range (|y| + |x| would overflow).
        for (y, x) in [(1.7e308, 1e308), (-1e308, -1.7e308), (f64::MAX, f64::MAX), (f64::MAX, 1e-300)] {
            assert!(ulps(atan2(y, x), y.atan2(x)) <= 2.0, "atan2({y}, {x}) = {}, std {}", atan2(y, x), y.atan2(x));
        }
        assert!(atan2(f64::NAN, 1.0).is_nan());
        assert!(atan2(1.0, f64::NAN).is_nan());
        assert!(atan2(0.0, f64::NAN).is_nan());
    }

    #[test]
    fn tiny_is_two_to_the_minus_600() {
        assert_eq!(TINY, 2f64.powi(-600));
    }

    #[test]
    fn lanes_give_the_scalar_bits() {
        let p = pairs(10_007);
        let (y, x): (Vec<f64>, Vec<f64>) = p.into_iter().unzip();
        let mut out = vec![0.0; y.len()];
        atan2_many(&y, &x, &mut out);
        for i in 0..y.len() {
            assert_eq!(out[i].to_bits(), atan2(y[i], x[i]).to_bits(), "pair {i}");
        }
    }
}
