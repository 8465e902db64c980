//! Known answers for the ICRV, TNC and UCM, and the synthetic session's learning.
//!
//! Every random draw comes from the crate's seeded xoshiro256++, so every test is
//! deterministic; the failure rates quoted are those of a correct implementation over seeds.

use kinanim_ball::Target;
use kinanim_coord::rng::Rng;
use kinanim_coord::{analyze_blocks, icrv, tnc, ucm, Ballistic, CoordOptions, Linear, ResultFunction, Throw};
use kinanim_synth::{session, SessionSpec};

/// A release that hits the default target's centre from x = 0.4 m, h = 0.9 m at 38°.
const X0: f64 = 0.4;
const H0: f64 = 0.9;
fn theta0() -> f64 {
    38f64.to_radians()
}
fn v0() -> f64 {
    let (d, th) = (Target::default().x_m - X0, theta0());
    (9.81 * d * d / (2.0 * th.cos().powi(2) * (H0 + d * th.tan() - Target::default().y_m))).sqrt()
}
fn ballistic() -> Ballistic {
    Ballistic { release_x_m: X0, target: Target::default() }
}

/// Release variables drawn independently: speed SD 0.3 m/s, angle SD 3°, height SD 3 cm.
fn independent_block(rng: &mut Rng, n: usize) -> Vec<[f64; 3]> {
    (0..n)
        .map(|_| [v0() + 0.3 * rng.normal(), theta0() + 3f64.to_radians() * rng.normal(), H0 + 0.03 * rng.normal()])
        .collect()
}

#[test]
fn nominal_release_hits_the_target() {
    assert!(ballistic().miss([v0(), theta0(), H0]).abs() < 1e-12);
}

/// Under the null (independent variables) the actual block is exchangeable with its
/// surrogates: p is uniform and the ratio 1 lies inside the 95 % surrogate interval with
/// probability 0.95. Twenty independent blocks of 30 (K = 1000 each):
/// - at most 5 of 20 with p < 0.05 (Binomial(20, 0.05): P(≥ 6) ≈ 3·10⁻⁴);
/// - at least 15 of 20 with 1 inside [q₂.₅, q₉₇.₅] (P(≤ 14) ≈ 3·10⁻⁴);
/// - the mean of ln(index) within ±0.2 of 0: a sample variance of 30 has a relative SD of
///   √(2/29) ≈ 0.26, so ln(index) has SD ≈ 0.26 and its mean over 20 an SE ≈ 0.06; ±0.2 is
///   3.4 SE (P ≈ 7·10⁻⁴).
///
/// Altogether the test fails for fewer than 2 in 1000 seeds.
#[test]
fn independent_release_variables_give_an_icrv_near_one() {
    let mut rng = Rng::new(20240601);
    let f = ballistic();
    let (mut significant, mut inside, mut log_sum) = (0, 0, 0.0);
    for b in 0..20 {
        let xs = independent_block(&mut rng, 30);
        let r = icrv(&xs, &f, 1000, 100 + b).unwrap_or_else(|e| panic!("{e}"));
        assert!(r.p_value > 0.0 && r.p_value <= 1.0);
        if r.p_value < 0.05 {
            significant += 1;
        }
        let [lo, hi] = r.surrogate_ratio_quantiles;
        assert!(lo <= r.index && r.index <= hi, "{r:?}");
        if lo <= 1.0 && 1.0 <= hi {
            inside += 1;
        }
        log_sum += r.index.ln();
    }
    assert!(significant <= 5, "{significant} of 20 blocks had p < 0.05");
    assert!(inside >= 15, "1 inside the surrogate interval in only {inside} of 20 blocks");
    assert!((log_sum / 20.0).abs() < 0.2, "mean ln(index) = {}", log_sum / 20.0);
}

/// Height chosen to cancel the linearised miss of the speed and angle errors, plus 2 mm of
/// noise: the actual miss SD is a few mm (noise plus curvature), the surrogates' tens of cm.
#[test]
fn compensating_height_gives_icrv_much_greater_than_one() {
    let f = ballistic();
    let c = [v0(), theta0(), H0];
    let diff = |j: usize, h: f64| {
        let (mut up, mut down) = (c, c);
        up[j] += h;
        down[j] -= h;
        (f.miss(up) - f.miss(down)) / (2.0 * h)
    };
    let (jv, ja, jh) = (diff(0, 1e-5), diff(1, 1e-6), diff(2, 1e-5));
    let mut rng = Rng::new(7);
    let xs: Vec<[f64; 3]> = (0..30)
        .map(|_| {
            let dv = 0.3 * rng.normal();
            let da = 3f64.to_radians() * rng.normal();
            let dh = -(jv * dv + ja * da) / jh + 0.002 * rng.normal();
            [c[0] + dv, c[1] + da, c[2] + dh]
        })
        .collect();
    let r = icrv(&xs, &f, 1000, 1).unwrap_or_else(|e| panic!("{e}"));
    assert!(r.index > 5.0, "{r:?}");
    assert!(r.p_value < 0.01, "{r:?}");
    assert!(r.surrogate_ratio_quantiles[0] > 1.0, "{r:?}");
}

/// The solution manifold e = x₁ + x₂ − 1 = 0 (x₃ has no effect).
fn manifold() -> Linear {
    Linear { weights: [1.0, 1.0, 0.0], offset: -1.0 }
}

/// 2·half points p ± dᵢ with dᵢ ~ N(0, σ²I): symmetric about p, so the mean is p (up to
/// rounding) and the misses are symmetric about e(p).
fn symmetric_cloud(rng: &mut Rng, p: [f64; 3], sigma: f64, half: usize) -> Vec<[f64; 3]> {
    let mut xs = Vec::with_capacity(2 * half);
    for _ in 0..half {
        let d = [sigma * rng.normal(), sigma * rng.normal(), sigma * rng.normal()];
        xs.push([p[0] + d[0], p[1] + d[1], p[2] + d[2]]);
        xs.push([p[0] - d[0], p[1] - d[1], p[2] - d[2]]);
    }
    xs
}

/// Centred on the manifold and symmetric: mean |e + δ| is convex and even in δ, so no shift
/// helps (T = 0 exactly), while shrinking to the mean (on the manifold) removes every miss
/// (N = P > 0). Tolerances 1e-12 m are rounding only.
#[test]
fn tnc_centred_cloud_has_no_tolerance_cost_and_all_noise_cost() {
    let mut rng = Rng::new(11);
    let xs = symmetric_cloud(&mut rng, [0.5, 0.5, 0.0], 0.1, 15);
    let r = tnc(&xs, &manifold()).unwrap_or_else(|e| panic!("{e}"));
    assert!(r.performance_m > 0.05, "{r:?}");
    assert!(r.t_cost_m < 1e-12, "{r:?}");
    assert!(r.n_cost_m > 0.0 && (r.n_cost_m - r.performance_m).abs() < 1e-12, "{r:?}");
    assert!(r.best_shrink < 1e-9, "{r:?}");
    assert!(r.c_cost_m >= 0.0 && r.c_cost_m <= r.performance_m);
}

/// A tight cloud (σ = 1 cm) centred 0.5 m off the manifold: every miss is positive, P = 0.5 m;
/// the best shift moves it onto the manifold, leaving M = mean |eᵢ − 0.5| (≈ σ√2·√(2/π) ≈
/// 11 mm), so T = 0.5 − M, to within the pattern search's resolution (checked to 1 µm). The
/// shift needed (0.25 m per variable, 25 SD) lies far outside the coarse ±3 SD box: the
/// linearised candidate and the walking stencil find it.
#[test]
fn tnc_tolerance_cost_of_a_shifted_tight_cloud_is_its_offset() {
    let mut rng = Rng::new(12);
    let xs = symmetric_cloud(&mut rng, [0.75, 0.75, 0.0], 0.01, 15);
    let f = manifold();
    let m = xs.iter().map(|x| (f.miss(*x) - 0.5).abs()).sum::<f64>() / xs.len() as f64;
    // The manifold is ~25 of this tight cloud's SDs away: within a box of 100 SD (the default
    // box of 3 SD does not reach it, by design).
    let wide = kinanim_coord::TncOptions { t_bound_sd: 100.0, ..kinanim_coord::TncOptions::default() };
    let r = kinanim_coord::tnc_with(&xs, &f, &wide).unwrap_or_else(|e| panic!("{e}"));
    assert!((r.performance_m - 0.5).abs() < 1e-12, "{r:?}");
    assert!(m < 0.02);
    assert!((r.t_cost_m - (0.5 - m)).abs() < 1e-6, "T = {}, expected {}: {r:?}", r.t_cost_m, 0.5 - m);
    assert!((r.t_cost_m - 0.5).abs() < 0.02, "{r:?}");
}

/// A cloud lying along the manifold (x₂ = 1 − x₁ plus 5 mm of noise, x₁ and x₃ spread 0.3):
/// P is the noise's ≈ 4 mm, and swapping a variable between two trials breaks their pairing
/// (the new misses are ≈ x₁ᵢ − x₁ⱼ, typically centimetres), so almost no swap helps: C < 10 %
/// of P. The same marginals paired at random (x₂ shuffled) are far from the manifold and swaps
/// recover most of P: C > 50 % of P there.
#[test]
fn tnc_covariation_cost_is_near_zero_along_the_manifold() {
    let mut rng = Rng::new(13);
    let f = manifold();
    let along: Vec<[f64; 3]> = (0..30)
        .map(|_| {
            let a = 0.5 + 0.3 * rng.normal();
            [a, 1.0 - a + 0.005 * rng.normal(), 0.3 * rng.normal()]
        })
        .collect();
    let r = tnc(&along, &f).unwrap_or_else(|e| panic!("{e}"));
    assert!(r.performance_m < 0.01, "{r:?}");
    assert!(r.c_cost_m < 0.1 * r.performance_m, "{r:?}");

    let mut second: Vec<f64> = along.iter().map(|x| x[1]).collect();
    rng.shuffle(&mut second);
    let random: Vec<[f64; 3]> = along.iter().zip(&second).map(|(x, &b)| [x[0], b, x[2]]).collect();
    let q = tnc(&random, &f).unwrap_or_else(|e| panic!("{e}"));
    assert!(q.performance_m > 0.1, "{q:?}");
    assert!(q.c_cost_m > 0.5 * q.performance_m, "{q:?}");
}

/// Raw units, e = x₁ + x₂ + 0·x₃: UCM spanned by (1, −1, 0)/√2 and (0, 0, 1), ORT by
/// (1, 1, 0)/√2. Planted: σ_u = 0.2 along each UCM direction, σ_o = 0.05 along ORT, n = 20 000.
/// A variance estimated from m·n squared normals has a relative SE of √(2/(m·n)): 1.0 % for
/// V_ORT (m = 1), 0.71 % for V_UCM (m = 2); the 3 % tolerance is 3 and 4.2 SE (a correct
/// implementation fails for < 0.3 % of seeds).
#[test]
fn ucm_recovers_planted_variances() {
    let (su, so) = (0.2, 0.05);
    let r2 = std::f64::consts::FRAC_1_SQRT_2;
    let mut rng = Rng::new(14);
    let xs: Vec<[f64; 3]> = (0..20_000)
        .map(|_| {
            let (a, b, c) = (su * rng.normal(), su * rng.normal(), so * rng.normal());
            [0.3 + r2 * a + r2 * c, 0.7 - r2 * a + r2 * c, 2.0 + b]
        })
        .collect();
    let f = Linear { weights: [1.0, 1.0, 0.0], offset: 0.0 };
    let r = ucm(&xs, &f, false).unwrap_or_else(|e| panic!("{e}"));
    assert!(!r.standardized);
    assert_eq!(r.normalisation, "per-dof, ΔV = (V_UCM − V_ORT)/V_TOT");
    assert!((r.v_ucm / (su * su) - 1.0).abs() < 0.03, "{r:?}");
    assert!((r.v_ort / (so * so) - 1.0).abs() < 0.03, "{r:?}");
    let expected_dv = (su * su - so * so) / ((2.0 * su * su + so * so) / 3.0);
    assert!((r.delta_v - expected_dv).abs() < 0.03 * expected_dv, "{r:?} vs {expected_dv}");
}

fn session_throws() -> Vec<Throw> {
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
}

/// The model reproduces the synthetic truth when given each trial's own release x.
#[test]
fn ballistic_model_reproduces_the_synthetic_misses() {
    for t in session_throws() {
        let f = Ballistic { release_x_m: t.x_m, target: Target::default() };
        assert!((f.miss(t.execution()) - t.miss_m).abs() < 1e-9, "{t:?}");
    }
}

/// From block 1 to block 5 of the synthetic session (true release variables, defaults): the
/// miss SD falls, the ICRV rises, ΔV rises and the C-cost falls.
#[test]
fn synthetic_session_learns_to_compensate() {
    let throws = session_throws();
    let blocks = analyze_blocks(&throws, &CoordOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(blocks.len(), 5);
    eprintln!("block  miss SD m   ICRV      p      ΔV      T m     N m     C m     P m");
    for b in &blocks {
        eprintln!(
            "{:>5}  {:>9.4}  {:>6.2}  {:>6.4}  {:>6.3}  {:>6.4}  {:>6.4}  {:>6.4}  {:>6.4}",
            b.block,
            b.miss_sd_m,
            b.icrv.index,
            b.icrv.p_value,
            b.ucm.delta_v,
            b.tnc.t_cost_m,
            b.tnc.n_cost_m,
            b.tnc.c_cost_m,
            b.tnc.performance_m
        );
    }
    let (first, last) = (&blocks[0], &blocks[4]);
    assert!(last.miss_sd_m < first.miss_sd_m);
    assert!(last.icrv.index > first.icrv.index);
    assert!(last.ucm.delta_v > first.ucm.delta_v);
    assert!(last.tnc.c_cost_m < first.tnc.c_cost_m);
}

/// Σ|miss| over a brute-force grid of shifts within ±bound SDs (written apart from the crate's
/// coarse grid and pattern search: a plain 61³ grid).
fn brute_force_t(xs: &[[f64; 3]], f: &dyn ResultFunction, bound_sd: f64) -> f64 {
    let n = xs.len() as f64;
    let mean: Vec<f64> = (0..3).map(|j| xs.iter().map(|x| x[j]).sum::<f64>() / n).collect();
    let sd: Vec<f64> = (0..3).map(|j| (xs.iter().map(|x| (x[j] - mean[j]).powi(2)).sum::<f64>() / n).sqrt()).collect();
    let p = xs.iter().map(|x| f.miss(*x).abs()).sum::<f64>() / n;
    let steps = 30;
    let mut best = f64::INFINITY;
    for a in -steps..=steps {
        for b in -steps..=steps {
            for c in -steps..=steps {
                let d = [a, b, c].map(|k| k as f64 / steps as f64 * bound_sd);
                let s: f64 = xs
                    .iter()
                    .map(|x| f.miss([x[0] + d[0] * sd[0], x[1] + d[1] * sd[1], x[2] + d[2] * sd[2]]).abs())
                    .sum::<f64>()
                    / n;
                if s < best {
                    best = s;
                }
            }
        }
    }
    (p - best).max(0.0)
}

/// Regression: the tolerance search walked to +8 SD of speed (T = 0.0735 m in the demo's
/// block 2, where the optimum inside ±3 SD is 0.0488). Bounded, T equals a brute-force grid's
/// optimum (to the grid's resolution) and its shift lies in the box.
#[test]
fn tolerance_cost_is_bounded_and_matches_brute_force() {
    let mut rng = Rng::new(42);
    // A cloud offset from the solution manifold by more than the box allows.
    let xs: Vec<[f64; 3]> = (0..8)
        .map(|_| [v0() + 1.5 + 0.1 * rng.normal(), theta0() + 0.02 * rng.normal(), H0 + 0.01 * rng.normal()])
        .collect();
    let f = ballistic();
    for bound in [1.0, 3.0] {
        let r =
            kinanim_coord::tnc_with(&xs, &f, &kinanim_coord::TncOptions { t_bound_sd: bound, c_restarts: 5, seed: 1 })
                .unwrap();
        assert!(r.best_shift_sd.iter().all(|s| s.abs() <= bound + 1e-9), "{:?}", r.best_shift_sd);
        let brute = brute_force_t(&xs, &f, bound);
        // The crate's search refines below the brute grid's step: at least as good, and not
        // better than the brute optimum by more than the grid's coarseness could hide (1 mm).
        // 1 µm: the pattern search's last stencils may stop a hair inside the box's faces,
        // where the brute grid has points on them.
        assert!(r.t_cost_m >= brute - 1e-6, "bound {bound}: {} < brute {brute}", r.t_cost_m);
        assert!(r.t_cost_m - brute < 1e-3, "bound {bound}: {} vs brute {brute}", r.t_cost_m);
    }
}

/// The covariation cost on small blocks is the exhaustive optimum over every re-pairing, and the
/// restarts report their spread.
#[test]
fn covariation_cost_is_no_worse_than_exhaustive_search() {
    let f = ballistic();
    let mut rng = Rng::new(7);
    for n in [4usize, 5, 6] {
        let xs = independent_block(&mut rng, n);
        // Independent brute force: every ordering of angle and height against speed.
        let ps = permutations(n);
        let mut best = f64::INFINITY;
        for pa in &ps {
            for ph in &ps {
                let s: f64 = (0..n).map(|i| f.miss([xs[i][0], xs[pa[i]][1], xs[ph[i]][2]]).abs()).sum();
                best = best.min(s);
            }
        }
        let p = xs.iter().map(|x| f.miss(*x).abs()).sum::<f64>() / n as f64;
        let want = (p - best / n as f64).max(0.0);
        let r = tnc(&xs, &f).unwrap();
        assert!(r.c_exhaustive);
        // The same sums in another order: 1e-12 m.
        assert!((r.c_cost_m - want).abs() < 1e-12, "n {n}: {} vs {want}", r.c_cost_m);
        assert!(r.c_spread_m[0] <= r.c_spread_m[1] + 1e-15 && r.c_spread_m[1] <= want + 1e-12);
    }
}

/// A throw from x = X0 with its recorded miss under [`ballistic`].
fn throw(v: f64, a: f64, h: f64) -> Throw {
    Throw { speed_m_per_s: v, angle_rad: a, height_m: h, x_m: X0, miss_m: ballistic().miss([v, a, h]) }
}

/// The release height that hits the target's centre for (v, a) from X0, by bisection on the
/// miss (200 halvings of 2 m: to rounding).
fn height_that_hits(v: f64, a: f64) -> f64 {
    let (mut lo, mut hi) = (H0 - 1.0, H0 + 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if ballistic().miss([v, a, mid]) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Regression: 30 identical throws, a constant variable and a perfectly compensating block
/// (which printed ICRV = 5·10²⁷) came out as "gradient is zero" or as a number; now each is
/// flagged with its reason.
#[test]
fn degenerate_blocks_say_why() {
    let options = CoordOptions { per_block: 30, permutations: 100, ..CoordOptions::default() };
    let same = vec![throw(v0(), theta0(), H0); 30];
    let r = kinanim_coord::analyze_each_block(&same, &options);
    let msg = r[0].2.as_ref().unwrap_err().to_string();
    assert!(msg.contains("every throw of the block is the same"), "{msg}");
    let mut rng = Rng::new(3);
    let constant_angle: Vec<Throw> =
        (0..30).map(|_| throw(v0() + 0.3 * rng.normal(), theta0(), H0 + 0.03 * rng.normal())).collect();
    let msg = kinanim_coord::analyze_each_block(&constant_angle, &options)[0].2.as_ref().unwrap_err().to_string();
    assert!(msg.contains("release angle is the same in every throw"), "{msg}");
    // Every throw exactly on target: speed and angle vary, the height compensates exactly.
    let perfect: Vec<Throw> = (0..30)
        .map(|_| {
            let (v, a) = (v0() + 0.3 * rng.normal(), theta0() + 2f64.to_radians() * rng.normal());
            throw(v, a, height_that_hits(v, a))
        })
        .collect();
    let r = kinanim_coord::analyze_each_block(&perfect, &options);
    let b = r[0].2.as_ref().unwrap();
    assert!(b.degenerate.as_deref().is_some_and(|d| d.contains("compensate perfectly")), "{:?}", b.degenerate);
}

/// `--ci-costs`: bootstrap intervals of T, N and C. Analytic truth: a block whose every throw
/// hits the target exactly (the height compensating speed and angle) stays on the solution
/// manifold under any resampling, so every resample has P = 0 and every cost interval is
/// [0, 0] (1e-9 m: the bisection's ~1e-15 m misses, summed). Independent throws have a noise
/// cost in every resample (N's interval excludes 0), and without the option there is none.
#[test]
fn cost_intervals_are_zero_on_the_manifold_and_absent_unless_asked() {
    let mut rng = Rng::new(21);
    let on_target: Vec<Throw> = (0..12)
        .map(|_| {
            let (v, a) = (v0() + 0.3 * rng.normal(), theta0() + 2f64.to_radians() * rng.normal());
            throw(v, a, height_that_hits(v, a))
        })
        .collect();
    let options =
        CoordOptions { per_block: 12, permutations: 50, bootstrap: 60, ci_costs: true, ..CoordOptions::default() };
    let r = kinanim_coord::analyze_each_block(&on_target, &options);
    let b = r[0].2.as_ref().unwrap_or_else(|e| panic!("{e}"));
    let ci = b.costs_ci95.unwrap_or_else(|| panic!("no cost intervals: {b:?}"));
    for (name, [lo, hi]) in ["T", "N", "C"].iter().zip(ci) {
        assert!((0.0..1e-9).contains(&lo) && (lo..1e-9).contains(&hi), "{name}: [{lo}, {hi}]");
    }

    let independent: Vec<Throw> = independent_block(&mut rng, 12).into_iter().map(|[v, a, h]| throw(v, a, h)).collect();
    let r = kinanim_coord::analyze_each_block(&independent, &options);
    let b = r[0].2.as_ref().unwrap_or_else(|e| panic!("{e}"));
    let [t, n, c] = b.costs_ci95.unwrap_or_else(|| panic!("no cost intervals: {b:?}"));
    // Each cost is at most its resample's P (costs are P minus a P that is ≥ 0), and a
    // resample's mean |miss| at most the block's largest |miss|.
    let worst = independent.iter().map(|t| t.miss_m.abs()).fold(0.0, f64::max);
    for (name, [lo, hi]) in [("T", t), ("N", n), ("C", c)] {
        assert!(lo >= 0.0 && lo <= hi && hi <= worst, "{name}: [{lo}, {hi}], largest |miss| {worst}");
    }
    assert!(n[0] > 0.0, "noise cost interval reaches 0: {n:?}");

    let without = CoordOptions { ci_costs: false, ..options };
    let r = kinanim_coord::analyze_each_block(&independent, &without);
    assert_eq!(r[0].2.as_ref().map(|b| b.costs_ci95).ok(), Some(None));
}

/// Each throw's own release x (issue 12 part 6), a block of `n` throws from x ∈ 0.2…0.6 m.
fn own_x_block(rng: &mut Rng, n: usize) -> (Vec<[f64; 3]>, Vec<f64>) {
    let xs = independent_block(rng, n);
    let x: Vec<f64> = (0..n).map(|_| 0.2 + 0.4 * rng.uniform()).collect();
    (xs, x)
}

/// The same function without its slot basis: the exact ICRV's n⁴ path.
struct NoBasis(kinanim_coord::BallisticEach);
impl ResultFunction for NoBasis {
    fn miss(&self, x: [f64; 3]) -> f64 {
        self.0.miss(x)
    }
    fn miss_at(&self, x: [f64; 3], slot: usize) -> f64 {
        self.0.miss_at(x, slot)
    }
    fn per_slot(&self) -> bool {
        true
    }
}

/// With each throw's own release x the surrogate row i is (v_π₁(i), θ_π₂(i), h_π₃(i)) thrown
/// from x_i. The exact expected surrogate variance (basis path, n³) equals the n⁴ path and
/// the mean over all (4!)³ = 13 824 orderings enumerated here (1e-12 relative: sums in other
/// orders); for 30 throws the Monte Carlo index lies within 4 of its standard errors.
#[test]
fn exact_icrv_with_own_release_x_equals_enumeration() {
    let mut rng = Rng::new(31);
    let (xs, x) = own_x_block(&mut rng, 4);
    let f = kinanim_coord::BallisticEach::new(x.clone(), Target::default());
    let basis = kinanim_coord::exact_expected_surrogate_variance(&xs, &f).unwrap();
    let direct = kinanim_coord::exact_expected_surrogate_variance(&xs, &NoBasis(f.clone())).unwrap();
    // Enumeration with its own miss (the projectile written out) and population variance.
    let miss = |[v, th, h]: [f64; 3], x0: f64| {
        let t = (Target::default().x_m - x0) / (v * th.cos());
        h + v * th.sin() * t - 0.5 * 9.81 * t * t - Target::default().y_m
    };
    let perms: Vec<[usize; 4]> = (0..4usize)
        .flat_map(|a| (0..4).flat_map(move |b| (0..4).flat_map(move |c| (0..4).map(move |d| [a, b, c, d]))))
        .filter(|p| {
            let mut q = *p;
            q.sort_unstable();
            q == [0, 1, 2, 3]
        })
        .collect();
    assert_eq!(perms.len(), 24);
    let (mut sum, mut count) = (0.0, 0.0);
    for pv in &perms {
        for pa in &perms {
            for ph in &perms {
                let m: Vec<f64> = (0..4).map(|i| miss([xs[pv[i]][0], xs[pa[i]][1], xs[ph[i]][2]], x[i])).collect();
                let mean = m.iter().sum::<f64>() / 4.0;
                sum += m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 4.0;
                count += 1.0;
            }
        }
    }
    let want = sum / count;
    assert!((basis - want).abs() < 1e-12 * want, "basis {basis} vs enumeration {want}");
    assert!((direct - want).abs() < 1e-12 * want, "n⁴ path {direct} vs enumeration {want}");

    let (xs, x) = own_x_block(&mut rng, 30);
    let f = kinanim_coord::BallisticEach::new(x, Target::default());
    let r = icrv(&xs, &f, 4000, 5).unwrap();
    let e = kinanim_coord::exact_expected_surrogate_variance(&xs, &f).unwrap();
    assert!((r.exact_index - e / r.actual_variance_m2).abs() < 1e-12 * r.exact_index);
    // The surrogate ratios' SD is at most their 95 % range / 2 (a normal's is /3.92): a
    // conservative standard error.
    let se = (r.surrogate_ratio_quantiles[1] - r.surrogate_ratio_quantiles[0]) / 2.0 / 4000f64.sqrt();
    assert!((r.index - r.exact_index).abs() < 4.0 * se, "MC {} vs exact {} ± {se}", r.index, r.exact_index);
}

/// The crafted block: exact hits by a thrower who trades release speed against release
/// position (x from 0.2 to 0.6 m, the speed that hits from there, 1 mm of height noise). With
/// x held at the block mean the analysed misses are not the recorded ones and the block looks
/// uncoordinated (ICRV ≈ 1); with each throw's own x (the default) the analysed miss is the
/// recorded one (variance to 1e-12 relative) and the compensation shows (ICRV ≫ 1).
#[test]
fn a_speed_position_trade_is_detected_with_own_release_x() {
    let mut rng = Rng::new(32);
    let target = Target::default();
    let throws: Vec<Throw> = (0..30)
        .map(|_| {
            let (x0, th, h) = (0.2 + 0.4 * rng.uniform(), theta0() + 0.5f64.to_radians() * rng.normal(), H0);
            let d = target.x_m - x0;
            let v = (9.81 * d * d / (2.0 * th.cos().powi(2) * (h + d * th.tan() - target.y_m))).sqrt();
            let h = h + 0.001 * rng.normal();
            let miss = Ballistic { release_x_m: x0, target }.miss([v, th, h]);
            Throw { speed_m_per_s: v, angle_rad: th, height_m: h, x_m: x0, miss_m: miss }
        })
        .collect();
    let own = CoordOptions { per_block: 30, permutations: 500, bootstrap: 0, ..CoordOptions::default() };
    let mean = CoordOptions { hold_x: kinanim_coord::HoldX::Mean, ..own };
    let r_own = kinanim_coord::analyze_blocks(&throws, &own).unwrap_or_else(|e| panic!("{e}"));
    let r_mean = kinanim_coord::analyze_blocks(&throws, &mean).unwrap_or_else(|e| panic!("{e}"));
    let recorded: Vec<f64> = throws.iter().map(|t| t.miss_m).collect();
    let m = recorded.iter().sum::<f64>() / 30.0;
    let var = recorded.iter().map(|v| (v - m).powi(2)).sum::<f64>() / 30.0;
    assert!((r_own[0].icrv.actual_variance_m2 - var).abs() < 1e-12 * var);
    assert!((r_mean[0].icrv.actual_variance_m2 - var).abs() > 10.0 * var, "{:?}", r_mean[0].icrv);
    assert!(r_mean[0].icrv.exact_index < 1.5, "mean x: {:?}", r_mean[0].icrv);
    assert!(r_own[0].icrv.exact_index > 50.0, "own x: {:?}", r_own[0].icrv);
    // With x a fourth variable the same ICRV, and the trade lies along the 4-D manifold: the
    // variance is mostly along the UCM, where holding x at the mean sees none.
    let with_x = CoordOptions { variables: kinanim_coord::Variables::WithX, ..own };
    let r_x = kinanim_coord::analyze_blocks(&throws, &with_x).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(r_x[0].icrv.exact_index, r_own[0].icrv.exact_index);
    eprintln!("ΔV: with x {}, own x {}, mean x {}", r_x[0].ucm.delta_v, r_own[0].ucm.delta_v, r_mean[0].ucm.delta_v);
    assert!(r_x[0].ucm.delta_v > 1.0, "{:?}", r_x[0].ucm);
    assert!(r_mean[0].ucm.delta_v < 0.5, "{:?}", r_mean[0].ucm);
}

/// Small blocks with own x: the exact p over (n!)³ orderings and C's exhaustive search over
/// every re-pairing of all three variables (speed included), up to 5 throws.
#[test]
fn small_blocks_with_own_release_x_are_exhaustive() {
    let mut rng = Rng::new(33);
    for n in [3, 5, 6] {
        let (xs, x) = own_x_block(&mut rng, n);
        let f = kinanim_coord::BallisticEach::new(x, Target::default());
        let r = icrv(&xs, &f, 100, 1).unwrap();
        let t = tnc(&xs, &f).unwrap();
        assert_eq!(r.exact_p_value.is_some(), n <= kinanim_coord::EXACT_P_PER_SLOT_MAX_TRIALS, "n {n}");
        assert_eq!(t.c_exhaustive, n <= kinanim_coord::EXHAUSTIVE_C_PER_SLOT_MAX_TRIALS, "n {n}");
        if let Some(p) = r.exact_p_value {
            // At least the identity ordering is ≤ the actual: p ≥ 1/(n!)³.
            assert!(p > 0.0 && p <= 1.0);
        }
    }
}

/// Every permutation of 0..n (written apart from the crate's).
fn permutations(n: usize) -> Vec<Vec<usize>> {
    if n == 0 {
        return vec![vec![]];
    }
    let mut out = Vec::new();
    for p in permutations(n - 1) {
        for k in 0..=p.len() {
            let mut q = p.clone();
            q.insert(k, n - 1);
            out.push(q);
        }
    }
    out
}

fn throws_from(xs: &[[f64; 3]], x: &[f64]) -> Vec<Throw> {
    xs.iter()
        .zip(x)
        .map(|(e, &x0)| Throw {
            speed_m_per_s: e[0],
            angle_rad: e[1],
            height_m: e[2],
            x_m: x0,
            miss_m: Ballistic { release_x_m: x0, target: Target::default() }.miss(*e),
        })
        .collect()
}

/// `--variables speed,angle,height,x`: the four columns permuted independently. The mean
/// surrogate variance over all (4!)⁴ = 331 776 combinations, enumerated here, equals the exact
/// ICRV the crate reports (which it computes with each throw's own x: the same index, since a
/// recombination relabelled to keep x in its trial is one of those) to 1e-12 relative (sums in
/// other orders).
#[test]
fn x_as_a_fourth_variable_gives_the_enumerated_icrv() {
    let mut rng = Rng::new(41);
    let (xs, x) = own_x_block(&mut rng, 4);
    let throws = throws_from(&xs, &x);
    let target = Target::default();
    let ps = permutations(4);
    let (mut sum, mut count) = (0.0, 0usize);
    for p0 in &ps {
        for p1 in &ps {
            for p2 in &ps {
                for p3 in &ps {
                    let m: Vec<f64> = (0..4)
                        .map(|i| {
                            Ballistic { release_x_m: x[p3[i]], target }.miss([xs[p0[i]][0], xs[p1[i]][1], xs[p2[i]][2]])
                        })
                        .collect();
                    let mean = m.iter().sum::<f64>() / 4.0;
                    sum += m.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 4.0;
                    count += 1;
                }
            }
        }
    }
    let expected = sum / count as f64;
    let options = CoordOptions {
        per_block: 4,
        permutations: 200,
        bootstrap: 0,
        variables: kinanim_coord::Variables::WithX,
        ..CoordOptions::default()
    };
    let r = &kinanim_coord::analyze_blocks(&throws, &options).unwrap_or_else(|e| panic!("{e}"))[0];
    let want = expected / r.icrv.actual_variance_m2;
    assert!((r.icrv.exact_index - want).abs() < 1e-12 * want, "{} vs {want}", r.icrv.exact_index);
    // Four variables throughout the rest: a 4-D shift and Jacobian, a 3-D UCM.
    assert_eq!(r.tnc.best_shift.len(), 4);
    assert_eq!((r.ucm.jacobian.len(), r.ucm.dim_ucm, r.ucm.dim_ort), (4, 3, 1));
}

/// C with x re-paired too equals C with each throw's own x (the same re-pairings, relabelled),
/// both exhaustive on four throws: 1e-12 m (sums in other orders).
#[test]
fn covariation_with_x_as_a_variable_equals_own_x_exhaustively() {
    let mut rng = Rng::new(43);
    let (xs, x) = own_x_block(&mut rng, 4);
    let four: Vec<[f64; 4]> = xs.iter().zip(&x).map(|(e, &x0)| [e[0], e[1], e[2], x0]).collect();
    let with_x = tnc(&four, &kinanim_coord::BallisticWithX { target: Target::default() }).unwrap();
    let own = tnc(&xs, &kinanim_coord::BallisticEach::new(x, Target::default())).unwrap();
    assert!(with_x.c_exhaustive && own.c_exhaustive);
    assert!((with_x.c_cost_m - own.c_cost_m).abs() < 1e-12, "{} vs {}", with_x.c_cost_m, own.c_cost_m);
}

/// The 4-D tolerance search equals a brute-force 4-D grid (a plain 25⁴ grid over ±bound SD,
/// written here) to the grid's resolution, within its box.
#[test]
fn four_variable_tolerance_cost_matches_brute_force() {
    let mut rng = Rng::new(44);
    let target = Target::default();
    let f = kinanim_coord::BallisticWithX { target };
    let xs: Vec<[f64; 4]> = (0..8)
        .map(|_| {
            [
                v0() + 1.0 + 0.1 * rng.normal(),
                theta0() + 0.02 * rng.normal(),
                H0 + 0.01 * rng.normal(),
                X0 + 0.02 * rng.normal(),
            ]
        })
        .collect();
    use kinanim_coord::Model;
    let n = xs.len() as f64;
    let mean: Vec<f64> = (0..4).map(|j| xs.iter().map(|x| x[j]).sum::<f64>() / n).collect();
    let sd: Vec<f64> = (0..4).map(|j| (xs.iter().map(|x| (x[j] - mean[j]).powi(2)).sum::<f64>() / n).sqrt()).collect();
    let p = xs.iter().map(|x| f.result(*x).abs()).sum::<f64>() / n;
    let bound = 3.0;
    let steps = 12;
    let mut best = f64::INFINITY;
    for a in -steps..=steps {
        for b in -steps..=steps {
            for c in -steps..=steps {
                for e in -steps..=steps {
                    let d = [a, b, c, e].map(|k| k as f64 / steps as f64 * bound);
                    let s: f64 =
                        xs.iter().map(|x| f.result(std::array::from_fn(|j| x[j] + d[j] * sd[j])).abs()).sum::<f64>()
                            / n;
                    best = best.min(s);
                }
            }
        }
    }
    let brute = (p - best).max(0.0);
    let r = kinanim_coord::tnc_with(&xs, &f, &kinanim_coord::TncOptions { t_bound_sd: bound, c_restarts: 3, seed: 1 })
        .unwrap();
    assert!(r.best_shift_sd.iter().all(|s| s.abs() <= bound + 1e-9), "{:?}", r.best_shift_sd);
    // At least as good as the brute grid (1 µm: the box's faces, as in the 3-D test), and not
    // better than its 0.25 SD step could hide (2 mm of mean |miss| here).
    assert!(r.t_cost_m >= brute - 1e-6, "{} < brute {brute}", r.t_cost_m);
    assert!(r.t_cost_m - brute < 2e-3, "{} vs brute {brute}", r.t_cost_m);
}

/// The 4-D UCM against analytic truth: deviations only along the manifold of a linear miss give
/// ΔV = 4/3 (its upper bound), only across it −4 (its lower bound), and ΔVz is ±∞ there.
#[test]
fn four_variable_ucm_reaches_its_bounds() {
    struct Linear4;
    impl kinanim_coord::Model<4> for Linear4 {
        fn result(&self, x: [f64; 4]) -> f64 {
            x[0] + 2.0 * x[1] - x[2] + 0.5 * x[3]
        }
        fn result_at(&self, x: [f64; 4], _slot: usize) -> f64 {
            self.result(x)
        }
        fn depends_on_slot(&self) -> bool {
            false
        }
    }
    let w = [1.0, 2.0, -1.0, 0.5];
    let mut rng = Rng::new(45);
    // Along: random vectors with their component along w removed.
    let along: Vec<[f64; 4]> = (0..40)
        .map(|_| {
            let r: [f64; 4] = std::array::from_fn(|_| rng.normal());
            let k = r.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>() / w.iter().map(|v| v * v).sum::<f64>();
            std::array::from_fn(|j| r[j] - k * w[j])
        })
        .collect();
    let u = ucm(&along, &Linear4, false).unwrap();
    // Rounding of the projection: 1e-12.
    assert!((u.delta_v - 4.0 / 3.0).abs() < 1e-12, "{u:?}");
    let across: Vec<[f64; 4]> = (0..40)
        .map(|_| {
            let k = rng.normal();
            w.map(|v| k * v)
        })
        .collect();
    let u = ucm(&across, &Linear4, false).unwrap();
    assert!((u.delta_v + 4.0).abs() < 1e-12, "{u:?}");
    assert_eq!(kinanim_coord::delta_v_z_in(4.0 / 3.0, 4), f64::INFINITY);
    assert_eq!(kinanim_coord::delta_v_z_in(-4.0, 4), f64::NEG_INFINITY);
    assert!((kinanim_coord::delta_v_z_in(0.3, 3) - kinanim_coord::delta_v_z(0.3)).abs() < 1e-15);
}
